r"""H-infinity norm with peak frequency (Boyd-Balakrishnan / Bruinsma-Steinbuch), frequency sweeps.

The norm of ``G(s) = C (sI - A)^{-1} B + D`` is computed by the two-step algorithm of
Bruinsma & Steinbuch (Systems & Control Letters 14, 1990), a quadratically convergent
refinement of Boyd & Balakrishnan (1990): starting from a lower bound ``gamma_lb`` (the gain
at 0, infinity and at every pole's natural frequency), the Hamiltonian

.. math::  H(\gamma) = \begin{bmatrix} A + B R^{-1} D^T C & B R^{-1} B^T \\
           -C^T (I + D R^{-1} D^T) C & -(A + B R^{-1} D^T C)^T \end{bmatrix},
           \quad R = \gamma^2 I - D^T D

is formed at ``gamma = (1 + 2 tol) gamma_lb``; its imaginary-axis eigenvalues ``j omega_k``
are the frequencies where some singular value of ``G(j omega)`` equals gamma; the gains at
the midpoints of consecutive ``omega_k`` raise ``gamma_lb``, until ``H`` has no
imaginary-axis eigenvalue, which *certifies* ``||G||_inf < (1 + 2 tol) gamma_lb``.  The peak
frequency is finally polished by a bounded scalar maximisation of ``sigma_max(G(j omega))``
(this only raises the lower bound).  This is the same theory the thesis sketches in 6.3
(the matrix R(nu) "has eigenvalues on the imaginary axis").

Frequency responses are evaluated in the eigenvector basis of A when it is well
conditioned (modal / lightly damped systems: O(n) per frequency), otherwise by solves.
No equilibration is applied to the system (the known failure of some implementations on
stiff, lightly damped modal systems comes from scaling choices); the eigenvector basis makes
the evaluation scale-free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from ..exceptions import NonFiniteError, NotHurwitzError, ShapeError
from ..validation import check_matrix, check_scalar
from .checks import cols_match, rows_match, square
from .statespace import unpack

__all__ = ["FrequencyResponse", "NormResult", "frequency_response", "hinf_norm", "sweep_norm"]


#: status of a :class:`NormResult` (a norm that cannot be computed raises instead)
NormStatus = Literal["ok"]
#: the algorithm behind a :class:`NormResult`
NormMethod = Literal["static", "zero", "Bruinsma-Steinbuch Hamiltonian iteration + peak polish"]

@dataclass(frozen=True)
class NormResult:
    """H-infinity norm of a stable system.

    Attributes
    ----------
    norm : float
        ``max_omega sigma_max(G(j omega))`` (attained at ``peak_frequency``; a lower bound
        that is exact to ``rtol``).
    peak_frequency : float
        Frequency [rad/s] of the peak (``inf`` if the peak is the feedthrough D).
    upper : float
        Certified upper bound ``(1 + 2 rtol) * lower bound``: ``H(upper)`` has no
        imaginary-axis eigenvalue.
    iterations : int
        Number of Hamiltonian eigenvalue problems solved.
    rtol : float
        Requested relative accuracy.
    method : str
        Description of the algorithm.
    status, message : str
        ``"ok"`` and a summary.
    """

    norm: float
    peak_frequency: float
    upper: float
    iterations: int
    rtol: float
    method: NormMethod
    status: NormStatus
    message: str


class FrequencyResponse:
    """Fast evaluator of ``G(j omega)`` for many frequencies (eigenbasis or solves)."""

    def __init__(self, A: NDArray[np.float64], B: NDArray[np.float64], C: NDArray[np.float64],
                 D: NDArray[np.float64]):
        self.A, self.B, self.C, self.D = A, B, C, D
        n = A.shape[0]
        self.n = n
        self._modal = False
        if n:
            lam, V = np.linalg.eig(A)
            cond = np.linalg.cond(V)
            if np.isfinite(cond) and cond < 1e8:
                self._modal = True
                self.lam = lam
                self.CV = C @ V
                self.VinvB = np.linalg.solve(V, B)
            else:
                self.lam = lam

    def __call__(self, omega: float) -> NDArray[np.complex128]:
        """Complex matrix ``G(j omega)``."""
        if self.n == 0:
            return self.D.astype(complex)
        s = 1j * omega
        if self._modal:
            return (self.CV / (s - self.lam)) @ self.VinvB + self.D
        X = np.linalg.solve(s * np.eye(self.n) - self.A, self.B)
        return np.asarray(self.C @ X + self.D, dtype=np.complex128)  # complex already

    def sigma_max(self, omega: float) -> float:
        """Largest singular value of ``G(j omega)``."""
        g = self(omega)
        if g.shape == (1, 1):
            return float(abs(g[0, 0]))
        return float(np.linalg.norm(g, 2))

    def sigma_max_many(self, omegas: NDArray[np.float64]) -> NDArray[np.float64]:
        """``sigma_max`` at every frequency of ``omegas`` (vectorised when possible)."""
        omegas = np.asarray(omegas, dtype=float)
        if self._modal and self.D.shape == (1, 1):
            # SISO: G(jw) = sum_k cv_k vb_k / (jw - lam_k) + d
            r = (self.CV[0] * self.VinvB[:, 0])
            out = np.empty(omegas.size)
            chunk = 2048
            for a in range(0, omegas.size, chunk):
                w = omegas[a:a + chunk]
                g = (r[None, :] / (1j * w[:, None] - self.lam[None, :])).sum(axis=1)
                out[a:a + chunk] = np.abs(g + self.D[0, 0])
            return out
        return np.array([self.sigma_max(w) for w in omegas])


def _validate(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike | None) \
        -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                 NDArray[np.float64]]:
    A = square("A", A)
    n = A.shape[0]
    B = rows_match("B", B, n, "A")
    C = cols_match("C", C, n, "A")
    if D is None:
        D = np.zeros((C.shape[0], B.shape[1]))
    else:
        D = check_matrix("D", D, ndim=2)
        if D.shape != (C.shape[0], B.shape[1]):
            raise ShapeError(f"D: expected shape {(C.shape[0], B.shape[1])} to match "
                             f"C {C.shape} and B {B.shape}, got {D.shape}")
    return A, B, C, D


def frequency_response(A: ArrayLike, B: ArrayLike | None = None, C: ArrayLike | None = None,
                       D: ArrayLike | None = None) -> FrequencyResponse:
    """A :class:`FrequencyResponse` evaluator of ``C (j omega I - A)^{-1} B + D``.

    ``A`` may be a ``control.StateSpace`` (then omit ``B``, ``C``, ``D``).
    """
    A, B, C, D = unpack(A, B, C, D)
    return FrequencyResponse(*_validate(A, B, C, D))


def _hamiltonian(A, B, C, D, gamma: float) -> NDArray[np.float64]:
    if not np.any(D):
        return np.block([[A, (B @ B.T) / gamma ** 2], [-(C.T @ C), -A.T]])
    R = gamma ** 2 * np.eye(D.shape[1]) - D.T @ D
    Ri = np.linalg.inv(R)
    Ah = A + B @ Ri @ D.T @ C
    return np.block([[Ah, B @ Ri @ B.T],
                     [-C.T @ (np.eye(D.shape[0]) + D @ Ri @ D.T) @ C, -Ah.T]])


def _imag_axis_freqs(H: NDArray[np.float64], tol: float) -> NDArray[np.float64]:
    ev = sla.eigvals(H, overwrite_a=True, check_finite=False)
    scale = np.maximum(1.0, np.abs(ev))
    on = np.abs(ev.real) <= tol * scale
    w = np.sort(ev.imag[on & (ev.imag >= 0)])
    return w


def _maximise(fr: FrequencyResponse, lo: float, hi: float, x0: float) -> tuple[float, float]:
    lo = max(0.0, lo)
    if not hi > lo:
        return fr.sigma_max(x0), x0
    opt = minimize_scalar(lambda x: -fr.sigma_max(x), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-13 * max(1.0, x0)})
    g0 = fr.sigma_max(x0)
    if -opt.fun > g0:
        return float(-opt.fun), float(opt.x)
    return g0, x0


def _polish(fr: FrequencyResponse, cand: NDArray[np.float64], k: int) -> tuple[float, float]:
    """Local maximum of the gain between the neighbours of candidate ``cand[k]``."""
    w0 = float(cand[k])
    lo = float(cand[k - 1]) if k > 0 else 0.0
    hi = float(cand[k + 1]) if k + 1 < cand.size else 2.0 * max(w0, 1.0)
    lo = 0.5 * (lo + w0) if lo > 0 else 0.5 * w0
    hi = 0.5 * (hi + w0)
    return _maximise(fr, lo, hi, w0)


def _polish_at(fr: FrequencyResponse, w0: float, crossings: NDArray[np.float64]) -> tuple[float,
                                                                                          float]:
    """Local maximum between the two crossing frequencies that bracket ``w0``."""
    below = crossings[crossings < w0]
    above = crossings[crossings > w0]
    lo = float(below[-1]) if below.size else 0.0
    hi = float(above[0]) if above.size else 2.0 * max(w0, 1.0)
    return _maximise(fr, lo, hi, w0)


def hinf_norm(A: ArrayLike, B: ArrayLike | None = None, C: ArrayLike | None = None,
              D: ArrayLike | None = None, *,
              rtol: float = 1e-9, require_stable: bool = True,
              imag_tol: float = 1e-8, max_iter: int = 60) -> NormResult:
    """H-infinity norm and peak frequency of ``(A, B, C, D)``.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices (D defaults to 0); ``A`` may be a ``control.StateSpace``
        (then omit ``B``, ``C``, ``D``).
    rtol : float
        Relative accuracy: the result satisfies ``norm <= ||G||_inf <= (1 + 2 rtol) norm``.
    require_stable : bool
        Raise :class:`NotHurwitzError` unless A is Hurwitz (the H-infinity norm needs a
        stable system; with ``False`` the L-infinity norm is returned for systems without
        imaginary-axis poles).
    imag_tol : float
        An eigenvalue ``lambda`` of ``H(gamma)`` counts as imaginary if
        ``|Re lambda| <= imag_tol * max(1, |lambda|)``.

    Returns
    -------
    NormResult

    Notes
    -----
    Systems with entries of extreme magnitude (largest entry of a matrix above 1e30 or
    below 1e-30) are rescaled exactly by powers of 2 before the computation (time, input
    and output scaling; see :func:`_needs_scaling`), so that e.g. a system scaled by 1e200
    gives its correct norm instead of an overflow inside LAPACK.

    Raises
    ------
    ArgumentTypeError
        Complex matrices with non-zero imaginary parts (see
        :func:`flexhinf.validation.as_float_array`).
    ShapeError, NonFiniteError
        Inconsistent or non-finite matrices, or a norm beyond the floating-point range.
    NotHurwitzError
        A has an eigenvalue with ``Re >= 0`` (``require_stable``) or on the imaginary
        axis (the norm is infinite).
    """
    A, B, C, D = _validate(*unpack(A, B, C, D))
    rtol = check_scalar("rtol", rtol, positive=True, high=0.1)
    if not _needs_scaling(A, B, C, D):
        return _hinf_norm(A, B, C, D, rtol=rtol, require_stable=require_stable,
                          imag_tol=imag_tol, max_iter=max_iter)
    # extreme magnitudes: exact power-of-2 scaling G'(s) = G(2^eA s) / 2^eG (see
    # _needs_scaling); LAPACK would otherwise overflow inside the balancing of eig
    eA, eB, eC = _exponent(A), _exponent(B), _exponent(C)
    eG = eB - eA + eC
    r = _hinf_norm(np.ldexp(A, -eA), np.ldexp(B, -eB), np.ldexp(C, -eC), np.ldexp(D, -eG),
                   rtol=rtol, require_stable=require_stable, imag_tol=imag_tol,
                   max_iter=max_iter)
    with np.errstate(over="ignore"):
        norm, upper = float(np.ldexp(r.norm, eG)), float(np.ldexp(r.upper, eG))
    peak = float(np.ldexp(r.peak_frequency, eA)) if math.isfinite(r.peak_frequency) else \
        r.peak_frequency
    if not (math.isfinite(norm) and math.isfinite(upper)):
        raise NonFiniteError(f"hinf_norm: the norm {r.norm:.6g} * 2^{eG} exceeds the "
                             f"floating-point range (about 1.8e308); rescale the system")
    note = (f"; computed on the system scaled exactly by powers of 2 (time 2^{eA}, B 2^{-eB},"
            f" C 2^{-eC})")
    msg = (f"||G||_inf = {norm:.10g} at {peak:.6g} rad/s ({r.iterations} Hamiltonian "
           f"eigenproblems; certified <= {upper:.10g})" if r.method.startswith("Bruinsma")
           else r.message)
    return NormResult(norm=norm, peak_frequency=peak, upper=upper, iterations=r.iterations,
                      rtol=rtol, method=r.method, status=r.status, message=msg + note)


#: entries outside [1 / _SCALE_LIMIT, _SCALE_LIMIT] in magnitude trigger exact rescaling
_SCALE_LIMIT = 1e30


def _exponent(M: NDArray[np.float64]) -> int:
    """Binary exponent e of ``max |M|`` (``max |M| / 2^e`` in [0.5, 1)); 0 for a zero matrix."""
    mx = float(np.max(np.abs(M))) if M.size else 0.0
    return int(np.frexp(mx)[1]) if mx > 0 else 0


def _needs_scaling(*mats: NDArray[np.float64]) -> bool:
    """True if some non-zero matrix has its largest entry outside [1e-30, 1e30].

    Then :func:`hinf_norm` works on ``A' = A / 2^eA``, ``B' = B / 2^eB``, ``C' = C / 2^eC``,
    ``D' = D / 2^(eB - eA + eC)``, for which ``G'(s) = G(2^eA s) / 2^(eB - eA + eC)``: the
    norm scales by ``2^(eB - eA + eC)`` and the peak frequency by ``2^eA``, exactly (powers
    of 2 introduce no rounding).  Moderate systems are left untouched so that results do
    not change.
    """
    for M in mats:
        mx = float(np.max(np.abs(M))) if M.size else 0.0
        if mx > 0 and not (1.0 / _SCALE_LIMIT <= mx <= _SCALE_LIMIT):
            return True
    return False


def _hinf_norm(A: NDArray[np.float64], B: NDArray[np.float64], C: NDArray[np.float64],
               D: NDArray[np.float64], *, rtol: float,
               require_stable: bool, imag_tol: float, max_iter: int) -> NormResult:
    n = A.shape[0]
    fr = FrequencyResponse(A, B, C, D)
    dnorm = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if n == 0 or B.shape[1] == 0 or C.shape[0] == 0:
        return NormResult(norm=dnorm, peak_frequency=math.inf, upper=dnorm, iterations=0,
                          rtol=rtol, method="static", status="ok", message="static system")
    lam = fr.lam
    amax = max(1.0, float(np.max(np.abs(lam))))
    worst = lam[np.argmax(lam.real)]
    if np.any(np.abs(lam.real) <= 1e-12 * amax):
        raise NotHurwitzError(
            f"A has an eigenvalue on the imaginary axis ({complex(worst):.6g}): the "
            f"H-infinity norm is infinite")
    if require_stable and float(np.max(lam.real)) >= 0:
        raise NotHurwitzError(
            f"A is not Hurwitz: eigenvalue {complex(worst):.6g} has Re >= 0; the "
            f"H-infinity norm requires a stable system (pass require_stable=False for the "
            f"L-infinity norm)")
    # ------------------------------------------------------------ initial lower bound
    cand = np.unique(np.concatenate([[0.0], np.abs(lam)]))
    gains = fr.sigma_max_many(cand)
    k = int(np.argmax(gains))
    glb, wpk = float(gains[k]), float(cand[k])
    if dnorm > glb:
        glb, wpk = dnorm, math.inf
    if glb == 0.0:
        return NormResult(norm=0.0, peak_frequency=0.0, upper=0.0, iterations=0, rtol=rtol,
                          method="zero", status="ok", message="G = 0")
    # polish the best few candidates first: with an accurate lower bound a single
    # Hamiltonian eigenproblem usually certifies the result
    if math.isfinite(wpk):
        order = np.argsort(gains)[::-1][:3]
        for kk in order:
            g2, w2 = _polish(fr, cand, int(kk))
            if g2 > glb:
                glb, wpk = g2, w2
    its = 0
    while its < max_iter:
        its += 1
        gam = (1.0 + 2.0 * rtol) * glb
        w = _imag_axis_freqs(_hamiltonian(A, B, C, D, gam), imag_tol)
        if w.size == 0:
            break
        mids = w if w.size == 1 else 0.5 * (w[:-1] + w[1:])
        g = fr.sigma_max_many(mids)
        j = int(np.argmax(g))
        if g[j] <= glb * (1.0 + 0.5 * rtol):
            break  # no progress: eigenvalues flagged imaginary only by round-off
        glb, wpk = float(g[j]), float(mids[j])
        g2, w2 = _polish_at(fr, wpk, w)
        if g2 > glb:
            glb, wpk = g2, w2
    upper = (1.0 + 2.0 * rtol) * glb
    return NormResult(norm=glb, peak_frequency=wpk, upper=upper, iterations=its, rtol=rtol,
                      method="Bruinsma-Steinbuch Hamiltonian iteration + peak polish", status="ok",
                      message=f"||G||_inf = {glb:.10g} at {wpk:.6g} rad/s ({its} Hamiltonian "
                      f"eigenproblems; certified <= {upper:.10g})")


def sweep_norm(A: ArrayLike, B: ArrayLike | None = None, C: ArrayLike | None = None,
               D: ArrayLike | None = None, *,
               omegas: NDArray[np.float64] | None = None, points: int = 20001) -> tuple[float,
                                                                                        float]:
    """Peak of ``sigma_max(G(j omega))`` over a dense logarithmic grid (a cross-check).

    The default grid spans two decades below the slowest and above the fastest pole
    frequency, plus every pole frequency.  Returns ``(peak, frequency)``; this is a
    lower bound of the norm.  ``A`` may be a ``control.StateSpace``.
    """
    fr = frequency_response(A, B, C, D)
    if omegas is None:
        mags = np.abs(fr.lam[np.abs(fr.lam) > 0]) if fr.n else np.array([1.0])
        lo = max(1e-6, float(mags.min()) / 100) if mags.size else 1e-3
        hi = float(mags.max()) * 100 if mags.size else 1e3
        omegas = np.unique(np.concatenate([[0.0], np.geomspace(lo, hi, points), mags]))
    g = fr.sigma_max_many(np.asarray(omegas, dtype=float))
    k = int(np.argmax(g))
    return float(g[k]), float(np.asarray(omegas)[k])
