r"""Issue 10 item 7: the Ch. 5 / Ch. 7 large-step comparisons redone on the stiffened truth
model (chapter key ``stiffened``; every claim id ends in ``.stiffened``).

The regulators are those of :mod:`flexhinf.experiments.ch5` / ``ch7`` (designed on the
thesis model (2.2): one mode in the design coordinates (5.3), resp. six modes in the modal
coordinates (6.7)), simulated on the *stiffened* model (:mod:`flexhinf.models.stiffened`:
centrifugal stiffening and the link's own centrifugal terms) with :data:`TRUTH_MODES`
modes and the thesis's Coulomb friction; the ``stiffened_design`` claims (an extension)
design on the stiffened model itself (the HJI engine takes its polynomial expansion, which
has the structure of the thesis model).

Validity: a run is ``outside_validity`` -- never unstable -- when the truth model's mass
matrix M(delta) loses definiteness (1 + (delta' N delta) [M0^-1]_00 <= 1e-3) or the tip
deflection |Phi_e' delta| passes :data:`DEFLECTION_BOUND` x L0.  A largest stable step whose
stable interval ends at the validity limit (or at the scan limit) is only a *lower bound*
of the model's stability boundary; verdicts are decided with that reading (exact values
only where an instability ended the interval), and undecidable otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from ..models.arm import ArmModel
from . import maxstep as MS
from . import steps
from .base import ChapterResult, Claim, FigureOut, RunContext
from .maxstep import Bound
from .plotting import longest, reference_band, status_of

TWO_PI = MS.TWO_PI
TRUTH_MODES = 10
DEFLECTION_BOUND = 0.1
SUFFIX = ".stiffened"


def _scan(ctx: RunContext) -> dict[str, Any]:
    return ctx.resolution(
        {"amp_min": 0.05, "amp_step": 0.5, "resolution": 0.05, "horizon": 20.0,
         "amp_max": 7.0},
        {"amp_min": 0.05, "amp_step": 0.25, "resolution": 0.01, "horizon": 30.0,
         "amp_max": 7.0},
        {"amp_min": 0.05, "amp_step": 0.1, "resolution": 0.005, "horizon": 40.0,
         "amp_max": 13.0})


def configs(ctx: RunContext) -> dict[str, dict[str, Any]]:
    """The step-search configurations of this section, by key."""
    truth = dict(sim_modes=TRUTH_MODES, plant_kind="stiffened",
                 deflection_bound=DEFLECTION_BOUND, **_scan(ctx))
    b5 = dict(chapter="ch5", gamma=10.0, weight=5.0, **truth)
    b7 = dict(chapter="ch7", gamma=0.0, weight=5.0, i=4, perturbation=0.0, **truth)
    c: dict[str, dict[str, Any]] = {}
    for k in (1, 2, 3, 5):
        c[f"ch5.o{k}"] = steps.config(order=k, **b5)
    for k in (1, 3):
        c[f"ch5.o{k}.nopert"] = steps.config(order=k, **{**b5, "perturbation": 0.0})
        c[f"ch5.o{k}.ds"] = steps.config(order=k, design_kind="stiffened", **b5)
    for k in (1, 2, 3):
        c[f"ch7.o{k}"] = steps.config(order=k, **b7)
    for k in (1, 3):
        c[f"ch7.o{k}.ds"] = steps.config(order=k, design_kind="stiffened", **b7)
    return c


# ----------------------------------------------------------------------------- chapter
def run(ctx: RunContext) -> ChapterResult:
    """Claims and figures of the large-motion comparisons on the stiffened model."""
    out = ChapterResult("stiffened", "Large motions on a valid model: the Ch. 5 / Ch. 7 "
                        "comparisons on the stiffened truth model (extension, issue 10)")
    cfgs = configs(ctx)
    srch = steps.Searches(ctx, cfgs, name="stiffened")
    res = srch.resolution
    B = {k: Bound(srch.rows[k]) for k in cfgs}
    how = srch.how
    crit = ("; a largest stable step that ends at the model's validity limit is a lower "
            "bound (undecidable below the threshold)")
    _ch5_claims(out, B, how, res, crit)
    _ch7_claims(out, B, how, res, crit)
    _step_claims(out, cfgs)
    _mass_only_claims(out, cfgs)
    _roa(ctx, out, cfgs)
    _figure(out, cfgs, B)
    out.notes = (
        f"Truth model: the stiffened model with {TRUTH_MODES} modes and the thesis's Coulomb "
        "friction; controllers designed on the thesis model as in ch5 / ch7 (and, as an "
        "extension, on the stiffened model: *.stiffened_design.*). A run is outside the "
        f"model's validity (never unstable) when |w(L0)| > {100 * DEFLECTION_BOUND:g} % of "
        "L0 or M(delta) loses definiteness; values limited by it are lower bounds.")
    return out


def _ch5_claims(out: ChapterResult, B: dict[str, Bound], how: Any, res: float,
                crit: str) -> None:
    lin, o2, o3, o5 = B["ch5.o1"], B["ch5.o2"], B["ch5.o3"], B["ch5.o5"]
    out.claims.append(MS.step_claim(
        "ch5.max_step.linear" + SUFFIX,
        "Sec. 5.6.1 / Fig. 5.6: the linear H-infinity controller becomes unstable "
        "beyond a 3.6 rad step (here on the stiffened truth model)", lin, lin.near(3.6, 0.1),
        how("ch5.o1", "holds if an instability ends the stable interval within 10 % of "
            "3.6 rad" + crit)))
    out.claims.append(MS.step_claim(
        "ch5.max_step.order3" + SUFFIX,
        "Sec. 5.6.1 / Fig. 5.6: the third-order controller performs a 2 pi rad "
        "maneuver in a stable manner (stiffened truth model)", o3, o3.at_least(TWO_PI),
        how("ch5.o3", "holds if the largest stable step is >= 2 pi" + crit)))
    out.claims.append(MS.step_claim(
        "ch5.max_step.order2" + SUFFIX,
        "Sec. 5.6.1: the second-order controller does not improve considerably on the "
        "linear one (stiffened truth model)", o2, MS.order2_holds(o2, lin, None, res=res),
        how("ch5.o2", "holds if within 10 % of the linear controller's" + crit)))
    out.claims.append(MS.step_claim(
        "ch5.max_step.order5" + SUFFIX,
        "Sec. 5.6.1: the fifth-order controller performs identically to the "
        "third-order one (stiffened truth model)", o5, o5.close(o3, rel=0.1, res=res),
        how("ch5.o5", "holds if within 10 % of the third-order controller's" + crit)))
    ratio = o3.value / lin.value if lin.value and not math.isnan(lin.value) else math.nan
    out.claims.append(Claim(
        id="ch5.region_ratio" + SUFFIX,
        thesis="Sec. 5.7: the nonlinear controller's region of attraction is almost twice "
               "that of the linearised controller (stiffened truth model)",
        measured=(f"{'>= ' if o3.lower else ''}{ratio:.3f}" if not math.isnan(ratio)
                  and lin.exact else f"order 3: {o3.text()}; linear: {lin.text()}"),
        unit="", holds=MS.region_ratio_holds(o3, lin),
        how="largest stable step of the order-3 regulator / linear one (settings as "
            "ch5.max_step.*.stiffened); holds if in [1.5, 2.5]; a ratio is formed only when "
            "an instability ends the linear interval (otherwise both are lower bounds)"))
    n1, n3 = B["ch5.o1.nopert"], B["ch5.o3.nopert"]
    out.claims.append(Claim(
        id="ch5.hub_friction" + SUFFIX,
        thesis="Sec. 5.6.2 / Fig. 5.7: designed without friction, simulated with Coulomb "
               "friction, the third-order controller handles larger motions than the linear "
               "one (stiffened truth model)",
        measured=f"order 3: {n3.text()}; linear: {n1.text()}", unit="",
        holds=n1.less(n3, res=res),
        how=how("ch5.o3.nopert", "holds if the order-3 boundary exceeds the linear one by "
                "more than the resolution" + crit)))
    d1, d3 = B["ch5.o1.ds"], B["ch5.o3.ds"]
    out.claims.append(Claim(
        id="ch5.stiffened_design.order3" + SUFFIX,
        thesis="(extension) designed on the stiffened model itself, the third-order "
               "controller handles larger steps than the linear one on the stiffened truth",
        measured=f"order 3: {d3.text()}; linear: {d1.text()}", unit="",
        holds=d1.less(d3, res=res),
        how=how("ch5.o3.ds", "holds if the order-3 boundary exceeds the linear one by more "
                "than the resolution" + crit)))


def _ch7_claims(out: ChapterResult, B: dict[str, Bound], how: Any, res: float,
                crit: str) -> None:
    lin, o2, o3 = B["ch7.o1"], B["ch7.o2"], B["ch7.o3"]
    out.claims.append(MS.step_claim(
        "ch7.max_step.linear" + SUFFIX,
        "Sec. 7.7 / Figs. 7.5-7.6: the linearised controller results in instability "
        "for a 2 pi rad rotation of the hub (stiffened truth model)", lin, lin.below(TWO_PI),
        how("ch7.o1", "holds if an instability ends the stable interval below 2 pi" + crit)))
    out.claims.append(MS.step_claim(
        "ch7.max_step.order3" + SUFFIX,
        "Sec. 7.7 / Figs. 7.5-7.6: the third-order controller performs a complete "
        "rotation (2 pi) of the hub in a stable manner (stiffened truth model)", o3,
        o3.at_least(TWO_PI), how("ch7.o3", "holds if the largest stable step is >= 2 pi" + crit)))
    out.claims.append(MS.step_claim(
        "ch7.order2" + SUFFIX,
        "Sec. 7.7: the second-order controller did not improve the performance "
        "considerably (stiffened truth model)", o2, MS.order2_holds(o2, lin, None, res=res),
        how("ch7.o2", "holds if within 10 % of the linear one" + crit)))
    out.claims.append(Claim(
        id="ch7.larger_domain" + SUFFIX,
        thesis="Sec. 7.7: larger domain with the nonlinear controller than with the linear "
               "one (stiffened truth model)",
        measured=f"order 3: {o3.text()}; linear: {lin.text()}", unit="",
        holds=lin.less(o3, res=res),
        how=how("ch7.o3", "holds if the order-3 boundary exceeds the linear one by more "
                "than the resolution" + crit)))
    d1, d3 = B["ch7.o1.ds"], B["ch7.o3.ds"]
    out.claims.append(Claim(
        id="ch7.stiffened_design.order3" + SUFFIX,
        thesis="(extension) designed on the stiffened 6-mode model, the third-order "
               "controller has a larger domain than the linear one on the stiffened truth",
        measured=f"order 3: {d3.text()}; linear: {d1.text()}", unit="",
        holds=d1.less(d3, res=res),
        how=how("ch7.o3.ds", "holds if the order-3 boundary exceeds the linear one by more "
                "than the resolution" + crit)))


def _verdict(r: Any, crit: Any) -> str:
    if r.status == "outside_validity":
        return "outside_validity"
    return "stable" if crit.judge(r.t, r.tip_rad, r.reference, r.status) else "unstable"


def _step_claims(out: ChapterResult, cfgs: dict[str, dict[str, Any]]) -> None:
    for ch, steps_ in (("ch5", ((TWO_PI, "2pi"),)), ("ch7", ((math.pi, "pi"),
                                                             (TWO_PI, "2pi")))):
        c1, c3 = cfgs[f"{ch}.o1"], cfgs[f"{ch}.o3"]
        crit = steps.criterion(c1)
        for amp, name in steps_:
            r1, r3 = steps.response(c1, amp), steps.response(c3, amp)
            v1, v3 = _verdict(r1, crit), _verdict(r3, crit)
            expect = ("stable", "stable") if name == "pi" else ("stable", "unstable")
            if ch == "ch5":
                th = ("Sec. 5.6.1 / Fig. 5.6: the third-order controller performs a 2 pi step, "
                      "the linear one becomes unstable (stiffened truth model)")
            elif name == "pi":
                th = "Figs. 7.3-7.4: both controllers perform a pi rad rotation (stiffened)"
            else:
                th = ("Figs. 7.5-7.6: the third-order controller performs a 2 pi rotation, the "
                      "linear controller becomes unstable (stiffened truth model)")
            hold = (None if "outside_validity" in (v1, v3) else (v3, v1) == expect)
            out.claims.append(Claim(
                id=f"{ch}.step_{name}" + SUFFIX, thesis=th,
                measured=(f"order 3: {v3} (peak |w(L0)|/L0 {r3.peak_deflection:.3g}, "
                          f"{r3.status} at {r3.t_end:.3g} s); linear: {v1} (peak "
                          f"{r1.peak_deflection:.3g}, {r1.status} at {r1.t_end:.3g} s)"),
                unit="", holds=hold,
                how=steps.describe(c3) + f"; a {amp:.4g} rad step over 20 s; undecidable when "
                "either run leaves the model's validity",
                figure="figS_2pi" if name == "2pi" else None))


def _mass_only_claims(out: ChapterResult, cfgs: dict[str, dict[str, Any]]) -> None:
    """2 pi steps on the stiffened model trusted beyond the deflection bound (only the
    mass-matrix check): where the second-order truncation itself breaks down."""
    for ch in ("ch5", "ch7"):
        c1, c3 = ({**cfgs[f"{ch}.o{k}"], "deflection_bound": 0.0} for k in (1, 3))
        crit = steps.criterion(c1)
        r1, r3 = steps.response(c1, TWO_PI), steps.response(c3, TWO_PI)
        v1, v3 = _verdict(r1, crit), _verdict(r3, crit)
        out.claims.append(Claim(
            id=f"{ch}.step_2pi.mass_check_only" + SUFFIX,
            thesis=f"(extension) {'Sec. 5.6.1' if ch == 'ch5' else 'Figs. 7.5-7.6'}: 2 pi step, "
                   "third-order stable and linear unstable -- on the stiffened model trusted "
                   "beyond the 10 % deflection bound (only its mass matrix checked)",
            measured=(f"order 3: {v3} (peak |w(L0)|/L0 {r3.peak_deflection:.3g}, min "
                      f"det M(delta)/det M0 {r3.min_mass_denominator:.3g}); linear: {v1} "
                      f"({r1.message}; peak {r1.peak_deflection:.3g})"), unit="",
            holds=None if "outside_validity" in (v1, v3) else (v3, v1) == ("stable",
                                                                           "unstable"),
            how=steps.describe(c3) + "; no deflection bound: a run is outside the model's "
            "validity only where M(delta) loses definiteness (det M(delta) / det M0 = "
            "1 + (delta' N delta)[M0^-1]_00 <= 1e-3), i.e. where the second-order truncation "
            "of the stiffened model breaks down; deflections of this size are far outside "
            "any assumed-modes model (informational; undecidable when a run breaks down)"))


def _roa(ctx: RunContext, out: ChapterResult, cfgs: dict[str, dict[str, Any]]) -> None:
    from ..analysis.domains import roa_slice
    nx, ny = ctx.resolution((7, 5), (15, 11), (31, 21))
    xs = np.linspace(-15.0, 15.0, nx)
    ys = np.linspace(-10.0, 10.0, ny)
    fr = {}
    for key, lab in (("ch7.o1", "linear"), ("ch7.o3", "order 3")):
        loop = steps.closed_loop(cfgs[key], 0.0)
        m = cast(ArmModel, loop.plant).m  # the nonlinear arm: the hub velocity is m + 1
        sl = roa_slice(loop, i_index=0, j_index=m + 1, xs=cast("Sequence[float]", xs),
                       ys=cast("Sequence[float]", ys), horizon=30.0, tol=5e-2,
                       state_bound=None, deflection_bound=DEFLECTION_BOUND)
        fr[lab] = sl.fractions()
    s1, s3 = fr["linear"], fr["order 3"]
    if s3["stable"] > s1["stable"] + s1["outside_validity"]:
        hold: bool | None = True
    elif s3["stable"] + s3["outside_validity"] <= s1["stable"]:
        hold = False
    else:
        hold = None
    out.claims.append(Claim(
        id="ch7.roa_slice" + SUFFIX,
        thesis="Sec. 7.7: the nonlinear controller has a larger domain of attraction than the "
               "linear one (stiffened truth model)",
        measured="; ".join(f"{lab}: stable {v['stable']:.3f}, unstable {v['unstable']:.3f}, "
                           f"outside validity {v['outside_validity']:.3f}"
                           for lab, v in fr.items()),
        unit="fractions of the grid", holds=hold,
        how=f"slice of ch7.roa_slice ({nx} x {ny} grid of theta(0) in [-15, 15] rad, "
            f"theta'(0) in [-10, 10] rad/s, 30 s) on the stiffened {TRUTH_MODES}-mode truth "
            f"model; outside validity when |w(L0)| > {100 * DEFLECTION_BOUND:g} % L0 or "
            "M(delta) loses definiteness; holds if the order-3 stable fraction exceeds the "
            "linear one even if every invalid linear point were stable, fails if it cannot "
            "exceed it even if every invalid order-3 point were stable, else undecidable"))


def _figure(out: ChapterResult, cfgs: dict[str, dict[str, Any]], B: dict[str, Bound]) -> None:
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for key, lab, style in (("ch5.o3", "Ch. 5 order 3", "-"), ("ch5.o1", "Ch. 5 linear", "--"),
                            ("ch7.o3", "Ch. 7 order 3", "-"), ("ch7.o1", "Ch. 7 linear", "--")):
        r = steps.response(cfgs[key], TWO_PI)
        a1.plot(r.t, r.tip_rad, style,
                label=f"{lab} ({status_of(r, steps.criterion(cfgs[key]))})")
        defl = np.abs(r.tip_rad - r.x[:, 0])
        a2.plot(r.t, defl, style, label=lab)
    ref = longest([steps.response(cfgs[k], TWO_PI) for k in ("ch5.o3", "ch5.o1", "ch7.o3",
                                                             "ch7.o1")])
    crit = steps.criterion(cfgs["ch7.o3"])
    reference_band(a1, ref.t, ref.reference, abs_tol=crit.abs_tol, rel_tol=crit.rel_tol,
                   window=crit.window)
    a1.set(title="2 pi step on the stiffened truth model: tip (rad)", xlabel="time (s)")
    a2.axhline(DEFLECTION_BOUND, color="r", lw=0.8, ls=":", label="validity bound")
    a2.set(title="|w(L0)| / L0", xlabel="time (s)", yscale="log")
    a1.legend(fontsize=7)
    a2.legend(fontsize=7)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    out.figures.append(FigureOut(
        "figS_2pi", fig, f"2 pi steps of the Ch. 5 / Ch. 7 regulators (designed on the thesis "
        f"model) on the stiffened {TRUTH_MODES}-mode truth model; the runs stop where they "
        f"leave the model's validity (|w(L0)| > {100 * DEFLECTION_BOUND:g} % L0)."))
