"""Chapter 2 and Appendix A: the arm model, Table A.2 frequencies, Table A.3 poles."""

from __future__ import annotations

import warnings

import control
import numpy as np

from ..beam import compute_modes
from ..exceptions import ParameterConsistencyWarning, PhysicalParameterError
from ..models.arm import ArmModel
from ..models.modal import modal_model
from ..params import TABLE_A2_DAMPING, TABLE_A2_OMEGA, ArmParameters, preset
from .base import ChapterResult, Claim, FigureOut, RunContext

#: Table A.3 poles (14th-order model), as printed.
TABLE_A3_POLES = (0.0, -135.71, complex(-0.37745, 3.334), complex(-1.8337, 21.169),
                  complex(-4.9834, 59.624), complex(-9.7455, 117.37),
                  complex(-16.186, 194.83), complex(-24.391, 292.22))
#: Table A.3 real zeros, as printed (the three smallest in magnitude).
TABLE_A3_LOW_ZEROS = (-8.3334, 20.187, 30.308)


def _omega_holds(ours: float, printed: float) -> bool:
    # printed to integer rad/s: agreement within the print rounding (0.5 rad/s) or 1 %
    return abs(ours - printed) <= max(0.5, 0.01 * printed)


def run(ctx: RunContext) -> ChapterResult:
    """Model claims: frequencies, damping ratios, poles, mass-matrix consistency."""
    import matplotlib.pyplot as plt

    res = ChapterResult(chapter="ch2", title="Chapter 2 / Appendix A: the flexible-link model")
    params = ArmParameters()
    ms = compute_modes(params, 6)
    arm = ArmModel.from_params(params, modes=6)
    mm = modal_model(arm)

    how_w = ("clamped-mass frequency equation (2.5)-(2.6) of the default (consistent) reading "
             "of Table A.1 (rho = m_b/L0, J_L = 0), omega = beta^2 sqrt(EI/(rho L0^4)); holds if "
             "within the print rounding (0.5 rad/s) or 1 % of the printed value")
    for i in range(6):
        res.claims.append(Claim(
            id=f"tableA2.omega{i + 1}",
            thesis=f"Table A.2: omega_{i + 1} = {TABLE_A2_OMEGA[i]:g} rad/s",
            measured=round(float(ms.omega[i]), 4), unit="rad/s",
            holds=_omega_holds(float(ms.omega[i]), TABLE_A2_OMEGA[i]), how=how_w,
            figure="fig2_modes"))
    for i in range(6):
        z = float(mm.zeta[i])
        res.claims.append(Claim(
            id=f"tableA2.zeta{i + 1}",
            thesis=f"Table A.2: xi_{i + 1} = {TABLE_A2_DAMPING[i]}",
            measured=round(z, 5), unit="",
            holds=abs(z - TABLE_A2_DAMPING[i]) <= 0.02 * TABLE_A2_DAMPING[i],
            how="damping ratio of the coupled linearised arm (hub viscous friction + Coulomb "
                "slope C kappa/2 + structural damping 0.2 sqrt(k_i) of Ch. 2), 6 modes; holds "
                "if within 2 % of the printed value", figure="fig2_modes"))
    poles = np.sort_complex(np.linalg.eigvals(mm.A))
    printed = np.sort_complex(np.array(TABLE_A3_POLES, dtype=complex))
    ours_up = poles[poles.imag >= -1e-9]
    ours_up = ours_up[np.argsort(np.abs(ours_up))]
    pr = printed[np.argsort(np.abs(printed))]
    rel = np.abs(ours_up - pr) / np.maximum(1.0, np.abs(pr))
    res.claims.append(Claim(
        id="tableA3.poles",
        thesis="Table A.3: poles 0, -135.71, -0.377+-3.334j, ..., -24.39+-292.22j",
        measured=round(float(rel.max()), 5), unit="max relative error",
        holds=bool(rel.max() <= 0.01),
        how="eigenvalues of the Jacobian of the 6-mode nonlinear model at the origin vs the "
            "printed poles (upper half plane, by magnitude); holds if every pole is within 1 %"))
    sp = control.ss(*arm.linearization(),
                    np.r_[1.0, arm.structure.tip_rad, np.zeros(arm.m + 1)][None, :], 0)
    zeros = np.sort_complex(control.zeros(sp))
    realz = np.sort(zeros[np.abs(zeros.imag) < 1e-9].real)
    low = realz[np.argsort(np.abs(realz))][:3]
    low = low[np.argsort(low)]
    zrel = np.abs(low - np.array(TABLE_A3_LOW_ZEROS)) / np.abs(TABLE_A3_LOW_ZEROS)
    res.claims.append(Claim(
        id="tableA3.low_zeros",
        thesis="Table A.3: tip-position zeros -8.3334, 20.187, 30.308 (non-minimum phase)",
        measured=", ".join(f"{z:.3f}" for z in low), unit="1/s",
        holds=bool(zrel.max() <= 0.02),
        how="transmission zeros of torque -> tip position of the 6-mode linearisation; the "
            "three real zeros nearest the origin; holds if each within 2 % (the higher zeros of "
            "a truncated model are not converged and are not compared)"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParameterConsistencyWarning)
        try:
            ArmModel.from_params(preset("table-a1-printed"), modes=1)
            pd_printed = True
        except PhysicalParameterError:
            pd_printed = False
    res.claims.append(Claim(
        id="tableA1.mass_matrix_printed",
        thesis="Table A.1 as printed (rho = 1 kg/m, J0 = 0.109 kg m^2) with (2.8): M(delta) "
               "positive definite",
        measured=pd_printed, unit="", holds=pd_printed,
        how="smallest eigenvalue of M(0) with one mode and the printed values"))
    cf = compute_modes(ArmParameters(payload_mass=0.0, payload_inertia=0.0), 6)
    cf_resid = float(np.max(np.abs(1.0 + np.cos(cf.beta) * np.cosh(cf.beta))
                            / np.cosh(cf.beta)))
    gap = float(np.max(np.abs(ms.beta - cf.beta)))
    res.claims.append(Claim(
        id="ch2.frequency_equation_2_7",
        thesis="(2.7): 1 + cos(b) cosh(b) = 0 gives the admissible beta of the clamped-mass "
               "conditions (2.5)-(2.6)",
        measured=round(gap, 6), unit="max |beta_(2.7) - beta_(2.5-2.6)|",
        holds=gap <= 1e-6,
        how="roots of (2.7) (clamped-free; our M_L = J_L = 0 roots satisfy it to "
            f"{cf_resid:.1e}) vs roots of det Q(beta) = 0 with the 45 g payload, 6 modes; holds "
            "if they agree to 1e-6 (they coincide only when M_L = J_L = 0)"))

    # ------------------------------------------------------------- mode shapes figure
    xi = np.linspace(0.0, 1.0, 401)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    for i, phi in enumerate(ms.shape(xi)):
        axes[0].plot(xi, phi, label=f"mode {i + 1}: {ms.omega[i]:.1f} rad/s")
    axes[0].set(title="Assumed modes, clamped with 45 g payload (default arm)",
                xlabel="normalised position xi = eta / L0", ylabel="phi_i(xi) (int phi^2 = 1)")
    axes[0].legend(fontsize=8)
    axes[0].grid(alpha=0.3)
    idx = np.arange(1, 7)
    axes[1].plot(idx, TABLE_A2_OMEGA, "ks", label="Table A.2 (printed)")
    axes[1].plot(idx, ms.omega, "o", mfc="none", label="ours: clamped-mode omega_i")
    axes[1].plot(idx, mm.omega, "x", label="ours: coupled linearisation |pole|")
    axes[1].set(yscale="log", title="Frequencies of the first six deflection modes",
                xlabel="mode i", ylabel="frequency (rad/s)")
    axes[1].legend()
    axes[1].grid(alpha=0.3, which="both")
    axes[2].plot(idx, TABLE_A2_DAMPING, "ks", label="Table A.2 (printed)")
    axes[2].plot(idx, mm.zeta, "x", label="ours: coupled linearisation")
    axes[2].set(yscale="log", title="Damping ratios xi_i", xlabel="mode i",
                ylabel="damping ratio")
    axes[2].legend()
    axes[2].grid(alpha=0.3, which="both")
    res.figures.append(FigureOut(name="fig2_modes", figure=fig,
                                 caption="Mode shapes, frequencies and damping ratios of the "
                                 "default arm "
                                 "vs Table A.2 (black squares: printed values)."))
    res.notes = (
        "Table A.1 is not internally consistent: rho = 1 kg/m disagrees with m_b / L0 = "
        "1.13 kg/m, and J0 = 0.109 kg m^2 is below rho L0^3 / 3 (0.58-0.65 kg m^2), which makes "
        "M(delta) indefinite for every number of modes. The reading rho = m_b/L0, "
        "J0 = rho L0^3/3, J_L = 0 reproduces Table A.2 and the poles of Table A.3 "
        "(see docs/parameters.md)."
    )
    return res
