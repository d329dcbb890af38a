"""The frame model as plain arrays, validated once at construction.

Units are whatever is consistent (the solver is unit-agnostic): e.g. N, m, Pa, kg/m^3, or kip, in,
ksi, kip s^2/in^4. Every per-element property may be given as a scalar, which broadcasts.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from fabgen.errors import ModelError

DOF_NAMES = ("Dx", "Dy", "Dz", "Rx", "Ry", "Rz")

_ELEMENT_FIELDS = (
    "area",
    "shear_area_y",
    "shear_area_z",
    "torsion_j",
    "inertia_y",
    "inertia_z",
    "roll_rad",
    "youngs_modulus",
    "shear_modulus",
    "density",
    "element_extra_mass",
)
_POSITIVE_FIELDS = ("area", "torsion_j", "inertia_y", "inertia_z", "youngs_modulus", "shear_modulus")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True, kw_only=True)
class FrameModel:
    """A 3D frame of two-node beam elements (6 DOF per node: Dx Dy Dz Rx Ry Rz, global axes).

    nodes : (n, 3) float64 [length]
    elements : (m, 2) int64, 0-based node indices; local x runs from column 0 to column 1
    area, shear_area_y, shear_area_z : (m,) [length^2]; shear areas only used with shear_deformation
    torsion_j, inertia_y, inertia_z : (m,) [length^4] (local axes)
    roll_rad : (m,) [rad] roll of the local y/z axes about local x (Frame3DD convention)
    youngs_modulus, shear_modulus : (m,) [force/length^2]
    density : (m,) [mass/length^3] (only used for self-weight and mass)
    element_extra_mass : (m,) [mass] lumped half to each end's translations (modal only)
    supports : (n, 6) bool, True = restrained DOF
    node_radius : (n,) [length] rigid zone; the elastic stiffness uses Le = L - r1 - r2
    node_mass : (n,) [mass]; node_inertia : (n, 3) [mass length^2] (global axes), modal only
    spring_nodes : (k, 2) int64 node pairs joined by zero-length springs (the joints between parts
        that share a place: :mod:`fabgen.analysis.connections`); spring_stiffness : (k, 6) their
        stiffness per global DOF (Dx Dy Dz [force/length], Rx Ry Rz [force length/rad]); the
        spring adds k (u_b - u_a)^2 / 2 per DOF. None: no springs
    shear_deformation : Timoshenko shear terms in the element stiffness
    geometric_stiffness : include the axial-force geometric stiffness (Frame3DD's quasi-Newton)
    geometric_tol : RMS relative equilibrium error that ends the geometric iteration
    """

    nodes: np.ndarray
    elements: np.ndarray
    area: np.ndarray
    torsion_j: np.ndarray
    inertia_y: np.ndarray
    inertia_z: np.ndarray
    youngs_modulus: np.ndarray
    shear_modulus: np.ndarray
    supports: np.ndarray
    shear_area_y: np.ndarray | float = 0.0
    shear_area_z: np.ndarray | float = 0.0
    roll_rad: np.ndarray | float = 0.0
    density: np.ndarray | float = 0.0
    element_extra_mass: np.ndarray | float = 0.0
    node_radius: np.ndarray | float = 0.0
    node_mass: np.ndarray | float = 0.0
    node_inertia: np.ndarray | float = 0.0
    spring_nodes: np.ndarray | None = None
    spring_stiffness: np.ndarray | None = None
    shear_deformation: bool = False
    geometric_stiffness: bool = False
    geometric_tol: float = 1e-9
    max_geometric_iterations: int = 500
    _lengths: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        nodes = np.asarray(self.nodes, dtype=np.float64)
        if nodes.ndim != 2 or nodes.shape[1] != 3:
            raise ModelError(f"nodes must have shape (n, 3), got {nodes.shape}")
        if not np.all(np.isfinite(nodes)):
            bad = np.flatnonzero(~np.all(np.isfinite(nodes), axis=1))
            raise ModelError(f"node {bad[0] + 1} has a non-finite coordinate")
        n = nodes.shape[0]
        elements = np.asarray(self.elements)
        if elements.ndim != 2 or elements.shape[1] != 2:
            raise ModelError(f"elements must have shape (m, 2), got {elements.shape}")
        if elements.size and not np.issubdtype(elements.dtype, np.integer):
            if not np.all(elements == np.round(elements)):
                raise ModelError("element node indices must be integers")
        elements = elements.astype(np.int64)
        m = elements.shape[0]
        bad = np.flatnonzero((elements < 0).any(axis=1) | (elements >= n).any(axis=1))
        if bad.size:
            e = bad[0]
            raise ModelError(
                f"element {e + 1} references undefined node "
                f"{int(elements[e][(elements[e] < 0) | (elements[e] >= n)][0]) + 1} (model has {n} nodes)"
            )
        same = np.flatnonzero(elements[:, 0] == elements[:, 1])
        if same.size:
            raise ModelError(f"element {same[0] + 1} connects node {elements[same[0], 0] + 1} to itself")
        object.__setattr__(self, "nodes", _readonly(nodes))
        object.__setattr__(self, "elements", _readonly(elements))
        for name in _ELEMENT_FIELDS:
            value = np.asarray(getattr(self, name), dtype=np.float64)
            try:
                value = np.broadcast_to(value, (m,))
            except ValueError:
                raise ModelError(f"{name} must be a scalar or have shape ({m},), got {value.shape}") from None
            if not np.all(np.isfinite(value)):
                raise ModelError(f"{name} of element {np.flatnonzero(~np.isfinite(value))[0] + 1} is not finite")
            object.__setattr__(self, name, _readonly(value))
        for name in _POSITIVE_FIELDS:
            bad = np.flatnonzero(getattr(self, name) <= 0)
            if bad.size:
                raise ModelError(
                    f"element {bad[0] + 1}: {name} must be positive, got {getattr(self, name)[bad[0]]:g}"
                )
        if self.shear_deformation:
            for name in ("shear_area_y", "shear_area_z"):
                bad = np.flatnonzero(getattr(self, name) <= 0)
                if bad.size:
                    raise ModelError(
                        f"element {bad[0] + 1}: {name} must be positive with shear deformation, "
                        f"got {getattr(self, name)[bad[0]]:g}"
                    )
        for name in ("density", "element_extra_mass"):
            bad = np.flatnonzero(getattr(self, name) < 0)
            if bad.size:
                raise ModelError(f"element {bad[0] + 1}: {name} must not be negative")
        supports = np.asarray(self.supports, dtype=bool)
        try:
            supports = np.broadcast_to(supports, (n, 6))
        except ValueError:
            raise ModelError(f"supports must have shape ({n}, 6), got {supports.shape}") from None
        object.__setattr__(self, "supports", _readonly(supports))
        for name, shape in (("node_radius", (n,)), ("node_mass", (n,)), ("node_inertia", (n, 3))):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            try:
                value = np.broadcast_to(value, shape)
            except ValueError:
                raise ModelError(f"{name} must be a scalar or have shape {shape}, got {value.shape}") from None
            if np.any(value < 0) or not np.all(np.isfinite(value)):
                raise ModelError(f"{name} must be finite and non-negative")
            object.__setattr__(self, name, _readonly(value))
        self._check_springs(n)
        d = nodes[elements[:, 1]] - nodes[elements[:, 0]]
        lengths = np.sqrt(np.einsum("ij,ij->i", d, d))
        zero = np.flatnonzero(lengths <= 1e-12 * max(1.0, float(np.abs(nodes).max(initial=0.0))))
        if zero.size:
            e = zero[0]
            raise ModelError(
                f"element {e + 1} has zero length (nodes {elements[e, 0] + 1} and {elements[e, 1] + 1} coincide)"
            )
        eff = lengths - self.node_radius[elements[:, 0]] - self.node_radius[elements[:, 1]]
        bad = np.flatnonzero(eff <= 0)
        if bad.size:
            raise ModelError(f"element {bad[0] + 1}: rigid node radii are longer than the element")
        object.__setattr__(self, "_lengths", _readonly(lengths))

    def _check_springs(self, n: int) -> None:
        if self.spring_nodes is None and self.spring_stiffness is None:
            return
        pairs = np.asarray(self.spring_nodes if self.spring_nodes is not None else np.zeros((0, 2)))
        k = np.asarray(self.spring_stiffness if self.spring_stiffness is not None
                       else np.zeros((0, 6)), dtype=np.float64)
        if pairs.ndim != 2 or pairs.shape[1] != 2 or k.shape != (len(pairs), 6):
            raise ModelError(f"spring_nodes must be (k, 2) and spring_stiffness (k, 6), got"
                             f" {pairs.shape} and {k.shape}")
        pairs = pairs.astype(np.int64)
        if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
            raise ModelError(f"a spring references a node outside 1..{n}")
        if np.any(pairs[:, 0] == pairs[:, 1]):
            raise ModelError("a spring joins a node to itself")
        if not np.all(np.isfinite(k)) or np.any(k < 0):
            raise ModelError("spring stiffness must be finite and non-negative")
        object.__setattr__(self, "spring_nodes", _readonly(pairs))
        object.__setattr__(self, "spring_stiffness", _readonly(k))

    @property
    def n_springs(self) -> int:
        return 0 if self.spring_nodes is None else int(self.spring_nodes.shape[0])

    def spring_forces(self, displacements: np.ndarray) -> np.ndarray:
        """(k, 6) force each spring applies to its second node [force, force length]:
        -k (u_b - u_a) per global DOF; displacements (n, 6)."""
        if not self.n_springs:
            return np.zeros((0, 6))
        d = np.asarray(displacements)
        a, b = self.spring_nodes[:, 0], self.spring_nodes[:, 1]
        return -self.spring_stiffness * (d[b] - d[a])

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.elements.shape[0])

    @property
    def n_dof(self) -> int:
        return 6 * self.n_nodes

    @property
    def lengths(self) -> np.ndarray:
        """(m,) node-to-node element length L [length]."""
        return self._lengths

    @property
    def effective_lengths(self) -> np.ndarray:
        """(m,) Le = L - r1 - r2 [length], used by the elastic stiffness and uniform loads."""
        r = self.node_radius
        return self._lengths - r[self.elements[:, 0]] - r[self.elements[:, 1]]

    def replace(self, **changes) -> "FrameModel":
        """A copy with some fields changed (validated again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        values.update(changes)
        return FrameModel(**values)
