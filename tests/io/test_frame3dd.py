"""The .3dd reader and writer: every reference input reads, round-trips, and bad files name the line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import InputFileError
from fabgen.io.frame3dd import parse_3dd, read_3dd, write_3dd
from fabgen.solver import solve_static

REFERENCE = Path(__file__).resolve().parents[2].parent / "shared" / "reference"
INPUTS = sorted(REFERENCE.glob("*/*.3dd")) if REFERENCE.is_dir() else []


@pytest.mark.parametrize("path", INPUTS, ids=lambda p: p.parent.name)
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


def test_reads_exB_loads():
    inp = read_3dd(REFERENCE / "exB" / "exB.3dd")
    assert len(inp.cases) == 3 and inp.modal.n_modes == 6 and inp.model.geometric_stiffness
    c2 = inp.cases[1]
    assert list(c2.uniform_elements) == [1, 0]
    np.testing.assert_array_equal(c2.trapezoid_loads[0, 2], [80, 830, -0.05, 0.07])
    assert inp.model.node_mass[0] == 0.1


GOOD = """title
2 # nodes
1 0 0 0 0
2 1 0 0 0
1
1 1 1 1 1 1 1
1
1 1 2 1 1 1 1 1 1 100 40 0 1
0 0 1 1 -1
1
0 0 0
1
2 0 0 -1 0 0 0
0
0
0
0
0
0
"""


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
