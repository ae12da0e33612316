r"""The H-infinity Riccati step of the power-series solver.

V^[2](x) = x'Px with P the stabilising PSD solution of (3.7),
``F'P + PF + P(KK'/gamma^2 - GG')P + J'J = 0``; the saddle point is ``u1 = -G'Px`` and
``w1 = K'Px / gamma^2`` (the printed (3.8)-(3.9) drop a factor 2; see docs/hji.md).
The linear toolbox owns the solver (:mod:`flexhinf.linear.riccati`); this module is the
small interface through which :mod:`flexhinf.hji` uses it, plus the two structural
pre-checks (stabilisability, no unobservable imaginary-axis mode) with messages phrased
for the HJI problem.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..linear import riccati as _lin
from ..linear.checks import check_no_imaginary_unobservable
from ..linear.checks import check_stabilizable as _check_stabilizable
from ..linear.riccati import GammaResult, RiccatiResult

__all__ = ["GammaResult", "RiccatiResult", "check_axis_detectable", "check_stabilizable",
           "optimal_gamma", "solve_hinf_riccati"]


def _k(F: ArrayLike, K: ArrayLike | None) -> ArrayLike:
    return np.zeros((np.asarray(F).shape[0], 0)) if K is None else K


def solve_hinf_riccati(F: ArrayLike, G: ArrayLike, K: ArrayLike | None, J: ArrayLike,
                       gamma: float, *,
                       check_rtol: float = 1e-7) -> RiccatiResult:
    """:func:`flexhinf.linear.riccati.solve_hinf_riccati` (``K = None``: no disturbance)."""
    return _lin.solve_hinf_riccati(F, G, _k(F, K), J, gamma, check_rtol=check_rtol)


def optimal_gamma(F: ArrayLike, G: ArrayLike, K: ArrayLike | None, J: ArrayLike, *,
                  rtol: float = 1e-6,
                  check_rtol: float = 1e-7, max_iter: int = 200) -> GammaResult:
    """:func:`flexhinf.linear.riccati.optimal_gamma` (``K = None``: no disturbance)."""
    return _lin.optimal_gamma(F, G, _k(F, K), J, rtol=rtol, check_rtol=check_rtol,
                              max_iter=max_iter)


def check_stabilizable(F: np.ndarray, G: np.ndarray) -> None:
    """Raise NotStabilizableError if (F, G) has an uncontrollable mode with Re >= 0."""
    _check_stabilizable(np.asarray(F, float), np.asarray(G, float),
                        names=("the linearisation F", "the control input G"))


def check_axis_detectable(F: np.ndarray, J: np.ndarray, *,
                          what: str = "the penalised output z") -> None:
    """Raise NotDetectableError if (J, F) has an unobservable mode on the imaginary axis."""
    check_no_imaginary_unobservable(np.asarray(F, float), np.asarray(J, float),
                                    names=("F", what))
