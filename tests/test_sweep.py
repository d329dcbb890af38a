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
    def same(x):  # floats to 1e-9 (ARPACK's last digits vary between processes)
        if isinstance(x, float):
            return pytest.approx(x, rel=1e-9)
        return [same(y) for y in x] if isinstance(x, list) else x

    for ra, rb in zip(a, b):
        for k, v in ra.items():
            assert rb[k] == same(v), k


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


def test_an_infeasible_value_is_a_row_with_its_reason(tmp_path, capsys, short):
    """`--values 25 30 36` on pitch once refused the whole sweep for one value the wing could
    not take; now that point is a row naming why, the others run, and the sweep exits 1."""
    out = tmp_path / "sweep"
    rc = main(["sweep", str(short["dmw-2017"]), "--param", "structure.strut_width_mm",
               "--values", "-1", "1.3:1.5:0.2", "-o", str(out)])
    assert rc == 1
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert [float(r["structure.strut_width_mm"]) for r in rows] == [-1.0, 1.3, 1.5]
    assert rows[0]["error"].startswith("cannot be built:") and "strut_width_mm" in rows[0]["error"]
    assert rows[0]["passed"] == "False"
    assert all(not r["error"] and r["actuator_margin"] for r in rows[1:])
    assert "point -1 failed: cannot be built" in capsys.readouterr().err
    assert (out / "sweep.png").stat().st_size > 1000


def test_values_take_ranges():
    from fabgen.commands.sweep import parse_values
    from fabgen.errors import SpecError

    assert parse_values(["25", "30:36:2", "1:2:0.5"]) == [25, 30, 32, 34, 36, 1, 1.5, 2]
    assert parse_values(["0.1:0.3:0.1"]) == [0.1, 0.2, 0.3]  # the float steps reach STOP
    for bad in ("1:2", "2:1:0.5", "1:2:0", "x", "1:nan:1"):
        with pytest.raises(SpecError):
            parse_values([bad])


def test_sweep_plot_shows_every_criterion(tmp_path):
    from fabgen.stages.sweep import _criteria, plot_sweep

    rows = [{"value": v, "flexural_modulus_pa": 1e8, "spring_constant_nm_per_rad": 10.0,
             "drive_stiffness_nm_per_rad": 12.0, "specific_flexural_modulus_pa_per_kg": 1e9,
             "specific_spring_constant_nm_per_rad_per_kg": 100.0,
             "specific_drive_stiffness_nm_per_rad_per_kg": 120.0,
             "checks": [["mass", 0.2 + v / 16, 0.3, "max", "kg", 0.2 + v / 16 <= 0.3],
                        ["first frequency", 2.0, 1.0, "min", "Hz", True]]}
            for v in (0.0, 1.0, 2.0)] + [{"value": 3.0, "error": "cannot be built: x"}]
    crit = _criteria(rows)
    assert list(crit) == ["mass", "first frequency"]
    assert [p[3] for p in crit["mass"][2]] == [True, True, False]
    plot_sweep(tmp_path / "s.png", rows, "x.y_mm", marker=1.0)
    assert (tmp_path / "s.png").stat().st_size > 1000
