"""fabgen.solver.sensitivity: every gradient against central finite differences of the solvers.

Two models: a skewed cantilever of rectangular struts (one variable narrower than its thickness,
one wider, one element left alone) and a perturbed 2x2x2 cuboct block with rigid node zones and
zero-length springs between duplicated nodes; each with and without shear deformation. The
finite differences use the public solvers (solve_static, solve_modal, solve_buckling,
strength.element_stress_pa) on with_widths(model, smap, x +- h), h = 1e-6 x.
"""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.analysis.frame import rectangle_section
from fabgen.analysis.strength import (element_stress_pa, fibre_stresses_pa,
                                      rectangle_section_moduli)
from fabgen.lattice import build_block
from fabgen.solver import FrameModel, LoadCase, solve_buckling, solve_modal, solve_static
from fabgen.solver import elements as el
from fabgen.solver.sensitivity import (
    SectionMap, buckling_gradients, fibre_stress_gradients, local_geometric_derivative, local_stiffness_derivative,
    modal_gradients, rectangle_properties, static_gradients, stress_gradients, with_widths)

E, G, RHO = 70e9, 26e9, 1600.0
STEP = 1e-6  # relative to x
#: eigenvalues: the dense solver's round-off is about eps x the largest eigenvalue (1e10 and more
#: for the rotational DOFs), 1e-4 of a 1e-6 difference of the lowest; 1e-4 leaves a truncation
#: error of about 1e-8 instead
EIGEN_STEP = 1e-4
RTOL = 1e-4
NEGLIGIBLE = 1e-6  # of the gradient row's norm


def _sections(width, thickness) -> dict[str, np.ndarray]:
    secs = [rectangle_section(float(w), float(t)) for w, t in zip(width, thickness)]
    out = {k: np.array([s[k] for s in secs]) for k in ("area", "inertia_y", "inertia_z", "torsion_j")}
    out["shear_area_y"] = out["shear_area_z"] = np.array([s["shear_area"] for s in secs])
    return out


def cantilever(shear: bool) -> tuple[FrameModel, SectionMap, np.ndarray]:
    """4 elements along a skewed line, node 0 clamped, the tip propped by a zero-length spring to a
    fixed node (statically indeterminate: the end forces depend on the stiffness); variables:
    elements 0-1 (w < t), 2 (w > t); element 3 keeps its own section."""
    n_el = 4
    direction = np.array([1.0, 0.3, 0.2]) / np.linalg.norm([1.0, 0.3, 0.2])
    nodes = np.linspace(0.0, 0.2, n_el + 1)[:, None] * direction
    elements = np.stack([np.arange(n_el), np.arange(1, n_el + 1)], axis=1)
    thickness = np.array([2.0e-3, 2.2e-3, 1.8e-3, 2.0e-3])
    group = np.array([0, 0, 1, -1])
    x = np.array([1.5e-3, 2.6e-3])
    own_width = np.array([x[0], x[0], x[1], 3.0e-3])
    nodes = np.concatenate([nodes, nodes[-1:]])  # a fixed node under the tip: the prop
    supports = np.zeros((n_el + 2, 6), bool)
    supports[[0, -1]] = True
    model = FrameModel(nodes=nodes, elements=elements, supports=supports, youngs_modulus=E,
                       shear_modulus=G, density=RHO, roll_rad=np.array([0.0, 0.3, -0.2, 0.5]),
                       node_radius=np.array([0.0, 2e-3, 1e-3, 0.0, 0.0, 0.0]), shear_deformation=shear,
                       spring_nodes=[[n_el, n_el + 1]],
                       spring_stiffness=[[2e5, 40.0, 30.0, 0.2, 0.4, 0.3]],
                       **_sections(own_width, thickness))
    return model, SectionMap(group=group, thickness=thickness), x


def lattice(shear: bool) -> tuple[FrameModel, SectionMap, np.ndarray]:
    """A 2x2x2 cuboct block (nodes jittered), base clamped, rigid zones, 3 nodes duplicated and
    joined to their copies by zero-length springs; 3 variables, some elements left alone."""
    rng = np.random.default_rng(7)
    block = build_block(2, pitch_mm=0.0362)
    nodes = np.array(block.nodes) + rng.uniform(-5e-4, 5e-4, (len(block.nodes), 3))
    nodes[:, 2] = np.where(np.array(block.nodes)[:, 2] == 0.0, 0.0, nodes[:, 2])
    elements = np.array(block.struts)
    n0, m = len(nodes), len(elements)
    z = np.array(block.nodes)[:, 2]
    inner = np.flatnonzero((z > 0) & (z < z.max()))[:3]
    copies = n0 + np.arange(inner.size)
    nodes = np.concatenate([nodes, nodes[inner]])
    for node, copy in zip(inner, copies):  # every other element at the node moves to the copy
        at = np.flatnonzero((elements == node).any(axis=1))[::2]
        elements[at] = np.where(elements[at] == node, copy, elements[at])
    springs = np.stack([inner, copies], axis=1)
    stiffness = np.tile([4e6, 3e6, 5e6, 40.0, 30.0, 50.0], (inner.size, 1))
    supports = np.zeros((len(nodes), 6), bool)
    supports[np.flatnonzero(nodes[:, 2] == 0.0)] = True
    thickness = rng.uniform(1.6e-3, 2.4e-3, m)
    group = np.arange(m) % 3
    group[::11] = -1
    x = np.array([1.7e-3, 2.0e-3, 2.5e-3])
    own_width = np.where(group >= 0, x[np.maximum(group, 0)], 2.2e-3)
    model = FrameModel(nodes=nodes, elements=elements, supports=supports, youngs_modulus=E,
                       shear_modulus=G, density=RHO, roll_rad=rng.uniform(-0.5, 0.5, m),
                       node_radius=1.5e-3, spring_nodes=springs, spring_stiffness=stiffness,
                       shear_deformation=shear, **_sections(own_width, thickness))
    return model, SectionMap(group=group, thickness=thickness), x


def _tip_case(model: FrameModel, gravity=(0.0, 0.0, 0.0)) -> LoadCase:
    nodal = np.zeros((model.n_nodes, 6))
    nodal[-2] = [3.0, -2.0, 1.5, 0.05, -0.02, 0.03]
    return LoadCase(nodal=nodal, gravity=gravity)


def _top_case(model: FrameModel, compress: float = 1.0) -> LoadCase:
    rng = np.random.default_rng(3)
    z = model.nodes[:, 2]
    nodal = np.zeros((model.n_nodes, 6))
    top = np.flatnonzero(z > z.max() - 1e-3)
    nodal[top, :3] = rng.uniform(-1.0, 1.0, (top.size, 3))
    nodal[top, 2] -= compress * 5.0
    nodal[top, 3:] = rng.uniform(-0.01, 0.01, (top.size, 3))
    return LoadCase(nodal=nodal)


MODELS = [pytest.param(b, s, id=f"{b.__name__}-shear={s}") for b in (cantilever, lattice)
          for s in (False, True)]


def central_differences(f, x: np.ndarray, step: float = STEP) -> np.ndarray:
    """(k, p) d f / d x by central differences of relative step ``step``, f: (p,) -> (k,)."""
    cols = []
    for j in range(x.size):
        h = step * x[j]
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((np.asarray(f(xp)) - np.asarray(f(xm))) / (2.0 * h))
    return np.stack(cols, axis=1)


def assert_gradient(exact: np.ndarray, fd: np.ndarray) -> float:
    """Every entry above NEGLIGIBLE x its row's norm within RTOL; returns the max relative error."""
    norm = np.linalg.norm(fd, axis=1, keepdims=True)
    big = np.abs(fd) > NEGLIGIBLE * norm
    assert big.any()
    rel = np.abs(exact - fd)[big] / np.abs(fd)[big]
    assert rel.max() < RTOL, f"max relative error {rel.max():.2e}"
    assert np.all(np.abs(exact - fd)[~big] <= 10 * NEGLIGIBLE * np.broadcast_to(norm, fd.shape)[~big])
    return float(rel.max())


def test_rectangle_properties_values_and_derivatives_on_both_sides_of_square():
    t = np.full(4, 2e-3)
    w = np.array([1.0e-3, 1.9e-3, 2.1e-3, 4.0e-3])
    sec, d = rectangle_properties(w, t)
    for i in range(w.size):
        ref = rectangle_section(float(w[i]), float(t[i]))
        assert sec.area[i] == ref["area"] and sec.torsion_j[i] == ref["torsion_j"]
        assert sec.inertia_y[i] == ref["inertia_y"] and sec.inertia_z[i] == ref["inertia_z"]
        assert sec.shear_area[i] == ref["shear_area"]
    h = 1e-9
    up, _ = rectangle_properties(w + h, t)
    down, _ = rectangle_properties(w - h, t)
    for name in ("area", "shear_area", "inertia_y", "inertia_z", "torsion_j"):
        fd = (getattr(up, name) - getattr(down, name)) / (2 * h)
        np.testing.assert_allclose(getattr(d, name), fd, rtol=1e-6)
    _, at_square = rectangle_properties(t, t)  # the kink: the slope for a growing width
    np.testing.assert_allclose(at_square.torsion_j, (1 / 3 - 0.07) * t**3)


@pytest.mark.parametrize("build, shear", MODELS)
def test_element_matrix_derivatives_match_finite_differences(build, shear):
    model, smap, x = build(shear)
    idx = smap.grouped
    _, d = rectangle_properties(x[smap.group[idx]], smap.thickness[idx])
    axial = np.linspace(-3.0, 2.0, idx.size)

    def mats(xx):
        mw = with_widths(model, smap, xx)
        return el.local_stiffness(mw, None, idx), el.local_geometric_stiffness(mw, axial, idx)

    # each element's own variable moves it: difference all variables at once (disjoint groups)
    h = STEP * x
    kp, gp = mats(x + h)
    km, gm = mats(x - h)
    scale = (2.0 * h[smap.group[idx]])[:, None, None]
    mw = with_widths(model, smap, x)
    dk = local_stiffness_derivative(mw, d, idx)
    dg = local_geometric_derivative(mw, axial, d, idx)
    for exact, fd in ((dk, (kp - km) / scale), (dg, (gp - gm) / scale)):
        big = np.abs(fd).max(axis=(1, 2), keepdims=True)
        np.testing.assert_allclose(exact, fd, rtol=1e-5, atol=1e-7 * big.max())


@pytest.mark.parametrize("build, shear", MODELS)
def test_with_widths_at_own_widths_reproduces_the_solvers(build, shear):
    model, smap, x = build(shear)
    same = with_widths(model, smap, x)
    case = _tip_case(model) if build is cantilever else _top_case(model)
    a, b = solve_static(model, case)[0], solve_static(same, case)[0]
    scale = np.abs(a.displacements).max()
    np.testing.assert_allclose(b.displacements, a.displacements, rtol=0, atol=1e-12 * scale)
    ma, mb = solve_modal(model, 4), solve_modal(same, 4)
    np.testing.assert_allclose(mb.frequencies_hz, ma.frequencies_hz, rtol=1e-12)
    values = static_gradients(model, case, smap, x, np.ones((model.n_nodes, 6))).values
    np.testing.assert_allclose(values, [a.displacements.sum()], rtol=1e-10)


@pytest.mark.parametrize("build, shear", MODELS)
def test_static_gradients_match_finite_differences(build, shear):
    model, smap, x = build(shear)
    case = _tip_case(model) if build is cantilever else _top_case(model)
    rng = np.random.default_rng(11)
    weights = rng.standard_normal((3, model.n_nodes, 6))
    weights[0] = 0.0
    weights[0, 3, 1] = 1.0  # one displacement
    weights[1] = case.nodal  # compliance
    result = static_gradients(model, case, smap, x, weights)

    def values(xx):
        u = solve_static(with_widths(model, smap, xx), case)[0].displacements
        return np.einsum("qij,ij->q", weights, u)

    np.testing.assert_allclose(result.values, values(x), rtol=1e-10)
    assert_gradient(result.gradient, central_differences(values, x))
    assert np.all(result.gradient[1] < 0)  # wider struts: stiffer, less compliance


def test_static_gradients_with_gravity_and_prescribed_displacement():
    model, smap, x = lattice(True)
    base = np.flatnonzero(model.supports[:, 2])[:1]
    prescribed = np.zeros((model.n_nodes, 6))
    prescribed[base, 2] = 1e-5
    top = _top_case(model)
    case = LoadCase(nodal=top.nodal, gravity=(0.0, 0.0, -9.81e3), prescribed=prescribed)
    weights = np.random.default_rng(5).standard_normal((2, model.n_nodes, 6))
    result = static_gradients(model, case, smap, x, weights)

    def values(xx):
        u = solve_static(with_widths(model, smap, xx), case)[0].displacements
        return np.einsum("qij,ij->q", weights, u)

    assert_gradient(result.gradient, central_differences(values, x))


@pytest.mark.parametrize("lumped", [False, True])
@pytest.mark.parametrize("build, shear", MODELS)
def test_modal_gradients_match_finite_differences(build, shear, lumped):
    model, smap, x = build(shear)
    n_modes = 4
    result = modal_gradients(model, smap, x, n_modes, lumped=lumped)

    def freqs(xx):
        return solve_modal(with_widths(model, smap, xx), n_modes, lumped=lumped).frequencies_hz

    f = freqs(x)
    assert np.all(np.diff(f) > 1e-3 * f[1:])  # distinct modes
    np.testing.assert_allclose(result.values, f, rtol=1e-12)
    assert_gradient(result.gradient, central_differences(freqs, x, EIGEN_STEP))


@pytest.mark.parametrize("build, shear", MODELS)
def test_stress_gradients_match_finite_differences(build, shear):
    model, smap, x = build(shear)
    case = _tip_case(model) if build is cantilever else _top_case(model)
    chosen = np.arange(model.n_elements) if build is cantilever else np.arange(0, model.n_elements, 5)
    result = stress_gradients(model, case, smap, x, chosen)

    def stresses(xx):
        mw = with_widths(model, smap, xx)
        q = solve_static(mw, case)[0].element_end_forces
        sy, sz = rectangle_section_moduli(mw)
        return element_stress_pa(q, mw.area, sy, sz)[chosen]

    np.testing.assert_allclose(result.values, stresses(x), rtol=1e-10)
    assert_gradient(result.gradient, central_differences(stresses, x))


@pytest.mark.parametrize("build, shear", MODELS)
def test_fibre_stress_gradients_match_finite_differences(build, shear):
    """The tensile and compressive fibre stresses verify checks each against its allowable."""
    model, smap, x = build(shear)
    case = _tip_case(model) if build is cantilever else _top_case(model)
    chosen = np.arange(model.n_elements) if build is cantilever else np.arange(0, model.n_elements, 3)
    tension, compression = fibre_stress_gradients(model, case, smap, x, chosen)

    def stresses(xx, which):
        mw = with_widths(model, smap, xx)
        q = solve_static(mw, case)[0].element_end_forces
        sy, sz = rectangle_section_moduli(mw)
        return fibre_stresses_pa(q, mw.area, sy, sz)[which][chosen]

    for which, result in enumerate((tension, compression)):
        np.testing.assert_allclose(result.values, stresses(x, which), rtol=1e-10)
        assert_gradient(result.gradient, central_differences(lambda xx: stresses(xx, which), x))


@pytest.mark.parametrize("build, shear", MODELS)
def test_buckling_gradients_match_finite_differences(build, shear):
    model, smap, x = build(shear)
    if build is cantilever:
        nodal = np.zeros((model.n_nodes, 6))
        d = model.nodes[-1] / np.linalg.norm(model.nodes[-1])
        nodal[-2, :3] = -10.0 * d + [0.0, 0.5, 0.3]
        case = LoadCase(nodal=nodal)
    else:
        case = _top_case(model, compress=3.0)
    result = buckling_gradients(model, case, smap, x)

    def factor(xx):
        return solve_buckling(with_widths(model, smap, xx), case, n_modes=2).load_factors[:1]

    np.testing.assert_allclose(result.values, factor(x), rtol=1e-10)
    assert_gradient(result.gradient, central_differences(factor, x, EIGEN_STEP))


def test_unsupported_loads_are_refused():
    from fabgen.errors import ModelError

    model, smap, x = cantilever(False)
    case = LoadCase(point_elements=[1], point_loads=[[0.0, 1.0, 0.0, 0.01]])
    with pytest.raises(ModelError, match="point element loads"):
        static_gradients(model, case, smap, x, np.ones((model.n_nodes, 6)))
    with pytest.raises(ModelError, match="geometric_stiffness"):
        static_gradients(model.replace(geometric_stiffness=True), _tip_case(model), smap, x,
                         np.ones((model.n_nodes, 6)))


def test_repeated_frequencies_warn():
    from fabgen.errors import FabgenWarning

    nodes = np.linspace(0.0, 0.2, 4)[:, None] * [1.0, 0.0, 0.0]
    supports = np.zeros((4, 6), bool)
    supports[0] = True
    model = FrameModel(nodes=nodes, elements=[[0, 1], [1, 2], [2, 3]], supports=supports,
                       youngs_modulus=E, shear_modulus=G, density=RHO,
                       **_sections(np.full(3, 2e-3), np.full(3, 2e-3)))
    smap = SectionMap(group=np.zeros(3, np.int64), thickness=np.full(3, 2e-3))
    with pytest.warns(FabgenWarning, match="repeated eigenvalues"):
        modal_gradients(model, smap, np.array([2e-3]), 2)  # square struts: y and z bending alike
