"""``fabgen sweep``: CSV rows per value, parallel equals serial, Dask scheduler option."""

from __future__ import annotations

import contextlib
import csv
import socket
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import short_template

from fabgen.cli import main


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """The templates cut to 4 cells of half span: every point verifies in a second or two."""
    folder = tmp_path_factory.mktemp("short")
    return {name: short_template(name, folder) for name in ("dmw-2017", "dat-naca4415")}


def test_sweep_writes_csv_and_plot(tmp_path, capsys, short):
    out = tmp_path / "sweep"
    rc = main(["sweep", str(short["dmw-2017"]), "--param", "structure.strut_width_mm", "--param",
               "structure.sheet_thickness_mm", "--values", "1.3", "1.524", "-o", str(out)])
    assert rc == 1  # a 4-cell dmw-2017 fails its checks at both points: the sweep fails too
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert all(r["passed"] == "False" and r["failed_requirements"] for r in rows)
    assert "failed" in capsys.readouterr().err
    assert [float(r["structure.strut_width_mm+structure.sheet_thickness_mm"]) for r in rows] \
        == [1.3, 1.524]
    assert float(rows[1]["struts_g"]) > float(rows[0]["struts_g"])
    assert float(rows[1]["spring_constant_nm_per_rad"]) > float(rows[0]["spring_constant_nm_per_rad"])
    assert (out / "sweep.png").stat().st_size > 1000


def test_parallel_equals_serial(short):
    from fabgen.spec import load_spec
    from fabgen.sweep import run_sweep

    spec = load_spec(short["dmw-2017"])
    a = run_sweep(spec, ["structure.node_radius_mm"], [0.3, 0.6], jobs=1)
    b = run_sweep(spec, ["structure.node_radius_mm"], [0.3, 0.6], jobs=2)
    assert [r["first_mode"] for r in a] == [r["first_mode"] for r in b]
    for ra, rb in zip(a, b):
        for k, v in ra.items():
            if isinstance(v, float):
                assert rb[k] == pytest.approx(v, rel=1e-9)


def test_a_sweep_point_is_what_verify_finds(short):
    """The sweep checks what ``fabgen verify`` checks: the parts are cut and weighed, their joint
    mass is in the modes, and pass/fail is the same."""
    from fabgen.pipeline import check_wing
    from fabgen.spec import load_spec
    from fabgen.sweep import run_sweep

    spec = load_spec(short["dmw-2017"])
    (row,) = run_sweep(spec, ["structure.strut_width_mm"], [spec.structure.strut_width_mm], jobs=1)
    r = check_wing(spec, modes=1).verify  # what fabgen verify runs (parts, fit, tip cap mass)
    assert row["lattice_g"] == pytest.approx(r.outlines_g, rel=1e-9)
    assert row["flexural_modulus_pa"] == pytest.approx(r.bench.flexural_modulus_pa, rel=1e-9)
    assert row["first_frequency_hz"] == pytest.approx(r.modes[0].frequency_hz, rel=1e-9)
    assert row["passed"] == r.passed


def test_bad_param_exits_2(tmp_path, short):
    assert main(["sweep", str(short["dmw-2017"]), "--param", "structure.nope", "--values", "1",
                 "-o", str(tmp_path / "o")]) == 2
    assert main(["sweep", str(short["dmw-2017"]), "--param", "nope.x", "--values", "1",
                 "-o", str(tmp_path / "o")]) == 2


def assert_rows_equal(a: list[dict], b: list[dict]) -> None:
    assert [list(r) for r in a] == [list(r) for r in b]
    for ra, rb in zip(a, b):
        for k, v in ra.items():
            assert rb[k] == (pytest.approx(v, rel=1e-9) if isinstance(v, float) else v), k


@pytest.fixture(scope="module")
def dask_cluster():
    """Two single-threaded worker processes (so workers must import fabgen), no dashboard."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        yield cluster


@pytest.mark.parametrize("template", [
    "dmw-2017",
    # the .dat airfoil reaching a worker is test_sweep_point_ships_airfoil_file's business
    pytest.param("dat-naca4415", marks=pytest.mark.slow)])
def test_dask_scheduler_equals_local(dask_cluster, template, short):
    from fabgen.spec import load_spec
    from fabgen.sweep import run_sweep

    spec = load_spec(short[template])
    values = [1.6, 1.3]  # not sorted: rows must come back in the order given
    rows = run_sweep(spec, ["structure.strut_width_mm"], values,
                     scheduler=dask_cluster.scheduler_address)
    assert [r["value"] for r in rows] == values
    assert_rows_equal(rows, run_sweep(spec, ["structure.strut_width_mm"], values, jobs=2))


def test_sweep_point_ships_airfoil_file(tmp_path, short):
    """A worker that cannot see the spec's folder gets the .dat file's bytes instead."""
    from fabgen.sweep import _drop_none, sweep_point
    from fabgen.spec import load_spec, spec_to_dict

    spec = load_spec(short["dat-naca4415"])
    data = _drop_none(spec_to_dict(spec))
    params = ("structure.strut_width_mm",)
    here = sweep_point(data, spec.base_dir, params, 1.3)
    missing = str(tmp_path / "elsewhere")
    assert_rows_equal([sweep_point(data, missing, params, 1.3, 1, spec.dat_path.read_bytes())],
                      [here])


def test_cli_scheduler_writes_csv_and_plot(dask_cluster, tmp_path, short):
    out = tmp_path / "sweep"
    rc = main(["sweep", str(short["dmw-2017"]), "--param", "structure.strut_width_mm", "--values", "1.3",
               "1.6", "--scheduler", dask_cluster.scheduler_address, "-o", str(out)])
    assert rc == 1  # the short wing fails its checks (see test_sweep_writes_csv_and_plot)
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert [float(r["structure.strut_width_mm"]) for r in rows] == [1.3, 1.6]
    assert float(rows[1]["struts_g"]) > float(rows[0]["struts_g"])
    assert (out / "sweep.png").stat().st_size > 1000


def test_worker_with_another_fabgen_is_a_clear_error(dask_cluster, monkeypatch, short):
    """Workers are separate processes: a changed version here is a mismatch with them."""
    import fabgen
    from fabgen.sweep import run_sweep
    from fabgen.errors import InputFileError
    from fabgen.spec import load_spec

    spec = load_spec(short["dmw-2017"])
    monkeypatch.setattr(fabgen, "__version__", "0.0.0+not-the-workers")
    with pytest.raises(InputFileError, match=r"worker tcp://\S+ runs fabgen .* 0\.0\.0\+not"):
        run_sweep(spec, ["structure.strut_width_mm"], [1.3],
                  scheduler=dask_cluster.scheduler_address)


@pytest.fixture
def not_dask_ports():
    """(silent, http): a port that accepts and never answers, and one that answers in HTTP."""
    silent = socket.create_server(("127.0.0.1", 0))  # the kernel completes the TCP handshake
    http = socket.create_server(("127.0.0.1", 0))

    def answer_http():
        with contextlib.suppress(OSError):
            while True:
                conn, _ = http.accept()
                conn.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n")
                conn.close()

    threading.Thread(target=answer_http, daemon=True).start()
    yield silent.getsockname()[1], http.getsockname()[1]
    silent.close()
    http.close()


def test_bad_scheduler_is_a_clear_error(dask_cluster, not_dask_ports, tmp_path, monkeypatch,
                                        capsys, short):
    from fabgen import sweep
    from fabgen.errors import InputFileError
    from fabgen.spec import load_spec

    spec = load_spec(short["dmw-2017"])
    silent, http = not_dask_ports
    worker = next(iter(dask_cluster.scheduler_info["workers"]))
    for address, reason in (("tcp://127.0.0.1:1", r"(within|after) 1 s\)"),  # refused
                            (f"tcp://127.0.0.1:{silent}", r"within 1 s\)"),  # Client would hang
                            (f"tcp://127.0.0.1:{http}", "not a Dask scheduler: another protocol"),
                            ("no-port-here", "missing port"),
                            (worker, "worker answers there")):
        t0 = time.perf_counter()
        with pytest.raises(InputFileError, match=reason) as info:
            sweep.run_sweep(spec, ["structure.strut_width_mm"], [1.3], scheduler=address,
                            connect_timeout_s=1)
        assert time.perf_counter() - t0 < 5
        assert address in str(info.value) and "\n" not in str(info.value)

    monkeypatch.setattr(sweep, "SCHEDULER_CONNECT_TIMEOUT_S", 1.0)
    capsys.readouterr()
    assert main(["sweep", str(short["dmw-2017"]), "--param", "structure.strut_width_mm", "--values", "1.3",
                 "--scheduler", "tcp://127.0.0.1:1", "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("input error: --scheduler tcp://127.0.0.1:1: cannot connect")
    assert "Traceback" not in "\n".join(err)
    assert not (tmp_path / "o").exists()


def test_scheduler_without_dask_names_the_install(monkeypatch, short):
    from fabgen.sweep import run_sweep
    from fabgen.errors import SpecError
    from fabgen.spec import load_spec

    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails as if absent
    with pytest.raises(SpecError, match="dask"):
        run_sweep(load_spec(short["dmw-2017"]), ["structure.node_radius_mm"], [0.5],
                  scheduler="tcp://127.0.0.1:1")
