"""Exact design sensitivities of a frame's responses to the in-plane width of rectangular struts.

The design variables x (p,) [length] are strut widths: each element of a group takes the
rectangle x[group] (local y, in the part's plane) by its own thickness (local z, out of plane),
the section :func:`fabgen.analysis.frame.rectangle_section` gives. Everything else in the model
(material, geometry, rigid zones, springs, supports, node masses) stays as it is.

Gradients are exact (to round-off), not finite differences:

* the element matrices' derivatives are written out from :mod:`fabgen.solver.elements` (the
  stiffness is linear in A and J but, with shear deformation, rational in Iy, Iz, Asy, Asz
  through Ksy = 12 E Iz / (G Asy Le^2): the chain rule through the shear factors is included);
* a static response's dependence through the displacements is one multi-right-hand-side solve on
  the same factorization: dJ/dx = lambda^T (df/dx - dK/dx u) with K lambda = dJ/du (the adjoint,
  one column per response) or K du/dx = df/dx - dK/dx u (direct, one per variable), whichever
  has fewer columns;
* an eigenvalue's derivative is phi^T (dK - omega^2 dM) phi for a mass-normalised phi (distinct
  eigenvalues only), the buckling factor's adds a second adjoint for the axial forces the
  geometric stiffness is built from.

Per-element terms are contracted for all grouped elements at once (einsum over the stacked
12x12 derivative matrices) and summed per variable with ``np.bincount``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from fabgen.errors import FabgenWarning, ModelError, UnstableStructureError
from fabgen.solver import elements as el
from fabgen.solver.assemble import DofMap, assemble, element_dofs
from fabgen.solver.backends import Factorization
from fabgen.solver.loads import LoadCase, equivalent_loads, scatter_element_loads
from fabgen.solver.model import FrameModel, _readonly
from fabgen.solver.static import _solve_checked, cached_factorize, checked_factorize, element_forces

#: two eigenvalues closer than this (relative) are treated as repeated: their derivative is not
#: that of one eigenvalue, and a warning says so
REPEATED_EIGENVALUE_RTOL = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class SectionMap:
    """Which elements a width variable sets, and their thickness.

    group : (m,) int64, the design variable of each element (0..p-1); -1 = the element keeps
        the section it has in the model
    thickness : (m,) [length] out-of-plane depth (local z) of each grouped element; ignored
        where group is -1
    """

    group: np.ndarray
    thickness: np.ndarray

    def __post_init__(self) -> None:
        group = np.asarray(self.group)
        if group.ndim != 1 or (group.size and not np.issubdtype(group.dtype, np.integer)):
            raise ModelError(f"SectionMap.group must be a (m,) integer array, got {group.dtype} {group.shape}")
        group = group.astype(np.int64)
        if np.any(group < -1):
            raise ModelError(f"SectionMap.group: {int(group.min())} is not a variable index (-1 = none)")
        thickness = np.broadcast_to(np.asarray(self.thickness, dtype=np.float64), group.shape)
        bad = np.flatnonzero((group >= 0) & ~(np.isfinite(thickness) & (thickness > 0)))
        if bad.size:
            raise ModelError(f"SectionMap.thickness of element {bad[0] + 1} must be positive, "
                             f"got {thickness[bad[0]]:g}")
        object.__setattr__(self, "group", _readonly(group))
        object.__setattr__(self, "thickness", _readonly(thickness))

    @property
    def n_variables(self) -> int:
        """The fewest design variables the map needs (largest group index + 1)."""
        return int(self.group.max(initial=-1)) + 1

    @property
    def grouped(self) -> np.ndarray:
        """(g,) int64 indices of the elements a variable sets."""
        return np.flatnonzero(self.group >= 0)


@dataclass(frozen=True, slots=True, kw_only=True)
class RectangleSections:
    """Section arrays of k rectangles (or their derivatives with respect to the width).

    area, shear_area : (k,) [length^2] (shear_area = 5/6 A, both local axes)
    inertia_y, inertia_z, torsion_j : (k,) [length^4] (Iy about local y, out of plane)
    """

    area: np.ndarray
    shear_area: np.ndarray
    inertia_y: np.ndarray
    inertia_z: np.ndarray
    torsion_j: np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class Sensitivity:
    """Responses and their exact gradients with respect to the width variables.

    values : (k,) the responses, in their own units
    gradient : (k, p) d value_i / d x_j [response unit / length]
    """

    values: np.ndarray
    gradient: np.ndarray


def rectangle_properties(width: np.ndarray, thickness: np.ndarray) -> tuple[RectangleSections, RectangleSections]:
    """The sections of w x t rectangles and their derivatives d/dw, vectorised.

    width, thickness : (k,) [length], broadcast together. Returns (sections, d sections / d width)
    [length^2, length^4 and length, length^3]. A = w t, Iy = w t^3/12, Iz = t w^3/12, shear areas
    5/6 A and J = a b^3 (1/3 - 0.21 (b/a)(1 - (b/a)^4/12)), a = max(w, t), b = min(w, t), as
    :func:`fabgen.analysis.frame.rectangle_section` computes them. J has a kink at w = t (slopes
    0.2633 t^3 from above, 0.3 t^3 from below); each side's derivative is exact, and at w = t
    exactly the one for a growing width (the w >= t branch) is returned.
    """
    w, t = np.broadcast_arrays(np.asarray(width, dtype=np.float64), np.asarray(thickness, dtype=np.float64))
    a, b = np.maximum(w, t), np.minimum(w, t)
    r = b / a
    area = w * t
    values = RectangleSections(
        area=area, shear_area=5.0 / 6.0 * area, inertia_y=w * t**3 / 12.0, inertia_z=t * w**3 / 12.0,
        torsion_j=a * b**3 * (1.0 / 3.0 - 0.21 * r * (1.0 - r**4 / 12.0)))
    wide = w >= t  # J = w t^3/3 - 0.21 t^4 + 0.0175 t^8/w^4, else the same with w and t swapped
    d_j = np.where(wide, t**3 / 3.0 - 0.07 * t**8 / w**5,
                   t * w * w - 0.84 * w**3 + 0.14 * w**7 / t**4)
    derivative = RectangleSections(
        area=t.copy(), shear_area=5.0 / 6.0 * t, inertia_y=t**3 / 12.0, inertia_z=t * w * w / 4.0,
        torsion_j=d_j)
    return values, derivative


def _checked_widths(model: FrameModel, smap: SectionMap, x: np.ndarray) -> np.ndarray:
    if smap.group.shape != (model.n_elements,):
        raise ModelError(f"SectionMap has {smap.group.size} elements, the model {model.n_elements}")
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or x.size < smap.n_variables:
        raise ModelError(f"widths x must be a (p,) array with p >= {smap.n_variables}, got {x.shape}")
    bad = np.flatnonzero(~(np.isfinite(x) & (x > 0)))
    if bad.size:
        raise ModelError(f"width variable {bad[0]} must be positive, got {x[bad[0]]:g}")
    return x


def with_widths(model: FrameModel, smap: SectionMap, x: np.ndarray) -> FrameModel:
    """The model with each grouped element's A, shear areas, J, Iy, Iz those of the rectangle
    x[group] [length] by its thickness; every other field (springs included) as it was."""
    x = _checked_widths(model, smap, x)
    idx = smap.grouped
    sec, _ = rectangle_properties(x[smap.group[idx]], smap.thickness[idx])
    changes = {}
    for name, value in (("area", sec.area), ("shear_area_y", sec.shear_area),
                        ("shear_area_z", sec.shear_area), ("torsion_j", sec.torsion_j),
                        ("inertia_y", sec.inertia_y), ("inertia_z", sec.inertia_z)):
        full = np.array(getattr(model, name), dtype=np.float64)
        full[idx] = value
        changes[name] = full
    return model.replace(**changes)


# --- element matrix derivatives (grouped elements idx, d = their section derivatives) ----------


def _shear_factor_derivatives(model: FrameModel, d: RectangleSections, idx: np.ndarray):
    """(ksy, ksz, dksy, dksz) of the elements idx: Ksy = 12 E Iz / (G Asy Le^2) and d/dw."""
    ksy, ksz = el.shear_factors(model, idx)
    if not model.shear_deformation:
        return ksy, ksz, np.zeros_like(ksy), np.zeros_like(ksz)
    dksy = ksy * (d.inertia_z / model.inertia_z[idx] - d.shear_area / model.shear_area_y[idx])
    dksz = ksz * (d.inertia_y / model.inertia_y[idx] - d.shear_area / model.shear_area_z[idx])
    return ksy, ksz, dksy, dksz


def local_stiffness_derivative(model: FrameModel, d: RectangleSections, idx: np.ndarray) -> np.ndarray:
    """d k_local / d w of the elements idx (g,), (g, 12, 12), for section derivatives ``d`` (g,):
    the derivative of :func:`fabgen.solver.elements.local_stiffness` (no axial force)."""
    le = model.effective_lengths[idx]
    e, g = model.youngs_modulus[idx], model.shear_modulus[idx]
    iy, iz = model.inertia_y[idx], model.inertia_z[idx]
    ksy, ksz, dksy, dksz = _shear_factor_derivatives(model, d, idx)
    py, pz = 1.0 + ksy, 1.0 + ksz
    # d(I / (1 + k)) and d(I f(k)) with f = (4 + k)/(1 + k), (2 - k)/(1 + k): f' = -3 / (1 + k)^2
    dz = d.inertia_z / py - iz * dksy / py**2
    dy = d.inertia_y / pz - iy * dksz / pz**2
    return el._frame_pattern(
        le.shape[0], axial=e * d.area / le, shear_y=12.0 * e * dz / le**3, shear_z=12.0 * e * dy / le**3,
        torsion=g * d.torsion_j / le,
        rot_y=e / le * (d.inertia_y * (4.0 + ksz) / pz - 3.0 * iy * dksz / pz**2),
        rot_y_far=e / le * (d.inertia_y * (2.0 - ksz) / pz - 3.0 * iy * dksz / pz**2),
        rot_z=e / le * (d.inertia_z * (4.0 + ksy) / py - 3.0 * iz * dksy / py**2),
        rot_z_far=e / le * (d.inertia_z * (2.0 - ksy) / py - 3.0 * iz * dksy / py**2),
        couple_y=6.0 * e * dy / le**2, couple_z=6.0 * e * dz / le**2)


def local_geometric_derivative(model: FrameModel, axial_force: np.ndarray, d: RectangleSections,
                               idx: np.ndarray) -> np.ndarray:
    """d k_g / d w at fixed axial force (g,) [force, tension positive] of the elements idx,
    (g, 12, 12): the derivative of :func:`fabgen.solver.elements.local_geometric_stiffness`
    (with its torsion term J/A) through the shear factors and J / A."""
    L = model.lengths[idx]
    t = np.asarray(axial_force, dtype=np.float64)
    ksy, ksz, dksy, dksz = _shear_factor_derivatives(model, d, idx)
    cy3, cz3 = (1.0 + ksy) ** 3, (1.0 + ksz) ** 3
    a, j = model.area[idx], model.torsion_j[idx]
    # (1.2 + 2k + k^2)/(1+k)^2 = 1 + 0.2/(1+k)^2; (2/15 + k/6 + k^2/12)/(1+k)^2 and
    # (1/30 + k/6 + k^2/12)/(1+k)^2 both have slope -0.1/(1+k)^3 and +0.1/(1+k)^3
    return el._frame_pattern(
        L.shape[0], axial=None, shear_y=-0.4 * t / L * dksy / cy3, shear_z=-0.4 * t / L * dksz / cz3,
        torsion=t / L * (d.torsion_j / a - j * d.area / (a * a)),
        rot_y=-0.1 * t * L * dksz / cz3, rot_y_far=-0.1 * t * L * dksz / cz3,
        rot_z=-0.1 * t * L * dksy / cy3, rot_z_far=-0.1 * t * L * dksy / cy3,
        couple_y=-0.2 * t * dksz / cz3, couple_z=-0.2 * t * dksy / cy3)


@dataclass(frozen=True, slots=True, kw_only=True)
class _MassSection:
    """The fields the mass kernels of :mod:`fabgen.solver.elements` read, for their derivative:
    both mass matrices are linear in (A, J, Iy, Iz, extra mass) at fixed density and length, so
    evaluating them on the derivative section with no extra mass gives dM/dw exactly."""

    lengths: np.ndarray
    density: np.ndarray
    area: np.ndarray
    torsion_j: np.ndarray
    inertia_y: np.ndarray
    inertia_z: np.ndarray
    element_extra_mass: np.ndarray


def global_mass_derivative(model: FrameModel, d: RectangleSections, idx: np.ndarray, rot: np.ndarray,
                           lumped: bool) -> np.ndarray:
    """dM/dw of the elements idx in global axes, (g, 12, 12) [mass / length]; rot (g, 3, 3)."""
    view = _MassSection(lengths=model.lengths[idx], density=model.density[idx], area=d.area,
                        torsion_j=d.torsion_j, inertia_y=d.inertia_y, inertia_z=d.inertia_z,
                        element_extra_mass=np.zeros(idx.size))
    if lumped:
        return el.global_lumped_mass(view, rot)
    return el.to_global(el.local_consistent_mass(view), rot)


# --- vectors per element ------------------------------------------------------------------------


def _to_local(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., g, 12) global end vectors -> local (u_local = T u_global)."""
    s = v.shape
    return np.einsum("eap,...ebp->...eba", rot, v.reshape(*s[:-1], 4, 3)).reshape(s)


def _to_global(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., g, 12) local end vectors -> global (T^T v)."""
    s = v.shape
    return np.einsum("eap,...eba->...ebp", rot, v.reshape(*s[:-1], 4, 3)).reshape(s)


def _per_variable(contrib: np.ndarray, var: np.ndarray, p: int) -> np.ndarray:
    """(k, g) per-element terms summed into (k, p) by the variable of each element."""
    k = contrib.shape[0]
    slot = (np.arange(k)[:, None] * p + var[None, :]).reshape(-1)
    return np.bincount(slot, weights=contrib.reshape(-1), minlength=k * p).reshape(k, p)


# --- the linear static state and its adjoint -----------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class _StaticState:
    """A linear static solve of ``model`` kept for adjoint solves (global DOF numbering).

    u : (6n,) displacements; eq_loads : (m, 12) global equivalent element loads; idx (g,) the
    grouped elements, var (g,) their variables, d their section derivatives; dk (g, 12, 12)
    local stiffness derivatives; d_eq (g, 12) global equivalent-load derivatives.
    """

    model: FrameModel
    dofs: DofMap
    rot: np.ndarray
    k_ff: sp.csr_matrix
    factor: Factorization
    u: np.ndarray
    eq_loads: np.ndarray
    idx: np.ndarray
    var: np.ndarray
    d: RectangleSections
    dk: np.ndarray
    d_eq: np.ndarray
    p: int

    def solve(self, rhs_global: np.ndarray) -> np.ndarray:
        """(k, 6n) right-hand sides -> (k, 6n) K_ff^-1 b at the free DOFs, zero elsewhere."""
        out = np.zeros_like(rhs_global)
        b = np.ascontiguousarray(rhs_global[:, self.dofs.free].T)
        if np.any(b):
            x, _ = _solve_checked(self.factor, self.k_ff, b, self.dofs)
            out[:, self.dofs.free] = x.reshape(b.shape).T
        return out

    def pseudo_loads(self) -> np.ndarray:
        """(p, 6n) df/dx_j - dK/dx_j u: what a width change does to the equilibrium at fixed u
        (K du/dx_j equals it at the free DOFs)."""
        idx, rot = self.idx, self.rot[self.idx]
        dofs = element_dofs(self.model)[idx]
        u_loc = _to_local(rot, self.u[dofs])
        per_element = self.d_eq - _to_global(rot, np.einsum("eij,ej->ei", self.dk, u_loc))
        slot = (self.var[:, None] * self.model.n_dof + dofs).reshape(-1)
        return np.bincount(slot, weights=per_element.reshape(-1),
                           minlength=self.p * self.model.n_dof).reshape(self.p, -1)

    def through_u(self, dresponse_du: np.ndarray) -> np.ndarray:
        """(k, p) the part of k responses' gradients through the displacements, for their
        derivatives d response / d u (k, 6n): G K^-1 P^T, solved on whichever side has fewer
        columns (the adjoint K lambda = G^T for k <= p, the direct du/dx = K^-1 P^T else)."""
        pseudo = self.pseudo_loads()
        if dresponse_du.shape[0] <= self.p:
            return self.solve(dresponse_du) @ pseudo.T
        return dresponse_du @ self.solve(pseudo).T

    def end_forces(self) -> np.ndarray:
        """(m, 12) local end forces Q = k u_local - T eq (as :func:`fabgen.solver.static.element_forces`)."""
        return element_forces(self.model, self.rot, self.u.reshape(-1, 6), self.eq_loads, False)

    def end_force_gradient(self, rows: np.ndarray, elements: np.ndarray, v: np.ndarray,
                           n_rows: int) -> np.ndarray:
        """(n_rows, p) gradient of F_r = sum over k with rows[k] = r of v[k] . Q[elements[k]]
        (v (k, 12) fixed local weights): the partial at fixed u plus the adjoint term."""
        model, rot = self.model, self.rot
        # at fixed u: dQ = dk u_local - T d_eq, for grouped elements only
        slot = np.full(model.n_elements, -1)
        slot[self.idx] = np.arange(self.idx.size)
        k_slot = slot[elements]
        hit = k_slot >= 0
        grad = np.zeros((n_rows, self.p))
        if hit.any():
            s = k_slot[hit]
            e = elements[hit]
            dofs = element_dofs(model)[e]
            u_loc = _to_local(rot[e], self.u[dofs])
            dq = np.einsum("kij,kj->ki", self.dk[s], u_loc) - _to_local(rot[e], self.d_eq[s])
            w = np.einsum("ki,ki->k", v[hit], dq)
            np.add.at(grad, (rows[hit], self.var[s]), w)
        # through u: K lambda = sum_k T^T k_local v_k (k_local symmetric)
        k_loc = el.local_stiffness(model, None, elements)
        g_loc = np.einsum("kij,kj->ki", k_loc, v)
        g_glob = _to_global(rot[elements], g_loc)
        slot = (rows[:, None] * model.n_dof + element_dofs(model)[elements]).reshape(-1)
        g = np.bincount(slot, weights=g_glob.reshape(-1), minlength=n_rows * model.n_dof)
        return grad + self.through_u(g.reshape(n_rows, -1))


def _refuse_unsupported(model: FrameModel, case: LoadCase) -> None:
    if model.geometric_stiffness:
        raise ModelError("sensitivities are for the linear static solve: the model has "
                         "geometric_stiffness = True (its iteration is not differentiated)")
    for stem in ("trapezoid", "point", "temperature"):
        if getattr(case, f"{stem}_elements").size:
            raise ModelError(f"sensitivities: load case {case.name!r} has {stem} element loads, "
                             "whose equivalent loads depend on the section (not differentiated); "
                             "nodal, prescribed, uniform and gravity loads are supported")


def _static_state(model: FrameModel, case: LoadCase, smap: SectionMap, x: np.ndarray,
                  backend: str, factor_cache: list | None = None) -> _StaticState:
    x = _checked_widths(model, smap, x)
    model = with_widths(model, smap, x)
    case.check(model)
    _refuse_unsupported(model, case)
    dofs = DofMap.of(model)
    nf = dofs.n_free
    rot = el.local_axes(model)
    k_ff, k_r = assemble(model, dofs, "stiffness", rot=rot)
    eq_mech, _ = equivalent_loads(model, case, rot)
    f = scatter_element_loads(model, eq_mech)
    if case.nodal is not None:
        f = f + case.nodal.reshape(-1)
    dp = np.zeros(model.n_dof) if case.prescribed is None else case.prescribed.reshape(-1).astype(float)
    rhs = f[dofs.free]
    if np.any(dp[dofs.fixed]):
        rhs = rhs - k_r[:, :nf].T @ dp[dofs.fixed]
    fac = (checked_factorize(k_ff, dofs, model, backend) if factor_cache is None
           else cached_factorize(k_ff, dofs, model, backend, factor_cache))
    u = dp.copy()
    u[dofs.free] = 0.0
    if np.any(rhs):
        u[dofs.free], _ = _solve_checked(fac, k_ff, rhs, dofs)
    idx = smap.grouped
    _, d = rectangle_properties(x[smap.group[idx]], smap.thickness[idx])
    # gravity's equivalent loads are proportional to the area (uniform loads do not depend on it)
    d_eq = np.zeros((idx.size, 12))
    if np.any(case.gravity):
        eq_g, _ = equivalent_loads(model, LoadCase(gravity=case.gravity), rot)
        d_eq = eq_g[idx] * (d.area / model.area[idx])[:, None]
    return _StaticState(model=model, dofs=dofs, rot=rot, k_ff=k_ff, factor=fac, u=u, eq_loads=eq_mech,
                        idx=idx, var=smap.group[idx], d=d, dk=local_stiffness_derivative(model, d, idx),
                        d_eq=d_eq, p=x.size)


# --- public sensitivities ------------------------------------------------------------------------


def static_state(model: FrameModel, case: LoadCase, smap: SectionMap, x: np.ndarray,
                 backend: str = "auto", factor_cache: list | None = None) -> _StaticState:
    """The linear static solve of ``case`` on ``with_widths(model, smap, x)``, kept (its
    factorisation included) so that several sensitivities of the same case share it: pass it as
    ``state=`` to :func:`static_gradients`, :func:`fibre_stress_gradients` and
    :func:`buckling_gradients`. ``factor_cache``: a list carried from call to call on the same
    frame (:func:`fabgen.solver.static.cached_factorize`: widths that keep the sparsity
    refactorise with the last call's ordering, 12 against 49 ms on dmw-2017's 6.5 k DOF, the
    same bits); its factorisation then stays with the cache (do not ``free`` it)."""
    return _static_state(model, case, smap, x, backend, factor_cache)


def static_gradients(model: FrameModel, case: LoadCase, smap: SectionMap, x: np.ndarray,
                     weights: np.ndarray, backend: str = "auto", *,
                     state: _StaticState | None = None,
                     factor_cache: list | None = None) -> Sensitivity:
    """J_q = sum(weights[q] * u) of the linear static displacements u (n, 6) [length, rad] of
    ``case`` on ``with_widths(model, smap, x)``, and dJ_q/dx (q, p) [response unit / length]:
    dJ_q/dx_j = lambda_q^T (df/dx_j - dK/dx_j u), K lambda_q = weights_q, on one factorization
    with min(q, p) right-hand sides (the adjoint for q <= p, else the direct du/dx_j).

    weights : (q, n, 6) or (n, 6) [response unit per length or rad]
    Loads: nodal, prescribed displacements, uniform element loads (section-independent) and
    gravity (self-weight is proportional to A: its derivative is included). Trapezoid, point and
    temperature element loads, and geometric_stiffness = True, are refused (ModelError).
    state : a :func:`static_state` of the same arguments, to share its solve
    """
    state = state or _static_state(model, case, smap, x, backend, factor_cache)
    w = np.asarray(weights, dtype=np.float64)
    w = w[None] if w.ndim == 2 else w
    if w.shape[1:] != (model.n_nodes, 6):
        raise ModelError(f"weights must have shape (q, {model.n_nodes}, 6), got {w.shape}")
    w = w.reshape(w.shape[0], -1)
    return Sensitivity(values=w @ state.u, gradient=state.through_u(w))


def _warn_repeated(values: np.ndarray, what: str) -> None:
    v = np.asarray(values)
    if v.size > 1 and np.any(np.diff(v) <= REPEATED_EIGENVALUE_RTOL * np.abs(v[1:])):
        warnings.warn(FabgenWarning(f"{what}: repeated eigenvalues; their gradients are not "
                                    "those of a distinct eigenvalue"), stacklevel=3)


def modal_gradients(model: FrameModel, smap: SectionMap, x: np.ndarray, n_modes: int, *,
                    lumped: bool = False, shift: float = 0.0, backend: str = "auto",
                    factor_cache: list | None = None) -> Sensitivity:
    """The ``n_modes`` lowest natural frequencies [Hz] of ``with_widths(model, smap, x)``, as
    :func:`fabgen.solver.modal.solve_modal` gives them (same mass matrix: consistent unless
    ``lumped``, mass from density x area), and d f_i / d x_j (k, p) [Hz / length].

    d(omega_i^2)/dx = phi_i^T (dK/dx - omega_i^2 dM/dx) phi_i with phi_i^T M phi_i = 1, exact for
    distinct eigenvalues only (a FabgenWarning where two of those returned coincide). No
    geometric stiffness (solve_modal's axial_force) is included. A rigid-body mode (f = 0, with
    ``shift``) has no finite frequency derivative: its row is inf or NaN.
    """
    from fabgen.solver.modal import mass_matrix, solve_modal

    x = _checked_widths(model, smap, x)
    mw = with_widths(model, smap, x)
    modal = solve_modal(mw, n_modes, lumped=lumped, shift=shift, backend=backend,
                        factor_cache=factor_cache)
    _warn_repeated(modal.eigenvalues, "modal_gradients")
    dofs = DofMap.of(mw)
    rot = el.local_axes(mw)
    phi = modal.mode_shapes.reshape(modal.eigenvalues.size, -1)
    m_ff = mass_matrix(mw, dofs, rot, lumped)
    pf = phi[:, dofs.free]
    phi = phi / np.sqrt(np.einsum("ki,ki->k", pf, (m_ff @ pf.T).T))[:, None]
    idx = smap.grouped
    _, d = rectangle_properties(x[smap.group[idx]], smap.thickness[idx])
    phi_e = phi[:, element_dofs(mw)[idx]]  # (k, g, 12) global
    phi_loc = _to_local(rot[idx], phi_e)
    dk = local_stiffness_derivative(mw, d, idx)
    dm = global_mass_derivative(mw, d, idx, rot[idx], lumped)
    lam = modal.eigenvalues
    contrib = (np.einsum("kei,eij,kej->ke", phi_loc, dk, phi_loc, optimize=True)
               - lam[:, None] * np.einsum("kei,eij,kej->ke", phi_e, dm, phi_e, optimize=True))
    d_lam = _per_variable(contrib, smap.group[idx], x.size)
    f = modal.frequencies_hz
    with np.errstate(divide="ignore", invalid="ignore"):
        d_f = np.sign(lam)[:, None] * d_lam / (8.0 * np.pi**2 * f[:, None])
    return Sensitivity(values=f, gradient=d_f)


def _section_moduli(area: np.ndarray, inertia_y: np.ndarray, inertia_z: np.ndarray):
    """(r,) S_y, S_z [length^3] as :func:`fabgen.analysis.strength.rectangle_section_moduli` has
    them, I / (depth / 2) with the depth from A and I (t = sqrt(12 Iy / A)): S = sqrt(I A / 3)."""
    return np.sqrt(inertia_y * area / 3.0), np.sqrt(inertia_z * area / 3.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class _StressSections:
    """The chosen elements' end forces and sections, and for those a variable sizes (``hit``)
    the derivatives of 1/A, 1/Sy, 1/Sz (``d_coef`` (h, 3)) and their variables ``var``."""

    elements: np.ndarray
    q: np.ndarray
    a: np.ndarray
    sy: np.ndarray
    sz: np.ndarray
    hit: np.ndarray
    var: np.ndarray
    d_coef: np.ndarray


def _stress_sections(state: _StaticState, elements: np.ndarray, what: str) -> _StressSections:
    elements = np.asarray(elements, dtype=np.int64).reshape(-1)
    mw = state.model
    if elements.size and (elements.min() < 0 or elements.max() >= mw.n_elements):
        raise ModelError(f"{what}: element index outside 0..{mw.n_elements - 1}")
    a, iy, iz = mw.area[elements], mw.inertia_y[elements], mw.inertia_z[elements]
    sy, sz = _section_moduli(a, iy, iz)
    slot = np.full(mw.n_elements, -1)
    slot[state.idx] = np.arange(state.idx.size)
    s = slot[elements]
    hit = s >= 0
    d = state.d
    da, diy, diz = d.area[s[hit]], d.inertia_y[s[hit]], d.inertia_z[s[hit]]
    d_sy = (diy * a[hit] + iy[hit] * da) / (6.0 * sy[hit])
    d_sz = (diz * a[hit] + iz[hit] * da) / (6.0 * sz[hit])
    d_coef = np.stack([-da / a[hit] ** 2, -d_sy / sy[hit] ** 2, -d_sz / sz[hit] ** 2], axis=1)
    return _StressSections(elements=elements, q=state.end_forces()[elements], a=a, sy=sy, sz=sz,
                           hit=hit, var=state.var[s[hit]], d_coef=d_coef)


def stress_gradients(model: FrameModel, case: LoadCase, smap: SectionMap, x: np.ndarray,
                     elements: np.ndarray, backend: str = "auto") -> Sensitivity:
    """The fibre stress of the given elements [force/length^2] and d stress / d x (r, p).

    The stress is :func:`fabgen.analysis.strength.element_stress_pa` with its
    rectangle_section_moduli (written out here, the solver does not import the analysis layer):
    max over both ends of |N|/A + |My|/Sy + |Mz|/Sz, S = I / (depth / 2), from the local end
    forces Q of the linear static solve of ``case`` (loads as :func:`static_gradients` takes).
    Its gradient is that of the end and the signs that give the stress at x: exact where no two
    ends tie and no force that enters is zero (where the stress has a kink).
    """
    state = _static_state(model, case, smap, x, backend)
    st = _stress_sections(state, elements, "stress_gradients")
    ends = st.q.reshape(-1, 2, 6)
    per_end = (np.abs(ends[:, :, 0]) / st.a[:, None] + np.abs(ends[:, :, 4]) / st.sy[:, None]
               + np.abs(ends[:, :, 5]) / st.sz[:, None])
    end = np.argmax(per_end, axis=1)
    r = np.arange(st.elements.size)
    stress = per_end[r, end]
    comp = 6 * end[:, None] + np.array([0, 4, 5])  # (r, 3) N, My, Mz of the governing end
    forces = st.q[r[:, None], comp]
    coef = np.stack([1.0 / st.a, 1.0 / st.sy, 1.0 / st.sz], axis=1)
    v = np.zeros((st.elements.size, 12))
    v[r[:, None], comp] = np.sign(forces) * coef
    grad = state.end_force_gradient(r, st.elements, v, st.elements.size)
    # the section's own part: |N| d(1/A) + |My| d(1/Sy) + |Mz| d(1/Sz) for grouped elements
    np.add.at(grad, (r[st.hit], st.var), np.einsum("ki,ki->k", np.abs(forces[st.hit]), st.d_coef))
    return Sensitivity(values=stress, gradient=grad)


def buckling_gradients(model: FrameModel, case: LoadCase, smap: SectionMap, x: np.ndarray,
                       backend: str = "auto", *, tol: float = 0.0,
                       state: _StaticState | None = None,
                       factor_cache: list | None = None) -> Sensitivity:
    """The lowest positive linear buckling load factor of ``case`` on ``with_widths(model, smap,
    x)``, as :func:`fabgen.solver.buckling.solve_buckling` computes it, and its gradient (1, p)
    [1 / length].

    With (K + lambda K_g(T)) phi = 0, mu = 1/lambda, phi^T K phi = 1:
    d mu = -phi^T (dK_g|_T + mu dK) phi - sum_e g_e dT_e, g_e = phi_e^T K_g,e(T = 1) phi_e, where
    the axial forces T = -Q_1 of the pre-buckling state change with the section directly and
    through u (a second adjoint solve). Exact for a distinct lowest factor (a FabgenWarning
    where the two lowest coincide). Loads as :func:`static_gradients` takes.
    tol : ARPACK's relative accuracy of the eigenpairs (0: machine precision, as solve_buckling)
    state : a :func:`static_state` of the same arguments, whose factorisation the eigensolver
    shares
    """
    from fabgen.solver.buckling import solve_buckling

    linear = model.replace(geometric_stiffness=False)
    state = state or _static_state(linear, case, smap, x, backend, factor_cache)
    mw = state.model
    axial = -state.end_forces()[:, 0]
    if state.dofs.n_free <= 400:  # solve_buckling's dense range
        result = solve_buckling(mw, case, n_modes=2, backend=backend)
        lams, phi = result.load_factors, result.mode_shapes[0].reshape(-1)
    else:
        import scipy.sparse.linalg as spla

        g_ff, _ = assemble(mw, state.dofs, "geometric", rot=state.rot, axial_force=axial,
                           reaction_rows=False)
        nf = state.dofs.n_free
        kinv = spla.LinearOperator((nf, nf), matvec=state.factor.solve, dtype=np.float64)
        mu2, vec = spla.eigsh((-g_ff).tocsr(), k=2, M=state.k_ff, Minv=kinv, which="LA",
                              v0=np.ones(nf), tol=tol)  # fixed start: reproducible
        order = np.argsort(-mu2)
        mu2, vec = mu2[order], vec[:, order]
        if not mu2[0] > 0:
            raise UnstableStructureError("the load case puts no member in compression: no"
                                         " buckling load factor")
        lams = 1.0 / mu2[mu2 > 0]
        phi = np.zeros(mw.n_dof)
        phi[state.dofs.free] = vec[:, 0]
    _warn_repeated(lams, "buckling_gradients")
    lam = float(lams[0])
    mu = 1.0 / lam
    pf = phi[state.dofs.free]
    phi = phi / np.sqrt(pf @ (state.k_ff @ pf))
    rot = state.rot
    phi_loc = _to_local(rot, phi[element_dofs(mw)])  # (m, 12)
    unit = el.local_geometric_stiffness(mw, np.ones(mw.n_elements))
    g_e = np.einsum("ei,eij,ej->e", phi_loc, unit, phi_loc)
    idx = state.idx
    dg = local_geometric_derivative(mw, axial[idx], state.d, idx)
    pl = phi_loc[idx]
    direct = (np.einsum("ei,eij,ej->e", pl, dg, pl) + mu * np.einsum("ei,eij,ej->e", pl, state.dk, pl))
    d_mu = -_per_variable(direct[None], state.var, state.p)
    # - sum_e g_e dT_e = + sum_e g_e d Q_e[0]
    v = np.zeros((mw.n_elements, 12))
    v[:, 0] = g_e
    d_mu = d_mu + state.end_force_gradient(np.zeros(mw.n_elements, dtype=np.int64),
                                           np.arange(mw.n_elements), v, 1)
    return Sensitivity(values=np.array([lam]), gradient=-lam * lam * d_mu)


def fibre_stress_gradients(model: FrameModel, case: LoadCase, smap: SectionMap, x: np.ndarray,
                           elements: np.ndarray, backend: str = "auto", *,
                           state: _StaticState | None = None) -> tuple[Sensitivity, Sensitivity]:
    """The largest tensile and compressive fibre stresses of the given elements
    [force/length^2], as :func:`fabgen.analysis.strength.fibre_stresses_pa` has them (over both
    ends, N/A + |My|/Sy + |Mz|/Sz and -N/A + |My|/Sy + |Mz|/Sz with N tension positive, at
    least 0), and their gradients (r, p); one static solve for both. Exact away from the
    kinks :func:`stress_gradients` names, and where a stress is not 0. ``state``: a
    :func:`static_state` of the same arguments, to share its solve."""
    state = state or _static_state(model, case, smap, x, backend)
    st = _stress_sections(state, elements, "fibre_stress_gradients")
    q, a, sy, sz, hit = st.q, st.a, st.sy, st.sz, st.hit
    ends = q.reshape(-1, 2, 6)
    end_sign = np.array([-1.0, 1.0])  # tension N at each end from Q's axial components
    n_force = end_sign[None, :] * ends[:, :, 0]
    bend = np.abs(ends[:, :, 4]) / sy[:, None] + np.abs(ends[:, :, 5]) / sz[:, None]
    r = np.arange(st.elements.size)
    out = []
    for axial in (1.0, -1.0):  # tension, compression
        per_end = axial * n_force / a[:, None] + bend
        end = np.argmax(per_end, axis=1)
        value = np.maximum(per_end[r, end], 0.0)
        comp = 6 * end[:, None] + np.array([0, 4, 5])
        forces = q[r[:, None], comp]
        coef = np.stack([axial * end_sign[end] / a, np.sign(forces[:, 1]) / sy,
                         np.sign(forces[:, 2]) / sz], axis=1)
        v = np.zeros((st.elements.size, 12))
        v[r[:, None], comp] = coef
        grad = state.end_force_gradient(r, st.elements, v, st.elements.size)
        # the section's own part: N d(1/A) + |My| d(1/Sy) + |Mz| d(1/Sz) (grouped elements)
        signed = np.stack([axial * end_sign[end] * forces[:, 0], np.abs(forces[:, 1]),
                           np.abs(forces[:, 2])], axis=1)[hit]
        np.add.at(grad, (r[hit], st.var), np.einsum("ki,ki->k", signed, st.d_coef))
        grad[value <= 0.0] = 0.0
        out.append(Sensitivity(values=value, gradient=grad))
    return out[0], out[1]
