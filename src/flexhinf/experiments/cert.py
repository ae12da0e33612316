"""Extension (thesis Ch. 8 future work): certified domains of attraction and decay rates.

Three cases side by side, each with the exact or empirical region, the quadratic Lyapunov
estimate (Zubov order 2), Zubov estimates of increasing order and certified sets:

* ``ex45`` -- example 4.5 with the linear controller u = -x and the worst-case disturbance
  w = x atan(x) / gamma^2 of the storage V = x^2: ``x' = -x (1 - atan(x)^2 / gamma^2)``, whose
  domain of attraction is exactly |x| < tan(gamma) (the same closed form as the domain of
  validity of 4.5, see :mod:`flexhinf.experiments.ch4`).  The loop is not polynomial: the
  Zubov series use its Taylor polynomial, the estimates and the certificate the exact f;
  the certificate is the grid + Lipschitz one of :mod:`flexhinf.analysis.certified` with a
  rigorous Lipschitz bound (SOS needs a polynomial loop).
* ``ch5`` -- the third-order Ch. 5 regulator on the one-mode design model (5 states with the
  integrator), polynomial closed loop ``f(x, u*(x), 0)`` to degree 3, shown on the slice
  (e, p_theta); SOS certificates of V_2 (and of V_4 with a ball in the full run), the
  certified decay rate, the empirical region on the slice by simulation of the same loop.
* ``ch7`` -- the third-order Ch. 7 regulator (i = 4, 9 states), design-model polynomial loop
  with v = 0, slice (e, theta_r_dot); SOS certificate of V_2.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from ..analysis.certified import certified_sublevel
from ..analysis.rates import certified_rate, measured_rate
from ..analysis.sos import largest_level
from ..analysis.zubov import PolynomialLoop, polynomial_loop, zubov_estimate, zubov_series
from ..examples.scalar import ScalarExample
from ..hji.solver import compose_dynamics
from ..series import PolyMap
from . import steps
from .base import ChapterResult, Claim, FigureOut, RunContext

EXT = "Extension (thesis Ch. 8, future work; not in the thesis): "
GAMMA45 = 1.0


# ------------------------------------------------------------------ example 4.5
def _bound_abs_poly(coeffs: ArrayLike, R: float) -> float:
    """sup_{|x| <= R} |sum_k c_k x^k| <= sum_k |c_k| R^k."""
    return float(sum(abs(c) * R**k for k, c in enumerate(np.asarray(coeffs, dtype=float))))


def ex45(orders: tuple[int, ...], n_cert: int) -> dict[str, Any]:
    """Zubov estimates and certified intervals for example 4.5 (module doc)."""
    g = GAMMA45
    x = sp.Symbol("x", real=True)
    f_expr = [-x * (1 - sp.atan(x) ** 2 / g**2)]
    exact = ScalarExample(gamma=g).exact_domain()
    R = 2.0
    a_R = math.atan(R)
    # certified function: g(x) = (V_N'(x) / x) (f(x) / x), negative iff dV_N/dt < 0 (x != 0);
    # h(x) = f(x)/x = -(1 - atan(x)^2/gamma^2): |h| <= 1 + atan(R)^2/gamma^2 and
    # |h'| = 2 atan(x) / (gamma^2 (1 + x^2)) <= 2 atan(R)/gamma^2 on [-R, R]
    h_max = 1 + a_R**2 / g**2
    hp_max = 2 * a_R / g**2
    rows = []
    for tr in ("exponential", "rational"):
        for N in orders:
            loop = polynomial_loop(f_expr, symbols=[x], taylor_order=max(N - 1, 1))
            zs = zubov_series(loop, N, transform=tr)
            est = zubov_estimate(loop, zs, radius=3.0, n_radial=6000)
            c = np.zeros(N + 1)
            e, co = zs.value.to_monomials()
            c[e[:, 0]] = co[:, 0]
            # V_N'(x)/x (V_N' has no constant)
            q1 = np.asarray(np.polynomial.polynomial.polyder(c)[1:], dtype=np.float64)
            q1p = np.polynomial.polynomial.polyder(q1)
            lip = _bound_abs_poly(q1p, R) * h_max + _bound_abs_poly(q1, R) * hp_max
            vmap = zs.value_map()

            def V(X: NDArray[np.float64], vmap: PolyMap = vmap) -> NDArray[np.float64]:
                return vmap.batch(X)[:, 0]

            def G(X: NDArray[np.float64], q1: NDArray[np.float64] = q1) -> NDArray[np.float64]:
                x_ = X[:, 0]
                return (np.polynomial.polynomial.polyval(x_, q1)
                        * -(1 - np.arctan(x_) ** 2 / g**2))

            cert = certified_sublevel(V, G, box=[(-R, R)], n_per_dim=n_cert, lipschitz=lip,
                                      r_exclude=0.0)
            # the certified interval {V <= level}: where the running V from 0 stays below it
            xs = np.linspace(0, R, 20001)
            lo_hi = []
            for s in (1.0, -1.0):
                v = np.maximum.accumulate(V(s * xs[:, None]))
                k = int(np.argmax(v > cert.level)) if np.any(v > cert.level) else len(xs) - 1
                lo_hi.append(float(xs[max(k - 1, 0)]))
            rows.append({"transform": tr, "order": N, "status": zs.status,
                         "relative_residual": zs.relative_residual,
                         "estimate": [float(est.extents[0]), float(est.extents[1])],
                         "level": est.level, "w_level": est.w_level,
                         "certified": lo_hi, "certified_level": cert.level,
                         "lipschitz": lip, "grid_step": cert.grid_step,
                         "limited_by": cert.limited_by,
                         "curve_x": np.linspace(-1.6, 1.6, 161).tolist(),
                         "curve_w": [zs.w_level(float(v)) for v in
                                     V(np.linspace(-1.6, 1.6, 161)[:, None])]})
    return {"gamma": g, "exact": exact, "rows": rows, "grid_step": 3.0 / 6000}


# ------------------------------------------------------------------ regulator loops
def _loop_of(cfg: dict[str, Any], degree: int) -> tuple[PolynomialLoop, tuple[str, ...]]:
    reg = steps.regulator(cfg)
    prob = reg.extras["problem"]
    f = compose_dynamics(prob, reg.hji.control, None, degree)
    return polynomial_loop(f, names=prob.state_names), tuple(prob.state_names)


def _simulate_grid(loop: PolynomialLoop, X0: NDArray[np.float64], T: float) -> NDArray[np.float64]:
    """Converged (True) / not, by fixed-step RK4 on the whole batch (polynomial loop).

    dt = min(0.02, 0.25 / max |lambda(A)|); a trajectory is stopped as diverged once
    |x| > 1e3 or it is not finite; converged if |x(T)| < 1e-3 max(1, |x0|)."""
    fmap = PolyMap(*loop.field.to_monomials())
    lam = float(np.max(np.abs(np.linalg.eigvals(loop.A))))
    dt = min(0.02, 0.25 / lam)
    steps_ = int(math.ceil(T / dt))
    X = X0.copy()
    alive = np.ones(len(X), dtype=bool)
    for _ in range(steps_):
        Y = X[alive]
        k1 = fmap.batch(Y)
        k2 = fmap.batch(Y + 0.5 * dt * k1)
        k3 = fmap.batch(Y + 0.5 * dt * k2)
        k4 = fmap.batch(Y + dt * k3)
        Y = Y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        X[alive] = Y
        bad = ~np.isfinite(Y).all(axis=1) | (np.linalg.norm(Y, axis=1) > 1e3)
        idx = np.flatnonzero(alive)
        alive[idx[bad]] = False
        if not alive.any():
            break
    norm0 = np.maximum(1.0, np.linalg.norm(X0, axis=1))
    return alive & (np.linalg.norm(X, axis=1) < 1e-3 * norm0)


def regulator_case(cfg: dict[str, Any], *, slice_idx: tuple[int, int], zubov_orders: tuple,
                   n_grid: int, n_dirs: int, sos_rtol: float | None, sos_quartic: bool,
                   rate: bool, T: float) -> dict[str, Any]:
    """Empirical slice region, Zubov estimates and SOS certificates for one regulator loop."""
    loop, names = _loop_of(cfg, 3)
    n = loop.n
    out: dict[str, Any] = {"names": list(names), "slice": list(slice_idx), "n": n,
                           "eigs_max_re": float(np.max(np.linalg.eigvals(loop.A).real))}
    zs2 = zubov_series(loop, 2)
    # Zubov estimates (sampled, full state space), exponential transform
    zub = []
    for N in zubov_orders:
        zs = zubov_series(loop, N)
        est = zubov_estimate(loop, zs, radius=8.0, n_dirs=n_dirs, n_radial=300)
        zub.append({"order": N, "level": est.level, "w_level": est.w_level,
                    "limited_by": est.limited_by, "residual": zs.relative_residual,
                    "value": zs.value.to_monomials()[1][:, 0].tolist(),
                    "exps": zs.value.to_monomials()[0].tolist()})
    out["zubov"] = zub
    # SOS certificate of V_2 (quadratic: no ball needed)
    lv = zub[0]["level"]
    sos: list[dict[str, Any]] = []  # JSON records (cached)
    cert2 = None
    if sos_rtol is not None:
        # a sampled point with dV/dt >= 0 at V_2 just above lv bounds every certifiable level,
        # so the bisection starts at c_max = 1.05 lv when the sampling was limited by dV/dt
        top = 1.05 * lv if zub[0]["limited_by"] == "dV/dt >= 0" else 2.0 * lv
        cert2 = largest_level(zs2.value, loop.field, c_max=top, rtol=sos_rtol)
        sos.append({"order": 2, "level": cert2.level, "upper": cert2.upper,
                    "status": cert2.status,
                    "margin": None if cert2.certificate is None else cert2.certificate.margin,
                    "residual": (None if cert2.certificate is None
                                 else cert2.certificate.residual),
                    "iterations": cert2.iterations, "seconds": cert2.seconds,
                    "message": cert2.message})
    if sos_quartic and len(zubov_orders) > 1:
        zs4 = zubov_series(loop, 4)
        P4 = zs4.P
        l4 = next(z["level"] for z in zub if z["order"] == 4)
        R = math.sqrt(1.5 * l4)
        c4 = largest_level(zs4.value, loop.field, c_max=1.5 * l4, rtol=2e-2, radius=R,
                           ball_matrix=zs4.P)
        sos.append({"order": 4, "level": c4.level, "upper": c4.upper, "status": c4.status,
                    "margin": None if c4.certificate is None else c4.certificate.margin,
                    "residual": None if c4.certificate is None else c4.certificate.residual,
                    "iterations": c4.iterations, "seconds": c4.seconds, "radius": R,
                    "message": c4.message})
    out["sos"] = sos
    # the slice: empirical region and the sets on it
    i, j = slice_idx
    # the slice extends to 6 x the quadratic estimate's extent along each axis, so that the
    # empirical boundary shows (where the polynomial loop diverges)
    span = [6.0 * math.sqrt(lv) / math.sqrt(zs2.P[k, k]) for k in (i, j)]
    ax_i = np.linspace(-span[0], span[0], n_grid)
    ax_j = np.linspace(-span[1], span[1], n_grid)
    G1, G2 = np.meshgrid(ax_i, ax_j, indexing="ij")
    X0 = np.zeros((G1.size, n))
    X0[:, i] = G1.ravel()
    X0[:, j] = G2.ravel()
    conv = _simulate_grid(loop, X0, T)
    out["grid"] = {"ax_i": ax_i.tolist(), "ax_j": ax_j.tolist(),
                   "converged": conv.reshape(G1.shape).astype(int).tolist()}
    fields = {}
    for z in zub:
        pm = PolyMap(np.array(z["exps"], dtype=np.int64), np.array(z["value"])[:, None])
        fields[f"zubov{z['order']}"] = pm.batch(X0)[:, 0].reshape(G1.shape).tolist()
    out["fields"] = fields
    # containment of each certified set (on the slice grid) in the empirical region
    v2 = np.array(fields[f"zubov{zub[0]['order']}"])
    inside = []
    for s in sos:
        vv = v2 if s["order"] == 2 else np.array(fields["zubov4"])
        mask = vv <= s["level"]
        if s["order"] == 4:
            q = np.einsum("pi,ij,pj->p", X0, P4, X0).reshape(G1.shape)
            mask &= q <= s["radius"] ** 2
        inside.append(bool(np.all(conv.reshape(G1.shape)[mask])))
        s["points_on_slice"] = int(mask.sum())
    out["certified_inside_empirical"] = inside
    for z in zub:
        mask = np.array(fields[f"zubov{z['order']}"]) < z["level"]
        z["inside_empirical"] = bool(np.all(conv.reshape(G1.shape)[mask]))
        z["points_on_slice"] = int(mask.sum())
    out["empirical_points"] = int(conv.sum())
    if rate and cert2 is not None and cert2.status == "ok":
        rc = certified_rate(zs2.value, loop.field, cert2.level)
        # initial states on the boundary {V_2 = level}: random directions (seed 0)
        rng = np.random.default_rng(0)
        D = rng.standard_normal((8, n))
        q = np.einsum("pi,ij,pj->p", D, zs2.P, D)
        X = D * np.sqrt(cert2.level / q)[:, None]
        m = measured_rate(zs2.value, loop.field, X, t_final=4.0, rtol=1e-8, atol=1e-11)
        out["rate"] = {"alpha": rc.alpha, "status": rc.status, "measured_min": m.minimum,
                       "linear_rate": m.linear_rate, "n_trajectories": len(X),
                       "message": rc.message}
    return out


# ------------------------------------------------------------------ run
def run(ctx: RunContext) -> ChapterResult:
    """Claims cert.* (an extension) and one figure per case."""
    import matplotlib.pyplot as plt

    res = ChapterResult(chapter="cert",
                        title="Extension: certified domains of attraction and decay rates "
                              "(Zubov series, SOS certificates; thesis Ch. 8 future work)")
    orders45 = ctx.resolution((2, 4, 8), (2, 4, 6, 8, 12), (2, 4, 6, 8, 12, 16))
    n_cert = ctx.resolution(4001, 20001, 40001)
    ctx.progress("cert: example 4.5")
    d45 = ctx.cached({"cert": "ex45", "orders": list(orders45), "n": n_cert, "v": 1},
                     lambda: ex45(orders45, n_cert))
    exact = d45["exact"]
    rows = d45["rows"]
    step = d45["grid_step"] * math.sqrt(2.0) * 2
    est_ok = all(max(r["estimate"]) < exact and min(r["estimate"]) > exact - step
                 for r in rows)
    res.claims.append(Claim(
        id="cert.ex45.zubov", thesis=EXT + "Zubov estimates of the domain of attraction of "
        "example 4.5's worst-case loop x' = -x(1 - atan(x)^2) approach the exact |x| < tan 1",
        measured=", ".join(f"{r['transform'][:3]} N={r['order']}: {min(r['estimate']):.4f}"
                           for r in rows), unit="|x| <",
        holds=est_ok,
        how=("Zubov series (exponential V = -ln(1-W) and rational V = W/(1-W)) of degree N "
             "by the series engine from the Taylor polynomial of f, estimate by sampling "
             f"(6000 points on |x| <= 3, exact f); holds if every estimate is below tan 1 = "
             f"{exact:.5f} and within two grid steps ({step:.2g}) of it.  In one dimension "
             "every increasing V gives the exact interval, so all orders reach it; what "
             "grows with N is the accuracy of W_N (figure)"), figure="fig_cert_ex45"))
    cert_ok = all(max(r["certified"]) < exact for r in rows)
    res.claims.append(Claim(
        id="cert.ex45.certified", thesis=EXT + "certified sublevel sets of the Zubov V_N lie "
        "inside the exact domain of attraction of example 4.5",
        measured=", ".join(f"{r['transform'][:3]} N={r['order']}: "
                           f"[{-r['certified'][1]:.3f}, {r['certified'][0]:.3f}]"
                           for r in rows), unit="certified interval",
        holds=cert_ok,
        how=(f"grid + Lipschitz certificate (flexhinf.analysis.certified) of "
             f"g = (V_N'/x)(f/x) < 0 (equivalent to dV_N/dt < 0 for x != 0) with the exact f "
             f"on [-2, 2], {n_cert} points, rigorous Lipschitz bound of g from the "
             "coefficients of V_N and bounds of f/x and its derivative; holds if every "
             "certified interval lies inside |x| < tan 1"),
        figure="fig_cert_ex45"))
    res.figures.append(_fig45(plt, d45))

    # regulator loops
    fast = ctx.mode == "fast"
    n_grid = ctx.resolution(21, 41, 61)
    # (config, slice, Zubov orders, SOS bisection rtol of V_2 (None: skipped), quartic, rate)
    cases = {
        "ch5": (steps.config(chapter="ch5", order=3, gamma=10.0, weight=5.0, sim_modes=1),
                (0, 2), ctx.resolution((2, 4), (2, 4, 6), (2, 4, 6, 8)), 1e-2,
                ctx.mode == "full", True),
        "ch7": (steps.config(chapter="ch7", order=3, gamma=0.0, weight=5.0, i=4, sim_modes=6,
                             perturbation=0.0),
                (0, 1), ctx.resolution((2,), (2, 4), (2, 4, 6)),
                None if fast else 1e-1, False, False),
    }
    for key, (cfg, sl, zo, srt, quartic, rate) in cases.items():
        ctx.progress(f"cert: {key} regulator loop")

        def case(cfg: dict[str, Any] = cfg, sl: tuple[int, int] = sl, zo: tuple[int, ...] = zo,
                 srt: float | None = srt, quartic: bool = quartic,
                 rate: bool = rate) -> dict[str, Any]:
            return regulator_case(cfg, slice_idx=sl, zubov_orders=zo, n_grid=n_grid,
                                  n_dirs=ctx.resolution(300, 600, 3000), sos_rtol=srt,
                                  sos_quartic=quartic, rate=rate, T=10.0)

        d = ctx.cached({"cert": key, "cfg": cfg, "sl": list(sl), "zo": list(zo),
                        "n": n_grid, "s": srt, "q": quartic, "r": rate, "v": 3}, case)
        names = d["names"]
        sos = d["sos"]
        ok = all(s["status"] == "ok" and (s["margin"] or 0) > 0 for s in sos)
        res.claims.append(Claim(
            id=f"cert.{key}.sos", thesis=EXT + f"SOS-certified sublevel sets of the {key} "
            "third-order regulator's polynomial closed loop, verified a posteriori, lie inside "
            "the empirical region", measured=", ".join(
                f"V_{s['order']}: c = {s['level']:.4g} (margin {s['margin'] or float('nan'):.2g}"
                f", {s['seconds']:.1f} s)" for s in sos) if sos else None, unit="level",
            holds=bool(ok and all(d["certified_inside_empirical"])) if sos else None,
            how=(f"{d['n']}-state design-model loop f(x, u*(x), 0) to degree 3; Gram-matrix "
                 "SOS (flexhinf.analysis.sos, Clarabel) with bisection (1 % Ch. 5, 10 % Ch. 7), "
                 "a posteriori "
                 "check lambda_min(G) > ||E||_F; empirical region: fixed-step RK4 of the same "
                 f"loop from a {n_grid}x{n_grid} grid on the slice ({names[sl[0]]}, "
                 f"{names[sl[1]]}), converged if |x(10 s)| < 1e-3; holds if every certificate "
                 "is verified and every slice grid point inside a certified set converged"
                 + ("" if sos else "; not run in --fast (one SDP of this size takes "
                    "~20 s on a loaded 2-core machine)")),
            figure=f"fig_cert_{key}"))
        zub = d["zubov"]
        res.claims.append(Claim(
            id=f"cert.{key}.zubov", thesis=EXT + f"Zubov estimates of increasing order for "
            f"the {key} loop grow and stay inside the empirical region (slice)",
            measured=", ".join(f"N={z['order']}: {z['points_on_slice']} pts" for z in zub)
            + f" (empirical: {d['empirical_points']} of {n_grid**2})", unit="slice grid points",
            holds=bool(all(z["inside_empirical"] for z in zub)),
            how=("exponential Zubov series V_N, sampled level (rays in the full state space, "
                 "not a certificate); measured: slice grid points inside {V_N < c_N}; holds if "
                 "all of them converged in simulation"), figure=f"fig_cert_{key}"))
        if "rate" in d:
            r = d["rate"]
            res.claims.append(Claim(
                id=f"cert.{key}.rate", thesis=EXT + "the SOS-certified decay rate of V_2 on the "
                "certified set is a lower bound of the decay measured in simulation",
                measured=round(r["alpha"], 4), unit="1/s",
                holds=bool(r["status"] == "verified" and 0 < r["alpha"] <= r["measured_min"]),
                how=(f"max alpha with -dV/dt - alpha V - s(c - V) SOS (verified a posteriori); "
                     f"measured: min over {r['n_trajectories']} trajectories from {{V_2 = c}} "
                     f"(solve_ivp) of min_t -ln(V(t)/V(0))/t = {r['measured_min']:.4f}; "
                     f"linearisation -2 max Re lambda = {r['linear_rate']:.4f}; holds if "
                     "0 < alpha <= measured"), figure=None))
        res.figures.append(_fig_slice(plt, key, d))
    res.notes = (
        "Extension beyond the thesis (Ch. 8 names Zubov's equation and Gronwall-Bellman rates "
        "as future work).  Example 4.5 is one-dimensional, so any increasing Lyapunov "
        "function reaches the exact interval and the Zubov order only improves W_N itself; "
        "its Taylor series converges only on |x| < 1 (atan is singular at +-i).  The HJI "
        "storage V of the regulators is not a strict Lyapunov function of the w = 0 loop "
        "(dV/dt is only negative semidefinite to second order), so the certificates use "
        "Zubov's V_N (phi = |x|^2), which is.  See docs/certified.md.")
    return res


def _fig45(plt: Any, d: dict[str, Any]) -> FigureOut:
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for r in d["rows"]:
        if r["transform"] == "exponential":
            a1.plot(r["curve_x"], r["curve_w"], label=f"W_N, N = {r['order']}")
    a1.axvline(d["exact"], color="k", ls="--", label="exact boundary tan 1")
    a1.axvline(-d["exact"], color="k", ls="--")
    a1.set_ylim(-0.05, 1.05)
    a1.set_xlabel("x")
    a1.set_ylabel("W_N = 1 - exp(-V_N)")
    a1.set_title("Zubov W_N (exponential transform), example 4.5")
    a1.legend(fontsize=7)
    labels, est, cer = [], [], []
    for r in d["rows"]:
        labels.append(f"{r['transform'][:3]} {r['order']}")
        est.append(min(r["estimate"]))
        cer.append(min(r["certified"]))
    x = np.arange(len(labels))
    a2.bar(x - 0.2, est, 0.4, label="Zubov estimate (sampled)")
    a2.bar(x + 0.2, cer, 0.4, label="certified (grid + Lipschitz)")
    a2.axhline(d["exact"], color="k", ls="--", label="exact tan 1")
    a2.set_xticks(x, labels, rotation=45, fontsize=7)
    a2.set_ylabel("half-width |x| <")
    a2.legend(fontsize=7)
    fig.tight_layout()
    return FigureOut(name="fig_cert_ex45", figure=fig,
                     caption="Example 4.5 worst-case loop: Zubov W_N of "
                     "increasing order and the estimated / certified intervals vs the exact "
                     "domain of attraction (extension).")


def _fig_slice(plt: Any, key: str, d: dict[str, Any]) -> FigureOut:
    ai, aj = np.array(d["grid"]["ax_i"]), np.array(d["grid"]["ax_j"])
    conv = np.array(d["grid"]["converged"])
    G1, G2 = np.meshgrid(ai, aj, indexing="ij")
    fig, ax = plt.subplots(figsize=(6.5, 5))
    ax.contourf(G1, G2, conv, levels=[0.5, 1.5], colors=["#cfe8cf"])
    ax.plot([], [], color="#cfe8cf", lw=8, label="empirical (simulated, converged)")
    cols = plt.cm.viridis(np.linspace(0, 0.9, len(d["zubov"])))
    for z, col in zip(d["zubov"], cols):
        F = np.array(d["fields"][f"zubov{z['order']}"])
        ax.contour(G1, G2, F, levels=[z["level"]], colors=[col], linestyles="--")
        ax.plot([], [], color=col, ls="--", label=f"Zubov N = {z['order']} (sampled)"
                + (" = Lyapunov" if z["order"] == 2 else ""))
    for s in d["sos"]:
        F = np.array(d["fields"][f"zubov{s['order']}"])
        if s["level"] > 0:
            ax.contour(G1, G2, F, levels=[s["level"]], colors=["r"],
                       linestyles="-" if s["order"] == 2 else "-.")
            ax.plot([], [], color="r", ls="-" if s["order"] == 2 else "-.",
                    label=f"SOS-certified V_{s['order']}")
    names = d["names"]
    ax.set_xlabel(names[d["slice"][0]])
    ax.set_ylabel(names[d["slice"][1]])
    ax.set_title(f"{key}: regions on a 2-D slice (other states 0)")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return FigureOut(name=f"fig_cert_{key}", figure=fig,
                     caption=f"{key} third-order regulator, design-model "
                     "polynomial closed loop: empirical region, Zubov estimates and "
                     "SOS-certified sets on a slice (extension).")
