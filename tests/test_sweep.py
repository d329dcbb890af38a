"""``fabgen sweep``: CSV rows per value, parallel equals serial, Dask scheduler option."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from fabgen.cli import main

TEMPLATE = Path(__file__).resolve().parents[1] / "templates" / "dmw-2017.toml"


def test_sweep_writes_csv_and_plot(tmp_path, capsys):
    out = tmp_path / "sweep"
    rc = main(["sweep", str(TEMPLATE), "--param", "structure.strut_width_mm", "--param",
               "structure.sheet_thickness_mm", "--values", "1.3", "1.524", "-o", str(out)])
    assert rc == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r["value"]) for r in rows] == [1.3, 1.524]
    assert float(rows[1]["struts_g"]) > float(rows[0]["struts_g"])
    assert float(rows[1]["spring_constant_nm_per_rad"]) > float(rows[0]["spring_constant_nm_per_rad"])
    assert (out / "sweep.png").stat().st_size > 1000


def test_parallel_equals_serial():
    from fabgen.commands.sweep import run_sweep
    from fabgen.spec import load_spec

    spec = load_spec(TEMPLATE)
    a = run_sweep(spec, ["structure.node_radius_mm"], [0.3, 0.6], jobs=1)
    b = run_sweep(spec, ["structure.node_radius_mm"], [0.3, 0.6], jobs=2)
    assert [r["first_mode"] for r in a] == [r["first_mode"] for r in b]
    for ra, rb in zip(a, b):
        for k, v in ra.items():
            if isinstance(v, float):
                assert rb[k] == pytest.approx(v, rel=1e-9)


def test_bad_param_exits_2(tmp_path):
    assert main(["sweep", str(TEMPLATE), "--param", "structure.nope", "--values", "1",
                 "-o", str(tmp_path / "o")]) == 2
    assert main(["sweep", str(TEMPLATE), "--param", "nope.x", "--values", "1",
                 "-o", str(tmp_path / "o")]) == 2


def test_dask_scheduler():
    from fabgen.commands.sweep import run_sweep
    from fabgen.errors import SpecError
    from fabgen.spec import load_spec

    spec = load_spec(TEMPLATE)
    try:
        from dask.distributed import LocalCluster
    except ImportError:
        with pytest.raises(SpecError, match="dask"):
            run_sweep(spec, ["structure.node_radius_mm"], [0.5], scheduler="tcp://127.0.0.1:1")
        return
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        rows = run_sweep(spec, ["structure.node_radius_mm"], [0.3, 0.6], scheduler=cluster.scheduler_address)
    serial = run_sweep(spec, ["structure.node_radius_mm"], [0.3, 0.6], jobs=1)
    assert [r["flexural_modulus_pa"] for r in rows] == pytest.approx(
        [r["flexural_modulus_pa"] for r in serial], rel=1e-9)
