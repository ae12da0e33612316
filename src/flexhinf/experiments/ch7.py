"""Chapter 7: nonlinear robust regulation of the six-mode arm on the new model (7.26)-(7.29)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from ..exceptions import FlexhinfError
from ..models.arm import ArmModel
from . import maxstep as MS
from . import steps
from .base import ChapterResult, Claim, FigureOut, MediaOut, RunContext
from .plotting import longest, reference_band, status_of

TWO_PI = MS.TWO_PI
_f = steps.fmt_step
ORDERS = (1, 2, 3)


#: the Step-4 reading of procedure 6.5.1 that the thesis prescribes (formula (6.15) as printed)
SPLIT_READING = "literal"


@functools.lru_cache(maxsize=1)
def mode_selection() -> Any:
    """Procedure 6.5.1 on the linear 6-mode arm (the model of ch6.min_plant_modes)."""
    from ..linear.mode_selection import select_modes
    from ..models.arm import default_arm
    from ..models.modal import modal_model
    return select_modes(modal_model(default_arm(6)))


def split_index() -> int:
    """First unmodeled mode i of the Ch. 7 design: i_min of procedure 6.5.1 under the
    prescribed (literal Step 4) reading (7.6.4 / 6.6: plant = modes 1..i-1)."""
    i = mode_selection().i_min[SPLIT_READING]
    if i is None:  # pragma: no cover - i = m + 1 (no unmodeled dynamics) is always feasible
        raise FlexhinfError("procedure 6.5.1 found no feasible split of the 6-mode arm")
    return int(i)


def _split_text() -> str:
    sel = mode_selection()
    return (f"plant / unmodeled split from procedure 6.5.1 on the linear 6-mode arm (as "
            f"ch6.min_plant_modes), Step 4 read literally ((6.15) as printed, the prescribed "
            f"reading): first unmodeled mode i = {split_index()} (plant = modes "
            f"1..{split_index() - 1}); other readings give i = "
            + ", ".join(f"{r} {v}" for r, v in sel.i_min.items() if r != SPLIT_READING))


def _cfgs(ctx: RunContext) -> dict[str, dict[str, Any]]:
    r = steps.resolution_settings(ctx)
    base = dict(chapter="ch7", gamma=0.0, weight=5.0, i=split_index(), sim_modes=6,
                perturbation=0.0, **r)
    c: dict[str, dict[str, Any]] = {}
    for k in ORDERS:
        c[f"o{k}"] = steps.config(order=k, **base)
        c[f"o{k}.lim"] = steps.config(order=k, torque_limit=steps.REALISTIC_TORQUE, **base)
    for k in (1, 3):
        c[f"o{k}.fd"] = steps.config(order=k, friction_design=True, **base)
    return c


def run(ctx: RunContext) -> ChapterResult:
    """Claims and figures of Sec. 7.7."""
    out = ChapterResult("ch7", "Chapter 7: nonlinear robust regulation on the new model")
    cfgs = _cfgs(ctx)
    srch = steps.Searches(ctx, cfgs, name="ch7")
    amax, res_rad = srch.cap, srch.resolution
    ms = srch.value
    split = _split_text()

    def how(key: str, extra: str = "") -> str:
        return srch.how(key, extra) + "; " + split

    def step(key: str) -> MS.Capped:
        return MS.Capped(ms(key), amax)

    for lim, suffix, lim_txt in (("", "", "no torque limit"),
                                 (".lim", ".limited", f"{steps.REALISTIC_TORQUE:g} N m limit")):
        lin, o2, o3 = step("o1" + lim), step("o2" + lim), step("o3" + lim)
        out.claims.append(MS.step_claim(
            "ch7.max_step.linear" + suffix,
            "Sec. 7.7 / Figs. 7.5-7.6: the linearised controller results in instability "
            "for a 2 pi rad rotation of the hub", lin, lin.below(TWO_PI),
            how("o1" + lim, f"{lim_txt}; holds if the largest stable step is below 2 pi "
                f"(a value >= {amax:.3g} means no instability up to the scan limit)"),
            figure="fig7_maxstep"))
        out.claims.append(MS.step_claim(
            "ch7.max_step.order3" + suffix,
            "Sec. 7.7 / Figs. 7.5-7.6: the third-order controller performs a complete "
            "rotation (2 pi) of the hub in a stable manner", o3, o3.at_least(TWO_PI),
            how("o3" + lim, f"{lim_txt}; holds if the largest stable step is >= 2 pi"),
            figure="fig7_maxstep"))
        law = steps.same_law(steps.regulator(cfgs["o2" + lim]), steps.regulator(cfgs["o1" + lim]))
        out.claims.append(MS.step_claim(
            "ch7.order2" + suffix,
            "Sec. 7.7: the second-order controller did not improve the performance "
            "considerably", o2, MS.order2_holds(o2, lin, law, res=res_rad),
            how("o2" + lim, f"{lim_txt}; " + (
                MS.odd_law_text(law[1], law[2]) + f"; simulated: linear {_f(lin.value)} rad"
                if law[0] else
                "holds if the order-2 largest stable step is within 10 % of the linear one "
                + MS.law_differs_text(law[1]))),
            figure="fig7_maxstep"))
        out.claims.append(Claim(
            id="ch7.larger_domain" + suffix,
            thesis="Sec. 7.7: the new modeling approach gives a larger domain of validity with "
                   "the nonlinear controller than with the linear one",
            measured=f"order 3: {_f(o3.value)} rad, linear: {_f(lin.value)} rad", unit="",
            holds=lin.less(o3, res=res_rad),
            how=f"{lim_txt}; holds if the order-3 largest stable step exceeds the linear one by "
                f"more than the resolution ({res_rad:g} rad); capped at {amax:.3g} rad; "
                + split, figure="fig7_maxstep"))
    v1, v3 = ms("o1.fd"), ms("o3.fd")
    out.claims.append(Claim(
        id="ch7.friction_in_design.order3",
        thesis="Sec. 7.7 (model (7.26) taken with its Coulomb friction): the third-order "
               "controller performs a 2 pi rotation",
        measured=f"order 3: {_f(v3)} rad, linear: {_f(v1)} rad", unit="",
        holds=step("o3.fd").at_least(TWO_PI),
        how=how("o3.fd", "the Coulomb sigmoid's Taylor series converges only for |w| < "
                "0.21 rad/s; holds if order 3 >= 2 pi"), figure="fig7_maxstep"))
    _maxstep_figure(out, ms, amax)
    _figures(out, cfgs)
    _animations(ctx, out, cfgs)
    out.claims.extend(_pi_claims(cfgs))
    out.claims.append(_thm71_claim(cfgs))
    _roa(ctx, out, cfgs)
    out.notes = (
        "Readings chosen: the design model is the 6-mode arm in the modal coordinates (6.7) "
        "WITHOUT the Coulomb sigmoid (designs with it: ch7.friction_in_design.order3); the "
        f"{_split_text()}; the unmodeled modes enter as the disturbance v; the printed "
        "z = [e, u] is not well posed, so z = [5 e; 5 eta; u]; gamma is the geometric mean of "
        "gamma_opt and 1/gamma_v (small gain). The simulated arm is the full 6-mode nonlinear "
        "arm with Coulomb friction.")
    return out


def _roa(ctx: RunContext, out: ChapterResult, cfgs: dict[str, dict[str, Any]]) -> None:
    """Region-of-attraction slices over (initial hub angle error, initial hub velocity)."""
    import matplotlib.pyplot as plt

    from ..analysis.domains import roa_slice
    nx, ny = ctx.resolution((11, 7), (31, 21), (61, 41))
    xs = np.linspace(-15.0, 15.0, nx)
    ys = np.linspace(-10.0, 10.0, ny)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True, sharey=True)
    frac = {}
    for ax, (key, lab) in zip(axes, (("o1", "linear"), ("o3", "order 3"))):
        loop = steps.closed_loop(cfgs[key], 0.0)
        m = cast(ArmModel, loop.plant).m  # the nonlinear arm: the hub velocity is m + 1
        sl = roa_slice(loop, i_index=0, j_index=m + 1, xs=cast("Sequence[float]", xs),
                       ys=cast("Sequence[float]", ys), horizon=30.0, tol=5e-2,
                       state_bound=None)
        frac[lab] = float(np.mean(sl.stable))
        ax.contourf(xs, ys, sl.stable.T.astype(float), levels=[-0.5, 0.5, 1.5],
                    colors=["#f4c7c3", "#b7e1cd"])
        ax.set(title=f"{lab}: {100 * frac[lab]:.0f} % of the grid returns to 0",
               xlabel="initial hub angle theta(0) (rad), y_ref = 0")
    axes[0].set_ylabel("initial hub velocity theta'(0) (rad/s)")
    fig.suptitle("Ch. 7: region-of-attraction slices (green = returns to the set point)")
    out.figures.append(FigureOut("fig7_roa", fig, f"Slices of the region of attraction on a "
                                 f"{nx} x {ny} grid (30 s horizon, other states 0)."))
    out.claims.append(Claim(
        id="ch7.roa_slice", thesis="Sec. 7.7: the nonlinear controller has a larger domain of "
        "attraction than the linear one",
        measured=f"stable fraction of the slice: order 3 {frac['order 3']:.3f}, linear "
                 f"{frac['linear']:.3f}", unit="",
        holds=frac["order 3"] > frac["linear"], figure="fig7_roa",
        how=f"initial states on a {nx} x {ny} grid of theta(0) in [-15, 15] rad, theta'(0) in "
            "[-10, 10] rad/s (other states 0), reference 0, 30 s; stable if the run converges to "
            "within 0.05 of the equilibrium in every state; holds if the order-3 stable fraction "
            "is larger"))


def _pi_claims(cfgs: dict[str, dict[str, Any]]) -> list[Claim]:
    out = []
    crit = steps.criterion(cfgs["o1"])
    for amp, name, th in ((math.pi, "pi", "Figs. 7.3-7.4: both controllers perform a pi rad "
                           "rotation of the hub"),
                          (TWO_PI, "2pi", "Figs. 7.5-7.6: the third-order controller performs "
                           "a 2 pi rotation, the linear controller becomes unstable")):
        r1, r3 = steps.response(cfgs["o1"], amp), steps.response(cfgs["o3"], amp)
        s1 = crit.judge(r1.t, r1.tip_rad, r1.reference, r1.status)
        s3 = crit.judge(r3.t, r3.tip_rad, r3.reference, r3.status)
        expect = (True, True) if name == "pi" else (True, False)
        out.append(Claim(
            id=f"ch7.step_{name}", thesis=th,
            measured=f"order 3 {'stable' if s3 else 'unstable'}, linear "
                     f"{'stable' if s1 else 'unstable'}", unit="",
            holds=(s3, s1) == expect,
            how=steps.describe(cfgs["o3"]) + f"; a {amp:.4g} rad step over 20 s (settling "
            "criterion as in ch7.max_step.*); holds if the verdicts match the thesis",
            figure="fig7_3" if name == "pi" else "fig7_5"))
    return out


def _thm71_claim(cfgs: dict[str, dict[str, Any]], amplitudes: tuple[float, ...] = (0.01, 1.0,
                                                                                   10.0)) -> Claim:
    """Thm 7.1 checked numerically: the L2 gain u -> C_v v of the nonlinear arm for small
    inputs equals that of its linearisation (6.12), whose H-infinity norm is gamma_v."""
    import scipy.integrate as si

    from ..linear.norms import hinf_norm
    from ..models.modal import modal_model
    i = int(cfgs["o1"]["i"])
    arm = steps.arm(6, False)
    mm = modal_model(arm)
    sp = mm.split(i)
    nr = hinf_norm(sp.A_v, sp.B_v, sp.C_v)
    gv, wpk = float(nr.norm), float(nr.peak_frequency)
    nx, T = sp.n_x, mm.T
    tf = 4.0
    ts = np.linspace(0.0, tf, 4001)

    def u0(t: Any) -> Any:  # near-worst-case input: a Hann-windowed sine at the peak frequency
        return np.sin(wpk * t) * np.sin(np.pi * t / tf) ** 2

    def l2(y: np.ndarray) -> float:
        return float(np.sqrt(np.trapezoid(y**2, ts)))

    def run(f: Any, jac: Any, n: int, out: Any) -> float:
        s = si.solve_ivp(f, (0.0, tf), np.zeros(n), method="LSODA", jac=jac, t_eval=ts,
                         rtol=1e-7, atol=1e-12)
        return l2(out(s.y)) if s.success else math.nan

    nu = l2(u0(ts))
    A, B = mm.A, mm.B.ravel()
    lin = run(lambda t, X: A @ X + B * u0(t), lambda t, X: A, A.shape[0],
              lambda Y: (sp.C_v @ Y[nx:]).ravel()) / nu
    nl = {}
    for a in amplitudes:
        nl[a] = run(lambda t, x, a=a: arm.rhs(x, a * u0(t)),
                    lambda t, x, a=a: arm.jacobian(x, a * u0(t))[0], arm.n,
                    lambda Y: (sp.C_v @ (T @ Y)[nx:]).ravel()) / (a * nu)
    small = nl[amplitudes[0]]
    rel = abs(small - lin) / lin if lin > 0 else math.nan
    hold = (None if math.isnan(rel) else
            bool(rel <= 1e-3 and lin <= gv * (1 + 1e-6) and small >= 0.95 * gv))
    return Claim(
        id="ch7.thm7_1_local_gain",
        thesis="Thm 7.1 / 7.6.2: the nonlinear unmodeled dynamics (7.28) have (locally) the L2 "
               "gain of their linearisation (6.12), i.e. gamma_v of Sec. 6.3",
        measured=f"gamma_v = {gv:.5g} (peak {wpk:.4g} rad/s); ||C_v v|| / ||u||: linearisation "
                 f"{lin:.5g}, nonlinear arm " + ", ".join(f"{a:g} N m: {v:.5g}"
                                                           for a, v in nl.items()),
        unit="", holds=hold,
        how=f"6-mode arm without friction (the Ch. 7 design model), unmodeled modes {i}..6 "
            f"(split of ch7.*), output C_v v of (6.12) in modal coordinates X = T x; input "
            f"u = a sin(w_pk t) sin^2(pi t / {tf:g}) on [0, {tf:g}] s (a near-worst-case "
            f"input for the linear gain), full nonlinear arm integrated from rest (SciPy "
            f"LSODA, rtol 1e-7); gamma_v = H-infinity norm of (A_v, B_v, C_v) "
            f"(flexhinf.linear.norms.hinf_norm). An input's gain ratio is a lower estimate of "
            f"the L2 gain. Holds if at a = {amplitudes[0]:g} N m the nonlinear ratio equals the "
            f"linearisation's within 0.1 %, the linear ratio is <= gamma_v and >= 95 % of it "
            f"(so the local gain of the nonlinear system reaches gamma_v, as Thm 7.1 says); "
            f"relative difference at {amplitudes[0]:g} N m: {rel:.2g}")


def _abs_state(j: int) -> Any:
    return lambda r: np.abs(r.x[:, j])


def _figure(name: str, title: str, runs: list[tuple[Any, str, str]], caption: str,
            *, modes: bool, crit: Any = None) -> FigureOut:
    import matplotlib.pyplot as plt
    if not modes:
        fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True)
        panels = [("tip position y", "rad", lambda r: r.tip_rad),
                  ("hub angle theta", "rad", lambda r: r.x[:, 0]),
                  ("hub velocity theta'", "rad/s", lambda r: r.x[:, 7]),
                  ("torque u", "N m", lambda r: r.u)]
    else:
        fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True)
        panels = [(f"|delta_{j}|", "m", _abs_state(j)) for j in (3, 4, 5, 6)]
    for ax, (lab, unit, fn) in zip(axes.flat, panels):
        for r, rl, style in runs:
            ax.plot(r.t, fn(r), style, label=f"{rl} ({status_of(r, crit)})")
        ax.set(title=lab, xlabel="time (s)", ylabel=unit)
        ax.grid(alpha=0.3)
    if crit is not None and not modes:
        ref = longest([r for r, _, _ in runs])
        reference_band(axes.flat[0], ref.t, ref.reference, abs_tol=crit.abs_tol,
                       rel_tol=crit.rel_tol, window=crit.window)
        top = 3.0 * float(np.nanmax(np.abs(ref.reference)))
        lo, hi = axes.flat[0].get_ylim()
        if hi > top or lo < -top:  # a diverging run: keep the reference readable
            axes.flat[0].set_ylim(max(lo, -top), min(hi, top))
            axes.flat[0].text(0.01, 0.01, "y-axis clipped (a run leaves the frame)",
                              transform=axes.flat[0].transAxes, fontsize=7)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title)
    return FigureOut(name, fig, caption)


def _maxstep_figure(out: ChapterResult, ms: Any, amax: float) -> None:
    """Largest stable steps by order (the searches of ch7.max_step.*), 2 pi line."""
    out.figures.append(MS.maxstep_figure(
        "fig7_maxstep", "Largest stable step of the Ch. 7 regulators (6-mode arm with "
        "friction) with and without a torque limit and designed with the Coulomb sigmoid; the "
        "thesis's 2 pi statement as a dashed line.", ORDERS,
        [(lab, [ms(f"o{k}{suffix}") if suffix != ".fd" or k in (1, 3) else math.nan
                for k in ORDERS])
         for suffix, lab in (("", "no torque limit"),
                             (".lim", f"{steps.REALISTIC_TORQUE:g} N m limit"),
                             (".fd", "design with the Coulomb sigmoid"))],
        cap=amax, lines=[
            (TWO_PI, dict(color="k", ls="--",
                          label="2 pi (thesis: order 3 succeeds, linear fails)")),
            (amax, dict(color="0.5", ls=":", label=f"scan limit {amax:.3g} rad"))],
        title="Ch. 7: largest stable step of the hub by controller order",
        offsets=(-0.27, 0.0, 0.27), width=0.26, figsize=(8, 4.8),
        legend=dict(fontsize=7, loc="upper left")))


def _animations(ctx: RunContext, out: ChapterResult, cfgs: dict[str, dict[str, Any]]) -> None:
    """GIF animations of the 2 pi steps (the runs of fig7_5), a few frames in --fast."""
    from ..sim.animation import arm_frames, write_gif
    frames = ctx.resolution(10, 60, 100)
    ctx.out_dir.mkdir(parents=True, exist_ok=True)
    for key, lab in (("o3", "order 3"), ("o1", "linear")):
        cfg = cfgs[key]
        r = steps.response(cfg, TWO_PI)
        arm = steps.arm(int(cfg["sim_modes"]), bool(cfg["sim_friction"]),
                        str(cfg["plant_kind"]), str(cfg.get("arm", "")))
        name = f"anim7_2pi_{'order3' if key == 'o3' else 'linear'}"
        a = write_gif(arm_frames(r, arm, frames=frames), ctx.out_dir / f"{name}.gif",
                      fps=max(2, frames // 5), title=f"Ch. 7 {lab} regulator, 2 pi step")
        out.media.append(MediaOut(name, a.path.name, f"The 2 pi step of fig7_5 with the "
                                  f"{lab} regulator: the 6-mode link drawn from its mode "
                                  f"shapes (deflection x {a.scale:.3g}), {a.frames} frames "
                                  f"over {r.t[-1]:.3g} s; run status {r.status}."))


def _figures(out: ChapterResult, cfgs: dict[str, dict[str, Any]]) -> None:
    crit = steps.criterion(cfgs["o1"])
    for amp, (fa, fb), lab in ((math.pi, ("fig7_3", "fig7_4"), "pi"),
                               (TWO_PI, ("fig7_5", "fig7_6"), "2 pi")):
        runs = [(steps.response(cfgs["o3"], amp), "order 3", "-"),
                (steps.response(cfgs["o1"], amp), "linear", "--")]
        out.figures.append(_figure(
            fa, f"{lab} rad rotation of the hub: nonlinear (solid) vs linear (dashed)", runs,
            f"Tip position, hub angle and velocity, torque for a {lab} rad step (6-mode arm "
            f"with friction, order-3 vs linear regulator designed on modes "
            f"1-{int(cfgs['o1']['i']) - 1}); reference and the band of the settled status on "
            f"the tip panel; legends: run statuses.", modes=False, crit=crit))
        out.figures.append(_figure(
            fb, f"{lab} rad rotation: |3rd-6th deflection modes|", runs,
            f"Absolute values of the physical modal amplitudes delta_3..delta_6 for the {lab} "
            "rad step.", modes=True))
