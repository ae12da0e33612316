r"""The link with the hub motion prescribed: steady-spin frequencies and spin-up responses.

With theta(t) given (the hub held on a prescribed motion), the delta equations of
:mod:`flexhinf.models.arm` are linear in delta (for either kind)::

    M3 delta'' + F_s delta' + (K - theta'^2 N) delta = -m2 theta''

(M3 = M0[1:, 1:], m2 = M0[1:, 0]).  About a steady rotation theta' = Omega they give the
in-plane (chordwise) frequencies ``omega^2 = eig(K - Omega^2 N, M3)``.  For the stiffened
kind ``K - Omega^2 N = K + Omega^2 (S - rho L0 G - M_L Phi_e Phi_e')``; the out-of-plane
(flapwise) bending of the same link would feel the tension but not the in-plane
centrifugal softening, ``eig(K + Omega^2 S, M3)`` (same EI assumed), so that with J_L = 0
(M3 = rho L0 G + M_L Phi_e Phi_e') ``omega_in^2 = omega_out^2 - Omega^2`` exactly, mode by
mode (docs/models.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from ..exceptions import ArgumentError, SolverError
from ..validation import as_float_array, check_scalar
from .arm import ArmModel
from .geometric import geometric_stiffness

Plane = Literal["in", "out"]
SpinStatus = Literal["stable", "divergent"]
ResponseStatus = Literal["completed", "integration_failed"]
#: the integrators of :func:`scipy.integrate.solve_ivp` (``method=``)
IvpMethod = Literal["RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA"]
IVP_METHODS: tuple[IvpMethod, ...] = get_args(IvpMethod)


@dataclass(frozen=True)
class SpinFrequencies:
    """Bending frequencies of the link about a steady rotation with the hub held.

    Attributes
    ----------
    omega : float
        Spin rate Omega [rad/s].
    stiffening : bool
        Whether the model has the centrifugal stiffening (kind ``"stiffened"``).
    plane : {"in", "out"}
        In-plane (chordwise, the planar arm's motion) or out-of-plane (flapwise).
    frequencies : ndarray (m,)
        Ascending; ``sign(l) sqrt(|l|)`` of the eigenvalues l = omega_i^2 [rad/s]: a
        negative entry -r is a divergent (statically unstable) mode growing like exp(r t).
    omega_squared : ndarray (m,)
        The eigenvalues l [rad^2/s^2] of ``(K - Omega^2 N, M3)``.
    status : {"stable", "divergent"}
        ``"divergent"`` when some omega_squared < 0.
    residual : float
        max_i ||(Kt - l_i M3) v_i|| / (||Kt|| ||v_i||) of the symmetric eigen-solution.
    """

    omega: float
    stiffening: bool
    plane: str
    frequencies: NDArray[np.float64]
    omega_squared: NDArray[np.float64]
    status: SpinStatus
    residual: float

    def to_dict(self) -> dict:
        """JSON-ready form (the ``spin`` object of ``flexhinf model --spin``)."""
        return {"omega": self.omega, "stiffening": self.stiffening, "plane": self.plane,
                "frequencies": self.frequencies.tolist(),
                "omega_squared": self.omega_squared.tolist(), "status": self.status,
                "residual": self.residual}


def spin_frequencies(arm: ArmModel, omega: float, *, plane: Plane = "in") -> SpinFrequencies:
    """Frequencies of ``arm``'s link linearised about steady rotation at ``omega``, hub held.

    Parameters
    ----------
    arm
        The model (thesis or stiffened kind).  Damping is ignored (undamped frequencies).
    omega
        Spin rate Omega >= 0 [rad/s] (finite).
    plane
        ``"in"``: ``eig(K - Omega^2 N, M3)``, the planar arm's bending.  ``"out"``:
        ``eig(K + Omega^2 S, M3)`` for the stiffened kind (the flapwise bending of the
        same link, same EI), ``eig(K, M3)`` for the thesis kind (no tension).

    Raises
    ------
    NonFiniteError, ArgumentError
        If ``omega`` is not finite or negative, or ``plane`` is not "in" / "out".
    """
    w = check_scalar("omega", omega, nonnegative=True)
    if plane not in ("in", "out"):
        raise ArgumentError(f"plane: must be 'in' or 'out', got {plane!r}")
    s = arm.structure
    M3 = np.array(s.M0[1:, 1:])
    Kd = np.diag(s.K)
    stiff = arm.kind == "stiffened"
    if plane == "in":
        Kt = Kd - w * w * np.asarray(s.N)
    elif stiff:
        Kt = Kd + w * w * geometric_stiffness(arm.params, arm.modes)
    else:
        Kt = Kd
    Kt = 0.5 * (Kt + Kt.T)
    lam, V = sla.eigh(Kt, M3)
    r = Kt @ V - (M3 @ V) * lam
    res = float(np.max(np.linalg.norm(r, axis=0) / np.linalg.norm(V, axis=0))
                / max(np.linalg.norm(Kt, 2), 1e-300))
    lam = np.sort(lam)
    freqs = np.sign(lam) * np.sqrt(np.abs(lam))
    return SpinFrequencies(omega=w, stiffening=stiff, plane=plane, frequencies=freqs,
                           omega_squared=lam,
                           status="divergent" if lam[0] < 0 else "stable", residual=res)


# ------------------------------------------------------------------ prescribed hub motion
def spinup_profile(t: ArrayLike, omega_s: float, t_s: float
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    r"""Spin-up manoeuvre of Kane, Ryan & Banerjee (1987): theta, theta', theta''.

    ``theta = (Os/Ts) [t^2/2 + (Ts/2pi)^2 (cos(2 pi t/Ts) - 1)]`` for t < Ts and
    ``Os (t - Ts/2)`` after: the rate rises smoothly from 0 to Os in Ts seconds (zero
    acceleration at both ends), then stays constant.

    Parameters
    ----------
    t
        Times [s] (scalar or array).
    omega_s
        Final spin rate Os >= 0 [rad/s].
    t_s
        Spin-up time Ts > 0 [s].
    """
    Os = check_scalar("omega_s", omega_s, nonnegative=True)
    Ts = check_scalar("t_s", t_s, positive=True)
    tt = np.asarray(t, dtype=float)
    c = 2.0 * np.pi / Ts
    up = tt < Ts
    th = np.where(up, Os / Ts * (0.5 * tt**2 + (np.cos(c * tt) - 1.0) / c**2),
                  Os * (tt - 0.5 * Ts))
    thd = np.where(up, Os / Ts * (tt - np.sin(c * tt) / c), Os)
    thdd = np.where(up, Os / Ts * (1.0 - np.cos(c * tt)), 0.0)
    return th, thd, thdd


def spinup_motion(omega_s: float, t_s: float) -> Callable[[float], tuple[float, float, float]]:
    """:func:`spinup_profile` as a hub motion ``t -> (theta, theta', theta'')`` (validated once)."""
    Os = check_scalar("omega_s", omega_s, nonnegative=True)
    Ts = check_scalar("t_s", t_s, positive=True)
    c = 2.0 * np.pi / Ts

    def hub(t: float) -> tuple[float, float, float]:
        if t < Ts:
            ct = math.cos(c * t)
            return (Os / Ts * (0.5 * t * t + (ct - 1.0) / c**2),
                    Os / Ts * (t - math.sin(c * t) / c), Os / Ts * (1.0 - ct))
        return Os * (t - 0.5 * Ts), Os, 0.0

    return hub


@dataclass(frozen=True)
class PrescribedResponse:
    """Deflection of the link under a prescribed hub motion.

    Attributes
    ----------
    t : ndarray (K,)
        Output times [s].
    delta, delta_dot : ndarray (K, m)
        Modal coordinates [m] and their rates.
    tip_deflection : ndarray (K,)
        ``w(L0) = Phi_e' delta`` [m], in the frame rotating with the hub.
    margin : ndarray (K,)
        :meth:`ArmModel.validity_margin` along the response: with the hub prescribed
        it does not enter the delta equations (M3 stays definite), but a value <= 0
        says the deflection is beyond where the second-order model is meaningful.
    status : {"completed", "integration_failed"}
        Whether the integrator reached the last time.
    message : str
        What happened (the integrator's message on failure).
    nfev : int
        Right-hand-side evaluations.
    """

    t: NDArray[np.float64]
    delta: NDArray[np.float64]
    delta_dot: NDArray[np.float64]
    tip_deflection: NDArray[np.float64]
    margin: NDArray[np.float64]
    status: ResponseStatus
    message: str
    nfev: int


def prescribed_hub_response(arm: ArmModel, hub: Callable[[float], tuple[float, float, float]],
                            t_eval: ArrayLike, *,
                            rtol: float = 1e-10, atol: float = 1e-12,
                            method: IvpMethod = "DOP853") -> PrescribedResponse:
    """Integrate the delta equations with the hub angle prescribed (module docstring).

    Parameters
    ----------
    arm
        The model (its structural damping F_s is used; hub friction plays no role).
    hub
        ``hub(t) -> (theta, theta', theta'')``, e.g. ``spinup_motion(4.0, 15.0)``.
    t_eval
        Increasing output times, starting at the initial time (deflection zero there).
    rtol, atol, method
        Passed to :func:`scipy.integrate.solve_ivp`.

    Raises
    ------
    ArgumentError
        If ``t_eval`` is not a strictly increasing 1-D array of at least 2 times, or
        ``method`` is not one of :data:`IVP_METHODS`.
    """
    if method not in IVP_METHODS:
        raise ArgumentError(f"method: must be one of {', '.join(IVP_METHODS)}, got {method!r}")
    te = as_float_array("t_eval", t_eval)
    if te.ndim != 1 or te.size < 2 or np.any(np.diff(te) <= 0):
        raise ArgumentError("t_eval: must be a strictly increasing 1-D array of >= 2 times, "
                            f"got shape {te.shape}")
    rt = check_scalar("rtol", rtol, positive=True)
    at = check_scalar("atol", atol, positive=True)
    s = arm.structure
    m = s.m
    M3 = np.array(s.M0[1:, 1:])
    m2 = np.array(s.M0[1:, 0])
    cho = sla.cho_factor(M3)
    n = 2 * m
    A0 = np.zeros((n, n))  # y' = (A0 + theta'^2 A1) y + b theta'',  y = [delta, delta']
    A0[:m, m:] = np.eye(m)
    A0[m:, :m] = -sla.cho_solve(cho, np.diag(s.K))
    A0[m:, m:] = -sla.cho_solve(cho, np.diag(s.Fs))
    A1 = np.zeros((n, n))
    A1[m:, :m] = sla.cho_solve(cho, np.asarray(s.N))
    b = np.zeros(n)
    b[m:] = -sla.cho_solve(cho, m2)

    def f(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        _, thd, thdd = hub(t)
        return A0 @ y + (thd * thd) * (A1 @ y) + thdd * b

    def jac(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        _, thd, _ = hub(t)
        return A0 + (thd * thd) * A1

    kw = {"jac": jac} if method in ("Radau", "BDF", "LSODA") else {}
    sol = solve_ivp(f, (float(te[0]), float(te[-1])), np.zeros(2 * m), method=method,
                    t_eval=te, rtol=rt, atol=at, **kw)
    if sol.status < 0 or sol.y.shape[1] != te.size:
        if sol.y.shape[1] == 0:
            raise SolverError(f"prescribed_hub_response: the integrator failed at once: "
                              f"{sol.message}")
        status: ResponseStatus = "integration_failed"
        message = str(sol.message)
    else:
        status, message = "completed", "reached the final time"
    Y = sol.y.T
    delta, ddot = Y[:, :m], Y[:, m:]
    margin = np.asarray(arm.validity_margin(delta), dtype=float).reshape(-1)
    return PrescribedResponse(t=sol.t, delta=delta, delta_dot=ddot,
                              tip_deflection=delta @ s.tip_rad * s.length, margin=margin,
                              status=status, message=message, nfev=int(sol.nfev))
