r"""Certified exponential decay rates on a certified sublevel set (thesis Ch. 8, future work).

On a set ``Omega_c = {V <= c}`` (certified by :mod:`flexhinf.analysis.sos`), a rate alpha with
``dV/dt <= -alpha V`` on Omega_c gives ``V(x(t)) <= V(x(0)) exp(-alpha t)`` for every
trajectory starting in Omega_c (comparison lemma; the Gronwall-Bellman inequality applied
to V).  The largest such alpha for given multiplier degrees is one SDP:

    maximize alpha  s.t.  -grad V . f - alpha V - s_1 (c - V) [- s_2 (R^2 - x'Bx)] in SOS,
                          s_1, s_2 in SOS,

checked a posteriori exactly like the level certificates (:func:`flexhinf.analysis.sos.
check_identity`).  :func:`measured_rate` simulates the same polynomial closed loop (SciPy
``solve_ivp``) from initial states in Omega_c and reports, per trajectory, the worst average
rate ``min_t -ln(V(x(t)) / V(x(0))) / t``; the certified alpha is a lower bound of all of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from ..exceptions import ArgumentError
from ..series import PolyMap, Series
from ..validation import check_scalar
from .sos import (
    CertificateStatus,
    Identity,
    SOSCertificate,
    SOSProgram,
    ball_poly,
    basis,
    even_up,
    finish_certificate,
    lyapunov_polys,
)


@dataclass(frozen=True, eq=False)
class RateCertificate:
    """Certified ``dV/dt <= -alpha V`` on ``{V <= level}`` (intersected with the ball).

    Attributes
    ----------
    alpha : float
        Certified rate (``nan`` unless ``status == "verified"``).
    level : float
    status : {"verified", "rejected", "infeasible", "solver_failed"}
    certificate : SOSCertificate
        Gram matrices and the a posteriori check.
    message : str
    """

    alpha: float
    level: float
    status: CertificateStatus
    certificate: SOSCertificate
    message: str


def certified_rate(V: Series, f: Series, level: float, *, radius: float | None = None,
                   ball_matrix: ArrayLike | None = None, multiplier_degree: int | None = None,
                   delta_rel: float = 1e-7, solver: str = "CLARABEL") -> RateCertificate:
    """Largest alpha with an SOS certificate of ``dV/dt <= -alpha V`` on ``{V <= level}``.

    Parameters are those of :class:`flexhinf.analysis.sos.LevelProblem`; ``level`` should be
    a certified level of V (this function certifies the rate on the set, not the set).
    """
    c = float(check_scalar("level", level, positive=True))
    n, Vp, Vdp = lyapunov_polys(V, f)
    dv = max(sum(k) for k in Vp)
    dvd = max(sum(k) for k in Vdp)
    ds = max(2, even_up(dvd - dv)) if multiplier_degree is None else int(multiplier_degree)
    if ds < 2 or ds % 2:
        raise ArgumentError(f"multiplier_degree: must be even and >= 2, got {ds}")
    scale = max(abs(v) for v in Vdp.values())
    delta = float(check_scalar("delta_rel", delta_rel, nonnegative=True)) * scale
    top = max(dvd, ds + dv)
    negV = {k: -v for k, v in Vp.items()}
    sos_terms = [("s1", negV, {(0,) * n: 1.0}, basis(n, 1, ds // 2))]
    if radius is not None:
        ds2 = max(ds, even_up(dvd - 2))
        sos_terms.append(("s2", ball_poly(n, radius, ball_matrix), {}, basis(n, 1, ds2 // 2)))
        top = max(top, ds2 + 2)
    ident = Identity("rate", n, {k: -v for k, v in Vdp.items()}, {},
                     basis(n, 1, (top + 1) // 2), sos_terms,
                     [("alpha", Vp, np.zeros((1, n), dtype=np.int64))])
    prog = SOSProgram([ident], delta=delta, objective=(0, 0))
    st, secs = prog.solve(c, solver)
    cert = finish_certificate(prog, c, st, secs, solver=solver, eps=0.0, radius=radius)
    alpha = float(cert.free["alpha"][1][0]) if cert.status == "verified" else math.nan
    msg = (f"dV/dt <= -{alpha:.6g} V certified on {{V <= {c:.6g}}}" if cert.status ==
           "verified" else f"no rate certified on {{V <= {c:.6g}}}: {cert.message}")
    return RateCertificate(alpha=alpha, level=c, status=cert.status, certificate=cert,
                           message=msg)


@dataclass(frozen=True)
class MeasuredRate:
    """Decay of V measured along simulated trajectories of the polynomial closed loop.

    Attributes
    ----------
    rates : ndarray (K,)
        Per initial state, ``min over t in (0, t_final] of -ln(V(x(t))/V(x(0))) / t``.
    minimum : float
        min of ``rates``.
    initial_states : ndarray (K, n)
    t_final : float
    linear_rate : float
        ``-2 max Re lambda(A)``: the asymptotic decay rate of a quadratic V near 0.
    """

    rates: NDArray[np.float64]
    minimum: float
    initial_states: NDArray[np.float64]
    t_final: float
    linear_rate: float


def measured_rate(V: Series, f: Series, X0: ArrayLike, *, t_final: float = 5.0,
                  n_times: int = 200, rtol: float = 1e-9, atol: float = 1e-12) -> MeasuredRate:
    """Simulate ``x' = f(x)`` from each row of X0 and measure the decay of V (module doc)."""
    X0a = np.atleast_2d(np.asarray(X0, dtype=float))
    n = f.nvars
    if X0a.shape[1] != n:
        raise ArgumentError(f"X0: expected shape (K, {n}), got {X0a.shape}")
    T = float(check_scalar("t_final", t_final, positive=True))
    fmap = PolyMap(*f.to_monomials())
    vmap = PolyMap(*V.to_monomials())
    ts = np.linspace(T / n_times, T, n_times)
    rates = []
    for x0 in X0a:
        sol = solve_ivp(lambda _t, x: fmap(x), (0.0, T), x0, t_eval=ts, rtol=rtol, atol=atol,
                        method="DOP853")
        if sol.status != 0:
            rates.append(-math.inf)
            continue
        v0 = float(vmap(x0)[0])
        v = vmap.batch(sol.y.T)[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = -np.log(np.maximum(v, 1e-300) / v0) / ts
        rates.append(float(np.min(r)))
    A = f.block(1).T
    lin = float(-2 * np.max(np.linalg.eigvals(A).real))
    ra = np.array(rates)
    return MeasuredRate(rates=ra, minimum=float(ra.min()), initial_states=X0a, t_final=T,
                        linear_rate=lin)
