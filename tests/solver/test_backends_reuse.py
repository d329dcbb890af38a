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
