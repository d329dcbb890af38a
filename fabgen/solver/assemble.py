"""Global matrices: DOF numbering (free DOFs first, fixed last) and chunked COO -> CSR assembly."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from fabgen.solver import elements as el
from fabgen.solver.model import FrameModel

CHUNK_ELEMENTS = 65_536


@dataclass(frozen=True, slots=True, kw_only=True)
class DofMap:
    """Equation numbering of the 6n global DOFs (global DOF g = 6 * node + component).

    equation : (6n,) int64, equation number of each global DOF; free DOFs get 0..n_free-1 in node
        order, restrained DOFs n_free.. (numbering them last avoids boolean masking of K)
    free : (n_free,) global DOFs in equation order; fixed : (n_fixed,) the same for restrained DOFs
    whole_nodes : every node is either fully free or fully restrained (AMG may use 6x6 blocks)
    """

    equation: np.ndarray
    free: np.ndarray
    fixed: np.ndarray
    whole_nodes: bool

    @property
    def n_free(self) -> int:
        return int(self.free.size)

    @classmethod
    def of(cls, model: FrameModel) -> "DofMap":
        s = model.supports.reshape(-1)
        free = np.flatnonzero(~s)
        fixed = np.flatnonzero(s)
        eq = np.empty(s.size, dtype=np.int64)
        eq[free] = np.arange(free.size)
        eq[fixed] = free.size + np.arange(fixed.size)
        per_node = model.supports.sum(axis=1)
        whole = bool(np.all((per_node == 0) | (per_node == 6)))
        return cls(equation=eq, free=free, fixed=fixed, whole_nodes=whole)


def element_dofs(model: FrameModel) -> np.ndarray:
    """(m, 12) global DOF indices of each element's end DOFs."""
    e = model.elements
    comp = np.arange(6)
    return np.concatenate([6 * e[:, :1] + comp, 6 * e[:, 1:] + comp], axis=1)


def _element_global(model: FrameModel, kind: str, rot: np.ndarray, sel: slice, axial_force) -> np.ndarray:
    if kind == "stiffness":
        af = None if axial_force is None else axial_force[sel]
        return el.to_global(el.local_stiffness(model, af, sel), rot[sel])
    if kind == "geometric":
        return el.to_global(el.local_geometric_stiffness(model, axial_force[sel], sel), rot[sel])
    if kind == "consistent_mass":
        return el.to_global(el.local_consistent_mass(model, sel), rot[sel])
    if kind == "lumped_mass":
        return el.global_lumped_mass(model, rot[sel], sel)
    raise ValueError(f"unknown matrix kind {kind!r}")


def _spring_triplets(model: FrameModel, dofs: DofMap, idx_dtype) -> tuple:
    """COO triplets of the zero-length springs: +k on each node's diagonal, -k between them."""
    comp = np.arange(6)
    a = dofs.equation[6 * model.spring_nodes[:, :1] + comp].reshape(-1).astype(idx_dtype)
    b = dofs.equation[6 * model.spring_nodes[:, 1:] + comp].reshape(-1).astype(idx_dtype)
    k = model.spring_stiffness.reshape(-1)
    nz = k > 0
    a, b, k = a[nz], b[nz], k[nz]
    return (np.concatenate([a, b, a, b]), np.concatenate([a, b, b, a]),
            np.concatenate([k, k, -k, -k]))


def assemble(
    model: FrameModel,
    dofs: DofMap,
    kind: str = "stiffness",
    *,
    rot: np.ndarray | None = None,
    axial_force: np.ndarray | None = None,
    reaction_rows: bool = True,
    node_diagonal: np.ndarray | None = None,
) -> tuple[sp.csr_matrix, sp.csr_matrix | None]:
    """Assemble a global matrix in equation numbering, split into the free block and the fixed rows.

    kind : "stiffness" (elastic, plus geometric when ``axial_force`` (m,) [force] is given;
        with the model's zero-length springs),
        "geometric", "consistent_mass" or "lumped_mass"
    node_diagonal : (n, 6) extra diagonal terms (node masses and inertias)
    Returns (A_ff (n_free, n_free) CSR, A_r (n_fixed, 6n) CSR or None).
    """
    if (kind == "stiffness" and axial_force is None and node_diagonal is None
            and model.n_springs and model.n_dof <= SPRING_CACHE_MAX_DOF):
        return _with_springs(model, dofs, rot, reaction_rows)
    if rot is None:
        rot = el.local_axes(model)
    m = model.n_elements
    ndof = model.n_dof
    nf = dofs.n_free
    idx_dtype = np.int32 if ndof < 2**31 - 1 else np.int64
    eq = dofs.equation[element_dofs(model)].astype(idx_dtype)  # (m, 12)
    rows = np.empty(m * 144, dtype=idx_dtype)
    cols = np.empty(m * 144, dtype=idx_dtype)
    data = np.empty(m * 144, dtype=np.float64)
    for start in range(0, m, CHUNK_ELEMENTS):
        sel = slice(start, min(m, start + CHUNK_ELEMENTS))
        ke = _element_global(model, kind, rot, sel, axial_force)
        e = eq[sel]
        out = slice(144 * sel.start, 144 * sel.stop)
        rows[out] = np.repeat(e, 12, axis=1).reshape(-1)
        cols[out] = np.tile(e, (1, 12)).reshape(-1)
        data[out] = ke.reshape(-1)
    if kind == "stiffness" and model.n_springs:
        sr, sc, sv = _spring_triplets(model, dofs, idx_dtype)
        rows, cols, data = (np.concatenate([rows, sr]), np.concatenate([cols, sc]),
                            np.concatenate([data, sv]))
    if node_diagonal is not None:
        diag = np.asarray(node_diagonal, dtype=np.float64).reshape(-1)
        nz = np.flatnonzero(diag)
        rows = np.concatenate([rows, dofs.equation[nz].astype(idx_dtype)])
        cols = np.concatenate([cols, dofs.equation[nz].astype(idx_dtype)])
        data = np.concatenate([data, diag[nz]])
    if dofs.fixed.size == 0:
        a_ff = sp.coo_matrix((data, (rows, cols)), shape=(nf, nf)).tocsr()
        return a_ff, (sp.csr_matrix((0, ndof)) if reaction_rows else None)
    keep = (rows < nf) & (cols < nf)
    a_ff = sp.coo_matrix((data[keep], (rows[keep], cols[keep])), shape=(nf, nf)).tocsr()
    a_r = None
    if reaction_rows:
        r = rows >= nf
        a_r = sp.coo_matrix((data[r], (rows[r] - nf, cols[r])), shape=(ndof - nf, ndof)).tocsr()
    return a_ff, a_r


#: models up to this size keep their elements' stiffness between solves that change only the
#: springs (the as-built contact passes: 46 solves of one frame in a verify of dmw-2017)
SPRING_CACHE_MAX_DOF = 50_000
_ELEMENT_CACHE: dict[bytes, tuple] = {}


def _fingerprint(model: FrameModel, dofs: DofMap) -> bytes:
    """A digest of everything the elements' stiffness and its equation numbering depend on."""
    import hashlib

    h = hashlib.blake2b(digest_size=20)
    for name in ("nodes", "elements", "area", "shear_area_y", "shear_area_z", "torsion_j",
                 "inertia_y", "inertia_z", "roll_rad", "youngs_modulus", "shear_modulus",
                 "node_radius"):
        a = np.ascontiguousarray(getattr(model, name))
        h.update(name.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    h.update(np.ascontiguousarray(dofs.equation).tobytes())
    h.update(bytes([bool(model.shear_deformation)]))
    return h.digest()


def _with_springs(model: FrameModel, dofs: DofMap, rot, reaction_rows: bool):
    """The stiffness of a model with springs: its elements' part assembled once (kept for the
    last few frames seen) plus the springs' part, which is all that changes between the as-built
    contact passes. The same matrices as a full assembly, to round-off."""
    key = _fingerprint(model, dofs)
    cached = _ELEMENT_CACHE.get(key)
    if cached is None:
        bare = model.replace(spring_nodes=None, spring_stiffness=None)
        cached = assemble(bare, dofs, "stiffness", rot=rot, reaction_rows=True)
        if len(_ELEMENT_CACHE) >= 4:
            _ELEMENT_CACHE.pop(next(iter(_ELEMENT_CACHE)))
        _ELEMENT_CACHE[key] = cached
    k_el, r_el = cached
    ndof, nf = model.n_dof, dofs.n_free
    idx_dtype = np.int32 if ndof < 2**31 - 1 else np.int64
    rows, cols, data = _spring_triplets(model, dofs, idx_dtype)
    keep = (rows < nf) & (cols < nf)
    k_sp = sp.coo_matrix((data[keep], (rows[keep], cols[keep])), shape=(nf, nf)).tocsr()
    a_ff = (k_el + k_sp).tocsr()
    a_ff.sort_indices()
    a_r = None
    if reaction_rows:
        r = rows >= nf
        a_r = (r_el + sp.coo_matrix((data[r], (rows[r] - nf, cols[r])),
                                    shape=(ndof - nf, ndof)).tocsr()).tocsr()
    return a_ff, a_r


def rigid_body_modes(model: FrameModel, dofs: DofMap) -> np.ndarray:
    """(n_free, 6) rigid-body translations and rotations (about the centroid) at the free DOFs."""
    p = model.nodes - model.nodes.mean(axis=0)
    n = model.n_nodes
    b = np.zeros((n, 6, 6))
    for i in range(3):
        b[:, i, i] = 1.0
        b[:, 3 + i, 3 + i] = 1.0
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    # rotation about x: u = (0, -z, y); about y: (z, 0, -x); about z: (-y, x, 0)
    b[:, 1, 3], b[:, 2, 3] = -z, y
    b[:, 0, 4], b[:, 2, 4] = z, -x
    b[:, 0, 5], b[:, 1, 5] = -y, x
    return b.reshape(6 * n, 6)[dofs.free]
