"""Run a controller file on an arm: the simulator's form of a :class:`ControllerData`.

:func:`sim_controller` rebuilds the measurement (design coordinates (5.3) of the design arm,
or ``s = M x_d`` in modal coordinates (6.7)) and the normal form
``eta' = F eta + G s, u = p([s, eta])`` of :mod:`flexhinf.sim.controllers`;
:func:`check_model` compares the controller's model hash with the arm it is run on;
:func:`step_response` closes the loop on the nonlinear arm and reports step metrics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis.metrics import StepMetrics, step_metrics
from ..exceptions import ControllerFileError, ModelMismatchError, SimulationSetupError
from ..models.arm import ArmModel
from ..params import ArmParameters, from_mapping
from ..sim import signals as S
from ..sim.closed_loop import ClosedLoop, SimResult, simulate
from ..sim.controllers import ControllerForm, Measurement, design, physical
from ..sim.polynomial import pack_polynomial
from .data import ControllerData, model_hash

__all__ = ["StepRun", "check_model", "design_arm", "sim_controller", "step_response"]


def design_arm(ctrl: ControllerData) -> ArmModel:
    """The design arm of a controller, rebuilt from the parameters stored with it.

    Raises
    ------
    ControllerFileError
        No stored parameters, or they do not reproduce the stored model hash.
    """
    if not ctrl.model_params:
        raise ControllerFileError(f"this {ctrl.kind} controller stores no arm parameters")
    try:
        p = from_mapping(ctrl.model_params)
    except Exception as exc:  # the stored mapping is untrusted data
        raise ControllerFileError(f"model_params: not a valid arm configuration ({exc})"
                                  ) from None
    arm = ArmModel.from_params(p, modes=ctrl.design_modes, friction=ctrl.design_friction)
    h = model_hash(arm)
    if h != ctrl.model_hash:
        raise ControllerFileError(f"model_hash: the stored parameters give hash {h}, the file "
                                  f"says {ctrl.model_hash} (file edited or corrupted)")
    return arm


def check_model(ctrl: ControllerData, params: ArmParameters) -> list[str]:
    """Compare the controller's design model with the arm of ``params``.

    Returns the differing parameter names (empty when the hashes agree).

    Raises
    ------
    ModelMismatchError
        Never here; callers decide (see :func:`step_response`, ``allow_other_model``).
    """
    arm = ArmModel.from_params(params, modes=ctrl.design_modes, friction=ctrl.design_friction)
    if model_hash(arm) == ctrl.model_hash:
        return []
    mine = params.with_(modes=ctrl.design_modes).to_dict()
    theirs = ctrl.model_params
    diff = []
    for sec in sorted(set(mine) | set(theirs)):
        a, b = mine.get(sec, {}), theirs.get(sec, {})
        for k in sorted(set(a) | set(b)):
            if a.get(k) != b.get(k):
                diff.append(f"{sec}.{k}: controller {b.get(k)!r}, arm {a.get(k)!r}")
    return diff or ["(same parameters; friction or model switches differ)"]


def _embed(M: np.ndarray, md: int, m: int) -> np.ndarray:
    """Columns of ``M`` over [theta, delta_1..md, theta', delta'_1..md] placed in the
    physical state of an m-mode arm."""
    out = np.zeros((M.shape[0], 2 * (m + 1)))
    out[:, :md + 1] = M[:, :md + 1]
    out[:, m + 1:m + 2 + md] = M[:, md + 1:]
    return out


def sim_controller(ctrl: ControllerData, arm: ArmModel) -> ControllerForm:
    """The simulator's normal form of ``ctrl`` for a loop on ``arm``.

    Raises
    ------
    SimulationSetupError
        The arm has fewer modes than the design model, or the controller has several
        controls / is an HJI spec solution (no arm measurement).
    """
    if ctrl.measurement in ("state", "outputs"):
        raise SimulationSetupError("an HJI spec solution has no arm measurement; simulate it "
                                   "with the spec's own model")
    if len(ctrl.control_names) != 1:
        raise SimulationSetupError(f"the arm has one input (hub torque); the controller has "
                                   f"{len(ctrl.control_names)} controls")
    if arm.m < ctrl.design_modes:
        raise SimulationSetupError(f"the simulated arm has {arm.m} modes, fewer than the "
                                   f"controller's design model ({ctrl.design_modes})")
    meas: Measurement
    if ctrl.measurement == "design":
        meas = design(design_arm(ctrl))
    elif ctrl.measurement == "sensors":
        meas = sensor_measurement(ctrl, arm)
    else:
        meas = physical(arm.n, select=_embed(ctrl.measurement_matrix, ctrl.design_modes, arm.m))
    if meas.n_meas != ctrl.n_meas:
        raise ControllerFileError(f"n_meas: the {ctrl.measurement} measurement gives "
                                  f"{meas.n_meas} entries, the controller expects {ctrl.n_meas}")
    P = pack_polynomial(ctrl.u_exponents, ctrl.u_coefficients, name="controller")
    Q = (pack_polynomial(ctrl.eta_exponents, ctrl.eta_coefficients, n_vars=ctrl.n_inputs,
                         name="controller state field")
         if ctrl.has_state_polynomial else None)
    kind = "polynomial_dynamic" if Q is not None else "regulator"
    return ControllerForm(np.array(ctrl.F), np.array(ctrl.G), np.zeros(ctrl.n_states),
                          np.zeros(ctrl.n_meas), P, ctrl.n_meas, ctrl.n_states, kind,
                          meas, meas.names, dpoly=Q)


def sensor_measurement(ctrl: ControllerData, arm: ArmModel) -> Measurement:
    """``s = C_s x - r * reference_gain``: the stored sensors of an output-feedback
    controller read on the physical state of ``arm`` (its own mode shapes: the sensors
    measure the real arm, not the design model).

    Raises
    ------
    SimulationSetupError
        A sensor with a feedthrough (tip acceleration), which the simulator's measurement
        does not carry.
    """
    sens = ctrl.sensor_set()
    C, D = sens.linear(arm)
    if np.any(D):
        raise SimulationSetupError("the simulator's measurement is C x: a sensor with a "
                                   "torque feedthrough (tip_acceleration) cannot be simulated")
    return physical(arm.n, select=C, e_ref=ctrl.reference_gain,
                    names=None)


@dataclass(frozen=True)
class StepRun:
    """A step response of a controller on an arm.

    Attributes
    ----------
    result : SimResult
        The run (its ``status`` is the simulator's verdict).
    metrics : StepMetrics
        Of the tip angle (rad) towards the step.
    peak_deflection : float
        max |tip - theta| L [m] (validity of the small-deflection model).
    model_differences : tuple of str
        Parameters where the simulated arm differs from the design model (empty: same).
    """

    result: SimResult
    metrics: StepMetrics
    peak_deflection: float
    model_differences: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        r = self.result
        return {"status": r.status, "message": r.message, "t_end": r.t_end,
                "metrics": self.metrics.to_dict(), "peak_deflection_m": self.peak_deflection,
                "final_tip_rad": float(r.tip_rad[-1]) if r.tip_rad.size else math.nan,
                "model_differences": list(self.model_differences),
                "steps": r.n_steps, "wall_time_s": r.wall_time}


def step_response(ctrl: ControllerData, params: ArmParameters, *, amplitude: float,
                  t_final: float = 20.0, modes: int | None = None, friction: bool = True,
                  torque_limit: float | None = None, allow_other_model: bool = False,
                  dt_out: float = 0.01, max_steps: int = 200_000,
                  noise_seed: int | None = None, noise_dt: float | None = None) -> StepRun:
    """Step of ``amplitude`` rad on the nonlinear arm of ``params`` under ``ctrl``.

    ``noise_seed`` (output-feedback controllers only): add the stored sensors' noise
    (``[[sensor]]`` ``noise``, seeded Gaussian samples every ``noise_dt`` s joined linearly,
    :func:`flexhinf.sim.noise.sensor_noise`) to what the controller reads.

    Raises
    ------
    ModelMismatchError
        The arm is not the controller's design model and ``allow_other_model`` is False.
    SimulationSetupError
        ``noise_seed`` for a controller that stores no sensors.
    """
    if noise_seed is not None and not ctrl.is_output_feedback:
        raise SimulationSetupError(f"noise: this {ctrl.kind} controller reads no sensors "
                                   f"(state feedback); sensor noise needs an "
                                   f"output-feedback controller (design --feedback output)")
    diff = check_model(ctrl, params)
    if diff and not allow_other_model:
        raise ModelMismatchError(
            f"the controller (model hash {ctrl.model_hash}) was designed for another model: "
            + "; ".join(diff[:6]) + ("; ..." if len(diff) > 6 else "")
            + " -- pass allow_other_model=True (--other-model) to run it anyway")
    arm = ArmModel.from_params(params, modes=modes, friction=friction)
    form = sim_controller(ctrl, arm)
    noise = None
    if noise_seed is not None:
        from ..sim.noise import DEFAULT_NOISE_DT, sensor_noise

        noise = sensor_noise(ctrl.sensor_set(), t_final=float(t_final) + 1.0,
                             seed=int(noise_seed),
                             dt=DEFAULT_NOISE_DT if noise_dt is None else float(noise_dt))
    loop = ClosedLoop.build(arm, form, reference=S.step(float(amplitude)),
                            torque_limit=torque_limit, torque_mode="saturate", noise=noise)
    res = simulate(loop, t_final=float(t_final), dt_out=dt_out, max_steps=max_steps)
    n = res.tip_rad.size
    if n >= 2 and np.all(np.isfinite(res.tip_rad)):
        met = step_metrics(res.t, res.tip_rad, reference=float(amplitude), u=res.u)
    else:
        nan = math.nan
        met = StepMetrics(nan, nan, nan, nan, nan, nan, nan, False)
    defl = (res.tip_rad - res.x[:, 0]) * arm.structure.length if n else np.zeros(0)
    pk = float(np.nanmax(np.abs(defl))) if defl.size else math.nan
    return StepRun(res, met, pk, tuple(diff))
