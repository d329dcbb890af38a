"""Linear static analysis (several load cases on one factorization), with Frame3DD's optional
geometric-stiffness quasi-Newton iteration."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from fabgen.errors import UnstableStructureError
from fabgen.solver import elements as el
from fabgen.solver.assemble import DofMap, assemble, element_dofs, rigid_body_modes
from fabgen.solver.backends import Factorization, factorize
from fabgen.solver.loads import LoadCase, equivalent_loads, scatter_element_loads
from fabgen.solver.model import DOF_NAMES, FrameModel

RESIDUAL_LIMIT = 1e-6
#: refinement steps x += K^-1 (f - K x) when a solve's residual is above the limit (a stiff
#: penalty beside a soft part: ill-conditioned, not singular); a mechanism stays above it
REFINEMENT_STEPS = 3
FORCE_CHUNK = 65_536


@dataclass(frozen=True, slots=True, kw_only=True)
class StaticResult:
    """Results of one load case.

    displacements : (n, 6) [length, rad] global axes
    reactions : (n, 6) [force, force·length] the force each support applies to the structure,
        global axes; zero at free DOFs
    element_end_forces : (m, 12) [force, force·length] local axes, forces the nodes apply to the
        element ends (Frame3DD's Q: node-1 axial force negative in tension); None from a
        linear solve with ``end_forces=False``
    residual : ‖K x − f‖ / ‖f‖ of the linear solves (max over solves)
    equilibrium_error : Frame3DD's RMS relative equilibrium error at the end
    iterations : geometric-stiffness iterations (0 when off)
    stiffness_axial_force : (m,) [force] tension in the last assembled K (None without geometric stiffness)
    backend : the solver backend used
    """

    displacements: np.ndarray
    reactions: np.ndarray
    element_end_forces: np.ndarray | None
    residual: float
    equilibrium_error: float
    iterations: int
    stiffness_axial_force: np.ndarray | None
    backend: str
    solve_seconds: float


#: a free DOF whose diagonal stiffness is below this x the largest has none to speak of [-]
DIAG_RTOL = 1e-14


def _diag_zero_dofs(kff: sp.csr_matrix, dofs: DofMap) -> np.ndarray:
    d = kff.diagonal()
    scale = np.abs(d).max(initial=0.0)
    return dofs.free[np.flatnonzero(np.abs(d) <= DIAG_RTOL * scale)] if scale > 0 else dofs.free


def describe_dofs(global_dofs: np.ndarray, limit: int = 12) -> str:
    """'node 5 (Dx, Rz), node 7 (Ry)' for global DOF indices (1-based node ids)."""
    g = np.unique(np.asarray(global_dofs))
    nodes = g // 6
    parts = []
    for node in np.unique(nodes)[:limit]:
        comps = ", ".join(DOF_NAMES[c] for c in g[nodes == node] % 6)
        parts.append(f"node {node + 1} ({comps})")
    more = np.unique(nodes).size - limit
    return "; ".join(parts) + (f"; and {more} more nodes" if more > 0 else "")


def mechanism_dofs(kff: sp.csr_matrix, dofs: DofMap) -> np.ndarray:
    """Global DOFs that take part in a (near) zero-energy mode of K_ff."""
    zero = _diag_zero_dofs(kff, dofs)
    if zero.size:
        return zero
    d = kff.diagonal()
    s = 1.0 / np.sqrt(d)
    scaled = sp.diags(s) @ kff @ sp.diags(s)
    reg = (scaled + 1e-9 * sp.identity(kff.shape[0])).tocsr()
    try:
        fac = factorize(reg, "splu" if kff.shape[0] <= 20_000 else "auto")
        rng = np.random.default_rng(0)
        x = rng.standard_normal(kff.shape[0])
        for _ in range(3):
            x = fac.solve(x)
            x /= np.abs(x).max()
    except UnstableStructureError:
        return dofs.free
    return dofs.free[np.flatnonzero(np.abs(x) > 1e-3)]


def _raise_mechanism(kff: sp.csr_matrix, dofs: DofMap, why: str) -> None:
    free = mechanism_dofs(kff, dofs)
    raise UnstableStructureError(
        f"{why}: the structure is a mechanism or lacks supports; free DOFs: {describe_dofs(free)}"
    )


def checked_factorize(kff: sp.csr_matrix, dofs: DofMap, model: FrameModel, backend: str,
                      reuse: Factorization | None = None, chain: bool = False) -> Factorization:
    """Factorize K_ff, naming the free DOFs when it is singular (``reuse``: see
    :func:`fabgen.solver.backends.factorize`)."""
    zero = _diag_zero_dofs(kff, dofs)
    if zero.size:
        if np.all(kff.diagonal()[np.searchsorted(dofs.free, zero)] == 0.0):
            why = "no stiffness at some DOFs (unconnected node or missing support)"
        else:
            why = (f"stiffness at some DOFs is below {DIAG_RTOL:g} of the largest (a modulus or"
                   " section far smaller than the rest of the model)")
        raise UnstableStructureError(f"{why}; free DOFs: {describe_dofs(zero)}")
    try:
        return factorize(
            kff, backend, near_null=rigid_body_modes(model, dofs) if dofs.whole_nodes else None,
            block6=dofs.whole_nodes, reuse=reuse, chain=chain,
        )
    except UnstableStructureError as exc:
        _raise_mechanism(kff, dofs, str(exc))
        raise  # pragma: no cover


def _solve_checked(fac: Factorization, kff, rhs: np.ndarray, dofs: DofMap) -> tuple[np.ndarray, float]:
    x = fac.solve(rhs)
    r2 = rhs.reshape(rhs.shape[0], -1)
    x2 = x.reshape(x.shape[0], -1)
    res = 0.0
    if not np.all(np.isfinite(x2)):
        _raise_mechanism(kff, dofs, "the solve returned non-finite displacements")
    norm_b = np.linalg.norm(r2, axis=0)
    norm_r = np.linalg.norm(kff @ x2 - r2, axis=0)
    ok = norm_b > 0
    if ok.any():
        res = float(np.max(norm_r[ok] / norm_b[ok]))
    for _ in range(REFINEMENT_STEPS):  # iterative refinement: ill-conditioned, not singular
        if res <= RESIDUAL_LIMIT:
            break
        x2 = x2 + fac.solve(r2 - kff @ x2).reshape(x2.shape)
        x = x2.reshape(x.shape)
        if not np.all(np.isfinite(x2)):
            _raise_mechanism(kff, dofs, "the solve returned non-finite displacements")
        norm_r = np.linalg.norm(kff @ x2 - r2, axis=0)
        res = float(np.max(norm_r[ok] / norm_b[ok]))
    if not res <= RESIDUAL_LIMIT:  # NaN included
        _raise_mechanism(kff, dofs, f"relative residual ‖Kx−f‖/‖f‖ = {res:.2e} is not small")
    return x, res


def element_forces(
    model: FrameModel, rot: np.ndarray, displacements: np.ndarray, eq_loads: np.ndarray, geometric: bool
) -> np.ndarray:
    """Local element end forces Q, (m, 12): k u_local − equivalent loads (Frame3DD's frame_element_force).

    With geometric stiffness the axial force of the current displacements enters the lateral and
    rotational terms (Frame3DD omits the torsional geometric term here).
    """
    m = model.n_elements
    d = displacements.reshape(-1)[element_dofs(model)]  # (m, 12)
    out = np.empty((m, 12))
    for start in range(0, m, FORCE_CHUNK):
        sel = slice(start, min(m, start + FORCE_CHUNK))
        r = rot[sel]
        u = np.einsum("eap,ebp->eba", r, d[sel].reshape(-1, 4, 3)).reshape(-1, 12)
        t = None
        if geometric:
            e_a = model.youngs_modulus[sel] * model.area[sel] / model.effective_lengths[sel]
            t = e_a * (u[:, 6] - u[:, 0])
        k = el.local_stiffness(model, t, sel, torsion_geometric=False)
        s = np.einsum("eij,ej->ei", k, u)
        f_loc = np.einsum("eap,ebp->eba", r, eq_loads[sel].reshape(-1, 4, 3)).reshape(-1, 12)
        out[sel] = s - f_loc
    return out


def _nodal_vector(model: FrameModel, case: LoadCase, eq_mech, eq_temp) -> tuple[np.ndarray, np.ndarray]:
    f_mech = scatter_element_loads(model, eq_mech)
    if case.nodal is not None:
        f_mech = f_mech + case.nodal.reshape(-1)
    f_temp = scatter_element_loads(model, eq_temp)
    return f_mech, f_temp


def cached_factorize(kff: sp.csr_matrix, dofs: DofMap, model: FrameModel, backend: str,
                     factor_cache: list) -> Factorization:
    """:func:`checked_factorize` through ``factor_cache``, a list carried from solve to solve
    (the as-built contact passes, and the calls after them on the same model) holding the last
    K_ff factorised and its factorization: the same K_ff (bit for bit) is solved with that
    factorization as it is; another one is factorised, reusing the last one's ordering and
    symbolic factorisation when the sparsity is the same, and left in the cache."""
    if factor_cache and _same_matrix(factor_cache[0], kff):
        return factor_cache[1]
    fac = checked_factorize(kff, dofs, model, backend,
                            reuse=factor_cache[1] if factor_cache else None, chain=True)
    factor_cache[:] = [kff, fac]
    return fac


def _same_matrix(a: sp.csr_matrix, b: sp.csr_matrix) -> bool:
    """The same CSR arrays: the same matrix, stored the same way."""
    return (a.shape == b.shape and a.nnz == b.nnz and np.array_equal(a.indptr, b.indptr)
            and np.array_equal(a.indices, b.indices) and np.array_equal(a.data, b.data))


def with_end_forces(model: FrameModel, case: LoadCase, result: StaticResult) -> StaticResult:
    """``result`` of ``case`` on ``model`` (solved with ``end_forces=False``) with its element
    end forces (m, 12) [force, force·length], as :func:`solve_static` computes them."""
    if result.element_end_forces is not None:
        return result
    rot = el.local_axes(model)
    eq_mech, eq_temp = equivalent_loads(model, case, rot)
    q = element_forces(model, rot, result.displacements, eq_mech + eq_temp, False)
    return replace(result, element_end_forces=q)


def solve_static(
    model: FrameModel, cases: list[LoadCase] | LoadCase, backend: str = "auto",
    factor_cache: list | None = None, end_forces: bool = True,
) -> list[StaticResult]:
    """Solve the load cases; without geometric stiffness all cases share one factorization.

    factor_cache : a list carried from solve to solve (see :func:`cached_factorize`; None:
        nothing kept)
    end_forces : False: the results' ``element_end_forces`` are None (without geometric
        stiffness; :func:`with_end_forces` adds them), for solves whose displacements are all
        that is read (the as-built contact passes)
    Returns one :class:`StaticResult` per case, in order. Raises UnstableStructureError (naming the
    free DOFs) for a mechanism or a residual that is not small.
    """
    if isinstance(cases, LoadCase):
        cases = [cases]
    for c in cases:
        c.check(model)
    dofs = DofMap.of(model)
    nf = dofs.n_free
    rot = el.local_axes(model)
    k_ff, k_r = assemble(model, dofs, "stiffness", rot=rot)
    fac: Factorization | None = None
    results = []
    eq_total_dof = dofs.equation

    def to_eq(v):
        out = np.empty_like(v)
        out[eq_total_dof] = v
        return out

    def from_eq(v):
        return v[eq_total_dof]

    prepared = []
    for case in cases:
        eq_mech, eq_temp = equivalent_loads(model, case, rot)
        f_mech, f_temp = _nodal_vector(model, case, eq_mech, eq_temp)
        dp = np.zeros(model.n_dof) if case.prescribed is None else case.prescribed.reshape(-1).astype(float)
        prepared.append((eq_mech + eq_temp, to_eq(f_mech), to_eq(f_temp), to_eq(dp)))

    if not model.geometric_stiffness:
        t0 = time.perf_counter()
        n_cases = len(cases)
        rhs = np.zeros((nf, n_cases))
        d_eq = np.zeros((model.n_dof, n_cases))
        for i, (_, fm, ft, dp) in enumerate(prepared):
            d_eq[nf:, i] = dp[nf:]
            rhs[:, i] = fm[:nf] + ft[:nf]
            if np.any(dp[nf:]):
                rhs[:, i] -= k_r[:, :nf].T @ dp[nf:]
        active = np.flatnonzero(np.any(rhs != 0, axis=0))
        res = 0.0
        if active.size:
            fac = (checked_factorize(k_ff, dofs, model, backend) if factor_cache is None else
                   cached_factorize(k_ff, dofs, model, backend, factor_cache))
            x, res = _solve_checked(fac, k_ff, rhs[:, active], dofs)
            d_eq[:nf, active] = x
        elapsed = time.perf_counter() - t0
        for i, (eq_loads, fm, ft, dp) in enumerate(prepared):
            f = fm + ft
            reac_eq = np.zeros(model.n_dof)
            reac_eq[nf:] = k_r @ d_eq[:, i] - f[nf:]
            disp = from_eq(d_eq[:, i]).reshape(-1, 6)
            q = element_forces(model, rot, disp, eq_loads, False) if end_forces else None
            results.append(
                StaticResult(
                    displacements=disp,
                    reactions=from_eq(reac_eq).reshape(-1, 6),
                    element_end_forces=q,
                    residual=res,
                    equilibrium_error=res,
                    iterations=0,
                    stiffness_axial_force=None,
                    backend=fac.backend.value if fac else "none",
                    solve_seconds=elapsed,
                )
            )
        return results

    # geometric stiffness: Frame3DD's sequence, per load case
    fac0 = None
    for i, (eq_loads, fm, ft, dp) in enumerate(prepared):
        t0 = time.perf_counter()
        case = cases[i]
        d = np.zeros(model.n_dof)  # equation numbering
        k_cur, kr_cur, fac_cur = k_ff, k_r, None
        axial = np.zeros(model.n_elements)
        res = 0.0
        eq_temp_only = None

        def factor_current():
            nonlocal fac0
            if k_cur is k_ff:
                if fac0 is None:
                    fac0 = checked_factorize(k_ff, dofs, model, backend)
                return fac0
            return checked_factorize(k_cur, dofs, model, backend)

        if case.has_temperature:
            fac_cur = factor_current()
            x, r = _solve_checked(fac_cur, k_cur, ft[:nf], dofs)
            res = max(res, r)
            d[:nf] += x
            eqm, eqt = equivalent_loads(model, case, rot)
            q = element_forces(model, rot, from_eq(d).reshape(-1, 6), eqm + eqt, True)
            axial = -q[:, 0]
            k_cur, kr_cur = assemble(model, dofs, "stiffness", rot=rot, axial_force=axial)
            fac_cur = None
        if case.has_mechanical:
            fac_cur = fac_cur or factor_current()
            rhs = fm[:nf] - (kr_cur[:, :nf].T @ dp[nf:] if np.any(dp[nf:]) else 0.0)
            if np.any(rhs):
                x, r = _solve_checked(fac_cur, k_cur, rhs, dofs)
                res = max(res, r)
                d[:nf] += x
        d[nf:] = dp[nf:]
        f = fm + ft
        norm_f = np.linalg.norm(f[:nf])
        q = element_forces(model, rot, from_eq(d).reshape(-1, 6), eq_loads, True)
        error, it = 1.0, 0
        while error > model.geometric_tol and it < model.max_geometric_iterations and norm_f > 0:
            it += 1
            axial = -q[:, 0]
            k_cur, kr_cur = assemble(model, dofs, "stiffness", rot=rot, axial_force=axial)
            df = f[:nf] - (k_cur @ d[:nf]) - kr_cur[:, :nf].T @ d[nf:]
            error = float(np.linalg.norm(df) / norm_f)
            fac_cur = checked_factorize(k_cur, dofs, model, backend)
            x, r = _solve_checked(fac_cur, k_cur, df, dofs) if np.any(df) else (np.zeros(nf), 0.0)
            d[:nf] += x
            q = element_forces(model, rot, from_eq(d).reshape(-1, 6), eq_loads, True)
        if it == 0:
            error = 0.0 if norm_f == 0 else float(
                np.linalg.norm(f[:nf] - k_cur @ d[:nf] - kr_cur[:, :nf].T @ d[nf:]) / norm_f
            )
        reac_eq = np.zeros(model.n_dof)
        reac_eq[nf:] = kr_cur @ d - f[nf:]
        results.append(
            StaticResult(
                displacements=from_eq(d).reshape(-1, 6),
                reactions=from_eq(reac_eq).reshape(-1, 6),
                element_end_forces=q,
                residual=res,
                equilibrium_error=error,
                iterations=it,
                stiffness_axial_force=axial if k_cur is not k_ff else np.zeros(model.n_elements),
                backend=(fac_cur or fac0).backend.value if (fac_cur or fac0) else "none",
                solve_seconds=time.perf_counter() - t0,
            )
        )
        del eq_temp_only
    return results
