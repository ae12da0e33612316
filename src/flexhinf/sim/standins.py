r"""Baseline controllers (LQR, LQR plus a cubic term) built with SciPy: a public reference.

Public and documented (docs/sim.md, "Baseline controllers"): they are the controllers of the
``flexhinf sweep`` task ``arm_step`` (:mod:`flexhinf.experiments.sweep_tasks`), the reference
the benchmarks time (``bench/sim.py``) and the simplest way to close a loop on an arm without
an H-infinity design.  They are *not* thesis designs: the Theorem 6.3 regulator and the
power-series HJI regulators come from :mod:`flexhinf.linear` and :mod:`flexhinf.hji`.  They
use the same controller protocol:

* :func:`lqr_feedback` -- LQR state feedback on the linearised arm (physical coordinates);
* :func:`cubic_feedback` -- the LQR law plus a dense cubic term, u = -K s - beta (K s)^3,
  an order-3 polynomial in all n states (as many monomials as an order-3 power-series
  controller in n variables);
* :func:`design_regulator` -- LQR with integrator on the design coordinates (5.3) of a
  design arm (default 1 mode, no friction, as in 5.6.2), plus optional cubic terms in
  y - y_ref: a :class:`~flexhinf.sim.controllers.PolynomialRegulator`.
"""

from __future__ import annotations

from math import factorial

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ..models.arm import ArmModel
from ..validation import check_scalar
from . import controllers as C
from .polynomial import monomials


def _lqr(A: NDArray[np.float64], B: NDArray[np.float64], Q: NDArray[np.float64],
         R: float) -> NDArray[np.float64]:
    P = sla.solve_continuous_are(A, B, Q, np.array([[R]]))
    return (B.T @ P) / R


def lqr_gain(arm: ArmModel, *, tip_weight: float = 100.0, rate_weight: float = 1.0,
             r: float = 1.0) -> NDArray[np.float64]:
    """LQR gain K (1, n) on the Jacobian of the arm at 0 (physical coordinates).

    Q weights the tip position y = theta + tip_rad . delta by ``tip_weight`` and every
    velocity by ``rate_weight``.
    """
    A, B = arm.linearization()
    n, m = arm.n, arm.m
    c = np.zeros(n)
    c[0] = 1.0
    c[1:m + 1] = arm.structure.tip_rad
    Q = tip_weight * np.outer(c, c) + 1e-6 * np.eye(n)
    Q[m + 1:, m + 1:] += rate_weight * np.eye(m + 1)
    return _lqr(A, B, Q, r)


def lqr_feedback(arm: ArmModel, *, tip_weight: float = 100.0, rate_weight: float = 1.0,
                 r: float = 1.0) -> C.LinearController:
    """u = -K (x - x_ref) with the LQR gain of :func:`lqr_gain`, physical measurement."""
    K = lqr_gain(arm, tip_weight=tip_weight, rate_weight=rate_weight, r=r)
    return C.LinearController.state_feedback(K, measurement=C.physical(arm.n))


def cube_of_linear(k: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """(exponents, coefficients) of (k . s)^3 = sum_{|a|=3} 3!/a! k^a s^a (multinomial)."""
    kv = np.asarray(k, dtype=float).reshape(-1)
    E = monomials(kv.size, 3, min_degree=3)
    coef = np.array([factorial(3) / np.prod([factorial(int(e)) for e in row])
                     * np.prod(kv ** row) for row in E])
    return E, coef


def cubic_feedback(arm: ArmModel, *, beta: float = 0.01, tip_weight: float = 100.0,
                   rate_weight: float = 1.0, r: float = 1.0) -> C.PolynomialFeedback:
    """Order-3 polynomial feedback u = -K s - beta (K s)^3, physical measurement.

    ``beta`` [1/(N m)^2] scales the cubic stiffening; K from :func:`lqr_gain`.
    """
    b = check_scalar("beta", beta, nonnegative=True)
    K = lqr_gain(arm, tip_weight=tip_weight, rate_weight=rate_weight, r=r)[0]
    E3, c3 = cube_of_linear(K)
    E = np.concatenate([np.eye(arm.n, dtype=np.int64), E3])
    coef = np.concatenate([-K, -b * c3])[:, None]
    return C.PolynomialFeedback(E, coef, C.physical(arm.n))


def design_linearization(design_arm: ArmModel
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(A_d, B_d) of the design-coordinate model (5.3)-(5.5) at the origin.

    xd = S [q, M(delta) q'] so d xd = T dx with T = S blockdiag(I, M0) at 0.
    """
    A, B = design_arm.linearization()
    nq = design_arm.m + 1
    T = np.eye(design_arm.n)
    T[nq:, nq:] = design_arm.structure.M0
    T = design_arm.design_transform @ T
    Ti = np.linalg.inv(T)
    return T @ A @ Ti, T @ B


def design_regulator(design_arm: ArmModel, *, tip_weight: float = 100.0,
                     integral_weight: float = 10.0, r: float = 1.0, cubic: float = 0.0
                     ) -> C.PolynomialRegulator:
    """LQR with integrator xi' = y - y_ref on the design coordinates of ``design_arm``.

    u = -K [s, xi] - cubic (y - y_ref)^3, with s the design coordinates (5.3) and
    K the LQR gain of the augmented linearisation ([A_d, 0; e1', 0], [B_d; 0]).
    """
    Ad, Bd = design_linearization(design_arm)
    n = Ad.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = Ad
    Aa[n, 0] = 1.0
    Ba = np.vstack([Bd, [[0.0]]])
    Q = 1e-4 * np.eye(n + 1)
    Q[0, 0] += tip_weight
    Q[n, n] += integral_weight
    K = _lqr(Aa, Ba, Q, r)[0]
    E = np.eye(n + 1, dtype=np.int64)
    coef = -K
    if cubic:
        e3 = np.zeros((1, n + 1), dtype=np.int64)
        e3[0, 0] = 3
        E = np.concatenate([E, e3])
        coef = np.r_[coef, -float(cubic)]
    return C.PolynomialRegulator(np.zeros((1, 1)), np.ones((1, 1)), E, coef[:, None],
                                 C.design(design_arm))
