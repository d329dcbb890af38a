"""Analytical beam checks, property tests, and clear errors for bad models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabgen.errors import ModelError, UnstableStructureError
from fabgen.solver import FrameModel, LoadCase, solve_buckling, solve_modal, solve_static
from fabgen.solver.assemble import DofMap, assemble

from .conftest import straight_beam


def _tip(model, load):
    f = np.zeros((model.n_nodes, 6))
    f[-1] = load
    return LoadCase(nodal=f)


@pytest.mark.parametrize("backend", ["auto", "splu", "amg"])
def test_cantilever_tip_deflection(backend):
    m = straight_beam(8, 2.0)
    p = -150.0
    r = solve_static(m, [_tip(m, [0, 0, p, 0, 0, 0]), _tip(m, [0, p, 0, 0, 0, 0])], backend=backend)
    exact_z = p * 2.0**3 / (3 * 70e9 * 1e-7)
    exact_y = p * 2.0**3 / (3 * 70e9 * 1.2e-7)
    assert r[0].displacements[-1, 2] == pytest.approx(exact_z, rel=1e-8)
    assert r[1].displacements[-1, 1] == pytest.approx(exact_y, rel=1e-8)
    assert r[0].reactions[0, 2] == pytest.approx(-p, rel=1e-9)  # the support pushes back
    assert r[0].reactions[0, 4] == pytest.approx(p * 2.0, rel=1e-9)  # balances (L, 0, 0) × (0, 0, P)


def test_cantilever_with_shear_deformation():
    m = straight_beam(5, 0.5, shear=True)
    p = 1000.0
    r = solve_static(m, [_tip(m, [0, 0, p, 0, 0, 0])])[0]
    exact = p * 0.5**3 / (3 * 70e9 * 1e-7) + p * 0.5 / (26e9 * 8e-4)
    assert r.displacements[-1, 2] == pytest.approx(exact, rel=1e-9)


def test_torsion():
    m = straight_beam(4, 1.5)
    t = 40.0
    r = solve_static(m, [_tip(m, [0, 0, 0, t, 0, 0])])[0]
    assert r.displacements[-1, 3] == pytest.approx(t * 1.5 / (26e9 * 2e-7), rel=1e-10)


@pytest.mark.parametrize("lumped", [False])
def test_cantilever_frequencies(lumped):
    L = 1.0
    m = straight_beam(60, L, inertia_y=1e-8, inertia_z=1e-8, torsion_j=2e-8)
    modal = solve_modal(m, 8, lumped=lumped)
    ei, mu = 70e9 * 1e-8, 2700.0 * 1e-3
    beta = np.array([1.875104, 4.694091, 7.854757])
    exact = beta**2 / (2 * np.pi * L**2) * np.sqrt(ei / mu)
    bending = np.sort(modal.frequencies_hz)[[0, 2, 4]]  # each bending frequency twice (y and z)
    # rotatory inertia (included, as Frame3DD does) lowers the Euler-Bernoulli values slightly
    np.testing.assert_allclose(bending, exact, rtol=1e-3)
    np.testing.assert_allclose(np.sort(modal.frequencies_hz)[[1, 3, 5]], exact, rtol=1e-3)


def test_euler_buckling_pinned_column():
    n, L = 20, 3.0
    nodes = np.zeros((n + 1, 3))
    nodes[:, 0] = np.linspace(0, L, n + 1)
    sup = np.zeros((n + 1, 6), dtype=bool)
    sup[0, [0, 1, 2, 3]] = True
    sup[-1, [1, 2]] = True
    m = FrameModel(nodes=nodes, elements=np.c_[np.arange(n), np.arange(1, n + 1)], supports=sup, area=1e-3,
                   torsion_j=2e-7, inertia_y=1e-7, inertia_z=2e-7, youngs_modulus=200e9, shear_modulus=80e9)  # fmt: skip
    f = np.zeros((n + 1, 6))
    f[-1, 0] = -1000.0
    b = solve_buckling(m, LoadCase(nodal=f), n_modes=3)
    p_cr = np.pi**2 * 200e9 * 1e-7 / L**2
    assert b.load_factors[0] * 1000.0 == pytest.approx(p_cr, rel=5e-3)


def test_geometric_stiffness_softens_compressed_column():
    m = straight_beam(10, 2.0)
    f = np.zeros((11, 6))
    f[-1] = [-2000.0, 0, 10.0, 0, 0, 0]
    lin = solve_static(m, [LoadCase(nodal=f)])[0]
    geo = solve_static(m.replace(geometric_stiffness=True), [LoadCase(nodal=f)])[0]
    assert abs(geo.displacements[-1, 2]) > abs(lin.displacements[-1, 2])
    assert geo.iterations > 0


def test_mechanism_names_free_dofs():
    m = straight_beam(3, 1.0)
    free = m.replace(supports=np.zeros((4, 6), dtype=bool))
    with pytest.raises(UnstableStructureError, match=r"node 1 \(Dx"):
        solve_static(free, [_tip(free, [0, 0, 1.0, 0, 0, 0])])


def test_unconnected_node_is_unstable():
    m = straight_beam(3, 1.0)
    nodes = np.vstack([m.nodes, [[5.0, 5.0, 5.0]]])
    m2 = straight_beam(3, 1.0).replace(nodes=nodes, supports=np.vstack([m.supports, np.zeros((1, 6), bool)]),
                                       node_radius=0.0, node_mass=0.0, node_inertia=0.0)
    with pytest.raises(UnstableStructureError, match="node 5"):
        solve_static(m2, [_tip(m2, [0, 0, 1.0, 0, 0, 0])])


def test_pin_jointed_mechanism():
    # a truss-like model without rotational stiffness at one end is caught by the diagnosis
    m = straight_beam(2, 1.0)
    sup = np.zeros((3, 6), dtype=bool)
    sup[0, :3] = True  # pinned only: free rotation of the whole beam
    m2 = m.replace(supports=sup)
    with pytest.raises(UnstableStructureError, match="free DOFs"):
        solve_static(m2, [_tip(m2, [0, 0, 1.0, 0, 0, 0])])


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(elements=np.array([[0, 1], [1, 1]])), "element 2 connects node 2 to itself"),
        (dict(elements=np.array([[0, 1], [1, 7]])), "element 2 references undefined node 8"),
        (dict(area=np.array([1e-3, 0.0])), "element 2: area must be positive"),
        (dict(inertia_y=-1.0), "element 1: inertia_y must be positive"),
        (dict(nodes=np.array([[0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]])), "element 2 has zero length"),
    ],
)
def test_bad_models_name_the_element(change, message):
    base = dict(nodes=np.array([[0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]), elements=np.array([[0, 1], [1, 2]]),
                supports=np.array([[1] * 6, [0] * 6, [0] * 6], bool), area=1e-3, torsion_j=1e-7, inertia_y=1e-7,
                inertia_z=1e-7, youngs_modulus=1e9, shear_modulus=4e8)  # fmt: skip
    base.update(change)
    with pytest.raises(ModelError, match=message):
        FrameModel(**base)


def _random_frame(seed: int, n: int = 7):
    rng = np.random.default_rng(seed)
    nodes = rng.uniform(-1, 1, (n, 3))
    el = [(i, i + 1) for i in range(n - 1)] + [(i, i + 2) for i in range(n - 2)]
    el = np.array(el)
    m = len(el)
    return dict(nodes=nodes, elements=el, area=rng.uniform(1e-4, 2e-4, m), torsion_j=rng.uniform(1e-8, 2e-8, m),
                inertia_y=rng.uniform(1e-8, 2e-8, m), inertia_z=rng.uniform(1e-8, 2e-8, m),
                shear_area_y=rng.uniform(5e-5, 1e-4, m), shear_area_z=rng.uniform(5e-5, 1e-4, m),
                youngs_modulus=70e9, shear_modulus=27e9, density=2700.0,
                roll_rad=rng.uniform(0, np.pi, m))  # fmt: skip


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_stiffness_symmetric_and_free_free_six_zero_modes(seed, shear):
    kw = _random_frame(seed)
    model = FrameModel(**kw, supports=np.zeros((kw["nodes"].shape[0], 6), bool), shear_deformation=shear)
    k, _ = assemble(model, DofMap.of(model))
    kd = k.toarray()
    assert np.allclose(kd, kd.T, rtol=0, atol=1e-9 * np.abs(kd).max())
    modal = solve_modal(model, 10)
    lam = modal.eigenvalues
    scale = lam[6:].min()
    assert np.all(np.abs(lam[:6]) < 1e-6 * scale)
    assert lam[6] > 1e-3 * scale


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.permutations(list(range(7))), st.lists(st.booleans(), min_size=11, max_size=11))
def test_independent_of_numbering_and_direction(seed, perm, flips):
    kw = _random_frame(seed)
    n = kw["nodes"].shape[0]
    sup = np.zeros((n, 6), bool)
    sup[0] = sup[1] = True
    f = np.zeros((n, 6))
    f[-1] = [1.0, -2.0, 3.0, 0.1, 0.0, -0.2]
    base = solve_static(FrameModel(**kw, supports=sup), [LoadCase(nodal=f)])[0]
    perm = np.array(perm)  # new index of old node i is inv[i]
    inv = np.argsort(perm)
    el = inv[kw["elements"]]
    flips = np.array(flips)
    el[flips] = el[flips][:, ::-1]
    kw2 = dict(kw, nodes=kw["nodes"][perm], elements=el)
    other = solve_static(FrameModel(**kw2, supports=sup[perm]), [LoadCase(nodal=f[perm])])[0]
    # element direction flips change the roll reference only for roll = 0 symmetric sections; use Iy=Iz-free check:
    scale = np.abs(base.displacements).max()
    if not flips.any():
        np.testing.assert_allclose(other.displacements, base.displacements[perm], atol=1e-9 * scale)
    sym = FrameModel(**dict(kw2, inertia_z=kw2["inertia_y"], shear_area_z=kw2["shear_area_y"]), supports=sup[perm])
    sym0 = FrameModel(**dict(kw, inertia_z=kw["inertia_y"], shear_area_z=kw["shear_area_y"]), supports=sup)
    a = solve_static(sym0, [LoadCase(nodal=f)])[0].displacements
    b = solve_static(sym, [LoadCase(nodal=f[perm])])[0].displacements
    np.testing.assert_allclose(b, a[perm], atol=1e-9 * np.abs(a).max())
