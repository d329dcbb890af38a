"""fabgen's Frame3DD-format ``.out`` (``fabgen solve --out``) read back by the project's own parser and
compared, section by section, with the ``.out`` Frame3DD wrote for the same input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.errors import InputFileError
from fabgen.io.frame3dd import read_3dd
from fabgen.io.frame3dd_out import parse_out, read_out
from fabgen.solver import solve_modal, solve_static

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT.parent / "shared" / "reference"
DATA = ROOT / "tests" / "data" / "frame3dd"
MISSING = f"../shared/reference not found at {REFERENCE}: its Frame3DD .out files are not compared"
SHARED = sorted(p.name for p in REFERENCE.iterdir() if (p / "expected.json").is_file()) if REFERENCE.is_dir() else []


def _cases():
    shared = [pytest.param(REFERENCE / c / f"{c}.3dd", REFERENCE / c / f"{c}.out", id=c) for c in SHARED]
    if not shared:
        shared = [pytest.param(None, None, id="shared-reference", marks=pytest.mark.skip(reason=MISSING))]
    return [pytest.param(DATA / "portal_mixed.3dd", DATA / "portal_mixed.out", id="portal_mixed"), *shared]


def _exact_frequencies(frame3dd_out: Path):
    exp = frame3dd_out.parent / "expected.json"
    if exp.is_file():
        return json.loads(exp.read_text()).get("modal", {}).get("frequencies_hz_exact")
    return None


@pytest.mark.parametrize("model, frame3dd_out", _cases())
def test_out_matches_frame3dd_section_by_section(model, frame3dd_out, tmp_path):
    """Same load cases, rows and columns; values within Frame3DD's printed digits.

    Frame3DD prints displacements %11.6f, end forces and peak internal forces %10.3f, reactions
    %11.3f, frequencies %f, and keeps sections as 32-bit floats (~1e-7 relative): half a unit of
    the last digit + 2e-7 of the largest value in the section.
    """
    out = tmp_path / "fabgen.out"
    assert main(["solve", str(model), "--out", str(out)]) == 0
    ours, theirs = read_out(out), read_out(frame3dd_out)
    shape = lambda o: (o.n_nodes, o.n_elements, o.n_load_cases)  # noqa: E731
    assert shape(ours) == shape(theirs)
    assert len(ours.load_cases) == len(theirs.load_cases) == theirs.n_load_cases
    for a, b in zip(ours.load_cases, theirs.load_cases):
        d_tol = 0.5e-6 + 1e-12 + 2e-7 * np.abs(b.displacements).max()
        np.testing.assert_allclose(a.displacements, b.displacements, rtol=0, atol=d_tol, err_msg="node displacements")
        np.testing.assert_array_equal(a.end_nodes, b.end_nodes)
        q_tol = 0.5e-3 + 1e-9 + 2e-7 * np.abs(b.end_forces).max()
        np.testing.assert_allclose(a.end_forces, b.end_forces, rtol=0, atol=q_tol, err_msg="element end forces")
        np.testing.assert_array_equal(a.reactions[:, 0], b.reactions[:, 0])
        r_tol = 0.5e-3 + 1e-9 + 2e-7 * np.abs(b.reactions[:, 1:]).max(initial=0.0)
        np.testing.assert_allclose(a.reactions[:, 1:], b.reactions[:, 1:], rtol=0, atol=r_tol, err_msg="reactions")
        assert a.rms_equilibrium_error < 1e-5  # geometric-stiffness cases stop at the modal tolerance
        assert (a.peak_max is None) == (b.peak_max is None)  # the peak forces are there when dx > 0
        if b.peak_max is not None:
            p_tol = 0.5e-3 + 1e-9 + 2e-7 * max(np.abs(b.peak_max).max(), np.abs(b.peak_min).max())
            np.testing.assert_allclose(a.peak_max, b.peak_max, rtol=0, atol=p_tol, err_msg="peak internal forces")
            np.testing.assert_allclose(a.peak_min, b.peak_min, rtol=0, atol=p_tol, err_msg="peak internal forces")
    assert (ours.modal is None) == (theirs.modal is None)
    if ours.modal is None:
        return
    f_ours, f_theirs = ours.modal.frequencies_hz, theirs.modal.frequencies_hz
    assert f_ours.size == f_theirs.size
    exact = _exact_frequencies(frame3dd_out)
    for i, (a, b) in enumerate(zip(f_ours, f_theirs)):
        if b <= 1e-3:  # rigid-body modes: noise in Frame3DD's output
            assert a < 1e-2
        elif exact is not None:  # Frame3DD's printed modes are off here; compare the exact ones
            assert a == pytest.approx(exact[i], rel=1e-6)
            assert a == pytest.approx(b, rel=1e-4)
        else:
            assert abs(a - b) <= 0.5e-6 + 1e-12 + 2e-7 * b, f"mode {i + 1}: {a} vs {b}"
    assert ours.modal.total_mass == pytest.approx(theirs.modal.total_mass, rel=1e-6)
    assert ours.modal.structural_mass == pytest.approx(theirs.modal.structural_mass, rel=1e-6)
    assert ours.modal.mode_shapes.shape == theirs.modal.mode_shapes.shape
    assert ours.modal.sturm_check.endswith(f"All {f_ours.size} modes were found.")


@pytest.mark.skipif(not REFERENCE.is_dir(), reason=MISSING)
@pytest.mark.parametrize("case", ["exA", "exB", "exE", "exG"])
def test_parser_reads_frame3dd_out_as_expected_json(case):
    """The parser on Frame3DD's own .out gives the values the reference JSON was parsed from."""
    exp = json.loads((REFERENCE / case / "expected.json").read_text())
    got = read_out(REFERENCE / case / exp["output"])
    assert got.n_nodes == exp["n_nodes"] and got.n_elements == exp["n_elements"]
    for a, b in zip(got.load_cases, exp["load_cases"]):
        np.testing.assert_array_equal(a.displacements, np.array(b["displacements"]))
        np.testing.assert_array_equal(a.reactions, np.array(b["reactions"]).reshape(-1, 7))
        assert a.rms_equilibrium_error == b["rms_equilibrium_error"]
    if "modal" in exp:
        np.testing.assert_array_equal(got.modal.frequencies_hz, exp["modal"]["frequencies_hz"])
        np.testing.assert_allclose(got.modal.participation, exp["modal"]["participation_factors_xyz"], rtol=1e-12)
        assert got.modal.sturm_check == exp["modal"]["sturm_check"]


def test_full_precision_round_trip(tmp_path):
    """--out prints results with 17 significant digits: the parser gets the solver's numbers back."""
    path = DATA / "portal_mixed.3dd"
    out = tmp_path / "p.out"
    assert main(["solve", str(path), "--out", str(out)]) == 0
    inp = read_3dd(path)
    results = solve_static(inp.model, inp.cases)
    modal = solve_modal(inp.model, 4, axial_force=results[-1].stiffness_axial_force)
    got = read_out(out)
    for res, lc in zip(results, got.load_cases):
        np.testing.assert_allclose(lc.displacements, res.displacements, rtol=1e-15, atol=1e-300)
        np.testing.assert_allclose(lc.end_forces, res.element_end_forces, rtol=1e-15, atol=1e-300)
        r = res.reactions[lc.reactions[:, 0].astype(int) - 1]
        np.testing.assert_allclose(lc.reactions[:, 1:], r, rtol=1e-15, atol=1e-300)
    np.testing.assert_allclose(got.modal.frequencies_hz, modal.frequencies_hz, rtol=1e-15)
    np.testing.assert_allclose(np.abs(got.modal.mode_shapes), np.abs(modal.mode_shapes), rtol=1e-15, atol=1e-300)


def test_frame3dd_digits_keep_frame3dd_columns(tmp_path):
    """--frame3dd-digits: every result row has Frame3DD's fixed-column width, row for row."""
    out = tmp_path / "p.out"
    assert main(["solve", str(DATA / "portal_mixed.3dd"), "--out", str(out), "--frame3dd-digits"]) == 0
    ours = out.read_text().split("\n")
    theirs = (DATA / "portal_mixed.out").read_text().split("\n")
    start_a = next(i for i, ln in enumerate(ours) if ln.startswith("E L A S T I C"))
    start_b = next(i for i, ln in enumerate(theirs) if ln.startswith("E L A S T I C"))
    a, b = ours[start_a:], theirs[start_b:]
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert len(x.split()) == len(y.split()), (x, y)
        if x[:1] == " " and x.split()[0].isdigit():  # a table row: same fixed columns
            assert len(x) == len(y), (x, y)
        elif not any(c.isdigit() for c in x.replace("D I S P", "")):
            assert x == y  # headers and section titles as Frame3DD writes them
    assert read_out(out).load_cases[0].displacements.shape == (9, 6)


def test_not_an_out_file():
    with pytest.raises(InputFileError, match="not a Frame3DD output file"):
        parse_out("hello\n", source="x.out")
