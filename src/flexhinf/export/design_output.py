r"""``flexhinf design --feedback output``: controllers that read only the arm's sensors.

The sensors are the ``[[sensor]]`` tables of the arm configuration
(:func:`flexhinf.models.sensors.load_sensors`), in their order, with their noise levels as
the design's noise weights (a sensor with ``noise = 0`` gets the weight
:data:`flexhinf.hji.arm_output_feedback.DEFAULT_NOISE` in the nonlinear design; the linear
design refuses it: assumption A2 of the two-Riccati synthesis needs every sensor noisy).

* ``kind="linear"``: :func:`flexhinf.linear.measured.measured_regulator` (thesis Ch. 8,
  two-Riccati central controller of the arm linearised at the origin (2.10), tip-error
  integrator, z = [rho e; rho xi; u]);
* ``kind="hji"``: the observer-based controller of Isidori & Astolfi (1992) with integral
  action (:func:`flexhinf.hji.arm_output_feedback.arm_observer_controller`, modal error
  coordinates (6.7), or ``ch5_observer_controller`` in the design coordinates (5.3) for a
  one-mode design model), z = [rho e; u], integrator weight rho.

Both design at ``gamma`` when it is given, else at ``gamma_factor`` (default 2, the setting
of the reproduction's ``fb.*`` claims) times the output-feedback optimum of the
linearisation.  Neither contains the Coulomb sigmoid.
"""

from __future__ import annotations

from typing import Literal

from ..exceptions import ArgumentError
from ..models.arm import ArmModel
from ..params import ArmParameters
from ..validation import check_scalar
from .data import from_measured, from_observer
from .defaults import DEFAULT_ORDER, DEFAULT_WEIGHT
from .design import DesignResult

__all__ = ["DEFAULT_GAMMA_FACTOR", "design_output_controller"]

#: gamma = DEFAULT_GAMMA_FACTOR x the output-feedback optimum (as in experiments/feedback.py)
DEFAULT_GAMMA_FACTOR = 2.0


def design_output_controller(params: ArmParameters, sensors: object, *,
                             kind: Literal["linear", "hji"], order: int | None = None,
                             gamma: float | None = None,
                             gamma_factor: float = DEFAULT_GAMMA_FACTOR,
                             modes: int | None = None, weight: float = DEFAULT_WEIGHT
                             ) -> DesignResult:
    """Design an output-feedback set-point regulator (module docstring).

    Parameters
    ----------
    params
        Arm parameters.
    sensors
        A :class:`~flexhinf.models.sensors.SensorSet` or its tables; None (no
        ``[[sensor]]`` tables) is refused.
    kind
        ``"linear"`` or ``"hji"``.
    order
        Degree of the nonlinear controller (default 3; linear: 1).
    gamma, gamma_factor
        Level, or its multiple of the output-feedback optimum.
    modes
        Modes of the design model (default ``params.modes``).
    weight
        rho.

    Raises
    ------
    ArgumentError
        No sensors, another kind, a bad order.
    ConfigError
        Unknown sensor names or keys (from the sensor tables).
    NotDetectableError
        The sensors cannot detect the arm (e.g. hub velocity alone).
    InfeasibleGammaError
        ``gamma`` below the output-feedback optimum (the message names it).
    SynthesisAssumptionError, CouplingConditionError
        From the syntheses.
    """
    from ..models.sensors import sensor_set

    if sensors is None:
        raise ArgumentError("output feedback needs the arm's sensors: the configuration has no "
                            "[[sensor]] tables (add e.g. [[sensor]] name = \"tip_position\" "
                            "noise = 1e-3; names: hub_angle, hub_velocity, tip_position, "
                            "tip_velocity, root_strain)")
    if kind not in ("linear", "hji"):
        raise ArgumentError(f"kind: output feedback is designed for 'linear' or 'hji', got "
                            f"{kind!r} (thm63 is a state-feedback regulator)")
    ss = sensor_set(sensors)  # type: ignore[arg-type]
    if order is None:
        order = DEFAULT_ORDER if kind == "hji" else 1
    order = int(check_scalar("order", order, integer=True))
    if order < 1 or (kind == "linear" and order != 1):
        raise ArgumentError(f"order: a {kind} controller has order "
                            f"{'1' if kind == 'linear' else '>= 1'}, got {order}")
    rho = check_scalar("weight", weight, positive=True)
    gf = check_scalar("gamma_factor", gamma_factor, low=1.0)
    m = int(params.modes if modes is None else check_scalar("modes", modes, integer=True))
    if not 1 <= m <= 40:
        raise ArgumentError(f"modes: must be in 1..40, got {m}")
    arm = ArmModel.from_params(params, modes=m, friction=False)
    settings: dict[str, object] = {"kind": kind, "feedback": "output", "order": order,
                                   "weight": rho, "modes": m, "gamma_factor": gf,
                                   "sensors": list(ss.labels)}
    labels = ", ".join(ss.labels)
    if kind == "linear":
        from ..linear.measured import measured_regulator

        ss.check_detectable(arm)
        reg = measured_regulator(arm, ss, weight=rho, gamma_factor=gf, gamma=gamma)
        c = from_measured(reg, settings=settings)
        dm = (f"{m}-mode arm without Coulomb friction linearised at the origin (2.10), tip-"
              f"error integrator, z = [{rho:g} e; {rho:g} xi; u], torque disturbance and "
              f"sensor noise; sensors {labels}; two-Riccati H-infinity output feedback")
        return DesignResult(c, dm, "output-linear", m, ())
    from ..hji.arm_output_feedback import arm_observer_controller, ch5_observer_controller

    ss.check_detectable(arm)
    common = dict(order=order, gamma=gamma, gamma_factor=gf, sensors=ss, weight=rho,
                  friction=False, integral_weight=rho)
    if m == 1:
        d = ch5_observer_controller(arm, **common)  # type: ignore[arg-type]
        form: Literal["output-ch5", "output-ch7"] = "output-ch5"
        coords = "design coordinates (5.3)"
    else:
        d = arm_observer_controller(arm, modes=m, **common)  # type: ignore[arg-type]
        form = "output-ch7"
        coords = "modal error coordinates (6.7)"
    c = from_observer(d, settings=settings)
    dm = (f"{m}-mode arm without Coulomb friction in the {coords}, tip-error integrator, "
          f"z = [{rho:g} e; u] (integrator weight {rho:g}); sensors {labels}; observer-based "
          f"H-infinity output feedback (Isidori & Astolfi 1992) of order {order}, "
          f"observer status {d.controller.status}")
    return DesignResult(c, dm, form, m, ())
