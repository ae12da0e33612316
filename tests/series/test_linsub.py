"""Linear substitution p(Z y) by adjacent plane rotations, against direct evaluation."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flexhinf.series import Series
from flexhinf.series.linsub import givens_plan, plan_matrix, substitute
from flexhinf.series.monomials import count


@given(n=st.integers(1, 5), d=st.integers(1, 5), seed=st.integers(0, 10**6))
@settings(max_examples=30, deadline=None)
def test_substitution_equals_composition(n, d, seed):
    rng = np.random.default_rng(seed)
    Z = np.linalg.qr(rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n)))[0]
    plan = givens_plan(Z)
    assert np.allclose(plan_matrix(plan), Z, atol=1e-13)
    c = rng.standard_normal((count(n, d), 2))
    p = Series(n, d, [None] * d + [c], shape=(2,))
    q = Series(n, d, [None] * d + [substitute(c, n, d, plan)], shape=(2,))
    Y = rng.standard_normal((4, n))
    assert np.allclose(q(Y), p(Y @ Z.T), atol=1e-12 * max(1, np.abs(c).sum()))
    back = substitute(substitute(c, n, d, plan), n, d, plan, adjoint=True)
    assert np.allclose(back, c, atol=1e-12 * max(1, np.abs(c).max()))
