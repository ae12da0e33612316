r"""H-infinity state-feedback Riccati equation (3.7) / (6.22) / (6.30) and gamma-iteration.

The equation solved is exactly (3.7) of the thesis (with equality, the stabilising solution):

.. math::  F^T P + P F + P \left(\tfrac{1}{\gamma^2} K K^T - G G^T\right) P + J^T J = 0

for the linearised system ``x' = F x + K w + G u``, ``z = [J x; u]``.  ``P`` is the matrix
of the quadratic storage function ``V^[2](x) = x' P x`` (Sec. 3.5).

Convention (a thesis inconsistency, resolved here)
--------------------------------------------------
With ``V = x' P x`` the co-state is ``p = V_x' = 2 P x`` and the saddle point of the
Hamiltonian (3.10)-(3.12) is ``u* = -1/2 G' p = -G' P x`` and ``w* = K' p / (2 gamma^2) =
K' P x / gamma^2``.  The thesis prints (3.8)-(3.9) as ``-1/2 G' P x`` and
``K' P x / (2 gamma^2)``, i.e. with ``p = P x``; that is only consistent with (3.7) if the
``P`` of (3.8)-(3.10) is ``2 P``.  (Check: ``F_* = F + KK'P/(2gamma^2) - GG'P/2`` of (3.10)
is the Hamiltonian closed loop ``F + (KK'/gamma^2 - GG') P`` only with that factor.)  We
return the ``P`` of (3.7) and the *correct* gains as matrices:
``u_gain = -G' P`` (``u1 = u_gain @ x``) and ``w_gain = K' P / gamma^2``
(``w1 = w_gain @ x``); ``costate_matrix = 2 P`` is the matrix for which the printed
formulas (3.8)-(3.9) and ``F_*`` of (3.10) hold literally.  Tests check both by residual
and by the closed-loop H-infinity norm ``||T_zw|| < gamma`` under ``u = u_gain x``.

Numerical method and verification
---------------------------------
The stabilising solution is ``P = X2 X1^{-1}`` from the stable invariant subspace
``[X1; X2]`` of the Hamiltonian ``[[F, KK'/gamma^2 - GG'], [-J'J, -F']]`` (diagonal balancing,
ordered real Schur form).  Because Riccati solvers (SciPy's ``solve_continuous_are`` among
them) can return a matrix even when gamma is below the optimum, every solution is verified:
finite and symmetric, relative residual small,
``F_* = F + (KK'/gamma^2 - GG')P`` Hurwitz, ``P >= 0``, and the Hamiltonian has no
eigenvalues on the imaginary axis.  A failed check raises :class:`InfeasibleGammaError`
with the optimum gamma (computed by :func:`optimal_gamma`) in the message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, InfeasibleGammaError, ShapeError
from ..validation import check_matrix, check_scalar
from .checks import check_no_imaginary_unobservable, check_stabilizable, rows_match, square
from .dense import stable_subspace

__all__ = ["GammaResult", "RiccatiResult", "optimal_gamma", "solve_hinf_riccati"]


#: status of a :class:`RiccatiResult` (an infeasible level raises instead)
RiccatiStatus = Literal["ok"]
#: status of a :class:`GammaResult`: ``"zero"`` when any gamma > 0 is feasible
GammaStatus = Literal["ok", "zero"]

@dataclass(frozen=True)
class RiccatiResult:
    """Stabilising solution of (3.7) and its diagnostics.

    Attributes
    ----------
    P : ndarray (n, n)
        Symmetric PSD solution of (3.7) (``V^[2] = x' P x``).
    gamma : float
        Attenuation level (``inf`` for the LQR / HJB case without disturbance).
    u_gain, w_gain : ndarray
        ``u1 = u_gain @ x = -G' P x`` and ``w1 = w_gain @ x = K' P x / gamma^2``: the saddle
        point of (3.10)-(3.12) (see the module note on the factor 2 of (3.8)-(3.9)).
    costate_matrix : ndarray
        ``2 P``: ``p = V_x' = costate_matrix @ x``; with it (3.8)-(3.10) hold as printed.
    closed_loop_eigs : ndarray
        Eigenvalues of ``F - G G' P`` (the loop closed with u1, no disturbance).
    worst_case_eigs : ndarray
        Eigenvalues of ``F_* = F + (K K'/gamma^2 - G G') P`` (u1 and worst-case w1).
    residual : float
        ``||F'P + PF + P R P + J'J||_F`` divided by ``||J'J||_F + 2||F||_F||P||_F +
        ||R||_F ||P||_F^2`` (relative), ``R = KK'/gamma^2 - GG'``.
    hamiltonian_margin : float
        ``min |Re lambda|`` over the eigenvalues of the Hamiltonian
        ``[[F, R], [-J'J, -F']]`` (its distance from the imaginary axis, 1/s).
    min_eig_P : float
        Smallest eigenvalue of P.
    status : str
        ``"ok"``.
    message : str
        Human-readable summary.
    conventions : str
        The equation and sign / factor conventions.
    """

    P: NDArray[np.float64]
    gamma: float
    u_gain: NDArray[np.float64]
    w_gain: NDArray[np.float64]
    costate_matrix: NDArray[np.float64]
    closed_loop_eigs: NDArray[np.complex128]
    worst_case_eigs: NDArray[np.complex128]
    residual: float
    hamiltonian_margin: float
    min_eig_P: float
    status: RiccatiStatus
    message: str
    conventions: str = field(default=(
        "F'P + PF + P(KK'/gamma^2 - GG')P + J'J = 0 (3.7); V = x'Px; u1 = -G'Px; "
        "w1 = K'Px/gamma^2; costate p = 2Px"))


@dataclass(frozen=True)
class GammaResult:
    """Optimal attenuation level of (3.7) found by bisection.

    Attributes
    ----------
    gamma_opt : float
        Smallest feasible gamma found (the upper end of the final bracket: (3.7) has a
        verified stabilising PSD solution there).
    gamma_lower : float
        Largest gamma found infeasible (0.0 if every tested gamma was feasible).
    rtol : float
        Requested relative bracket width: ``gamma_opt / gamma_lower - 1 <= rtol``.
    iterations : int
        Number of Riccati solves.
    riccati : RiccatiResult
        Solution at ``gamma_opt``.
    status : str
        ``"ok"`` or ``"zero"`` (gamma_opt below ``1e-12`` times the starting bound: the
        disturbance can be attenuated arbitrarily well).
    message : str
        Summary.
    """

    gamma_opt: float
    gamma_lower: float
    rtol: float
    iterations: int
    riccati: RiccatiResult
    status: GammaStatus
    message: str


# --------------------------------------------------------------------------- helpers
def _validate(F, G, K, J) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                                   NDArray[np.float64]]:
    F = square("F", F)
    n = F.shape[0]
    G = rows_match("G", G, n, "F")
    K = rows_match("K", K, n, "F")
    J = check_matrix("J", J, ndim=2)
    if J.shape[1] != n:
        raise ShapeError(f"J: expected shape (any, {n}) to match F ({n} x {n}), got {J.shape}")
    for name, M in (("F", F), ("G", G), ("K", K), ("J", J)):
        big = float(np.max(np.abs(M))) if M.size else 0.0
        if big > MAX_ENTRY:
            raise ArgumentError(f"{name}: entries up to {big:.3g}; the Hamiltonian of (3.7) "
                                f"forms products such as J'J and G G' that overflow: entries "
                                f"must be at most {MAX_ENTRY:g} in magnitude (rescale the "
                                f"system)")
    return F, G, K, J


#: largest matrix entry accepted by the Riccati solvers (squares must stay finite)
MAX_ENTRY = 1e150


def _gamma_value(gamma: object) -> float:
    g = check_scalar("gamma", gamma, allow_inf=True)
    if not g > 0:
        raise ArgumentError(f"gamma: the attenuation level must be > 0 (or inf), got {gamma!r}")
    if math.isfinite(g) and g > 1e150:
        raise ArgumentError(f"gamma: must be inf or at most 1e+150 (gamma^2 must be a finite "
                            f"number), got {gamma!r}; use inf for the LQR limit")
    return g


class _Attempt:
    """Outcome of one Riccati solve at a fixed gamma (private; a plain class, not a
    dataclass: creating a dataclass costs about 1 ms at import, on every ``flexhinf hji``)."""

    __slots__ = ("ok", "reason", "P", "residual", "margin", "fstar_eigs", "min_eig")

    def __init__(self, ok: bool, reason: str, P: NDArray[np.float64] | None = None,
                 residual: float = math.nan, margin: float = math.nan,
                 fstar_eigs: NDArray[np.complex128] | None = None,
                 min_eig: float = math.nan) -> None:
        self.ok, self.reason, self.P, self.residual = ok, reason, P, residual
        self.margin, self.fstar_eigs, self.min_eig = margin, fstar_eigs, min_eig


def _attempt(F, G, K, J, gamma: float, *, check_rtol: float) -> _Attempt:
    """Solve (3.7) at gamma and verify; never raises for infeasibility."""
    n = F.shape[0]
    Q = J.T @ J
    if math.isinf(gamma) or K.shape[1] == 0:
        Rq = -G @ G.T
    else:
        Rq = K @ K.T / gamma ** 2 - G @ G.T
    H = np.block([[F, Rq], [-Q, -F.T]])
    try:
        P, hev = _stable_subspace_solution(H, n)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return _Attempt(ok=False, reason=f"no stabilising solution ({exc})")
    margin = float(np.min(np.abs(hev.real))) if hev.size else math.inf
    hscale = max(1.0, float(np.max(np.abs(hev)))) if hev.size else 1.0
    if margin <= 1e-9 * hscale:
        return _Attempt(ok=False, reason=f"the Hamiltonian has eigenvalues on the imaginary "
                                         f"axis (min |Re lambda| = {margin:.3g})", margin=margin)
    if P is None:
        return _Attempt(ok=False, reason="the stable invariant subspace of the Hamiltonian is "
                                         "not a graph (X1 singular): no stabilising solution",
                        margin=margin)
    if not np.all(np.isfinite(P)):
        return _Attempt(ok=False, reason="the solver returned non-finite entries", margin=margin)
    P = 0.5 * (P + P.T)
    res = F.T @ P + P @ F + P @ Rq @ P + Q
    nP = float(np.linalg.norm(P))
    denom = (float(np.linalg.norm(Q)) + 2 * float(np.linalg.norm(F)) * nP
             + float(np.linalg.norm(Rq)) * nP ** 2)
    rel = float(np.linalg.norm(res)) / denom if denom > 0 else float(np.linalg.norm(res))
    fev = np.linalg.eigvals(F + Rq @ P)
    eigP = np.linalg.eigvalsh(P) if n else np.zeros(0)
    mineig = float(eigP[0]) if n else 0.0
    reason = ""
    if rel > check_rtol:
        reason = f"the Riccati residual {rel:.2e} exceeds {check_rtol:.1e}"
    elif fev.size and float(np.max(fev.real)) >= -1e-10 * hscale:
        reason = (f"F + (KK'/gamma^2 - GG')P is not Hurwitz (max Re eig "
                  f"{float(np.max(fev.real)):.3g})")
    elif n and mineig < -1e-8 * max(1e-300, float(eigP[-1])):
        reason = (f"the stabilising solution is not positive semidefinite "
                  f"(smallest eigenvalue {mineig:.3g})")
    return _Attempt(ok=not reason, reason=reason, P=P, residual=rel, margin=margin,
                    fstar_eigs=fev, min_eig=mineig)


def _stable_subspace_solution(H: NDArray[np.float64], n: int) \
        -> tuple[NDArray[np.float64] | None, NDArray[np.complex128]]:
    """P = X2 X1^-1 from the stable invariant subspace of the Hamiltonian H (and eig(H)).

    H is balanced by a diagonal similarity before the stable subspace is computed
    (:func:`flexhinf.linear.dense.stable_subspace`: verified NumPy eigenvectors for small
    H, else SciPy's ordered real Schur decomposition); the subspace is mapped back with the
    same scaling.
    """
    U, ev = stable_subspace(H)
    if U.shape[1] != n:
        return None, ev
    X1, X2 = U[:n], U[n:]
    if n and np.linalg.cond(X1) > 1e12:
        return None, ev
    P = np.asarray(np.linalg.solve(X1.T, X2.T).T, dtype=np.float64)  # no copy: float64
    return P, ev


def _result(F, G, K, gamma: float, a: _Attempt) -> RiccatiResult:
    P, fstar = a.P, a.fstar_eigs
    assert P is not None and fstar is not None  # set on every successful attempt
    u_gain = -G.T @ P
    w_gain = K.T @ P / gamma ** 2 if not math.isinf(gamma) else np.zeros((K.shape[1], F.shape[0]))
    cl = np.linalg.eigvals(F + G @ u_gain)
    msg = (f"stabilising PSD solution at gamma = {gamma:.6g}: residual {a.residual:.1e}, "
           f"max Re eig(F_*) = {float(np.max(fstar.real)) if fstar.size else 0:.4g}"
           f", min eig(P) = {a.min_eig:.3g}, Hamiltonian margin {a.margin:.3g}")
    return RiccatiResult(P=P, gamma=gamma, u_gain=u_gain, w_gain=w_gain, costate_matrix=2 * P,
                         closed_loop_eigs=cl, worst_case_eigs=fstar,
                         residual=a.residual, hamiltonian_margin=a.margin,
                         min_eig_P=a.min_eig, status="ok", message=msg)


def _check_structure(F, G, J) -> None:
    check_stabilizable(F, G, names=("F", "G"))
    check_no_imaginary_unobservable(F, J, names=("F", "J"))


# --------------------------------------------------------------------------- public
def solve_hinf_riccati(F: ArrayLike, G: ArrayLike, K: ArrayLike, J: ArrayLike, gamma: float, *,
                       check_rtol: float = 1e-7) -> RiccatiResult:
    """Stabilising PSD solution of the H-infinity Riccati equation (3.7) / (6.22) / (6.30).

    Parameters
    ----------
    F, G, K, J : array_like
        ``x' = F x + K w + G u``, ``z = [J x; u]`` (thesis notation of (3.7); for (6.22)
        ``F = A_x, K = A_xv, G = B_x, J = C_1``).  ``K`` may have 0 columns.
    gamma : float
        Attenuation level > 0; ``inf`` gives the LQR / HJB Riccati equation
        ``F'P + PF - PGG'P + J'J = 0``.
    check_rtol : float
        Largest accepted relative residual (see :class:`RiccatiResult`).

    Returns
    -------
    RiccatiResult

    Raises
    ------
    ShapeError, NonFiniteError, ArgumentError
        Bad matrices (message names the matrix and both shapes) or gamma <= 0 / NaN.
    NotStabilizableError
        (F, G) is not stabilizable (no gamma works).
    NotDetectableError
        (J, F) has an unobservable mode on the imaginary axis.
    InfeasibleGammaError
        No verified stabilising PSD solution at this gamma; ``gamma_opt`` is the optimum
        found by :func:`optimal_gamma` (also in the message).
    """
    F, G, K, J = _validate(F, G, K, J)
    g = _gamma_value(gamma)
    check_scalar("check_rtol", check_rtol, positive=True)
    _check_structure(F, G, J)
    a = _attempt(F, G, K, J, g, check_rtol=check_rtol)
    if not a.ok:
        try:
            opt = optimal_gamma(F, G, K, J, rtol=1e-6).gamma_opt
        except InfeasibleGammaError:
            opt = math.nan
        raise InfeasibleGammaError(
            f"gamma = {g:.6g} is not achievable: {a.reason}; the optimal attenuation level "
            f"is gamma_opt = {opt:.6g} (choose gamma > gamma_opt)", gamma=g, gamma_opt=opt)
    return _result(F, G, K, g, a)


def optimal_gamma(F: ArrayLike, G: ArrayLike, K: ArrayLike, J: ArrayLike, *, rtol: float = 1e-6,
                  check_rtol: float = 1e-7, max_iter: int = 200) -> GammaResult:
    """Smallest gamma for which (3.7) has a stabilising PSD solution (gamma-iteration).

    Method: an upper bound is the closed-loop norm ``||T_zw||_inf`` under the LQR gain
    (any stabilising state feedback achieving ``||T_zw|| < gamma`` makes (3.7) solvable
    at gamma); the bound is raised by factors 2 until (3.7) verifies and lowered by
    factors 10 to bracket the optimum, then bisected geometrically until
    ``hi / lo - 1 <= rtol``.  Feasibility at each gamma is the full verification of
    :func:`solve_hinf_riccati` (residual, Hurwitz ``F_*``, ``P >= 0``, Hamiltonian off the
    imaginary axis).  Near the optimum ``P`` grows without bound; a gamma whose solution
    fails verification counts as infeasible, so ``gamma_opt`` errs on the safe (larger)
    side, by at most the bracket width plus the verification tolerance.

    Parameters
    ----------
    F, G, K, J : array_like
        As in :func:`solve_hinf_riccati`.
    rtol : float
        Relative width of the final bracket (default 1e-6).

    Returns
    -------
    GammaResult
    """
    F, G, K, J = _validate(F, G, K, J)
    rtol = check_scalar("rtol", rtol, positive=True, high=0.5)
    check_scalar("check_rtol", check_rtol, positive=True)
    _check_structure(F, G, J)
    if K.shape[1] == 0 or not np.any(K):
        a = _attempt(F, G, K, J, math.inf, check_rtol=check_rtol)
        if not a.ok:
            raise InfeasibleGammaError(f"LQR Riccati equation failed: {a.reason}",
                                       gamma=math.inf, gamma_opt=math.nan)
        r = _result(F, G, K, math.inf, a)
        return GammaResult(gamma_opt=0.0, gamma_lower=0.0, rtol=rtol, iterations=1, riccati=r,
                           status="zero",
                           message="K = 0: the disturbance does not enter; every gamma > 0 "
                                   "is feasible")
    its = 0
    lqr = _attempt(F, G, K, J, math.inf, check_rtol=check_rtol)
    its += 1
    if not lqr.ok or lqr.P is None:  # (a successful attempt always has P)
        raise InfeasibleGammaError(f"LQR Riccati equation failed: {lqr.reason}",
                                   gamma=math.inf, gamma_opt=math.nan)
    from .norms import hinf_norm  # local import: norms does not depend on riccati

    Acl = F - G @ G.T @ lqr.P
    Cz = np.vstack([J, -G.T @ lqr.P])
    try:
        hi = 1.01 * hinf_norm(Acl, K, Cz).norm
    except Exception:  # noqa: BLE001 - any failure: fall back to a crude start
        hi = 1.0
    hi = max(hi, 1e-300)
    best = _attempt(F, G, K, J, hi, check_rtol=check_rtol)
    its += 1
    while not best.ok:
        hi *= 2.0
        best = _attempt(F, G, K, J, hi, check_rtol=check_rtol)
        its += 1
        if its > max_iter:
            raise InfeasibleGammaError(
                f"no feasible gamma found up to {hi:.3g} ({best.reason})", gamma=hi,
                gamma_opt=math.nan)
    start = hi
    lo = hi / 10.0
    while True:
        a = _attempt(F, G, K, J, lo, check_rtol=check_rtol)
        its += 1
        if not a.ok:
            break
        hi, best = lo, a
        if lo < 1e-12 * start:
            r = _result(F, G, K, hi, best)
            return GammaResult(gamma_opt=hi, gamma_lower=0.0, rtol=rtol, iterations=its, riccati=r,
                               status="zero",
                               message=f"feasible down to gamma = {hi:.3g}: gamma_opt is ~ 0")
        lo /= 10.0
    while hi / lo - 1.0 > rtol and its < max_iter:
        mid = math.sqrt(hi * lo)
        a = _attempt(F, G, K, J, mid, check_rtol=check_rtol)
        its += 1
        if a.ok:
            hi, best = mid, a
        else:
            lo = mid
    r = _result(F, G, K, hi, best)
    return GammaResult(gamma_opt=hi, gamma_lower=lo, rtol=rtol, iterations=its, riccati=r,
                       status="ok",
                       message=f"gamma_opt = {hi:.8g} (infeasible at {lo:.8g}; bracket "
                       f"{hi / lo - 1:.1e}, {its} Riccati solves)")

