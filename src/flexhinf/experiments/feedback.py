"""Extension (thesis Ch. 8): what measurement feedback costs, linear H-infinity designs.

For the Ch. 5 setting (one-mode arm; the design on the *primary* reading of the Ch. 5 design
disturbance, additive G_1 = [I_4; 0] of (5.13), as the ch5 claims) and the Ch. 7 setting
(design on modes 1-3, six-mode arm), the largest stable step and the steady tip error of

(a) the linear (order-1) full-state regulator of the chapter (``experiments.steps``), and
(b) the linear H-infinity output-feedback regulator of :mod:`flexhinf.linear.measured` driven
    by hub angle, hub velocity and tip position only,

each without and with sensor noise (seeded, :mod:`flexhinf.sim.noise`: Gaussian samples every
:data:`NOISE_DT` s joined linearly, the deviations of :data:`SENSORS`; for (a) the noise is the
tip-position noise on the regulated output y, the first design / modal coordinate, the other
states exact), searched with the same simulation settings, criterion and scan.

(c) Nonlinear (observer-based, Isidori-Astolfi) output feedback of orders 3 and 5 with
integral action on the tip error (:mod:`flexhinf.hji.integral_action`; without it the
friction step error decays slowly: 0.57 rad after 20 s of a 1 rad step at rho = 1, Ch. 5,
order 3; see docs/nonlinear-output-feedback.md 5b), built
by :func:`_nl_design` and run through :func:`nonlinear_output_loop`
(:func:`flexhinf.sim.regulator.observer_controller`): claims
``fb.<ch>.output_nl<k>.step_2pi`` and ``fb.<ch>.output_nl<k>_noise.step_2pi`` (the 2 pi
step, its verdict and rms tip error, without / with noise, and, where searched, the largest
stable step in the measured text); the largest stable step is searched for the (chapter,
order) pairs of :func:`nl_scan` and, with sensor noise, of :func:`nl_scan_noise`:

* --fast: :data:`NL_SCAN` (Ch. 5, order 3), no noisy search;
* default: :data:`NL_SCAN_DEFAULT` (Ch. 5 orders 3 and 5, Ch. 7 order 3) and
  :data:`NL_SCAN_NOISE_DEFAULT` (Ch. 5, order 3);
* --full: every (chapter, order) pair, with and without noise (:data:`NL_SCAN_FULL`).

Why the Ch. 7 searches are expensive (docs/nonlinear-output-feedback.md 5b, "Step count"):
the Ch. 7 observer has one fast real closed-loop mode, lambda = -3690 /s at the order-3
operating point (the Jacobian of the closed loop; it lives in the observer's rate estimates),
and the Dormand-Prince 5(4) step is stability-limited on it: h <= 3.3065 / 3690 = 0.90 ms,
i.e. ~33,500 steps for 30 s (measured: 33,490), against ~3,600 steps for the order-3
state-feedback loop of the same chapter (fastest mode -24.6 +- 291.6j, the arm's own).  So a
Ch. 7 order-3 default search costs ~52 s CPU and an order-5 one several minutes: the
default run gets the Ch. 7 order-3 search only, --full all of them.

Claims ``fb.*`` are labelled as an extension of the thesis.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from ..analysis.domains import max_stable_step
from ..linear.measured import measured_regulator
from ..models.arm import default_arm
from ..models.sensors import sensor_set
from ..sim import signals as S
from ..sim.closed_loop import ClosedLoop, ParametricPerturbation, SimResult, simulate
from ..sim.controllers import LinearController, Measurement, physical
from ..sim.noise import MeasurementNoise, gaussian_noise, sensor_noise
from ..sim.regulator import observer_controller
from . import steps
from .base import ChapterResult, Claim, FigureOut, RunContext

TWO_PI = 2 * math.pi
SENSORS: tuple[dict[str, Any], ...] = (
    {"name": "hub_angle", "noise": 1e-3}, {"name": "hub_velocity", "noise": 1e-2},
    {"name": "tip_position", "noise": 1e-3})
GAMMA_FACTOR = 2.0
#: noise: sample period [s] and seed (fixed, so the claims are reproducible bit for bit)
NOISE_DT = 1e-2
NOISE_SEED = 0
#: step [rad] whose response gives the steady tip error (rms of y - r over the last window)
ERROR_STEP = 1.0
#: orders of the nonlinear observer-based controller to add (hook, see the module docstring)
NONLINEAR_ORDERS = (3, 5)
#: (chapter, order) pairs whose (c) claims include the largest-stable-step search in every
#: run mode (--fast budget: a Ch. 7 order-5 run of 20 s costs ~11 s CPU and the Ch. 5 order-5
#: search ~10 s in --fast, so the others get the 2 pi step only there)
NL_SCAN = (("ch5", 3),)
#: the pairs searched in the default run: the Ch. 5 ones and Ch. 7 order 3 (~52 s CPU: 80
#: scan amplitudes and the bisection, each stable 30 s run ~33,500 steps, see the module
#: docstring); the Ch. 7 order-5 search costs several minutes and is left to --full
NL_SCAN_DEFAULT = (("ch5", 3), ("ch5", 5), ("ch7", 3))
#: the pairs whose largest stable step is also searched with sensor noise in the default
#: run (the noisy Ch. 5 order-3 search costs ~13 s of CPU)
NL_SCAN_NOISE_DEFAULT = (("ch5", 3),)
#: --full: every (chapter, order) pair, with and without sensor noise (issue 15 item 4)
NL_SCAN_FULL = tuple((c, k) for c in ("ch5", "ch7") for k in NONLINEAR_ORDERS)
SETTINGS: dict[str, dict[str, Any]] = {
    "ch5": dict(chapter="ch5", gamma=10.0, weight=5.0, sim_modes=1, disturbance="additive",
                design_modes=1),
    "ch7": dict(chapter="ch7", gamma=0.0, weight=5.0, i=4, sim_modes=6, perturbation=0.0,
                design_modes=3)}
VARIANTS = ("state", "state_noise", "output", "output_noise")
LABELS = {"state": "full state", "state_noise": "full state, noisy y",
          "output": "sensors (linear)", "output_noise": "sensors (linear), noisy"}


def _cfg(ctx: RunContext, chapter: str) -> dict[str, Any]:
    s = {k: v for k, v in SETTINGS[chapter].items() if k != "design_modes"}
    return steps.config(order=1, **s, **steps.resolution_settings(ctx))


@functools.lru_cache(maxsize=8)
def _regulator(design_modes: int, weight: float) -> Any:
    return measured_regulator(default_arm(design_modes, friction=False), list(SENSORS),
                              weight=weight, gamma_factor=GAMMA_FACTOR)


def _noise_horizon(cfg: dict[str, Any]) -> float:
    return max(float(cfg["horizon"]), 20.0) + 1.0


def _sim_options(cfg: dict[str, Any]) -> tuple[Any, ParametricPerturbation | None, float, str]:
    arm = default_arm(int(cfg["sim_modes"]), friction=bool(cfg["sim_friction"]))
    pert = (ParametricPerturbation.uniform(float(cfg["perturbation"]), 1.0)
            if cfg["perturbation"] else None)
    tl = float(cfg["torque_limit"])
    return arm, pert, (tl if tl > 0 else steps.TORQUE_CAP), ("saturate" if tl > 0 else "stop")


def _sensor_measurement(arm: Any, reg: Any) -> Measurement:
    Cs, _ = sensor_set(list(SENSORS)).linear(arm)
    return physical(arm.n, select=Cs, e_ref=reg.e_ref)


def _measured_loop(cfg: dict[str, Any], design_modes: int, amplitude: float,
                   noisy: bool = False) -> ClosedLoop:
    reg = _regulator(design_modes, float(cfg["weight"]))
    arm, pert, tl, mode = _sim_options(cfg)
    ctrl = LinearController(reg.A, reg.B, reg.C, reg.D,
                            measurement=_sensor_measurement(arm, reg))
    noise = (sensor_noise(list(SENSORS), t_final=_noise_horizon(cfg), seed=NOISE_SEED,
                          dt=NOISE_DT) if noisy else None)
    return ClosedLoop.build(arm, ctrl, reference=S.step(float(amplitude)), perturbation=pert,
                            torque_limit=tl, torque_mode=mode, noise=noise)  # type: ignore[arg-type]


def _state_loop(cfg: dict[str, Any], amplitude: float, noisy: bool = False) -> ClosedLoop:
    loop = steps.closed_loop(cfg, amplitude)
    if not noisy:
        return loop
    std = np.zeros(loop.controller.n_inputs)
    std[0] = float(SENSORS[2]["noise"])  # the tip-position noise on y (the first entry)
    noise = gaussian_noise(std, t_final=_noise_horizon(cfg), seed=NOISE_SEED, dt=NOISE_DT)
    return ClosedLoop.build(loop.plant, loop.controller, reference=loop.reference,
                            perturbation=loop.perturbation, torque_limit=loop.torque_limit,
                            torque_mode=loop.torque_mode, noise=noise)


def nonlinear_output_loop(cfg: dict[str, Any], result: object, amplitude: float, *,
                          noise: MeasurementNoise | None = None) -> ClosedLoop:
    """Hook for (c): the closed loop of an observer-based controller on the simulated arm of
    ``cfg``, driven by the sensors minus the reference on the angle sensors.

    ``result``: anything with ``polynomials()`` (the contract of
    ``flexhinf.hji.output_feedback``), fed by :data:`SENSORS` with the reference gain
    [1, 0, 1]; or a design object with ``controller`` (such a result), ``sensors`` (a
    :class:`~flexhinf.models.sensors.SensorSet`) and ``reference_gain`` (p,), whose sensors
    and gain are used instead.
    """
    arm, pert, tl, mode = _sim_options(cfg)
    ctrl_obj, sensors, e_ref = result, sensor_set(list(SENSORS)), np.array([1.0, 0.0, 1.0])
    if hasattr(result, "controller") and hasattr(result, "reference_gain"):
        ctrl_obj = getattr(result, "simulator_controller", result.controller)
        sensors = sensor_set(getattr(result, "sensors", sensors))
        e_ref = np.asarray(result.reference_gain, dtype=float)
    meas = physical(arm.n, select=sensors.linear(arm)[0], e_ref=e_ref)
    ctrl = observer_controller(ctrl_obj, measurement=meas)
    return ClosedLoop.build(arm, ctrl, reference=S.step(float(amplitude)), perturbation=pert,
                            torque_limit=tl, torque_mode=mode, noise=noise)  # type: ignore[arg-type]


@functools.lru_cache(maxsize=8)
def _nl_design(chapter: str, order: int, weight: float) -> Any:
    """Observer-based controller with integral action (:mod:`flexhinf.hji.integral_action`)
    for a chapter setting: Ch. 5 in the design coordinates (5.3), Ch. 7 on the
    ``design_modes``-mode modal arm; rho = rho_I = ``weight``, gamma = GAMMA_FACTOR x the
    output-feedback optimum of the linearisation."""
    from ..hji.arm_output_feedback import arm_observer_controller, ch5_observer_controller

    if chapter == "ch5":
        return ch5_observer_controller(order=order, weight=weight, integral_weight=weight,
                                       gamma_factor=GAMMA_FACTOR)
    return arm_observer_controller(order=order, weight=weight, integral_weight=weight,
                                   gamma_factor=GAMMA_FACTOR,
                                   modes=int(SETTINGS[chapter]["design_modes"]))


def nl_scan(ctx: RunContext) -> tuple[tuple[str, int], ...]:
    """(chapter, order) pairs of (c) whose largest stable step is searched in this run mode:
    :data:`NL_SCAN` in --fast, :data:`NL_SCAN_DEFAULT` in the default run,
    :data:`NL_SCAN_FULL` in --full."""
    return ctx.resolution(NL_SCAN, NL_SCAN_DEFAULT, NL_SCAN_FULL)


def nl_scan_noise(ctx: RunContext) -> tuple[tuple[str, int], ...]:
    """(chapter, order) pairs of (c) whose largest stable step is also searched with sensor
    noise: none in --fast, :data:`NL_SCAN_NOISE_DEFAULT` in the default run,
    :data:`NL_SCAN_FULL` in --full."""
    return ctx.resolution((), NL_SCAN_NOISE_DEFAULT, NL_SCAN_FULL)


def _scanned_txt(scan: tuple[tuple[str, int], ...]) -> str:
    return ", ".join(f"{c.upper()} order {k}" for c, k in scan)


def _nl_measure(ctx: RunContext, chapter: str) -> dict[str, Any]:
    """(c): per order of :data:`NONLINEAR_ORDERS`, the 2 pi step without and with noise
    (verdict of the chapter's criterion, rms tip error over the last window) and, where
    :func:`nl_scan` allows it, the largest stable step."""
    cfg = _cfg(ctx, chapter)
    scan, scan_noise = nl_scan(ctx), nl_scan_noise(ctx)

    def compute() -> dict[str, Any]:
        crit = steps.criterion(cfg)
        out: dict[str, Any] = {}
        for k in NONLINEAR_ORDERS:
            d = _nl_design(chapter, k, float(cfg["weight"]))
            oc = d.controller
            row: dict[str, Any] = {"gamma": oc.gamma, "gamma_opt": d.gamma_opt,
                                   "status": oc.status, "ratio": oc.coupling.ratio,
                                   "n_states": int(oc.drift.nvars) + 1}
            for tag, noise in (("", None), ("_noise", sensor_noise(
                    list(SENSORS), t_final=_noise_horizon(cfg), seed=NOISE_SEED,
                    dt=NOISE_DT))):
                r = _run(cfg, nonlinear_output_loop(cfg, d, TWO_PI, noise=noise))
                row["step_2pi" + tag] = bool(crit.judge(r.t, r.tip_rad, r.reference,
                                                        r.status))
                row["run_status" + tag] = str(r.status)
                row["t_end" + tag] = float(r.t[-1])
                sel = r.t >= r.t[-1] - float(cfg["window"]) - 1e-12
                row["tip_rms" + tag] = (float(np.sqrt(np.mean(
                    (r.tip_rad[sel] - r.reference[sel]) ** 2))) if r.reached_end
                    else float("nan"))
            row["max_step"] = (_search(nonlinear_output_loop(cfg, d, 1.0), cfg)
                               if (chapter, k) in scan else None)
            row["max_step_noise"] = (_search(nonlinear_output_loop(cfg, d, 1.0, noise=sensor_noise(
                list(SENSORS), t_final=_noise_horizon(cfg), seed=NOISE_SEED, dt=NOISE_DT)), cfg)
                if (chapter, k) in scan_noise else None)
            out[str(k)] = row
        return out

    key = {"experiment": "fb-nl", "chapter": chapter, "cfg": cfg, "sensors": SENSORS,
           "gamma_factor": GAMMA_FACTOR, "noise": [NOISE_DT, NOISE_SEED],
           "orders": NONLINEAR_ORDERS, "scan": [k for c, k in scan if c == chapter],
           "scan_noise": [k for c, k in scan_noise if c == chapter],
           "version": 1}
    return ctx.cached(key, compute)


def _loop(cfg: dict[str, Any], chapter: str, variant: str, amplitude: float) -> ClosedLoop:
    md = int(SETTINGS[chapter]["design_modes"])
    noisy = variant.endswith("_noise")
    if variant.startswith("state"):
        return _state_loop(cfg, amplitude, noisy)
    return _measured_loop(cfg, md, amplitude, noisy)


def _search(loop: ClosedLoop, cfg: dict[str, Any]) -> float:
    res = max_stable_step(loop, amplitudes=[float(a) for a in steps.scan_amplitudes(cfg)],
                          resolution=float(cfg["resolution"]),
                          horizon=float(cfg["horizon"]), criterion=steps.criterion(cfg),
                          rtol=float(cfg["rtol"]), atol=float(cfg["atol"]), dt_out=0.02,
                          state_bound=None, max_steps=int(cfg["max_steps"]), threads=1)
    return float("nan") if res.max_stable is None else float(res.max_stable)


def _run(cfg: dict[str, Any], loop: ClosedLoop) -> SimResult:
    return simulate(loop, t_final=float(cfg["horizon"]), dt_out=0.01,
                    max_steps=int(cfg["max_steps"]), deflection_bound=None)


def _tip_error(cfg: dict[str, Any], loop: ClosedLoop) -> float:
    """rms of y - r over the last ``window`` seconds of the ERROR_STEP response [rad]."""
    r = _run(cfg, loop)
    if not r.reached_end:
        return float("nan")
    sel = r.t >= r.t[-1] - float(cfg["window"]) - 1e-12
    return float(np.sqrt(np.mean((r.tip_rad[sel] - r.reference[sel]) ** 2)))


def _measure(ctx: RunContext, chapter: str) -> dict[str, Any]:
    cfg = _cfg(ctx, chapter)
    md = int(SETTINGS[chapter]["design_modes"])

    def compute() -> dict[str, Any]:
        reg = _regulator(md, float(cfg["weight"]))
        out: dict[str, Any] = {
            "gamma": reg.synthesis.gamma, "gamma_opt": reg.synthesis.gamma_opt,
            "closed_loop_norm": reg.synthesis.closed_loop_norm,
            "controller_order": int(reg.A.shape[0])}
        for v in VARIANTS:
            out[v] = _search(_loop(cfg, chapter, v, 1.0), cfg)
            out[v + "_tip_rms"] = _tip_error(cfg, _loop(cfg, chapter, v, ERROR_STEP))
        return out

    key = {"experiment": "fb", "chapter": chapter, "cfg": cfg, "sensors": SENSORS,
           "gamma_factor": GAMMA_FACTOR, "noise": [NOISE_DT, NOISE_SEED], "variants": VARIANTS,
           "error_step": ERROR_STEP, "version": 2}
    return ctx.cached(key, compute)


def _step_txt(v: float, cap: float) -> str:
    lb = " (scan limit: a lower bound)" if v >= cap - 1e-9 else ""
    return f"{steps.fmt_step(v)} rad{lb}"


def run(ctx: RunContext) -> ChapterResult:
    """Claims ``fb.*`` and the figures."""
    out = ChapterResult("fb", "Extension (Ch. 8): measurement feedback, linear H-infinity")
    sens = ", ".join(f"{s['name']} (noise {s['noise']:g})" for s in SENSORS)
    noise_txt = (f"seeded Gaussian noise (seed {NOISE_SEED}) with these deviations, samples "
                 f"every {NOISE_DT * 1e3:g} ms joined linearly (flexhinf.sim.noise)")
    results = {}
    for ch in ("ch5", "ch7"):
        ctx.progress(f"fb: {ch} state vs output feedback, with and without noise")
        cfg = _cfg(ctx, ch)
        r = _measure(ctx, ch)
        results[ch] = r
        cap = float(cfg["amp_max"])
        st, op, opn = float(r["state"]), float(r["output"]), float(r["output_noise"])
        txt = f"output feedback {_step_txt(op, cap)}, state feedback {_step_txt(st, cap)}"
        if not (math.isnan(op) or math.isnan(st)) and st < cap - 1e-9:
            txt += f", ratio {op / st:.3f}"
        errs = "; steady tip error (rms over the last {:g} s of a {:g} rad step): ".format(
            float(cfg["window"]), ERROR_STEP) + ", ".join(
            f"{LABELS[v]} {r[v + '_tip_rms']:.2e} rad" for v in VARIANTS)
        md = int(SETTINGS[ch]["design_modes"])
        reading = (" on the primary (additive, G_1 = [I_4; 0] of (5.13)) reading of the Ch. 5 "
                   "design disturbance" if ch == "ch5" else "")
        how_common = (
            f"two-Riccati central controller (Glover-Doyle, flexhinf.linear.measured) on "
            f"the {md}-mode design model without Coulomb friction, integrator on the tip "
            f"error, z = [{cfg['weight']:g} e; {cfg['weight']:g} xi; u], sensors {sens}, "
            f"torque disturbance weight 1, gamma = {GAMMA_FACTOR:g} gamma_opt = "
            f"{r['gamma']:.4g} (closed-loop norm {r['closed_loop_norm']:.4g}, checked "
            f"independently), controller order {r['controller_order']}; compared with "
            f"the order-1 full-state regulator of the chapter{reading}; all searched with the "
            f"same settings: {steps.describe(cfg)}")
        out.claims.append(Claim(
            id=f"fb.{ch}.output_linear.step_2pi",
            thesis=("Extension (Ch. 8, 'Design based on measurement feedback'): a linear "
                    "H-infinity regulator using only hub angle, hub velocity and tip position "
                    f"stabilises the {ch.upper()} arm for a 2 pi step"),
            measured=txt + errs, unit="",
            holds=None if math.isnan(op) else op >= TWO_PI,
            how=(how_common + "; sensor noise not simulated in this claim (see "
                 f"fb.{ch}.output_linear_noise.step_2pi); holds if the output-feedback "
                 "regulator's largest stable step is >= 2 pi")))
        stn = float(r["state_noise"])
        txt_n = (f"with sensor noise: output feedback {_step_txt(opn, cap)}, state feedback "
                 f"(noisy y) {_step_txt(stn, cap)}; without noise {steps.fmt_step(op)} / "
                 f"{steps.fmt_step(st)} rad")
        out.claims.append(Claim(
            id=f"fb.{ch}.output_linear_noise.step_2pi",
            thesis=("Extension (Ch. 8): with sensor noise on hub angle, hub velocity and tip "
                    f"position, the linear output-feedback regulator still stabilises the "
                    f"{ch.upper()} arm for a 2 pi step"),
            measured=txt_n + errs, unit="",
            holds=None if math.isnan(opn) else opn >= TWO_PI,
            how=(how_common + f"; sensor noise: {noise_txt} (the state-feedback comparison "
                 "gets the tip-position noise on its regulated output y, the other states "
                 "exact); holds if the noisy output-feedback loop's largest stable step is "
                 ">= 2 pi")))
        ctx.progress(f"fb: {ch} nonlinear output feedback, orders {NONLINEAR_ORDERS}")
        nl = _nl_measure(ctx, ch)
        results[ch]["nl"] = nl
        out.claims.extend(_nl_claims(ch, cfg, nl, sens, noise_txt, st))
    out.figures.append(_figure(ctx))
    out.figures.append(_bar_figure(ctx, results))
    out.notes = ("Measurement feedback (extension): the linear H-infinity output-feedback "
                 "regulator uses hub angle, hub velocity and tip position, with and without "
                 f"seeded sensor noise ({noise_txt}); the nonlinear observer-based controller "
                 "(Isidori-Astolfi, orders 3 and 5, with integral action on the tip error) "
                 "gets the 2 pi step with and without noise in both settings and the largest "
                 f"stable step for {_scanned_txt(nl_scan(ctx))}"
                 + (f" (with sensor noise for {_scanned_txt(nl_scan_noise(ctx))})"
                    if nl_scan_noise(ctx) else "")
                 + ("" if ctx.mode == "full" else " (the others in --full: budget)") + ".")
    return out


def _nl_claims(ch: str, cfg: dict[str, Any], nl: dict[str, Any], sens: str, noise_txt: str,
               state_step: float) -> list[Claim]:
    cap = float(cfg["amp_max"])
    claims = []
    for k in NONLINEAR_ORDERS:
        r = nl[str(k)]

        def run_txt(tag: str, r: dict[str, Any] = r) -> str:
            ok = "settled" if r["step_2pi" + tag] else "not settled"
            return (f"{ok} (run status {r['run_status' + tag]}, t_end {r['t_end' + tag]:.3g} "
                    f"s, rms tip error over the last {float(cfg['window']):g} s "
                    f"{r['tip_rms' + tag]:.2e} rad)")

        if r["max_step"] is None:
            scan = "largest stable step not searched (budget: the 2 pi step only)"
        else:
            scan = (f"largest stable step {_step_txt(float(r['max_step']), cap)} (order-1 "
                    f"full-state regulator: {_step_txt(state_step, cap)})")
        scan_noise = ""
        if r.get("max_step_noise") is not None:
            scan_noise = (f"; largest stable step with sensor noise "
                          f"{_step_txt(float(r['max_step_noise']), cap)}")
            if r.get("max_step") is not None:
                scan_noise += f" (without: {_step_txt(float(r['max_step']), cap)})"
        where = ("in the design coordinates (5.3), additive disturbance (5.9)" if ch == "ch5"
                 else f"on the {int(SETTINGS[ch]['design_modes'])}-mode modal arm")
        how = (f"extension beyond the thesis: observer-based controller of Isidori & Astolfi "
               f"(1992) by power series to order {k} (flexhinf.hji.output_feedback) with "
               f"integral action on the tip error (flexhinf.hji.integral_action: integrator "
               f"state measured, weight {float(cfg['weight']):g}), design "
               f"{where} without friction, z = [{float(cfg['weight']):g} e; "
               f"{float(cfg['weight']):g} x_I; u], sensors {sens}, gamma = {r['gamma']:.4g} "
               f"= {GAMMA_FACTOR:g} x the output-feedback optimum of the linearisation "
               f"({r['gamma_opt']:.4g}), coupling rho(XY)/gamma^2 = {r['ratio']:.3g}, design "
               f"status {r['status']}, {r['n_states']} controller states; simulated on the "
               f"arm of the chapter with {steps.describe(cfg)}; run status 'limit': the "
               f"torque passed the sanity cap of {steps.TORQUE_CAP:g} N m and the run "
               f"stopped; holds if the 2 pi step settles by the chapter's criterion")
        claims.append(Claim(
            id=f"fb.{ch}.output_nl{k}.step_2pi",
            thesis=(f"Extension (Ch. 8): the nonlinear observer-based H-infinity controller "
                    f"of order {k} using only hub angle, hub velocity and tip position "
                    f"stabilises the {ch.upper()} arm for a 2 pi step"),
            measured=f"2 pi step: {run_txt('')}; {scan}", unit="",
            holds=bool(r["step_2pi"]), how=how + "; no sensor noise"))
        claims.append(Claim(
            id=f"fb.{ch}.output_nl{k}_noise.step_2pi",
            thesis=(f"Extension (Ch. 8): with sensor noise, the order-{k} observer-based "
                    f"controller still stabilises the {ch.upper()} arm for a 2 pi step"),
            measured=f"2 pi step with sensor noise: {run_txt('_noise')}; without noise: "
                     f"{run_txt('')}{scan_noise}", unit="",
            holds=bool(r["step_2pi_noise"]), how=how + f"; sensor noise: {noise_txt}"))
    return claims


def _figure(ctx: RunContext) -> FigureOut:
    from ..analysis.domains import step_response_figure

    cfg = _cfg(ctx, "ch7")
    amp = math.pi
    kw = dict(t_final=float(cfg["horizon"]), dt_out=0.02, max_steps=int(cfg["max_steps"]),
              deflection_bound=steps.deflection_bound(cfg))
    runs = [simulate(_loop(cfg, "ch7", v, amp), **kw)  # type: ignore[arg-type]
            for v in ("state", "output", "output_noise")]
    fig = step_response_figure(
        runs, [f"full state, linear ({runs[0].status})",
               f"hub angle + velocity + tip, linear ({runs[1].status})",
               f"same, with sensor noise ({runs[2].status})"],
        title="Ch. 7 arm (6 modes), pi step: state vs measurement feedback")
    return FigureOut("fig_fb_step", fig, "Step of pi rad on the six-mode arm: the linear "
                     "full-state regulator of Ch. 7 and the linear H-infinity output-feedback "
                     "regulator from hub angle, hub velocity and tip position, without and "
                     f"with seeded sensor noise (samples every {NOISE_DT * 1e3:g} ms).")


def _bar_figure(ctx: RunContext, results: dict[str, dict[str, Any]]) -> FigureOut:
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 6))
    x = np.arange(len(results))
    nl_bars = [(o, tag) for o in NONLINEAR_ORDERS for tag in ("", "_noise")]
    nb = len(VARIANTS) + len(nl_bars)
    w = 0.8 / nb
    for k, v in enumerate(VARIANTS):
        a1.bar(x + (k - (nb - 1) / 2) * w, [results[ch][v] for ch in results], w,
               label=LABELS[v])
        a2.bar(x + (k - (nb - 1) / 2) * w, [results[ch][v + "_tip_rms"] for ch in results], w,
               label=LABELS[v])
    for j, (o, tag) in enumerate(nl_bars):
        k = len(VARIANTS) + j
        rows = [results[ch].get("nl", {}).get(str(o), {}) for ch in results]
        noisy = ", noisy" if tag else ""
        searched = nl_scan_noise(ctx) if tag else nl_scan(ctx)
        a1.bar(x + (k - (nb - 1) / 2) * w,
               [np.nan if r.get("max_step" + tag) is None else r["max_step" + tag]
                for r in rows], w,
               label=f"sensors, nonlinear order {o} + integral{noisy} (searched: "
                     f"{_scanned_txt(searched) or 'none'})",
               hatch="xx" if tag else "//")
        a2.bar(x + (k - (nb - 1) / 2) * w, [r.get("tip_rms" + tag, np.nan) for r in rows], w,
               label=f"sensors, nonlinear order {o}{noisy}: 2 pi step",
               hatch="xx" if tag else "//")
    for a in (a1, a2):
        a.set_xticks(x, [ch.upper() for ch in results])
    a1.axhline(TWO_PI, color="k", ls="--", lw=0.8, label="2 pi")
    a1.set_ylabel("largest stable step [rad]")
    a2.set_ylabel(f"rms tip error, last window of a {ERROR_STEP:g} rad step [rad]")
    a2.set_yscale("log")
    a1.set_title("what measurement feedback costs")
    fig.tight_layout()
    fig.subplots_adjust(bottom=0.34)
    a1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.1), ncol=2)
    cap = float(_cfg(ctx, "ch5")["amp_max"])
    return FigureOut("fig_fb_max_step", fig, "Largest stable step and steady tip error, Ch. 5 "
                     "and Ch. 7 settings: full state vs hub angle + hub velocity + tip "
                     f"position, without and with seeded sensor noise (bars at {cap:g} rad "
                     "are the scan limit, lower bounds); hatched: the nonlinear observer-"
                     "based controllers of orders 3 and 5 with integral action, without (//) "
                     "and with (xx) sensor noise (largest step searched for "
                     f"{_scanned_txt(nl_scan(ctx))} without noise and for "
                     f"{_scanned_txt(nl_scan_noise(ctx)) or 'none'} with noise; tip error of "
                     "their 2 pi step, missing where it did not settle).")
