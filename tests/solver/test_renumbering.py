"""Renumbering with real random permutations: the same frame with its nodes and elements in another
order, and some elements running the other way, gives the same answers, permuted.

An element n1 -> n2 with roll p is the same physical element as n2 -> n1 with roll -p: reversing
local x reverses the unrolled local y (or, for a vertical element, local z) and keeps the other, so
the section's principal axes stay on the same lines. That holds for any Iy != Iz, Asy != Asz.
"""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.solver import FrameModel, LoadCase, solve_buckling, solve_modal, solve_static

SEEDS = [11, 29, 314, 2718]


def _frame(rng: np.random.Generator) -> dict:
    """A random 9-node frame with one vertical element, sections with Iy != Iz and Asy != Asz."""
    n = 9
    nodes = rng.uniform(-1.0, 1.0, (n, 3))
    nodes[8] = nodes[4] + [0.0, 0.0, 0.7]  # element 4 -> 8 is vertical (the other branch of local_axes)
    el = [(i, i + 1) for i in range(7)] + [(i, i + 2) for i in range(6)] + [(4, 8), (8, 6), (2, 8)]
    m = len(el)
    return dict(
        nodes=nodes, elements=np.array(el),
        area=rng.uniform(1e-4, 2e-4, m), torsion_j=rng.uniform(1e-8, 2e-8, m),
        inertia_y=rng.uniform(0.5e-8, 1e-8, m), inertia_z=rng.uniform(1.5e-8, 3e-8, m),
        shear_area_y=rng.uniform(3e-5, 5e-5, m), shear_area_z=rng.uniform(7e-5, 1e-4, m),
        youngs_modulus=70e9, shear_modulus=rng.uniform(20e9, 30e9, m), density=rng.uniform(1500, 2700, m),
        element_extra_mass=rng.uniform(0.0, 0.05, m), roll_rad=rng.uniform(-np.pi, np.pi, m),
        node_mass=rng.uniform(0.0, 0.1, n), node_inertia=rng.uniform(0.0, 1e-4, (n, 3)),
        node_radius=rng.uniform(0.0, 0.01, n), shear_deformation=True,
    )  # fmt: skip


def _renumbered(kw: dict, rng: np.random.Generator):
    """The same frame renumbered: (kw2, perm, eperm, flip) with new node j = old node perm[j]."""
    n, m = kw["nodes"].shape[0], kw["elements"].shape[0]
    perm = rng.permutation(n)
    eperm = rng.permutation(m)
    flip = rng.random(m) < 0.5
    assert not np.array_equal(perm, np.arange(n)) and not np.array_equal(eperm, np.arange(m))
    assert 0 < flip.sum() < m
    inv = np.argsort(perm)  # old node i is new node inv[i]
    el = inv[kw["elements"][eperm]]
    el[flip] = el[flip][:, ::-1]
    kw2 = {k: (v[eperm] if isinstance(v, np.ndarray) and v.shape[:1] == (m,) and k != "nodes" else v)
           for k, v in kw.items()}  # fmt: skip
    kw2.update(elements=el, roll_rad=np.where(flip, -kw["roll_rad"][eperm], kw["roll_rad"][eperm]))
    for name in ("nodes", "node_mass", "node_inertia", "node_radius"):
        kw2[name] = kw[name][perm]
    return kw2, perm, eperm, flip


def _supports(n: int, which) -> np.ndarray:
    s = np.zeros((n, 6), dtype=bool)
    s[list(which)] = True
    return s


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("geometric", [False, True])
def test_static_results_permute(seed, geometric):
    rng = np.random.default_rng(seed)
    kw = _frame(rng)
    n = kw["nodes"].shape[0]
    sup = _supports(n, [0, 3])
    f = rng.normal(0.0, 1.0, (n, 6)) * [50, 50, 50, 2, 2, 2]
    f[[0, 3]] = 0.0
    base = solve_static(FrameModel(**kw, supports=sup, geometric_stiffness=geometric), [LoadCase(nodal=f)])[0]
    kw2, perm, eperm, flip = _renumbered(kw, rng)
    other = solve_static(FrameModel(**kw2, supports=sup[perm], geometric_stiffness=geometric),
                         [LoadCase(nodal=f[perm])])[0]  # fmt: skip
    scale = np.abs(base.displacements).max()
    # measured over the seeds: <= 6.5e-13 of the largest displacement, 6.5e-13 of the largest
    # reaction, 7.3e-13 of the largest end force (round-off of a different elimination order).
    # The geometric iteration stops at an equilibrium error of 1e-9, so round-off may decide one
    # iteration more or less (a bug elsewhere made it 1.2e-12): 1e-10 there.
    tol = 1e-10 if geometric else 2e-12
    np.testing.assert_allclose(other.displacements, base.displacements[perm], rtol=0, atol=tol * scale)
    np.testing.assert_allclose(other.reactions, base.reactions[perm], rtol=0,
                               atol=tol * np.abs(base.reactions).max())  # fmt: skip
    q0, q2 = base.element_end_forces[eperm], other.element_end_forces
    np.testing.assert_allclose(q2[:, 0], q0[:, 0], rtol=0, atol=tol * np.abs(q0).max())  # tension either way
    np.testing.assert_allclose(q2[~flip], q0[~flip], rtol=0, atol=tol * np.abs(q0).max())


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("lumped", [False, True])
def test_frequencies_and_buckling_permute(seed, lumped):
    rng = np.random.default_rng(seed)
    kw = _frame(rng)
    n = kw["nodes"].shape[0]
    sup = _supports(n, [0, 1])
    kw2, perm, eperm, flip = _renumbered(kw, rng)
    a = solve_modal(FrameModel(**kw, supports=sup), 12, lumped=lumped)
    b = solve_modal(FrameModel(**kw2, supports=sup[perm]), 12, lumped=lumped)
    # measured <= 3.4e-11: round-off of the dense generalized eigh (the mass diagonal spans 4 decades)
    np.testing.assert_allclose(b.frequencies_hz, a.frequencies_hz, rtol=1e-9)
    assert b.total_mass == pytest.approx(a.total_mass, rel=1e-14)
    # mode shapes (mass-normalised) agree up to sign where the frequency is well separated
    gaps = np.diff(a.frequencies_hz) / a.frequencies_hz[1:]
    for k in range(11):
        if gaps[k] > 1e-3 and (k == 0 or gaps[k - 1] > 1e-3):
            x, y = a.mode_shapes[k][perm], b.mode_shapes[k]
            sign = np.sign(np.vdot(x, y))
            np.testing.assert_allclose(y, sign * x, rtol=0, atol=1e-8 * np.abs(x).max())  # measured <= 2.3e-10
    if lumped:
        return
    f = np.zeros((n, 6))
    f[-3:, 2] = -100.0  # downward loads on the last nodes
    la = solve_buckling(FrameModel(**kw, supports=sup), LoadCase(nodal=f), n_modes=3).load_factors
    lb = solve_buckling(FrameModel(**kw2, supports=sup[perm]), LoadCase(nodal=f[perm]), n_modes=3).load_factors
    np.testing.assert_allclose(lb, la, rtol=2e-11)  # measured <= 6.4e-12


@pytest.mark.parametrize("kind", ["stiffness", "geometric", "consistent_mass", "lumped_mass"])
def test_assembly_in_chunks_matches_one_pass(kind, monkeypatch):
    """Assembling elements in chunks of 4 (``sel`` slices into every element routine) gives the
    same matrix as one pass: each routine must use only its chunk's properties."""
    from fabgen.solver import assemble as asm

    rng = np.random.default_rng(SEEDS[0])
    kw = _frame(rng)
    model = FrameModel(**kw, supports=_supports(kw["nodes"].shape[0], [0, 3]))
    axial = rng.uniform(-500.0, 500.0, model.n_elements)
    dofs = asm.DofMap.of(model)
    whole, _ = asm.assemble(model, dofs, kind, axial_force=axial)
    monkeypatch.setattr(asm, "CHUNK_ELEMENTS", 4)
    chunked, _ = asm.assemble(model, dofs, kind, axial_force=axial)
    a, b = whole.toarray(), chunked.toarray()
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-13 * np.abs(a).max())  # measured: 0 (same sums)
