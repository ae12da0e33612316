r"""Domain of validity of the HJI inequality (thesis Ch. 4, Def. 4.1) for scalar systems.

For a controller u(x) the closed loop is dissipative with storage V (L2 gain <= gamma) where
the HJI / dissipation inequality holds pointwise::

    H(x, V_x, u) = max_w [V_x (f + g u + k w) + |z|^2 - gamma^2 w^2]
                 = V_x (f + g u) + theta^2 h^2 + u^2 + V_x^2 k^2 / (4 gamma^2)  <=  0.

Three measures of the region around 0 where it holds, reported as half-widths r (the
largest interval (-r, r) on which it holds for every x != 0):

(a) :func:`domain_truncated_storage` -- with the truncated storage of the same order as the
    controller (V_x of order k with u_k = -V_x,k / 2): H(x, V_x,k(x), u_k(x)) <= 0.
    Because the exact solution satisfies the HJI *equation* (H = 0), the sign of H near
    0 is that of the first neglected Taylor term; when it is positive, (a) is empty (r = 0).
    The sign is decided exactly from the SymPy series; away from 0, H is evaluated with
    mpmath (60 digits), so cancellation cannot flip it.
(b) :func:`domain_best_storage` -- with the best storage: for a scalar system the inequality
    is quadratic in p = V_x, so some p of the sign of x (V increasing away from 0) makes it
    hold iff ``(f + g u)^2 >= k^2 (theta^2 h^2 + u^2) / gamma^2`` and ``(f + g u) x < 0``;
    on an interval where this holds the root p(x) is continuous and integrates to a
    positive definite V, so (b) is the exact domain for that controller.
(c) :func:`lyapunov_estimate` -- the estimate of Lemma 4.1 / Theorem 4.1 / (4.28)-(4.29).

The radius search scans a uniform grid of ``n_grid`` points on (0, x_max] and refines the
first failure by bisection to ``tol``; the result states both.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mpmath
import numpy as np
import sympy as sp

from ..examples.scalar import ScalarExample, X, exact_rational, polyval_asc, series_exact
from ..exceptions import ArgumentError
from ..validation import check_scalar


@dataclass(frozen=True)
class DomainResult:
    """A half-width of a domain around 0 and how it was found."""

    radius: float
    method: str
    order: int | None
    x_max: float
    grid_step: float
    tol: float
    limited: bool  # True if valid up to x_max (radius is a lower bound)
    note: str = ""


def search_radius(valid: Callable[[float], bool], *, x_max: float, n_grid: int = 4000,
                  tol: float = 1e-10, x_min: float = 0.0) -> tuple[float, bool]:
    """Largest r such that ``valid(x)`` and ``valid(-x)`` for all grid x in (x_min, r).

    Returns (r, limited); ``limited`` is True when no failure was found up to ``x_max``.
    """
    xm = check_scalar("x_max", x_max, positive=True)
    n = int(check_scalar("n_grid", n_grid, integer=True, low=2))
    grid = np.linspace(xm / n, xm, n)
    prev = x_min
    for x in grid:
        if x <= x_min:
            continue
        if not (valid(float(x)) and valid(float(-x))):
            lo, hi = prev, float(x)
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                if valid(mid) and valid(-mid):
                    lo = mid
                else:
                    hi = mid
            return lo, False
        prev = float(x)
    return xm, True


def _check_order(order: int) -> int:
    k = int(check_scalar("order", order, integer=True, low=1))
    if k % 2 == 0:
        raise ArgumentError(f"order: the example's controllers are odd (u* is odd in x), "
                            f"use an odd order, got {order!r}")
    return k


def _hji_truncated_expr(ex: ScalarExample, order: int) -> sp.Expr:
    # with the whole-output weight A, H = A^2 H_unweighted(gamma / A) (examples.scalar docstring)
    p_exact, _ = series_exact(float(ex.effective_gamma), float(ex.weight), order)
    q = sp.expand(p_exact / X)
    g, th = exact_rational(ex.effective_gamma), exact_rational(ex.weight)
    # H / x^2 with p = x q(x), u = -p/2:  theta^2 - q^2 (1 - atan^2/gamma^2) / 4
    return th**2 - q**2 * (1 - sp.atan(X) ** 2 / g**2) / 4


def domain_truncated_storage(ex: ScalarExample, order: int, *, x_max: float = 3.0,
                             n_grid: int = 3000, tol: float = 1e-10) -> DomainResult:
    """(a): where H(x, V_x,k, u_k) <= 0 with the order-k truncations of V_x and u*."""
    k = _check_order(order)
    expr = _hji_truncated_expr(ex, k)
    lead = sp.series(expr, X, 0, k + 4).removeO()
    lead_terms = sp.Poly(sp.expand(lead), X).terms() if lead != 0 else []
    lead_terms = sorted(lead_terms, key=lambda t: t[0][0])
    lead_c = next((float(c) for (_, c) in lead_terms if c != 0), 0.0)
    if lead_c > 0:
        return DomainResult(0.0, "truncated storage", k, x_max, x_max / n_grid, tol, False,
                            note=f"H/x^2 = {lead_c:+.4g} x^{lead_terms[0][0][0]} + ... > 0 "
                                 "next to 0: the first neglected Taylor term has the wrong "
                                 "sign, so the inequality fails arbitrarily close to 0")
    f = sp.lambdify(X, expr, modules="mpmath")
    mpmath.mp.dps = 60

    def valid(x: float) -> bool:
        return bool(f(mpmath.mpf(x)) <= 0)

    r, lim = search_radius(valid, x_max=x_max, n_grid=n_grid, tol=tol)
    return DomainResult(r, "truncated storage", k, x_max, x_max / n_grid, tol, lim,
                        note=f"H/x^2 = {lead_c:+.4g} x^... < 0 next to 0")


def best_storage_condition(ex: ScalarExample, u: Callable[[float], float]
                           ) -> Callable[[float], bool]:
    """Pointwise existence of V_x (of the sign of x) making H <= 0 for controller u (b).

    With the whole-output weight A, H = p u + A^2 c + p^2 k^2 / (4 gamma^2), c = theta^2 x^2
    + u^2, has a root p of the sign of x iff u x < 0 and u^2 >= A^2 c k^2 / gamma^2, i.e. the
    unweighted condition at level gamma / A.
    """
    g2 = ex.effective_gamma**2
    th2 = ex.weight**2

    def valid(x: float) -> bool:
        if x == 0.0:
            return True
        uu = float(u(x))
        if not math.isfinite(uu) or uu * x >= 0:
            return False
        a2 = math.atan(x) ** 2
        return uu * uu * (1.0 - a2 / g2) >= a2 * th2 * x * x / g2

    return valid


def domain_best_storage(ex: ScalarExample, order: int | None, *, x_max: float = 3.0,
                        n_grid: int = 3000, tol: float = 1e-10) -> DomainResult:
    """(b): domain for the order-k controller (``order=None``: the exact u*) with the best
    storage function; closed form for order 1: |atan x| <= gamma / sqrt(2)."""
    if order is None:
        def u(x: float) -> float:
            return float(ex.exact_control(x))
        k = None
    else:
        k = _check_order(order)
        _, uc, _ = ex.series(k)

        def u(x: float) -> float:
            return float(polyval_asc(uc, x))
    r, lim = search_radius(best_storage_condition(ex, u), x_max=x_max, n_grid=n_grid, tol=tol)
    return DomainResult(r, "best storage", k, x_max, x_max / n_grid, tol, lim)


@dataclass(frozen=True)
class LyapunovEstimate:
    """Estimate (4.28)-(4.29) of Theorem 4.1 for s (controller order s - 1)."""

    s: int
    k0_hat: float
    a: float
    k1: float
    reading: str


def _mp_coeffs(expr: sp.Expr, n: int) -> list:
    """Ascending mpmath coefficients (exact rationals, current precision) of a polynomial."""
    out = [mpmath.mpf(0)] * (n + 1)
    if expr != 0:
        for (k,), c in sp.Poly(expr, X).terms():
            c = sp.Rational(c)
            out[k] = mpmath.mpf(int(c.p)) / int(c.q)
    return out


def perturbation_ratio(ex: ScalarExample, s: int) -> Callable[[Any], Any]:
    r"""x -> |V_x g2(x)| (1 - x) / x^s for 0 < x < 1, evaluated in mpmath (the caller sets
    the precision; see :func:`perturbation_constant`).

    g2 (4.21) = -(u* - u_{s-1}) - atan(x) (w* - w_{s-1}) with the exact u*, w*, V_x of
    :mod:`flexhinf.examples.scalar` and their Taylor truncations of degree s - 1 (exact
    rational coefficients from SymPy).  The difference u* - u_{s-1} is O(x^(s+1)): in double
    precision it is cancellation noise for small x, which is why this works in mpmath.
    """
    ss = int(check_scalar("s", s, integer=True, low=2))
    # series of the equivalent unweighted problem at gamma / A (examples.scalar docstring):
    # V_x = A^2 q, u* = -q/2, w* = atan(x) q / (2 (gamma/A)^2)
    p_ser, w_ser = series_exact(float(ex.effective_gamma), float(ex.weight), ss - 1)
    pc = _mp_coeffs(p_ser, ss - 1)
    wc = _mp_coeffs(w_ser, ss - 1)
    g, th = exact_rational(ex.effective_gamma), exact_rational(ex.weight)
    a_q = sp.Rational(exact_rational(ex.output_scale))
    g_q, th_q = sp.Rational(g), sp.Rational(th)

    def ratio(x: object) -> object:
        xm = mpmath.mpf(x)
        gm = mpmath.mpf(int(g_q.p)) / int(g_q.q)
        tm = mpmath.mpf(int(th_q.p)) / int(th_q.q)
        am = mpmath.mpf(int(a_q.p)) / int(a_q.q)
        at = mpmath.atan(xm)
        d = 1 - at**2 / gm**2
        if d <= 0:
            return mpmath.inf
        q = 2 * tm * xm / mpmath.sqrt(d)
        u_rem = -q / 2 + mpmath.polyval(pc[::-1], xm) / 2   # u* - u_{s-1}
        w_rem = at * q / (2 * gm**2) - mpmath.polyval(wc[::-1], xm)
        g2 = -u_rem - at * w_rem
        return abs(am**2 * q * g2) * (1 - xm) / xm**ss

    return ratio


def perturbation_constant(ex: ScalarExample, s: int, *, n_grid: int = 200,
                          tol: float = 1e-12) -> float:
    r"""Smallest a in (4.24)-(4.25) for the example: sup_{0<x<1} |V_x g2| (1-x)/x^s.

    (4.24) with ``sum_{j>=s-2} |x|^j = |x|^(s-2) / (1 - |x|)`` asks
    ``|V_x g2(x)| <= a |x|^s / (1 - |x|)`` on ``|x| < 1``; the example is odd, so x > 0
    suffices.  The ratio (:func:`perturbation_ratio`) is evaluated in mpmath with
    ``30 + 4 (s + 2)`` digits (the remainder u* - u_{s-1} is of order x^(s+1), so its
    cancellation costs at most (s + 1) log10(1/x) digits at the smallest grid point
    x = 1/n_grid), on the grid x = j / n_grid, and the best grid point is refined by
    golden-section search to ``tol``.  Returns ``inf`` if the exact solution does not exist
    on all of (0, 1) (|atan x| >= gamma there).
    """
    ss = int(check_scalar("s", s, integer=True, low=2))
    n = int(check_scalar("n_grid", n_grid, integer=True, low=4))
    tl = check_scalar("tol", tol, positive=True)
    if math.atan(1.0) >= ex.effective_gamma:
        return math.inf
    f = perturbation_ratio(ex, ss)
    digits = 30 + 4 * (ss + 2) + int(math.log10(n)) * (ss + 1)
    with mpmath.workdps(digits):
        xs = [mpmath.mpf(j) / n for j in range(1, n)]
        vals = [f(x) for x in xs]
        j = max(range(len(vals)), key=lambda i: vals[i])
        lo = xs[j - 1] if j > 0 else mpmath.mpf(1) / (4 * n)
        hi = xs[j + 1] if j + 1 < len(xs) else 1 - mpmath.mpf(1) / (4 * n)
        best = vals[j]
        r = (mpmath.sqrt(5) - 1) / 2
        c, d = hi - r * (hi - lo), lo + r * (hi - lo)
        fc, fd = f(c), f(d)
        while hi - lo > tl:
            if fc > fd:
                hi, d, fd = d, c, fc
                c = hi - r * (hi - lo)
                fc = f(c)
            else:
                lo, c, fc = c, d, fd
                d = lo + r * (hi - lo)
                fd = f(d)
        best = max(best, fc, fd)
        return float(best)


def lyapunov_estimate(ex: ScalarExample, s: int, *, k1: float = 0.5,
                      a: float | None = None) -> LyapunovEstimate:
    """k0_hat(s) = sup{k0 in (0, 1): a sum_{j>=s-2} k0^j < k1} of (4.28).

    In one dimension the sublevel set (4.29) inside |x| < k0 is the interval itself, so the
    estimate of the domain is |x| < k0_hat.  ``a`` defaults to
    :func:`perturbation_constant` (the tightest constant of (4.24) for the example).
    Lemma B.1 writes k1 for k1/a, i.e. takes a = 1 -- pass ``a=1.0`` for that reading.
    """
    ss = int(check_scalar("s", s, integer=True, low=2))
    kk = check_scalar("k1", k1, positive=True)
    aa = perturbation_constant(ex, ss) if a is None else check_scalar("a", a, positive=True)
    # a k0^(s-2) / (1 - k0) is increasing in k0 on (0, 1): bisection on the boundary
    def g(k0: float) -> float:
        return aa * k0 ** (ss - 2) / (1 - k0) - kk
    if g(1e-12) >= 0:
        k0 = 0.0
    else:
        lo, hi = 1e-12, 1 - 1e-15
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if g(mid) < 0:
                lo = mid
            else:
                hi = mid
        k0 = lo
    return LyapunovEstimate(ss, k0, aa, kk, reading=(
        f"(4.28) literally: sup k0 with a k0^(s-2)/(1-k0) < k1, k1 = {kk:g}, a = {aa:.4g}"))


def worst_case_attraction(ex: ScalarExample, order: int | None, *, x_max: float = 3.0,
                          n_grid: int = 3000, tol: float = 1e-10) -> DomainResult:
    """Domain of attraction of the worst-case closed loop (4.18) x' = u_k + atan(x) w_k
    (exact u*, w* when ``order`` is None): the interval on which x x' < 0 (scalar system)."""
    if order is None:
        def rhs(x: float) -> float:
            return float(ex.exact_control(x) + math.atan(x) * ex.exact_disturbance(x))
        k = None
    else:
        k = _check_order(order)
        _, uc, wc = ex.series(k)

        def rhs(x: float) -> float:
            return float(polyval_asc(uc, x) + math.atan(x) * polyval_asc(wc, x))

    def valid(x: float) -> bool:
        v = rhs(x)
        return x == 0.0 or (math.isfinite(v) and v * x < 0)

    r, lim = search_radius(valid, x_max=x_max, n_grid=n_grid, tol=tol)
    return DomainResult(r, "worst-case attraction", k, x_max, x_max / n_grid, tol, lim)
