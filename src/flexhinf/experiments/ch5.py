"""Chapter 5: nonlinear H-infinity set-point regulation of the one-mode arm (5.6)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from . import maxstep as MS
from . import steps
from .base import ChapterResult, Claim, FigureOut, RunContext
from .plotting import longest, reference_band, status_of

if TYPE_CHECKING:
    from ..hji.regulators import DisturbanceModel

TWO_PI = MS.TWO_PI
_resp = steps.response
_f = steps.fmt_step
ORDERS = (1, 2, 3, 5)


#: the two readings of the Ch. 5 design disturbance: (key prefix, claim-id suffix)
READINGS: dict[DisturbanceModel, tuple[str, str]] = {"additive": ("", ""),
                                                     "parametric": ("par.", ".parametric")}
WEIGHTS = (1.0, 5.0, 10.0)
GAMMAS = (3.0, 10.0)


def _cfgs(ctx: RunContext) -> dict[str, dict[str, Any]]:
    r = steps.resolution_settings(ctx)
    base = dict(chapter="ch5", gamma=10.0, weight=5.0, sim_modes=1, disturbance="additive",
                **r)
    c: dict[str, dict[str, Any]] = {}
    for k in ORDERS:
        c[f"o{k}"] = steps.config(order=k, **base)
        c[f"o{k}.lim"] = steps.config(order=k, torque_limit=steps.REALISTIC_TORQUE, **base)
    for k in (1, 3):
        # designs with the Coulomb sigmoid stay on the parametric reading: with the additive
        # channel their gamma_opt (70.9 at rho = 5) is far above the printed gamma = 10
        fd = {**base, "disturbance": "parametric"}
        c[f"o{k}.fd"] = steps.config(order=k, friction_design=True, **fd)
        c[f"o{k}.fd.lim"] = steps.config(order=k, friction_design=True,
                                         torque_limit=steps.REALISTIC_TORQUE, **fd)
        c[f"o{k}.nopert"] = steps.config(order=k, perturbation=0.0, **base)
        c[f"o{k}.nopert.lim"] = steps.config(order=k, perturbation=0.0,
                                             torque_limit=steps.REALISTIC_TORQUE, **base)
        for tl in (5.0, 10.0):
            c[f"o{k}.tl{tl:g}"] = steps.config(order=k, torque_limit=tl, **base)
        for w in (1.0, 10.0):
            c[f"o{k}.w{w:g}"] = steps.config(order=k, **{**base, "weight": w})
    c["o3.g3"] = steps.config(order=3, **{**base, "gamma": 3.0})
    # additive reading: gamma = 3 is infeasible at rho = 5 (gamma_opt 3.77); rho = 1 is the
    # printed weight where both printed gammas are feasible
    c["o3.g3.w1"] = steps.config(order=3, **{**base, "gamma": 3.0, "weight": 1.0})
    # the parametric reading (variant): the searches its claims need
    # (budget: the variant has no rho = 1 and no torque-limited hub-friction searches)
    for key in ("o1", "o3", "o1.lim", "o3.lim", "o3.g3", "o3.w10", "o1.nopert",
                "o3.nopert"):
        c["par." + key] = {**c[key], "disturbance": "parametric"}
    return c


def run(ctx: RunContext) -> ChapterResult:
    """Claims and figures of Sec. 5.6."""
    out = ChapterResult("ch5", "Chapter 5: nonlinear H-infinity set-point regulation (one mode)")
    cfgs = _cfgs(ctx)
    srch = steps.Searches(ctx, cfgs, name="ch5")
    out.claims.append(_gamma_opt_claim(cfgs))
    out.claims.extend(_detectability_claims(cfgs))
    for reading in READINGS:
        _reading_claims(out, cfgs, srch, reading)
    ms, how = srch.value, srch.how
    out.claims.append(_order4_claim(cfgs))
    # design with friction (the 5.6.1 model taken literally)
    for lim, suffix in (("", ""), (".lim", ".limited")):
        v1, v3 = ms("o1.fd" + lim), ms("o3.fd" + lim)
        out.claims.append(Claim(
            id="ch5.friction_in_design.order3" + suffix,
            thesis="Sec. 5.6.1: designed on the model (5.1) (Coulomb amplitude uncertain), the "
                   "third-order controller performs a 2 pi maneuver and beats the linear one",
            measured=f"order 3: {_f(v3)} rad, linear: {_f(v1)} rad", unit="",
            holds=None if math.isnan(v3) else (v3 >= TWO_PI and (math.isnan(v1) or v3 > v1)),
            how=how("o3.fd" + lim, "parametric disturbance reading (with the additive one "
                    "gamma = 10 is infeasible for this design model, see ch5.gamma_opt); "
                    "the Taylor series of the sigmoid C tanh(kappa w/2) converges "
                    "only for |w| < pi/kappa = 0.21 rad/s, so its cubic and quintic terms dominate "
                    "the law at large hub speeds; holds if order 3 >= 2 pi and > linear")))
    # torque-limit sensitivity (not a thesis claim: context for the max-step claims)
    sens = {tl: (ms(f"o1.tl{tl:g}"), ms(f"o3.tl{tl:g}")) for tl in (5.0, 10.0)}
    sens[steps.REALISTIC_TORQUE] = (ms("o1.lim"), ms("o3.lim"))
    sens[math.inf] = (ms("o1"), ms("o3"))
    out.claims.append(Claim(
        id="ch5.torque_limit_sensitivity",
        thesis="(not printed) the maximum stable steps depend on the torque limit, which the "
               "thesis does not state",
        measured="; ".join(f"{'none' if math.isinf(t) else f'{t:g} N m'}: linear {_f(a)}, "
                           f"order 3 {_f(b)} rad" for t, (a, b) in sorted(sens.items())),
        unit="", holds=None,
        how="largest stable steps of the linear and order-3 regulators for torque limits 5, 10, "
            "20 N m and none (other settings as ch5.max_step.*); informational"))

    # -------------------------------------------------------------------- figures
    _figures(ctx, out, cfgs, srch)
    out.notes = (
        "Readings chosen (the thesis does not print them): the design model is the one-mode "
        "arm in the design coordinates (5.3) WITHOUT the Coulomb sigmoid (its Taylor series "
        "converges only for |theta'| < 0.21 rad/s; designs with it are reported separately as "
        "ch5.friction_in_design.*); the disturbance enters additively on the four design "
        "states (G_1 = [I_4; 0] of (5.13), the thesis's reading: the claims without a reading "
        "suffix), and, as a variant, as the parametric model (5.1)-(5.2) (claims ending in "
        "'.parametric'; it vanishes at x = 0, so there gamma_opt = 0 and the linear law is the "
        "LQR law whatever gamma); the "
        "printed z = [e, u] is not well posed (the integrator is undetectable), so "
        "z = [rho e; rho xi; u] with rho = 5, gamma = 10 unless stated. The simulated arm has "
        "Coulomb friction and the 20 % sine perturbation of 5.6.1.\n\n"
        "The arm model is odd (f(-x) = -f(x) without friction's even part), so the even-degree "
        "terms of u* vanish: the order-2 law equals the linear law and order 4 equals order 3, "
        "which is why the thesis saw no gain from order 2.\n\n"
        "Maximum stable steps are reported without a torque limit (runs demanding more than "
        f"{steps.TORQUE_CAP:g} N m are counted unstable) and with a {steps.REALISTIC_TORQUE:g} N m "
        "limit; ch5.torque_limit_sensitivity lists more limits.")
    return out


def _gamma_opt_claim(cfgs: dict[str, dict[str, Any]]) -> Claim:
    """gamma_opt of the linearised Ch. 5 design for each output weight, both readings."""
    from ..hji.regulators import ch5_gamma_opt
    a = steps.regulator(cfgs["o1"]).arm
    go = {(d, w): ch5_gamma_opt(a, weight=w, xi_weight=w, disturbance=d)
          for d in READINGS for w in WEIGHTS}
    bad = [f"gamma {g:g} at rho {w:g}" for w in WEIGHTS for g in GAMMAS
           if g <= go[("additive", w)]]
    meas = "; ".join(f"{d}: " + ", ".join(f"rho {w:g}: {go[(d, w)]:.4g}" for w in WEIGHTS)
                     for d in READINGS)
    gfd = ch5_gamma_opt(steps.regulator(cfgs["o1.fd"]).arm, weight=5.0, friction=True,
                        disturbance="additive")
    meas += f"; additive with the Coulomb sigmoid in the design model, rho 5: {gfd:.4g}"
    return Claim(
        id="ch5.gamma_opt",
        thesis="Sec. 5.6.1 / Figs. 5.4-5.5: regulators with gamma = 3 and 10 and output weights "
               "1, 5, 10 (the printed settings are achievable)",
        measured=meas + "; infeasible under the additive reading: "
                 + (", ".join(bad) if bad else "none"),
        unit="gamma_opt", holds=not bad,
        how="optimal linear attenuation level gamma_opt (bisection on the stabilising PSD "
            "solution of the H-infinity Riccati equation, flexhinf.hji.regulators.ch5_gamma_opt) "
            "of the augmented design z = [rho e; rho xi; u] on the 1-mode arm; a printed gamma "
            "<= gamma_opt is infeasible. Verdict on the additive reading G_1 = [I_4; 0] "
            "(5.13); the parametric reading (5.1)-(5.2) has gamma_opt = 0 for every weight (its "
            "disturbance vanishes at x = 0), so every gamma is feasible there and gamma cannot "
            "act on the linear law. With the sigmoid in the design model (ch5.friction_in_"
            "design.*) the additive gamma_opt exceeds 10, so those designs use the parametric "
            "reading")


def _detectability_claims(cfgs: dict[str, dict[str, Any]]) -> list[Claim]:
    """(5.4): tip zeros real and non-zero; (5.7): the detectability rank condition."""
    import scipy.linalg as sla

    from ..hji.regulators import ch5_problem
    prob = ch5_problem(steps.regulator(cfgs["o1"]).arm, weight=1.0, disturbance="additive",
                       integrator=False)
    F, G, _, _ = prob.linearization()
    n = F.shape[0]
    J = np.zeros((1, n))
    J[0, 0] = 1.0  # y = tip position, the first design coordinate (5.3)
    A = np.block([[F, G], [J, np.zeros((1, 1))]])
    E = np.zeros_like(A)
    E[:n, :n] = np.eye(n)
    z = sla.eigvals(A, E)
    z = z[np.isfinite(z)]
    real = bool(z.size and np.all(np.abs(z.imag) <= 1e-9 * np.abs(z)))
    nonzero = bool(z.size and np.min(np.abs(z)) > 1e-9 * np.linalg.norm(F))
    # L(s) has normal rank n + 1 (checked at a generic point) and loses rank exactly at the
    # transmission zeros, so (5.7) holds iff no zero lies on the imaginary axis
    scale = float(np.linalg.norm(A, 2))
    sv = np.linalg.svd(A - (0.37 + 1.91j) * E, compute_uv=False)
    normal_rank = int(np.sum(sv > 1e-10 * sv[0]))
    re_min = float(np.min(np.abs(z.real))) if z.size else math.inf
    ws = np.concatenate([[0.0], np.logspace(-2, 2, 401), np.abs(z.imag)])
    smin = min(float(np.linalg.svd(A - 1j * w * E, compute_uv=False)[-1]
                     / np.linalg.norm(A - 1j * w * E, 2)) for w in ws)
    rank_ok = normal_rank == n + 1 and re_min > 1e-9 * scale
    zs = ", ".join(f"{v.real:.4g}" + (f"{v.imag:+.3g}j" if abs(v.imag) > 0 else "") for v in z)
    lin = ("linearised 1-mode arm without friction in the design coordinates (5.3), "
           "[F, G, J, 0] with y = J x the tip position (5.8)")
    return [
        Claim(id="ch5.tip_zeros_real",
              thesis="Sec. 5.4: the tip-position zeros of the single-link flexible manipulator "
                     "lie on the real axis and are non-zero",
              measured=f"zeros {zs} 1/s", unit="", holds=real and nonzero,
              how=f"{lin}; transmission zeros = finite generalised eigenvalues of the "
                  f"Rosenbrock pencil (scipy.linalg.eigvals); holds if every zero has "
                  f"|Im z| <= 1e-9 |z| and |z| > 0 (the damping of the model makes the "
                  f"non-minimum-phase pair asymmetric)"),
        Claim(id="ch5.detectability_rank",
              thesis="Sec. 5.4 / (5.7): rank [F - j w I, G; J, 0] = 1 + n for every real w "
                     "(the linearised model is zero-state detectable)",
              measured=re_min, unit="1/s (min |Re z| over the transmission zeros)",
              holds=bool(rank_ok),
              how=f"{lin}; L(s) has normal rank {normal_rank} (n + 1 = {n + 1}) and loses rank "
                  f"exactly at the transmission zeros (ch5.tip_zeros_real), so (5.7) holds iff "
                  f"no zero lies on the imaginary axis; holds if the normal rank is n + 1 and "
                  f"min |Re z| > 1e-9 ||L||; for information min_w sigma_min(L(jw)) / "
                  f"||L(jw)|| over w = 0, 401 log-spaced values in [1e-2, 1e2] rad/s and the "
                  f"zeros' imaginary parts = {smin:.3g}"),
    ]


def _reading_claims(out: ChapterResult, cfgs: dict[str, dict[str, Any]],
                    srch: steps.Searches, reading: DisturbanceModel) -> None:
    """The max-step, region, gamma, weight and hub-friction claims under one reading of the
    design disturbance (``"additive"``: base ids; ``"parametric"``: suffix ``.parametric``)."""
    p, rs = READINGS[reading]
    amax, res_rad = srch.cap, srch.resolution
    ms, how = srch.value, srch.how

    def step(key: str) -> MS.Capped:
        return MS.Capped(ms(key), amax)

    rtxt = (f"; {reading} disturbance reading" + (" (primary)" if not rs else " (variant)"))
    for lim, suffix, lim_txt in (("", "", "no torque limit"),
                                 (".lim", ".limited", f"{steps.REALISTIC_TORQUE:g} N m limit")):
        lin = step(p + "o1" + lim)
        fig = None if rs else "fig5_maxstep"
        out.claims.append(MS.step_claim(
            "ch5.max_step.linear" + suffix + rs,
            "Sec. 5.6.1 / Fig. 5.6: the linear H-infinity controller becomes unstable "
            "beyond a 3.6 rad step", lin, lin.near(3.6, 0.1),
            how(p + "o1" + lim, f"{lim_txt}{rtxt}; holds if the largest stable step is "
                f"within 10 % of 3.6 rad (a value >= {amax:.3g} means no instability found "
                f"up to the scan limit)"), figure=fig))
        for k in (2, 3, 5):
            key = p + f"o{k}" + lim
            if k == 5 and key not in cfgs:
                continue  # the variant skips order 5 (budget); the primary reading has it
            v = step(key) if key in cfgs else lin
            if k == 3:
                th = ("Sec. 5.6.1 / Fig. 5.6: the third-order controller performs a 2 pi rad "
                      "maneuver in a stable manner")
                hold = v.at_least(TWO_PI)
                crit = "holds if the largest stable step is >= 2 pi"
            elif k == 2:
                th = ("Sec. 5.6.1: the second-order controller does not improve considerably "
                      "on the linear one")
                c1 = cfgs[p + "o1" + lim]
                law = steps.same_law(steps.regulator({**c1, "order": 2}), steps.regulator(c1))
                hold = MS.order2_holds(v, lin, law, res=res_rad)
                if law[0]:
                    crit = (MS.odd_law_text(law[1], law[2])
                            + f"; the simulated values (linear {_f(lin.value)} rad) agree"
                            + ("" if key in cfgs else "; measured = the linear law's value"))
                else:
                    crit = ("holds if within 10 % of the linear controller's largest stable "
                            "step " + MS.law_differs_text(law[1]))
            else:
                th = ("Sec. 5.6.1: the fourth- and fifth-order controllers perform identically "
                      "to the third-order one")
                hold = v.close(step(p + "o3" + lim), rel=0.1, res=res_rad)
                crit = "holds if within 10 % of the third-order controller's largest stable step"
            hkey = key if key in cfgs else p + "o1" + lim
            out.claims.append(MS.step_claim(f"ch5.max_step.order{k}" + suffix + rs, th, v, hold,
                                            how(hkey, f"{lim_txt}{rtxt}; {crit}"), figure=fig))
        v3 = step(p + "o3" + lim)
        out.claims.append(Claim(
            id="ch5.region_ratio" + suffix + rs,
            thesis="Sec. 5.7: the nonlinear controller's region of attraction is almost twice "
                   "that of the linearised controller",
            measured=_ratio_text(v3.value, lin.value, amax), unit="ratio",
            holds=MS.region_ratio_holds(v3, lin),
            how=f"largest stable step of the order-3 regulator / linear one ({lim_txt}{rtxt}, "
                f"settings as in ch5.max_step.*{rs}); holds if in [1.5, 2.5]; a value at the "
                f"scan limit {amax:.3g} rad is only a lower bound (undecidable when the linear "
                f"one reaches it too)", figure=fig))
    # gamma (Fig. 5.4)
    g3, g10 = ms(p + "o3.g3"), ms(p + "o3")
    row = srch.rows[p + "o3.g3"]
    if row["status"] == "infeasible":
        hold_g: bool | None = None
        why = (f"NOT DETERMINED at rho = 5: the printed gamma = 3 is infeasible under this "
               f"reading ({row['message'][:160]}); see ch5.gamma_3_vs_10.rho1 for the "
               f"comparison at rho = 1, where both printed gammas are feasible")
    else:
        hold_g = steps.less_than(g10, g3, amax, res=res_rad)
        why = ("holds if the gamma = 10 largest stable step is smaller by more than the "
               "resolution")
    note = (" Note Thm 4.2 states the opposite (larger gamma, larger domain)"
            + ("; with the parametric disturbance gamma only enters from degree 2" if rs
               else ""))
    out.claims.append(Claim(
        id="ch5.gamma_3_vs_10" + rs,
        thesis="Sec. 5.6.1 / Fig. 5.4: the larger gamma, the smaller the region of attraction "
               "(gamma = 3 vs 10)",
        measured=(f"gamma 3: {'infeasible' if row['status'] == 'infeasible' else _f(g3) + ' rad'}"
                  f", gamma 10: {_f(g10)} rad"), unit="",
        holds=hold_g,
        how=how(p + "o3.g3", f"compared with gamma = 10 (ch5.max_step.order3{rs}){rtxt}; {why}."
                + note), figure=None if rs else "fig5_4"))
    if not rs:
        a3, a10 = ms("o3.g3.w1"), ms("o3.w1")
        out.claims.append(Claim(
            id="ch5.gamma_3_vs_10.rho1",
            thesis="Sec. 5.6.1 / Fig. 5.4: the larger gamma, the smaller the region of "
                   "attraction (gamma = 3 vs 10)",
            measured=f"rho 1: gamma 3: {_f(a3)} rad, gamma 10: {_f(a10)} rad", unit="",
            holds=steps.less_than(a10, a3, amax, res=res_rad),
            how=how("o3.g3.w1", f"the output weight rho = 1 of Fig. 5.5 (gamma_opt 2.28 < 3, "
                    f"see ch5.gamma_opt){rtxt}; holds if the gamma = 10 largest stable step is "
                    f"smaller by more than the resolution." + note)))
    # output weight (Fig. 5.5)
    w1 = ms(p + "o3.w1") if p + "o3.w1" in cfgs else math.nan
    w5, w10 = ms(p + "o3"), ms(p + "o3.w10")
    out.claims.append(Claim(
        id="ch5.weight_5_vs_10.region" + rs,
        thesis="Sec. 5.6.1 / Fig. 5.5: more weight on the output (z = 10y vs 5y) may give a "
               "smaller region of attraction",
        measured=(f"rho 1: {_f(w1)}, " if p + "o3.w1" in cfgs else "rho ")
        + f"5: {_f(w5)}, 10: {_f(w10)} rad", unit="",
        holds=steps.less_than(w10, w5, amax, res=res_rad),
        how=how(p + "o3.w10", f"order 3{rtxt}; holds if the rho = 10 largest stable step is "
                "smaller than rho = 5 by more than the resolution")))
    # friction compensation (5.6.2): design without friction, friction in simulation
    for lim, suffix in (("", ""), (".lim", ".limited")):
        if p + "o3.nopert" + lim not in cfgs:
            continue
        n1, n3 = ms(p + "o1.nopert" + lim), ms(p + "o3.nopert" + lim)
        out.claims.append(Claim(
            id="ch5.hub_friction" + suffix + rs,
            thesis="Sec. 5.6.2 / Fig. 5.7: designed without friction, simulated with Coulomb "
                   "friction, the third-order controller handles larger motions than the linear "
                   "one (which becomes unstable)",
            measured=f"order 3: {_f(n3)} rad, linear: {_f(n1)} rad", unit="",
            holds=steps.less_than(n1, n3, amax, res=res_rad),
            how=how(p + "o3.nopert" + lim, f"holds if the order-3 largest stable step exceeds "
                    f"the linear one by more than the resolution{rtxt}"),
            figure=None if rs else "fig5_7"))


def _order4_claim(cfgs: dict[str, dict[str, Any]]) -> Claim:
    """Order 4 = order 3 by construction (odd vector field), shown once in simulation."""
    c3 = cfgs["o3"]
    c4 = {**c3, "order": 4}
    same, extra, diff = steps.same_law(steps.regulator(c4), steps.regulator(c3))
    amp = 3.0
    r3, r4 = _resp(c3, amp), _resp(c4, amp)
    n = min(r3.t.size, r4.t.size)
    dev = float(np.max(np.abs(r4.tip_rad[:n] - r3.tip_rad[:n]))) if n else math.nan
    return Claim(
        id="ch5.order4_equals_order3",
        thesis="Sec. 5.6.1: the fourth-order controller performs identically to the "
               "third-order one",
        measured=f"degree-4 coefficients / max |c| = {extra:.1e}, common terms differ by "
                 f"{diff:.1e}; simulated {amp:g} rad step: max |y_4 - y_3| = {dev:.1e} rad",
        unit="", holds=same,
        how=steps.describe(c4) + "; FACT (by construction): the design vector field is odd, "
        "so the even-degree equations of the HJI series have zero right-hand side and the "
        "order-4 law equals the order-3 law term by term (holds if both relative values are "
        "<= 1e-12); the order-4 regulator is designed and simulated once to show it")


def _step_metrics(r: Any) -> tuple[float, float]:
    """(overshoot / r, 2 % settling time [s]) of a step response (NaN if it did not finish)."""
    if r.t.size == 0 or r.status not in ("settled", "not_settled"):  # did not reach the end
        return math.nan, math.nan
    ref = float(np.asarray(r.reference).ravel()[-1])
    y = np.asarray(r.tip_rad)
    ov = max(0.0, float(np.max(y - ref)) / ref)
    out = np.nonzero(np.abs(y - ref) > 0.02 * abs(ref))[0]
    ts = 0.0 if out.size == 0 else float(r.t[min(out[-1] + 1, r.t.size - 1)])
    return ov, ts


def _ratio_text(num: float, den: float, cap: float) -> float | str | None:
    """num / den, or a lower bound (">= r") when num is at the scan limit; no ratio when
    den is (a cap divided by a cap is no measurement)."""
    if math.isnan(num) or math.isnan(den) or den <= 0:
        return None
    if den >= cap - 1e-9:
        return f"undecidable: both >= the scan limit {cap:.3g} rad" if num >= cap - 1e-9 \
            else f"<= {num / cap:.4g} (linear >= the scan limit {cap:.3g} rad)"
    if num >= cap - 1e-9:
        return f">= {num / den:.4g} (order 3 at the scan limit {cap:.3g} rad)"
    return round(num / den, 4)


def _panel_figure(name: str, title: str, runs: list[tuple[Any, str, str]], design_arm: Any,
                  caption: str, crit: Any = None) -> FigureOut:
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True)
    labels = [("(a) tip position y", "rad"), ("(b) tip deflection delta_1", "m"),
              ("(c) p_theta (theta-hat_2)", "kg m^2/s"), ("(d) p_delta (delta-hat_2)", "kg m/s")]
    for r, lab, style in runs:
        if r.t.size == 0:
            continue
        xd = r.design_states(design_arm)
        for ax, col in zip(axes.flat, range(4)):
            ax.plot(r.t, xd[:, col], style, label=f"{lab} ({status_of(r, crit)})")
    for ax, (lab, unit) in zip(axes.flat, labels):
        ax.set(title=lab, xlabel="time (s)", ylabel=unit)
        ax.grid(alpha=0.3)
    full = [r for r, _, _ in runs if r.t.size]
    if crit is not None and full:
        ref = longest(full)
        reference_band(axes[0, 0], ref.t, ref.reference, abs_tol=crit.abs_tol,
                       rel_tol=crit.rel_tol, window=crit.window)
        top = 3.0 * float(np.nanmax(np.abs(ref.reference)))
        lo, hi = axes[0, 0].get_ylim()
        if hi > top or lo < -top:  # a diverging run: keep the reference readable
            axes[0, 0].set_ylim(max(lo, -top), min(hi, top))
            axes[0, 0].text(0.01, 0.01, "y-axis clipped (a run leaves the frame)",
                            transform=axes[0, 0].transAxes, fontsize=7)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    return FigureOut(name, fig, caption)


def _figures(ctx: RunContext, out: ChapterResult, cfgs: dict[str, dict[str, Any]],
             srch: steps.Searches) -> None:
    tf = 20.0
    darm = steps.regulator(cfgs["o1"]).arm
    lin, nl = cfgs["o1"], cfgs["o3"]
    crit = steps.criterion(lin)
    r1, r3 = _resp(lin, 0.1, tf), _resp(nl, 0.1, tf)
    dev = float(np.nanmax(np.abs(r1.tip_rad - r3.tip_rad)))
    out.claims.append(Claim(
        id="ch5.small_step", thesis="Fig. 5.2: for a 0.1 rad step the linear and third-order "
        "controllers are practically identical", measured=dev, unit="rad (max |y_1 - y_3|)",
        holds=dev <= 0.01 * 0.1,
        how=steps.describe(nl) + "; 0.1 rad step, 20 s; holds if the tip trajectories differ by "
        "at most 1 % of the step", figure="fig5_2"))
    # 5.6.2: at low torque amplitudes linear and nonlinear are almost the same
    q1, q3 = _resp(cfgs["o1.nopert"], 0.1, tf), _resp(cfgs["o3.nopert"], 0.1, tf)
    nq = min(q1.t.size, q3.t.size)
    devq = float(np.nanmax(np.abs(q1.tip_rad[:nq] - q3.tip_rad[:nq]))) if nq else math.nan
    peak_u = float(max(np.nanmax(np.abs(q1.u)), np.nanmax(np.abs(q3.u)))) if nq else math.nan
    out.claims.append(Claim(
        id="ch5.low_torque_same",
        thesis="Sec. 5.6.2: at low torque amplitudes the linear and nonlinear controllers "
               "perform almost the same (design without friction, Coulomb friction simulated)",
        measured=devq, unit="rad (max |y_1 - y_3|)",
        holds=None if math.isnan(devq) else devq <= 0.01 * 0.1,
        how=steps.describe(cfgs["o3.nopert"]) + f"; 0.1 rad step, 20 s, peak |u| = "
        f"{peak_u:.3g} N m; holds if the tip trajectories of the linear and order-3 regulators "
        f"differ by at most 1 % of the step"))
    # Fig. 5.5: more weight on the output, more damped / faster
    met = {w: _step_metrics(_resp(c, 1.0, tf)) for w, c in
           ((1.0, cfgs["o3.w1"]), (5.0, nl), (10.0, cfgs["o3.w10"]))}
    ovs = [met[w][0] for w in WEIGHTS]
    sts = [met[w][1] for w in WEIGHTS]
    ok = all(not math.isnan(v) for v in ovs + sts)
    out.claims.append(Claim(
        id="ch5.weight_damping",
        thesis="Sec. 5.6.1 / Fig. 5.5: more weight on the output gives a more damped and "
               "faster response",
        measured="; ".join(f"rho {w:g}: overshoot {100 * met[w][0]:.3g} %, settling "
                           f"{met[w][1]:.3g} s" for w in WEIGHTS), unit="",
        holds=None if not ok else bool(
            all(b <= a + 1e-3 for a, b in zip(ovs, ovs[1:]))
            and all(b <= a + 0.02 for a, b in zip(sts, sts[1:]))
            and (ovs[-1] < ovs[0] - 1e-3 or sts[-1] < sts[0] - 0.02)),
        how=steps.describe(nl) + "; order 3, 1 rad step, 20 s, rho = 1, 5, 10; overshoot = "
        "max(y - r)/r, settling time = last time |y - r| > 2 % of r (sampled every 0.01 s); "
        "holds if neither overshoot (+0.1 % of r) nor settling time (+0.02 s) increases with "
        "rho and at least one strictly decreases from rho 1 to 10", figure="fig5_5"))
    d1 = float(srch.rows["o1"].get("peak_deflection_2pi", math.nan))
    d3 = float(srch.rows["o3"].get("peak_deflection_2pi", math.nan))
    L0 = steps.link_length(lin)
    out.claims.append(Claim(
        id="ch5.model_validity_2pi",
        thesis="Sec. 2.2 / (2.9): the model holds for small deflections of the link",
        measured=f"peak |w(L0)| in the 2 pi step: linear {d1:.3g} m, order 3 {d3:.3g} m "
                 f"(L0 = {L0:g} m)", unit="",
        holds=None if math.isnan(d1) or math.isnan(d3) else max(d1, d3) <= 0.1 * L0,
        how=steps.describe(nl) + "; tip deflection w(L0) = Phi_e' delta of the simulated 2 pi "
        "step; holds if at most 10 % of the link length (beyond that the linear kinematics and "
        "the missing centrifugal stiffening make the model, and so every large-step claim, "
        "questionable)", figure="fig5_6"))
    out.figures.append(_panel_figure(
        "fig5_2", "0.1 rad step: linear (dashed) vs third-order (solid)",
        [(r3, "order 3", "-"), (r1, "linear", "--")], darm,
        "Small step: the linear and third-order regulators (design without friction, gamma 10, "
        "rho 5) on the one-mode arm with friction and 20 % parameter perturbation.", crit))
    big = 3.0
    out.figures.append(_panel_figure(
        "fig5_3", f"{big:g} rad step: linear (dashed) vs third-order (solid)",
        [(_resp(nl, big, tf), "order 3", "-"), (_resp(lin, big, tf), "linear", "--")],
        darm, "Large step: linear vs third-order regulator (no torque limit).", crit))
    out.figures.append(_panel_figure(
        "fig5_4", "gamma = 3 (dashed) vs gamma = 10 (solid), order 3, rho = 1, 1 rad step",
        [(_resp(cfgs["o3.w1"], 1.0, tf), "gamma 10", "-"),
         (_resp(cfgs["o3.g3.w1"], 1.0, tf), "gamma 3", "--")], darm,
        "Influence of the attenuation level on the third-order regulator (additive "
        "disturbance G_1 = [I_4; 0]; rho = 1, since gamma = 3 is infeasible at rho = 5).",
        crit))
    w10 = {**nl, "weight": 10.0}
    out.figures.append(_panel_figure(
        "fig5_5", "z = 5y (solid) vs z = 10y (dashed), order 3, 1 rad step",
        [(_resp(nl, 1.0, tf), "rho 5", "-"), (_resp(w10, 1.0, tf), "rho 10", "--")],
        darm, "Influence of the output weight rho in z = [rho e; rho xi; u].", crit))
    out.figures.append(_panel_figure(
        "fig5_6", "2 pi step: third-order (solid) and linear (dashed)",
        [(_resp(nl, TWO_PI, tf), "order 3", "-"), (_resp(lin, TWO_PI, tf), "linear",
                                                         "--")], darm,
        "A 2 pi rad step (no torque limit); the thesis reports the linear loop unstable here.",
        crit))
    fd1, fd3 = cfgs["o1.fd"], cfgs["o3.fd"]
    out.figures.append(_panel_figure(
        "fig5_7", "Design with (dotted) / without (solid, dashed) Coulomb friction, 1 rad step",
        [(_resp(cfgs["o3.nopert"], 1.0, tf), "order 3, design w/o friction", "-"),
         (_resp(cfgs["o1.nopert"], 1.0, tf), "linear, design w/o friction", "--"),
         (_resp(fd3, 1.0, tf), "order 3, design with friction", ":"),
         (_resp(fd1, 1.0, tf), "linear, design with friction", "-.")], darm,
        "Hub friction: designs without friction simulated with Coulomb friction (5.6.2), and "
        "designs that include the Coulomb sigmoid.", crit))
    # maximum stable steps by order
    out.figures.append(MS.maxstep_figure(
        "fig5_maxstep", "Largest stable step amplitude of the Ch. 5 regulators, with and "
        "without a torque limit (primary, additive disturbance reading); the printed 3.6 rad "
        "and the 2 pi of the thesis as lines; arrows: values at the scan limit (lower "
        "bounds).", ORDERS,
        [(lab, [srch.value(f"o{k}{suffix}") for k in ORDERS])
         for suffix, lab in (("", "no torque limit"),
                             (".lim", f"{steps.REALISTIC_TORQUE:g} N m limit"))],
        cap=srch.cap, lines=[
            (srch.cap, dict(color="0.5", ls="-.", lw=0.8,
                            label=f"scan limit {srch.cap:.3g} rad")),
            (3.6, dict(color="k", ls=":", label="thesis: linear fails beyond 3.6 rad")),
            (TWO_PI, dict(color="k", ls="--", label="2 pi"))],
        title=f"Ch. 5: largest stable step by controller order (scan limit "
              f"{cfgs['o1']['amp_max']:g} rad)",
        offsets=(-0.2, 0.2), width=0.38, figsize=(8, 4.5), legend=dict(fontsize=8)))
