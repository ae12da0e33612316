"""Chapter 6 and Appendix D: unmodeled dynamics, mode selection, the printed controllers.

Everything is computed at run time from (a) the printed Appendix D system and controllers
(``flexhinf/data/appendix_d.json``) and (b) our linear modal model of the default arm.  The
simulations are linear closed loops (python-control) of the full 14-state systems.
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np

from ..linear.appendix_d import evaluate_printed, load_appendix_d
from ..linear.gamma_choice import default_gamma
from ..linear.mode_selection import READINGS, select_modes, select_modes_state_space
from ..linear.norms import hinf_norm
from ..linear.perturbation import critical_scale, monte_carlo_fractional, spectral_abscissa
from ..linear.regulator import closed_loop, design_regulator
from ..linear.riccati import optimal_gamma
from ..linear.unmodeled import unmodeled_norms
from ..models import default_arm
from ..models.modal import modal_model
from ..sim.status import SettleSpec
from .base import ChapterResult, Claim, FigureOut, RunContext
from .ch2 import TABLE_A3_POLES
from .plotting import reference_band

#: Table A.3 zeros of the 14th-order model (tip position / torque), as printed
TABLE_A3_ZEROS = (-8.3334, -117.27, 20.187, 30.308, complex(-69.519, 32.394),
                  complex(-69.519, -32.394), complex(73.184, 96.891), complex(73.184, -96.891),
                  complex(-112.53, 194.17), complex(-112.53, -194.17), complex(93.015, 225.37),
                  complex(93.015, -225.37))
#: what each reading of Step 4-5 of 6.5.1 means (linear/mode_selection.py)
READING_TEXT = {
    "literal": "Step 4 with (6.15) as printed, |beta phi_i' phi_i| / (xi_i omega_i^2) = |n_0| / "
               "(zeta omega^2) of the first unmodeled block; Step 5 (6.22) with K = A_xv",
    "exact": "Step 4 with the exact ||(A_v, B_v, C_v)||_inf; Step 5 with K = A_xv",
    "general": "Step 4 with the general-form bound |n_0|/(zeta omega^2) + |n_1|/(zeta omega) "
               "of the first block; Step 5 with K = A_xv",
    "small_gain": "Step 4 with the exact norm; Step 5 with the disturbance y_v = C_v v entering "
                  "the tip row (K = e_1)",
}

CASES = (("step", 0.0, ("fig6_5", "fig6_6", "fig6_7", "fig6_8")),
         ("sine1", 1.0, ("fig6_9", "fig6_10", "fig6_11", "fig6_12")),
         ("sine4", 4.0, ("fig6_13", "fig6_14", "fig6_15", "fig6_16")))


def _reference(kind_w: float, t: np.ndarray) -> np.ndarray:
    return np.ones_like(t) if kind_w == 0.0 else np.sin(kind_w * t)


def simulate(A: np.ndarray, B: np.ndarray, ctrl: control.StateSpace, n_x: int, C_v: np.ndarray,
             w: float, t: np.ndarray) -> dict[str, np.ndarray]:
    """Response of the full closed loop to r = step (w = 0) or sin(w t).

    Returns y, r, u, the full state X, the unmodeled output y_v = C_v v and the running
    attenuation ``||z||_2,[0,t] / ||v||_2,[0,t]`` with ``z = [y - r; u]`` and ``v = y_v``.
    """
    cl = closed_loop(A, B, ctrl, n_x)
    n = A.shape[0]
    Acl, Bcl = np.asarray(cl.A), np.asarray(cl.B)
    full = control.ss(Acl, Bcl, np.eye(Acl.shape[0]), np.zeros((Acl.shape[0], 1)))
    r = _reference(w, t)
    res = control.forced_response(full, T=t, U=r)
    S = np.asarray(res.outputs)
    X = S[:n]
    u = (np.asarray(cl.C)[1] @ S + np.asarray(cl.D)[1, 0] * r)
    y = X[0]
    yv = (C_v @ X[n_x:]).ravel()
    dt = np.diff(t, prepend=t[0])
    ez = np.cumsum(((y - r) ** 2 + u ** 2) * dt)
    ev = np.cumsum(yv ** 2 * dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        att = np.sqrt(ez / ev)
    return {"t": t, "y": y, "r": r, "u": u, "X": X, "yv": yv, "att": att}


def _mode_amplitudes(X: np.ndarray, n_x: int) -> list[np.ndarray]:
    """|mode k| = norm of its 2 coordinates, for modes 3 (last plant block) to 6."""
    blocks = [X[n_x - 2:n_x]] + [X[k:k + 2] for k in range(n_x, X.shape[0], 2)]
    return [np.sqrt((b ** 2).sum(axis=0)) for b in blocks]


def _figures_for_case(plt, name: str, w: float, figs: tuple[str, ...], sims: dict,
                      n_x: int) -> list[FigureOut]:
    label = "step input" if w == 0 else f"sine input (omega = {w:g} rad/s)"
    out = []
    f, ax = plt.subplots(3, 1, figsize=(8, 8.5), constrained_layout=True)
    t = sims["proposed"]["t"]
    # zoom: the last two periods of the sine (steady state), the last 20 % of a step
    t0 = t[-1] - (2 * 2 * math.pi / w if w > 0 else 0.2 * t[-1])
    zoom = t >= t0
    for key, ls in (("proposed", "-"), ("standard", "--")):
        s = sims[key]
        ax[0].plot(s["t"], s["y"], ls, label=f"{key} (tip y)")
        ax[1].plot(s["t"][zoom], s["y"][zoom], ls, label=f"{key} (tip y)")
        ax[2].plot(s["t"], s["X"][1], ls, label=f"{key} (theta')")
    ax[0].plot(t, sims["proposed"]["r"], ":k", label="reference r")
    if w == 0:  # the settled band of flexhinf.sim.status (default SettleSpec)
        spec = SettleSpec()
        reference_band(ax[1], t[zoom], sims["proposed"]["r"][zoom], abs_tol=spec.abs_tol,
                       rel_tol=spec.rel_tol, window=spec.window)
    else:
        ax[1].plot(t[zoom], sims["proposed"]["r"][zoom], ":k", label="reference r")
    ax[0].axvspan(t0, t[-1], color="0.9", zorder=0, label="zoomed below")
    ax[0].set(ylabel="tip position y (rad)", title=f"Printed App. D loops, {label}")
    ax[1].set(ylabel="tip position y (rad)", title=(
        "zoom: last two periods" if w > 0 else "zoom: last 20 % of the run"))
    ax[2].set(xlabel="time (s)", ylabel="state x_2 (App. D units)")
    for a in ax:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    out.append(FigureOut(figs[0], f, f"Tip position and hub state, {label}: printed proposed "
                                      f"(solid) and standard (dashed) controllers; the middle "
                                      f"panel zooms on the end of the run."))
    f, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    for key, ls in (("proposed", "-"), ("standard", "--")):
        for k, amp in enumerate(_mode_amplitudes(sims[key]["X"], n_x)):
            ax.semilogy(sims[key]["t"], amp + 1e-16, ls, color=f"C{k}",
                        label=f"{key}: mode {k + 3}")
    ax.set(xlabel="time (s)", ylabel="|mode k| (norm of its 2 modal coordinates)",
           title=f"Deflection modes 3-6, {label}")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3, which="both")
    out.append(FigureOut(figs[1], f, f"Absolute values of modes 3-6, {label}."))
    f, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    for key, ls in (("proposed", "-"), ("standard", "--")):
        ax.semilogy(sims[key]["t"], np.abs(sims[key]["u"]) + 1e-16, ls, label=key)
    ax.set(xlabel="time (s)", ylabel="|u| (N m)", title=f"Control input, {label}")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    out.append(FigureOut(figs[2], f, f"Absolute value of the control input, {label}."))
    f, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    ratio = sims["proposed"]["att"] / sims["standard"]["att"]
    ax.plot(sims["proposed"]["t"], ratio, label="gamma_1(t) / gamma_2(t)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="gamma_1 / gamma_2 (-)",
           title=f"Attenuation ratio, {label}")
    ax.legend()
    ax.grid(alpha=0.3)
    out.append(FigureOut(figs[3], f, "gamma_j(t) = ||[y - r; u]||_2,[0,t] / ||y_v||_2,[0,t] for "
                                     "design j (1 = proposed, 2 = standard), nominal loops."))
    return out


def run(ctx: RunContext) -> ChapterResult:
    """Claims and figures of Ch. 6 / App. D (one function per claim group, in this order)."""
    import matplotlib.pyplot as plt

    res = ChapterResult("ch6", "Chapter 6 / Appendix D: unmodeled dynamics and the robust "
                               "regulator")
    ctx.progress("ch6: Appendix D as printed")
    ev = evaluate_printed()
    d = load_appendix_d()
    cp, cs = ev["controllers"]["proposed"], ev["controllers"]["standard"]
    res.claims.extend(_printed_claims(ev, d))
    ctx.progress("ch6: procedure 6.5.1 on the printed App. D system")
    sel_d = select_modes_state_space(d.A, d.B)
    res.claims.extend(_mode_selection_claims("appD.min_plant_modes", sel_d, "the printed "
                                             "App. D system (re-partitioned at every i)"))
    res.claims.extend(_nominal_claims(cp, cs))
    ctx.progress("ch6: Monte-Carlo of the fractional perturbation (6.40)")
    res.claims.append(_fractional_claim(d, ctx.resolution(40, 200, 1000)))
    ctx.progress("ch6: unmodeled dynamics and mode selection on our model")
    mm6 = modal_model(default_arm(6))
    mm10 = modal_model(default_arm(10))
    rows10 = _unmodeled_rows(mm10)
    res.claims.extend(_our_model_claims(mm6, rows10, d))
    sel6 = select_modes(mm6)
    sel10 = select_modes(mm10)
    res.claims.extend(_mode_selection_claims(
        "ch6.min_plant_modes", sel6, "the 6-mode default arm",
        extra="10-mode arm: " + ", ".join(f"{r} {sel10.plant_modes(r)}" for r in READINGS)))
    ctx.progress("ch6: closed-loop responses of the printed loops")
    npts = ctx.resolution(1500, 4000, 10000)
    t_end = ctx.resolution(10.0, 20.0, 40.0)
    sims_all = _printed_simulations(plt, res, d, t_end, npts)
    res.claims.extend(_step_claims(sims_all, cp, cs, t_end, npts))
    ctx.progress("ch6: Theorem 6.3 redesign on the App. D matrices (internal model per omega)")
    rd = _redesign_appendix_d(d, sel_d)
    res.claims.extend(_sine_claims(d, cp, cs, rd))
    res.claims.extend(_attenuation_claims(sims_all, t_end))
    res.figures.append(_fig6_2(plt, rows10))
    ctx.progress("ch6: our redesign on the model")
    red = _redesign(mm6, t_end=ctx.resolution(60.0, 120.0, 200.0), npts=npts)
    res.figures.append(_redesign_figure(plt, red))
    res.claims.append(_redesign_claim(red))
    res.notes = _notes(ev, sel6, sel10, sel_d, rd)
    return res


def _printed_claims(ev: dict, d: Any) -> list[Claim]:
    """6.6 / App. D as printed: k* of both designs, stability at 1.17 Delta_A, the norm of
    the printed unmodeled dynamics, Table A.3 and the Delta_A readings."""
    cp, cs = ev["controllers"]["proposed"], ev["controllers"]["standard"]
    how_k = ("closed loop of the full printed 14-state system (A_x, A_xv, A_v, B_x, B_v) with "
             "the printed controller, A + k Delta_A: first k > 0 (scan of 400 points on (0, 10] "
             "+ bisection to 1e-6) where the spectral abscissa reaches 0")
    u = ev["unmodeled"]
    return [
        Claim("appD.kstar.proposed", "6.6: with 1.17 Delta_A the proposed design stays stable "
              "(so k* > 1.17)", cp["kstar"], "", bool(cp["kstar"] > 1.17),
              how_k + "; holds if k* > 1.17. " + cp["kstar_message"]),
        Claim("appD.kstar.standard", "6.6: the standard design becomes unstable at 1.17 "
              "Delta_A (k* ~ 1.17)", cs["kstar"], "",
              bool(abs(cs["kstar"] - 1.17) <= 0.05 * 1.17),
              how_k + "; holds if k* is within 5 % of 1.17. " + cs["kstar_message"]),
        Claim("appD.stable_at.proposed.1.17", "6.6: proposed design stable with 1.17 Delta_A",
              cp["stable_at_1.17"], "", bool(cp["stable_at_1.17"]),
              f"spectral abscissa at k = 1.17: {cp['abscissa_at_1.17']:.4g} 1/s; holds if < 0"),
        Claim("appD.stable_at.standard.1.17", "6.6: standard design unstable with 1.17 "
              "Delta_A", cs["stable_at_1.17"], "", not cs["stable_at_1.17"],
              f"spectral abscissa at k = 1.17: {cs['abscissa_at_1.17']:.4g} 1/s; "
              f"holds if >= 0"),
        Claim("appD.hinf_unmodeled", "6.3: the unmodeled dynamics (A_v, B_v, C_v) of App. D "
              "have a finite H-infinity norm bounded by (6.15)", u["hinf_norm"], "",
              bool(u["bound_6_15_first_block"] >= u["hinf_norm"]),
              f"Bruinsma-Steinbuch norm of the printed (A_v, B_v, C_v): {u['hinf_norm']:.6g} "
              f"at {u['peak_frequency']:.5g} rad/s; (6.15) (general form, first block) = "
              f"{u['bound_6_15_first_block']:.6g}; holds if the bound is >= the norm",
              figure="figF_unmodeled"),
        *_table_a3_claims(d),
        *_delta_readings(d),
    ]


def _nominal_claims(cp: dict, cs: dict) -> list[Claim]:
    """App. D: both printed controllers stabilise the nominal system."""
    return [Claim(
        f"appD.nominal_stable.{key}", f"App. D: the printed {key} controller stabilises "
        "the nominal system", c["nominal_stable"], "", bool(c["nominal_stable"]),
        f"spectral abscissa of the nominal closed loop {c['nominal_abscissa']:.4g} 1/s")
        for key, c in (("proposed", cp), ("standard", cs))]


def _fractional_claim(d: Any, samples: int) -> Claim:
    """Fractional perturbations (6.38)-(6.40) of the printed plant, Monte-Carlo."""
    s_ = d.split
    norms = (0.25, 0.5, 1.0, 2.0)
    frac = {}
    for key in ("proposed", "standard"):
        ctrl = d.controllers[key]

        def loop_of(Af: np.ndarray, Bf: np.ndarray, ctrl: Any = ctrl) -> np.ndarray:
            return np.asarray(closed_loop(Af, Bf, ctrl, d.n_x).A)

        frac[key] = [monte_carlo_fractional(
            s_.A_x, s_.A_xv, s_.B_x, s_.A_v, s_.B_v, loop_of,
            norm=nv, samples=samples, seed=1).stable_fraction for nv in norms]
    better = all(p_ >= q_ for p_, q_ in zip(frac["proposed"], frac["standard"]))
    return Claim(
        "ch6.fractional_mc", "6.5.4 / 6.6: the proposed design handles parametric uncertainty "
        "better than the standard one", ", ".join(
            f"||D_AB|| = {nv:g}: {fp:.2f} vs {fs:.2f}" for nv, fp, fs in
            zip(norms, frac["proposed"], frac["standard"])), "stable fraction",
        bool(better),
        f"random Delta_AB = (dA_x : dA_xv : dB_x) of (6.40), i.i.d. normal entries scaled to "
        f"the spectral norm shown, {samples} samples per norm (seed 1), printed App. D plant "
        "and controllers; holds if the proposed stable fraction is >= the standard one at "
        "every norm")


def _unmodeled_rows(mm10: Any) -> list[tuple[int, float, float, float]]:
    """(i, ||block #i||, ||blocks #i..#10||, bound (6.15)) of the 10-mode arm (Fig. 6.2)."""
    rows10 = []
    for i in range(1, 11):
        s = mm10.split(i)
        uu = unmodeled_norms(s.A_v, s.B_v, s.C_v, first_index=i)
        rows10.append((i, uu.first_block, uu.exact, uu.bound_6_15))
    return rows10


def _our_model_claims(mm6: Any, rows10: list[tuple[int, float, float, float]], d: Any
                      ) -> list[Claim]:
    """6.3.2 on our model: the bound (6.15) claims and the first-block closeness."""
    s4 = mm6.split(4)
    un4 = unmodeled_norms(s4.A_v, s4.B_v, s4.C_v, first_index=4)
    reld = max(abs(a - b) / b for _, a, b, _ in rows10)
    return [*_bound_claims(s4, un4, d), Claim(
        "ch6.first_block", "6.3.2 / Fig. 6.2: the norms of block #i and of blocks #i..#10 are "
        "considerably close", reld, "max relative difference",
        bool(reld < 0.1), "10-mode default arm, i = 1..10; holds if < 10 %", figure="fig6_2")]


def _printed_simulations(plt: Any, res: ChapterResult, d: Any, t_end: float, npts: int
                         ) -> dict[str, dict[str, dict]]:
    """6.6: the printed loops' step and sine responses (figures 6.5-6.16 added to ``res``)."""
    t = np.linspace(0.0, t_end, npts)
    sims_all = {}
    for name, w, figs in CASES:
        sims = {key: simulate(d.A, d.B, d.controllers[key], d.n_x, d.split.C_v, w, t)
                for key in ("proposed", "standard")}
        sims_all[name] = sims
        res.figures.extend(_figures_for_case(plt, name, w, figs, sims, d.n_x))
    return sims_all


def _step_claims(sims_all: dict[str, dict[str, dict]], cp: dict, cs: dict, t_end: float,
                 npts: int) -> list[Claim]:
    """Figs. 6.5-6.7: step tracking of both printed designs and their control effort."""
    sp, ss_ = sims_all["step"]["proposed"], sims_all["step"]["standard"]
    err = {k: float(abs(s["y"][-1] - 1.0)) for k, s in (("proposed", sp), ("standard", ss_))}
    return [Claim(
        "ch6.step.tracking", "Figs. 6.5-6.7: both designs regulate the tip to a step",
        max(err.values()), "rad (max final |y - 1|)", bool(max(err.values()) < 0.05),
        f"nominal printed loops, t = {t_end:g} s ({npts} points): final error proposed "
        f"{err['proposed']:.3g}, standard {err['standard']:.3g}; DC gains "
        f"{cp['step_dc_gain']:.6f}, {cs['step_dc_gain']:.6f}; holds if both < 0.05",
        figure="fig6_5"), *_effort_claims(sp, ss_, t_end, npts)]


def _attenuation_claims(sims_all: dict[str, dict[str, dict]], t_end: float) -> list[Claim]:
    """Figs. 6.8/6.12/6.16: attenuation ratio gamma_1 / gamma_2 of the printed designs."""
    out = []
    for name, fig in (("step", "fig6_8"), ("sine1", "fig6_12"), ("sine4", "fig6_16")):
        sims = sims_all[name]
        ratio = float(sims["proposed"]["att"][-1] / sims["standard"]["att"][-1])
        out.append(Claim(
            f"ch6.attenuation.{name}", "Figs. 6.8/6.12/6.16: the proposed design attenuates "
            "better (gamma_1 / gamma_2 < 1)", ratio, "gamma_1 / gamma_2 at t_end",
            bool(ratio < 1.0),
            "gamma_j(t) = ||[y - r; u]||_2 / ||y_v||_2 over [0, t] for design j on the nominal "
            f"printed system (y_v = C_v v; the perturbation signal is 0 at k = 0), t_end = "
            f"{t_end:g} s; holds if < 1", figure=fig))
    return out


def _fig6_2(plt: Any, rows10: list[tuple[int, float, float, float]]) -> FigureOut:
    """Fig. 6.2: norm of the unmodeled dynamics vs the first unmodeled mode."""
    f, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    ii = [r[0] for r in rows10]
    ax.semilogy(ii, [r[1] for r in rows10], "-o", label="block #i")
    ax.semilogy(ii, [r[2] for r in rows10], "--s", label="blocks #i..#10")
    ax.semilogy(ii, [r[3] for r in rows10], "+", ms=10, label="bound (6.15), general form")
    ax.set(xlabel="first unmodeled mode i", ylabel="||Delta||_inf (rad / (N m))",
           title="Norm of the unmodeled dynamics, 10-mode default arm")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    return FigureOut("fig6_2", f, "H-infinity norm of the unmodeled dynamics vs "
                                  "the first unmodeled mode i (10-mode arm).")


def _redesign_claim(red: dict) -> Claim:
    """6.6: our Theorem 6.3 redesign stabilises the 6-mode arm."""
    return Claim(
        "ch6.redesign.stable", "6.6: the proposed design (3 plant modes) stabilises the 6-mode "
        "arm", red["full_stable"], "", bool(red["full_stable"]),
        f"our Theorem 6.3 redesign on the 6-mode default model, gamma = {red['gamma']:.4g} "
        f"(geometric mean of gamma_opt = {red['gamma_opt']:.4g} and 1/gamma_v = "
        f"{red['inv_gv']:.4g}); k* under Delta_A = diag(...) of App. D not applicable (other "
        f"coordinates); holds if all full closed-loop poles have Re < 0",
        figure="fig6_redesign")


def _redesign(mm, *, t_end: float, npts: int) -> dict:
    """Proposed (i = 4, Theorem 6.3) and standard (3-mode, no A_xv) designs on our model."""
    s = mm.split(4)
    un = unmodeled_norms(s.A_v, s.B_v, s.C_v)
    go = optimal_gamma(s.A_x, s.B_x, s.A_xv, s.C_x).gamma_opt
    gam = default_gamma(go, un.exact)
    A = np.block([[s.A_x, s.A_xv], [np.zeros((s.n_v, s.n_x)), s.A_v]])
    B = np.vstack([s.B_x, s.B_v])
    t = np.linspace(0.0, t_end, npts)
    out: dict = {"gamma": gam, "gamma_opt": go, "inv_gv": 1.0 / un.exact, "cases": {}}
    full_stable = True
    for w in (0.0, 1.0, 4.0):
        prop = design_regulator(s, gamma=gam, frequencies=(w,))
        std = design_regulator(s, gamma=math.inf, frequencies=(w,))  # ignores A_xv
        full_stable &= bool(prop.full_stable)
        out["cases"][w] = {k: simulate(A, B, r.controller, s.n_x, s.C_v, w, t)
                           for k, r in (("proposed", prop), ("standard", std))}
    out["full_stable"] = full_stable
    return out


def _redesign_figure(plt, red: dict) -> FigureOut:
    f, ax = plt.subplots(3, 1, figsize=(8, 8), constrained_layout=True)
    for a, (w, sims) in zip(ax, red["cases"].items()):
        for key, ls in (("proposed", "-"), ("standard", "--")):
            a.plot(sims[key]["t"], sims[key]["y"], ls, label=key)
        a.plot(sims["proposed"]["t"], sims["proposed"]["r"], ":k", label="reference")
        a.set(ylabel="tip y (rad)", title=("step" if w == 0 else f"sine {w:g} rad/s") +
              " (internal model at the reference frequency)")
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("time (s)")
    return FigureOut("fig6_redesign", f, "Our Theorem 6.3 redesign on the 6-mode model "
                                         "(z = [y; u] as in (6.19)) vs the standard design.")


def _notes(ev: dict, sel6, sel10, sel_d, rd: dict) -> str:
    cp, cs = ev["controllers"]["proposed"], ev["controllers"]["standard"]
    k_txt = (f"k* = {cp['kstar']:.4g} proposed, {cs['kstar']:.4g} standard")
    both_unstable = not cp["stable_at_1.17"] and not cs["stable_at_1.17"]
    modes = "; ".join(f"{r}: App. D {sel_d.plant_modes(r)}, 6-mode model "
                      f"{sel6.plant_modes(r)}, 10-mode model {sel10.plant_modes(r)}"
                      for r in READINGS)
    red = "; ".join(
        f"omega {w:g}: proposed {'stable' if c['proposed']['nominal'] < 0 else 'unstable'} "
        f"(tracking error {c['proposed']['ratio']:.2g}), standard "
        f"{'stable' if c['standard']['nominal'] < 0 else 'unstable'} "
        f"(tracking error {c['standard']['ratio']:.2g}); at 1.17 Delta_A proposed "
        f"{'stable' if c['proposed']['perturbed'] < 0 else 'unstable'}, standard "
        f"{'stable' if c['standard']['perturbed'] < 0 else 'unstable'}"
        for w, c in rd["cases"].items())
    return (
        "Printed App. D numbers evaluated as printed (OCR 'C' in A_x read as 0): the printed "
        f"controllers are nominally {'stable' if cp['nominal_stable'] else 'unstable'} / "
        f"{'stable' if cs['nominal_stable'] else 'unstable'} (abscissae "
        f"{cp['nominal_abscissa']:.3g}, {cs['nominal_abscissa']:.3g} 1/s) and lose stability "
        f"along A + k Delta_A at {k_txt}" + (
            ": both are unstable at 1.17 Delta_A, so the text's 'unlike the proposed scheme' "
            "is not what the printed numbers give" if both_unstable else "") +
        ".  With A_c = 0 (integrator only) the printed controllers cannot track a sine; our "
        "Theorem 6.3 redesign on the App. D matrices with the internal model at the reference "
        f"frequency (gamma = {rd['gamma']:.4g}): {red}.  Procedure 6.5.1, plant modes by "
        f"reading of Steps 4-5: {modes} (the verdict uses 'literal', the bound Step 4 "
        "prescribes); the text's 'i = 3' counts plant modes, App. D's first unmodeled mode "
        "is 4.  See docs/appendix-d.md and docs/linear.md."
    )


# ------------------------------------------------------------------ claim builders
def _nearest_rel(printed: tuple, computed: np.ndarray) -> list[tuple[complex, complex, float]]:
    """For each printed value the nearest computed one and the relative distance."""
    out = []
    for p in printed:
        j = int(np.argmin(np.abs(computed - p)))
        out.append((complex(p), complex(computed[j]), float(abs(computed[j] - p) /
                                                            max(abs(p), 1.0))))
    return out


def _table_a3_claims(d) -> list[Claim]:
    """App. D tip transfer function (A, B, C = e_1) against Table A.3."""
    C = np.zeros((1, d.A.shape[0]))
    C[0, 0] = 1.0
    poles = np.linalg.eigvals(d.A)
    zeros = np.asarray(control.ss(d.A, d.B, C, 0).zeros(), dtype=complex)
    out = []
    # Table A.3 prints one of each conjugate pair of poles ("-0.37745 +- 3.334j")
    pole_list = tuple(q for p in TABLE_A3_POLES for q in ((p,) if complex(p).imag == 0
                                                          else (p, complex(p).conjugate())))
    for kind, printed, comp in (("poles", pole_list, poles),
                                ("zeros", TABLE_A3_ZEROS, zeros)):
        near = _nearest_rel(printed, comp)
        worst = max(r for _, _, r in near)
        out.append(Claim(
            f"appD.tableA3.{kind}", f"Table A.3 / 6.6: the 14th-order model of App. D has the "
            f"{kind} of Table A.3", worst, "max relative distance",
            bool(worst <= 0.01 and len(comp) == len(printed)),
            f"{kind} of the printed App. D tip transfer function (A, B, C = e_1; "
            f"{len(comp)} computed, {len(printed)} printed; zeros by python-control), each "
            "printed value matched to the nearest computed one: " + ", ".join(
                f"{p.real:.5g}{p.imag:+.5g}j -> {c.real:.5g}{c.imag:+.5g}j" for p, c, _ in near)
            + "; holds if every relative distance (|.| / max(|printed|, 1)) <= 1 % and the "
            "counts agree"))
    return out


def _delta_readings(d) -> list[Claim]:
    """Readings of '1.17 Delta_A' (6.6): which part of A it perturbs, and its sign."""
    nx = d.n_x
    D = d.Delta_A
    Dx = np.zeros_like(D)
    Dx[:nx, :nx] = D[:nx, :nx]
    Dv = D - Dx
    readings = (("", D, "A + 1.17 diag(Delta_A_x, Delta_A_v) as printed"),
                (".plant_only", Dx, "A + 1.17 diag(Delta_A_x, 0): only the plant of (6.11)"),
                (".unmodeled_only", Dv, "A + 1.17 diag(0, Delta_A_v): only the unmodeled "
                                        "dynamics"),
                (".negative", -D, "A - 1.17 Delta_A (the sign of the random values is not "
                                  "stated)"))
    out = []
    res = {}
    for key, Dk, _text in readings:
        vals = {}
        for name, ctrl in d.controllers.items():
            cl0 = np.asarray(closed_loop(d.A, d.B, ctrl, nx).A)
            Dfull = np.zeros_like(cl0)
            Dfull[:D.shape[0], :D.shape[0]] = Dk
            ks = critical_scale((cl0, Dfull), k_max=10.0, grid=400)
            vals[name] = (spectral_abscissa(cl0 + 1.17 * Dfull), ks.k_star)
        res[key] = vals
    side = "; ".join(
        f"{key or 'as printed'}: k* {v['proposed'][1]:.4g} / {v['standard'][1]:.4g}"
        for key, v in res.items())
    for key, _, text in readings:
        v = res[key]
        ok = bool(v["proposed"][0] < 0 <= v["standard"][0])
        out.append(Claim(
            f"appD.delta_1.17{key}", "6.6: 'if Delta_A is modified to 1.17 Delta_A, unlike the "
            "proposed scheme, the standard model becomes unstable'",
            f"abscissa {v['proposed'][0]:.4g} (proposed), {v['standard'][0]:.4g} (standard)",
            "1/s", ok,
            f"reading: {text}; printed controllers on the full printed 14-state system; "
            "holds if the proposed loop is stable (abscissa < 0) and the standard one is not.  "
            f"Critical scale k* (proposed / standard, scan of 400 points on (0, 10]): {side}.  "
            + ("The verdict uses this reading (the perturbation as printed)." if key == "" else
               "A variant of appD.delta_1.17.")))
    return out


def _mode_selection_claims(prefix: str, sel, what: str, extra: str = "") -> list[Claim]:
    side = ", ".join(f"{r}: {sel.plant_modes(r)}" for r in READINGS)
    rows = "; ".join(
        f"i = {r.i}: gamma_v literal {r.gamma_v_literal:.3g} / exact {r.gamma_v_exact:.3g} / "
        f"general {r.gamma_v_bound:.3g}, gamma_opt {r.gamma_opt_thesis:.4g}"
        for r in sel.rows if r.gamma_v_exact > 0)
    out = []
    for r in READINGS:
        pm = sel.plant_modes(r)
        out.append(Claim(
            prefix + ("" if r == "literal" else f".{r}"),
            "6.6: 'the minimum value for i was found to be three ... three modes (6 - 3) are "
            "uncertainty'; App. D's plant holds modes 1-3 (first unmodeled mode 4)",
            pm, "plant modes", pm == 3,
            f"procedure 6.5.1 on {what}, z = [y; u]; reading '{r}': {READING_TEXT[r]}.  Plant "
            f"modes by reading: {side}" + (f"; {extra}" if extra else "") + f".  Table: {rows}. "
            "Holds if 3 plant modes (App. D); the text's 'i = 3' counts plant modes.  "
            + ("The verdict uses this reading: Step 4 of 6.5.1 prescribes (6.15)." if r ==
               "literal" else f"A variant of {prefix}.")))
    return out


def _position_map_norm(blocks) -> float:
    """||sum_k n0_k / (s^2 + 2 zeta_k omega_k s + omega_k^2)||_inf: the unmodeled dynamics
    with the position output C_k = (phi_k, 0) of the proof of Thm 6.2 (n0_k = beta phi_k'
    phi_k is the static numerator of block k)."""
    n = len(blocks)
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, 1))
    C = np.zeros((1, 2 * n))
    for k, b in enumerate(blocks):
        A[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[0.0, 1.0], [-b.omega**2, -2 * b.zeta * b.omega]]
        B[2 * k + 1, 0] = 1.0
        C[0, 2 * k] = b.n0
    return hinf_norm(A, B, C).norm


def _bound_claims(s4, un4, d) -> list[Claim]:
    """Thm 6.2: (6.15) literally on C_v and on the position map; the general form (a fact);
    the Hankel estimate of the proof in two readings."""
    from ..linear.unmodeled import unmodeled_norms

    sd = d.split
    und = unmodeled_norms(sd.A_v, sd.B_v, sd.C_v, block_tol=1e-3, first_index=4)
    out = []
    vals = {}
    for name, un in (("model", un4), ("appD", und)):
        b0 = un.blocks[0]
        lit = abs(b0.n0) / (b0.zeta * b0.omega**2)
        vals[name] = {"lit": lit, "exact": un.exact, "pos": _position_map_norm(un.blocks),
                      "general": un.bound_6_15, "first": un.first_block,
                      "s1": un.hsv1}
    m, a = vals["model"], vals["appD"]
    out.append(Claim(
        "ch6.bound_6_15", "Theorem 6.2: ||Delta||_inf <= |beta phi_i' phi_i| / (xi_i omega_i^2) "
        "(6.15), Delta the unmodeled dynamics (6.12) with output y_v = C_v v",
        m["lit"] / m["exact"], "bound / exact", bool(m["lit"] >= m["exact"] and
                                                     a["lit"] >= a["exact"]),
        "(6.15) as printed, beta phi_i' phi_i read as the static numerator n_0 of the first "
        "unmodeled block's transfer function (what it is for the block of (6.6)), against the "
        "exact H-infinity norm of (A_v, B_v, C_v) with the output C_v of (6.12) (first row of "
        f"A_xv): 6-mode default arm, modes 4-6: bound {m['lit']:.6g}, exact {m['exact']:.6g}; "
        f"printed App. D: bound {a['lit']:.6g}, exact {a['exact']:.6g}.  Holds if bound >= "
        "exact for both.  The verdict uses this reading (the theorem's Delta is that of "
        "Fig. 6.1 / (6.12)); ch6.bound_6_15.position and .general are the other readings",
        figure="figF_unmodeled"))
    out.append(Claim(
        "ch6.bound_6_15.position", "Theorem 6.2 (6.15) on the position map of its proof "
        "(C_i = (phi_i(L0), 0), B_i = beta (0, phi_i'(L0)))", m["lit"] / m["pos"],
        "bound / exact", bool(m["lit"] >= m["pos"] and a["lit"] >= a["pos"]),
        "unmodeled dynamics with per-block transfer n_0,k / (s^2 + 2 zeta_k omega_k s + "
        "omega_k^2) (position output of the proof, all blocks k = i..m), exact norm by "
        f"Bruinsma-Steinbuch: model {m['pos']:.6g} (bound {m['lit']:.6g}), App. D "
        f"{a['pos']:.6g} (bound {a['lit']:.6g}); holds if bound >= exact for both.  A variant "
        "of ch6.bound_6_15"))
    out.append(Claim(
        "ch6.bound_6_15.general", "Theorem 6.2 in the general form of flexhinf "
        "(|n_0|/(zeta omega^2) + |n_1|/(zeta omega), first block)", m["general"] / m["first"],
        "bound / first-block norm", True,
        "a fact by construction, not a verdict: for zeta <= 0.866 each term bounds the peak of "
        "its own single-term transfer function, so the sum bounds the first block's norm "
        "(triangle inequality; docs/linear.md).  Measured: model first block "
        f"{m['first']:.6g}, bound {m['general']:.6g}, whole ||Delta|| {m['exact']:.6g}; "
        f"App. D first block {a['first']:.6g}, bound {a['general']:.6g}, whole "
        f"{a['exact']:.6g}"))
    r1 = m["exact"] / (2 * m["s1"])
    r2 = m["exact"] / (2 * m["s1"] ** 2)
    out.append(Claim(
        "ch6.norm_2gamma1sq", "proof of Thm 6.2: ||Delta||_inf ~ 2 gamma_1^2, gamma_1 = "
        "max sqrt(lambda_i(Gamma^2)), Gamma^2 = W_c = W_o (balanced)", r1,
        "exact / (2 gamma_1^2)", bool(abs(r1 - 1) < 0.2),
        "reading as written: Gamma^2 is the (equal) balanced Gramian, whose eigenvalues are "
        "the Hankel singular values sigma_k, so gamma_1^2 = sigma_1 and 2 gamma_1^2 = 2 sigma_1 "
        f"(Gawronski's estimate).  6-mode default arm, modes 4-6: exact {m['exact']:.6g}, "
        f"2 sigma_1 = {2 * m['s1']:.6g}; App. D: exact / (2 sigma_1) = "
        f"{a['exact'] / (2 * a['s1']):.4f}.  Holds if within 20 %.  The verdict uses this "
        "reading; ch6.norm_2gamma1sq.hsv_squared is the other"))
    out.append(Claim(
        "ch6.norm_2gamma1sq.hsv_squared", "proof of Thm 6.2 read with gamma_1 = sigma_1 (the "
        "largest Hankel singular value itself): ||Delta||_inf ~ 2 sigma_1^2", r2,
        "exact / (2 sigma_1^2)", bool(abs(r2 - 1) < 0.2),
        f"2 sigma_1^2 = {2 * m['s1'] ** 2:.6g} against the exact {m['exact']:.6g} (6-mode "
        "model); dimensionally inconsistent (sigma_1 has the unit of the norm); holds if "
        "within 20 %.  A variant of ch6.norm_2gamma1sq"))
    return out


def _effort_claims(sp: dict, ss_: dict, t_end: float, npts: int) -> list[Claim]:
    """Fig. 6.7: control effort of the printed designs for the unit step."""
    t = sp["t"]
    peak = {k: float(np.max(np.abs(s["u"]))) for k, s in (("proposed", sp), ("standard", ss_))}
    rms = {k: float(np.sqrt(np.trapezoid(s["u"] ** 2, t) / (t[-1] - t[0])))
           for k, s in (("proposed", sp), ("standard", ss_))}
    how = (f"nominal printed loops, unit step, t in [0, {t_end:g}] s ({npts} points): peak "
           f"|u| {peak['proposed']:.4g} (proposed) vs {peak['standard']:.4g} (standard) N m; "
           f"rms {rms['proposed']:.4g} vs {rms['standard']:.4g} N m")
    thesis = "Fig. 6.7: the standard design requires a higher control effort"
    return [
        Claim("ch6.step.effort", thesis, rms["standard"] / rms["proposed"],
              "rms ratio standard / proposed",
              bool(peak["standard"] > peak["proposed"] and rms["standard"] > rms["proposed"]),
              how + "; holds if the standard design's peak and rms torque both exceed the "
                    "proposed one's (the verdict; .peak and .rms are the single readings)",
              figure="fig6_7"),
        Claim("ch6.step.effort.peak", thesis + " (peak torque)",
              peak["standard"] / peak["proposed"], "peak ratio standard / proposed",
              bool(peak["standard"] > peak["proposed"]), how + "; holds if the ratio > 1",
              figure="fig6_7"),
        Claim("ch6.step.effort.rms", thesis + " (rms torque)", rms["standard"] / rms["proposed"],
              "rms ratio standard / proposed", bool(rms["standard"] > rms["proposed"]),
              how + "; holds if the ratio > 1", figure="fig6_7"),
    ]


def _redesign_appendix_d(d, sel_d) -> dict:
    """Theorem 6.3 on the App. D plant (i = 4) with the internal model at each reference
    frequency: proposed (K = A_xv, gamma between gamma_opt and 1/gamma_v of Step 4) and
    standard (the plant alone, gamma = inf); each evaluated on the full printed system,
    nominal and at A + 1.17 Delta_A."""
    s = d.split
    row = next(r for r in sel_d.rows if r.i == 4)
    gv = row.gamma_v_literal
    go = optimal_gamma(s.A_x, s.B_x, s.A_xv, s.C_x).gamma_opt
    gam = default_gamma(go, gv)
    out: dict = {"gamma": gam, "gamma_opt": go, "inv_gv": 1.0 / gv, "cases": {}}
    for w in (0.0, 1.0, 4.0):
        case = {}
        for key, g in (("proposed", gam), ("standard", math.inf)):
            r = design_regulator(s, gamma=g, frequencies=(w,))
            cl0 = closed_loop(d.A, d.B, r.controller, d.n_x)
            a0 = spectral_abscissa(np.asarray(cl0.A))
            cl1 = closed_loop(d.A + 1.17 * d.Delta_A, d.B, r.controller, d.n_x)
            a1 = spectral_abscissa(np.asarray(cl1.A))
            case[key] = {
                "nominal": a0, "perturbed": a1,
                "ratio": float(abs(1.0 - cl0[0, 0](1j * w))) if a0 < 0 else math.nan,
                "ratio_perturbed": float(abs(1.0 - cl1[0, 0](1j * w))) if a1 < 0
                else math.nan,
                "coupling": [c.ratio for c in r.coupling], "sylvester": r.sylvester_residual,
                "lmi_max_eig": r.lmi_max_eig, "W_min_eig": r.W_min_eig}
        out["cases"][w] = case
    return out


def _num(x: float) -> float | None:
    """A measured value, or None where it does not exist (e.g. no steady state: unstable)."""
    return None if x is None or not math.isfinite(x) else float(x)


def _sine_claims(d, cp: dict, cs: dict, rd: dict) -> list[Claim]:
    out = []
    printed_ac_zero = all(np.all(np.asarray(c.A) == 0) for c in d.controllers.values())
    how_rd = (f"our Theorem 6.3 redesign on the printed App. D plant (i = 4) with the internal "
              f"model at the reference frequency: proposed K = A_xv, gamma = {rd['gamma']:.4g} "
              f"(geometric mean of gamma_opt = {rd['gamma_opt']:.4g} and 1/gamma_v = "
              f"{rd['inv_gv']:.4g}, Step 4 literal), standard = the plant alone (gamma = inf), "
              "same z = [y; u]; closed on the full printed 14-state system")
    fig = {1.0: "fig6_9", 4.0: "fig6_13"}
    for w in (1.0, 4.0):
        c = rd["cases"][w]
        for key in ("proposed", "standard"):
            v = c[key]
            ok = bool(v["nominal"] < 0 and v["ratio"] < 0.05)
            if key == "proposed" or w == 1.0:
                out.append(Claim(
                    f"ch6.sine{w:g}.tracking.{key}", f"6.6: the {key} design tracks a sine of "
                    f"omega_r = {w:g} rad/s", _num(v["ratio"]), "|1 - T(j omega)|", ok,
                    how_rd + f"; nominal abscissa {v['nominal']:.4g} 1/s, steady-state error "
                    "amplitude per unit reference |1 - T(j omega)| (T reference -> tip); holds "
                    f"if stable and < 0.05.  At 1.17 Delta_A: abscissa {v['perturbed']:.4g} "
                    f"1/s (claim ch6.sine{w:g}.tracking.{key}.1.17)", figure=fig[w]))
                okp = bool(v["perturbed"] < 0 and v["ratio_perturbed"] < 0.05)
                out.append(Claim(
                    f"ch6.sine{w:g}.tracking.{key}.1.17", f"6.6: the {key} design tracks a sine "
                    f"of omega_r = {w:g} rad/s under 1.17 Delta_A", _num(v["ratio_perturbed"]),
                    "|1 - T(j omega)|", okp,
                    how_rd + f", at A + 1.17 Delta_A: abscissa {v['perturbed']:.4g} 1/s; holds "
                    "if stable and < 0.05.  A variant (perturbed plant) of "
                    f"ch6.sine{w:g}.tracking.{key}", figure=fig[w]))
            r_pr = (cp if key == "proposed" else cs)["sine_error_ratio"][str(w)]
            out.append(Claim(
                f"appD.sine{w:g}.tracking.{key}", f"App. D prints only step controllers "
                f"(A_c = 0): the printed {key} loop cannot track a sine of {w:g} rad/s",
                _num(r_pr), "|1 - T(j omega)|", printed_ac_zero,
                "a fact by construction (internal-model principle): an integrator (A_c = 0) "
                "gives |1 - T(j omega)| > 0 for omega > 0; measured on the printed nominal "
                "loop; holds if the printed A_c is 0", figure=fig[w]))
    c4 = rd["cases"][4.0]
    std, prop = c4["standard"], c4["proposed"]
    out.append(Claim(
        "ch6.sine4.standard_unstable", "6.6: with omega_r = 4 the standard design results in "
        "instability, the proposed one regulates in a stable manner",
        f"abscissa {prop['nominal']:.4g} (proposed), {std['nominal']:.4g} (standard)", "1/s",
        bool(std["nominal"] >= 0 and prop["nominal"] < 0),
        how_rd + ", internal model at 4 rad/s, nominal plant; holds if the standard loop is "
        "unstable and the proposed one stable.  Our redesign fixes W, the decay rate and gamma "
        "(not printed for the sine designs), so the verdict is about this redesign.  At "
        f"1.17 Delta_A: {prop['perturbed']:.4g} / {std['perturbed']:.4g} 1/s (claim "
        ".1.17)", figure="fig6_13"))
    out.append(Claim(
        "ch6.sine4.standard_unstable.1.17", "6.6: with omega_r = 4 (and the perturbation "
        "1.17 Delta_A) the standard design is unstable, the proposed one stable",
        f"abscissa {prop['perturbed']:.4g} (proposed), {std['perturbed']:.4g} (standard)",
        "1/s", bool(std["perturbed"] >= 0 and prop["perturbed"] < 0),
        how_rd + ", internal model at 4 rad/s, at A + 1.17 Delta_A; holds if the standard "
        "loop is unstable and the proposed one stable.  A variant of "
        "ch6.sine4.standard_unstable", figure="fig6_13"))
    out.append(Claim(
        "appD.sine4.standard_unstable", "6.6: with omega_r = 4 the standard design results in "
        "instability (printed controllers)", cs["nominal_abscissa"], "1/s (standard, nominal)",
        None,
        "not determined from the printed data: App. D prints no omega_r = 4 controller (A_c = "
        "0 in both), and a linear loop's stability does not depend on its reference (the "
        f"printed standard loop has abscissa {cs['nominal_abscissa']:.4g} 1/s for every "
        "reference); see ch6.sine4.standard_unstable for the redesign", figure="fig6_13"))
    # Thm 6.3 solvability on the App. D data
    ok = True
    parts = []
    for w, c in rd["cases"].items():
        v = c["proposed"]
        okw = bool(all(r > 1 for r in v["coupling"]) and v["sylvester"] < 1e-8
                   and v["lmi_max_eig"] < 0 and v["W_min_eig"] > 0)
        ok &= okw
        parts.append(f"omega {w:g}: coupling ratio {min(v['coupling']):.4g}, Sylvester "
                     f"residual {v['sylvester']:.1e}, LMI max eig {v['lmi_max_eig']:.3g}, "
                     f"min eig W {v['W_min_eig']:.3g}")
    out.append(Claim(
        "appD.thm6_3_solvable", "Theorem 6.3: the coupling condition (6.20) holds and L "
        "(6.24), W (6.25) exist for the App. D data", min(min(c["proposed"]["coupling"])
                                                        for c in rd["cases"].values()),
        "min coupling ratio", bool(ok),
        f"(6.20)-(6.25) on the printed App. D plant (i = 4), K = A_xv, gamma = "
        f"{rd['gamma']:.4g}, internal model at omega = 0, 1, 4: " + "; ".join(parts) +
        "; holds if the coupling ratio gamma^2 |T B_x|^2 / |T K|^2 > 1, the Sylvester residual "
        "< 1e-8 and W > 0 with (6.25) < 0 (verified eigenvalues) at every omega"))
    return out
