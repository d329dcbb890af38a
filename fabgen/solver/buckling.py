"""Linear buckling: load factors λ with (K + λ K_g(T)) φ = 0 for the axial forces T of a static case.

Frame3DD has no buckling analysis; this reuses its geometric stiffness (on L, with the shear factors).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from fabgen.errors import UnstableStructureError
from fabgen.solver import elements as el
from fabgen.solver.assemble import DofMap, assemble
from fabgen.solver.loads import LoadCase
from fabgen.solver.model import FrameModel
from fabgen.solver.static import checked_factorize, solve_static

DENSE_MAX_DOF = 400


@dataclass(frozen=True, slots=True, kw_only=True)
class BucklingResult:
    """load_factors : (k,) multiples of the load case at which the structure buckles, lowest first
    mode_shapes : (k, n, 6) buckling mode shapes (arbitrary scale), global axes
    axial_force : (m,) [force] the tension of the reference static case
    """

    load_factors: np.ndarray
    mode_shapes: np.ndarray
    axial_force: np.ndarray


def solve_buckling(model: FrameModel, case: LoadCase, n_modes: int = 4, backend: str = "auto") -> BucklingResult:
    """Lowest positive buckling load factors of ``case`` (linear static pre-buckling state)."""
    linear = model.replace(geometric_stiffness=False)
    static = solve_static(linear, [case], backend=backend)[0]
    axial = -static.element_end_forces[:, 0]
    dofs = DofMap.of(model)
    rot = el.local_axes(model)
    k_ff, _ = assemble(linear, dofs, "stiffness", rot=rot, reaction_rows=False)
    g_ff, _ = assemble(linear, dofs, "geometric", rot=rot, axial_force=axial, reaction_rows=False)
    neg_g = (-g_ff).tocsr()
    nf = dofs.n_free
    k = int(min(n_modes, nf - 1))
    if nf <= DENSE_MAX_DOF:
        mu, vec = sla.eigh(neg_g.toarray(), k_ff.toarray())
        mu, vec = mu[::-1][:k], vec[:, ::-1][:, :k]
    else:
        fac = checked_factorize(k_ff, dofs, model, backend)
        kinv = spla.LinearOperator((nf, nf), matvec=fac.solve, dtype=np.float64)
        mu, vec = spla.eigsh(neg_g, k=k, M=k_ff, Minv=kinv, which="LA",
                             v0=np.ones(k_ff.shape[0]))  # fixed start: reproducible output
        order = np.argsort(-mu)
        mu, vec = mu[order], vec[:, order]
    keep = mu > 0
    if not keep.any():
        raise UnstableStructureError("the load case puts no member in compression: no buckling load factor")
    mu, vec = mu[keep], vec[:, keep]
    shapes = np.zeros((mu.size, model.n_dof))
    shapes[:, dofs.free] = vec.T
    return BucklingResult(load_factors=1.0 / mu, mode_shapes=shapes.reshape(mu.size, model.n_nodes, 6), axial_force=axial)
