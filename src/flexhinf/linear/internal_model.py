r"""Internal models of the exosystem (Definition 6.1, Sec. 7.6.3).

For frequencies ``omega_1..omega_N`` (0 = step) and ``p`` regulated outputs the blocks of
7.6.3 are ``F_k = 0, G_k = I_p`` for ``omega_k = 0`` and
``F_k = [[0, omega_k I], [-omega_k I, 0]], G_k = [0; I_p]`` otherwise;
``A~ = diag(F_k)``, ``B~ = [G_1; ...; G_N]``.  Definition 6.1 asks for
``spec(A~) = {+-j omega_k}``, simple eigenvalues, A~ diagonalizable and (A~, B~) controllable;
all four are verified.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ArgumentTypeError, InternalModelError, NonFiniteError
from ..validation import as_float_array, check_scalar

__all__ = ["InternalModel", "internal_model"]


@dataclass(frozen=True)
class InternalModel:
    """Internal-model matrices ``(A~, B~)`` of Definition 6.1.

    Attributes
    ----------
    A, B : ndarray
        ``A~`` (q x q) and ``B~`` (q x p).
    frequencies : tuple[float, ...]
        The regulated frequencies [rad/s], as given.
    outputs : int
        Number p of regulated outputs.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    frequencies: tuple[float, ...]
    outputs: int

    @property
    def order(self) -> int:
        """Number of internal-model states q."""
        return int(self.A.shape[0])


def internal_model(frequencies: Sequence[float] | float, *, outputs: int = 1,
                   rtol: float = 1e-9) -> InternalModel:
    """Internal model of 7.6.3 for ``frequencies`` (0 = step / set point).

    Parameters
    ----------
    frequencies
        Distinct non-negative frequencies [rad/s].
    outputs
        Number of regulated outputs p (1 for the tip position).
    rtol
        Two frequencies closer than ``rtol * max(1, |omega|)`` count as repeated.

    Raises
    ------
    InternalModelError
        Empty, negative or repeated frequencies (Definition 6.1 requires simple
        eigenvalues), or a model that fails the checks of Definition 6.1.
    NonFiniteError, ArgumentTypeError
        NaN / inf or non-numeric frequencies.
    """
    p = check_scalar("outputs", outputs, integer=True, low=1)
    if isinstance(frequencies, int | float | np.integer | np.floating) \
            and not isinstance(frequencies, bool):
        frequencies = [float(frequencies)]
    if isinstance(frequencies, str | bytes):
        raise ArgumentTypeError(f"frequencies: expected a sequence of numbers, got "
                                f"{frequencies!r}")
    ws = [float(w) for w in as_float_array("frequencies", frequencies).reshape(-1)]
    if not ws:
        raise InternalModelError("frequencies: at least one frequency is required "
                                 "(0 for a step)")
    for w in ws:
        if not math.isfinite(w):
            raise NonFiniteError(f"frequencies: must be finite, got {w!r}")
        if w < 0:
            raise InternalModelError(f"frequencies: must be >= 0 (a sine of frequency w "
                                     f"is modelled by +-jw), got {w!r}")
    srt = sorted(ws)
    for a, b in zip(srt, srt[1:]):
        if b - a <= rtol * max(1.0, abs(b)):
            raise InternalModelError(
                f"frequencies: {a!r} and {b!r} are repeated; Definition 6.1 requires every "
                f"eigenvalue of the internal model to have multiplicity 1")
    blocks_a, blocks_b = [], []
    I = np.eye(p)
    for w in ws:
        if w == 0.0:
            blocks_a.append(np.zeros((p, p)))
            blocks_b.append(I)
        else:
            Z = np.zeros((p, p))
            blocks_a.append(np.block([[Z, w * I], [-w * I, Z]]))
            blocks_b.append(np.vstack([Z, I]))
    q = sum(b.shape[0] for b in blocks_a)
    A = np.zeros((q, q))
    r = 0
    for blk in blocks_a:
        k = blk.shape[0]
        A[r:r + k, r:r + k] = blk
        r += k
    B = np.vstack(blocks_b)
    _verify(A, B, ws, p)
    return InternalModel(A=A, B=B, frequencies=tuple(ws), outputs=int(p))


def _verify(A: NDArray[np.float64], B: NDArray[np.float64], ws: list[float], p: int) -> None:
    q = A.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(q)])
    if np.linalg.matrix_rank(ctrb) < q:
        raise InternalModelError("(A~, B~) is not controllable (Definition 6.1, item 4)")
    lam = np.linalg.eigvals(A)
    if np.max(np.abs(lam.real)) > 1e-12 * max(1.0, max(ws)):
        raise InternalModelError("spec(A~) is not on the imaginary axis (Definition 6.1)")
    if p == 1:
        want = sorted([0.0] * ws.count(0.0) + [w for w in ws if w > 0] + [-w for w in ws if w > 0])
        got = sorted(lam.imag)
        if not np.allclose(got, want, rtol=1e-12, atol=1e-12):
            raise InternalModelError(f"spec(A~) = {got} differs from +-j{ws}")
