"""A PARDISO factorisation refactorised in place (the as-built contact passes): the same
solution as a fresh one, the spent one refuses to solve, a different sparsity starts afresh."""

import numpy as np
import pytest
import scipy.sparse as sp

from fabgen.solver.backends import factorize, pardiso_available

pytestmark = pytest.mark.skipif(not pardiso_available(), reason="PARDISO (pypardiso) not installed")


def _spd(n: int, seed: int) -> sp.csr_matrix:
    a = sp.random(n, n, density=0.02, random_state=seed)
    return (a @ a.T + sp.eye(n) * 5.0).tocsr()


def test_a_refactorised_chain_solves_as_a_fresh_factorisation():
    k = _spd(300, 1)
    b = np.linspace(1.0, 2.0, 300)
    first = factorize(k, "pardiso", chain=True)
    first.solve(b)
    k2 = (k + sp.diags(np.linspace(0.0, 3.0, 300))).tocsr()
    assert np.array_equal(sp.triu(k2).tocsr().indices, sp.triu(k).tocsr().indices)
    again = factorize(k2, "pardiso", chain=True, reuse=first)
    fresh = factorize(k2, "pardiso")
    np.testing.assert_allclose(again.solve(b), fresh.solve(b), rtol=1e-12, atol=0)
    with pytest.raises(RuntimeError, match="handed on"):
        first.solve(b)
    other = factorize(_spd(300, 2), "pardiso", chain=True, reuse=again)  # another sparsity
    assert np.isfinite(other.solve(b)).all() and np.isfinite(again.solve(b)).all()


def test_a_kept_ordering_gives_the_bits_of_pardisos_own(monkeypatch):
    """A sparsity ordered before in this process is handed its kept permutation (PARDISO skips
    the nested dissection): the same solution bit for bit as PARDISO's own defaults and
    ordering (``iparm[0]`` = 0, as before the orderings were kept), for new values too."""
    import fabgen.solver.backends as backends

    k = _spd(1500, 3)
    b = np.linspace(1.0, 2.0, 3 * 1500).reshape(1500, 3)
    monkeypatch.setattr(backends, "_ORDERINGS", {})
    with monkeypatch.context() as m:
        m.setattr(backends, "_order_from_cache", lambda *a: None)  # PARDISO's defaults
        own = factorize(k, "pardiso")
        assert not own._solver.iparm[4] and not backends._ORDERINGS
        reference = own.solve(b)
    first = factorize(k, "pardiso")
    assert first._solver.iparm[4] == 2 and len(backends._ORDERINGS) == 1
    kept = factorize(k, "pardiso")
    assert kept._solver.iparm[4] == 1 and len(backends._ORDERINGS) == 1
    assert np.array_equal(first.solve(b), reference)
    assert np.array_equal(kept.solve(b), reference)
    k2 = (k + sp.diags(np.linspace(0.0, 3.0, 1500))).tocsr()
    with monkeypatch.context() as m:
        m.setattr(backends, "_order_from_cache", lambda *a: None)
        reference2 = factorize(k2, "pardiso").solve(b)
    assert np.array_equal(factorize(k2, "pardiso", chain=True).solve(b), reference2)


def test_the_kept_orderings_are_bounded(monkeypatch):
    """At most ORDERINGS_KEPT sparsities are kept, the oldest dropped first."""
    import fabgen.solver.backends as backends

    monkeypatch.setattr(backends, "_ORDERINGS", {})
    monkeypatch.setattr(backends, "ORDERINGS_KEPT", 2)
    keys = []
    for seed in (4, 5, 6):
        factorize(_spd(200, seed), "pardiso")
        keys.append(next(reversed(backends._ORDERINGS)))
    assert list(backends._ORDERINGS) == keys[1:]
