"""Frame3DD reference cases through the .3dd reader and the solver, against Frame3DD.

Two sets: ``../shared/reference`` (skipped, with the reason shown, when that checkout is absent)
and the small set the project ships in ``tests/data/frame3dd`` (always run).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fabgen.io.frame3dd import read_3dd
from fabgen.io.frame3dd_out import read_out
from fabgen.solver import solve_modal, solve_static

from .conftest import REFERENCE

DATA = Path(__file__).resolve().parents[1] / "data" / "frame3dd"
MISSING = f"../shared/reference not found at {REFERENCE}: the shared Frame3DD reference cases are not checked"
CASES = sorted(p.name for p in REFERENCE.iterdir() if (p / "expected.json").is_file()) if REFERENCE.is_dir() else []
EXAMPLES = {"exA", "exB", "exD", "exE", "exG"}


def _shared(cases):
    return cases or [pytest.param(None, marks=pytest.mark.skip(reason=MISSING))]


def _solve(inp):
    results = solve_static(inp.model, inp.cases)
    modal = None
    if inp.modal.n_modes:
        m = inp.modal
        modal = solve_modal(
            inp.model, m.n_modes, lumped=m.lumped, shift=m.shift, axial_force=results[-1].stiffness_axial_force
        )
    return results, modal


@pytest.mark.parametrize("case", _shared(CASES))
def test_reference_case(case):
    exp = json.loads((REFERENCE / case / "expected.json").read_text())
    inp = read_3dd(REFERENCE / case / exp["input"])
    results, modal = _solve(inp)
    assert inp.model.n_nodes == exp["n_nodes"] and inp.model.n_elements == exp["n_elements"]
    assert len(results) == len(exp["load_cases"])
    example = case in EXAMPLES
    for res, lc in zip(results, exp["load_cases"]):
        d_exp = np.array(lc["displacements"])
        r_exp = np.array(lc["reactions"]).reshape(-1, 7)
        r_got = res.reactions[r_exp[:, 0].astype(int) - 1]
        if example:  # printed %.6f (displacements) and %.3f (reactions): one unit of the last digit
            np.testing.assert_allclose(res.displacements, d_exp, rtol=0, atol=1.0e-6 + 1e-12)
            np.testing.assert_allclose(r_got, r_exp[:, 1:], rtol=0, atol=1.0e-3 + 1e-9)
        else:
            np.testing.assert_allclose(res.displacements, d_exp, rtol=1e-6, atol=1e-6 * np.abs(d_exp).max())
            np.testing.assert_allclose(r_got, r_exp[:, 1:], rtol=1e-6, atol=1e-6 * np.abs(r_exp[:, 1:]).max())
    if modal is None:
        assert "modal" not in exp
        return
    # Where Frame3DD's printed modes are off (its modal step leaves restrained DOFs coupled to the
    # free DOFs numbered before them, FRAME3DD_NOTES.md), frequencies_hz_exact holds the exact
    # free-DOF answer of the same Frame3DD with the whole restrained row and column zeroed.
    exact = "frequencies_hz_exact" in exp["modal"]
    f_exp = np.array(exp["modal"]["frequencies_hz_exact" if exact else "frequencies_hz"])
    f_got = modal.frequencies_hz[: f_exp.size]
    assert f_got.size == f_exp.size
    for i, (a, b) in enumerate(zip(f_got, f_exp)):
        if b <= 1e-3:  # rigid-body modes: numerical noise in Frame3DD's output
            assert a < 1e-2
        elif exact or not example:
            assert a == pytest.approx(b, rel=1e-6), f"{case} mode {i + 1}: {a} vs {b}"
        else:  # printed %f: last digit, or Frame3DD's own rebuild-to-rebuild spread (<= 8.7e-8)
            assert abs(a - b) <= max(1.0e-6 + 1e-12, 2e-7 * b), f"{case} mode {i + 1}: {a} vs {b}"


def test_reference_found():
    if not REFERENCE.is_dir():
        pytest.skip(MISSING)
    assert {"exA", "exB", "exD", "exE", "exG", "cuboct_cantilever_n2"} <= set(CASES)
    assert "frequencies_hz_exact" in json.loads((REFERENCE / "exB" / "expected.json").read_text())["modal"]


def test_shipped_lattice_cantilever():
    """tests/data: the 2x2x2 cuboct cantilever against Frame3DD's 7-digit values (loads x 1e6)."""
    exp = json.loads((DATA / "cuboct_cantilever_n2.json").read_text())
    inp = read_3dd(DATA / exp["input"])
    (res,), _ = _solve(inp)
    d_exp = np.array(exp["load_cases"][0]["displacements"])
    r_exp = np.array(exp["load_cases"][0]["reactions"])
    np.testing.assert_allclose(res.displacements, d_exp, rtol=1e-6, atol=1e-6 * np.abs(d_exp).max())
    r_got = res.reactions[r_exp[:, 0].astype(int) - 1]
    np.testing.assert_allclose(r_got, r_exp[:, 1:], rtol=1e-6, atol=1e-6 * np.abs(r_exp[:, 1:]).max())
    assert r_got[:, 2].sum() == pytest.approx(1.0, rel=1e-12)  # the supports carry the 1 N tip load


def test_shipped_portal_every_load_type():
    """tests/data: shear + geometric stiffness, every load type, modes, against Frame3DD's .out.

    Frame3DD prints 6 decimals (mm, rad), 3 (N, N mm) and %f Hz; it keeps section properties as
    32-bit floats, so forces of ~6e5 N mm differ by up to 4e-8 relative: atol + 1e-7 of the peak.
    """
    inp = read_3dd(DATA / "portal_mixed.3dd")
    ref = read_out(DATA / "portal_mixed.out")
    results, modal = _solve(inp)
    assert len(results) == len(ref.load_cases) == 2
    for res, lc in zip(results, ref.load_cases):
        d, q = res.displacements, res.element_end_forces
        np.testing.assert_allclose(d, lc.displacements, rtol=0, atol=0.5e-6 + 1e-7 * np.abs(d).max())
        np.testing.assert_allclose(q, lc.end_forces, rtol=0, atol=0.5e-3 + 1e-7 * np.abs(q).max())
        r = res.reactions[lc.reactions[:, 0].astype(int) - 1]
        np.testing.assert_allclose(r, lc.reactions[:, 1:], rtol=0, atol=0.5e-3 + 1e-7 * np.abs(r).max())
    np.testing.assert_allclose(modal.frequencies_hz, ref.modal.frequencies_hz, rtol=1e-7, atol=0.5e-6)
    assert modal.total_mass == pytest.approx(ref.modal.total_mass, rel=1e-6)
