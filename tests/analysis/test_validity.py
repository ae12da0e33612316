"""Domain of validity of the HJI inequality: the scalar example of thesis 4.5."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexhinf.analysis import validity as V
from flexhinf.examples.scalar import ScalarExample
from flexhinf.exceptions import ArgumentError


def test_exact_solution_satisfies_hji_equation():
    # closed form (4.5 / van der Schaft): H(x, V_x, u*) = 0 identically where it exists
    ex = ScalarExample()
    x = np.linspace(-1.5, 1.5, 301)
    H = ex.hamiltonian(x, ex.exact_costate(x), ex.exact_control(x))
    assert np.max(np.abs(H)) < 1e-12


def test_series_are_taylor_coefficients():
    # hand expansion: V_x = 2x/sqrt(1 - atan^2) = 2x + x^3 + x^5/12 + ...  (atan^2 = x^2 -
    # 2x^4/3 + ..., (1 - s)^(-1/2) = 1 + s/2 + 3 s^2/8)
    p, u, w = ScalarExample().series(5)
    assert np.allclose(p, [0, 2, 0, 1, 0, 1 / 12], atol=1e-15)
    assert np.allclose(u, -0.5 * p)
    assert np.allclose(w, [0, 0, 1, 0, 1 / 6, 0], atol=1e-15)  # atan(x) V_x / 2


@settings(max_examples=8, deadline=None)
@given(st.floats(0.3, 1.45))
def test_exact_domain_closed_form(gamma):
    # closed form: the exact solution exists iff |atan x| < gamma -> |x| < tan(gamma)
    ex = ScalarExample(gamma=gamma)
    r = V.domain_best_storage(ex, None, x_max=40.0, n_grid=4000)
    assert abs(r.radius - math.tan(gamma)) < 1e-7


@settings(max_examples=8, deadline=None)
@given(st.floats(0.3, 2.0))
def test_linear_domain_closed_form(gamma):
    # closed form: u = -x, best storage: (1 - a^2/g^2) >= a^2/g^2 -> |atan x| <= g/sqrt(2)
    ex = ScalarExample(gamma=gamma)
    r = V.domain_best_storage(ex, 1, x_max=40.0, n_grid=4000)
    assert abs(r.radius - math.tan(gamma / math.sqrt(2))) < 1e-7
    assert abs(ex.linear_domain() - math.tan(gamma / math.sqrt(2))) < 1e-15


def test_truncated_storage_sign_of_first_neglected_term():
    # order 1: V = x^2, u = -x gives H = x^2 atan(x)^2 > 0 for x != 0 (gamma = 1): empty
    ex = ScalarExample()
    assert V.domain_truncated_storage(ex, 1).radius == 0.0
    x = np.linspace(0.01, 1, 50)
    assert np.all(ex.hamiltonian(x, 2 * x, -x) > 0)
    r7 = V.domain_truncated_storage(ex, 7, n_grid=1000)
    assert 0 < r7.radius < math.tan(1.0)


def test_lyapunov_estimate_monotone_with_unit_constant():
    # Lemma B.1: with a fixed constant, k0_hat(s) increases with s; s = 2 with a = k1 = 1
    # ... closed form: 1/(1-k0) < k1 -> k0 < 1 - a/k1
    ex = ScalarExample()
    vals = [V.lyapunov_estimate(ex, s, a=1.0).k0_hat for s in (3, 4, 6, 8)]
    assert np.all(np.diff(vals) > 0)
    assert abs(V.lyapunov_estimate(ex, 2, k1=4.0, a=1.0).k0_hat - 0.75) < 1e-9


def test_worst_case_attraction_exact():
    # closed form: x' = u* + atan(x) w* = -x sqrt(1 - atan^2): attracts on |x| < tan 1
    ex = ScalarExample()
    assert abs(V.worst_case_attraction(ex, None).radius - math.tan(1.0)) < 1e-7


def test_bad_order():
    with pytest.raises(ArgumentError, match="order"):
        V.domain_best_storage(ScalarExample(), 2)
    with pytest.raises(ArgumentError, match="gamma"):
        ScalarExample(gamma=-1.0)


# ------------------------------------------------ (4.24) constant in arbitrary precision
def _reference_constant(s: int, gamma: float = 1.0) -> float:
    """Independent high-precision sup_{0<x<1} |V_x g2| (1-x)/x^s: Taylor coefficients by
    mpmath.taylor (numerical differentiation at 80 digits, not SymPy), a dense grid and a
    Newton step on the derivative (mpmath.findroot)."""
    import mpmath
    with mpmath.workdps(80):
        g = mpmath.mpf(gamma)

        def p(x):
            return 2 * x / mpmath.sqrt(1 - mpmath.atan(x) ** 2 / g**2)

        def u(x):
            return -p(x) / 2

        def w(x):
            return mpmath.atan(x) * p(x) / (2 * g**2)

        cu = mpmath.taylor(u, 0, s - 1)
        cw = mpmath.taylor(w, 0, s - 1)

        def ratio(x):
            ur = u(x) - mpmath.polyval(cu[::-1], x)
            wr = w(x) - mpmath.polyval(cw[::-1], x)
            return abs(p(x) * (-ur - mpmath.atan(x) * wr)) * (1 - x) / x**s

        xs = [mpmath.mpf(j) / 1000 for j in range(5, 996)]
        vals = [ratio(x) for x in xs]
        x0 = xs[max(range(len(vals)), key=lambda i: vals[i])]
        xm = mpmath.findroot(lambda x: mpmath.diff(ratio, x), x0)
        return float(max(ratio(xm), max(vals)))


@pytest.mark.parametrize("s", [2, 3, 4, 5, 6, 7, 8, 9, 10])
def test_perturbation_constant_high_precision(s):
    # reference: _reference_constant (mpmath.taylor + findroot at 80 digits); the old
    # double-precision ratio gave 25.4 for s = 8 (cancellation noise), the true value ~0.0068
    ref = _reference_constant(s)
    got = V.perturbation_constant(ScalarExample(), s)
    assert got == pytest.approx(ref, rel=1e-8)


def test_lyapunov_estimate_common_constant_monotone():
    # Lemma B.1: for one fixed a, k0_hat(s) is strictly increasing; closed form for s = 2:
    # a / (1 - k0) < k1 -> k0_hat = 1 - a / k1
    ex = ScalarExample()
    a = max(V.perturbation_constant(ex, s) for s in (2, 4, 6, 8, 10))
    vals = [V.lyapunov_estimate(ex, s, a=a).k0_hat for s in (2, 4, 6, 8, 10)]
    assert np.all(np.diff(vals) > 0)
    assert vals[0] == pytest.approx(1 - a / 0.5, abs=1e-12)


# ------------------------------------------------ Lemma 4.2, A = theta I on the whole z
@pytest.mark.parametrize("scale", [0.8, 1.25, 2.0])
def test_output_scale_solution_and_domains(scale):
    # closed form (examples.scalar docstring): V_x = 2 A^2 x / sqrt(1 - A^2 atan^2/gamma^2) solves
    # H = p u + A^2 (x^2 + u^2) + p^2 atan^2/4 = 0 with u* = -p/(2 A^2); exact domain
    # tan(1/A) and linear domain tan(1/(A sqrt 2)) (the gamma = 1 results at gamma / A)
    ex = ScalarExample(output_scale=scale)
    x = np.linspace(-0.5, 0.5, 101)
    p = 2 * scale**2 * x / np.sqrt(1 - scale**2 * np.arctan(x) ** 2)
    assert np.allclose(ex.exact_costate(x), p, rtol=1e-14, atol=0)
    assert np.max(np.abs(ex.hamiltonian(x, p, -p / (2 * scale**2)))) < 1e-12
    lin = V.domain_best_storage(ex, 1, x_max=40.0, n_grid=4000).radius
    assert lin == pytest.approx(math.tan(1 / (scale * math.sqrt(2))), abs=1e-7)
    if 1 / scale < math.pi / 2:
        exact = V.domain_best_storage(ex, None, x_max=40.0, n_grid=4000).radius
        assert exact == pytest.approx(math.tan(1 / scale), abs=1e-7)


def test_output_scale_series_match_taylor():
    # hand expansion at A = 2 (gamma = 1): V_x = 2 A^2 x (1 + A^2 x^2 / 2 + ...) = 8x + 16 x^3
    p, u, _ = ScalarExample(output_scale=2.0).series(3)
    assert np.allclose(p, [0, 8, 0, 16], atol=1e-13)
    assert np.allclose(u, -p / 8)


def test_bad_output_scale():
    with pytest.raises(ArgumentError, match="output_scale"):
        ScalarExample(output_scale=0.0)
