r"""Set-point experiments of Ch. 5 and Ch. 7: regulator designs, closed loops, and the
maximum-stable-step search, run as resumable sweep tasks.

One *configuration* (a flat dict, see :data:`DEFAULTS`) fixes the design (chapter, order,
gamma, output weight, whether the design model has Coulomb friction, first unmodeled mode)
and the simulation (modes, friction, parametric perturbation, torque limit, horizon, stability
criterion, scan grid).  :func:`max_step_task` is the sweep task: it designs the regulator with
:mod:`flexhinf.hji.regulators`, closes the loop on the nonlinear arm with
:mod:`flexhinf.sim` and searches the largest step amplitude it settles from
(:func:`flexhinf.analysis.domains.max_stable_step`).  :func:`run_configs` runs a list of
configurations through :func:`flexhinf.sim.sweep.run_sweep` with the results stored in
``<out>/.cache/sweeps.sqlite``, so an interrupted reproduction resumes.

Settings not printed in the thesis (all stated in each claim's ``how``):

* integrator penalty: z = [rho e; rho xi; u] (the printed z = [e, u] leaves the integrator
  state undetectable, so (3.7) has no stabilising solution; see docs/hji.md);
* "no torque limit" runs stop (counted unstable) if the controller asks for more than
  :data:`TORQUE_CAP` = 10 kN m, a physically meaningless torque; the "realistic" limit
  saturates the torque at :data:`REALISTIC_TORQUE` = 20 N m (about 4 x the Coulomb amplitude);
* stable = the run reaches the horizon without diverging and either settles
  (|y - r| <= abs_tol + rel_tol |r| over the last ``window`` seconds) or its error decays
  (max error over the last window <= ``decay`` x that over the first); a run that exhausts
  ``max_steps`` integration steps counts as unstable.

Models (issue 10): ``design_kind`` / ``plant_kind`` choose the model the regulator is
designed on and the simulated ("truth") plant: ``"thesis"`` (model (2.2), the default, as
printed) or ``"stiffened"`` (:mod:`flexhinf.models.stiffened`, centrifugal stiffening).
Every run checks the simulated model's mass matrix M(delta) (a run through a singular or
indefinite M ends ``outside_validity``); ``deflection_bound`` > 0 also ends a run whose tip
deflection |Phi_e' delta| / L0 passes that fraction of the link length.  A step search whose
stable interval ends at the validity limit reports ``limited_by = "outside_validity"``: the
model cannot judge larger steps, which is not an instability.  The thesis reproductions
keep ``deflection_bound = 0`` (none) and report the peak deflection.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np

from ..analysis.domains import StabilityCriterion, max_stable_step
from ..exceptions import FlexhinfError
from ..models.arm import ArmModel, default_arm
from ..params import ArmParameters, ModelKind
from ..sim import signals as S
from ..sim.closed_loop import ClosedLoop, ParametricPerturbation, simulate
from ..sim.regulator import hji_controller as controller  # public adapter (was defined here)
from ..sim.sweep import run_sweep
from ..sim.sweep_spec import arm_parameters
from .base import RunContext, code_version

if TYPE_CHECKING:
    from ..hji.regulators import DisturbanceModel

#: enters the run keys: the package version and a hash of this module's source (not a
#: hand-bumped number), so editing the task recomputes the stored sweeps
TASK_VERSION = code_version(__name__)
TORQUE_CAP = 1.0e4
REALISTIC_TORQUE = 20.0

DEFAULTS: dict[str, Any] = {
    "chapter": "ch5",          # "ch5" (design coordinates, 1 mode) or "ch7" (modal, 6 modes)
    "order": 3,                # degree of the control law (1 = linear H-infinity)
    "gamma": 10.0,             # attenuation level (ch7: 0 -> geometric mean of the bounds)
    "weight": 5.0,             # rho in z = [rho e; rho xi; u]
    "friction_design": False,  # Coulomb sigmoid in the design model
    "disturbance": "parametric",  # ch5 design disturbance: "additive" (G_1 = [I_4; 0] of
                               # (5.13), the thesis's reading) or "parametric" ((5.1)-(5.2))
    "i": 4,                    # ch7: first unmodeled mode (plant = modes 1..i-1)
    "sim_modes": 1,            # modes of the simulated arm
    "sim_friction": True,      # Coulomb friction in the simulated arm
    "perturbation": 0.2,       # amplitude of the 5.6.1 sine perturbation (0 = none)
    "torque_limit": 0.0,       # 0: none (sanity cap TORQUE_CAP, run stops); > 0: saturation
    "horizon": 30.0, "window": 5.0, "abs_tol": 0.05, "rel_tol": 0.02, "decay": 0.5,
    "amp_min": 0.25, "amp_max": 4 * math.pi, "amp_step": 0.25, "resolution": 0.01,
    "max_steps": 200_000, "rtol": 1e-6, "atol": 1e-9,
    "design_kind": "thesis",   # model the regulator is designed on ("thesis" / "stiffened")
    "plant_kind": "thesis",    # simulated (truth) model
    "deflection_bound": 0.0,   # validity bound on |Phi_e' delta| / L0 (0: none)
    "arm": "",                 # arm configuration (sweep_spec.arm_config JSON); "": default
}
MODEL_KINDS = ("thesis", "stiffened")
DISTURBANCE_KINDS = ("additive", "parametric")


def config(**changes: Any) -> dict[str, Any]:
    """A full configuration: :data:`DEFAULTS` updated with ``changes`` (unknown keys rejected)."""
    bad = set(changes) - set(DEFAULTS)
    if bad:
        raise KeyError(f"unknown configuration keys {sorted(bad)}")
    for key in ("design_kind", "plant_kind"):
        if key in changes and changes[key] not in MODEL_KINDS:
            raise KeyError(f"{key}: {changes[key]!r} is not one of {MODEL_KINDS}")
    if "disturbance" in changes and changes["disturbance"] not in DISTURBANCE_KINDS:
        raise KeyError(f"disturbance: {changes['disturbance']!r} is not one of "
                       f"{DISTURBANCE_KINDS}")
    return {**DEFAULTS, **changes}


@functools.lru_cache(maxsize=16)
def _arm(modes: int, friction: bool, kind: str = "thesis", arm: str = "") -> ArmModel:
    if not arm and kind == "thesis":
        return default_arm(int(modes), friction=bool(friction))
    params = arm_parameters(arm) if arm else ArmParameters()
    return ArmModel.from_params(params, modes=int(modes), friction=bool(friction),
                                kind=cast("ModelKind", kind))


def arm(modes: int, friction: bool, kind: str = "thesis", arm: str = "") -> ArmModel:
    """The (cached) arm of a model kind with ``modes`` modes (``arm``: a configuration)."""
    return _arm(int(modes), bool(friction), str(kind), str(arm))


@functools.lru_cache(maxsize=64)
def _regulator(chapter: str, order: int, gamma: float, weight: float, friction: bool,
               i: int, kind: str = "thesis", arm: str = "",
               disturbance: DisturbanceModel = "parametric") -> Any:
    from ..hji.regulators import ch5_regulator, ch7_regulator
    if chapter == "ch5":
        return ch5_regulator(_arm(1, friction, kind, arm), order=order, gamma=gamma,
                             weight=weight, xi_weight=weight, method="augmented",
                             disturbance=disturbance, friction=friction)
    return ch7_regulator(_arm(6, friction, kind, arm), order=order, gamma=(gamma or None),
                         i=i, weight=weight, eta_weight=weight, friction=friction)


def regulator(cfg: dict[str, Any]) -> Any:
    """The (cached) HJI regulator of a configuration."""
    return _regulator(str(cfg["chapter"]), int(cfg["order"]), float(cfg["gamma"]),
                      float(cfg["weight"]), bool(cfg["friction_design"]), int(cfg["i"]),
                      str(cfg["design_kind"]), str(cfg.get("arm", "")),
                      str(cfg.get("disturbance", "parametric")))


def deflection_bound(cfg: dict[str, Any]) -> float | None:
    """The configuration's validity bound on |Phi_e' delta| / L0 (None: none)."""
    v = float(cfg["deflection_bound"])
    return v if v > 0 else None


def closed_loop(cfg: dict[str, Any], amplitude: float = 1.0) -> ClosedLoop:
    """The closed loop of a configuration with a step reference of ``amplitude`` rad."""
    reg = regulator(cfg)
    plant = _arm(int(cfg["sim_modes"]), bool(cfg["sim_friction"]), str(cfg["plant_kind"]),
                 str(cfg.get("arm", "")))
    pert = (ParametricPerturbation.uniform(float(cfg["perturbation"]), 1.0)
            if cfg["perturbation"] else None)
    tl = float(cfg["torque_limit"])
    return ClosedLoop.build(plant, controller(reg), reference=S.step(float(amplitude)),
                            perturbation=pert, torque_limit=tl if tl > 0 else TORQUE_CAP,
                            torque_mode="saturate" if tl > 0 else "stop")


def link_length(cfg: dict[str, Any]) -> float:
    """Link length of the simulated arm [m]."""
    return float(_arm(int(cfg["sim_modes"]), bool(cfg["sim_friction"]),
                      str(cfg["plant_kind"]), str(cfg.get("arm", ""))).structure.length)


def response(cfg: dict[str, Any], amplitude: float, t_final: float = 20.0) -> Any:
    """Step response of a configuration (SimResult sampled every 0.01 s), cached."""
    return _response(tuple(sorted(cfg.items())), float(amplitude), float(t_final))


@functools.lru_cache(maxsize=64)
def _response(items: tuple, amplitude: float, t_final: float) -> Any:
    cfg = dict(items)
    return simulate(closed_loop(cfg, amplitude), t_final=t_final, dt_out=0.01,
                    max_steps=int(cfg["max_steps"]), deflection_bound=deflection_bound(cfg))


def criterion(cfg: dict[str, Any]) -> StabilityCriterion:
    """Stability verdict of a configuration."""
    return StabilityCriterion(window=float(cfg["window"]), abs_tol=float(cfg["abs_tol"]),
                              rel_tol=float(cfg["rel_tol"]), decay=float(cfg["decay"]))


def scan_amplitudes(cfg: dict[str, Any]) -> np.ndarray:
    """Coarse scan amp_min, amp_min + amp_step, ... of a configuration, ending at amp_max."""
    amps = np.arange(float(cfg["amp_min"]), float(cfg["amp_max"]) + 1e-9,
                     float(cfg["amp_step"]))
    if amps[-1] < float(cfg["amp_max"]) - 1e-9:
        amps = np.append(amps, float(cfg["amp_max"]))
    return amps


def max_step_task(params: dict[str, Any]) -> dict[str, Any]:
    """Sweep task: design, close the loop, search the maximum stable step."""
    cfg = config(**params)
    t0 = time.perf_counter()
    try:
        reg = regulator(cfg)
    except FlexhinfError as exc:
        return {"status": "infeasible", "metrics": {}, "message": f"{type(exc).__name__}: {exc}"}
    t_design = time.perf_counter() - t0
    loop = closed_loop(cfg, 1.0)
    amps = scan_amplitudes(cfg)
    t1 = time.perf_counter()
    res = max_stable_step(loop, amplitudes=cast("Sequence[float]", amps),
                          resolution=float(cfg["resolution"]), horizon=float(cfg["horizon"]),
                          criterion=criterion(cfg),
                          rtol=float(cfg["rtol"]), atol=float(cfg["atol"]), dt_out=0.02,
                          state_bound=None, max_steps=int(cfg["max_steps"]), threads=1,
                          deflection_bound=deflection_bound(cfg))
    # model validity: peak tip deflection in the 2 pi step and along the scan
    r2 = simulate(closed_loop(cfg, 2 * math.pi), t_final=float(cfg["horizon"]), dt_out=0.02,
                  max_steps=int(cfg["max_steps"]), deflection_bound=deflection_bound(cfg))
    L0 = link_length(cfg)
    pk = res.peak_deflection if res.peak_deflection is not None else np.zeros(0)
    stable_pk = pk[res.stable] if pk.size else pk
    metrics = {
        "peak_deflection_2pi": float(r2.peak_deflection * L0),
        "peak_deflection_2pi_rel": float(r2.peak_deflection),
        "min_mass_denominator_2pi": float(r2.min_mass_denominator),
        "status_2pi": r2.status,
        "limited_by": res.limited_by, "failure_status": res.failure_status,
        "first_invalid": res.first_invalid,
        "peak_deflection_stable_rel": float(np.max(stable_pk)) if stable_pk.size else math.nan,
        "max_stable": res.max_stable, "first_failure": res.first_failure,
        "islands": [list(map(float, iv)) for iv in res.islands],
        "evaluations": res.evaluations, "scan_statuses": sorted(set(res.statuses)),
        "gamma": float(reg.gamma), "gamma_opt": float(reg.gamma_opt),
        "max_closed_loop_eig": float(np.max(np.real(reg.closed_loop_eigs))),
        "terms": int(reg.control.exponents.shape[0]), "design_time": t_design,
        "search_time": time.perf_counter() - t1,
    }
    return {"status": "converged", "metrics": metrics, "message": reg.notes[:300]}


max_step_task.PARAMS = dict(DEFAULTS)  # type: ignore[attr-defined]


def resolution_settings(ctx: RunContext) -> dict[str, Any]:
    """Scan grid, bisection resolution and horizon for the run mode."""
    return ctx.resolution(
        {"amp_step": 2.0, "resolution": 0.1, "horizon": 20.0, "amp_max": 40.0},
        {"amp_step": 0.5, "resolution": 0.01, "horizon": 30.0, "amp_max": 40.0},
        {"amp_step": 0.2, "resolution": 0.002, "horizon": 40.0, "amp_max": 40.0})


def run_configs(ctx: RunContext, configs: list[dict[str, Any]], *, name: str
                ) -> list[dict[str, Any]]:
    """Run :func:`max_step_task` for every configuration (resumable); one dict per config
    with ``status``, ``message`` and the task's metrics."""
    db = Path(ctx.out_dir) / ".cache" / "sweeps.sqlite"
    db.parent.mkdir(parents=True, exist_ok=True)
    executor: Literal["serial", "process", "dask"] = (
        "dask" if ctx.scheduler else ("serial" if ctx.jobs <= 1 else "process"))
    res = run_sweep(configs, max_step_task, db=db, sweep=name, task="max_step_task",
                    task_version=TASK_VERSION, workers=max(1, ctx.jobs), executor=executor,
                    scheduler=ctx.scheduler, chunk_size=1, progress=ctx.show_progress)
    out = []
    for row in res.rows:
        d = {"status": row.status, "message": row.message}
        d.update(row.metrics)
        out.append(d)
    return out


def describe(cfg: dict[str, Any]) -> str:
    """One sentence with the settings of a configuration (for a claim's ``how``)."""
    tl = float(cfg["torque_limit"])
    lim = (f"torque saturated at {tl:g} N m" if tl > 0 else
           f"no torque limit (runs asking > {TORQUE_CAP:g} N m count as unstable)")
    des = ("design model with" if cfg["friction_design"] else "design model without") + \
        " Coulomb friction"
    dist = cfg.get("disturbance", "parametric")
    dm = (f"1-mode arm, design coordinates (5.3), {dist} disturbance "
          + ("v on all four design states, G_1 = [I_4; 0] of (5.13)" if dist == "additive"
             else "(5.1)-(5.2), vanishing at x = 0")) if cfg["chapter"] == "ch5" else \
        f"6-mode arm, modal coordinates (6.7), plant = modes 1..{int(cfg['i']) - 1}"
    g = f"gamma = {cfg['gamma']:g}" if cfg["gamma"] else "gamma = geometric mean of bounds"
    pert = (f"parameters perturbed by {100 * cfg['perturbation']:g} % sin(t) (5.6.1)"
            if cfg["perturbation"] else "no parameter perturbation")
    dk = "" if cfg["design_kind"] == "thesis" else f", designed on the {cfg['design_kind']} model"
    pk = "" if cfg["plant_kind"] == "thesis" else f"{cfg['plant_kind']} "
    vb = ("" if not float(cfg["deflection_bound"]) else
          f"; outside the model's validity (not unstable) when M(delta) loses definiteness or "
          f"|w(L0)| > {100 * float(cfg['deflection_bound']):g} % of L0")
    return (f"order-{cfg['order']} HJI regulator ({dm}; {des}; {g}, z = [{cfg['weight']:g} e; "
            f"{cfg['weight']:g} xi; u]{dk}); simulated on the {cfg['sim_modes']}-mode {pk}arm "
            f"with{'' if cfg['sim_friction'] else 'out'} friction, {pert}, {lim}{vb}; stable = no "
            f"divergence and either settled (|y - r| <= {cfg['abs_tol']:g} + "
            f"{cfg['rel_tol']:g}|r| over the last {cfg['window']:g} s of {cfg['horizon']:g} s) "
            f"or decaying (max error over the last {cfg['window']:g} s <= {cfg['decay']:g} x "
            f"that over the first {cfg['window']:g} s); scan {cfg['amp_min']:g}.."
            f"{cfg['amp_max']:.3g} rad step {cfg['amp_step']:g}, bisection to "
            f"{cfg['resolution']:g} rad")


def _capped(v: float, cap: float) -> bool:
    return v >= cap - 1e-9


def close_to(a: float, b: float, cap: float, *, rel: float, res: float) -> bool | None:
    """|a - b| <= max(rel b, res); undecidable (None) when either is NaN or both reach the
    scan limit ``cap`` (then both are only known to be >= cap)."""
    if math.isnan(a) or math.isnan(b) or (_capped(a, cap) and _capped(b, cap)):
        return None
    return abs(a - b) <= max(rel * abs(b), res)


def less_than(a: float, b: float, cap: float, *, res: float) -> bool | None:
    """a < b - res, with values at the scan limit read as ">= cap" (None if undecidable)."""
    if math.isnan(a) or math.isnan(b) or (_capped(a, cap) and _capped(b, cap)):
        return None
    if _capped(a, cap):
        return False
    return a < b - res


def ratio_in(num: float, den: float, cap: float, lo: float, hi: float) -> bool | None:
    """lo <= num / den <= hi, reading scan-limit values as lower bounds (None if undecidable)."""
    if math.isnan(num) or math.isnan(den) or den <= 0 or _capped(den, cap):
        return None
    r = num / den
    if _capped(num, cap):  # only a lower bound of the ratio is known
        return False if r > hi else None
    return lo <= r <= hi


class Searches:
    """Results of :func:`run_configs` by key, with the helpers the chapters need."""

    def __init__(self, ctx: RunContext, configs: dict[str, dict[str, Any]], *, name: str):
        self.configs = configs
        keys = list(configs)
        ctx.progress(f"{len(keys)} maximum-step searches")
        self.rows = dict(zip(keys, run_configs(ctx, [configs[k] for k in keys], name=name)))
        first = next(iter(configs.values()))
        self.cap = float(first["amp_max"])
        self.resolution = float(first["resolution"])

    def value(self, key: str) -> float:
        """Largest stable step [rad] of a configuration (NaN if none or infeasible)."""
        v = self.rows[key].get("max_stable", math.nan)
        return float("nan") if v is None else float(v)

    def how(self, key: str, extra: str = "") -> str:
        """:func:`describe` of a configuration, design diagnostics and ``extra``."""
        r = self.rows[key]
        note = "" if r["status"] == "converged" else f" [design {r['status']}: {r['message']}]"
        g = (f"; gamma = {r['gamma']:.4g} (gamma_opt = {r['gamma_opt']:.4g})"
             if "gamma" in r else "")
        return (describe(self.configs[key]) + g + note + self.validity(key)
                + (". " + extra if extra else ""))

    def validity(self, key: str) -> str:
        """Model-validity facts of a search: peak tip deflection / L0 of its stable steps
        and of the 2 pi step, and what ended its stable interval."""
        r = self.rows[key]
        if "peak_deflection_2pi_rel" not in r:
            return ""
        pk = r.get("peak_deflection_stable_rel", math.nan)
        lim = r.get("limited_by", "")
        return (f"; validity: peak |w(L0)|/L0 {pk:.3g} over the stable scanned steps, "
                f"{r['peak_deflection_2pi_rel']:.3g} in the 2 pi step ({r['status_2pi']})"
                + (f"; stable interval ended by {lim.replace('_', ' ')}" if lim else ""))


def fmt_step(v: float) -> str:
    """A largest stable step for a ``measured`` string."""
    return "none stable" if math.isnan(v) else f"{v:.3f}"


def same_law(hi: Any, lo: Any) -> tuple[bool, float, float]:
    """Is the degree-``hi.order`` control law of regulator ``hi`` the degree-``lo.order``
    law of ``lo``?  Returns (equal, max |coefficient| of ``hi``'s terms of degree
    > ``lo.order``, max |difference| of the common terms), both relative to the largest
    coefficient; "equal" means both <= 1e-12 (they vanish exactly when the design vector
    field is odd: the even-degree equations of the HJI series have zero right-hand side)."""
    def terms(reg: Any) -> dict[tuple[int, ...], float]:
        E = np.asarray(reg.control.exponents)
        c = np.asarray(reg.control.coefficients)[:, 0]
        return {tuple(int(v) for v in e): float(x) for e, x in zip(E, c)}

    th, tl = terms(hi), terms(lo)
    scale = max(max((abs(v) for v in th.values()), default=0.0), 1e-300)
    deg_lo = int(lo.order)
    extra = max((abs(v) for e, v in th.items() if sum(e) > deg_lo), default=0.0) / scale
    keys = set(tl) | {e for e in th if sum(e) <= deg_lo}
    diff = max((abs(th.get(e, 0.0) - tl.get(e, 0.0)) for e in keys), default=0.0) / scale
    return (extra <= 1e-12 and diff <= 1e-12), extra, diff
