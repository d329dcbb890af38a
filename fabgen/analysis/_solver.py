"""The solver entry points the analysis uses, in one place.

``fabgen.solver`` (issue 4) is being written alongside; this module imports its public names when
the package exports them and falls back to its submodules otherwise. Modal analysis uses the
solver's own assembled stiffness and consistent mass with scipy's shift-invert Lanczos (eigsh)
here, so the analysis does not depend on the shape of a modal result type that is still moving.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

try:  # the package's public API, once it exists
    from fabgen.solver import FrameModel, LoadCase, solve_static  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - depends on the solver's progress
    from fabgen.solver.loads import LoadCase
    from fabgen.solver.model import FrameModel
    from fabgen.solver.static import solve_static

from fabgen.errors import UnstableStructureError

__all__ = ["FrameModel", "LoadCase", "solve_static", "natural_modes"]


def natural_modes(model: FrameModel, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """The lowest ``n_modes`` natural modes with consistent mass plus node masses/inertias.

    Returns (frequencies (k,) [Hz], shapes (k, n, 6) [mass-normalised, m / rad]).
    Raises UnstableStructureError for a mechanism or an eigen-solve that fails.
    """
    from fabgen.solver.assemble import DofMap, assemble

    dofs = DofMap.of(model)
    k_ff, _ = assemble(model, dofs, "stiffness", reaction_rows=False)
    diag = np.zeros((model.n_nodes, 6))
    diag[:, :3] = np.asarray(model.node_mass)[:, None]
    diag[:, 3:] = model.node_inertia
    m_ff, _ = assemble(model, dofs, "consistent_mass", reaction_rows=False, node_diagonal=diag)
    nf = dofs.n_free
    k = min(n_modes, nf - 1)
    try:
        vals, vecs = spla.eigsh(k_ff.tocsc(), k=k, M=m_ff.tocsc(), sigma=0.0, which="LM",
                                v0=np.ones(k_ff.shape[0]))  # fixed start: reproducible output
    except (RuntimeError, spla.ArpackError) as exc:
        raise UnstableStructureError(f"modal analysis failed: {exc}") from None
    if not np.all(np.isfinite(vals)) or np.any(vals < -1e-6 * max(abs(vals).max(), 1.0)):
        raise UnstableStructureError("modal analysis found negative or non-finite eigenvalues"
                                     " (a mechanism or missing support)")
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    freq = np.sqrt(np.clip(vals, 0.0, None)) / (2.0 * np.pi)
    shapes = np.zeros((k, model.n_dof))
    shapes[:, dofs.free] = vecs.T
    # a mode's sign is arbitrary: make its largest component positive (reproducible pictures)
    big = np.argmax(np.abs(shapes), axis=1)
    shapes *= np.sign(shapes[np.arange(k), big])[:, None]
    return freq, shapes.reshape(k, model.n_nodes, 6)
