r"""The scalar example of thesis 4.5 (van der Schaft's example), solved exactly.

System (4.1) with n = 1::

    x' = u + atan(x) w,     z = A (theta x, u)     (theta = A = 1 in the thesis)

Two readings of the output weighting of Lemma 4.2 are carried: ``weight`` = theta on the
state part of z only, and ``output_scale`` = A, the matrix A = A I of (4.35) on the whole z.

With the Hamiltonian convention of (3.10) (no factor 1/2),
``H(x, p, u, w) = p (u + atan(x) w) + theta^2 x^2 + u^2 - gamma^2 w^2``, the saddle point is
``u* = -p/2``, ``w* = atan(x) p / (2 gamma^2)`` and the HJI equation H* = 0 reads
``p^2 (1 - atan(x)^2/gamma^2) / 4 = theta^2 x^2``, so (taking V > 0)::

    V_x = 2 theta x / sqrt(1 - atan(x)^2 / gamma^2),
    u*  = -theta x / sqrt(1 - atan(x)^2 / gamma^2),  w* = atan(x) V_x / (2 gamma^2).

The exact solution exists iff |atan x| < gamma: the exact domain of validity is
|x| < tan(gamma) (= 1.5574 for gamma = 1; all of R once gamma >= pi/2).  The power-series
controllers of order k are the Taylor truncations of u* (odd orders 1, 3, 5, ...), the
storage of the same order the truncation of V (V_x to order k); all series are derived with
SymPy from the closed form above (the HJI engine is cross-checked against them).

With the whole-output weight A (Lemma 4.2, (4.35)) the Hamiltonian is
``p u + A^2 (theta^2 x^2 + u^2) + p^2 atan(x)^2 / (4 gamma^2)``; dividing by A^2 and writing
p = A^2 q gives the unweighted Hamiltonian in q with gamma replaced by gamma / A.  Hence
``V_x = A^2 q``, ``u* = -q/2`` and ``w* = atan(x) q / (2 (gamma/A)^2)`` with q the costate
of the unweighted problem at level ``gamma / A`` (:attr:`ScalarExample.effective_gamma`):
the exact domain is |x| < tan(gamma / A), which shrinks for A > 1 and grows for A < 1.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..exceptions import ArgumentError
from ..validation import check_scalar

#: the state symbol of every SymPy expression of this module
X = sp.Symbol("x", real=True)


def exact_rational(value: float) -> sp.Expr:
    """``value`` as an exact SymPy rational (``sp.nsimplify(value, rational=True)``)."""
    return sp.nsimplify(value, rational=True)


@functools.lru_cache(maxsize=256)
def series_exact(gamma: float, weight: float, order: int) -> tuple[sp.Expr, sp.Expr]:
    """Exact (rational) Taylor polynomials of V_x and w* to degree ``order`` (SymPy)."""
    g = exact_rational(gamma)
    th = exact_rational(weight)
    a = sp.atan(X)
    p = 2 * th * X / sp.sqrt(1 - a**2 / g**2)
    w = a * p / (2 * g**2)
    return tuple(sp.expand(sp.series(e, X, 0, order + 1).removeO())
                 for e in (p, w))


@functools.lru_cache(maxsize=256)
def _series(gamma: float, weight: float, order: int) -> tuple[tuple[float, ...], ...]:
    out = []
    for ser in series_exact(gamma, weight, order):
        poly = sp.Poly(ser, X)
        coeffs = [0.0] * (order + 1)
        for (k,), c in poly.terms():
            coeffs[k] = float(c)
        out.append(tuple(coeffs))
    return tuple(out)


@dataclass(frozen=True)
class ScalarExample:
    """x' = u + atan(x) w, z = output_scale (weight x, u), attenuation level ``gamma``
    (thesis 4.5; ``weight`` and ``output_scale`` are the two readings of Lemma 4.2)."""

    gamma: float = 1.0
    weight: float = 1.0
    output_scale: float = 1.0

    def __post_init__(self) -> None:
        check_scalar("gamma", self.gamma, positive=True)
        check_scalar("weight", self.weight, positive=True)
        check_scalar("output_scale", self.output_scale, positive=True)

    @property
    def effective_gamma(self) -> float:
        """gamma / output_scale: the level of the equivalent unweighted problem (module doc)."""
        return self.gamma / self.output_scale

    # ----------------------------------------------------------------- exact
    def exact_costate(self, x: object) -> np.ndarray:
        """V_x of the exact solution (NaN outside |atan x| < gamma)."""
        xx = np.asarray(x, dtype=float)
        d = 1.0 - np.arctan(xx) ** 2 / self.effective_gamma**2
        a2 = self.output_scale**2
        with np.errstate(invalid="ignore"):
            return np.where(d > 0, 2 * a2 * self.weight * xx / np.sqrt(np.where(d > 0, d, 1.0)),
                            np.nan)

    def exact_control(self, x: object) -> np.ndarray:
        """u* = -V_x / (2 output_scale^2)."""
        return -0.5 * self.exact_costate(x) / self.output_scale**2

    def exact_disturbance(self, x: object) -> np.ndarray:
        """w* = atan(x) V_x / (2 gamma^2)."""
        return np.arctan(np.asarray(x, float)) * self.exact_costate(x) / (2 * self.gamma**2)

    def exact_domain(self) -> float:
        """Half-width of the exact domain of validity, tan(gamma / output_scale) (inf if that
        is >= pi/2)."""
        g = self.effective_gamma
        return math.tan(g) if g < math.pi / 2 else math.inf

    def linear_domain(self) -> float:
        """Half-width for the linear controller u = -weight x with the best storage:
        |atan x| <= gamma / sqrt(2) (see :func:`flexhinf.analysis.validity.domain_best_storage`).
        """
        c = self.effective_gamma / math.sqrt(2.0)
        return math.tan(c) if c < math.pi / 2 else math.inf

    # ---------------------------------------------------------------- series
    def series(self, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Taylor coefficients (ascending powers, length order + 1) of (V_x, u*, w*)."""
        k = check_scalar("order", order, integer=True, low=1)
        if k > 25:
            raise ArgumentError(f"order: at most 25 for the SymPy series, got {order!r}")
        p, w = _series(float(self.effective_gamma), float(self.weight), int(k))
        pc = np.array(p)
        return self.output_scale**2 * pc, -0.5 * pc, np.array(w)

    def hamiltonian(self, x: object, p: object, u: object) -> np.ndarray:
        """max_w H(x, p, u, w) = p u + A^2 (weight^2 x^2 + u^2) + p^2 atan(x)^2 / (4 gamma^2)
        with A = output_scale."""
        xx, pp, uu = (np.asarray(v, dtype=float) for v in (x, p, u))
        return (pp * uu + self.output_scale**2 * (self.weight**2 * xx**2 + uu**2)
                + pp**2 * np.arctan(xx) ** 2 / (4 * self.gamma**2))


def polyval_asc(coeffs: np.ndarray, x: object) -> np.ndarray:
    """Evaluate sum_k coeffs[k] x^k (ascending order)."""
    return np.polynomial.polynomial.polyval(np.asarray(x, dtype=float), coeffs)
