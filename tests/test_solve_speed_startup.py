"""What ``fabgen solve`` loads and on how many threads it runs (issue 26). Each check starts a
fresh interpreter, as the command line does: the thread choices apply only to a process that
has not loaded numpy. Not timed."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import COMMAND_MODULES, build_parser, main
from fabgen.startup import UNUSED_NUMPY_TOOLS
from fabgen.io.frame3dd import ModalSettings, write_3dd
from fabgen.solver import FrameModel, LoadCase
from fabgen.solver.backends import pardiso_available

HEAVY = ("shapely", "ezdxf", "matplotlib", "pyamg", "multiprocessing")
MKL = pytest.mark.skipif(not pardiso_available(), reason="pypardiso (MKL PARDISO) is not installed")


def _fresh(argv: list[str], tmp_path: Path, env: dict | None = None) -> dict:
    """Run ``fabgen ARGV`` in a new interpreter; what it left behind: its exit code, the modules
    it imported, the OpenBLAS variable after the command and the shared libraries it mapped."""
    import os

    code = ("import json, os, sys\nfrom fabgen.cli import main\nrc = main(sys.argv[1:])\n"
            "maps = open('/proc/self/maps').read() if os.path.exists('/proc/self/maps') else ''\n"
            "print('\\nREPORT', json.dumps({'rc': rc, 'modules': sorted(sys.modules),"
            " 'blas': os.environ.get('OPENBLAS_NUM_THREADS'), 'maps': maps}))\n")
    run_env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS",
                                                                 "OMP_NUM_THREADS", "MKL_THREADING_LAYER")}
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, cwd=tmp_path,
                          env={**run_env, **(env or {})}, timeout=120)
    assert "REPORT" in proc.stdout, proc.stderr
    return json.loads(proc.stdout.rsplit("REPORT", 1)[1])


def _beam(tmp_path: Path, n_nodes: int = 81, n_modes: int = 0) -> Path:
    """A cantilever of ``n_nodes`` nodes along x (6 (n - 1) free DOFs), tip load, as a .3dd."""
    x = np.linspace(0.0, 1.0, n_nodes)
    nodes = np.column_stack([x, 0.01 * np.sin(7 * x), 0.0 * x])
    el = np.column_stack([np.arange(n_nodes - 1), np.arange(1, n_nodes)])
    sup = np.zeros((n_nodes, 6), bool)
    sup[0] = True
    model = FrameModel(nodes=nodes, elements=el, area=1e-4, torsion_j=2e-9, inertia_y=1e-9, inertia_z=2e-9,
                       youngs_modulus=7e10, shear_modulus=2.6e10, density=2700.0, supports=sup)
    nodal = np.zeros((n_nodes, 6))
    nodal[-1, 1:3] = [1.0, -2.0]
    path = tmp_path / f"beam{n_nodes}.3dd"
    write_3dd(path, model, [LoadCase(nodal=nodal)], ModalSettings(n_modes=n_modes), title="beam")
    return path


def test_version_loads_no_numpy(tmp_path):
    report = _fresh(["--version"], tmp_path)
    assert report["rc"] == 0 and "numpy" not in report["modules"]


def test_a_static_solve_loads_only_what_it_uses(tmp_path):
    report = _fresh(["solve", str(_beam(tmp_path))], tmp_path)
    assert report["rc"] == 0
    mods = set(report["modules"])
    assert not {m for m in mods if m.split(".")[0] in HEAVY}
    assert not {m for m in mods if m.startswith("fabgen.commands.") and m != "fabgen.commands.solve"}
    assert not mods & {"fabgen.stages.output", "fabgen.io.frame3dd_out", "fabgen.io.frame3dd_internal",
                       "fabgen.solver.modal", "scipy.sparse.linalg", "scipy.linalg"}
    assert report["blas"] is None  # the OpenBLAS variable was the command's own, and is gone
    # SciPy clones numpy's namespace: not its tools (f2py, testing, ...: 0.1 s of imports)
    assert not mods & {f"numpy.{m}" for m in UNUSED_NUMPY_TOOLS}


def test_numpy_is_whole_again_once_scipy_has_loaded():
    import numpy

    from fabgen.startup import numpy_namespace_without_tools

    before_all, before_dir = list(numpy.__all__), sorted(dir(numpy))
    with numpy_namespace_without_tools():
        assert not set(UNUSED_NUMPY_TOOLS) & set(numpy.__all__) | (set(UNUSED_NUMPY_TOOLS)
                                                                    & set(dir(numpy)))
    assert numpy.__all__ == before_all and sorted(dir(numpy)) == before_dir
    import numpy.testing  # noqa: F401  (still importable)


@MKL
def test_a_small_solve_runs_on_mkls_sequential_layer(tmp_path):
    report = _fresh(["solve", str(_beam(tmp_path))], tmp_path)
    if not report["maps"]:
        pytest.skip("no /proc/self/maps here")
    assert "libmkl_sequential" in report["maps"] and "libiomp5" not in report["maps"]
    chosen = _fresh(["solve", str(_beam(tmp_path))], tmp_path, env={"MKL_THREADING_LAYER": "INTEL"})
    assert "libmkl_sequential" not in chosen["maps"]  # the user's choice stands


@MKL
def test_the_sequential_layer_is_chosen_once_and_only_for_small_systems():
    code = ("from fabgen.solver.backends import prefer_sequential_mkl as p\n"
            "print(p(10 ** 6), p(100), p(100))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout.split()
    assert out == ["False", "True", "False"]


@pytest.mark.parametrize("n_nodes, n_modes", [(41, 3), (81, 4)])  # dense LAPACK (240 DOF), ARPACK (480)
def test_fresh_and_in_process_solves_agree(n_nodes, n_modes, tmp_path):
    """A fresh ``fabgen solve`` (one OpenBLAS thread, sequential MKL) gives what the same command
    gives inside a process that loaded numpy first (their own threads)."""
    path = _beam(tmp_path, n_nodes, n_modes)
    assert _fresh(["solve", str(path), "--json", "fresh.json"], tmp_path)["rc"] == 0
    assert main(["solve", str(path), "--json", str(tmp_path / "here.json"), "-q"]) == 0
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("fresh.json", "here.json"))
    fa, fb = np.array(a["modal"]["frequencies_hz"]), np.array(b["modal"]["frequencies_hz"])
    assert fa.size == n_modes and np.allclose(fa, fb, rtol=1e-12, atol=0)
    da = np.array(a["load_cases"][0]["displacements"], dtype=float)
    db = np.array(b["load_cases"][0]["displacements"], dtype=float)
    assert np.allclose(da, db, rtol=0, atol=1e-12 * np.abs(db).max())


def test_the_dense_modal_bound_is_the_modal_solvers():
    from fabgen.commands.solve import DENSE_MODAL_MAX_DOF
    from fabgen.solver.modal import DENSE_MAX_DOF

    assert DENSE_MODAL_MAX_DOF == DENSE_MAX_DOF


def test_one_command_parser_is_the_whole_parsers_command():
    """main builds only the named command's parser: the same help, usage and errors."""

    def commands(parser):
        return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices

    whole = commands(build_parser())
    for name in whole:
        one = commands(build_parser(only=name))
        assert list(one) == [name]
        assert one[name].format_help() == whole[name].format_help()
    assert set(whole) <= set(COMMAND_MODULES)


@pytest.mark.parametrize("command", ["generate", "verify", "design", "sweep"])
def test_every_heavy_command_loads_scipy_without_numpys_tools(tmp_path, command):
    # a spec that is not there: the command has loaded SciPy before it reads the spec
    argv = [command, str(tmp_path / "missing.toml")]
    if command == "sweep":
        argv += ["--param", "lattice.pitch_mm", "--values", "30,40"]
    report = _fresh(argv, tmp_path)
    assert report["rc"] == 2
    mods = set(report["modules"])
    assert "scipy.sparse" in mods
    assert not mods & {f"numpy.{m}" for m in UNUSED_NUMPY_TOOLS}
