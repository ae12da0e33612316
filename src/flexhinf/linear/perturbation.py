r"""Parametric perturbation: critical scale k* of ``A + k Delta_A`` and the fractional form
(6.38)-(6.40).

``critical_scale`` finds the smallest ``k > 0`` at which the spectral abscissa
``alpha(k) = max Re lambda(A_cl(k))`` of the closed loop crosses zero: a scan on a grid
``0 < k <= k_max`` brackets the first sign change, then bisection narrows it to ``rtol``; the
crossing eigenvalue (its frequency tells flutter from divergence) is reported.
``monte_carlo_fractional`` draws random ``Delta_AB = (Delta A_x : Delta A_xv : Delta B_x)``
of (6.40), scaled to a given ``||Delta_AB||_2``, and reports the fraction of stable loops.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import check_matrix, check_scalar

__all__ = ["CriticalScale", "FractionalMonteCarlo", "critical_scale", "monte_carlo_fractional",
           "spectral_abscissa"]


def spectral_abscissa(A: NDArray[np.float64]) -> float:
    """``max Re lambda(A)``."""
    return float(np.max(np.linalg.eigvals(A).real))


@dataclass(frozen=True)
class CriticalScale:
    """First loss of stability along ``k``.

    ``k_star`` is ``inf`` if the loop stays stable up to ``k_max``; ``nan`` if it is
    unstable already at k = 0.  ``crossing_eigenvalue`` is the rightmost eigenvalue at the
    upper end of the final bracket.
    """

    k_star: float
    crossing_eigenvalue: complex | None
    abscissa_at_0: float
    k_max: float
    rtol: float
    message: str


def critical_scale(A_of_k: Callable[[float], NDArray[np.float64]] | tuple[NDArray[np.float64],
                                                                          NDArray[np.float64]], *,
                   k_max: float = 10.0, grid: int = 200, rtol: float = 1e-6) -> CriticalScale:
    """Critical perturbation scale k* (bisection on the spectral abscissa).

    Parameters
    ----------
    A_of_k
        Either a callable ``k -> A_cl(k)`` or a pair ``(A_cl0, Delta)`` meaning
        ``A_cl(k) = A_cl0 + k Delta``.
    k_max, grid
        Search range ``(0, k_max]`` and the number of scan points that bracket the first
        crossing (a crossing and re-entry between two grid points would be missed).
    rtol
        Relative width of the final bracket.
    """
    f: Callable[[float], NDArray[np.float64]]
    if isinstance(A_of_k, tuple):
        A0 = check_matrix("A_cl0", A_of_k[0], square=True)
        dA = check_matrix("Delta", A_of_k[1], shape=A0.shape)

        def affine(k: float) -> NDArray[np.float64]:
            return A0 + k * dA

        f = affine
    else:
        f = A_of_k
    k_max = check_scalar("k_max", k_max, positive=True)
    grid = check_scalar("grid", grid, integer=True, low=2)
    rtol = check_scalar("rtol", rtol, positive=True)
    a0 = spectral_abscissa(f(0.0))
    if a0 >= 0:
        return CriticalScale(k_star=math.nan, crossing_eigenvalue=None, abscissa_at_0=a0,
                             k_max=k_max, rtol=rtol,
                             message=f"unstable without perturbation (abscissa {a0:.4g})")
    ks = np.linspace(0.0, k_max, grid + 1)
    lo = 0.0
    hi = None
    for k in ks[1:]:
        if spectral_abscissa(f(float(k))) >= 0:
            hi = float(k)
            break
        lo = float(k)
    if hi is None:
        return CriticalScale(k_star=math.inf, crossing_eigenvalue=None, abscissa_at_0=a0,
                             k_max=k_max, rtol=rtol,
                             message=f"stable for all scanned k in (0, {k_max:g}] ({grid} points)")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if spectral_abscissa(f(mid)) >= 0:
            hi = mid
        else:
            lo = mid
    ev = np.linalg.eigvals(f(hi))
    lam = complex(ev[np.argmax(ev.real)])
    kind = "divergence (real eigenvalue)" if abs(lam.imag) < 1e-6 * max(1.0, abs(lam)) \
        else f"flutter at {abs(lam.imag):.4g} rad/s"
    return CriticalScale(k_star=hi, crossing_eigenvalue=lam, abscissa_at_0=a0, k_max=k_max,
                         rtol=rtol,
                         message=f"k* = {hi:.6g}: {kind}, crossing eigenvalue {lam:.4g}")


@dataclass(frozen=True)
class FractionalMonteCarlo:
    """Monte-Carlo of the fractional uncertainty (6.40) at fixed ``||Delta_AB||_2``."""

    norm: float
    samples: int
    stable_fraction: float
    worst_abscissa: float
    seed: int


def monte_carlo_fractional(A_x: ArrayLike, A_xv: ArrayLike, B_x: ArrayLike, A_v: ArrayLike,
                           B_v: ArrayLike, closed_loop_of: Callable[[NDArray[np.float64],
                                                                     NDArray[np.float64]],
                                                                 NDArray[np.float64]], *,
                           norm: float, samples: int = 200, seed: int = 0) \
        -> FractionalMonteCarlo:
    """Random ``Delta_AB`` of (6.40) with ``||Delta_AB||_2 = norm``: stable fraction.

    ``closed_loop_of(A_full, B_full)`` must return the closed-loop state matrix for the
    perturbed full plant ``[[A_x + dA_x, A_xv + dA_xv], [0, A_v]]``, ``[B_x + dB_x; B_v]``.
    Entries of Delta_AB are i.i.d. normal, then scaled to the requested spectral norm.
    """
    A_x = check_matrix("A_x", A_x, square=True)
    nx = A_x.shape[0]
    A_xv = check_matrix("A_xv", A_xv, shape=(nx, None))
    B_x = check_matrix("B_x", B_x, shape=(nx, 1))
    A_v = check_matrix("A_v", A_v, square=True)
    B_v = check_matrix("B_v", B_v, shape=(A_v.shape[0], 1))
    norm = check_scalar("norm", norm, nonnegative=True)
    samples = check_scalar("samples", samples, integer=True, low=1)
    rng = np.random.default_rng(seed)
    nv = A_v.shape[0]
    stable = 0
    worst = -math.inf
    for _ in range(samples):
        D = rng.standard_normal((nx, nx + nv + 1))
        s = np.linalg.norm(D, 2)
        D = D * (norm / s) if s > 0 else D
        dAx, dAxv, dBx = D[:, :nx], D[:, nx:nx + nv], D[:, nx + nv:]
        Af = np.block([[A_x + dAx, A_xv + dAxv], [np.zeros((nv, nx)), A_v]])
        Bf = np.vstack([B_x + dBx, B_v])
        a = spectral_abscissa(closed_loop_of(Af, Bf))
        worst = max(worst, a)
        stable += a < 0
    return FractionalMonteCarlo(norm=norm, samples=samples, stable_fraction=stable / samples,
                                worst_abscissa=worst, seed=seed)
