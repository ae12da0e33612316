r"""The built-in tasks of ``flexhinf sweep`` and their registry :data:`TASKS`.

The sweep machinery (:mod:`flexhinf.sim.sweep_spec`, :mod:`flexhinf.sim.sweep`) knows no
task by name: it sits below the layers the tasks use (``arm_step`` reads
:mod:`flexhinf.analysis.metrics`, ``max_step`` is :func:`flexhinf.experiments.steps.max_step_task`).
Importing this module registers :data:`TASKS` with
:func:`flexhinf.sim.sweep_spec.register_tasks`; ``flexhinf sweep`` imports it, and so must a
Python caller that names a built-in task in a spec (a callable can always be passed directly).

A task is a module-level function ``task(params: dict) -> {"status", "metrics", "message"}``
with a ``PARAMS`` attribute holding every parameter it accepts and its default; the sweep
spec may only name these.  Models and controllers are cached per worker process.
"""

from __future__ import annotations

import functools
import math
import time
from typing import Any

from ..analysis.metrics import step_metrics
from ..models.arm import ArmModel
from ..sim import signals as S
from ..sim import standins as SI
from ..sim.closed_loop import ClosedLoop, ParametricPerturbation, simulate
from ..sim.sweep_spec import arm_parameters, register_tasks


@functools.lru_cache(maxsize=32)
def _arm(modes: int, payload: float | None, friction: bool, arm: str = "") -> ArmModel:
    p = arm_parameters(arm)
    if payload is not None:
        p = p.with_(payload_mass=payload)
    return ArmModel.from_params(p, modes=modes, friction=friction)


@functools.lru_cache(maxsize=64)
def _controller(kind: str, order: int, modes: int, design_modes: int, beta: float,
                tip_weight: float, arm: str = "") -> object:
    nominal = _arm(modes, None, True, arm)
    if kind == "regulator":
        da = _arm(design_modes, None, False, arm)
        return SI.design_regulator(da, tip_weight=tip_weight,
                                   cubic=beta if order >= 3 else 0.0)
    if order >= 3:
        return SI.cubic_feedback(nominal, beta=beta, tip_weight=tip_weight)
    return SI.lqr_feedback(nominal, tip_weight=tip_weight)


#: the parameters of :func:`arm_step` and their defaults (its ``PARAMS``)
ARM_STEP_PARAMS: dict[str, Any] = {
    "modes": 6, "design_modes": 1, "controller": "state", "order": 3, "beta": 0.01,
    "tip_weight": 100.0, "amplitude": 1.0, "payload": None, "friction": True,
    "perturbation": 0.0, "torque_limit": 0.0, "t_final": 10.0, "rtol": 1e-6, "atol": 1e-9,
    "dt_out": 0.01, "state_bound": 1e3, "seed": 0, "arm": "",
}


def arm_step(params: dict[str, Any]) -> dict[str, Any]:
    """Step response of the nonlinear arm with a stand-in controller (see ``PARAMS``).

    ``controller``: "state" (LQR for order 1, LQR + dense cubic for order 3, designed on the
    nominal ``modes``-mode arm) or "regulator" (LQR + integrator on the design coordinates
    of a ``design_modes``-mode arm without friction).  ``payload`` changes the simulated
    arm only (the controller keeps the nominal design); ``perturbation`` is the amplitude
    of the 5.6.1 sine perturbation of all four parameters at 1 rad/s.  ``arm`` is an arm
    configuration (:func:`flexhinf.sim.sweep_spec.arm_config`, from the spec's ``[arm]``
    table; "" = the default arm), used for the design and the simulated arm; ``payload``
    (default ``None``: the arm's own payload mass) overrides the payload mass of the
    simulated arm.
    """
    p = dict(ARM_STEP_PARAMS)
    p.update(params)
    arm_cfg = str(p["arm"])
    payload = None if p["payload"] is None else float(p["payload"])
    arm = _arm(int(p["modes"]), payload, bool(p["friction"]), arm_cfg)
    ctrl = _controller(str(p["controller"]), int(p["order"]), int(p["modes"]),
                       int(p["design_modes"]), float(p["beta"]), float(p["tip_weight"]),
                       arm_cfg)
    pert = (ParametricPerturbation.uniform(float(p["perturbation"]), 1.0)
            if p["perturbation"] else None)
    tl = float(p["torque_limit"]) or None
    loop = ClosedLoop.build(arm, ctrl, reference=S.step(float(p["amplitude"])),
                            perturbation=pert, torque_limit=tl)
    t0 = time.perf_counter()
    r = simulate(loop, t_final=float(p["t_final"]), rtol=float(p["rtol"]),
                 atol=float(p["atol"]), dt_out=float(p["dt_out"]),
                 state_bound=float(p["state_bound"]))
    wall = time.perf_counter() - t0
    metrics: dict[str, Any] = {"t_end": r.t_end, "n_steps": r.n_steps, "n_rhs": r.n_rhs,
                               "wall_time": wall, "saturated_steps": r.saturated_steps}
    if r.t.size >= 2:
        m = step_metrics(r.t, r.tip_rad, reference=float(p["amplitude"]), u=r.u)
        metrics.update(m.to_dict())
    metrics["final_tip_error"] = (float(abs(r.tip_rad[-1] - float(p["amplitude"])))
                                  if r.t.size else math.nan)
    return {"status": r.status, "metrics": metrics, "message": r.message}


arm_step.PARAMS = ARM_STEP_PARAMS  # type: ignore[attr-defined]


def sleep_task(params: dict[str, Any]) -> dict[str, Any]:
    """Test task: sleeps ``sleep`` seconds and echoes ``i`` (for resume / kill tests)."""
    time.sleep(float(params.get("sleep", 0.0)))
    if params.get("fail"):
        raise RuntimeError(f"requested failure for i={params.get('i')}")
    return {"status": "converged", "metrics": {"i": params.get("i")}}


sleep_task.PARAMS = {"i": 0, "sleep": 0.0, "fail": False}  # type: ignore[attr-defined]


#: built-in task names -> "module:function" (resolved lazily by the sweep machinery)
TASKS: dict[str, str] = {
    "arm_step": "flexhinf.experiments.sweep_tasks:arm_step",
    "sleep": "flexhinf.experiments.sweep_tasks:sleep_task",
    "max_step": "flexhinf.experiments.steps:max_step_task",
}

register_tasks(TASKS)
