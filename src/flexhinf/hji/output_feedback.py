r"""Nonlinear H-infinity measurement feedback: the observer-based controller of Isidori &
Astolfi (1992) by power series (thesis Ch. 8, "Design based on measurement feedback").

Plant (the solver's convention, :mod:`flexhinf.hji.problem`) and measurement
(:class:`~flexhinf.hji.measurement.Measurement`)::

    x' = f(x) + g1(x) w + g2(x) u   (Isidori & Astolfi 1992)
    x' = f(x, u, w)                 (Isidori & Kang 1995; :mod:`flexhinf.hji.filter_general`)
    z = [h1(x); u],   y = h2(x) + k21 w

Controller (xi(0) = 0)::

    xi' = f(xi, u*(xi), w*(xi)) + G(xi) (y - h2(xi) - k21 w*(xi)),   u = u*(xi)

with V, u*, w* from :func:`~flexhinf.hji.solve_hji` and G from the filter equation
(:mod:`flexhinf.hji.filter_hj` for an affine plant, :mod:`flexhinf.hji.filter_general`
otherwise).  Equations, conventions and references:
``docs/nonlinear-output-feedback.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..exceptions import (
    ArgumentError,
    CouplingConditionError,
    FlexhinfError,
    InfeasibleGammaError,
    NotDetectableError,
    NotStabilizableError,
    ShapeError,
    SolverError,
    SynthesisAssumptionError,
)
from ..series import PolyMap, Series
from ..series.series import block_contract
from . import _riccati
from .filter_general import (
    noise_direction_residual,
    nonaffine_size,
    restrict_to_disturbance,
    solve_general_filter_series,
)
from .filter_hj import FilterForm, FilterSeries, solve_filter_series
from .measurement import Measurement
from .problem import HJIProblem
from .solver import HJIResult, as_problem, compose_dynamics, solve_hji

Status = Literal["ok", "inaccurate", "coupling_failed"]
STATUSES: tuple[str, ...] = ("ok", "inaccurate", "coupling_failed")
FilterChoice = Literal["auto", "affine", "general"]
FILTER_FORMS: tuple[str, ...] = ("auto", "affine", "general")


@dataclass(frozen=True)
class CouplingDiagnostics:
    """Linear-level conditions of the observer-based controller.

    Attributes
    ----------
    spectral_radius : float
        ``rho(X Y)`` (X = P of the state feedback, Y the filter Riccati solution).
    gamma_squared : float
    ratio : float
        ``rho(X Y) / gamma^2`` (< 1 is the coupling condition).
    min_eig_Y, min_eig_PQ : float
        Smallest eigenvalues of Y and of ``P_Q = gamma^2 Y^-1 - X`` (Hessian of Q / 2).
    min_eig_W : float
        Smallest eigenvalue of the Hessian / 2 of ``W(x, xi) = V(x) + Q(x - xi)`` at 0,
        ``[[X + P_Q, -P_Q], [-P_Q, P_Q]]``.
    residual_Y, residual_PQ : float
        Relative residuals of the filter Riccati equation and of the quadratic part of H2.
    closed_loop_eigs : ndarray
        Eigenvalues of the linearised plant + controller loop (w = 0).
    holds : bool
        ``ratio < 1`` and ``min_eig_PQ > 0`` and the closed loop Hurwitz.
    """

    spectral_radius: float
    gamma_squared: float
    ratio: float
    min_eig_Y: float
    min_eig_PQ: float
    min_eig_W: float
    residual_Y: float
    residual_PQ: float
    closed_loop_eigs: np.ndarray
    holds: bool

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        ev = self.closed_loop_eigs
        return {"spectral_radius": self.spectral_radius, "gamma_squared": self.gamma_squared,
                "ratio": self.ratio, "min_eig_Y": self.min_eig_Y,
                "min_eig_PQ": self.min_eig_PQ, "min_eig_W": self.min_eig_W,
                "residual_Y": self.residual_Y, "residual_PQ": self.residual_PQ,
                "closed_loop_max_real": float(np.max(ev.real)) if ev.size else None,
                "holds": bool(self.holds)}


@dataclass(frozen=True, eq=False)
class ObserverController:
    """The observer-based H-infinity controller and its diagnostics.

    Attributes
    ----------
    state_feedback : HJIResult
        V, u*, w* (and their residual) of the state-feedback HJI.
    filter : FilterSeries
        Q, the scaled gain G~ and the residual of the filter equation H2.
    gain : Series
        G(xi) for the measured y (components (n, ny)), degrees 0 .. order - 1.
    drift : Series
        ``f(xi, u*(xi), w*(xi)) - G(xi) (h2(xi) + k21 w*(xi))`` (components (n,)), degrees
        1 .. order: the part of F(xi, y) that does not multiply y.
    measurement : Measurement
    gamma : float
    order : int
    coupling : CouplingDiagnostics
    status : {"ok", "inaccurate", "coupling_failed"}
    message : str
    state_names, measurement_names, control_names : tuple of str
    """

    state_feedback: HJIResult
    filter: FilterSeries
    gain: Series
    drift: Series
    measurement: Measurement
    gamma: float
    order: int
    coupling: CouplingDiagnostics
    status: Status
    message: str
    state_names: tuple[str, ...]
    measurement_names: tuple[str, ...]
    control_names: tuple[str, ...]

    # ----------------------------------------------------------------- interface
    def polynomials(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The controller as monomial-convention arrays (the simulator's interface).

        Returns
        -------
        F_exps : ndarray of int64, shape (K1, n + ny)
        F_coefs : ndarray of float64, shape (K1, n)
            ``xi' = F(xi, y) = sum_k F_coefs[k] prod_i v_i ** F_exps[k, i]`` with
            ``v = (xi, y)`` (controller states first, then the measured outputs).
        H_exps : ndarray of int64, shape (K2, n)
        H_coefs : ndarray of float64, shape (K2, m)
            ``u = H(xi)``; the controller starts at ``xi(0) = 0``.
        """
        ny = self.measurement.ny
        e0, c0 = self.drift.to_monomials()
        exps = [np.hstack([e0, np.zeros((e0.shape[0], ny), np.int64)])]
        coefs = [c0]
        for j in range(ny):
            ej, cj = self.gain[:, j].to_monomials()
            unit = np.zeros((ej.shape[0], ny), np.int64)
            unit[:, j] = 1
            exps.append(np.hstack([ej, unit]))
            coefs.append(cj)
        F_exps = np.ascontiguousarray(np.vstack(exps), dtype=np.int64)
        F_coefs = np.ascontiguousarray(np.vstack(coefs), dtype=np.float64)
        H_exps, H_coefs = self.state_feedback.control.to_monomials()
        return (F_exps, F_coefs, np.ascontiguousarray(H_exps, dtype=np.int64),
                np.ascontiguousarray(H_coefs, dtype=np.float64))

    def controller_maps(self) -> tuple[PolyMap, PolyMap]:
        """``(F, H)`` as :class:`~flexhinf.series.PolyMap` (inputs named xi..., y...)."""
        Fe, Fc, He, Hc = self.polynomials()
        xin = tuple(f"xi_{s}" for s in self.state_names)
        return PolyMap(Fe, Fc, xin + self.measurement_names), PolyMap(He, Hc, xin)

    def linear_controller(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(Ak, Bk, Ck, Dk)`` of the linear part: ``xi' = Ak xi + Bk y``, ``u = Ck xi``."""
        n, ny = self.drift.nvars, self.measurement.ny
        Ak = self.drift.block(1).T.copy() if self.drift.order >= 1 else np.zeros((n, n))
        Bk = self.gain.block(0)[0].copy()
        u = self.state_feedback.control
        Ck = u.block(1).T.copy()
        return Ak, Bk, Ck, np.zeros((Ck.shape[0], ny))

    def to_dict(self) -> dict:
        """JSON-ready summary (no coefficients)."""
        sf = self.state_feedback
        fr = self.filter
        nzf = np.nonzero(fr.residual_relative > 1e-8)[0]
        return {
            "gamma": self.gamma, "order": self.order, "status": self.status,
            "message": self.message,
            "state_feedback_residual": None if sf.residual is None else sf.residual.to_dict(),
            "filter_residual": {
                "degrees": fr.residual_degrees.tolist(), "size": fr.residual_size.tolist(),
                "relative": fr.residual_relative.tolist(),
                "lowest_degree": int(fr.residual_degrees[nzf[0]]) if nzf.size else None,
                "expected_lowest_degree": int(fr.residual_degrees[-1])},
            "injection_identity_residual": fr.identity_residual,
            "filter_form": fr.form,
            "coupling": self.coupling.to_dict(),
            "resonance_margin": {"state_feedback": sf.resonance_margin,
                                 "filter": fr.resonance_margin},
            "measurement": list(self.measurement_names),
        }


# ------------------------------------------------------------------------ design
def _affine_fields(problem: HJIProblem, C: list[Series], D: int) -> tuple[Series, Series]:
    """(f(x), [g2~ g1~](x)) from the input-split dynamics ``C`` (degree D); raise if not
    affine."""
    top = nonaffine_size(C)
    if top > 1e-13:
        b = next(b for b in range(2, len(C))
                 if float(np.max(C[b].norms(), initial=0.0)) > 0.0)
        raise SynthesisAssumptionError(
            f"filter_form='affine': the affine filter equation (Isidori-Astolfi) needs "
            f"dynamics affine in (u, w), but f has terms of degree {b} in the inputs "
            f"(relative size {top:.3g}); use filter_form='general' or 'auto' (the Isidori-Kang "
            f"form, docs/nonlinear-output-feedback.md section 2a)")
    f0 = C[0].reshape((problem.n,))
    g = C[1] if len(C) > 1 else Series.zeros(problem.n, D - 1, (problem.n, problem.nc))
    return f0, g


def _matvec_columns(g: Series, w: Series, order: int) -> Series:
    """``g(x) w(x)`` to degree ``order`` (g (n, r), w (r,)), skipping the columns of each
    block of g that are zero (sparse disturbance fields such as constant noise inputs)."""
    n = g.nvars
    out: list[np.ndarray | None] = [None] * (order + 1)
    for a, G in enumerate(g.blocks):
        if G is None or a > order:
            continue
        cols = np.nonzero(np.any(G != 0, axis=(0, 1)))[0]
        if cols.size == 0:
            continue
        Gc = np.ascontiguousarray(G[:, :, cols])
        for b in range(1, order - a + 1):
            W = w.blocks[b] if b <= w.order else None
            if W is None:
                continue
            out[a + b] = block_contract(n, Gc, a, np.ascontiguousarray(W[:, cols]), b,
                                        "ij,j->i", out=out[a + b])
    return Series(n, order, out, shape=(n,))


def _sym(M: np.ndarray) -> np.ndarray:
    return 0.5 * (M + M.T)


def _gamma_opt_hint(F, G, K, J, C2, D21) -> float:
    """Output-feedback gamma_opt of the linearisation (nan if it cannot be computed)."""
    from ..linear.output_feedback import output_feedback_gamma

    n, m, r = F.shape[0], G.shape[1], K.shape[1]
    p1 = J.shape[0]
    ny = C2.shape[0]
    B = np.hstack([K, G])
    C = np.vstack([J, np.zeros((m, n)), C2])
    D = np.zeros((p1 + m + ny, r + m))
    D[p1:p1 + m, r:] = np.eye(m)
    D[p1 + m:, :r] = D21
    try:
        return float(output_feedback_gamma((F, B, C, D), ny, m, rtol=1e-6)[1])
    except FlexhinfError:
        return math.nan


def design_observer_controller(problem: HJIProblem | str | Mapping, measurement: Measurement,
                               *, gamma: float, order: int, allow_coupling_failure: bool = False,
                               residual_rtol: float = 1e-8, force: bool = False,
                               resonance_rtol: float = 1e-9,
                               filter_form: FilterChoice = "auto") -> ObserverController:
    """Observer-based nonlinear H-infinity controller (Isidori & Astolfi 1992) to ``order``.

    Parameters
    ----------
    problem
        The state-feedback problem (x' = f(x, u, w), z = [h1; u]); any input accepted by
        :func:`~flexhinf.hji.solve_hji`.  f need not be affine in (u, w) (Isidori & Kang
        1995; ``filter_form``).
    measurement
        ``y = h2(x) + k21 w`` (:mod:`flexhinf.hji.measurement`).  ``k21`` must have full row
        rank and the noise must not drive the state: ``g1(x) k21' = 0`` for an affine plant,
        ``(d f / d w)(x, u, w) k21' = 0`` in general (the standard assumption of the central
        controller).
    gamma
        Finite attenuation level > 0.
    order
        k >= 1: u*, w* to degree k, V and Q to degree k + 1, G to degree k - 1, the
        controller vector field F(xi, y) to degree k.
    allow_coupling_failure
        Return the series with ``status = "coupling_failed"`` instead of raising
        :class:`CouplingConditionError` when ``rho(XY) >= gamma^2`` (needs Y invertible).
    filter_form : {"auto", "affine", "general"}
        The filter equation: ``"affine"`` is H2 of Isidori & Astolfi (1992), for plants
        affine in (u, w) (:mod:`flexhinf.hji.filter_hj`); ``"general"`` is the equation for
        ``U = V + Q`` that holds for any f (Isidori & Kang 1995;
        :mod:`flexhinf.hji.filter_general`), which reduces to H2 for an affine plant;
        ``"auto"`` (default) takes ``"affine"`` when f is affine in (u, w), else
        ``"general"``.

    Returns
    -------
    ObserverController

    Raises
    ------
    ShapeError
        The measurement does not match the problem (k21 columns != disturbances, or h2 of a
        different number of states).
    ArgumentError
        gamma infinite / missing, or the problem has no disturbance.
    SynthesisAssumptionError
        ``filter_form="affine"`` for a plant not affine in (u, w); k21 rank-deficient; noise
        also driving the state (``g1 k21' != 0``, or in general ``f_w k21' != 0``, a noise
        component entering f nonlinearly included); Y singular (the disturbance misses a
        state direction).
    NotDetectableError
        (C2, A) not detectable (an unobservable unstable mode of the measurement).
    InfeasibleGammaError, CouplingConditionError
        gamma below the state-feedback, filter or output-feedback optimum (the message gives
        the output-feedback gamma_opt of the linearisation).
    """
    problem = as_problem(problem)
    if filter_form not in FILTER_FORMS:
        raise ArgumentError(f"filter_form: must be one of {', '.join(FILTER_FORMS)}, got "
                            f"{filter_form!r}")
    if not isinstance(measurement, Measurement):
        raise ArgumentError(f"measurement: expected a flexhinf.hji.measurement.Measurement, "
                            f"got {type(measurement).__name__}")
    n, m, r, ny = problem.n, problem.m, problem.r, measurement.ny
    if r == 0:
        raise ArgumentError("the problem has no disturbance: measurement-feedback H-infinity "
                            "control needs at least one (measurement noise is a disturbance)")
    if gamma is None or not isinstance(gamma, int | float | np.floating) or isinstance(
            gamma, bool) or not math.isfinite(gamma) or gamma <= 0:
        raise ArgumentError(f"gamma: the observer-based controller needs a finite gamma > 0, "
                            f"got {gamma!r}")
    if measurement.k21.shape != (ny, r):
        raise ShapeError(f"measurement: k21 has shape {measurement.k21.shape}; the problem has "
                         f"{r} disturbance(s) ({', '.join(problem.disturbance_names)}), so "
                         f"k21 must be ({ny}, {r})")
    h2_probe = measurement.h2(1)
    if h2_probe.nvars != n or h2_probe.shape != (ny,):
        raise ShapeError(f"measurement: h2 is a series in {h2_probe.nvars} variables with "
                         f"shape {h2_probe.shape}; the problem has {n} states "
                         f"({', '.join(problem.state_names)}), expected shape ({ny},)")
    h0 = float(np.max(np.abs(h2_probe.block(0)), initial=0.0)) if h2_probe.blocks[0] is not None \
        else 0.0
    if h0 > 1e-12:
        raise ArgumentError(f"measurement: h2(0) must vanish (the origin is the operating "
                            f"point), got max |h2(0)| = {h0:.3g}")
    sf = solve_hji(problem, gamma=gamma, order=order, residual=True,
                   residual_rtol=residual_rtol, force=force, resonance_rtol=resonance_rtol)
    k = sf.order
    g = float(gamma)
    g2 = g * g

    # ----------------------------------------------- scaled measurement y~ = T y
    k21t = measurement.k21 @ problem.disturbance_map  # in w~
    KK = k21t @ k21t.T
    ev, U = np.linalg.eigh(_sym(KK))
    if ev.size == 0 or ev[0] <= 1e-12 * max(1.0, float(ev[-1])):
        raise SynthesisAssumptionError(
            f"measurement: k21 must have full row rank ({ny}: every measured output carries "
            f"its own noise); singular values {np.sqrt(np.clip(ev, 0, None))}")
    T = (U / np.sqrt(ev)) @ U.T  # (k21 k21')^-1/2
    k21s = T @ k21t
    C = problem.split(k + 1)
    affine = nonaffine_size(C) <= 1e-13
    form: FilterForm = ("affine" if (filter_form == "affine" or (filter_form == "auto"
                                                                 and affine)) else "general")
    if form == "affine":
        f0, gfield = _affine_fields(problem, C, k + 1)
        g1 = gfield[:, m:]
        cross = g1.truncate(k).contract(Series.constant(k21s, n, k), "ij,kj->ik")
        cn = float(np.max(cross.norms(), initial=0.0))
        cref = max(1.0, float(np.max(g1.norms(), initial=0.0)))
    else:
        # noise directions in c = (u~, w~): (0; k21~'), orthonormal columns
        dirs = np.vstack([np.zeros((m, ny)), k21s.T])
        cn = noise_direction_residual(C, dirs)
        cref = max([1.0] + [float(np.max(c.norms(), initial=0.0)) for c in C[1:]])
    if cn > 1e-10 * cref:
        raise SynthesisAssumptionError(
            f"measurement: the noise channels must not drive the state (g1(x) k21' = 0, in "
            f"general (d f / d w)(x, u, w) k21' = 0 for every x, u, w: the standard "
            f"assumption of the central controller); |f_w k21'| = {cn:.3g}. Give the "
            f"measurement noise its own disturbance components, which f does not depend on")

    # --------------------------------------------------------- linear level
    F, G, Kd, Qm = problem.linearization()
    X = sf.P
    h2 = measurement.h2(k + 2)
    h2s = h2.map_components(T)
    C2 = h2s.block(1).T.copy()
    w_, Vq = np.linalg.eigh(_sym(Qm))
    J = (Vq * np.sqrt(np.clip(w_, 0.0, None))).T
    F2lin = G.T @ X  # u~1 = -F2lin x
    At = F + Kd @ Kd.T @ X / g2
    try:
        ricY = _riccati.solve_hinf_riccati(F.T, C2.T, J.T, Kd.T, g)
    except NotStabilizableError as exc:
        raise NotDetectableError(
            f"the measurement does not detect the linearisation: (C2, A) is not detectable "
            f"({exc}); add a sensor that sees that mode") from None
    except NotDetectableError as exc:
        raise SynthesisAssumptionError(
            f"the disturbance input does not excite a mode on the imaginary axis ((A, B1) "
            f"uncontrollable there: {exc}); the filter Riccati equation has no stabilising "
            f"solution") from None
    except InfeasibleGammaError as exc:
        go = _gamma_opt_hint(F, G, Kd, J, C2, k21s)
        raise InfeasibleGammaError(
            f"gamma = {g:.6g}: the filter Riccati equation has no stabilising PSD solution "
            f"({exc}); the output-feedback optimum of the linearisation is gamma_opt = "
            f"{go:.6g}", gamma=g, gamma_opt=go) from None
    Y = ricY.P
    evY = np.linalg.eigvalsh(_sym(Y))
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y))))
    if evY[0] <= 1e-10 * max(1.0, float(evY[-1])):
        raise SynthesisAssumptionError(
            f"the filter Riccati solution Y is singular (smallest eigenvalue {evY[0]:.3g}): "
            f"the disturbance does not reach every state direction, so Q = x'(gamma^2 Y^-1 - "
            f"X)x + ... does not exist; add a (small) process disturbance on every state")
    coupling_ok = rho < g2
    if not coupling_ok and not allow_coupling_failure:
        go = _gamma_opt_hint(F, G, Kd, J, C2, k21s)
        raise CouplingConditionError(
            f"gamma = {g:.6g}: the coupling condition fails, rho(X Y) = {rho:.6g} >= gamma^2 "
            f"= {g2:.6g}; the output-feedback optimum of the linearisation is gamma_opt = "
            f"{go:.6g} (pass allow_coupling_failure=True / --allow-coupling-failure for the "
            f"series anyway)", gamma=g, gamma_opt=go)
    PQ = _sym(g2 * np.linalg.inv(Y) - X)
    B1B1 = Kd @ Kd.T
    resPQ = PQ @ At + At.T @ PQ + PQ @ B1B1 @ PQ / g2 + F2lin.T @ F2lin - g2 * C2.T @ C2
    scl = max(float(np.max(np.abs(t))) for t in (PQ @ At, PQ @ B1B1 @ PQ / g2,
                                                F2lin.T @ F2lin, g2 * C2.T @ C2))
    residual_PQ = float(np.max(np.abs(resPQ))) / max(scl, 1e-300)
    if residual_PQ > 1e-6:
        raise SolverError(f"the quadratic part of the filter equation does not verify "
                          f"(relative residual {residual_PQ:.2e}): ill-conditioned Y or X")
    Aq = At + B1B1 @ PQ / g2
    evPQ = np.linalg.eigvalsh(PQ)
    W = np.block([[X + PQ, -PQ], [-PQ, PQ]])
    evW = np.linalg.eigvalsh(_sym(W))
    G0 = g2 * np.linalg.solve(PQ, C2.T)  # for y~
    Ak = F + (B1B1 / g2 - G @ G.T) @ X - G0 @ C2
    Acl = np.block([[F, -G @ G.T @ X], [G0 @ C2, Ak]])
    eig_cl = np.linalg.eigvals(Acl)
    holds = bool(coupling_ok and evPQ[0] > 0 and np.max(eig_cl.real) < 0)
    coupling = CouplingDiagnostics(
        spectral_radius=rho, gamma_squared=g2, ratio=rho / g2, min_eig_Y=float(evY[0]),
        min_eig_PQ=float(evPQ[0]), min_eig_W=float(evW[0]),
        residual_Y=float(ricY.residual), residual_PQ=residual_PQ, closed_loop_eigs=eig_cl,
        holds=holds)

    # ---------------------------------------------------------- series data
    assert problem.control_map is not None and problem.disturbance_map is not None
    Tu_inv = np.linalg.inv(problem.control_map)
    Tw_inv = np.linalg.inv(problem.disturbance_map)
    ut = sf.control.map_components(Tu_inv)  # u~*(x), degree <= k
    wt = sf.disturbance.map_components(Tw_inv)  # w~*(x)
    if form == "affine":
        F2 = f0.with_order(k + 1) + _matvec_columns(g1, wt, k + 1)
        qf = ut.with_order(k + 2).dot(ut.with_order(k + 2)) - h2s.dot(h2s).scale(g2)
        fil = solve_filter_series(n=n, order=k, gamma=g, F2=F2, g1=g1.truncate(k), qf=qf,
                                  h2=h2s.truncate(k), PQ=PQ, Aq=Aq,
                                  resonance_rtol=resonance_rtol)
    else:
        h2k = h2s.with_order(k + 2)
        qK = problem.cost(k + 2).with_order(k + 2) - h2k.dot(h2k).scale(g2)
        Cw, used = restrict_to_disturbance(C, m, r)
        fil = solve_general_filter_series(
            n=n, r=int(used.size), order=k, gamma=g, Cw=Cw, qK=qK,
            h2=h2s.truncate(k), value=sf.value, U2=X + PQ, PQ=PQ, Aq=Aq,
            resonance_rtol=resonance_rtol)
    gain = fil.gain.contract(Series.constant(T, n, fil.gain.order), "ij,jk->ik")

    # controller drift: f(xi, u*, w*) - G (h2 + k21 w*), degree <= k
    base = compose_dynamics(problem, sf.control, sf.disturbance, k)
    yhat = h2.truncate(k) + sf.disturbance.truncate(k).map_components(measurement.k21)
    drift = base - gain.with_order(k).contract(yhat, "ij,j->i")

    # ---------------------------------------------------------------- status
    status: Status = "ok"
    msgs = [f"order {k} observer-based controller at gamma = {g:.6g} ({form} filter "
            f"equation)"]
    low_f = np.nonzero(fil.residual_relative[:-1] > residual_rtol)[0]
    if sf.status != "ok" or low_f.size or fil.identity_residual > 1e-8:
        status = "inaccurate"
        msgs.append(f"residuals above {residual_rtol:.0e} below degree {k + 2} (state "
                    f"feedback: {sf.status}; filter: max relative "
                    f"{np.max(fil.residual_relative[:-1], initial=0.0):.2e}; injection "
                    f"identity {fil.identity_residual:.2e})")
    if not holds:
        status = "coupling_failed"
        msgs.append(f"coupling condition fails: rho(XY)/gamma^2 = {rho / g2:.4g}, min eig "
                    f"P_Q = {evPQ[0]:.3g}, linear closed loop max Re = "
                    f"{np.max(eig_cl.real):.3g}")
    else:
        msgs.append(f"rho(XY)/gamma^2 = {rho / g2:.4g}")
    if fil.imag_residue > 1e-6:
        msgs.append(f"warning: complex-arithmetic residue {fil.imag_residue:.1e}")
    return ObserverController(
        state_feedback=sf, filter=fil, gain=gain, drift=drift, measurement=measurement,
        gamma=g, order=k, coupling=coupling, status=status, message="; ".join(msgs),
        state_names=problem.state_names, measurement_names=measurement.names,
        control_names=problem.control_names)
