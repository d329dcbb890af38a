"""The cuboct/Kelvin transition rule and the heterogeneous brick study (paper Figs. 6-8)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import UnstableStructureError
from fabgen.lattice import Family, build_lattice
from fabgen.lattice.cells import GRID
from fabgen.lattice.interface import component_count, kelvin_faces, join_kelvin
from fabgen.solver import solve_static

import bricks  # verify/bricks.py (verify/ is on the test path: pyproject pythonpath)

P = 36.2


def two_cells(axis: int, cuboct_first: bool):
    shape = [1, 1, 1]
    shape[axis] = 2
    labels = np.array([1, 2] if cuboct_first else [2, 1]).reshape(shape)
    return build_lattice(labels, ["cuboct", "kelvin"], P)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("cuboct_first", [True, False])
def test_join_two_cells_adds_four_quarter_pitch_struts(axis, cuboct_first):
    lat = two_cells(axis, cuboct_first)
    assert component_count(lat) == 2  # the two cells share no node
    joined = join_kelvin(lat)
    assert joined.n_struts == lat.n_struts + 4
    assert joined.n_nodes == lat.n_nodes and np.array_equal(joined.nodes, lat.nodes)
    assert component_count(joined) == 1
    old = {tuple(s) for s in lat.struts.tolist()}
    new = np.array([i for i, s in enumerate(joined.struts.tolist()) if tuple(s) not in old])
    assert len(new) == 4
    np.testing.assert_allclose(joined.strut_lengths()[new], P / 4)
    cub_cell = int(np.flatnonzero(lat.cell_type == 0)[0])
    assert np.all(joined.strut_cell[new] == cub_cell)
    assert np.all(joined.strut_cell_type[new] == 0)
    assert np.all(joined.strut_family[new] == Family.NONE)
    # one end at the shared face centre, all in the face plane
    ends = joined.node_grid[joined.struts[new]]  # (4, 2, 3)
    assert np.all(ends[:, :, axis] == GRID)  # the face between cells 0 and 1
    # build.py's conventions: first < second, sorted, unique
    key = joined.struts[:, 0] * joined.n_nodes + joined.struts[:, 1]
    assert np.all(joined.struts[:, 0] < joined.struts[:, 1]) and np.all(np.diff(key) > 0)
    assert join_kelvin(joined).n_struts == joined.n_struts  # idempotent


def test_single_type_lattices_are_unchanged():
    for cell in ("cuboct", "kelvin"):
        lat = build_lattice(np.ones((2, 2, 1), int), [cell], P)
        assert join_kelvin(lat) is lat


def test_faces_of_a_mixed_brick():
    labels = bricks.strip_labels(6, 4, 2, 2)
    lat = build_lattice(labels, ["cuboct", "kelvin"], P)
    centre, axis, owner = kelvin_faces(lat)
    assert len(centre) == 2 * 6 * 2 and np.all(axis == 1)  # two strip sides, 6 x 2 faces each
    assert np.all(lat.cell_type[owner] == 0)
    joined = join_kelvin(lat)
    assert joined.n_struts - lat.n_struts == 4 * len(centre)
    assert component_count(lat) == 3 and component_count(joined) == 1


@pytest.mark.parametrize("case_of", [bricks.bend_case, bricks.torsion_case])
def test_joined_brick_is_not_a_mechanism(case_of):
    spec = bricks.BrickSpec(n_long=4, n_wide=4, n_tall=2)
    joined = bricks.brick_lattice(spec, 2)
    supports, case, _ = case_of(joined, spec)
    res = solve_static(bricks.frame_model(joined, spec, supports), case)[0]
    assert res.residual < 1e-8 and np.all(np.isfinite(res.displacements))


def test_unjoined_brick_is_a_mechanism_under_the_bend_supports():
    spec = bricks.BrickSpec(n_long=4, n_wide=4, n_tall=2)
    raw = build_lattice(bricks.strip_labels(4, 4, 2, 2), ["cuboct", "kelvin"], spec.pitch_mm)
    supports, case, _ = bricks.bend_case(raw, spec)  # the strip gets no Dx, Dy restraint
    with pytest.raises(UnstableStructureError):
        solve_static(bricks.frame_model(raw, spec, supports), case)


def test_load_cases_apply_the_intended_totals():
    spec = bricks.BrickSpec(n_long=6, n_wide=4, n_tall=2)
    lat = bricks.brick_lattice(spec, 2)
    _, case, loaded = bricks.torsion_case(lat, spec)
    d = bricks.axis_offsets(lat, spec, loaded)
    f = case.nodal[loaded]
    torque = d[:, 0] * f[:, 2] - d[:, 1] * f[:, 1]
    np.testing.assert_allclose(torque, spec.torque_nm / len(loaded))  # equal share per node
    np.testing.assert_allclose(case.nodal[:, :2].sum(axis=0), 0.0, atol=1e-12)  # a pure couple
    supports, case, loaded = bricks.bend_case(lat, spec)
    assert case.nodal[:, 2].sum() == pytest.approx(-spec.bend_force_n)
    assert np.all(lat.node_grid[loaded, 0] == GRID * spec.n_long // 2)
    assert supports[:, 0].sum() == 2 and supports[:, 1].sum() == 1  # minimal rigid-body restraint


def test_torsion_falls_faster_than_bending():
    """The paper's claim (Fig. 8): narrowing the cuboct strip costs more torsional than bending
    stiffness, both normalised to the all-cuboct brick."""
    spec = bricks.BrickSpec(n_long=6, n_wide=4, n_tall=2)
    results = {k: bricks.run_brick(spec, k)[0] for k in (0, 2, 4)}
    ref = results[4]
    for k in (0, 2):
        bend = results[k].bend_modulus_pa / ref.bend_modulus_pa
        tors = results[k].torsion_stiffness_nm_per_rad / ref.torsion_stiffness_nm_per_rad
        assert 0 < tors < bend < 1
    assert results[0].cuboct_fraction == 0 and results[2].cuboct_fraction == 0.5
    assert results[2].n_connectors == 4 * 2 * 6 * 2
