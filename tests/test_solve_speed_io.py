"""The bulk .3dd reader and the one-block writer (issue 26): the same model, the same bytes and
the same first error as reading and writing one number at a time. Not timed."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from conftest import CANTILEVER_3DD

from fabgen.errors import InputFileError
from fabgen.io.frame3dd import ModalSettings, OutputSettings, parse_3dd, read_3dd, write_3dd
from fabgen.solver import FrameModel, LoadCase

REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference"
INPUTS = sorted(REFERENCE.glob("*/*.3dd")) if REFERENCE.is_dir() else []
SHIPPED = sorted((Path(__file__).resolve().parent / "data" / "frame3dd").glob("*.3dd"))

#: floats whose shortest repr is long, signed zero, tiny, huge, subnormal
AWKWARD = np.array([0.1 + 0.2, -0.0, 1e-300, 1.7976931348623157e308 / 1e10, 5e-324, 1 / 3, 12345678.9, 2.0])


def _assert_same_model(a, b) -> None:
    """Every field of two read inputs equal, bit for bit."""
    assert (a.title, a.modal, a.output, a.frame3dd_notes) == (b.title, b.modal, b.output, b.frame3dd_notes)
    for f in fields(a.model):
        if f.init:
            x, y = getattr(a.model, f.name), getattr(b.model, f.name)
            if isinstance(x, np.ndarray):
                assert x.dtype == y.dtype and np.array_equal(x.view(np.uint8), y.view(np.uint8)), f.name
            else:
                assert x == y, f.name
    assert len(a.cases) == len(b.cases)
    for c, d in zip(a.cases, b.cases):
        for f in fields(c):
            x, y = getattr(c, f.name), getattr(d, f.name)
            if isinstance(x, np.ndarray):
                assert x.dtype == y.dtype and np.array_equal(x.view(np.uint8), y.view(np.uint8)), f.name
            else:
                assert x == y, f.name


def _every_table_model():
    """A 4-node model with every table of the format filled, awkward values in each."""
    rng = np.random.default_rng(26)
    nodes = np.array([[0.0, 0.0, 0.0], [1.0, 0.1 + 0.2, 0.0], [2.0, 0.0, 1 / 3], [3.0, 1.0, 1.0]])
    el = np.array([[0, 1], [1, 2], [2, 3], [0, 3]])
    pick = lambda shape: rng.choice(AWKWARD, size=shape)  # noqa: E731
    sup = np.zeros((4, 6), bool)
    sup[0] = True
    sup[3, :3] = True
    model = FrameModel(
        nodes=nodes, elements=el, area=np.abs(pick(4)) + 1.0, shear_area_y=0.5, shear_area_z=0.5,
        torsion_j=1 / 3, inertia_y=0.1 + 0.2, inertia_z=2.0, youngs_modulus=[1e11, 2e11, 1e11, 3e11],
        shear_modulus=4e10, roll_rad=np.radians([0.0, 30.0, -45.0, 1 / 3]), density=7850.0,
        element_extra_mass=[0.0, 0.1 + 0.2, 0.0, 1e-300], supports=sup, node_radius=[0.0, 1e-3, 0.0, 0.0],
        node_mass=[0.0, 1 / 3, 0.0, 2.0], node_inertia=np.abs(pick((4, 3))) * [[0], [1], [0], [1]],
    )  # fmt: skip
    nodal = np.where(rng.random((4, 6)) < 0.7, pick((4, 6)), 0.0) + 0.0  # + 0.0: no -0.0 but ...
    nodal[1] = 0.0
    nodal[1, 0] = -0.0  # a node with only -0.0 loads is not written
    nodal[0, :2] = [-0.0, 1 / 3]  # ... this one
    trap = np.zeros((2, 3, 4))
    trap[:, :, 0], trap[:, :, 1], trap[:, :, 2:] = 0.1, 0.2 + 0.1 + 0.2, pick((2, 3, 2))
    presc = np.zeros((4, 6))
    presc[0, [0, 4]] = [1e-3, -0.0 + 1e-300]
    cases = [
        LoadCase(nodal=nodal, gravity=(0.0, -0.0, -9.81)),
        LoadCase(gravity=(0.1 + 0.2, 0.0, 0.0), uniform_elements=[0, 2], uniform_loads=pick((2, 3)),
                 trapezoid_elements=[1, 3], trapezoid_loads=trap, point_elements=[2],
                 point_loads=[[1.0, -0.0, 1 / 3, 0.5]], temperature_elements=[0, 3],
                 temperature_loads=np.abs(pick((2, 7))), prescribed=presc),
    ]  # fmt: skip
    modal = ModalSettings(n_modes=3, method=1, lumped=True, tol=1e-9, shift=0.1 + 0.2, exaggeration=5.0,
                          animate=(1, 3), pan=1 / 3, condensation_method=1,
                          condensed=((2, 1, 1, 0, 0, 0, 1), (3, 0, 0, 1, 0, 0, 0)), matched_modes=(1, 2, 3, 4))
    return model, cases, modal


def test_every_table_round_trips_bit_for_bit(tmp_path):
    model, cases, modal = _every_table_model()
    first = tmp_path / "first.3dd"
    write_3dd(first, model, cases, modal, "every table", OutputSettings(exaggeration=10.0, dx=0.1 + 0.2))
    a = read_3dd(first)
    again = tmp_path / "again.3dd"
    write_3dd(again, a.model, a.cases, a.modal, a.title, a.output)
    # nodal loads read as a sum over rows (as ever: 0.0 + -0.0 is 0.0); every other -0.0 stays
    assert again.read_bytes() == first.read_bytes().replace(b"1 -0.0 0.333", b"1 0.0 0.333")
    _assert_same_model(a, read_3dd(again))
    for name in ("nodes", "area", "youngs_modulus", "node_mass", "node_inertia", "element_extra_mass"):
        assert np.array_equal(getattr(a.model, name), getattr(model, name)), name
    assert np.array_equal(a.model.supports, model.supports)
    assert np.array_equal(a.cases[0].nodal[0], cases[0].nodal[0])
    for stem in ("uniform", "trapezoid", "point", "temperature"):
        assert np.array_equal(getattr(a.cases[1], f"{stem}_loads"), getattr(cases[1], f"{stem}_loads")), stem
    assert np.array_equal(a.cases[1].prescribed, cases[1].prescribed)
    assert a.modal == modal


def test_each_table_row_is_the_ids_then_the_shortest_repr_of_each_value(tmp_path):
    """The one-block writer writes what formatting one value at a time wrote."""
    model, cases, modal = _every_table_model()
    out = tmp_path / "m.3dd"
    write_3dd(out, model, cases, modal)
    lines = out.read_text().split("\n")
    one = lambda ids, values: " ".join([*map(str, ids), *(repr(float(v)) for v in values)])  # noqa: E731
    for j in range(model.n_nodes):
        assert one([j + 1], [*model.nodes[j], model.node_radius[j]]) in lines
    roll = np.degrees(model.roll_rad)
    for e in range(model.n_elements):
        props = [model.area[e], model.shear_area_y[e], model.shear_area_z[e], model.torsion_j[e],
                 model.inertia_y[e], model.inertia_z[e], model.youngs_modulus[e], model.shear_modulus[e],
                 roll[e], model.density[e]]  # fmt: skip
        assert one([e + 1, *(model.elements[e] + 1)], props) in lines
    assert one([4, 1, 1, 1, 0, 0, 0], []) in lines
    loaded = np.flatnonzero(np.any(cases[0].nodal != 0, axis=1))
    at = lines.index(f"{loaded.size}\t# number of loaded nodes")
    assert 1 not in loaded and lines[at + 1:at + 1 + loaded.size] == [one([j + 1], cases[0].nodal[j]) for j in loaded]
    assert lines[at + 1].startswith("1 -0.0 0.3333333333333333 ")
    t = cases[1].trapezoid_loads[0]
    at = lines.index(one([2], t[0]))
    assert lines[at + 1:at + 3] == ["  " + one([], t[1]), "  " + one([], t[2])]


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem) for p in INPUTS + SHIPPED]
                         or [pytest.param(None, marks=pytest.mark.skip(reason="no reference inputs"))])
def test_reference_inputs_read_back_from_what_the_writer_writes(path, tmp_path):
    a = read_3dd(path)
    out = tmp_path / "m.3dd"
    write_3dd(out, a.model, a.cases, a.modal, a.title, a.output)
    b = read_3dd(out)
    write_3dd(tmp_path / "again.3dd", b.model, b.cases, b.modal, b.title, b.output)
    assert (tmp_path / "again.3dd").read_bytes() == out.read_bytes()
    for name in ("nodes", "elements", "area", "torsion_j", "inertia_y", "youngs_modulus", "supports",
                 "node_radius", "node_mass", "node_inertia", "density", "element_extra_mass"):
        assert np.array_equal(getattr(b.model, name), getattr(a.model, name)), name


# ---------------------------------------------------------------------------------------------
# the reader: line breaks and separators, and which error comes first


@pytest.mark.parametrize("brk", ["\r\n", "\r", "\x0c", "\u2028", "\x85"])
def test_every_line_break_reads_the_same_model_and_line_numbers(brk):
    _assert_same_model(parse_3dd(CANTILEVER_3DD), parse_3dd(CANTILEVER_3DD.replace("\n", brk)))
    bad = CANTILEVER_3DD.replace("100 40 0 1", "100 forty 0 1").replace("\n", brk)
    with pytest.raises(InputFileError, match=r"line 8: expected G of element 1 \(a number\), found 'forty'"):
        parse_3dd(bad, source="bad.3dd")


def test_spreadsheet_separators_and_comments_read_the_same_model():
    csv = '"title",,,\n' + CANTILEVER_3DD.split("\n", 1)[1].replace(" ", ",").replace("# nodes", '"# nodes"')
    _assert_same_model(parse_3dd(CANTILEVER_3DD), parse_3dd(csv))
    comments = CANTILEVER_3DD.replace("1 1 2 1 1 1", "1 1 2#end of row?\n1 1 1")
    assert parse_3dd(comments).model.elements.tolist() == [[0, 1]]


THREE_NODES = CANTILEVER_3DD.replace("2 # nodes\n1 0 0 0 0\n2 1 0 0 0", "3 # nodes\n1 0 0 0 0\n2 1 0 0 0\n3 2 0 0 0")


@pytest.mark.parametrize(
    "old, new, message",
    [  # a node defined twice before a bad number later in the table: the first one read
        ("2 1 0 0 0\n3 2 0 0 0", "1 1 0 0 0\n3 x 0 0 0", r"line 4: node 1 is defined twice"),
        ("2 1 0 0 0\n3 2 0 0 0", "2 1 0 0 x\n2 2 0 0 0", r"line 4: expected rigid radius of node 2 \(a number\)"),
        ("2 1 0 0 0\n3 2 0 0 0", "2 1 0 0 0\n9 2 0 0 0", r"line 5: expected node number in 1..3, found 9"),
        ("2 1 0 0 0\n3 2 0 0 0", "2 1 0 0 0\n3 2 0 0 inf", r"line 5: expected rigid radius of node 3 \(a finite"),
        ("\n1 1 1 1 1 1 1\n", "\n1 1 1 2 1 1 1\n",
         r"line 7: expected reaction flag 3 of node 1 \(0 or 1\) in 0..1, found 2"),
        ("\n1 1 1 1 1 1 1\n", "\n1.5 1 1 1 1 1 1\n",
         r"line 7: expected reaction node number \(an integer\), found '1.5'"),
    ],
)
def test_the_first_error_in_a_table_is_the_one_a_number_by_number_reader_meets(old, new, message):
    assert THREE_NODES.count(old) == 1
    with pytest.raises(InputFileError, match=message):
        parse_3dd(THREE_NODES.replace(old, new), source="bad.3dd")


def test_a_node_listed_twice_in_a_table_that_allows_it():
    """Reactions: either row's flags; nodal loads: the sum; prescribed: the later row."""
    text = THREE_NODES.replace("1\n1 1 1 1 1 1 1", "3\n1 1 1 1 0 0 0\n1 0 0 0 1 1 1\n3 0 0 0 0 0 0")
    text = text.replace("1\n2 0 0 -1 0 0 0", "2\n2 0 0 -1 0 0 0\n2 0 0 -0.5 0 0 1")
    text = text.removesuffix("0\n0\n0\n0\n0\n0\n") + "0\n0\n0\n0\n2\n1 0.5 0 0 0 0 0\n1 0.25 0 0 0 0 0\n0\n"
    inp = parse_3dd(text)
    assert inp.model.supports[0].all() and not inp.model.supports[1:].any()
    assert inp.cases[0].nodal[1].tolist() == [0, 0, -1.5, 0, 0, 1]
    assert inp.cases[0].prescribed[0].tolist() == [0.25, 0, 0, 0, 0, 0]
    assert inp.frame3dd_notes == ("line 9: node 3 is listed with reactions but has none (Frame3DD exit 83)",)


def test_a_prescribed_displacement_at_a_free_dof_names_its_row():
    text = CANTILEVER_3DD.removesuffix("0\n0\n0\n0\n0\n0\n") + "0\n0\n0\n0\n2\n1 1 0 0 0 0 0\n2 0 0 0.1 0 0 0\n0\n"
    with pytest.raises(InputFileError, match="line 20: node 2 DOF 3: displacements can be prescribed only"):
        parse_3dd(text, source="bad.3dd")
    text = text.replace("2 0 0 0.1 0 0 0", "2 0 0 0.1 0 0 zero")
    with pytest.raises(InputFileError, match=r"line 20: expected prescribed displacement in load case 1 \(a number"):
        parse_3dd(text, source="bad.3dd")
