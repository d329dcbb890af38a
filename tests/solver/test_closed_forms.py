"""Solver results against answers derived by hand, independent of the code's own formulas.

Each test isolates one term of ``fabgen/solver/elements.py`` (lumped mass, the shear factors in
each bending plane, rotatory inertia, the torsional geometric stiffness) on a model whose answer
is a closed form: the exact eigenvalues of a uniform fixed-free chain, Timoshenko's tip
deflection, the Rayleigh beam, Engesser's shear-buckling load, a column's torsional buckling
load. Sections always have Iy != Iz and Asy != Asz, so a y/z mix-up changes the answer.
The measured error of each check is stated next to its tolerance.

Fixed-free chain (used several times): n equal cells, stiffness k per cell, mass matrix per cell
either lumped (m/2 at each end) or consistent (m/6 [[2, 1], [1, 2]]), plus e/2 lumped at each
end. With u_i = sin(i θ), the interior equations give the dispersion relation and the free end
gives cos(n θ) = 0, so exactly θ_j = (2j - 1) π / (2n) and

    lumped:     ω_j² = 2 k (1 - cos θ_j) / (m + e)
    consistent: ω_j² = 2 k (1 - cos θ_j) / (m (2 + cos θ_j) / 3 + e)
"""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.solver import FrameModel, LoadCase, solve_buckling, solve_modal, solve_static

E, G, RHO, A = 70e9, 26e9, 2700.0, 1e-3
# unequal in every respect: J, Iy, Iz all different, Asy != Asz
SECTION = dict(area=A, torsion_j=3e-7, inertia_y=1e-7, inertia_z=2.5e-7, shear_area_y=3e-4, shear_area_z=7e-4)


def _line(n: int, length: float, direction=(1.0, 0.0, 0.0), **kw) -> FrameModel:
    """n equal elements from the origin along ``direction``; node 0 clamped unless supports given."""
    d = np.asarray(direction, dtype=float)
    nodes = np.linspace(0.0, length, n + 1)[:, None] * (d / np.linalg.norm(d))
    supports = np.zeros((n + 1, 6), dtype=bool)
    supports[0] = True
    props = dict(SECTION, youngs_modulus=E, shear_modulus=G, density=RHO, supports=supports)
    props.update(kw)
    return FrameModel(nodes=nodes, elements=np.c_[np.arange(n), np.arange(1, n + 1)], **props)


def _chain_hz(n: int, k: float, m: float, e: float = 0.0, *, lumped: bool) -> np.ndarray:
    theta = (2.0 * np.arange(1, n + 1) - 1.0) * np.pi / (2.0 * n)
    c = np.cos(theta)
    inertia = (m + e) if lumped else (m * (2.0 + c) / 3.0 + e)
    return np.sqrt(2.0 * k * (1.0 - c) / inertia) / (2.0 * np.pi)


def _only(n_nodes: int, free: list[int], fixed_first: bool = True) -> np.ndarray:
    """Supports restraining every DOF except the components in ``free`` (and all of node 0)."""
    s = np.ones((n_nodes, 6), dtype=bool)
    s[:, free] = False
    if fixed_first:
        s[0] = True
    return s


def _tip_load(model: FrameModel, load) -> LoadCase:
    f = np.zeros((model.n_nodes, 6))
    f[-1] = load
    return LoadCase(nodal=f)


# ---------------------------------------------------------------- lumped and consistent mass


@pytest.mark.parametrize("lumped", [True, False])
def test_axial_chain_frequencies_with_extra_element_mass(lumped):
    """Axial modes of a clamped rod (only Dx free) with extra element mass: the chain closed form."""
    n, length, extra = 6, 1.8, 0.35
    model = _line(n, length, supports=_only(n + 1, [0]), element_extra_mass=extra)
    h = length / n
    got = solve_modal(model, n, lumped=lumped).frequencies_hz
    exact = _chain_hz(n, E * A / h, RHO * A * h, extra, lumped=lumped)
    # measured: 6.7e-16 (lumped), 1.9e-15 (consistent)
    np.testing.assert_allclose(got, exact, rtol=1e-13)


@pytest.mark.parametrize("lumped", [True, False])
def test_torsion_chain_frequencies_on_a_skew_shaft(lumped):
    """Torsional modes of a shaft in a general 3-D direction: ρ·J as polar inertia (Frame3DD).

    All 6n modes are computed; the n whose shape is a twist about the shaft axis must have the
    chain's frequencies. The lumped rotatory inertia ρL/2·(J, Iy, Iz) must be rotated to global
    axes correctly, or twist couples to bending and the frequencies move.
    """
    n, length = 5, 1.3
    axis = np.array([0.6, -0.48, 0.64])
    model = _line(n, length, direction=axis, roll_rad=0.4)
    h = length / n
    modal = solve_modal(model, 6 * n, lumped=lumped)
    shapes = modal.mode_shapes
    twist = np.einsum("knc,c->kn", shapes[:, :, 3:6], axis)
    fraction = (twist**2).sum(axis=1) / (shapes**2).sum(axis=(1, 2))
    torsional = fraction > 0.999
    assert torsional.sum() == n
    assert np.all(fraction[~torsional] < 1e-20)  # measured <= 1.9e-25: twist decoupled from the rest
    got = modal.frequencies_hz[torsional]
    exact = _chain_hz(n, G * SECTION["torsion_j"] / h, RHO * SECTION["torsion_j"] * h, lumped=lumped)
    # measured: 5.6e-15 (lumped), 1.0e-14 (consistent); the continuum (2j-1)/(4L)·sqrt(G/ρ) is the
    # n -> ∞ limit (5 elements: -0.41 % lumped, +0.41 % consistent)
    np.testing.assert_allclose(got, exact, rtol=3e-14)
    continuum = (2 * np.arange(1, n + 1) - 1) / (4 * length) * np.sqrt(G / RHO)
    assert got[0] == pytest.approx(continuum[0], rel=5e-3)


@pytest.mark.parametrize("plane, inertia_key, free", [("x-y", "inertia_z", [5]), ("x-z", "inertia_y", [4])])
def test_lumped_rocking_chain(plane, inertia_key, free):
    """Lumped rotatory inertia ρL/2·I in each bending plane: only the bending rotations free.

    With every lateral displacement held, the rotations see 4EI/h on the diagonal, 2EI/h between
    neighbours and the lumped inertia ρ·I·h (ρ·I·h/2 at the tip). With u_i = sin(i θ) this is the
    chain again (cos nθ = 0): ω_j² = E (8 + 4 cos θ_j) / (ρ h²), the same for both planes; an
    inertia about the wrong axis multiplies it by Iz/Iy.
    """
    n, length = 5, 0.9
    model = _line(n, length, supports=_only(n + 1, free))
    h = length / n
    theta = (2.0 * np.arange(1, n + 1) - 1.0) * np.pi / (2.0 * n)
    exact = np.sqrt(E * (8.0 + 4.0 * np.cos(theta)) / (RHO * h * h)) / (2 * np.pi)
    got = solve_modal(model, n, lumped=True).frequencies_hz
    # measured: 3.3e-16 in both planes
    np.testing.assert_allclose(np.sort(got), np.sort(exact), rtol=1e-13)


@pytest.mark.parametrize("plane, inertia, free", [("x-y", 5e-6, [1, 5]), ("x-z", 2e-6, [2, 4])])
def test_rayleigh_beam_rotatory_inertia(plane, inertia, free):
    """Pinned-pinned thick beam, consistent mass: Rayleigh's ω² = EI k⁴ / (ρA (1 + (I/A) k²)), k = jπ/L.

    (I/A)·k² = 0.049 and 0.197 (x-y, Iz), 0.020 and 0.079 (x-z, Iy) for modes 1 and 2, so
    Euler-Bernoulli's frequencies are 2.4 % and 8.6 % (x-y), 1.0 % and 3.7 % (x-z) higher: far
    above the discretisation error of 40 cubic elements.
    """
    n, length = 40, 1.0
    section = dict(SECTION, inertia_y=2e-6, inertia_z=5e-6)
    supports = _only(n + 1, free, fixed_first=False)
    supports[[0, -1], free[0]] = True
    model = _line(n, length, supports=supports, **section)
    k = np.arange(1, 3) * np.pi / length
    exact = np.sqrt(E * inertia * k**4 / (RHO * A * (1.0 + inertia / A * k**2))) / (2 * np.pi)
    got = solve_modal(model, 2).frequencies_hz
    # measured: 2.64e-8 and 4.22e-7 in both planes
    assert got[0] == pytest.approx(exact[0], rel=4e-8)
    assert got[1] == pytest.approx(exact[1], rel=6e-7)


# ---------------------------------------------------------------- shear deformation (Timoshenko)


@pytest.mark.parametrize("roll", [0.0, np.pi / 2])
def test_timoshenko_cantilever_each_plane(roll):
    """Tip deflection PL³/(3EI) + PL/(G·As) with the I and As of the plane the load bends.

    Local y bends about local z: (Iz, Asy); local z about local y: (Iy, Asz). A roll of 90°
    turns local y onto global Z, so the same global loads swap planes.
    """
    n, length, p = 4, 0.6, 1500.0
    model = _line(n, length, shear_deformation=True, roll_rad=roll)
    iz, iy, asy, asz = SECTION["inertia_z"], SECTION["inertia_y"], SECTION["shear_area_y"], SECTION["shear_area_z"]
    local_y = p * length**3 / (3 * E * iz) + p * length / (G * asy)
    local_z = p * length**3 / (3 * E * iy) + p * length / (G * asz)
    r_y, r_z = solve_static(model, [_tip_load(model, [0, p, 0, 0, 0, 0]), _tip_load(model, [0, 0, p, 0, 0, 0])])
    exact_y, exact_z = (local_y, local_z) if roll == 0.0 else (local_z, local_y)
    # measured: <= 2.3e-14 relative (the Timoshenko element is exact for end loads). The shear
    # part is 1.8 % (local y) and 0.32 % (local z) of the total: a swap of Asy and Asz moves the
    # deflection by 1.1 % or more, a swap of Iy and Iz by 60 %
    assert r_y.displacements[-1, 1] == pytest.approx(exact_y, rel=1e-13)
    assert r_z.displacements[-1, 2] == pytest.approx(exact_z, rel=1e-13)
    assert abs(r_y.displacements[-1, 2]) < 1e-12 * abs(exact_y)


def test_timoshenko_cantilever_with_rigid_node_radius():
    """Frame3DD's rigid zone: every elastic term on Le = L - r1 - r2, shear factor included.

    The elements then chain into a beam of length Σ Le, so the tip deflection is
    P·S³/(3EIz) + P·S/(G·Asy) with S = Σ Le (a load at the tip node; documented Frame3DD model).
    """
    n, length, p, r = 3, 0.9, 800.0, 0.02
    model = _line(n, length, shear_deformation=True, node_radius=r)
    s = length - 2 * n * r
    exact = p * s**3 / (3 * E * SECTION["inertia_z"]) + p * s / (G * SECTION["shear_area_y"])
    got = solve_static(model, [_tip_load(model, [0, p, 0, 0, 0, 0])])[0].displacements[-1, 1]
    assert got == pytest.approx(exact, rel=1e-13)  # measured 1.0e-15


@pytest.mark.parametrize("direction", [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (0.3, -0.5, 0.8)])
def test_rolled_cantilever_in_any_direction(direction):
    """A rolled cantilever (roll 0.5 rad) up, down and skew, loaded across: Euler-Bernoulli's tip
    deflection P·L³/(3EI) and rotation P·L²/(2EI) in each local plane, right-handed.

    The local axes are Frame3DD's (``FRAME3DD_NOTES.md``), written out here from the notes:
    vertical elements have their own branch, x = (0, 0, s), y = (-s sin p, cos p, 0),
    z = (-s cos p, -sin p, 0).
    """
    n, length, roll = 3, 0.8, 0.5
    x = np.asarray(direction) / np.linalg.norm(direction)
    cp, sp = np.cos(roll), np.sin(roll)
    if abs(x[2]) == 1.0:
        s = x[2]
        y, z = np.array([-s * sp, cp, 0.0]), np.array([-s * cp, -sp, 0.0])
    else:
        den = np.hypot(x[0], x[1])
        y0, z0 = np.array([-x[1], x[0], 0.0]) / den, np.array([-x[0] * x[2], -x[1] * x[2], den * den]) / den
        y, z = cp * y0 + sp * z0, cp * z0 - sp * y0
    model = _line(n, length, direction=direction, roll_rad=roll)
    iy, iz = SECTION["inertia_y"], SECTION["inertia_z"]
    force = np.array([300.0, -200.0, 100.0])
    py, pz = force @ y, force @ z
    expected = np.concatenate([
        py * length**3 / (3 * E * iz) * y + pz * length**3 / (3 * E * iy) * z + force @ x * length / (E * A) * x,
        py * length**2 / (2 * E * iz) * z - pz * length**2 / (2 * E * iy) * y,
    ])  # fmt: skip
    got = solve_static(model, [_tip_load(model, [*force, 0, 0, 0])])[0].displacements[-1]
    for part in (slice(0, 3), slice(3, 6)):  # translations [m], rotations [rad]
        err = np.abs(got[part] - expected[part]).max() / np.abs(expected[part]).max()
        assert err < 1e-12, err  # measured <= 2.2e-13 (skew), 2.6e-14 (vertical)


# ---------------------------------------------------------------- geometric stiffness


def test_torsional_buckling_of_a_column():
    """Torsional buckling P_T = G·J / r0², with Frame3DD's polar radius r0² = J / A: P_T = G·A.

    The torsional geometric term T·J/(A·L) is proportional to the torsional stiffness G·J/L, so
    the answer is exact for any mesh. G is small enough that torsion buckles first
    (the cantilever's Euler load π²E·Iy/(4L²) is 1.7e5 N against G·A = 1e4 N).
    """
    n, length, g, p = 6, 1.0, 1e7, 1000.0
    model = _line(n, length, shear_modulus=g)
    b = solve_buckling(model, _tip_load(model, [-p, 0, 0, 0, 0, 0]), n_modes=2)
    assert b.load_factors[0] * p == pytest.approx(g * A, rel=1e-13)  # measured 5.6e-16
    shape = b.mode_shapes[0]
    assert np.abs(shape[:, 3]).max() > 1e6 * np.abs(np.delete(shape, 3, axis=1)).max()  # pure twist


@pytest.mark.parametrize("axial", [-4000.0, 4000.0])
def test_twist_under_axial_load(axial):
    """Static twist with the geometric stiffness: φ = T·L / (J·(G + N/A)), N tension positive."""
    n, length, g, torque = 4, 1.2, 1e7, 3.0
    model = _line(n, length, shear_modulus=g, geometric_stiffness=True)
    r = solve_static(model, [_tip_load(model, [axial, 0, 0, torque, 0, 0])])[0]
    exact = torque * length / (SECTION["torsion_j"] * (g + axial / A))
    # measured: 1.1e-15 (compression: φ 67 % above T·L/(G·J)), 1.1e-16 (tension: 29 % below)
    assert r.displacements[-1, 3] == pytest.approx(exact, rel=1e-13)
    assert r.reactions[0, 3] == pytest.approx(-torque, rel=1e-12)  # equilibrium with K + Kg
    # the element end torque leaves the geometric term out, as Frame3DD's frame_element_force
    # does: G·J·φ/L = T·G/(G + N/A), not T (measured 1.2e-15)
    q = r.element_end_forces[:, [3, 9]]
    np.testing.assert_allclose(q, np.tile([-1.0, 1.0], (n, 1)) * torque * g / (g + axial / A), rtol=1e-12)


@pytest.mark.parametrize("plane, inertia, shear_area, free", [("x-y", 5e-6, 2e-3, [0, 1, 5]),
                                                               ("x-z", 2e-6, 6e-4, [0, 2, 4])])
def test_engesser_shear_buckling_each_plane(plane, inertia, shear_area, free):
    """Pinned column with shear deformation: Engesser's P = P_E / (1 + P_E / (G·As)).

    The shear-corrected geometric stiffness converges to it as h²; Richardson extrapolation of
    16 and 32 elements leaves 4.2e-7 (x-y) and 3.5e-7 (x-z). P_E/(G·As) = 0.066 (x-y) and 0.089
    (x-z): a y/z swap of As moves P by -13 % and +6 %. (With P_E/(G·As) = 0.44 the shear factor is
    so large that the K/6 part of the rotation terms, changed to K/7, moved P by only 5e-7.)
    """
    section = dict(SECTION, inertia_y=2e-6, inertia_z=5e-6, shear_area_y=2e-3, shear_area_z=6e-4)

    def load_factor(n):
        supports = _only(n + 1, free, fixed_first=False)
        supports[0, free[:2]] = True  # pinned: the rotation stays free
        supports[-1, free[1]] = True
        model = _line(n, 1.0, supports=supports, shear_deformation=True, **section)
        return solve_buckling(model, _tip_load(model, [-1000.0, 0, 0, 0, 0, 0]), n_modes=1).load_factors[0] * 1000

    p_euler = np.pi**2 * E * inertia
    exact = p_euler / (1.0 + p_euler / (G * shear_area))
    p16, p32 = load_factor(16), load_factor(32)
    assert (4 * p32 - p16) / 3 == pytest.approx(exact, rel=5e-7)
    assert p32 == pytest.approx(exact, rel=1e-4)  # measured 3.1e-5 (x-y), 6.0e-5 (x-z)


@pytest.mark.parametrize("plane, inertia, free", [("x-y", 5e-6, [0, 1, 5]), ("x-z", 2e-6, [0, 2, 4])])
def test_euler_buckling_each_plane(plane, inertia, free):
    """Pinned column without shear: P = π² E I / L² with the I of the plane (Iz for x-y)."""
    n = 16
    supports = _only(n + 1, free, fixed_first=False)
    supports[0, free[:2]] = True  # pinned: the rotation stays free
    supports[-1, free[1]] = True
    model = _line(n, 1.0, supports=supports, inertia_y=2e-6, inertia_z=5e-6)
    b = solve_buckling(model, _tip_load(model, [-1000.0, 0, 0, 0, 0, 0]), n_modes=1)
    # measured: 2.06e-6 in both planes (h⁴ convergence: 3.3e-5 at 8, 1.3e-7 at 32 elements)
    assert b.load_factors[0] * 1000 == pytest.approx(np.pi**2 * E * inertia, rel=2.5e-6)
