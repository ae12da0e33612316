"""Linear substitution p(Z y) by adjacent plane rotations, against direct evaluation."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flexhinf.series import Series
from flexhinf.series.linsub import binary_form_stack, givens_plan, plan_matrix, substitute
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


def _binary_form_reference(G: np.ndarray, s: int, p: int) -> np.ndarray:
    """Coefficients (index q = exponent of y) of (g00 + g01 y)^(s-p) (g10 + g11 y)^p by
    NumPy's polynomial product (an independent expansion: np.polynomial.polynomial)."""
    P = np.polynomial.polynomial
    a = P.polypow([G[0, 0], G[0, 1]], s - p) if s > p else np.ones(1, dtype=complex)
    b = P.polypow([G[1, 0], G[1, 1]], p) if p else np.ones(1, dtype=complex)
    out = np.zeros(s + 1, dtype=complex)
    prod = P.polymul(a, b)
    out[:prod.size] = prod
    return out


@given(k=st.integers(1, 6), smax=st.integers(0, 7), seed=st.integers(0, 10**6))
@settings(max_examples=25, deadline=None)
def test_binary_form_stack_matches_polynomial_products(k, smax, seed):
    """The vectorised rotation matrices of a plan (one NumPy evaluation for all rotations)
    against polynomial products computed independently, and zero outside q, p <= s."""
    rng = np.random.default_rng(seed)
    G = rng.standard_normal((k, 2, 2)) + 1j * rng.standard_normal((k, 2, 2))
    S = binary_form_stack(G, smax)
    assert S.shape == (k, smax + 1, smax + 1, smax + 1)
    for i in range(k):
        for s in range(smax + 1):
            for p in range(s + 1):
                ref = _binary_form_reference(G[i], s, p)
                assert np.allclose(S[i, s, :s + 1, p], ref, rtol=1e-12, atol=1e-12)
            assert not np.any(S[i, s, s + 1:, :]) and not np.any(S[i, s, :, s + 1:])
