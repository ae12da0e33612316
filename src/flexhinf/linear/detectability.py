r"""Zero-state detectability test (5.7) and imaginary-axis decoupling tests (Theorem 6.3).

(5.7): the linear system ``[F, G, J, 0]`` satisfies the rank condition

.. math::  \mathrm{rank} \begin{bmatrix} F - j\omega I & G \\ J & 0 \end{bmatrix} = n + m
           \quad \forall \omega \in \mathbb{R}

(``m`` inputs; the thesis writes ``1 + n`` for its single torque) iff the Rosenbrock pencil
has no invariant zero on the imaginary axis (this includes unobservable and uncontrollable
imaginary-axis modes, which are decoupling zeros).  Invariant zeros are the finite
generalised eigenvalues of the pencil ``([[F, G], [J, 0]], diag(I, 0))`` for square systems;
for tall systems (more outputs than inputs) they are the common zeros of two random square
compressions of the outputs, each confirmed by the smallest singular value of the pencil.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ShapeError
from .checks import cols_match, rows_match, square

__all__ = ["DetectabilityResult", "imaginary_axis_modes", "invariant_zeros",
           "zero_state_detectability"]


@dataclass(frozen=True)
class DetectabilityResult:
    """Outcome of the rank test (5.7).

    Attributes
    ----------
    detectable : bool
        True when the rank condition holds for every real omega.
    offending_frequency : float | None
        omega [rad/s] where the rank drops (None if detectable).
    zeros : ndarray
        Invariant zeros of ``[F, G, J, 0]`` (complex).
    min_sigma_on_axis : float
        Smallest relative singular value ``sigma_{n+m} / sigma_1`` of the pencil at the
        imaginary-axis zero candidates and at omega = 0 (a rank margin).
    message : str
        Summary.
    """

    detectable: bool
    offending_frequency: float | None
    zeros: NDArray[np.complex128]
    min_sigma_on_axis: float
    message: str


def _validate(F: ArrayLike, G: ArrayLike, J: ArrayLike,
              names: tuple[str, str, str] = ("F", "G", "J")) \
        -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Square F, G with as many rows and J with as many columns (names in messages)."""
    F = square(names[0], F)
    n = F.shape[0]
    return (F, rows_match(names[1], G, n, names[0]), cols_match(names[2], J, n, names[0]))


def _pencil_sigma(F, G, J, s: complex) -> float:
    n, m = G.shape
    L = np.block([[F - s * np.eye(n), G], [J, np.zeros((J.shape[0], m))]])
    sv = np.linalg.svd(L, compute_uv=False)
    k = n + m
    if sv.size < k:
        return 0.0
    return float(sv[k - 1] / max(sv[0], 1e-300))


def _square_zeros(F, G, J) -> NDArray[np.complex128]:
    n, m = G.shape
    M = np.block([[F, G], [J, np.zeros((m, m))]])
    E = sla.block_diag(np.eye(n), np.zeros((m, m)))
    with np.errstate(all="ignore"):
        ev = sla.eigvals(M, E)
    ev = ev[np.isfinite(ev)]
    return ev[np.abs(ev) < 1e12]


def invariant_zeros(F: ArrayLike, G: ArrayLike, J: ArrayLike) -> NDArray[np.complex128]:
    """Invariant zeros of ``[F, G, J, 0]`` (square or tall systems)."""
    F, G, J = _validate(F, G, J)
    m, p = G.shape[1], J.shape[0]
    if p == m:
        return _square_zeros(F, G, J)
    if p < m:
        raise ShapeError(f"G, J: the test (5.7) needs at least as many outputs as inputs "
                         f"(J has {p} rows, G has {m} columns)")
    rng = np.random.default_rng(12345)
    z1 = _square_zeros(F, G, rng.standard_normal((m, p)) @ J)
    z2 = _square_zeros(F, G, rng.standard_normal((m, p)) @ J)
    out = []
    for z in z1:
        if z2.size and np.min(np.abs(z2 - z)) <= 1e-6 * max(1.0, abs(z)) \
                and _pencil_sigma(F, G, J, z) < 1e-8:
            out.append(z)
    return np.array(out, dtype=complex)


def zero_state_detectability(F: ArrayLike, G: ArrayLike, J: ArrayLike, *,
                             tol: float = 1e-8) -> DetectabilityResult:
    """Rank test (5.7) over all real omega, reporting the offending frequency.

    Parameters
    ----------
    F, G, J : array_like
        Linearised model ``x' = F x + G u``, ``y = J x`` (5.8).
    tol
        A zero ``z`` lies on the imaginary axis if ``|Re z| <= tol * max(1, |z|)``; the
        rank drops at omega if ``sigma_{n+m}/sigma_1 <= tol``.

    Returns
    -------
    DetectabilityResult
    """
    F, G, J = _validate(F, G, J)
    n, m = G.shape
    if J.shape[0] < m:
        raise ShapeError(f"J: (5.7) requires at least as many outputs ({J.shape[0]}) as "
                         f"inputs ({m})")
    if n + m > 0 and _normal_rank_deficient(F, G, J, tol):
        return DetectabilityResult(detectable=False, offending_frequency=0.0,
                                   zeros=np.zeros(0, dtype=complex), min_sigma_on_axis=0.0,
                                   message="the Rosenbrock pencil is rank deficient for every "
                                           "s (normal rank < n + m): (5.7) fails at every omega")
    zeros = invariant_zeros(F, G, J)
    sig0 = _pencil_sigma(F, G, J, 0.0)
    cands = [z for z in zeros if abs(z.real) <= tol * max(1.0, abs(z))]
    sig = [sig0] + [_pencil_sigma(F, G, J, 1j * z.imag) for z in cands]
    msig = float(min(sig))
    if cands:
        z = min(cands, key=lambda c: abs(c.imag))
        w = abs(float(z.imag))
        return DetectabilityResult(detectable=False, offending_frequency=w, zeros=zeros,
                                   min_sigma_on_axis=msig,
                                   message=f"rank condition (5.7) fails at omega = {w:.6g} "
                                           f"rad/s (invariant zero {complex(z):.6g} on the "
                                           f"imaginary axis)")
    if sig0 <= tol:
        return DetectabilityResult(detectable=False, offending_frequency=0.0, zeros=zeros,
                                   min_sigma_on_axis=msig,
                                   message="rank condition (5.7) fails at omega = 0")
    return DetectabilityResult(detectable=True, offending_frequency=None, zeros=zeros,
                               min_sigma_on_axis=msig,
                               message=f"rank condition (5.7) holds for all real omega "
                                       f"({zeros.size} invariant zeros, none on the imaginary "
                                       f"axis)")


def _normal_rank_deficient(F, G, J, tol) -> bool:
    rng = np.random.default_rng(7)
    s = complex(rng.standard_normal(), rng.standard_normal())
    return _pencil_sigma(F, G, J, s) <= tol


def imaginary_axis_modes(A: ArrayLike, B: ArrayLike, C: ArrayLike, *, tol: float = 1e-8) \
        -> list[tuple[str, complex]]:
    """Uncontrollable (from B) / unobservable (from C) eigenvalues of A on the imaginary axis.

    Theorem 6.3 assumes ``(C_1, A_x, A_xv)`` has none.  Returns a list of
    ``("uncontrollable" | "unobservable", eigenvalue)``; empty when the assumption holds.
    """
    A, B, C = _validate(A, B, C, ("A", "B", "C"))
    n = A.shape[0]
    lam = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    out: list[tuple[str, complex]] = []
    for lm in lam:
        if abs(lm.real) > tol * scale or lm.imag < -tol * scale:
            continue
        Mc = np.hstack([A - lm * np.eye(n), B])
        Mo = np.vstack([A - lm * np.eye(n), C])
        for kind, Mx in (("uncontrollable", Mc), ("unobservable", Mo)):
            sv = np.linalg.svd(Mx, compute_uv=False)
            if sv[n - 1] <= tol * max(1.0, sv[0]):
                out.append((kind, complex(lm)))
    return out
