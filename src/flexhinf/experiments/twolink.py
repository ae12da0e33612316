"""Extension (issue 16): a planar two-link flexible arm, not a thesis claim.

* the De Luca-Siciliano (1991) two-link benchmark: clamped-mass frequencies vs the paper;
* coupled frequencies of the linearised arm vs the elbow angle (the model is
  configuration-dependent);
* the multi-output Theorem 6.3 regulator for joint set-points
  (:mod:`flexhinf.linear.joint_regulator`), designed at theta = 0 on the per-link split with
  one plant mode per link, driving the nonlinear arm (2 + 2 modes, joint friction and
  structural damping added to the benchmark's data): a step response and a map of settled
  set-points over (theta_1, theta_2);
* the mode selection 6.5.1 generalised to plant modes per link
  (:mod:`flexhinf.linear.multilink_mode_selection`): the n = 1 check against the thesis's 3
  plant modes and the two-link choice;
* the joint HJI regulator (:mod:`flexhinf.hji.multilink_regulators`, order 3) vs its linear
  part: maximum stable step along rays of the (theta_1, theta_2) set-point plane
  (bisection on the amplitude; a value at the scan limit is a lower bound).

Claim ids start with ``twolink.``; every ``how`` says EXTENSION.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .base import ChapterResult, Claim, FigureOut, RunContext

#: De Luca & Siciliano (1991) Sec. V clamped-mass eigenfrequencies [Hz], printed to 0.01 Hz
PAPER_HZ = ((0.48, 1.80), (2.18, 15.91))
#: settling criterion of the step runs: last 2 s within this fraction of the step (or 0.02 rad)
SETTLE_FRACTION = 0.05
HORIZON = 10.0


def _arm(modes: tuple[int, int]):
    from ..models.multilink import MultiLinkModel
    from ..models.multilink_params import LinkSpec, MultiLinkParameters, de_luca_siciliano_1991
    from ..params import DampingSpec

    p = de_luca_siciliano_1991()
    links = tuple(LinkSpec(**{**lk.__dict__, "hub_viscous_friction": 0.2,
                              "coulomb_amplitude": 0.1, "modes": k})
                  for lk, k in zip(p.links, modes, strict=True))
    return MultiLinkModel.from_params(MultiLinkParameters(
        links=links, payload_mass=p.payload_mass, payload_inertia=p.payload_inertia,
        damping=DampingSpec(coefficient=0.05)))


def _design():
    from ..linear.joint_regulator import joint_regulator
    from ..linear.riccati import optimal_gamma
    from ..models.multilink_modal import split_per_link

    arm = _arm((2, 2))
    s = split_per_link(arm, [0.0, 0.0], (1, 1))
    g = optimal_gamma(s.A_x, s.B_x, s.A_xv, 5.0 * s.C_x).gamma_opt
    reg = joint_regulator(s.A_x, s.A_xv, s.B_x, s.C_x, gamma=1.5 * g, weight=25.0)
    return arm, s, reg


def _one_link_thesis_arm(modes: int):
    """The thesis arm (Table A.1, flexhinf.models.default_arm) written as a one-link arm."""
    from ..models import default_arm
    from ..models.multilink import MultiLinkModel
    from ..models.multilink_params import LinkSpec, MultiLinkParameters

    p = default_arm(modes).params
    lk = LinkSpec(length=p.length, mass_per_length=p.mass_per_length,
                  flexural_rigidity=p.flexural_rigidity, hub_inertia=p.hub_inertia,
                  modes=modes, hub_viscous_friction=p.hub_viscous_friction,
                  coulomb_amplitude=p.coulomb_amplitude, coulomb_slope=p.coulomb_slope)
    return MultiLinkModel.from_params(MultiLinkParameters(
        links=(lk,), payload_mass=p.payload_mass, payload_inertia=p.payload_inertia,
        damping=p.damping))


def _mode_selection(ctx: RunContext) -> tuple[list[Claim], FigureOut]:
    """6.5.1 generalised to plant modes per link: the n = 1 check and the two-link choice."""
    import matplotlib.pyplot as plt

    from ..linear.multilink_mode_selection import select_modes_per_link

    ctx.progress("twolink: mode selection per link")
    one = select_modes_per_link(_one_link_thesis_arm(6))
    modes = ctx.resolution((2, 2), (3, 3), (4, 4))
    two = select_modes_per_link(_arm(modes))
    claims = [Claim(
        id="twolink.mode_selection.one_link",
        thesis="6.5.1: 3 plant modes for the 6-mode arm (i = 4)",
        measured=int(one.plant_modes[0]), unit="plant modes",
        holds=one.plant_modes == (3,),
        how=("EXTENSION beyond the thesis (the generalised procedure, "
             "flexhinf.linear.multilink_mode_selection, general reading) applied to the thesis "
             "arm (Table A.1, 6 modes) written as a one-link [[link]] arm; holds if it "
             f"chooses the thesis's 3 plant modes. {one.message}"),
        figure="twolink_mode_selection"),
        Claim(
        id="twolink.mode_selection.two_link",
        thesis="(not in the thesis) plant modes per link of the two-link arm (Ch. 8)",
        measured=str(list(two.plant_modes)), unit="plant modes per link", holds=None,
        how=("EXTENSION beyond the thesis, no statement to check (holds = None). The "
             "generalised 6.5.1 (per-link gamma_v by the general (6.15) bound, joint Step 5 "
             "with each link's unmodeled dynamics scaled by its gamma_v) on the two-link arm "
             f"of twolink.step.linear with {list(modes)} modes, linearised at theta = 0. "
             + two.message),
        figure="twolink_mode_selection")]
    fig, ax = plt.subplots(figsize=(4.5, 4))
    grid = np.full((modes[1] + 1, modes[0] + 1), np.nan)
    for r in two.rows:
        grid[r.plant_modes[1], r.plant_modes[0]] = 1.0 if r.feasible else 0.0
    ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0, vmax=1)
    ax.plot([two.plant_modes[0]], [two.plant_modes[1]], "k*", ms=14, label="chosen")
    ax.set_xticks(range(modes[0] + 1))
    ax.set_yticks(range(modes[1] + 1))
    ax.set_xlabel("plant modes of link 1")
    ax.set_ylabel("plant modes of link 2")
    ax.set_title("generalised 6.5.1: Step 5 passes (green)")
    ax.legend(fontsize=8)
    return claims, FigureOut(name="twolink_mode_selection", figure=fig,
                             caption="Mode selection 6.5.1 generalised to plant modes per link: "
                             "which "
                             "(link 1, link 2) plant-mode vectors pass the joint Step 5 test "
                             "(extension).")


@dataclass(frozen=True)
class _Blowup:
    """Terminal event of solve_ivp: a joint angle reaches ``limit`` rad (the run diverged)."""

    limit: float
    n_links: int
    terminal: bool = True

    def __call__(self, t: float, z: NDArray[np.float64]) -> float:
        return self.limit - float(np.max(np.abs(z[:self.n_links])))


def _step(arm, s, reg, ref: tuple[float, float], *, keep: bool = False) -> dict[str, Any]:
    from scipy.integrate import solve_ivp

    n = arm.n
    qref = np.zeros(n)
    qref[:2] = ref
    xr = s.T_x @ qref
    nxi = reg.Ac.shape[0]
    tip_rows = [arm.delta_slice(i) for i in range(2)]
    L = [lk.length for lk in arm.params.links]

    def f(t: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
        x = z[:n]
        e = s.T_x @ x - xr
        u = reg.Dc @ e + reg.Cc @ z[n:]
        return np.concatenate([arm.rhs(x, u), reg.Bc @ e])

    t_out = np.linspace(0.0, HORIZON, 501)
    sol = solve_ivp(f, (0.0, HORIZON), np.zeros(n + nxi), method="LSODA", rtol=1e-6,
                    atol=1e-8, t_eval=t_out)
    th = sol.y[:2]
    phi = [arm.links[i].modes.phi_tip for i in range(2)]
    defl = np.max([np.max(np.abs(phi[i] @ sol.y[tip_rows[i]])) / L[i] for i in range(2)])
    ok = sol.status == 0 and np.all(np.isfinite(sol.y))
    tail = sol.t >= HORIZON - 2.0
    err = float(np.max(np.abs(th[:, tail] - np.array(ref)[:, None]))) if ok else math.inf
    tol = max(0.02, SETTLE_FRACTION * float(np.max(np.abs(ref))))
    out = {"status": "ok" if ok else "integration_failed", "error": err,
           "settled": bool(ok and err <= tol), "peak_deflection": float(defl)}
    if keep:
        out.update(t=sol.t.tolist(), theta=th.tolist())
    return out


def _hji_design(order: int):
    import warnings

    from ..hji.multilink_regulators import joint_hji_regulator
    from ..models.multilink import MultiLinkModel

    design = _arm((1, 1))
    design = MultiLinkModel.from_params(design.params, friction=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return design, joint_hji_regulator(design, order=order)


def _poly_step(arm, design, reg, order: int, ref: tuple[float, float]) -> dict[str, Any]:
    """The nonlinear arm (2 + 2 modes, friction) under the polynomial HJI law truncated to
    ``order``, fed the design coordinates (first mode of each link) and joint integrators."""
    from scipy.integrate import solve_ivp

    ctrl = reg.control if order >= reg.order else reg.hji.control_map(order)
    n, nl = arm.n, 2
    nqd = design.nq
    # design state [theta, delta_11, delta_21, rates] from the simulation state
    idx = [0, 1, arm.delta_slice(0).start, arm.delta_slice(1).start]
    pick = np.array(idx + [arm.nq + i for i in idx])
    xr = np.zeros(2 * nqd)
    xr[:2] = ref
    tip_rows = [arm.delta_slice(i) for i in range(2)]
    L = [lk.length for lk in arm.params.links]
    cap = 50.0  # N m: a run asking more is counted as not settled

    nd = pick.size
    sd = np.empty(nd + nl)
    refa = np.asarray(ref, dtype=float)
    out = np.empty(n + nl)

    def f(t: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
        x = z[:n]
        np.subtract(x[pick], xr, out=sd[:nd])
        sd[nd:] = z[n:]
        u = np.asarray(ctrl(sd), dtype=float)
        if not np.abs(u).max() <= cap:  # also catches nan
            u = np.clip(np.nan_to_num(u), -cap, cap)
        out[:n] = arm.rhs(x, u)
        np.subtract(x[:nl], refa, out=out[n:])
        return out.copy()

    blow = _Blowup(limit=20.0, n_links=nl)

    t_out = np.linspace(0.0, HORIZON, 501)
    sol = solve_ivp(f, (0.0, HORIZON), np.zeros(n + nl), method="LSODA", rtol=1e-6,
                    atol=1e-8, t_eval=t_out, events=blow)
    ok = sol.status == 0 and sol.t[-1] >= HORIZON - 1e-9 and np.all(np.isfinite(sol.y))
    th = sol.y[:2]
    phi = [arm.links[i].modes.phi_tip for i in range(2)]
    defl = float(np.max([np.max(np.abs(phi[i] @ sol.y[tip_rows[i]])) / L[i]
                         for i in range(2)]))
    tail = sol.t >= HORIZON - 2.0
    err = float(np.max(np.abs(th[:, tail] - np.array(ref)[:, None]))) if ok else math.inf
    tol = max(0.02, SETTLE_FRACTION * float(np.max(np.abs(ref))))
    return {"status": "ok" if ok else "diverged_or_failed", "error": err,
            "settled": bool(ok and err <= tol), "peak_deflection": defl}


def run(ctx: RunContext) -> ChapterResult:
    """The ``twolink.*`` claims and figures (extension beyond the thesis)."""
    import matplotlib.pyplot as plt

    from ..models.multilink import MultiLinkModel
    from ..models.multilink_modal import frequencies_vs_configuration
    from ..models.multilink_params import de_luca_siciliano_1991

    res = ChapterResult(chapter="twolink",
                        title="Extension: a planar two-link flexible arm (issue 16)")
    bench = MultiLinkModel.from_params(de_luca_siciliano_1991())
    ours = [bench.links[i].modes.omega / (2 * np.pi) for i in range(2)]
    dev = max(abs(float(ours[i][j]) - PAPER_HZ[i][j]) for i in range(2) for j in range(2))
    res.claims.append(Claim(
        id="twolink.benchmark_frequencies",
        thesis="(not in the thesis) De Luca & Siciliano, IEEE SMC 21(4), 1991, Sec. V: "
               "clamped-mass frequencies 0.48, 1.80 Hz (link 1), 2.18, 15.91 Hz (link 2)",
        measured=round(dev, 5), unit="Hz",
        holds=dev <= 0.005,
        how=("EXTENSION beyond the thesis. Largest deviation of our clamped-mass frequencies "
             "(flexhinf.models.multilink, tip mass / inertia of the outboard body, paper's "
             "parameters) from the printed values; holds if within the print rounding "
             "(0.005 Hz). Ours: " + ", ".join(f"{v:.4f}" for v in np.concatenate(ours))
             + " Hz"),
        figure="twolink_frequencies"))

    n_th = ctx.resolution(13, 37, 73)
    th2 = np.linspace(0.0, np.pi, n_th)
    freqs = frequencies_vs_configuration(bench, th2) / (2 * np.pi)
    fig, ax = plt.subplots(figsize=(6, 4))
    for k in range(freqs.shape[1]):
        ax.plot(th2, freqs[:, k], label=f"mode {k + 1}")
    ax.set_yscale("log")
    ax.set_xlabel("elbow angle theta_2 [rad]")
    ax.set_ylabel("coupled frequency [Hz]")
    ax.set_title("De Luca-Siciliano two-link arm: frequencies vs configuration")
    ax.legend()
    res.figures.append(FigureOut(name="twolink_frequencies", figure=fig,
                                 caption="Undamped coupled frequencies of the linearised two-link "
                                 "arm "
                                 "(free joints, 2 + 2 modes) vs the elbow angle (extension)."))
    spread = float(np.max(np.max(freqs, axis=0) / np.min(freqs, axis=0) - 1.0))
    res.claims.append(Claim(
        id="twolink.frequencies_vs_configuration",
        thesis="(not in the thesis) the linearised multi-link model depends on the "
               "configuration (issue 16)",
        measured=round(spread, 4), unit="",
        holds=spread > 0.01,
        how=(f"EXTENSION beyond the thesis. Largest relative variation (max/min - 1) of a "
             f"coupled frequency over theta_2 in [0, pi] ({n_th} points); holds if above 1 %"),
        figure="twolink_frequencies"))

    ms_claims, ms_fig = _mode_selection(ctx)
    res.claims.extend(ms_claims)
    res.figures.append(ms_fig)

    ctx.progress("twolink: joint regulator design")
    arm, s, reg = _design()
    ref0 = (1.0, -0.5)
    step = ctx.cached({"exp": "twolink", "step": list(ref0), "h": HORIZON, "v": 1},
                      lambda: _step(arm, s, reg, ref0, keep=True))
    fig2, ax2 = plt.subplots(figsize=(6, 4))
    t = np.array(step["t"])
    for i in range(2):
        ax2.plot(t, np.array(step["theta"][i]), label=f"theta_{i + 1}")
        ax2.axhline(ref0[i], ls=":", color="k")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("joint angle [rad]")
    ax2.set_title("two-link arm, joint set-points, multi-output Thm 6.3 regulator")
    ax2.legend()
    res.figures.append(FigureOut(name="twolink_step", figure=fig2,
                                 caption=f"Nonlinear two-link arm (2 + 2 modes, joint friction) "
                                 f"under "
                                 f"the linear joint regulator for the set-point {ref0} rad "
                                 f"(extension)."))
    res.claims.append(Claim(
        id="twolink.step.linear",
        thesis="(not in the thesis) the Theorem 6.3 regulator, generalised to joint "
               "set-points, regulates the two-link arm",
        measured=round(step["error"], 5), unit="rad", holds=bool(step["settled"]),
        how=(f"EXTENSION beyond the thesis. Multi-output Theorem 6.3 regulator ({reg.message}) "
             f"on the per-link split at theta = 0 with one plant mode per link, state feedback "
             f"on the projected modal state, driving the nonlinear arm (2 + 2 modes, joint "
             f"viscous 0.2 N m s and Coulomb 0.1 N m friction, structural damping 0.05 "
             f"sqrt(k)) from rest to {ref0} rad; LSODA, {HORIZON:g} s; holds if the joint "
             f"error over the last 2 s stays within {SETTLE_FRACTION:.0%} of the step (or "
             f"0.02 rad). Peak tip deflection {step['peak_deflection']:.3g} L"),
        figure="twolink_step"))

    g1 = ctx.resolution((1.5, 3.0), (1.5, 3.0, 6.0), (0.5, 1.5, 3.0, 4.5, 6.0))
    g2 = ctx.resolution((1.5,), (-3.0, 1.0, 3.0), (-3.0, -2.0, -1.0, 1.0, 2.0, 3.0))
    grid = np.zeros((len(g2), len(g1)))
    for a, r2 in enumerate(g2):
        for b, r1 in enumerate(g1):
            ctx.progress(f"twolink map: ({r1:g}, {r2:g}) rad")
            def step(r1: float = r1, r2: float = r2) -> dict[str, Any]:
                return _step(arm, s, reg, (r1, r2))

            out = ctx.cached({"exp": "twolink", "step": [r1, r2], "h": HORIZON, "v": 1}, step)
            grid[a, b] = 1.0 if out["settled"] else 0.0
    fig3, ax3 = plt.subplots(figsize=(5, 4))
    ax3.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    ax3.set_xticks(range(len(g1)), [f"{v:g}" for v in g1])
    ax3.set_yticks(range(len(g2)), [f"{v:g}" for v in g2])
    ax3.set_xlabel("theta_1 set-point [rad]")
    ax3.set_ylabel("theta_2 set-point [rad]")
    ax3.set_title("settled (green) / not (red): linear joint regulator")
    res.figures.append(FigureOut(name="twolink_map", figure=fig3,
                                 caption="Set-points from rest settled by the linear joint "
                                 "regulator "
                                 "on the nonlinear two-link arm (extension; the nonlinear HJI "
                                 "regulator's map is not computed yet)."))
    frac = float(grid.mean())
    res.claims.append(Claim(
        id="twolink.map.linear",
        thesis="(not in the thesis) region of set-points the linear joint regulator settles",
        measured=round(frac, 4), unit="fraction of grid",
        holds=None,
        how=(f"EXTENSION beyond the thesis, no statement to check (holds = None). Fraction "
             f"of the grid theta_1 in {list(g1)} x theta_2 in {list(g2)} rad settled by the "
             f"criterion of twolink.step.linear; a coarse grid, so a lower bound on the "
             f"region where it is 1"),
        figure="twolink_map"))
    hji_claims, hji_fig = _hji_map(ctx, arm)
    res.claims.extend(hji_claims)
    res.figures.append(hji_fig)
    res.notes = ("Extension (issue 16): planar two-link flexible arm, docs/multilink.md. The "
                 "joint HJI regulator is designed at theta = 0 on 1 + 1 modes (10 states) and "
                 "simulated on 2 + 2 modes with friction; its linear truncation is the "
                 "'linear' controller of the map.")
    return res


def _max_step_ray(run, direction: NDArray[np.float64], a_max: float, steps: int) -> dict[str, Any]:
    """Largest step amplitude along ``direction`` (unit vector in the set-point plane) that
    ``run`` settles: the scan limit first (settled -> a lower bound at the limit), then
    ``steps`` bisections between 0 (at rest: settled by construction) and the limit.

    Stability need not be monotone in the amplitude, so the result is a verified-stable
    amplitude at the found boundary, not a guaranteed region below it."""
    out = run(tuple(float(v) for v in a_max * direction))
    tested = [(a_max, bool(out["settled"]), out["peak_deflection"])]
    if out["settled"]:
        return {"amplitude": a_max, "lower_bound": True, "upper": math.inf, "tested": tested,
                "peak_deflection": out["peak_deflection"]}
    lo, hi, defl = 0.0, a_max, 0.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        out = run(tuple(float(v) for v in mid * direction))
        tested.append((mid, bool(out["settled"]), out["peak_deflection"]))
        if out["settled"]:
            lo, defl = mid, out["peak_deflection"]
        else:
            hi = mid
    return {"amplitude": lo, "lower_bound": False, "upper": hi, "tested": tested,
            "peak_deflection": defl}


def _hji_map(ctx: RunContext, arm) -> tuple[list[Claim], FigureOut]:
    """Maximum stable step along rays of the (theta_1, theta_2) set-point plane: the joint
    HJI regulator's linear part (order 1) vs order 3 (bisection on the amplitude)."""
    import matplotlib.pyplot as plt

    ctx.progress("twolink: joint HJI design (order 3)")
    design, reg = _hji_design(3)
    # the planar arm without gravity is symmetric under theta -> -theta (mirror image), so
    # rays over [0, pi) cover the plane
    n_rays = ctx.resolution(1, 4, 12)
    steps = ctx.resolution(3, 3, 6)
    a_max = 6.0
    phis = (np.array([0.25]) if n_rays == 1 else (np.arange(n_rays) + 0.5) / n_rays) * np.pi
    rays: dict[int, list[dict[str, Any]]] = {}
    for order in (1, 3):
        rays[order] = []
        for phi in phis:
            d = np.array([math.cos(phi), math.sin(phi)])

            def run(ref, order=order):
                ctx.progress(f"twolink max step: order {order} ({ref[0]:.3g}, {ref[1]:.3g})")
                key = {"exp": "twolink-hji", "order": order, "step": [round(v, 12) for v in ref],
                       "h": HORIZON, "gamma": reg.gamma, "v": 2}
                return ctx.cached(key, lambda: _poly_step(arm, design, reg, order, ref))
            rays[order].append(_max_step_ray(run, d, a_max, steps))
    fig, ax = plt.subplots(figsize=(5.5, 5))
    for order, style in ((1, "o-"), (3, "s--")):
        amp = np.array([r["amplitude"] for r in rays[order]])
        ang = np.concatenate([phis, phis + np.pi, phis[:1]])
        rr = np.concatenate([amp, amp, amp[:1]])
        ax.plot(rr * np.cos(ang), rr * np.sin(ang), style,
                label="linear part (order 1)" if order == 1 else "order 3")
        lb = np.array([r["lower_bound"] for r in rays[order]] * 2 + [rays[order][0]["lower_bound"]])
        ax.plot((rr * np.cos(ang))[lb], (rr * np.sin(ang))[lb], "k^", ms=8, mfc="none")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(a_max * np.cos(t), a_max * np.sin(t), ":", color="grey", label="scan limit")
    ax.set_aspect("equal")
    ax.set_xlabel("theta_1 set-point [rad]")
    ax.set_ylabel("theta_2 set-point [rad]")
    ax.set_title("max stable step from rest (bisection along rays)")
    ax.legend(fontsize=8)
    claims = []
    res_txt = f"{a_max / 2**steps:.3g} rad"
    for order in (1, 3):
        ray_amps = [r["amplitude"] for r in rays[order]]
        worst = float(min(ray_amps))
        per = ", ".join(f"{math.degrees(p):.0f} deg: {r['amplitude']:.3g}"
                        + (" (>=, scan limit)" if r["lower_bound"] else "")
                        for p, r in zip(phis, rays[order], strict=True))
        defl = max(r["peak_deflection"] for r in rays[order])
        claims.append(Claim(
            id=f"twolink.max_step.hji_order{order}",
            thesis="(not in the thesis) the Ch. 5 comparison, linear vs third-order H-infinity "
                   "regulator, as maximum stable steps on a two-link arm",
            measured=round(worst, 4), unit="rad", holds=None,
            how=(f"EXTENSION beyond the thesis, no statement to check (holds = None). Joint HJI "
                 f"regulator ({reg.message}) truncated to order {order}, designed at theta = 0 "
                 f"on 1 + 1 modes without Coulomb friction, state feedback on the first mode "
                 f"of each link and the joint integrators, driving the nonlinear arm (2 + 2 "
                 f"modes, friction) from rest; torque clipped at 50 N m; settled by the "
                 f"criterion of twolink.step.linear. Largest settled step amplitude along "
                 f"{n_rays} rays (mirror-symmetric: theta -> -theta), bisection from the "
                 f"scan limit {a_max:g} rad ({steps} halvings, resolution {res_txt}); "
                 f"measured = the smallest over the rays (a value at the scan limit is a "
                 f"lower bound). Per ray (angle from the theta_1 axis): {per}. Largest peak "
                 f"tip deflection at a settled amplitude {defl:.3g} L (beyond the "
                 f"small-deflection range of the assumed-modes model: docs/multilink.md)"),
            figure="twolink_map_hji"))
    return claims, FigureOut(name="twolink_map_hji", figure=fig,
                             caption="Maximum stable step from rest along rays of the (theta_1, "
                             "theta_2) set-point plane: the joint HJI regulator's linear part "
                             "vs order 3 (bisection; triangles: at the scan limit, lower "
                             "bounds) (extension).")
