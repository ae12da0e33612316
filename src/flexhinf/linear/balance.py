r"""Gramians, Hankel singular values and balanced realisation (thesis 6.3.1, (6.13)-(6.14)).

For a stable ``(A, B, C)`` the Gramians solve the Lyapunov equations (6.14)
``A W_c + W_c A' + B B' = 0`` and ``A' W_o + W_o A + C' C = 0``; the Hankel singular values
are ``sigma_i = sqrt(lambda_i(W_c W_o))`` (decreasing).  They are computed by the
square-root method: with factors ``W_c = L_c L_c'`` and ``W_o = L_o L_o'``,
``sigma = svd(L_o' L_c)``; the balancing transformation is
``T = Sigma^{-1/2} U' L_o'``, ``T^{-1} = L_c V Sigma^{-1/2}`` (Laub et al. 1987), so that
both Gramians of ``(T A T^{-1}, T B, C T^{-1})`` equal ``diag(sigma)``.

Note on the thesis notation (proof of Theorem 6.2): in balanced coordinates
``W_c = W_o = Gamma^2``, so the diagonal of ``Gamma^2`` holds the Hankel singular values
``sigma_i`` and the thesis's ``gamma_1 = max sqrt(lambda(Gamma^2))`` is ``sqrt(sigma_1)``;
its approximation ``||Delta||_inf ~ 2 gamma_1^2`` therefore means ``2 sigma_1``
(Gawronski's result for a lightly damped mode), *not* twice the square of the largest
Hankel singular value, which is how the text words it (see docs/linear.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ..exceptions import NotHurwitzError
from .checks import cols_match, rows_match, square
from .statespace import unpack

__all__ = ["BalancedRealization", "balanced_realization", "gramians",
           "hankel_singular_values"]


@dataclass(frozen=True)
class BalancedRealization:
    """Balanced realisation ``(A_b, B_b, C_b) = (T A T^-1, T B, C T^-1)``.

    ``hsv`` are the Hankel singular values (decreasing); ``gramian_residual`` is
    ``max(||W_c,b - diag(hsv)||, ||W_o,b - diag(hsv)||) / hsv[0]``.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    T: NDArray[np.float64]
    T_inv: NDArray[np.float64]
    hsv: NDArray[np.float64]
    gramian_residual: float


def _validate(A: ArrayLike, B: ArrayLike, C: ArrayLike) \
        -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    A = square("A", A)
    n = A.shape[0]
    B = rows_match("B", B, n, "A")
    C = cols_match("C", C, n, "A")
    lam = np.linalg.eigvals(A)
    if lam.size and float(np.max(lam.real)) >= 0:
        k = int(np.argmax(lam.real))
        raise NotHurwitzError(f"A is not Hurwitz (eigenvalue {complex(lam[k]):.6g}): the "
                              f"Gramians (6.14) are not positive definite")
    return A, B, C


def _psd_factor(W: NDArray[np.float64]) -> NDArray[np.float64]:
    """L with L L' = W for a symmetric PSD W (eigen-decomposition, negatives clipped)."""
    W = 0.5 * (W + W.T)
    ev, U = np.linalg.eigh(W)
    ev = np.clip(ev, 0.0, None)
    return U * np.sqrt(ev)


def gramians(A: ArrayLike, B: ArrayLike | None = None,
             C: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Controllability and observability Gramians ``(W_c, W_o)`` of (6.14).

    ``A`` may be a ``control.StateSpace`` with D = 0 (then omit ``B``, ``C``).
    """
    A, B, C = _validate(*unpack(A, B, C, with_d=False))
    Wc = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    return 0.5 * (Wc + Wc.T), 0.5 * (Wo + Wo.T)


def hankel_singular_values(A: ArrayLike, B: ArrayLike | None = None,
                           C: ArrayLike | None = None) -> NDArray[np.float64]:
    """Hankel singular values ``sqrt(lambda(W_c W_o))`` in decreasing order.

    ``A`` may be a ``control.StateSpace`` with D = 0 (then omit ``B``, ``C``).
    """
    Wc, Wo = gramians(A, B, C)
    Lc, Lo = _psd_factor(Wc), _psd_factor(Wo)
    return np.asarray(np.linalg.svd(Lo.T @ Lc, compute_uv=False), dtype=np.float64)


def balanced_realization(A: ArrayLike, B: ArrayLike | None = None,
                         C: ArrayLike | None = None) -> BalancedRealization:
    """Balanced realisation by the square-root method (6.3.1).

    ``A`` may be a ``control.StateSpace`` with D = 0 (then omit ``B``, ``C``).

    Requires a minimal system (all Hankel singular values > 0); raises
    :class:`NotHurwitzError` for an unstable A.
    """
    A, B, C = _validate(*unpack(A, B, C, with_d=False))
    Wc, Wo = gramians(A, B, C)
    Lc, Lo = _psd_factor(Wc), _psd_factor(Wo)
    U, s, Vt = np.linalg.svd(Lo.T @ Lc)
    if s.size and s[-1] <= 1e-14 * s[0]:
        from ..exceptions import ModelError

        raise ModelError(f"the system is not minimal (smallest Hankel singular value "
                         f"{s[-1]:.3g} vs largest {s[0]:.3g}): no balanced realisation")
    si = 1.0 / np.sqrt(s)
    T = (si[:, None]) * (U.T @ Lo.T)
    Ti = (Lc @ Vt.T) * si[None, :]
    Ab, Bb, Cb = T @ A @ Ti, T @ B, C @ Ti
    Wcb = sla.solve_continuous_lyapunov(Ab, -Bb @ Bb.T)
    Wob = sla.solve_continuous_lyapunov(Ab.T, -Cb.T @ Cb)
    D = np.diag(s)
    res = max(float(np.max(np.abs(Wcb - D))), float(np.max(np.abs(Wob - D)))) / float(s[0])
    return BalancedRealization(A=Ab, B=Bb, C=Cb, T=T, T_inv=Ti, hsv=s, gramian_residual=res)
