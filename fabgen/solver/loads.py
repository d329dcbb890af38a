"""Static load cases and their equivalent nodal loads (Frame3DD's fixed-end-force formulas)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.errors import ModelError
from fabgen.solver.model import FrameModel


def _arr(value, shape_tail: tuple[int, ...], dtype=np.float64) -> np.ndarray:
    a = np.asarray(value if value is not None else np.zeros((0, *shape_tail)), dtype=dtype)
    a = a.reshape((-1, *shape_tail)) if a.size or a.ndim != len(shape_tail) + 1 else a
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadCase:
    """One static load case. Element indices are 0-based; element loads are in local axes.

    nodal : (n, 6) [force, force·length] nodal forces and moments, global axes (None = none)
    gravity : (3,) [length/time²] acceleration for self-weight, global axes
    prescribed : (n, 6) [length, rad] displacements of restrained DOFs (None = zero)
    uniform_elements (k,) int, uniform_loads (k, 3) [force/length] wx wy wz over Le
    trapezoid_elements (k,) int, trapezoid_loads (k, 3, 4): per local axis x1 x2 w1 w2 (x from node 1)
    point_elements (k,) int, point_loads (k, 4): Px Py Pz [force] and x [length] from node 1
    temperature_elements (k,) int, temperature_loads (k, 7): alpha [1/deg], hy hz [length],
        dTy+ dTy- dTz+ dTz- [deg]
    """

    nodal: np.ndarray | None = None
    gravity: np.ndarray | tuple = (0.0, 0.0, 0.0)
    prescribed: np.ndarray | None = None
    uniform_elements: np.ndarray | None = None
    uniform_loads: np.ndarray | None = None
    trapezoid_elements: np.ndarray | None = None
    trapezoid_loads: np.ndarray | None = None
    point_elements: np.ndarray | None = None
    point_loads: np.ndarray | None = None
    temperature_elements: np.ndarray | None = None
    temperature_loads: np.ndarray | None = None
    name: str = ""

    def __post_init__(self) -> None:
        g = np.asarray(self.gravity, dtype=np.float64).reshape(3)
        g = np.array(g)
        g.setflags(write=False)
        object.__setattr__(self, "gravity", g)
        for name in ("nodal", "prescribed"):
            v = getattr(self, name)
            if v is not None:
                v = np.array(v, dtype=np.float64)
                if v.ndim != 2 or v.shape[1] != 6:
                    raise ModelError(f"LoadCase.{name} must have shape (n, 6), got {v.shape}")
                v.setflags(write=False)
                object.__setattr__(self, name, v)
        for stem, tail in (("uniform", (3,)), ("trapezoid", (3, 4)), ("point", (4,)), ("temperature", (7,))):
            e = _arr(getattr(self, f"{stem}_elements"), (), dtype=np.int64)
            v = _arr(getattr(self, f"{stem}_loads"), tail)
            if e.shape[0] != v.shape[0]:
                raise ModelError(f"LoadCase: {stem}_elements and {stem}_loads have different lengths")
            object.__setattr__(self, f"{stem}_elements", e)
            object.__setattr__(self, f"{stem}_loads", v)

    @property
    def has_temperature(self) -> bool:
        return self.temperature_elements.size > 0

    @property
    def has_mechanical(self) -> bool:
        return bool(
            (self.nodal is not None and np.any(self.nodal))
            or np.any(self.gravity)
            or (self.prescribed is not None and np.any(self.prescribed))
            or self.uniform_elements.size
            or self.trapezoid_elements.size
            or self.point_elements.size
        )

    def check(self, model: FrameModel) -> None:
        """Raise ModelError when the case does not fit the model."""
        n, m = model.n_nodes, model.n_elements
        for name in ("nodal", "prescribed"):
            v = getattr(self, name)
            if v is not None and v.shape[0] != n:
                raise ModelError(f"LoadCase.{name} has {v.shape[0]} rows, the model has {n} nodes")
        for stem in ("uniform", "trapezoid", "point", "temperature"):
            e = getattr(self, f"{stem}_elements")
            bad = e[(e < 0) | (e >= m)]
            if bad.size:
                raise ModelError(f"{stem} load on undefined element {int(bad[0]) + 1} (model has {m})")
        if self.prescribed is not None:
            bad = np.argwhere((self.prescribed != 0) & ~model.supports)
            if bad.size:
                node, dof = bad[0]
                raise ModelError(
                    f"prescribed displacement at node {node + 1} DOF {dof + 1} which is not restrained"
                )
        L = model.lengths
        x = self.point_loads[:, 3]
        bad = np.flatnonzero((x < 0) | (x > L[self.point_elements]))
        if bad.size:
            raise ModelError(f"point load on element {self.point_elements[bad[0]] + 1} lies outside the element")
        t = self.trapezoid_loads
        Lt = L[self.trapezoid_elements][:, None]
        bad = np.flatnonzero(np.any((t[:, :, 0] < 0) | (t[:, :, 0] > t[:, :, 1]) | (t[:, :, 1] > Lt), axis=1))
        if bad.size:
            raise ModelError(
                f"trapezoidal load on element {self.trapezoid_elements[bad[0]] + 1} needs 0 <= x1 <= x2 <= L"
            )


def _local_to_global_ends(f_local: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """(k, 12) local end forces -> global, rotating each 3-vector by Rᵀ."""
    f = f_local.reshape(-1, 4, 3)
    return np.einsum("eap,eba->ebp", rot, f).reshape(-1, 12)


def equivalent_loads(model: FrameModel, case: LoadCase, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Equivalent element end loads in global axes, (m, 12) each: (mechanical, temperature).

    These are the loads the element applies to its nodes (Frame3DD's eqF_mech / eqF_temp).
    """
    m = model.n_elements
    L, Le = model.lengths, model.effective_lengths
    mech = np.zeros((m, 12))
    temp = np.zeros((m, 12))
    g = case.gravity
    if np.any(g):
        w = model.density * model.area * L
        mech[:, 0:3] = (w / 2.0)[:, None] * g
        mech[:, 6:9] = (w / 2.0)[:, None] * g
        y, z = rot[:, 1], rot[:, 2]
        a_g = y * (z @ g)[:, None] - z * (y @ g)[:, None]  # (y zᵀ - z yᵀ) g
        c = (w * L / 12.0)[:, None]
        mech[:, 3:6] = -c * a_g
        mech[:, 9:12] = c * a_g
    from fabgen.solver.elements import shear_factors

    ksy_all, ksz_all = shear_factors(model)
    if case.uniform_elements.size:
        e = case.uniform_elements
        u = case.uniform_loads
        le = Le[e]
        f = np.zeros((e.size, 12))
        f[:, 0:3] = u * (le / 2.0)[:, None]
        f[:, 6:9] = f[:, 0:3]
        f[:, 4] = -u[:, 2] * le * le / 12.0
        f[:, 10] = -f[:, 4]
        f[:, 5] = u[:, 1] * le * le / 12.0
        f[:, 11] = -f[:, 5]
        np.add.at(mech, e, _local_to_global_ends(f, rot[e]))
    if case.trapezoid_elements.size:
        e = case.trapezoid_elements
        t = case.trapezoid_loads
        ln = L[e]
        ksy, ksz = ksy_all[e], ksz_all[e]
        f = np.zeros((e.size, 12))
        x1, x2, w1, w2 = (t[:, 0, i] for i in range(4))
        f[:, 0] = (
            3.0 * (w1 + w2) * ln * (x2 - x1) - (2.0 * w2 + w1) * x2 * x2 + (w2 - w1) * x2 * x1 + (2.0 * w1 + w2) * x1 * x1
        ) / (6.0 * ln)
        f[:, 6] = (-(2.0 * w1 + w2) * x1 * x1 + (2.0 * w2 + w1) * x2 * x2 - (w2 - w1) * x1 * x2) / (6.0 * ln)
        for axis, (iv1, iv2, im1, im2) in ((1, (1, 7, 5, 11)), (2, (2, 8, 4, 10))):
            x1, x2, w1, w2 = (t[:, axis, i] for i in range(4))
            r1o = ((2.0 * w1 + w2) * x1 * x1 - (w1 + 2.0 * w2) * x2 * x2 + 3.0 * (w1 + w2) * ln * (x2 - x1)
                   - (w1 - w2) * x1 * x2) / (6.0 * ln)  # fmt: skip
            r2o = ((w1 + 2.0 * w2) * x2 * x2 + (w1 - w2) * x1 * x2 - (2.0 * w1 + w2) * x1 * x1) / (6.0 * ln)
            f01 = (
                3.0 * (w2 + 4.0 * w1) * x1**4 - 3.0 * (w1 + 4.0 * w2) * x2**4
                - 15.0 * (w2 + 3.0 * w1) * ln * x1**3 + 15.0 * (w1 + 3.0 * w2) * ln * x2**3
                - 3.0 * (w1 - w2) * x1 * x2 * (x1 * x1 + x2 * x2)
                + 20.0 * (w2 + 2.0 * w1) * ln * ln * x1 * x1 - 20.0 * (w1 + 2.0 * w2) * ln * ln * x2 * x2
                + 15.0 * (w1 - w2) * ln * x1 * x2 * (x1 + x2)
                - 3.0 * (w1 - w2) * x1 * x1 * x2 * x2 - 20.0 * (w1 - w2) * ln * ln * x1 * x2
            ) / 360.0  # fmt: skip
            f02 = (
                3.0 * (w2 + 4.0 * w1) * x1**4 - 3.0 * (w1 + 4.0 * w2) * x2**4
                - 3.0 * (w1 - w2) * x1 * x2 * (x1 * x1 + x2 * x2)
                - 10.0 * (w2 + 2.0 * w1) * ln * ln * x1 * x1 + 10.0 * (w1 + 2.0 * w2) * ln * ln * x2 * x2
                - 3.0 * (w1 - w2) * x1 * x1 * x2 * x2 + 10.0 * (w1 - w2) * ln * ln * x1 * x2
            ) / 360.0  # fmt: skip
            if axis == 1:  # local y load: bending about z, shear factor Ksy
                m1 = -(4.0 * f01 + 2.0 * f02 + ksy * (f01 - f02)) / (ln * ln * (1.0 + ksy))
                m2 = -(2.0 * f01 + 4.0 * f02 - ksy * (f01 - f02)) / (ln * ln * (1.0 + ksy))
                f[:, iv1] = r1o + m1 / ln + m2 / ln
                f[:, iv2] = r2o - m1 / ln - m2 / ln
            else:  # local z load: bending about y, shear factor Ksz
                m1 = (4.0 * f01 + 2.0 * f02 + ksz * (f01 - f02)) / (ln * ln * (1.0 + ksz))
                m2 = (2.0 * f01 + 4.0 * f02 - ksz * (f01 - f02)) / (ln * ln * (1.0 + ksz))
                f[:, iv1] = r1o - m1 / ln - m2 / ln
                f[:, iv2] = r2o + m1 / ln + m2 / ln
            f[:, im1] = m1
            f[:, im2] = m2
        np.add.at(mech, e, _local_to_global_ends(f, rot[e]))
    if case.point_elements.size:
        e = case.point_elements
        p = case.point_loads
        ln = L[e]
        a = p[:, 3]
        b = ln - a
        # Frame3DD pairs the local-y point load with Ksz and the local-z load with Ksy (the
        # opposite of the beam theory used for the stiffness); reproduced here to match exB.
        ksy, ksz = ksy_all[e], ksz_all[e]
        py, pz = p[:, 1], p[:, 2]
        f = np.zeros((e.size, 12))
        f[:, 0] = p[:, 0] * a / ln
        f[:, 6] = p[:, 0] * b / ln
        f[:, 1] = (1.0 / (1.0 + ksz)) * py * b * b * (3.0 * a + b) / ln**3 + (ksz / (1.0 + ksz)) * py * b / ln
        f[:, 7] = (1.0 / (1.0 + ksz)) * py * a * a * (3.0 * b + a) / ln**3 + (ksz / (1.0 + ksz)) * py * a / ln
        f[:, 2] = (1.0 / (1.0 + ksy)) * pz * b * b * (3.0 * a + b) / ln**3 + (ksy / (1.0 + ksy)) * pz * b / ln
        f[:, 8] = (1.0 / (1.0 + ksy)) * pz * a * a * (3.0 * b + a) / ln**3 + (ksy / (1.0 + ksy)) * pz * a / ln
        f[:, 4] = -(1.0 / (1.0 + ksy)) * pz * a * b * b / (ln * ln) - (ksy / (1.0 + ksy)) * pz * a * b / (2.0 * ln)
        f[:, 10] = (1.0 / (1.0 + ksy)) * pz * a * a * b / (ln * ln) + (ksy / (1.0 + ksy)) * pz * a * b / (2.0 * ln)
        f[:, 5] = (1.0 / (1.0 + ksz)) * py * a * b * b / (ln * ln) + (ksz / (1.0 + ksz)) * py * a * b / (2.0 * ln)
        f[:, 11] = -(1.0 / (1.0 + ksz)) * py * a * a * b / (ln * ln) - (ksz / (1.0 + ksz)) * py * a * b / (2.0 * ln)
        np.add.at(mech, e, _local_to_global_ends(f, rot[e]))
    if case.temperature_elements.size:
        e = case.temperature_elements
        t = case.temperature_loads
        alpha, hy, hz = t[:, 0], t[:, 1], t[:, 2]
        if np.any(hy <= 0) or np.any(hz <= 0):
            raise ModelError("temperature load section depths hy, hz must be positive")
        E = model.youngs_modulus[e]
        f = np.zeros((e.size, 12))
        f[:, 6] = alpha * 0.25 * (t[:, 3] + t[:, 4] + t[:, 5] + t[:, 6]) * E * model.area[e]
        f[:, 0] = -f[:, 6]
        f[:, 4] = (alpha / hz) * (t[:, 6] - t[:, 5]) * E * model.inertia_y[e]
        f[:, 10] = -f[:, 4]
        f[:, 5] = (alpha / hy) * (t[:, 3] - t[:, 4]) * E * model.inertia_z[e]
        f[:, 11] = -f[:, 5]
        np.add.at(temp, e, _local_to_global_ends(f, rot[e]))
    return mech, temp


def scatter_element_loads(model: FrameModel, eq: np.ndarray) -> np.ndarray:
    """Sum (m, 12) element end loads into a (6n,) global load vector."""
    from fabgen.solver.assemble import element_dofs

    return np.bincount(element_dofs(model).reshape(-1), weights=eq.reshape(-1), minlength=model.n_dof)
