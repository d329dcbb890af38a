"""Frame3DD's peak internal forces (the ``.out`` section) and internal-force files (``.ifNN``)
written by ``fabgen solve --out`` when the input's dx is > 0.

Against Frame3DD: the peak sections of its exB, exE and exG ``.out`` in ``../shared/reference``
(skipped, with the reason shown, when that folder is absent). Always run: closed forms on a
cantilever, and the ``.ifNN`` files of the shipped portal (every load type) checked against the
``.out``, the end forces and the node displacements.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.io import frame3dd_internal as fi
from fabgen.io.frame3dd import read_3dd
from fabgen.io.frame3dd_out import format_out, read_out
from fabgen.solver import LoadCase, solve_static
from fabgen.solver import elements as el

from .conftest import REFERENCE, straight_beam

DATA = Path(__file__).resolve().parents[1] / "data" / "frame3dd"
PEAK_CASES = ("exB", "exE", "exG")  # Frame3DD's examples with dx > 0 in ../shared/reference
_ROW = re.compile(r"^\s+\d+\s+(max|min)\s")


def _reference(case: str) -> Path:
    folder = REFERENCE / case
    if not (folder / f"{case}.out").is_file():
        pytest.skip(f"../shared/reference not found at {REFERENCE}: Frame3DD's {case}.out is not compared")
    return folder


def _peak_rows(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if _ROW.match(ln)]


@pytest.mark.parametrize("case", PEAK_CASES)
def test_peak_forces_match_frame3dd(case, tmp_path):
    """``fabgen solve --out`` (17 digits) against Frame3DD's %10.3f peaks: half a unit of the last
    digit plus 2e-7 of the largest peak (Frame3DD keeps sections and loads as 32-bit floats)."""
    folder = _reference(case)
    out = tmp_path / f"{case}.out"
    assert main(["solve", str(folder / f"{case}.3dd"), "--out", str(out)]) == 0
    ours, theirs = read_out(out), read_out(folder / f"{case}.out")
    assert len(ours.load_cases) == len(theirs.load_cases) >= 1
    for a, b in zip(ours.load_cases, theirs.load_cases):
        assert b.peak_max is not None and a.peak_max is not None
        tol = 0.5e-3 + 2e-7 * max(np.abs(b.peak_max).max(), np.abs(b.peak_min).max())
        np.testing.assert_allclose(a.peak_max, b.peak_max, rtol=0, atol=tol)
        np.testing.assert_allclose(a.peak_min, b.peak_min, rtol=0, atol=tol)


@pytest.mark.parametrize("case", PEAK_CASES)
def test_peak_rows_are_frame3dds_digit_for_digit(case):
    """With Frame3DD's 32-bit inputs and digits, every peak row is Frame3DD's row: the same
    header, widths and printed numbers (a "-0.000" of round-off reads as 0); each value is within
    half a unit (+1e-6) of the last printed digit of Frame3DD's."""
    folder = _reference(case)
    inp = read_3dd(folder / f"{case}.3dd", frame3dd_precision=True)
    results = solve_static(inp.model, inp.cases)
    text = format_out(inp, results, full_precision=False)
    theirs_text = (folder / f"{case}.out").read_text()
    header = [ln for ln in theirs_text.splitlines() if ln.startswith("P E A K")]
    assert [ln for ln in text.splitlines() if ln.startswith("P E A K")] == header
    ours, theirs = _peak_rows(text), _peak_rows(theirs_text)
    assert len(ours) == len(theirs) == 2 * inp.model.n_elements * len(inp.cases)
    for a, b in zip(ours, theirs):
        assert len(a.rstrip()) == len(b.rstrip()), (a, b)
        assert a.split()[:2] == b.split()[:2]
    full = [ln.split()[2:] for ln in _peak_rows(format_out(inp, results, full_precision=True))]
    got = np.array(full, dtype=float)
    printed = np.array([ln.split()[2:] for ln in theirs], dtype=float)
    assert np.abs(got - printed).max() <= 0.5e-3 + 1e-6


def test_dx_is_a_32_bit_float_as_in_frame3dd():
    """nx = floor(L / dx) with Frame3DD's float dx: 1 / 0.1f is 9.99999985, so 9 increments (the
    last one 0.2 long), and 5 / 0.1f 49; at least one increment."""
    np.testing.assert_array_equal(fi.station_counts(np.array([1.0, 1802.7756, 5.0, 0.05]), 0.1), [9, 18027, 49, 1])
    np.testing.assert_array_equal(fi.station_counts(np.array([1802.7756]), 20.0), [90])
    assert fi.wanted(20.0) and not fi.wanted(-1.0) and not fi.wanted(0.0)


def test_cantilever_uniform_load_closed_form():
    """A clamped-free beam of 4 elements under w along local y: Vy = w (L - X), Mz = w (L - X)^2 / 2
    at every station (the trapezoidal rule is exact on a linear shear); the deflection
    w X^2 (6 L^2 - 4 L X + X^2) / (24 E Iz) to the O(dx^2) of Frame3DD's integration. dx = 2^-8
    is exact as a 32-bit float (Frame3DD places station i at i dx in float arithmetic)."""
    length, w = 2.0, 150.0
    model = straight_beam(4, length)
    case = LoadCase(uniform_elements=np.arange(4), uniform_loads=np.tile([0.0, w, 0.0], (4, 1)))
    (res,) = solve_static(model, [case])
    f = fi.internal_forces(model, case, res, 2.0**-8)
    e = np.repeat(np.arange(4), np.diff(f.offsets))
    big_x = model.nodes[model.elements[e, 0], 0] + f.x
    np.testing.assert_allclose(f.forces[:, 1], w * (length - big_x), rtol=0, atol=1e-9 * w * length)
    np.testing.assert_allclose(f.forces[:, 5], w * (length - big_x) ** 2 / 2, rtol=0, atol=1e-9 * w * length**2)
    np.testing.assert_allclose(f.forces[:, [0, 2, 3, 4]], 0.0, atol=1e-9 * w * length**2)
    v = w * big_x**2 * (6 * length**2 - 4 * length * big_x + big_x**2) / (24 * 70e9 * 1.2e-7)
    np.testing.assert_allclose(f.displacements[:, 1], v, rtol=0, atol=1e-4 * v.max())
    np.testing.assert_allclose(f.peak_max[0], [0, w * length, 0, 0, 0, w * length**2 / 2], atol=1e-6)


def test_gravity_load_is_rho_a_g_along_the_element():
    """Self-weight on a horizontal cantilever: the shear at the root is rho A g L."""
    model = straight_beam(1, 3.0)
    case = LoadCase(gravity=(0.0, 0.0, -9.81))
    (res,) = solve_static(model, [case])
    f = fi.internal_forces(model, case, res, 0.1)
    weight = 2700.0 * 1e-3 * 9.81 * 3.0
    # local z is global Z here: the load is -rho A g along local z; Vz(0) = -Q3 = the root shear
    assert f.forces[0, 2] == pytest.approx(-weight, rel=1e-12)
    assert f.forces[-1, 2] == pytest.approx(0.0, abs=1e-9 * weight)


def _portal_with_dx(tmp_path: Path, dx: float = 50.0) -> Path:
    text = (DATA / "portal_mixed.3dd").read_text()
    text, n = re.subn(r"(?m)^-1(\t# x-axis increment)", f"{dx}\\1", text)
    assert n == 1
    path = tmp_path / "portal.3dd"
    path.write_text(text)
    return path


@pytest.mark.parametrize("digits", [[], ["--frame3dd-digits"]])
def test_internal_force_files_agree_with_the_out_and_the_ends(tmp_path, digits):
    """The shipped portal (gravity, nodal, uniform, trapezoidal, point and temperature loads,
    shear, geometric stiffness, a roll, a rigid radius) with dx = 50 mm: one .ifNN per load case,
    Frame3DD's header, nx + 1 stations from 0 to L per element, the first and last rows equal to
    the element end forces in Frame3DD's signs and to the nodes' local displacements, and the
    maxima and minima equal to the .out's peak section."""
    model_path = _portal_with_dx(tmp_path)
    out = tmp_path / "res.out"
    assert main(["solve", "-i", str(model_path), "-o", str(out), *digits]) == 0
    inp = read_3dd(model_path)
    results = solve_static(inp.model, inp.cases)
    parsed = read_out(out)
    rot = el.local_axes(inp.model)
    full = not digits
    for lc, res in enumerate(results):
        path = tmp_path / f"res.if{lc + 1:02d}"
        text = path.read_text()
        lines = text.splitlines()
        assert lines[0].startswith("# FRAME3DD ANALYSIS RESULTS") and lines[2] == f"# {path}"
        assert lines[4] == f"# L O A D  C A S E   {lc + 1}  of   {len(results)} "
        tables = fi.parse_internal_force_file(text)
        assert len(tables) == inp.model.n_elements
        nx = fi.station_counts(inp.model.lengths, 50.0)
        q = res.element_end_forces
        tol = 1e-12 if full else 5e-7
        for e, t in enumerate(tables):
            assert t.shape == (nx[e] + 1, 11)
            scale = np.abs(q[e]).max() + 1.0
            assert t[0, 0] == 0.0 and t[-1, 0] == pytest.approx(inp.model.lengths[e], rel=1e-6)
            first = np.array([-q[e, 0], -q[e, 1], -q[e, 2], -q[e, 3], q[e, 4], -q[e, 5]])
            last = np.array([q[e, 6], q[e, 7], q[e, 8], q[e, 9], -q[e, 10], q[e, 11]])
            np.testing.assert_allclose(t[0, 1:7], first, rtol=tol, atol=tol * scale)
            np.testing.assert_allclose(t[-1, 1:7], last, rtol=tol, atol=tol * scale)
            n1, n2 = inp.model.elements[e]
            for row, node in ((0, n1), (-1, n2)):
                local = rot[e] @ res.displacements[node, :3]
                twist = rot[e, 0] @ res.displacements[node, 3:]
                d_scale = np.abs(res.displacements).max()
                np.testing.assert_allclose(t[row, 7:10], local, rtol=0, atol=tol * d_scale + 1e-300)
                assert t[row, 10] == pytest.approx(twist, rel=tol, abs=tol * d_scale)
        if full:
            peak_max = np.array([t[:, 1:7].max(axis=0) for t in tables])
            np.testing.assert_array_equal(parsed.load_cases[lc].peak_max, peak_max)
            np.testing.assert_array_equal(parsed.load_cases[lc].peak_min, [t[:, 1:7].min(axis=0) for t in tables])
    assert not (tmp_path / f"res.if{len(results) + 1:02d}").exists()


def test_no_internal_forces_when_dx_is_minus_one(tmp_path):
    out = tmp_path / "p.out"
    assert main(["solve", str(DATA / "portal_mixed.3dd"), "-o", str(out)]) == 0
    assert "P E A K" not in out.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.out"]


def test_internal_force_file_names():
    """Frame3DD's rule: the .out's name up to its last '.', then .if01, .if02, ..."""
    assert fi.internal_force_path("a/b.out", 3) == Path("a/b.if03")
    assert fi.internal_force_path("a/run", 12) == Path("a/run.if12")
    assert fi.internal_force_path("a.v2/x.y.out", 1) == Path("a.v2/x.y.if01")


def test_blocks_of_elements_give_the_same_numbers(tmp_path, monkeypatch):
    """Elements are computed in padded blocks of similar station counts: small blocks (elements
    one or two at a time) give the same numbers bit for bit."""
    inp = read_3dd(_portal_with_dx(tmp_path, 20.0))
    results = solve_static(inp.model, inp.cases)
    whole = [fi.internal_forces(inp.model, c, r, 20.0) for c, r in zip(inp.cases, results)]
    monkeypatch.setattr(fi, "_BLOCK_STATIONS", 150)
    for a, c, r in zip(whole, inp.cases, results):
        b = fi.internal_forces(inp.model, c, r, 20.0)
        for name in ("offsets", "x", "forces", "displacements", "peak_max", "peak_min"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_out_to_standard_output_writes_no_internal_force_files(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    model = _portal_with_dx(tmp_path)
    assert main(["solve", str(model), "-o", "-"]) == 0
    captured = capsys.readouterr()
    assert "P E A K   F R A M E" in captured.out
    assert "internal-force files (.ifNN) not written: --out is standard output" in captured.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["portal.3dd"]
