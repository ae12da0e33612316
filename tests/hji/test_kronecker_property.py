"""Property tests on random polynomial systems: the residual's lowest degree is order + 2,
and the monomial-basis solver agrees with the Kronecker-form baseline to 1e-9."""

import math

import numpy as np
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from flexhinf.exceptions import InfeasibleGammaError
from flexhinf.hji import from_kronecker, optimal_gamma, solve_hji, solve_kronecker


def random_system(n, m, r, seed):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) / math.sqrt(n) - 0.5 * np.eye(n)
    F2 = rng.standard_normal((n, n**2)) / n
    F3 = rng.standard_normal((n, n**3)) / n**1.5
    B = rng.standard_normal((n, m))
    K = rng.standard_normal((n, r)) if r else None
    R = np.diag(1.0 + rng.random(m))
    return A, [F2, F3], B, K, R


def rel_err(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


@given(n=st.integers(1, 3), m=st.integers(1, 2), r=st.integers(0, 2),
       order=st.integers(1, 4), seed=st.integers(0, 10**6))
@settings(max_examples=25, deadline=None)
# the draw CI found (control coefficients up to 6e8): 1.2e-10 with the per-rotation
# recurrence of series.linsub, 1.1e-9 with a vectorised variant that was reverted
@example(n=3, m=1, r=1, order=4, seed=3)
def test_series_vs_kronecker_and_residual_order(n, m, r, order, seed):
    A, F, B, K, R = random_system(n, m, r, seed)
    gamma = math.inf
    if r:
        gopt = optimal_gamma(A, B @ np.linalg.inv(np.linalg.cholesky(R).T), K,
                             np.eye(n)).gamma_opt
        gamma = 2.0 * gopt if gopt > 0 else 1.0
    try:
        res = solve_hji(from_kronecker(A, F, B, K=K, R=R), gamma=gamma, order=order)
    except InfeasibleGammaError:
        assume(False)
    # nearly uncontrollable draws (|P| ~ 1e6, V4 ~ 1e18) are ill-conditioned for any method:
    # both solvers then agree only to ~cond * eps; the 1e-9 claim is for reasonable problems
    assume(np.abs(res.P).max() < 1e3)
    kr = solve_kronecker(A, F, B, K=K, R=R, gamma=gamma, degree=order + 1)
    vm, um, wm = kr.value_monomials(n), kr.control_monomials(n), kr.disturbance_monomials(n)
    for d in range(2, order + 2):
        assert rel_err(res.value.block(d), vm[d]) < 1e-9
    for d in range(1, order + 1):
        assert rel_err(res.control.block(d), um[d]) < 1e-9
        if r:
            assert rel_err(res.disturbance.block(d), wm[d]) < 1e-9
    # residual: zero through degree order + 1, non-zero at order + 2 (generic system)
    rep = res.residual
    assert rep.relative[:-1].max() < 1e-9
    assert rep.lowest_degree == order + 2
