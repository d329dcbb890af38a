"""Modal analysis: lowest modes of K φ = ω² M φ by shift-invert Lanczos on a sparse factorization."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from fabgen.solver import elements as el
from fabgen.solver.assemble import DofMap, assemble
from fabgen.solver.model import FrameModel
from fabgen.solver.static import cached_factorize, checked_factorize

DENSE_MAX_DOF = 400
#: an eigenvalue below -this x the largest found is not round-off (the dense path's check)
NEGATIVE_RTOL = 1e-9
#: ARPACK's relative accuracy of the Ritz pairs (its default 0 is machine precision): the
#: eigenvalues agree to 2e-15 with machine precision's on the cuboct n = 16 block, and 52
#: shift-invert solves do instead of 61 (10 modes at 77 k DOF: 3.0 -> 2.5 s)
EIGSH_TOL = 1e-10


@dataclass(frozen=True, slots=True, kw_only=True)
class ModalResult:
    """Natural modes, lowest first.

    frequencies_hz : (k,) [Hz] f = sqrt(|ω²|) / 2π
    eigenvalues : (k,) [rad²/s²] ω² (with the shift removed)
    mode_shapes : (k, n, 6) mass-normalised mode shapes, global axes, zero at restrained DOFs
    total_mass : [mass] structural + extra element + extra node mass
    backend : solver used for the shift-invert factorization
    """

    frequencies_hz: np.ndarray
    eigenvalues: np.ndarray
    mode_shapes: np.ndarray
    total_mass: float
    backend: str
    solve_seconds: float


def mass_matrix(model: FrameModel, dofs: DofMap, rot: np.ndarray, lumped: bool):
    """Free-DOF mass matrix (CSR), element mass plus extra node masses and inertias."""
    node_diag = np.concatenate([np.repeat(model.node_mass[:, None], 3, axis=1), model.node_inertia], axis=1)
    kind = "lumped_mass" if lumped else "consistent_mass"
    m_ff, _ = assemble(model, dofs, kind, rot=rot, reaction_rows=False, node_diagonal=node_diag)
    return m_ff


def solve_modal(
    model: FrameModel,
    n_modes: int = 6,
    *,
    lumped: bool = False,
    shift: float = 0.0,
    backend: str = "auto",
    axial_force: np.ndarray | None = None,
    factor_cache: list | None = None,
) -> ModalResult:
    """The ``n_modes`` lowest natural modes.

    shift : [rad²/s²] factorize K + shift·M instead of K (needed for unsupported structures,
        Frame3DD's ``shift``); the eigenvalues returned are those of K, M.
    factor_cache : see :func:`fabgen.solver.static.cached_factorize` (None: a factorisation of
        this call's own)
    axial_force : (m,) [force] tension for the geometric stiffness (e.g. a static result's
        ``stiffness_axial_force``, as Frame3DD uses the stiffness of the last load case).
    """
    t0 = time.perf_counter()
    dofs = DofMap.of(model)
    rot = el.local_axes(model)
    af = axial_force if (axial_force is not None and model.geometric_stiffness) else None
    k_ff, _ = assemble(model, dofs, "stiffness", rot=rot, axial_force=af, reaction_rows=False)
    m_ff = mass_matrix(model, dofs, rot, lumped)
    nf = dofs.n_free
    k = int(min(n_modes, nf))
    if nf <= DENSE_MAX_DOF or k >= nf - 1:
        lam, vec = sla.eigh(k_ff.toarray(), m_ff.toarray(), subset_by_index=(0, k - 1))
        if lam.min() < -NEGATIVE_RTOL * max(float(np.abs(lam).max()), 1.0) and (
                shift or _positive_definite(k_ff)):
            # eigh(K, M) takes M's Cholesky factor, which a node with next to no rotary inertia
            # on a soft rotation leaves ill-conditioned: garbage, negative eigenvalues among
            # it, from a positive definite K. Then inverted, as the sparse path is:
            # M x = mu (K + shift M) x, lambda = 1 / mu - shift
            a = (k_ff + shift * m_ff) if shift else k_ff
            mu, vec = sla.eigh(m_ff.toarray(), a.toarray(), subset_by_index=(nf - k, nf - 1))
            mu, vec = mu[::-1], vec[:, ::-1]
            keep = mu > 0
            lam = np.where(keep, 1.0 / np.where(keep, mu, 1.0) - shift, np.inf)
            vec = vec / np.sqrt(np.maximum(np.einsum("ij,ij->j", vec, m_ff @ vec), 1e-300))
        used = "dense"
    else:
        a = (k_ff + shift * m_ff).tocsr() if shift else k_ff
        fac = (checked_factorize(a, dofs, model, backend) if factor_cache is None
               else cached_factorize(a, dofs, model, backend, factor_cache))
        op = spla.LinearOperator((nf, nf), matvec=fac.solve, dtype=np.float64)
        lam, vec = spla.eigsh(k_ff, k=k, M=m_ff, sigma=-shift, which="LM", OPinv=op,
                              v0=np.ones(k_ff.shape[0]),  # fixed start: reproducible output
                              tol=EIGSH_TOL)
        used = fac.backend.value
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    shapes = np.zeros((k, model.n_dof))
    shapes[:, dofs.free] = vec.T
    total = float(np.sum(model.density * model.area * model.lengths) + model.element_extra_mass.sum() + model.node_mass.sum())
    return ModalResult(
        frequencies_hz=np.sqrt(np.abs(lam)) / (2.0 * np.pi),
        eigenvalues=lam,
        mode_shapes=shapes.reshape(k, model.n_nodes, 6),
        total_mass=total,
        backend=used,
        solve_seconds=time.perf_counter() - t0,
    )


def _positive_definite(a) -> bool:
    """Whether the symmetric sparse matrix ``a`` has a Cholesky factor (dense)."""
    try:
        np.linalg.cholesky(a.toarray())
    except np.linalg.LinAlgError:
        return False
    return True


def check_mass(model, lumped: bool, source: str) -> None:
    """Modal analysis needs mass at every free DOF: a named error instead of a LinAlgError."""
    import numpy as np

    from fabgen.errors import ModelError
    from fabgen.solver import elements as el
    from fabgen.solver.assemble import DofMap
    from fabgen.solver.static import describe_dofs

    dofs = DofMap.of(model)
    if dofs.n_free == 0:
        return
    if not (np.any(model.density > 0) or np.any(model.element_extra_mass > 0) or np.any(model.node_mass > 0)
            or np.any(model.node_inertia > 0)):  # fmt: skip
        raise ModelError(f"{source}: modes asked for, but the model has no mass (every density, extra "
                         "element mass and node mass is 0)")
    diag = mass_matrix(model, dofs, el.local_axes(model), lumped).diagonal()
    zero = np.flatnonzero(diag <= 1e-300)
    if zero.size:
        raise ModelError(f"{source}: modes asked for, but {zero.size} free DOFs have no mass: "
                         f"{describe_dofs(dofs.free[zero], limit=4)}")


def solve_modes_checked(model, n_modes: int, settings, backend: str, axial, source: str):
    """:func:`solve_modal` for a model read from a file (``settings``: its modal section,
    ``lumped`` and ``shift``): a model without mass, a failed eigensolve or non-finite
    frequencies are one-line errors naming ``source``."""
    import numpy as np

    from fabgen.errors import UnstableStructureError

    check_mass(model, settings.lumped, source)
    try:
        modal = solve_modal(model, n_modes, lumped=settings.lumped, shift=settings.shift,
                            backend=backend, axial_force=axial)  # fmt: skip
    except (np.linalg.LinAlgError, ArithmeticError, RuntimeError) as exc:
        if isinstance(exc, UnstableStructureError):
            raise
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UnstableStructureError(f"{source}: the modal analysis failed ({first})") from None
    if not np.all(np.isfinite(modal.frequencies_hz)):
        raise UnstableStructureError(f"{source}: the modal analysis returned non-finite frequencies")
    return modal
