"""Frequency domain (extension, not thesis figures): Bode and singular-value plots of the
plant, the unmodeled dynamics of the Ch. 6 split and the Ch. 6 closed loops.

Everything is linear and computed at run time: the 6-mode modal model (6.7) of the default
arm and its split (6.11)-(6.12) at i = 4 (plant = modes 1-3, as in Ch. 6 / App. D), the
printed App. D system with the printed proposed / standard controllers, and our Theorem 6.3
redesign (integral internal model, gamma as in ``ch6.redesign.stable``) with the standard
design (gamma = inf) on the 6-mode model.  Responses by
:func:`flexhinf.linear.frequency.frequency_response`; the H-infinity norms drawn beside them
by :func:`flexhinf.linear.norms.hinf_norm` (Bruinsma-Steinbuch).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..linear.appendix_d import load_appendix_d
from ..linear.frequency import FrequencyResponse, frequency_response
from ..linear.norms import hinf_norm
from ..linear.regulator import closed_loop, design_regulator
from ..linear.riccati import optimal_gamma
from ..linear.unmodeled import unmodeled_norms
from ..models import default_arm
from ..models.modal import modal_model
from .base import ChapterResult, Claim, FigureOut, RunContext

EXT = "Extension (not a thesis figure): "
SPLIT_I = 4  # first unmodeled mode of the Ch. 6 designs (plant = modes 1..3)


def grid(n: int, resonances: NDArray[np.float64]) -> NDArray[np.float64]:
    """Log grid on [1e-2, 1e4] rad/s plus 41 points around each lightly damped resonance
    (so a sampled peak of a mode with damping ratio ~0.01 is resolved)."""
    w = [np.logspace(-2, 4, n)]
    for r in resonances:
        w.append(r * np.linspace(0.95, 1.05, 41))
    return np.unique(np.concatenate(w))


def _major_only(ax: Any) -> None:
    """Grid on the decades only: log-axis minor ticks more than double the drawing time."""
    from matplotlib.ticker import NullLocator
    for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
        if scale == "log":
            axis.set_minor_locator(NullLocator())
    ax.grid(alpha=0.3, which="major")


def _resonances(A: NDArray[np.float64]) -> NDArray[np.float64]:
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 1e-9]
    return np.sort(np.abs(lam) * np.sqrt(np.maximum(
        0.0, 1.0 - 2.0 * (lam.real / np.abs(lam)) ** 2)))


def run(ctx: RunContext) -> ChapterResult:
    """Frequency-domain figures and their consistency claims."""
    import matplotlib.pyplot as plt

    res = ChapterResult(chapter="freq",
                        title="Extension: frequency domain (plant, unmodeled dynamics, "
                              "Ch. 6 closed loops)")
    n = ctx.resolution(300, 800, 2000)
    mm = modal_model(default_arm(6))
    s = mm.split(SPLIT_I)
    d = load_appendix_d()
    w = grid(n, np.concatenate([_resonances(mm.A), _resonances(d.A)]))

    # ------------------------------------------------------------------- plant
    plant = {"6-mode model (6.7)": frequency_response(mm.A, mm.B, mm.C, omega=w),
             f"plant (6.11), modes 1-{SPLIT_I - 1}": frequency_response(s.A_x, s.B_x, s.C_x,
                                                                      omega=w),
             "App. D system (printed)": frequency_response(
                 d.A, d.B, np.eye(1, d.A.shape[0]), omega=w)}
    res.figures.append(_bode(plt, plant, mm.omega))

    # ------------------------------------------------------------------- unmodeled
    un = unmodeled_norms(s.A_v, s.B_v, s.C_v, first_index=SPLIT_I)
    fr_v = frequency_response(s.A_v, s.B_v, s.C_v, omega=w)
    nd = hinf_norm(d.split.A_v, d.split.B_v, d.split.C_v)
    fr_vd = frequency_response(d.split.A_v, d.split.B_v, d.split.C_v, omega=w)
    res.figures.append(_unmodeled(plt, fr_v, un, fr_vd, float(nd.norm)))
    for key, fr, norm, wpk, what in (
            ("model", fr_v, un.exact, un.peak_frequency, "our 6-mode model"),
            ("appD", fr_vd, float(nd.norm), float(nd.peak_frequency), "the printed App. D")):
        rel = abs(fr.peak - norm) / norm
        res.claims.append(Claim(
            f"ext.freq.unmodeled_peak.{key}",
            EXT + f"the sampled gain of the unmodeled dynamics (6.12) of {what} peaks at its "
            "H-infinity norm ||Delta||_inf (the quantity of Step 4 of 6.5.1)",
            fr.peak, "rad / (N m)",
            bool(fr.status == "ok" and fr.peak <= norm * (1 + 1e-6) and rel <= 0.01),
            f"max over {w.size} frequencies (log grid 1e-2..1e4 rad/s plus 41 points within "
            f"+-5 % of each resonance w_i sqrt(1 - 2 zeta_i^2)) of |C_v (jw - A_v)^-1 B_v|, "
            f"split i = {SPLIT_I}; ||Delta||_inf = {norm:.6g} at {wpk:.5g} rad/s "
            f"(hinf_norm), sampled peak at {fr.peak_frequency:.5g} rad/s, relative gap "
            f"{rel:.2g}, solve residual {fr.residual:.1e}; holds if the sampled peak is at "
            f"most the norm and within 1 % of it", figure="figF_unmodeled"))

    # ------------------------------------------------------------------- closed loops
    loops = _closed_loops(mm, s, d)
    res.figures.append(_closed(plt, loops, w))
    fr0 = {k: frequency_response(v, omega=np.array([1e-4])) for k, v in loops.items()}
    for key in ("Thm 6.3 redesign", "standard redesign"):
        g0 = float(np.abs(fr0[key].response[0, 0, 0]))
        res.claims.append(Claim(
            f"ext.freq.dc_tracking.{'thm63' if key.startswith('Thm') else 'standard'}",
            EXT + f"the {key} loop on the 6-mode model (integral internal model, Def. 6.1 "
            "with w = 0) has unit gain r -> y at low frequency", g0, "|T_ry(j 1e-4)|",
            bool(abs(g0 - 1.0) <= 1e-3),
            f"closed loop of the full 6-mode modal model with the design on modes 1-"
            f"{SPLIT_I - 1} (flexhinf.linear.regulator.closed_loop), evaluated at w = 1e-4 "
            "rad/s; holds if within 1e-3 of 1", figure="figF_closed"))
    res.notes = (
        "Extension: these figures are not in the thesis. The plant (6.11) keeps modes 1-3 of "
        "the 6-mode model; its gain matches the full model up to the 4th resonance, where the "
        "unmodeled dynamics (6.12) take over. The closed loops are the Ch. 6 ones: the printed "
        "App. D controllers on the printed system and our Theorem 6.3 / standard redesigns "
        "on the 6-mode model (the loops of ch6.redesign.stable).")
    return res


def _closed_loops(mm: Any, s: Any, d: Any) -> dict[str, Any]:
    """r -> [y, u] of the Ch. 6 loops (python-control StateSpace)."""
    A = np.block([[s.A_x, s.A_xv], [np.zeros((s.n_v, s.n_x)), s.A_v]])
    B = np.vstack([s.B_x, s.B_v])
    gv = unmodeled_norms(s.A_v, s.B_v, s.C_v).exact
    go = optimal_gamma(s.A_x, s.B_x, s.A_xv, s.C_x).gamma_opt
    gam = math.sqrt(go / gv)  # as ch6.redesign.stable
    out = {}
    for key, g in (("Thm 6.3 redesign", gam), ("standard redesign", math.inf)):
        out[key] = closed_loop(A, B, design_regulator(s, gamma=g, frequencies=(0.0,))
                               .controller, s.n_x)
    for key in ("proposed", "standard"):
        out[f"App. D {key} (printed)"] = closed_loop(d.A, d.B, d.controllers[key], d.n_x)
    return out


def _bode(plt: Any, frs: dict[str, FrequencyResponse], omega: NDArray[np.float64]) -> FigureOut:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8.5, 6.5), sharex=True,
                                 constrained_layout=True)
    for (lab, fr), ls in zip(frs.items(), ("-", "--", ":")):
        a1.loglog(fr.omega, fr.magnitude(), ls, label=lab)
        a2.semilogx(fr.omega, fr.phase_deg(), ls, label=lab)
    for k, wk in enumerate(omega):
        for a in (a1, a2):
            a.axvline(wk, color="0.75", lw=0.7, zorder=0)
        a1.annotate(f"w{k + 1}", (wk, 0.02), xycoords=("data", "axes fraction"), fontsize=7,
                    ha="right", va="bottom", rotation=90, color="0.4")
    a1.set(ylabel="|y / u| (rad / (N m))", title="Plant: torque u -> tip position y")
    a2.set(xlabel="frequency (rad/s)", ylabel="phase (deg)")
    a1.legend(fontsize=8)
    for a in (a1, a2):
        _major_only(a)
    return FigureOut(name="figF_plant", figure=fig,
                     caption=EXT + "Bode diagram of torque -> tip position: the "
                     "6-mode model, the plant (6.11) with modes 1-3 and the printed App. D "
                     "system; grey lines: the coupled mode frequencies w_i of our model.")


def _unmodeled(plt: Any, fr: FrequencyResponse, un: Any, frd: FrequencyResponse,
               nd: float) -> FigureOut:
    fig, ax = plt.subplots(figsize=(8.5, 4.5), constrained_layout=True)
    ax.loglog(fr.omega, fr.sv[:, 0], "-", label="our model: |Delta(jw)|, modes 4-6")
    ax.loglog(frd.omega, frd.sv[:, 0], "--", label="App. D printed: |Delta(jw)|")
    ax.axhline(un.exact, color="C0", ls=":", label=f"||Delta||_inf = {un.exact:.4g} (ours)")
    ax.axhline(un.bound_6_15, color="C0", ls="-.", lw=0.8,
               label=f"bound (6.15), first block: {un.bound_6_15:.4g}")
    ax.axhline(nd, color="C1", ls=":", label=f"||Delta||_inf = {nd:.4g} (App. D)")
    ax.set(xlabel="frequency (rad/s)", ylabel="|C_v (jw - A_v)^-1 B_v| (rad / (N m))",
           title=f"Unmodeled dynamics (6.12) of the split i = {SPLIT_I}",
           ylim=(max(1e-9, 1e-4 * un.exact), None))
    ax.legend(fontsize=8)
    _major_only(ax)
    return FigureOut(name="figF_unmodeled", figure=fig,
                     caption=EXT + "gain of the unmodeled dynamics "
                     "Delta = (A_v, B_v, C_v) of (6.12) (modes 4-6 to the plant's tip row), "
                     "our model and App. D, with their H-infinity norms and the bound (6.15).")


def _closed(plt: Any, loops: dict[str, Any], w: NDArray[np.float64]) -> FigureOut:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8.5, 7), sharex=True, constrained_layout=True)
    for (lab, cl), ls in zip(loops.items(), ("-", "--", "-", "--")):
        fr = frequency_response(cl, omega=w)
        a1.loglog(w, fr.sv[:, 0], ls, label=f"{lab}: sigma_max [T_ry; T_ru]")
        t_ry = fr.response[:, 0, 0]
        a2.loglog(w, np.abs(1.0 - t_ry), ls, label=f"{lab}: |1 - T_ry|")
    a1.set(ylabel="largest singular value", title="Ch. 6 closed loops: reference r -> [y; u]")
    a2.axhline(1.0, color="k", lw=0.7)
    a2.set(xlabel="frequency (rad/s)", ylabel="|1 - T_ry| (tracking error / r)")
    for a in (a1, a2):
        a.legend(fontsize=7)
        _major_only(a)
    return FigureOut(name="figF_closed", figure=fig,
                     caption=EXT + "singular values of r -> [y; u] and the "
                     "tracking-error gain |1 - T_ry| of the Ch. 6 closed loops: our Theorem 6.3 "
                     "and standard redesigns on the 6-mode model, the printed App. D "
                     "controllers on the printed system (a notch of |1 - T_ry| marks an "
                     "internal model's frequency).")
