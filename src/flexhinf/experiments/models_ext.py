"""Extension (not in the thesis): the stiffened model, validated and compared (docs/models.md).

Claims ``ext.models.*``: the rotating-beam tables (Wright et al. 1982), the in-plane
relation, the Kane-Ryan-Banerjee spin-up (stiffened bounded and converged, conventional
divergent), the Campbell diagram of the Table A.1 arm (thesis vs stiffened) and where the
stiffened model's mass matrix loses definiteness.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from ..models.arm import ArmModel
from ..models.rotating import prescribed_hub_response, spin_frequencies, spinup_motion
from ..params import ArmParameters, DampingSpec, ModelKind
from .base import ChapterResult, Claim, FigureOut, RunContext

#: Wright, Smith, Thompson & Worley (1982), J. Appl. Mech. 49 (as quoted in issue 10): out-of-plane
#: frequencies of a uniform cantilever (zero hub radius), scaled by sqrt(EI / (rho L^4)).
WRIGHT_LAMBDA = (0.0, 1.0, 2.0, 4.0, 10.0)
WRIGHT_TABLE = ((3.5160, 3.6816, 4.1373, 5.5850, 11.2023),
                (22.0345, 22.1810, 22.6149, 24.2733, 33.6404))

_EXT = "extension (not in the thesis): "


def unit_beam() -> ArmParameters:
    """Uniform cantilever with rho = L = EI = 1 and no payload (rotating-beam tables)."""
    return ArmParameters(length=1.0, mass_per_length=1.0, link_mass=1.0,
                         link_inertia=1.0 / 3.0, flexural_rigidity=1.0, payload_mass=0.0,
                         payload_inertia=0.0)


def krb_beam() -> ArmParameters:
    """The spin-up benchmark beam: L = 10 m, rho A = 1.2 kg/m, EI = 14000 N m^2, undamped."""
    return ArmParameters(length=10.0, mass_per_length=1.2, link_mass=12.0,
                         link_inertia=1.2 * 10.0**3 / 3.0, flexural_rigidity=14000.0,
                         payload_mass=0.0, payload_inertia=0.0, hub_inertia=0.0,
                         damping=DampingSpec(coefficient=0.0))


def rotating_table(modes: int) -> dict:
    """Out-of-plane and in-plane frequencies of the stiffened unit beam at WRIGHT_LAMBDA."""
    arm = ArmModel.from_params(unit_beam(), modes=modes, kind="stiffened")
    out = [spin_frequencies(arm, lam, plane="out").frequencies[:2].tolist()
           for lam in WRIGHT_LAMBDA]
    inp = [spin_frequencies(arm, lam).frequencies[:2].tolist() for lam in WRIGHT_LAMBDA]
    return {"out": out, "in": inp}


def validity_limit(arm: ArmModel) -> float:
    """Tip deflection / L0 along mode 1 at which M(delta) loses definiteness (inf if never)."""
    d = np.zeros(arm.m)
    d[0] = 1.0
    mg1 = arm.validity_margin(d)  # 1 + a^2 N11 g0 along a * e1
    if mg1 >= 1.0:
        return float("inf")
    a = np.sqrt(1.0 / (1.0 - mg1))
    return float(abs(a * arm.modes.phi_tip[0]) / arm.structure.length)


def run(ctx: RunContext) -> ChapterResult:
    """Rotating-beam table, spin-up, Campbell diagram and validity limit (all extensions)."""
    import matplotlib.pyplot as plt

    res = ChapterResult(chapter="models",
                        title="Extension: the stiffened model (centrifugal stiffening)")

    # ------------------------------------------------------------ rotating-beam table
    m_tab = 12
    tab = ctx.cached({"exp": "models.rotating_table", "modes": m_tab},
                     lambda: rotating_table(m_tab))
    ours = np.array(tab["out"]).T  # (2, 5)
    ref = np.array(WRIGHT_TABLE)
    rel = np.abs(ours - ref) / ref
    res.claims.append(Claim(
        id="ext.models.rotating_beam.table",
        thesis=_EXT + "Wright et al. (1982): out-of-plane frequencies 3.5160 ... "
               "11.2023 (mode 1), 22.0345 ... 33.6404 (mode 2) at lambda = 0, 1, 2, 4, 10",
        measured=round(float(rel.max()), 7), unit="max relative error",
        holds=bool(rel.max() <= 1e-3),
        how=f"stiffened model, {m_tab} clamped-free modes, eig(K + Omega^2 S, M3) of the unit "
            "beam (rho = L = EI = 1); holds if all ten values within 0.1 %"))
    inp = np.array(tab["in"]).T
    lam = np.array(WRIGHT_LAMBDA)
    rel_in = np.abs(inp[0] - np.sqrt(ref[0] ** 2 - lam**2)) / np.sqrt(ref[0] ** 2 - lam**2)
    res.claims.append(Claim(
        id="ext.models.rotating_beam.in_plane",
        thesis=_EXT + "in-plane (chordwise) frequencies omega_in^2 = omega_out^2 - Omega^2 "
               "(derived, docs/models.md): mode 1 in plane 3.5160, 3.5432, 3.6218, 3.8977, "
               "5.0489 from Wright et al.'s table",
        measured=round(float(rel_in.max()), 7), unit="max relative error",
        holds=bool(rel_in.max() <= 1e-3),
        how="eig(K - Omega^2 N, M3) of the stiffened unit beam, 12 modes, vs "
            "sqrt(table^2 - lambda^2); holds if within 0.1 %"))

    # ------------------------------------------------------------------------ spin-up
    p = krb_beam()
    t_end = ctx.resolution(20.0, 25.0, 30.0)
    te = np.linspace(0.0, t_end, int(10 * t_end) + 1)
    mode_set = ctx.resolution((2, 3), (2, 4), (2, 4, 6))
    rates = (4.0, 10.0)

    def spin(kind: ModelKind, modes: int, Os: float) -> list[float]:
        arm = ArmModel.from_params(p, modes=modes, kind=kind,
                                   link_centrifugal=True, friction=False)
        r = prescribed_hub_response(arm, spinup_motion(Os, 15.0), te, rtol=1e-8, atol=1e-10)
        return r.tip_deflection.tolist()

    runs: dict[str, list[float]] = {}
    for Os in rates:
        for m in mode_set:
            def stiffened(m: int = m, Os: float = Os) -> list[float]:
                return spin("stiffened", m, Os)

            runs[f"stiffened/{m}/{Os:g}"] = ctx.cached(
                {"exp": "models.spinup", "kind": "stiffened", "m": m, "Os": Os,
                 "t": t_end}, stiffened)

        def conventional(Os: float = Os) -> list[float]:
            return spin("thesis", 3, Os)

        runs[f"conventional/3/{Os:g}"] = ctx.cached(
            {"exp": "models.spinup", "kind": "conventional", "m": 3, "Os": Os, "t": t_end},
            conventional)
    mhi, mlo = mode_set[-1], mode_set[-2]
    peaks = {Os: float(np.max(np.abs(runs[f"stiffened/{mhi}/{Os:g}"]))) for Os in rates}
    res.claims.append(Claim(
        id="ext.models.spinup.stiffened_bounded",
        thesis=_EXT + "Kane, Ryan & Banerjee (1987): with centrifugal stiffening the tip "
               "deflection of the spun-up cantilever stays bounded",
        measured=round(max(peaks.values()) / p.length, 5), unit="peak |w_tip| / L",
        holds=bool(max(peaks.values()) < 0.2 * p.length),
        how=f"L = 10 m, rho A = 1.2 kg/m, EI = 14000 N m^2, Ts = 15 s, Os = 4 and 10 rad/s "
            f"(parameters as in AeroBeams.jl spinupRobotArm.jl), hub prescribed, stiffened "
            f"model with {mhi} modes, 0..{t_end:g} s; holds if the peak stays below 0.2 L",
        figure="ext_models_spinup"))
    conv = max(abs(float(np.max(np.abs(runs[f"stiffened/{mlo}/{Os:g}"]))) - peaks[Os])
               / peaks[Os] for Os in rates)
    res.claims.append(Claim(
        id="ext.models.spinup.converged",
        thesis=_EXT + "the stiffened model's spin-up response converges with the number of "
               "modes",
        measured=round(conv, 6), unit=f"max |peak_{mhi} - peak_{mlo}| / peak_{mhi}",
        holds=bool(conv <= 0.01),
        how=f"peak tip deflection with {mlo} and {mhi} modes, Os = 4 and 10 rad/s; holds if "
            "they differ by at most 1 % (the histories after the spin-up differ by a small "
            "residual vibration whose phase is not converged with few modes)",
        figure="ext_models_spinup"))
    end_conv = float(abs(runs["conventional/3/10"][-1]))
    res.claims.append(Claim(
        id="ext.models.spinup.conventional_diverges",
        thesis=_EXT + "Kane, Ryan & Banerjee (1987): the conventional linear model (centrifugal "
               "softening, no stiffening) diverges at the higher spin rate",
        measured=float(f"{end_conv / p.length:.4g}"), unit=f"|w_tip({t_end:g} s)| / L, Os = 10",
        holds=bool(end_conv > p.length),
        how="thesis-kind model with the link's centrifugal term (link_centrifugal=True), 3 "
            "modes; its first in-plane frequency sqrt(omega_1^2 - Omega^2) is imaginary for "
            "Omega > omega_1 = 3.80 rad/s; holds if the final tip deflection exceeds L",
        figure="ext_models_spinup"))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    t = te
    for ax, Os in zip(axes, rates):
        for m in mode_set:
            ax.plot(t, np.array(runs[f"stiffened/{m}/{Os:g}"]) / p.length,
                    label=f"stiffened, {m} modes")
        wc = np.array(runs[f"conventional/3/{Os:g}"]) / p.length
        ok = np.abs(wc) < 0.5
        ax.plot(t[ok], wc[ok], "k--", label="conventional (no stiffening), 3 modes")
        ax.set(title=f"Spin-up to {Os:g} rad/s in 15 s (L = 10 m)", xlabel="t (s)",
               ylabel="tip deflection w(L) / L", ylim=(-0.5, 0.5))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    res.figures.append(FigureOut(
        "ext_models_spinup", fig,
        "Kane-Ryan-Banerjee spin-up: tip deflection (rotating frame) of the stiffened model "
        "(bounded, converged in modes) and of the conventional model (diverges once the "
        "rate exceeds the first frequency; clipped at 0.5 L)."))

    # --------------------------------------------------------------- Campbell diagram
    m_arm = 6
    pa = ArmParameters()
    speeds = np.linspace(0.0, ctx.resolution(10.0, 12.0, 12.0), ctx.resolution(21, 49, 97))
    models = {
        "thesis (2.2)": ArmModel.from_params(pa, modes=m_arm),
        "conventional (link centrifugal, no stiffening)":
            ArmModel.from_params(pa, modes=m_arm, link_centrifugal=True),
        "stiffened": ArmModel.from_params(pa, modes=m_arm, kind="stiffened"),
    }
    camp = {k: np.array([spin_frequencies(a, w).frequencies[:3] for w in speeds])
            for k, a in models.items()}

    def divergence_speed(arm: ArmModel) -> float:
        def f(w: float) -> float:
            return float(spin_frequencies(arm, w).omega_squared[0])
        hi = 1.0
        while f(hi) > 0 and hi < 1e3:
            hi *= 2.0
        return float(brentq(f, 0.0, hi, xtol=1e-10)) if f(hi) <= 0 else float("inf")

    w_th = divergence_speed(models["thesis (2.2)"])
    w_cv = divergence_speed(models["conventional (link centrifugal, no stiffening)"])
    w1 = {k: float(v[-1, 0]) for k, v in camp.items()}
    res.claims.append(Claim(
        id="ext.models.campbell.divergence_speed",
        thesis=_EXT + "without stiffening the first in-plane mode of the Table A.1 arm softens "
               "to zero at a finite hub speed (errata 'model (2.2)')",
        measured=f"thesis {w_th:.3f}, conventional {w_cv:.3f}", unit="rad/s",
        holds=bool(np.isfinite(w_th) and np.isfinite(w_cv)),
        how=f"smallest Omega with eig(K - Omega^2 N, M3)_1 = 0 (hub held), {m_arm} modes, "
            "Brent on the eigenvalue; the stiffened model has no such speed (its first mode "
            "stiffens); holds if both speeds are finite", figure="ext_models_campbell"))
    res.claims.append(Claim(
        id="ext.models.campbell.stiffened_first_mode",
        thesis=_EXT + "with stiffening the first in-plane frequency of the Table A.1 arm rises "
               "with hub speed",
        measured=round(w1["stiffened"], 4), unit=f"rad/s at Omega = {speeds[-1]:g} rad/s",
        holds=bool(w1["stiffened"] > camp["stiffened"][0, 0]),
        how=f"stiffened model, {m_arm} modes, hub held at Omega; at Omega = 0 it is "
            f"{camp['stiffened'][0, 0]:.4f} rad/s; holds if it is higher at the largest speed",
        figure="ext_models_campbell"))
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    styles = {"thesis (2.2)": ":", "conventional (link centrifugal, no stiffening)": "--",
              "stiffened": "-"}
    for k, v in camp.items():
        for j in range(2):
            ax.plot(speeds, v[:, j], styles[k], color=f"C{j}",
                    label=f"{k}, mode {j + 1}")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(title="Campbell diagram of the Table A.1 arm (hub held at Omega)",
           xlabel="hub speed Omega (rad/s)",
           ylabel="in-plane frequency (rad/s; < 0: divergent)", ylim=(-10, 35))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    res.figures.append(FigureOut(
        "ext_models_campbell", fig,
        "First two in-plane frequencies vs hub speed: the thesis model and the conventional "
        "model soften (negative = divergent), the stiffened model stiffens."))

    # ------------------------------------------------------------------ validity limit
    lim = validity_limit(models["stiffened"])
    res.claims.append(Claim(
        id="ext.models.validity_limit",
        thesis=_EXT + "the second-order stiffened model's mass matrix M(delta) loses "
               "definiteness at tip deflections of the order of the link length",
        measured=round(lim, 4), unit="tip deflection / L0 along mode 1",
        holds=bool(0.1 < lim < 10.0),
        how=f"Table A.1 arm, stiffened, {m_arm} modes: 1 + a^2 N_11 [M0^-1]_00 = 0 along "
            "delta = a e1 (validity_margin); holds if between 0.1 and 10 link lengths"))
    res.notes = (
        "Extensions beyond the thesis. The stiffened model keeps the foreshortening of the "
        "link (docs/models.md): N = rho L0 G + M_L phi_e phi_e' - S. It reproduces the "
        "rotating-beam tables of Wright et al. (1982) and the bounded spin-up of Kane, Ryan & "
        "Banerjee (1987); the paper's plotted values could not be read here, so the spin-up "
        "comparison is qualitative (bounded vs divergent) plus convergence in modes."
    )
    return res
