r"""Robust regulator of Theorems 6.3 / 6.4: Riccati (6.22), coupling (6.20)-(6.21),
Sylvester (6.24), LMI (6.25) and the controller (6.23).

Plant (6.11)/(6.18): ``x' = A_x x + A_xv v + B_x u``, ``z = [C_x x; u]``, ``e = x - x_ref`` with
``x_ref = [y_ref, 0, ...]``.  The controller (6.23) has state ``xi`` (one copy of the
internal model (A~, B~) of Definition 6.1) and reads the state error ``e``:

.. math::  \xi' = \tilde A \xi + \tilde B C_e e, \qquad
           u = B_x^T L^T W^{-1} \xi - (B_x^T P + B_x^T L^T W^{-1} L) e,

with ``C_e = [1, 0, ..., 0]`` (the tip error), ``P`` the stabilising solution of (6.22),
``A_bar = A_x + (K K'/gamma^2 - B_x B_x') P`` (6.21), ``L`` the solution of (6.24)
``L A_bar - A~ L = B~ C_e`` and ``W > 0`` with (6.25)
``A~ W + W A~' + L (K K'/gamma^2 - B_x B_x') L' < 0``.

Disturbance matrix ``K`` of (6.22): ``"literal"`` uses ``K = A_xv`` as printed (the whole
unmodeled state v as disturbance); ``"output"`` uses ``K = e_1`` (the disturbance is the
scalar ``y_v = C_v v`` that enters the tip row, ``A_xv = e_1 C_v``), which is the channel whose
gain (6.27) Theorem 6.4 bounds by ``gamma_v``.  Because ``A_xv A_xv' = |C_v|^2 e_1 e_1'`` the
two differ only by the scale ``|C_v|`` of the disturbance (see docs/linear.md).

W is not unique (the thesis notes that for ``omega = 0`` any ``W > 0`` works) and its scale
sets the integral gain ``B_x'L'W^{-1}``.  We make it definite by asking the internal-model
loop ``A~ - L B_x B_x' L' W^{-1}`` to decay at a rate ``rate`` (Lyapunov inequality
``A~W + WA~' - 2 L B_x B_x' L' + 2 rate W <= 0``) and taking the largest such W
(``max t, W >= t I``), subject to (6.25) ``A~W + WA~' + Q_L <= -eps I`` (``eps = 1e-6
max|Q_L|``, raised to 1e-4 and 1e-2 if the solution fails verification by round-off) with
``Q_L = L(KK'/gamma^2 - B_xB_x')L'``; solved with cvxpy (Clarabel by default).  Whatever the
solver reports, W is accepted only if its eigenvalues and those of (6.25) verify.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    InternalModelError,
    ModelError,
    SolverError,
)
from ..validation import check_matrix, check_scalar
from .checks import cols_match, rows_match, square
from .detectability import invariant_zeros
from .internal_model import InternalModel, internal_model
from .riccati import RiccatiResult, solve_hinf_riccati
from .statespace import unpack

__all__ = ["CouplingCheck", "Disturbance", "RegulatorResult", "closed_loop",
           "controller_from_matrices", "design_regulator", "disturbance_matrix",
           "robust_regulator"]

Disturbance = Literal["literal", "output"]
#: status of a :class:`RegulatorResult` (a failed step raises instead)
RegulatorStatus = Literal["ok"]


@dataclass(frozen=True)
class CouplingCheck:
    """Coupling condition (6.20) at one frequency: ``gamma^2 |T_k B_x|^2 > |T_k K|^2``."""

    frequency: float
    lhs: float
    rhs: float
    holds: bool

    @property
    def ratio(self) -> float:
        """``lhs / rhs`` (> 1 when the condition holds)."""
        return self.lhs / self.rhs if self.rhs > 0 else math.inf


@dataclass(frozen=True)
class RegulatorResult:
    """Everything Theorem 6.3 produces, with verification data.

    Attributes
    ----------
    gamma : float
        Attenuation level used in (6.22).
    riccati : RiccatiResult
        Solution of (6.22) (``riccati.P``).
    P, A_bar, L, W : ndarray
        Riccati solution, (6.21), Sylvester solution (6.24), LMI solution (6.25).
    internal : InternalModel
        (A~, B~) of Definition 6.1.
    controller : control.StateSpace
        (6.23): input the state error e = x - x_ref (n_x), output u.
    coupling : tuple[CouplingCheck, ...]
        (6.20) per frequency.
    sylvester_residual : float
        ``||L A_bar - A~ L - B~ C_e|| / ||B~ C_e||``.
    lmi_max_eig : float
        Largest eigenvalue of ``A~W + WA~' + Q_L`` (must be < 0).
    W_min_eig : float
        Smallest eigenvalue of W (must be > 0).
    lmi_status : str
        Solver status reported by cvxpy (informative only; W is verified independently).
    design_poles : ndarray
        Closed-loop poles of plant (A_x, B_x) + controller (v = 0).
    full_poles : ndarray | None
        Closed-loop poles of the full plant [[A_x, A_xv], [0, A_v]] + controller (None if A_v
        was not given).
    full_stable : bool | None
        ``max Re(full_poles) < 0``.
    disturbance : str
        ``"literal"`` or ``"output"`` (the K of (6.22)).
    status, message : str
    """

    gamma: float
    riccati: RiccatiResult
    P: NDArray[np.float64]
    A_bar: NDArray[np.float64]
    L: NDArray[np.float64]
    W: NDArray[np.float64]
    internal: InternalModel
    controller: control.StateSpace
    coupling: tuple[CouplingCheck, ...]
    sylvester_residual: float
    lmi_max_eig: float
    W_min_eig: float
    lmi_status: str
    design_poles: NDArray[np.complex128]
    full_poles: NDArray[np.complex128] | None
    full_stable: bool | None
    disturbance: Disturbance
    status: RegulatorStatus
    message: str


def disturbance_matrix(A_xv: ArrayLike, kind: Disturbance) -> NDArray[np.float64]:
    """The disturbance matrix ``K`` of (6.22) for the plant (6.11).

    Parameters
    ----------
    A_xv
        Coupling of the unmodeled state ``v`` into the plant state (6.11), ``n_x x n_v``.
    kind
        ``"literal"``: ``K = A_xv`` as printed (the whole unmodeled state is the
        disturbance); ``"output"``: ``K = e_1``, the scalar ``y_v = C_v v`` entering the tip
        row (needs ``A_xv = e_1 C_v``: zero below the first row).  See the module docstring.

    Returns
    -------
    ndarray
        ``K`` (``n_x x n_v`` or ``n_x x 1``; ``n_x x 0`` when there is no unmodeled state).

    Raises
    ------
    ArgumentError
        ``kind`` not one of ``"literal"``, ``"output"``.
    ModelError
        ``kind="output"`` but ``A_xv`` has entries below its first row.
    """
    A_xv = check_matrix("A_xv", A_xv, ndim=2)
    if kind == "literal":
        return A_xv
    if kind == "output":
        if A_xv.shape[1] == 0:
            return np.zeros((A_xv.shape[0], 0))
        rest = float(np.max(np.abs(A_xv[1:]))) if A_xv.shape[0] > 1 else 0.0
        if rest > 1e-3 * max(1e-300, float(np.max(np.abs(A_xv[0])))):
            raise ModelError(f"A_xv has non-zero entries below its first row (max {rest:.3g}):"
                             f" the 'output' disturbance channel A_xv = e_1 C_v does not apply;"
                             f" use disturbance='literal'")
        E = np.zeros((A_xv.shape[0], 1))
        E[0, 0] = 1.0
        return E
    raise ArgumentError(f"disturbance: must be 'literal' or 'output', got {kind!r}")



def sylvester_step(At: NDArray[np.float64], Bt: NDArray[np.float64], A_bar: NDArray[np.float64],
                   Ce: NDArray[np.float64],
                   Rq: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                     float]:
    """Sylvester (6.24) ``-A~ L + L A_bar = B~ C_e``, checked, and ``Q_L = L R_q L^T``.

    Returns ``(L, Q_L, relative residual)``; raises :class:`SolverError` above 1e-8.
    """
    Q = Bt @ Ce
    L = sla.solve_sylvester(-At, A_bar, Q)
    syl = float(np.linalg.norm(L @ A_bar - At @ L - Q) / max(1e-300, float(np.linalg.norm(Q))))
    if not syl < 1e-8:
        raise SolverError(f"Sylvester equation (6.24) residual {syl:.2e} too large")
    QL = L @ Rq @ L.T
    return L, 0.5 * (QL + QL.T), syl


def lmi_rate(rate: float | None, A_x: NDArray[np.float64], B_x: NDArray[np.float64],
             P: NDArray[np.float64]) -> float:
    """The LMI's decay rate: ``rate``, or half the slowest rate of ``A_x - B_x B_x^T P``."""
    if rate is None:
        sf = np.linalg.eigvals(A_x - B_x @ B_x.T @ P)
        rate = 0.5 * float(np.min(np.abs(sf.real)))
    return check_scalar("rate", rate, positive=True)

def _solve_lmi(At: NDArray[np.float64], QL: NDArray[np.float64], LB: NDArray[np.float64],
               rate: float,
               solver: str, margin: float = 1e-6) -> tuple[NDArray[np.float64], str]:
    """Largest-W solution of (6.25) whose internal-model loop decays at ``rate``.

    maximise t  s.t.  W >= t I,  A~W + WA~' + Q_L <= -eps I   (6.25),
                      A~W + WA~' - 2 (LB)(LB)' + 2 rate W <= 0.
    The second constraint is the Lyapunov inequality of ``A~ - L B B' L' W^-1`` (the
    internal-model loop with u = B'L'W^-1 xi) with decay rate ``rate``.
    """
    import cvxpy as cp

    q = At.shape[0]
    eps = margin * max(1e-300, float(np.max(np.abs(QL))))
    W = cp.Variable((q, q), symmetric=True)
    t = cp.Variable()
    M1 = At @ W + W @ At.T + QL
    M2 = At @ W + W @ At.T - 2.0 * (LB @ LB.T) + 2.0 * rate * W
    cons = [W >> t * np.eye(q), t >= 0, 0.5 * (M1 + M1.T) << -eps * np.eye(q),
            0.5 * (M2 + M2.T) << 0]
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        prob.solve(solver=solver)
    except (cp.error.SolverError, ValueError) as exc:
        raise SolverError(f"LMI (6.25): solver {solver} failed: {exc}") from None
    if W.value is None:
        return np.full((q, q), np.nan), str(prob.status)
    Wv = np.asarray(W.value, dtype=float)
    return 0.5 * (Wv + Wv.T), str(prob.status)


def _plant_zero_check(A_x, B_x, Ce, im: InternalModel) -> None:
    zs = invariant_zeros(A_x, B_x, Ce)
    for w in im.frequencies:
        for z in zs:
            if abs(z - 1j * w) <= 1e-6 * max(1.0, w):
                raise InternalModelError(
                    f"frequencies: omega = {w:.6g} rad/s coincides with a transmission zero "
                    f"{complex(z):.6g} of the plant (u -> y): the Sylvester equation (6.24) is "
                    f"still uniquely solvable (A_bar is Hurwitz, A~ has imaginary eigenvalues) "
                    f"but T_k B_x = 0, so the coupling condition (6.20) fails and no controller "
                    f"can regulate at this frequency")


def controller_from_matrices(Ac: ArrayLike, Bc: ArrayLike | None = None,
                             Cc: ArrayLike | None = None,
                             Dc: ArrayLike | None = None) -> control.StateSpace:
    """A (6.23)-shaped controller ``xi' = Ac xi + Bc e, u = Cc xi + Dc e`` as a StateSpace.

    ``Ac`` may be a ``control.StateSpace`` (validated and returned as a new one).
    """
    Ac, Bc, Cc, Dc = unpack(Ac, Bc, Cc, Dc, names="Ac, Bc, Cc, Dc")
    if Dc is None:
        raise ArgumentTypeError("Dc: required unless Ac is a control.StateSpace")
    Ac = square("Ac", Ac)
    Bc = rows_match("Bc", Bc, Ac.shape[0], "Ac")
    Cc = cols_match("Cc", Cc, Ac.shape[0], "Ac")
    Dc = check_matrix("Dc", Dc, shape=(Cc.shape[0], Bc.shape[1]))
    return control.ss(Ac, Bc, Cc, Dc)


def closed_loop(A: ArrayLike, B: ArrayLike, controller: control.StateSpace, n_x: int, *,
                perturbation: ArrayLike | None = None, k: float = 1.0) -> control.StateSpace:
    """Closed loop of the full plant ``X' = (A + k Delta) X + B u`` with controller (6.23).

    The controller reads ``e = x - x_ref`` where ``x`` are the first ``n_x`` states and
    ``x_ref = e_1 r``.  Inputs: the reference r; outputs: ``[y, u]`` (y = X[0]).  States:
    ``[X, xi]``.
    """
    A = square("A", A)
    n = A.shape[0]
    B = rows_match("B", B, n, "A", cols=1)
    n_x = int(check_scalar("n_x", n_x, integer=True, low=1, high=n))
    if perturbation is not None:
        dA = check_matrix("perturbation", perturbation, shape=(n, n))
        A = A + float(k) * dA
    Ac, Bc, Cc, Dc = (np.asarray(controller.A), np.asarray(controller.B),
                      np.asarray(controller.C), np.asarray(controller.D))
    if Bc.shape[1] != n_x:
        raise ArgumentError(f"controller: expects {Bc.shape[1]} inputs but the plant state "
                            f"x has n_x = {n_x} entries")
    S = np.zeros((n_x, n))
    S[:, :n_x] = np.eye(n_x)
    e1 = np.zeros((n_x, 1))
    e1[0, 0] = 1.0
    q = Ac.shape[0]
    Acl = np.block([[A + B @ Dc @ S, B @ Cc], [Bc @ S, Ac]])
    Bcl = np.vstack([-B @ Dc @ e1, -Bc @ e1])
    Ccl = np.vstack([np.hstack([np.eye(1, n), np.zeros((1, q))]),
                     np.hstack([Dc @ S, Cc])])
    Dcl = np.vstack([np.zeros((1, 1)), -Dc @ e1])
    return control.ss(Acl, Bcl, Ccl, Dcl)


def robust_regulator(A_x: ArrayLike, A_xv: ArrayLike, B_x: ArrayLike, C_x: ArrayLike, *,
                     gamma: float,
                     frequencies: Sequence[float] = (0.0,), A_v: ArrayLike | None = None,
                     B_v: ArrayLike | None = None, disturbance: Disturbance = "literal",
                     W: ArrayLike | None = None, rate: float | None = None,
                     lmi_solver: str = "CLARABEL") -> RegulatorResult:
    """Design the robust regulator (6.23) of Theorem 6.3 (and 6.4 when A_v, B_v are given).

    Parameters
    ----------
    A_x, A_xv, B_x, C_x : array_like
        Plant (6.11): n_x x n_x, n_x x n_v, n_x x 1 and 1 x n_x (C_x = e_1: tip position).
    gamma : float
        Attenuation level of (6.22) (Theorem 6.4 needs ``gamma < 1/gamma_v``; checked by
        :mod:`flexhinf.linear.mode_selection`, not here).
    frequencies : sequence of float
        Reference frequencies for the internal model (0 = step).
    A_v, B_v : array_like, optional
        Unmodeled dynamics (6.12); with them the result reports the closed-loop poles of
        the full plant.
    disturbance : {"literal", "output"}
        K of (6.22): ``A_xv`` (as printed) or ``e_1`` (module docstring).
    W : array_like, optional
        A user-supplied W for (6.25) (verified); default: solve the LMI (module docstring).
    rate : float, optional
        Decay rate [1/s] asked of the internal-model loop when W is computed; default half
        the smallest ``|Re|`` of the eigenvalues of ``A_x - B_x B_x' P``.
    lmi_solver : str
        cvxpy solver name (default Clarabel).

    Raises
    ------
    ShapeError, NonFiniteError
        Bad matrices.
    InfeasibleGammaError, NotStabilizableError
        From (6.22).
    InternalModelError
        Repeated frequencies, or a frequency at a plant zero.
    SolverError
        The coupling condition fails, (6.24) does not verify, or no W verifies (6.25).
    """
    A_x = square("A_x", A_x)
    nx = A_x.shape[0]
    A_xv = rows_match("A_xv", A_xv, nx, "A_x")
    B_x = rows_match("B_x", B_x, nx, "A_x", cols=1, allow_1d=True)
    C_x = cols_match("C_x", C_x, nx, "A_x")
    im = internal_model(frequencies)
    Ce = np.zeros((1, nx))
    Ce[0, 0] = 1.0
    _plant_zero_check(A_x, B_x, Ce, im)
    K = disturbance_matrix(A_xv, disturbance)
    ric = solve_hinf_riccati(A_x, B_x, K, C_x, gamma)
    g = ric.gamma
    P = ric.P
    Rq = (K @ K.T / g ** 2 if K.shape[1] and math.isfinite(g) else 0.0) - B_x @ B_x.T
    A_bar = A_x + Rq @ P
    # coupling (6.20)-(6.21)
    checks = []
    for w in im.frequencies:
        Tk = np.linalg.solve((1j * w * np.eye(nx) - A_bar).T, Ce.T).T
        lhs = float(g ** 2 * np.sum(np.abs(Tk @ B_x) ** 2)) if math.isfinite(g) else math.inf
        rhs = float(np.sum(np.abs(Tk @ K) ** 2)) if K.shape[1] else 0.0
        checks.append(CouplingCheck(frequency=float(w), lhs=lhs, rhs=rhs, holds=bool(lhs > rhs)))
    bad = [c for c in checks if not c.holds]
    if bad:
        c = bad[0]
        raise SolverError(f"coupling condition (6.20) fails at omega = {c.frequency:.6g} "
                          f"rad/s: gamma^2 |T_k B_x|^2 = {c.lhs:.4g} <= |T_k K|^2 = {c.rhs:.4g}")
    L, QL, syl = sylvester_step(im.A, im.B, A_bar, Ce, Rq)
    Q = im.B @ Ce
    rate = lmi_rate(rate, A_x, B_x, P)
    if W is None:
        for margin in (1e-6, 1e-4, 1e-2):  # a larger margin if round-off defeats the check
            Wm, lmi_status = _solve_lmi(im.A, QL, L @ B_x, rate, lmi_solver, margin)
            if np.all(np.isfinite(Wm)):
                chk = im.A @ Wm + Wm @ im.A.T + QL
                if np.max(np.linalg.eigvalsh(0.5 * (chk + chk.T))) < 0 \
                        and np.min(np.linalg.eigvalsh(Wm)) > 0:
                    break
    else:
        Wm = check_matrix("W", W, shape=(im.order, im.order), symmetric=True, rtol=1e-8)
        Wm = 0.5 * (Wm + Wm.T)
        lmi_status = "user"
    if not np.all(np.isfinite(Wm)):
        raise SolverError(f"LMI (6.25) has no solution (solver status {lmi_status}); the "
                          f"coupling condition should have predicted this")
    lmi = im.A @ Wm + Wm @ im.A.T + QL
    lmi_max = float(np.max(np.linalg.eigvalsh(0.5 * (lmi + lmi.T))))
    w_min = float(np.min(np.linalg.eigvalsh(Wm)))
    if not (lmi_max < 0 and w_min > 0):
        raise SolverError(f"LMI (6.25) not verified (solver status {lmi_status}): max eig of "
                          f"A~W + WA~' + Q_L = {lmi_max:.3g} (must be < 0), min eig W = "
                          f"{w_min:.3g} (must be > 0)")
    Wi = np.linalg.inv(Wm)
    Cc = B_x.T @ L.T @ Wi
    Dc = -B_x.T @ P - B_x.T @ L.T @ Wi @ L
    ctrl = control.ss(im.A, Q, Cc, Dc)
    # closed loops
    Ad = np.block([[A_x + B_x @ Dc, B_x @ Cc], [Q, im.A]])
    design_poles = np.linalg.eigvals(Ad)
    full_poles = None
    full_stable = None
    if A_v is not None and B_v is not None and A_xv.shape[1]:
        Av = square("A_v", A_v)
        Bv = rows_match("B_v", B_v, Av.shape[0], "A_v", cols=1, allow_1d=True)
        if Av.shape[0] != A_xv.shape[1]:
            raise ModelError(f"A_v is {Av.shape[0]} x {Av.shape[0]} but A_xv has "
                             f"{A_xv.shape[1]} columns")
        Afull = np.block([[A_x, A_xv], [np.zeros((Av.shape[0], nx)), Av]])
        Bfull = np.vstack([B_x, Bv])
        cl = closed_loop(Afull, Bfull, ctrl, nx)
        full_poles = np.linalg.eigvals(np.asarray(cl.A))
        full_stable = bool(np.max(full_poles.real) < 0)
    msg = (f"Theorem 6.3 regulator at gamma = {g:.6g} for omega = {list(im.frequencies)}: "
           f"coupling ratios {[round(c.ratio, 4) for c in checks]}, Sylvester residual "
           f"{syl:.1e}, LMI max eig {lmi_max:.3g}, design loop max Re "
           f"{float(np.max(design_poles.real)):.4g}")
    if full_poles is not None:
        msg += f", full plant max Re {float(np.max(full_poles.real)):.4g}"
    return RegulatorResult(gamma=g, riccati=ric, P=P, A_bar=A_bar, L=L, W=Wm, internal=im,
                           controller=ctrl, coupling=tuple(checks), sylvester_residual=syl,
                           lmi_max_eig=lmi_max, W_min_eig=w_min, lmi_status=lmi_status,
                           design_poles=design_poles, full_poles=full_poles,
                           full_stable=full_stable, disturbance=disturbance, status="ok",
                           message=msg)


def design_regulator(split, *, gamma: float, frequencies: Sequence[float] = (0.0,),
                     disturbance: Disturbance = "literal", W: ArrayLike | None = None,
                     rate: float | None = None, lmi_solver: str = "CLARABEL") -> RegulatorResult:
    """:func:`robust_regulator` on a :class:`flexhinf.models.modal.PlantSplit`."""
    return robust_regulator(split.A_x, split.A_xv, split.B_x, split.C_x, gamma=gamma,
                            frequencies=frequencies,
                            A_v=split.A_v if split.n_v else None,
                            B_v=split.B_v if split.n_v else None,
                            disturbance=disturbance, W=W, rate=rate, lmi_solver=lmi_solver)
