"""The .3dd reader and writer: every reference input reads, round-trips, and bad files name the line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import CANTILEVER_3DD

from fabgen.errors import InputFileError
from fabgen.io.frame3dd import parse_3dd, read_3dd, write_3dd
from fabgen.solver import solve_static

REFERENCE = Path(__file__).resolve().parents[2].parent / "shared" / "reference"
MISSING = f"../shared/reference not found at {REFERENCE}: Frame3DD reference inputs not round-tripped"
INPUTS = sorted(REFERENCE.glob("*/*.3dd")) if REFERENCE.is_dir() else []
SHIPPED = sorted((Path(__file__).resolve().parents[1] / "data" / "frame3dd").glob("*.3dd"))


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, id=p.stem) for p in SHIPPED]
    + ([pytest.param(p, id=p.parent.name) for p in INPUTS]
       or [pytest.param(None, marks=pytest.mark.skip(reason=MISSING))]),
)
def test_round_trip(path, tmp_path):
    a = read_3dd(path)
    out = tmp_path / "model.3dd"
    write_3dd(out, a.model, a.cases, a.modal, a.title, a.output)
    b = read_3dd(out)
    assert b.title == a.title and b.modal == a.modal and b.output == a.output
    for name in ("nodes", "elements", "area", "torsion_j", "inertia_y", "youngs_modulus", "supports",
                 "node_radius", "node_mass", "node_inertia", "density"):  # fmt: skip
        np.testing.assert_array_equal(getattr(b.model, name), getattr(a.model, name))
    np.testing.assert_allclose(b.model.roll_rad, a.model.roll_rad, rtol=1e-15, atol=1e-15)
    ra, rb = solve_static(a.model, a.cases), solve_static(b.model, b.cases)
    for x, y in zip(ra, rb):
        np.testing.assert_allclose(y.displacements, x.displacements, rtol=1e-12, atol=1e-300)


@pytest.mark.skipif(not REFERENCE.is_dir(), reason=MISSING)
def test_reads_exB_loads():
    inp = read_3dd(REFERENCE / "exB" / "exB.3dd")
    assert len(inp.cases) == 3 and inp.modal.n_modes == 6 and inp.model.geometric_stiffness
    c2 = inp.cases[1]
    assert list(c2.uniform_elements) == [1, 0]
    np.testing.assert_array_equal(c2.trapezoid_loads[0, 2], [80, 830, -0.05, 0.07])
    assert inp.model.node_mass[0] == 0.1


GOOD = CANTILEVER_3DD


def test_good_minimal_file():
    inp = parse_3dd(GOOD)
    assert inp.model.n_nodes == 2 and inp.cases[0].nodal[1, 2] == -1


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("1 1 2 1 1 1 1 1 1 100 40 0 1", "1 1 2 1 1 1 1 1 1 100 forty 0 1", r"line 8: expected G of element 1"),
        ("1 1 2 1 1 1 1 1 1 100 40 0 1", "1 1 3 1 1 1 1 1 1 100 40 0 1", r"line 8: expected node N2 of element 1 in 1..2"),
        ("2 0 0 -1 0 0 0\n", "2 0 0 -1\n", r"expected number of uniform loads in load case 1 \(an integer\), found '-1'|line"),
        ("1 1 2 1 1 1 1 1 1 100 40 0 1", "1 1 2 1 0 1 1 1 1 100 40 0 1", None),
    ],
)
def test_malformed_files_give_line_numbers(old, new, message):
    text = GOOD.replace(old, new)
    if message is None:  # a zero shear area is fine without shear deformation
        parse_3dd(text)
        return
    with pytest.raises(InputFileError, match=message):
        parse_3dd(text, source="bad.3dd")


def test_truncated_file():
    text = "\n".join(GOOD.splitlines()[:8])
    with pytest.raises(InputFileError, match="unexpected end of file, expected shear flag"):
        parse_3dd(text)


def test_bad_model_in_file_names_element():
    with pytest.raises(InputFileError, match="element 1: area must be positive"):
        parse_3dd(GOOD.replace("1 1 2 1 1 1 1 1 1 100 40 0 1", "1 1 2 0 1 1 1 1 1 100 40 0 1"))


# ---------------------------------------------------------------------------------------------
# counts against the rows present (issue 10 item 9) and what Frame3DD refuses (item 13)

from fabgen.io.frame3dd import frame3dd_refusals  # noqa: E402


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("2 # nodes", "1e300 # nodes", r"line 2: number of nodes is 1e300, but only \d+ numbers follow"),
        ("2 # nodes", "2000000000 # nodes", r"line 2: number of nodes is 2000000000, but only"),
        ("\n1\n1 1 2", "\n2000000000\n1 1 2", r"line 7: number of frame elements is 2000000000, but only"),
        ("\n1\n2 0 0 -1", "\n999999\n2 0 0 -1", r"number of loaded nodes in load case 1 in 0..2, found 999999"),
    ],
)
def test_counts_are_checked_before_allocating(old, new, message):
    with pytest.raises(InputFileError, match=message):
        parse_3dd(GOOD.replace(old, new), source="huge.3dd")


def test_modes_above_the_free_dofs_name_the_line():
    text = GOOD.rstrip("\n").rsplit("\n", 1)[0] + "\n7\n1\n0\n1e-9\n0\n1\n0\n0\n0\n0\n0\n"
    with pytest.raises(InputFileError, match=r"line 19: 7 dynamic modes asked for, but the model has only 6 free DOFs"):
        parse_3dd(text)


def test_a_good_file_has_no_frame3dd_refusals():
    assert frame3dd_refusals(parse_3dd(GOOD)) == []


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("100 40 0 1", "100 40 0 0", "element 1: density 0 (Frame3DD needs a positive density: exit 59)"),
        ("1 1 2 1 1 1", "1 1 2 1 -1 1", "element 1: a shear area < 0 (Frame3DD exit 53)"),
        ("1 1 2 1 1 1", "1 1 2 1e-50 1 1", "element 1: Ax is 0 or infinite as a 32-bit float"),
        ("100 40 0 1", "1e39 40 0 1",
         "element 1: E is 0 or infinite as a 32-bit float, as Frame3DD stores it (Frame3DD exit 58)"),
        ("0 0 1 1 -1", "0 0 1 1 0", "dx = 0: Frame3DD needs dx > 0 or -1 (exit 74)"),
        ("0 0 1 1 -1", "0 0 -1 1 -1", "static exaggeration -1 < 0 (Frame3DD exit 73)"),
        ("2 # nodes\n1 0 0 0 0\n2 1 0 0 0\n1\n1 1 1 1 1 1 1",
         "3 # nodes\n1 0 0 0 0\n2 1 0 0 0\n3 2 0 0 0\n2\n1 1 1 1 1 1 1\n3 0 0 0 0 0 0",
         "line 8: node 3 is listed with reactions but has none (Frame3DD exit 83)"),
    ],
)
def test_frame3dd_refusals_name_the_check(old, new, message):
    assert GOOD.count(old) == 1
    found = frame3dd_refusals(parse_3dd(GOOD.replace(old, new)))
    assert any(message in f for f in found), found


def test_unconnected_node_and_no_load_case_are_refusals():
    text = GOOD.replace("2 # nodes\n1 0 0 0 0\n2 1 0 0 0", "3 # nodes\n1 0 0 0 0\n2 1 0 0 0\n3 5 0 0 0")
    text = text.split("\n1\n0 0 0\n")[0] + "\n0\n0\n"  # no load case, no modes
    found = frame3dd_refusals(parse_3dd(text))
    assert "node 3: not connected to any element (Frame3DD exit 42)" in found
    assert "no static load cases (Frame3DD needs at least 1: its exit 101)" in found


def test_wing_frame_writes_a_3dd_frame3dd_accepts(tmp_path):
    """The tube's bearing and tip-cap spokes used to have density 0: Frame3DD refused wing.3dd
    (exit 59). They now carry SPOKE_DENSITY_KG_M3, a token mass (< 1e-8 of the struts' and tube's)."""
    from dataclasses import replace

    from fabgen.analysis.frame import SPOKE_DENSITY_KG_M3, ElementKind, wing_frame
    from fabgen.io.frame3dd import ModalSettings
    from fabgen.pipeline import wing_from_spec
    from fabgen.solver import LoadCase
    from fabgen.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[2] / "templates" / "dmw-2017.toml")
    spec = replace(spec, wing=replace(spec.wing, half_span_mm=None, half_span_cells=3))
    frame = wing_frame(wing_from_spec(spec))
    m = frame.model
    spokes = np.isin(frame.kind, [ElementKind.BEARING_SPOKE, ElementKind.CAP_SPOKE])
    assert spokes.any() and np.all(m.density[spokes] == SPOKE_DENSITY_KG_M3) and SPOKE_DENSITY_KG_M3 > 0
    spoke_mass = float(np.sum((m.density * m.area * m.lengths)[spokes]))
    assert spoke_mass < 1e-8 * float(np.sum(m.density * m.area * m.lengths))
    supports = np.zeros((m.n_nodes, 6), bool)
    supports[frame.root_nodes] = True
    model = m.replace(supports=supports)
    out = tmp_path / "wing.3dd"
    write_3dd(out, model, [LoadCase(nodal=np.zeros((m.n_nodes, 6)))], ModalSettings(n_modes=2))
    assert frame3dd_refusals(read_3dd(out)) == []
