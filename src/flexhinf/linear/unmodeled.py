r"""Norm of the unmodeled dynamics (6.12): exact, first block, bound (6.15), Hankel estimate.

The unmodeled dynamics ``v' = A_v v + B_v u``, ``y_v = C_v v`` consist of 2 x 2 blocks, one per
deflection mode ``k = i..m``.  Block ``k`` has the transfer function

.. math::  G_k(s) = \frac{n_{1,k} s + n_{0,k}}{s^2 + 2 \zeta_k \omega_k s + \omega_k^2},
           \qquad n_1 = C_k B_k, \quad n_0 = -C_k\,\mathrm{adj}(A_k)\,B_k .

Theorem 6.2 is derived for the modal form (6.6) with *position* output
``C_i = (phi_i(L0), 0)``, ``B_i = beta (0, phi_i'(L0))``: ``n_1 = 0`` and
``n_0 = beta phi_i'(L0) phi_i(L0)``; the bound (6.15) reads ``|n_0| / (zeta omega^2)``.  For a
lightly damped block the exact peak is ``|n_0| / (2 zeta omega^2 sqrt(1 - zeta^2))``, so (6.15)
is about twice the block norm.  But (6.12) defines ``C_v`` as the first row of ``A_xv``, which
in (6.10) (and in our modal model (6.7)) picks the mode *velocity*: then ``n_0 = 0`` and the
block norm is exactly ``|n_1| / (2 zeta omega)`` -- larger than the printed (6.15) by
``omega / 2``.  We therefore evaluate (6.15) in its general form for an arbitrary block,

.. math::  \bar\gamma_k = \frac{|n_{0,k}|}{\zeta_k \omega_k^2} + \frac{|n_{1,k}|}{\zeta_k \omega_k},

which is the thesis's formula when ``n_1 = 0`` and bounds the block norm for
``zeta_k <= 0.866`` (triangle inequality with the two exact single-term peaks).  The thesis's
bound uses only the first unmodeled block ``k = i``; ``bound_all_blocks`` (the sum over
``k = i..m``) is a guaranteed bound of the whole ``||Delta||_inf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ModelError, NotHurwitzError
from .balance import hankel_singular_values
from .checks import cols_match, rows_match, square
from .norms import hinf_norm
from .statespace import unpack

__all__ = ["ModeBlock", "UnmodeledNorms", "mode_blocks", "unmodeled_norms"]


@dataclass(frozen=True)
class ModeBlock:
    """One 2 x 2 block of A_v with its transfer function coefficients and norms."""

    index: int
    omega: float
    zeta: float
    n1: float
    n0: float
    norm: float
    peak_frequency: float
    bound: float


@dataclass(frozen=True)
class UnmodeledNorms:
    """The three ways of 6.3.2 to size ``||Delta||_inf`` plus the Hankel estimates.

    Attributes
    ----------
    exact, peak_frequency : float
        ``||(A_v, B_v, C_v)||_inf`` (all blocks) and its frequency [rad/s].
    first_block : float
        Norm of the first block alone (the "block #i" method of 6.3.2).
    bound_6_15 : float
        The bound (6.15) of the first block (general form, module docstring).
    bound_all_blocks : float
        Sum of the block bounds: a guaranteed upper bound of ``exact``.
    hsv1 : float
        Largest Hankel singular value sigma_1.
    two_sigma1, two_sigma1_squared : float
        ``2 sigma_1`` (Gawronski's estimate of the norm) and ``2 sigma_1^2`` (the proof of
        Theorem 6.2 as worded).
    blocks : tuple[ModeBlock, ...]
        Per-block data.
    """

    exact: float
    peak_frequency: float
    first_block: float
    bound_6_15: float
    bound_all_blocks: float
    hsv1: float
    two_sigma1: float
    two_sigma1_squared: float
    blocks: tuple[ModeBlock, ...]


def mode_blocks(A_v: ArrayLike, B_v: ArrayLike | None = None, C_v: ArrayLike | None = None, *,
                block_tol: float = 1e-6,
                first_index: int = 1) -> tuple[ModeBlock, ...]:
    """Split a block-diagonal ``A_v`` into its 2 x 2 mode blocks.

    ``block_tol``: largest accepted off-block entry relative to ``max |A_v|`` (printed data
    such as App. D carry rounded "-0.0000" entries).

    Raises
    ------
    ModelError
        ``A_v`` has odd order, is not block diagonal, or a block is not an under-damped
        stable mode.
    """
    A_v, B_v, C_v = unpack(A_v, B_v, C_v, names="A_v, B_v, C_v, D_v", with_d=False)
    A = square("A_v", A_v)
    n = A.shape[0]
    B = rows_match("B_v", B_v, n, "A_v", cols=1)
    C = cols_match("C_v", C_v, n, "A_v")
    if C.shape[0] != 1:
        raise ModelError(f"C_v: expected a single output row, got shape {C.shape}")
    if n % 2:
        raise ModelError(f"A_v: expected 2 x 2 mode blocks, got odd order {n}")
    mask = np.zeros((n, n), dtype=bool)
    for k in range(n // 2):
        mask[2 * k:2 * k + 2, 2 * k:2 * k + 2] = True
    amax = max(1.0, float(np.max(np.abs(A)))) if n else 1.0
    off = float(np.max(np.abs(A[~mask]))) if n > 2 else 0.0
    if off > block_tol * amax:
        raise ModelError(f"A_v is not block diagonal: off-block entry {off:.3g} exceeds "
                         f"{block_tol:.1e} * {amax:.3g}")
    out = []
    for k in range(n // 2):
        sl = slice(2 * k, 2 * k + 2)
        Ak, Bk, Ck = A[sl, sl], B[sl], C[:, sl]
        tr, det = float(np.trace(Ak)), float(np.linalg.det(Ak))
        if not (det > 0 and tr < 0 and tr * tr < 4 * det):
            raise ModelError(f"block {k + first_index} of A_v is not a stable under-damped "
                             f"mode (trace {tr:.4g}, det {det:.4g})")
        w = math.sqrt(det)
        z = -tr / (2 * w)
        adj = np.array([[Ak[1, 1], -Ak[0, 1]], [-Ak[1, 0], Ak[0, 0]]])
        n1 = float((Ck @ Bk)[0, 0])
        n0 = float(-(Ck @ adj @ Bk)[0, 0])
        r = hinf_norm(Ak, Bk, Ck)
        bound = abs(n0) / (z * w * w) + abs(n1) / (z * w)
        out.append(ModeBlock(index=k + first_index, omega=w, zeta=z, n1=n1, n0=n0, norm=r.norm,
                             peak_frequency=r.peak_frequency, bound=bound))
    return tuple(out)


def unmodeled_norms(A_v: ArrayLike, B_v: ArrayLike | None = None, C_v: ArrayLike | None = None, *,
                    block_tol: float = 1e-6,
                    first_index: int = 1) -> UnmodeledNorms:
    """All the sizes of ``||Delta||_inf`` discussed in 6.3.2 and Theorem 6.2.

    Raises
    ------
    NotHurwitzError
        ``A_v`` is not Hurwitz (the norm of the unmodeled dynamics is not finite).
    ModelError
        ``A_v`` is not block diagonal with under-damped 2 x 2 blocks.
    """
    A_v, B_v, C_v = unpack(A_v, B_v, C_v, names="A_v, B_v, C_v, D_v", with_d=False)
    A = square("A_v", A_v)
    lam = np.linalg.eigvals(A)
    if lam.size and float(np.max(lam.real)) >= 0:
        raise NotHurwitzError(f"A_v is not Hurwitz (max Re eig {float(np.max(lam.real)):.4g}):"
                              f" the unmodeled dynamics (6.12) have no finite H-infinity norm")
    blocks = mode_blocks(A, B_v, C_v, block_tol=block_tol, first_index=first_index)
    r = hinf_norm(A, B_v, C_v)
    hsv = hankel_singular_values(A, B_v, C_v)
    s1 = float(hsv[0])
    return UnmodeledNorms(
        exact=r.norm, peak_frequency=r.peak_frequency, first_block=blocks[0].norm,
        bound_6_15=blocks[0].bound, bound_all_blocks=float(sum(b.bound for b in blocks)),
        hsv1=s1, two_sigma1=2 * s1, two_sigma1_squared=2 * s1 * s1, blocks=blocks)
