"""One factorize/solve interface over the sparse backends, used by static, modal and buckling.

* ``pardiso``: MKL PARDISO through pypardiso, real symmetric positive definite (mtype 2) on the
  upper triangle; one private solver handle per factorization (pypardiso's module-level ``spsolve``
  shares one handle between matrices, so it is never used here).
* ``splu``: SciPy's SuperLU tuned for symmetric matrices (MMD_AT_PLUS_A, SymmetricMode,
  diag_pivot_thresh=0); always available, good to about 1e5 DOF. Never ``spsolve``'s defaults.
* ``amg``: pyamg smoothed aggregation (6x6 blocks, rigid-body near-null space) as the
  preconditioner of conjugate gradients, for models too large to factor.
* ``auto``: PARDISO (or SuperLU where pypardiso is missing) up to ``AUTO_DIRECT_MAX_DOF`` free
  DOFs, AMG-CG above.

Measurements behind these choices: ``shared/SPARSE_SOLVERS.md``.
"""

from __future__ import annotations

import enum
import os
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from fabgen.errors import UnstableStructureError

AUTO_DIRECT_MAX_DOF = 250_000
SPLU_MAX_AUTO_DOF = 80_000


class Backend(enum.Enum):
    AUTO = "auto"
    PARDISO = "pardiso"
    SPLU = "splu"
    AMG = "amg"

    @classmethod
    def parse(cls, value: "Backend | str") -> "Backend":
        if isinstance(value, Backend):
            return value
        try:
            return cls(str(value).lower())
        except ValueError:
            valid = ", ".join(b.value for b in cls)
            raise ValueError(f"unknown solver backend {value!r}; valid: {valid}") from None


def _point_pypardiso_at_mkl() -> None:
    """Tell pypardiso where ``mkl_rt`` is, when the mkl wheel put it beside this interpreter.

    Without ``PYPARDISO_MKL_RT`` pypardiso's import runs ``ctypes.util.find_library`` (which starts
    ``ldconfig``/``gcc`` subprocesses) and then a recursive glob over the whole environment: about
    0.5 s of CPU at every ``fabgen solve``. A path the user set is left alone.
    """
    if os.environ.get("PYPARDISO_MKL_RT"):
        return
    for folder in (Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"):
        found = sorted(folder.glob("libmkl_rt.so*")) or sorted(folder.glob("mkl_rt*.dll"))
        if found:
            os.environ["PYPARDISO_MKL_RT"] = str(found[0])
            return


def pardiso_available() -> bool:
    _point_pypardiso_at_mkl()
    try:
        import pypardiso  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


def resolve_backend(backend: "Backend | str", n: int) -> Backend:
    """The concrete backend ``auto`` picks for an n x n system."""
    b = Backend.parse(backend)
    if b is not Backend.AUTO:
        if b is Backend.PARDISO and not pardiso_available():
            warnings.warn("pypardiso is not importable; using scipy splu", RuntimeWarning, stacklevel=3)
            return Backend.SPLU
        return b
    if n <= AUTO_DIRECT_MAX_DOF:
        if pardiso_available():
            return Backend.PARDISO
        _suggest_pardiso(n)
        if n <= SPLU_MAX_AUTO_DOF:
            return Backend.SPLU
    return Backend.AMG


#: free DOFs above which SuperLU is clearly slower than PARDISO (SPARSE_SOLVERS.md: 3.4 s
#: against about 0.6 s at 40k), and fabgen says how to get PARDISO
SUGGEST_PARDISO_DOF = 30_000
_suggested: list[bool] = []


def _suggest_pardiso(n: int) -> None:
    """Once per process, on a big system without pypardiso: the extra that installs it."""
    if n < SUGGEST_PARDISO_DOF or _suggested:
        return
    from fabgen.errors import FabgenWarning

    _suggested.append(True)
    warnings.warn(FabgenWarning(f"{n} DOF solved with SciPy's SuperLU; pip install"
                                " \"fabgen[fast]\" (MKL PARDISO) solves systems this size several"
                                " times faster"), stacklevel=3)


class Factorization:
    """A factorized (or preconditioned) symmetric positive definite matrix: ``solve(b)`` gives K⁻¹b.

    b : (n,) or (n, k) float64; returns the same shape.
    """

    backend: Backend
    shape: tuple[int, int]

    def solve(self, b: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def free(self) -> None:
        """Release the factor's memory early (optional)."""


_PARDISO_TEMPLATE = None


def _pardiso_template():
    """The PyPardisoSolver that every handle copies (made once: it loads mkl_rt)."""
    from pypardiso import PyPardisoSolver

    global _PARDISO_TEMPLATE
    if _PARDISO_TEMPLATE is None:
        _PARDISO_TEMPLATE = PyPardisoSolver(mtype=2)
    return _PARDISO_TEMPLATE


def _new_pardiso_solver():
    """A PyPardisoSolver with its own handle (pt), without re-running the slow mkl_rt library search."""
    import copy

    s = copy.copy(_pardiso_template())
    s.pt = np.zeros_like(_PARDISO_TEMPLATE.pt)
    s.iparm = np.zeros_like(_PARDISO_TEMPLATE.iparm)
    s.perm = np.zeros(0, dtype=np.int32)
    s.factorized_A = sp.csr_matrix((0, 0))
    return s


#: below this many equations PARDISO factorises on one MKL thread: measured here (2 cores) as
#: fast at 10 k DOF (0.11 against 0.08-0.13 s) and faster on dmw-2017's 6 k DOF verify
#: (buckling and modes beside OpenBLAS); at 77 k DOF the threads pay (1.1 against 2.0 s)
ONE_THREAD_BELOW_DOF = 20_000

#: from this many equations PARDISO is asked to find the matrix's blocks (a frame's nodes: 6 x 6;
#: ``iparm[36]`` < 0, variable block rows, rows grouped where their patterns agree to
#: -BLOCK_DETECTION %) and to order and factorise those: METIS then sees the node graph, not
#: the DOF graph. Measured here, one MKL thread, numerical factorisation (analysis):
#: madcat-2019-scale's as-built frame (78 k DOF) 6.44 s (0.67 s) in CSR, 0.90 s (0.07 s) in
#: blocks (minimum degree in CSR: 2.38 s); the cuboct n = 16 block (77 k DOF) 2.46 s (0.35 s)
#: against 1.82 s (0.10 s). The solutions agree to 3e-12 of the largest. Below it the
#: systems factorise in milliseconds and keep the scalar format (and their bits) as before.
BLOCKS_FROM_DOF = ONE_THREAD_BELOW_DOF
BLOCK_DETECTION = -80


#: MKL's sequential threading layer (``mkl_set_threading_layer``: MKL_THREADING_SEQUENTIAL)
_MKL_THREADING_SEQUENTIAL = 1


def prefer_sequential_mkl(largest_system: int) -> bool:
    """Before a process's first PARDISO call: MKL's sequential layer when no system of this
    process (``largest_system`` equations) reaches ``ONE_THREAD_BELOW_DOF``.

    Every factorisation and solve of such systems runs on one MKL thread anyway, so the
    sequential layer does the same arithmetic (bit for bit, checked on the cuboct n = 8
    cantilever) without loading MKL's OpenMP layer and starting its threads: measured here,
    about 15-20 ms of the 0.05 s first static solve of the cuboct n = 4 cantilever. Returns
    whether it was chosen: not once this process has made a PARDISO factorisation (MKL picks
    its layer at its first call), where the user chose one (``MKL_THREADING_LAYER``), or
    without pypardiso.
    """
    import ctypes

    if (largest_system >= ONE_THREAD_BELOW_DOF or _PARDISO_TEMPLATE is not None
            or os.environ.get("MKL_THREADING_LAYER") or not pardiso_available()):
        return False
    lib = _pardiso_template().libmkl
    return lib.MKL_Set_Threading_Layer(ctypes.c_int(_MKL_THREADING_SEQUENTIAL)) == _MKL_THREADING_SEQUENTIAL


#: the orderings PARDISO found (METIS nested dissection), by the sparsity of the upper triangle
#: they order, at most ORDERINGS_KEPT of them, the oldest dropped first: a scalar-format
#: system (below ``BLOCKS_FROM_DOF``) whose sparsity was ordered before in this process hands
#: PARDISO that permutation (``iparm[4]`` = 1) and skips the nested dissection, the larger
#: part of its analysis. The factor is the same bits (checked on each of dmw-2017's verify
#: systems: PARDISO's own ordering handed back gives the same solutions bit for bit).
#: Measured here, 6.3 k DOF, one MKL thread: a factorisation 45 ms ordered afresh, 17 ms with
#: the kept ordering. The design loop's iterates keep the frame's sparsity (widths change its
#: values), so every iterate after the first skips the nested dissections.
ORDERINGS_KEPT = 32
_ORDERINGS: "dict[bytes, np.ndarray]" = {}
_ORDERINGS_LOCK = threading.Lock()
_PARDISO_DEFAULTS: list = []


def _pardiso_defaults(lib) -> np.ndarray:
    """PARDISO's default ``iparm`` for real symmetric positive definite matrices
    (``pardisoinit``, mtype 2): what a call with ``iparm[0]`` = 0 uses, written out so that
    ``iparm[4]`` (the permutation in or out) can be set."""
    import ctypes

    if not _PARDISO_DEFAULTS:
        pt = np.zeros(64, dtype=np.int64)
        iparm = np.zeros(64, dtype=np.int32)
        lib.pardisoinit(pt.ctypes.data_as(ctypes.c_void_p), ctypes.byref(ctypes.c_int32(2)),
                        iparm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)))
        _PARDISO_DEFAULTS.append(iparm)
    return _PARDISO_DEFAULTS[0].copy()


def _sparsity_key(ia: np.ndarray, ja: np.ndarray) -> bytes:
    """A digest of a CSR sparsity (its index arrays)."""
    import hashlib

    h = hashlib.blake2b(ia.tobytes(), digest_size=16)
    h.update(ja.tobytes())
    return h.digest()


def _order_from_cache(solver, ia: np.ndarray, ja: np.ndarray) -> "bytes | None":
    """Set ``solver``'s iparm (PARDISO's defaults) and permutation for a scalar-format
    analysis: the kept ordering of this sparsity when there is one (returns None), else PARDISO
    is asked to return the ordering it finds (returns the key to keep it under)."""
    key = _sparsity_key(ia, ja)
    solver.iparm[:] = _pardiso_defaults(solver.libmkl)
    kept = _ORDERINGS.get(key)
    if kept is not None:
        solver.iparm[4] = 1
        solver.perm = kept.copy()
        return None
    solver.iparm[4] = 2
    solver.perm = np.zeros(len(ia) - 1, dtype=np.int32)
    return key


def _keep_ordering(key: bytes, perm: np.ndarray) -> None:
    with _ORDERINGS_LOCK:  # the as-built passes may factorise on worker threads
        while _ORDERINGS and len(_ORDERINGS) >= ORDERINGS_KEPT:
            del _ORDERINGS[next(iter(_ORDERINGS))]
        _ORDERINGS[key] = perm.copy()


class _PardisoFactorization(Factorization):
    """MKL PARDISO on the upper triangle of K. Every phase is called with the same 1-based
    index arrays (kept for the solver's life: PARDISO's numerical refactorisation reads the
    structure its analysis saw, so the arrays must outlive it), which lets a matrix of the same
    sparsity reuse the ordering and symbolic factorisation (``reuse``, phase 22)."""

    def __init__(self, k: sp.csr_matrix, reuse: "_PardisoFactorization | None" = None,
                 chain: bool = False):
        from pypardiso.pardiso_wrapper import PyPardisoError

        self._error = PyPardisoError
        self.backend = Backend.PARDISO
        self.shape = k.shape
        upper = sp.triu(k, format="csr")
        upper.sort_indices()
        self._a = upper
        self._data = np.ascontiguousarray(upper.data, dtype=np.float64)
        phase = 12
        self._chain = chain
        one_thread = chain or upper.shape[0] < ONE_THREAD_BELOW_DOF
        if (chain and isinstance(reuse, _PardisoFactorization) and reuse._chain
                and reuse._solver is not None
                and reuse._a.shape == upper.shape
                and np.array_equal(reuse._a.indptr, upper.indptr)
                and np.array_equal(reuse._a.indices, upper.indices)):
            # the same sparsity: keep the ordering and the symbolic factorisation, factorise
            # the new values only; the old factorisation is spent
            self._solver, reuse._solver = reuse._solver, None
            self._ia, self._ja = reuse._ia, reuse._ja
            phase = 22
        else:
            self._solver = _new_pardiso_solver()
            self._ia = upper.indptr.astype(np.int32) + 1
            self._ja = upper.indices.astype(np.int32) + 1
        lib = self._solver.libmkl
        # A chain (refactorised in place) runs every phase on one MKL thread, as the solves
        # always do: PARDISO keeps per-thread buffers from its analysis, and a refactorisation
        # on more threads after a one-thread solve crashes MKL. A small K is factorised on one
        # thread too (ONE_THREAD_BELOW_DOF); a large one takes MKL's threads.
        prev = lib.MKL_Set_Num_Threads_Local(1 if one_thread else 0)
        try:
            self._solver._check_A(upper)
            new_ordering = None
            if phase == 12 and upper.shape[0] >= BLOCKS_FROM_DOF:
                self._solver.iparm[[0, 1, 17, 18, 36]] = (1, 2, -1, -1, BLOCK_DETECTION)
            elif phase == 12:
                new_ordering = _order_from_cache(self._solver, self._ia, self._ja)
            try:
                self._call(phase, np.zeros((upper.shape[0], 1), order="F"))
                if new_ordering is not None:
                    _keep_ordering(new_ordering, self._solver.perm)
            except PyPardisoError:
                if not self._solver.iparm[36]:
                    raise
                # the block format failed where the scalar one may not (a pivot that round-off
                # in the blocks' order makes no longer positive): again, as before the blocks
                self._solver.free_memory(everything=True)
                self._solver = _new_pardiso_solver()
                self._call(12, np.zeros((upper.shape[0], 1), order="F"))
        except (PyPardisoError, ValueError) as exc:
            self._solver = None
            raise UnstableStructureError(f"PARDISO factorization failed ({exc}): K is not positive definite") from None
        finally:
            lib.MKL_Set_Num_Threads_Local(prev)

    def _call(self, phase: int, b: np.ndarray) -> np.ndarray:
        """One PARDISO call on this matrix (b: (n, nrhs) float64, Fortran order)."""
        import ctypes

        s = self._solver
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32, f64 = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_double)
        s._mkl_pardiso(s.pt.ctypes.data_as(ctypes.POINTER(s._pt_type[0])),
                       ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
                       ctypes.byref(ctypes.c_int32(s.mtype)), ctypes.byref(ctypes.c_int32(phase)),
                       ctypes.byref(ctypes.c_int32(self.shape[0])),
                       self._data.ctypes.data_as(f64), self._ia.ctypes.data_as(i32),
                       self._ja.ctypes.data_as(i32), s.perm.ctypes.data_as(i32),
                       ctypes.byref(ctypes.c_int32(b.shape[1])), s.iparm.ctypes.data_as(i32),
                       ctypes.byref(ctypes.c_int32(s.msglvl)), b.ctypes.data_as(f64),
                       x.ctypes.data_as(f64), ctypes.byref(err))
        if err.value != 0:
            raise self._error(err.value)
        return np.ascontiguousarray(x)

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self._solver is None:
            raise RuntimeError("this PARDISO factorisation was handed on (factorize(reuse=...))")
        b = np.asarray(b, dtype=np.float64)
        bf = np.asfortranarray(b.reshape(b.shape[0], -1))
        # The triangular solves run on one MKL thread: measured 2.4x faster here than MKL's
        # OpenMP threads, which spin against OpenBLAS/ARPACK between the many eigsh solves.
        lib = self._solver.libmkl
        prev = lib.MKL_Set_Num_Threads_Local(1)
        try:
            x = self._call(33, bf)
        except self._error as exc:
            raise UnstableStructureError(f"PARDISO solve failed ({exc})") from None
        finally:
            lib.MKL_Set_Num_Threads_Local(prev)
        return x.reshape(b.shape)

    def free(self) -> None:
        if self._solver is not None:
            self._solver.free_memory(everything=True)
            self._solver = None

    def __del__(self):
        try:
            self.free()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


class _SpluFactorization(Factorization):
    def __init__(self, k: sp.csr_matrix):
        import scipy.sparse.linalg as spla

        self.backend = Backend.SPLU
        self.shape = k.shape
        try:
            self._lu = spla.splu(
                k.tocsc(),
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError as exc:
            raise UnstableStructureError(f"SuperLU factorization failed ({exc}): K is singular") from None

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(np.asarray(b, dtype=np.float64))


class _AmgSolver(Factorization):
    def __init__(self, k: sp.csr_matrix, near_null: np.ndarray | None, block: bool, rtol: float):
        import pyamg

        self.backend = Backend.AMG
        self.shape = k.shape
        self._k = k
        self.rtol = rtol
        a = k.tobsr(blocksize=(6, 6)) if block and k.shape[0] % 6 == 0 else k
        smoother = ("block_gauss_seidel", {"sweep": "symmetric"})
        self._ml = pyamg.smoothed_aggregation_solver(
            a,
            B=near_null,
            symmetry="symmetric",
            strength="symmetric",
            presmoother=smoother,
            postsmoother=smoother,
            max_coarse=600,
        )
        self._m = self._ml.aspreconditioner(cycle="V")
        self.iterations: list[int] = []

    def solve(self, b: np.ndarray) -> np.ndarray:
        import scipy.sparse.linalg as spla

        b = np.asarray(b, dtype=np.float64)
        cols = b.reshape(b.shape[0], -1)
        out = np.empty_like(cols)
        for j in range(cols.shape[1]):
            count = [0]

            def cb(_x, count=count):
                count[0] += 1

            x, info = spla.cg(self._k, cols[:, j], rtol=self.rtol, atol=0.0, M=self._m, maxiter=2000, callback=cb)
            if info != 0 or not np.all(np.isfinite(x)):
                raise UnstableStructureError(
                    f"AMG-preconditioned CG did not converge (info={info}): the structure may be a mechanism"
                )
            self.iterations.append(count[0])
            out[:, j] = x
        return out.reshape(b.shape)


def factorize(
    k: sp.spmatrix,
    backend: "Backend | str" = "auto",
    *,
    near_null: np.ndarray | None = None,
    block6: bool = False,
    rtol: float = 1e-10,
    reuse: Factorization | None = None,
    chain: bool = False,
) -> Factorization:
    """Factorize the symmetric positive definite K (n x n, full storage) with the chosen backend.

    near_null : (n, 6) rigid-body modes for AMG (ignored by direct backends)
    block6 : the DOFs come in whole nodes of 6, so AMG may use 6x6 blocks
    rtol : relative residual for the iterative backend
    reuse : a PARDISO factorisation no longer needed, made with ``chain``: with the same
        sparsity its ordering and symbolic factorisation are kept and only the values
        factorised (it cannot solve afterwards); ignored otherwise
    chain : a PARDISO factorisation that a later one may reuse (one MKL thread throughout)
    """
    k = sp.csr_matrix(k)
    kind = resolve_backend(backend, k.shape[0])
    if k.shape[0] == 0:
        raise UnstableStructureError("every DOF is restrained: nothing to solve")
    if kind is Backend.PARDISO:
        return _PardisoFactorization(k, reuse, chain)
    if kind is Backend.SPLU:
        return _SpluFactorization(k)
    return _AmgSolver(k, near_null, block6, rtol)
