r"""From an arm configuration to a controller: the settings of ``flexhinf design``.

:func:`design_controller` designs one of three kinds on a design model built from the arm's
parameters, with the reproduction's vetted settings as defaults (those of
:data:`flexhinf.experiments.steps.DEFAULTS`, restated here so that ``export`` does not depend
on ``experiments``):

* the design model has ``modes`` modes; ``modes = 1``: the Ch. 5 formulation (design
  coordinates (5.3), parametric uncertainty (5.1)-(5.2), integrator, gamma = 10 by default);
  ``modes >= 2``: the Ch. 7 formulation (modal coordinates (6.7), plant = the first
  ``plant_modes`` modes (default 3, i.e. i = 4), unmodeled modes as the disturbance
  (7.26)-(7.29), gamma = geometric mean of gamma_opt and 1/gamma_v by default);
* ``kind="hji"``: the nonlinear regulator of order ``order`` (default 3);
  ``kind="linear"``: the same formulation at order 1 (the linear H-infinity regulator);
  ``kind="thm63"``: the Theorem 6.3 regulator (6.23) on the modal model (needs modes >= 2);
* z = [rho e; rho xi; u] with rho = ``weight`` = 5 (the printed z = [e, u] leaves the
  integrator undetectable, see docs/hji.md);
* the design model WITHOUT the Coulomb sigmoid (``design_friction=False``).  The sigmoid
  ``C (2 / (1 + exp(-kappa w)) - 1) = C tanh(kappa w / 2)`` has poles at
  ``w = +- i pi / kappa``, so its Taylor series -- the one the power-series HJI solution
  uses -- converges only for ``|theta'| < pi / kappa`` (0.21 rad/s for kappa = 15): a
  design with it is refused unless ``force=True`` (then a :class:`SeriesValidityWarning`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

from ..exceptions import ArgumentError, InfeasibleGammaError, SeriesValidityWarning
from ..models.arm import ArmModel
from ..params import ArmParameters
from ..validation import check_scalar
from .data import ControllerData, from_regulator, from_thm63
from .defaults import DEFAULT_GAMMA_CH5, DEFAULT_ORDER, DEFAULT_PLANT_MODES, DEFAULT_WEIGHT

__all__ = ["DEFAULT_GAMMA_CH5", "DEFAULT_ORDER", "DEFAULT_PLANT_MODES", "DEFAULT_WEIGHT",
           "DesignResult", "coulomb_radius", "design_controller"]

DesignKind = Literal["linear", "thm63", "hji"]


@dataclass(frozen=True)
class DesignResult:
    """A designed controller and what it was designed on.

    Attributes
    ----------
    controller : ControllerData
    design_model : str
        One sentence naming the design model and formulation.
    formulation : {"ch5", "ch7", "thm63", "output-linear", "output-ch5", "output-ch7"}
        (the ``output-*`` ones: :mod:`flexhinf.export.design_output`)
    plant_modes : int
        Modes in the plant (Ch. 7 / Thm 6.3; the design model's modes for Ch. 5).
    warnings : tuple of str
    """

    controller: ControllerData
    design_model: str
    formulation: Literal["ch5", "ch7", "thm63", "output-linear", "output-ch5", "output-ch7"]
    plant_modes: int
    warnings: tuple[str, ...]


def coulomb_radius(params: ArmParameters) -> float:
    """Radius of convergence ``pi / kappa`` [rad/s] of the Taylor series of the Coulomb
    sigmoid ``tanh(kappa w / 2)`` (poles at ``w = +- i pi / kappa``)."""
    k = float(params.coulomb_slope)
    return math.inf if k == 0 else math.pi / k


def _plant_modes(arm: ArmModel, plant_modes: int | str | None, weight: float) -> int:
    if plant_modes is None:
        return min(DEFAULT_PLANT_MODES, arm.m - 1)
    if plant_modes == "auto":
        from ..linear.mode_selection import select_modes
        from ..models.modal import modal_model

        sel = select_modes(modal_model(arm), output_weight=weight)
        if sel.i_min_small_gain is None:
            raise ArgumentError(f"--plant-modes auto: the mode selection of 6.5.1 finds no "
                                f"feasible plant on the {arm.m}-mode design model "
                                f"({sel.message}); give --plant-modes or more --modes")
        return int(sel.i_min_small_gain) - 1
    p = check_scalar("plant_modes", plant_modes, integer=True)
    if not 1 <= p <= arm.m - 1:
        raise ArgumentError(f"plant_modes: must be in 1..{arm.m - 1} for a {arm.m}-mode design "
                            f"model (at least one mode must stay unmodeled), got {p}")
    return int(p)


def design_controller(params: ArmParameters, *, kind: DesignKind, order: int | None = None,
                      gamma: float | None = None, modes: int | None = None,
                      plant_modes: int | str | None = None, weight: float = DEFAULT_WEIGHT,
                      design_friction: bool = False, force: bool = False) -> DesignResult:
    """Design a controller for the arm of ``params`` (see the module docstring).

    Parameters
    ----------
    params
        Arm parameters (e.g. from a TOML configuration).
    kind
        ``"hji"``, ``"linear"`` or ``"thm63"``.
    order
        Degree of the HJI control law (default 3; ``linear`` and ``thm63``: 1).
    gamma
        Attenuation level (default: 10 for Ch. 5, the geometric mean of the bounds for
        Ch. 7 / Thm 6.3).
    modes
        Modes of the design model (default ``params.modes``).
    plant_modes
        Ch. 7 / Thm 6.3: modes in the plant (default 3), or ``"auto"``: the plant of the
        mode selection of 6.5.1 (small-gain reading), enlarged one mode at a time while
        the Ch. 7 problem (with its integrator and weight) has no feasible gamma.
    weight
        rho in z = [rho e; rho xi; u].
    design_friction
        Include the Coulomb sigmoid in the design model (refused without ``force``).
    force
        Accept a design model with the Coulomb sigmoid.

    Raises
    ------
    ArgumentError
        Unknown kind; an order the kind cannot have (< 1, or != 1 for linear / thm63);
        thm63 on a one-mode model; the Coulomb sigmoid without ``force``.
    InfeasibleGammaError, NotDetectableError, ProblemTooLargeError
        From the solvers (gamma out of range, order beyond the size caps).
    """
    from ..hji.regulators import ch5_regulator, ch7_regulator

    if kind not in ("linear", "thm63", "hji"):
        raise ArgumentError(f"kind: must be 'linear', 'thm63' or 'hji', got {kind!r}")
    if not isinstance(params, ArmParameters):
        raise ArgumentError(f"params: expected ArmParameters, got {type(params).__name__}")
    if order is None:
        order = DEFAULT_ORDER if kind == "hji" else 1
    order = int(check_scalar("order", order, integer=True))
    if order < 1:
        raise ArgumentError(f"order: the design needs order >= 1 (1 = linear), got {order}")
    if kind in ("linear", "thm63") and order != 1:
        raise ArgumentError(f"order: a {kind} controller has order 1, got {order}; use "
                            f"--kind hji for order {order}")
    rho = check_scalar("weight", weight, positive=True)
    m = int(params.modes if modes is None else check_scalar("modes", modes, integer=True))
    if not 1 <= m <= 40:
        raise ArgumentError(f"modes: must be in 1..40, got {m}")
    notes: list[str] = []
    if design_friction:
        r = coulomb_radius(params)
        how = "linearised" if kind != "hji" else "power-series"
        msg = (f"the design model contains the Coulomb sigmoid, whose Taylor series converges "
               f"only for |theta'| < pi/kappa = {r:.3g} rad/s (kappa = "
               f"{params.coulomb_slope:g} s/rad): the {how} design is valid only in that "
               f"tiny region (on a pi step the default arm's tip diverged)")
        if not force:
            raise ArgumentError(msg + "; design without it (the default, as the reproduction "
                                "does) or pass force=True / --force")
        warnings.warn(msg, SeriesValidityWarning, stacklevel=2)
        notes.append("WARNING: " + msg)
    arm = ArmModel.from_params(params, modes=m, friction=bool(design_friction))
    settings: dict[str, object] = {"kind": kind, "order": order, "weight": rho, "modes": m,
                "design_friction": bool(design_friction)}
    fr = "with" if design_friction else "without"
    if kind == "thm63":
        if m < 2:
            raise ArgumentError("modes: the Theorem 6.3 regulator needs a design model with "
                                ">= 2 modes (plant + unmodeled dynamics), got 1")
        from ..linear.norms import hinf_norm
        from ..linear.regulator import robust_regulator
        from ..linear.riccati import optimal_gamma
        from ..models.modal import modal_model

        p = _plant_modes(arm, plant_modes, rho)
        sp = modal_model(arm).split(p + 1)
        if gamma is None:
            go = optimal_gamma(sp.A_x, sp.B_x, sp.A_xv, rho * sp.C_x).gamma_opt
            gv = hinf_norm(sp.A_v, sp.B_v, sp.C_v).norm
            gamma = math.sqrt(go / gv) if gv > 0 and go > 0 else 1.2 * go
        res = robust_regulator(sp.A_x, sp.A_xv, sp.B_x, rho * sp.C_x, gamma=float(gamma),
                               frequencies=(0.0,), A_v=sp.A_v, B_v=sp.B_v)
        settings.update(plant_modes=p, gamma=float(gamma))
        c = from_thm63(res, arm, sp, settings=settings)
        dm = (f"linear modal model (6.7) of the {m}-mode arm {fr} Coulomb friction, plant = "
              f"modes 1..{p}, z = [{rho:g} C_x x; u], Theorem 6.3 regulator (6.23) for steps")
        return DesignResult(c, dm, "thm63", p, tuple(notes))
    if m == 1:
        g = DEFAULT_GAMMA_CH5 if gamma is None else gamma
        reg = ch5_regulator(arm, order=order, gamma=g, weight=rho, xi_weight=rho,
                            method="augmented", disturbance="parametric",
                            friction=bool(design_friction))
        settings.update(gamma=float(reg.gamma), formulation="ch5")
        dm = (f"1-mode arm {fr} Coulomb friction in the design coordinates (5.3), parametric "
              f"uncertainty (5.1)-(5.2), integrator, z = [{rho:g} e; {rho:g} xi; u], "
              f"order-{order} {'linear ' if order == 1 else ''}H-infinity regulator")
        c = from_regulator(reg, kind=kind, settings=settings)
        return DesignResult(c, dm, "ch5", 1, tuple(notes))
    p = _plant_modes(arm, plant_modes, rho)
    while True:
        try:
            reg = ch7_regulator(arm, order=order, gamma=gamma, i=p + 1, weight=rho,
                                eta_weight=rho, friction=bool(design_friction))
            break
        except InfeasibleGammaError as exc:
            # auto: the 6.5.1 plant is the smallest candidate; the Ch. 7 problem (with the
            # integrator and rho) may need more modes in the plant -- take the next one
            if plant_modes != "auto" or p + 1 >= m:
                raise
            notes.append(f"plant_modes auto: {p} mode(s) infeasible ({exc}); trying {p + 1}")
            p += 1
    settings.update(gamma=float(reg.gamma), plant_modes=p, formulation="ch7")
    dm = (f"{m}-mode arm {fr} Coulomb friction in the modal coordinates (6.7), plant = modes "
          f"1..{p}, modes {p + 1}..{m} as the disturbance (7.26)-(7.29), integrator, "
          f"z = [{rho:g} e; {rho:g} eta; u], order-{order} "
          f"{'linear ' if order == 1 else ''}H-infinity regulator")
    c = from_regulator(reg, kind=kind, settings=settings)
    return DesignResult(c, dm, "ch7", p, tuple(notes))
