"""Benchmark: output-feedback vs state-feedback closed loops in the compiled simulator.

Default 6-mode nonlinear arm (friction on), step of 1 rad, 10 s, DP5(4) rtol 1e-8 / atol 1e-10
(the loop of bench/sim.py).  Pairs, run interleaved in one process (medians of the repeats):

* linear: LQR state feedback u = -K x (full state) vs the observer-based linear controller
  (14 states: Luenberger observer from hub angle, hub velocity and tip position, u = -K xi)
  as a LinearController;
* cubic: the order-3 polynomial state feedback of bench/sim.py (u = -K s - 0.01 (K s)^3,
  694 monomials) vs the observer-based controller with the same cubic law on the estimate,
  xi' = (A - L C) xi + L y + B H(xi), u = H(xi), as a PolynomialDynamicController (state
  map and output map dense polynomials in [y, xi]) -- the form of the nonlinear
  observer-based controller of flexhinf.hji.output_feedback (sim.regulator.observer_controller);
* quintic: the same with u = -K s - 0.01 (K s)^3 - 1e-4 (K s)^5 (9262 monomials).

The compiled loop evaluates the state and output maps as one map on one monomial tree and
splits off the B H(xi) term (sim.closed_loop._dynamic_map_blocks): see docs/sim.md.

* ch7_nl3: the loops of the Ch. 7 measurement-feedback claims (experiments.feedback): the
  order-3 state-feedback regulator of Ch. 7 (experiments.steps, design on 3 modes, 6-mode
  arm) vs the order-3 observer-based controller with integral action of
  ``fb.ch7.output_nl3.*`` (same arm, same step, same tolerances as the other pairs).

With noise (``--noise``, also in the default run): the linear output-feedback loop with the
sensors' noise (1e-3 rad, 1e-2 rad/s, 1e-3 rad; samples every 5 ms (sim.noise default), seed 0).

Per loop also the fastest mode of the closed-loop Jacobian (central differences of
``ClosedLoop.rhs`` at the end state) and the step count the Dormand-Prince 5(4) stability
bound alone would force, TF |lambda_max| / 3.3066 (real-axis bound of its stability
polynomial; a lower bound for complex modes, whose bound is a little larger): where the
measured step count is far above it, the steps are accuracy-limited (the transient), where it
is close, stability-limited (a stiff loop: only an implicit / exponential integrator helps).

Every loop is run with both integrators of the compiled simulator, interleaved: the
explicit DP5(4) (``method="dp5"``, the default) and the implicit Radau IIA of order 5
(``method="radau"``, sim/_radau.py), with the steps, RHS evaluations, Jacobians and LU
factorisations of each; the output/state ratios are given per integrator and with the best
integrator for each loop.

Run:  .venv/bin/python bench/sim_output_feedback.py [--quick]
Writes bench/results/sim_output_feedback.json / .md.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from pathlib import Path

import control
import numpy as np

from flexhinf.models import default_arm
from flexhinf.models.sensors import sensor_set
from flexhinf.sim import controllers as C
from flexhinf.sim import signals as S
from flexhinf.sim import standins as SI
from flexhinf.sim.closed_loop import ClosedLoop, simulate
from flexhinf.sim.noise import sensor_noise
from flexhinf.sim.polynomial import monomials

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import environment, write_results  # noqa: E402

RTOL, ATOL, TF, BETA, BETA5 = 1e-8, 1e-10, 10.0, 0.01, 1e-4
SENSORS = [{"name": "hub_angle", "noise": 1e-3}, {"name": "hub_velocity", "noise": 1e-2},
           {"name": "tip_position", "noise": 1e-3}]


def power_of_linear(k: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    """(exponents, coefficients) of (k . s)^d = sum_{|a|=d} d!/a! k^a s^a (multinomial)."""
    E = monomials(k.size, d, min_degree=d)
    fd = math.factorial(d)
    coef = np.array([fd / math.prod(math.factorial(int(e)) for e in row) * np.prod(k ** row)
                     for row in E])
    return E, coef


def observer_form(A, B, Cm, L, Hx, Hc, meas):
    """xi' = (A - L C) xi + L y + B H(xi), u = H(xi) as one PolynomialDynamicController
    (state map and output map dense polynomials in [y, xi])."""
    n, ny = A.shape[0], Cm.shape[0]
    Ey = np.c_[np.eye(ny, dtype=np.int64), np.zeros((ny, n), dtype=np.int64)]
    Ex = np.c_[np.zeros((Hx.shape[0], ny), dtype=np.int64), Hx]
    Fc_y = L.T                                    # (ny, n): xi' += L y
    Fc_x = Hc @ B.T                               # (K, n): xi' += B H(xi)
    Fc_x[:n] += (A - L @ Cm).T                    # linear monomials: + (A - L C) xi
    return C.PolynomialDynamicController(np.concatenate([Ey, Ex]),
                                         np.concatenate([Fc_y, Fc_x]), Ex, Hc, n,
                                         measurement=meas)


def loops() -> dict[str, ClosedLoop]:
    arm = default_arm(6)
    A, B = arm.linearization()
    ss = sensor_set(SENSORS)
    Cm, _ = ss.linear(arm)
    K = SI.lqr_gain(arm)
    Lt, _, _ = control.lqr(A.T, Cm.T, np.eye(arm.n), 1e-2 * np.eye(3))
    L = np.asarray(Lt).T
    n, ny = arm.n, 3
    e_ref = np.array([1.0, 0.0, 1.0])            # r enters the angle sensors
    meas = C.physical(arm.n, select=Cm, e_ref=e_ref)
    ref = S.step(1.0)
    lin_sf = C.LinearController.state_feedback(K, measurement=C.physical(arm.n))
    lin_of = C.LinearController(A - B @ K - L @ Cm, L, -K, np.zeros((1, ny)), measurement=meas)
    cub_sf = SI.cubic_feedback(arm, beta=BETA)
    # observer with the cubic / quintic law: variables [y (3), xi (n)]
    E3, c3 = SI.cube_of_linear(K[0])
    E5, c5 = power_of_linear(K[0], 5)
    H3x = np.concatenate([np.eye(n, dtype=np.int64), E3])           # monomials in xi
    H3c = np.concatenate([-K[0], -BETA * c3])[:, None]
    H5x = np.concatenate([H3x, E5])
    H5c = np.concatenate([H3c[:, 0], -BETA5 * c5])[:, None]
    cub_of = observer_form(A, B, Cm, L, H3x, H3c, meas)
    qui_sf = C.PolynomialFeedback(H5x, H5c, C.physical(arm.n))
    qui_of = observer_form(A, B, Cm, L, H5x, H5c, meas)
    noise = sensor_noise(SENSORS, t_final=TF, seed=0)
    from flexhinf.experiments import feedback as FB
    from flexhinf.experiments import steps as ST
    from flexhinf.hji.arm_output_feedback import arm_observer_controller

    ch7 = {k: v for k, v in FB.SETTINGS["ch7"].items() if k != "design_modes"}
    ch7_sf = ST.closed_loop(ST.config(order=3, **ch7), 1.0)
    cfg7 = ST.config(order=1, **ch7)
    rho = float(cfg7["weight"])  # the design of experiments.feedback for fb.ch7.output_nl3
    d7 = arm_observer_controller(order=3, weight=rho, integral_weight=rho,
                                 gamma_factor=FB.GAMMA_FACTOR,
                                 modes=int(FB.SETTINGS["ch7"]["design_modes"]))
    ch7_of = FB.nonlinear_output_loop(cfg7, d7, 1.0)
    return {"ch7_nl3_state": ch7_sf, "ch7_nl3_output": ch7_of,
            "linear_state": ClosedLoop.build(arm, lin_sf, reference=ref),
            "linear_output": ClosedLoop.build(arm, lin_of, reference=ref),
            "linear_output_noise": ClosedLoop.build(arm, lin_of, reference=ref, noise=noise),
            "cubic_state": ClosedLoop.build(arm, cub_sf, reference=ref),
            "cubic_output": ClosedLoop.build(arm, cub_of, reference=ref),
            "quintic_state": ClosedLoop.build(arm, qui_sf, reference=ref),
            "quintic_output": ClosedLoop.build(arm, qui_of, reference=ref)}


DP5_REAL_BOUND = 3.3066  # |R(z)| = 1 on the negative real axis, R the DP5 stability polynomial


def fastest_mode(lp: ClosedLoop, z: np.ndarray, t: float) -> complex:
    """Eigenvalue of largest modulus of the closed-loop Jacobian at (t, z)."""
    z = np.asarray(z, dtype=float)
    J = np.empty((z.size, z.size))
    for i in range(z.size):
        h = 1e-6 * max(1.0, abs(z[i]))
        e = np.zeros(z.size)
        e[i] = h
        J[:, i] = (lp.rhs(t, z + e) - lp.rhs(t, z - e)) / (2 * h)
    lam = np.linalg.eigvals(J)
    return complex(lam[np.argmax(np.abs(lam))])


def rhs_cost(lp: ClosedLoop, z: np.ndarray, n_calls: int = 200_000) -> dict[str, float]:
    """Microseconds per compiled RHS evaluation (``_loop.loop_eval`` in a compiled loop at
    the state z, median of 5), with and without the dynamic map [q; p] (its node count
    zeroed in a copy of the header: what the rest of the loop costs)."""
    import time

    from numba import njit

    from flexhinf.sim import _loop
    from flexhinf.sim import _protocol as P_

    @njit(cache=False)
    def many(fl, il, consts, z, n):  # pragma: no cover - compiled
        wk = np.zeros(_loop.work_size(il))
        cw = _loop.make_consts(consts)
        dz = np.empty(z.shape[0])
        acc = 0.0
        for k in range(n):
            _loop.loop_eval(1e-3 * k / n, z, fl, il, cw, 1.0, dz, wk)
            acc += dz[0]
        return acc

    fl, il, consts = lp.packed()
    zz = np.ascontiguousarray(z, dtype=float)
    out = {}
    variants = {"rhs_us": il}
    if il[P_.H_N_DPOLY] > 0:
        il0 = il.copy()
        il0[P_.H_N_DPOLY] = 0
        variants["rhs_us_without_dynamic_map"] = il0
    for name, ii in variants.items():
        many(fl, ii, consts, zz, 10)
        ts = []
        for _ in range(5):
            t = time.perf_counter()
            many(fl, ii, consts, zz, n_calls)
            ts.append(time.perf_counter() - t)
        out[name] = 1e6 * statistics.median(ts) / n_calls
    return out


METHODS = ("dp5", "radau")
PAIRS = {"linear": ("linear_output", "linear_state"),
         "linear_noise": ("linear_output_noise", "linear_state"),
         "cubic": ("cubic_output", "cubic_state"),
         "quintic": ("quintic_output", "quintic_state"),
         "ch7_nl3": ("ch7_nl3_output", "ch7_nl3_state")}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="3 repeats instead of 7")
    args = ap.parse_args()
    reps = 3 if args.quick else 7
    L = loops()
    for lp in L.values():
        for m in METHODS:
            simulate(lp, t_final=0.1, method=m)  # compile / load cache
    times: dict[tuple[str, str], list[float]] = {(k, m): [] for k in L for m in METHODS}
    last = {}
    for _ in range(reps):  # interleaved: load changes hit every loop and both integrators
        for k, lp in L.items():
            for m in METHODS:
                r = simulate(lp, t_final=TF, rtol=RTOL, atol=ATOL, dt_out=0.01,
                             deflection_bound=None, method=m)
                times[k, m].append(r.wall_time)
                last[k, m] = r
    med = {km: statistics.median(v) for km, v in times.items()}
    longer = {}
    for k in ("linear_state", "linear_output", "cubic_state", "cubic_output"):
        r2 = simulate(L[k], t_final=2 * TF, rtol=RTOL, atol=ATOL, dt_out=0.01,
                      deflection_bound=None)
        longer[k] = {"status": r2.status, "final_tip_error": float(abs(r2.tip_rad[-1] - 1.0)),
                     "steps_second_half": r2.n_steps - last[k, "dp5"].n_steps}
    best = {k: min(METHODS, key=lambda m, k=k: med[k, m]) for k in L}
    ratios: dict[str, float] = {}
    for a, b in PAIRS.values():
        ratios[f"{a} / {b} (dp5)"] = med[a, "dp5"] / med[b, "dp5"]
        ratios[f"{a} / {b} (radau)"] = med[a, "radau"] / med[b, "radau"]
        ratios[f"{a} / {b} (best per loop: {best[a]} / {best[b]})"] = (
            med[a, best[a]] / med[b, best[b]])
    for a, b in PAIRS.values():
        if a == "linear_output_noise":
            continue
        for m in METHODS:
            ratios[f"{a} per RHS / {b} per RHS ({m})"] = (
                (med[a, m] / last[a, m].n_rhs) / (med[b, m] / last[b, m].n_rhs))
    rows: dict[str, dict] = {}
    for k in L:
        row: dict = {"n_states": int(last[k, "dp5"].z_end.size), "best": best[k]}
        for m in METHODS:
            r = last[k, m]
            row[m] = {"seconds": times[k, m], "median": med[k, m], "steps": r.n_steps,
                      "rejected": r.n_rejected, "rhs": r.n_rhs, "jacobians": r.n_jacobians,
                      "lu": r.n_lu, "us_per_rhs": 1e6 * med[k, m] / r.n_rhs,
                      "status": r.status, "final_tip_error": float(abs(r.tip_rad[-1] - 1.0))}
        row["max_tip_difference_dp5_radau"] = float(np.max(np.abs(
            last[k, "dp5"].tip_rad - last[k, "radau"].tip_rad)))
        lam = fastest_mode(L[k], last[k, "dp5"].z_end, TF)
        row["fastest_mode"] = [lam.real, lam.imag]
        row["dp5_stability_steps"] = TF * abs(lam) / DP5_REAL_BOUND
        if k.startswith("ch7"):
            row["rhs_cost"] = rhs_cost(L[k], last[k, "dp5"].z_end)
        rows[k] = row
    out = {"benchmark": "output- vs state-feedback closed loops, 6-mode arm, 1 rad step, 10 s",
           "machine": environment(), "tolerances": {"rtol": RTOL, "atol": ATOL},
           "repeats": reps, "methods": list(METHODS), "rows": rows,
           "ratios_of_medians": ratios, "longer_runs": longer}
    md = ["# bench/sim_output_feedback.py: output feedback vs state feedback in the compiled "
          "loop", "",
          f"Command: `{out['machine']['command']}`  ",
          f"Machine: {out['machine']['cpu']}, {out['machine']['cpus']} cpus, load "
          f"{out['machine']['load_average_at_start']}  ",
          f"Versions: {out['machine']['packages']}", "",
          f"6-mode arm (friction), 1 rad step, {TF:g} s, rtol {RTOL:g} atol {ATOL:g} for "
          f"both integrators (explicit DP5(4), `method=\"dp5\"`, the default; implicit "
          f"Radau IIA (5), `method=\"radau\"`); median of {reps} interleaved runs (every "
          "loop with both integrators in each round).  Sensors: hub angle, hub velocity, "
          "tip position.", "",
          "| loop | states | fastest mode [1/s] | DP5 stability steps | dp5: s per run | "
          "steps | RHS | us/RHS | radau: s per run | steps | RHS | Jacobians | LUs | "
          "us/RHS | best | status | max abs tip diff dp5-radau [rad] |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for k, r in rows.items():
        fm = r["fastest_mode"]
        d, q = r["dp5"], r["radau"]
        st = d["status"] if d["status"] == q["status"] else f"{d['status']} / {q['status']}"
        md.append(f"| {k} | {r['n_states']} | {fm[0]:.4g} {fm[1]:+.4g}j | "
                  f"{r['dp5_stability_steps']:.0f} | {d['median']:.4f} | {d['steps']} | "
                  f"{d['rhs']} | {d['us_per_rhs']:.2f} | {q['median']:.4f} | {q['steps']} | "
                  f"{q['rhs']} | {q['jacobians']} | {q['lu']} | {q['us_per_rhs']:.2f} | "
                  f"{r['best']} | {st} | {r['max_tip_difference_dp5_radau']:.1e} |")
    md += ["", "| ratio of medians | value |", "|---|---|"]
    md += [f"| {k} | {v:.2f} |" for k, v in ratios.items()]
    md += ["", f"Longer runs (DP5, {2 * TF:g} s, once): status and accepted steps after t = "
           f"{TF:g} s (steps of the 2 TF run minus those of the TF run):", "",
           "| loop | status at 2 TF | tip error at 2 TF [rad] | steps in (TF, 2 TF] |",
           "|---|---|---|---|"]
    for k, r in longer.items():
        md.append(f"| {k} | {r['status']} | {r['final_tip_error']:.2e} | "
                  f"{r['steps_second_half']} |")
    c7o, c7s = rows["ch7_nl3_output"], rows["ch7_nl3_state"]
    md += ["", "Cost of one compiled RHS evaluation alone (`_loop.loop_eval` in a compiled "
           "loop, 200,000 calls, median of 5), and without the dynamic map [q; p] (its node "
           "count zeroed):", "", "| loop | us per RHS | us per RHS without the dynamic map |",
           "|---|---|---|"]
    for k in ("ch7_nl3_state", "ch7_nl3_output"):
        rc = rows[k]["rhs_cost"]
        wo = rc.get("rhs_us_without_dynamic_map")
        md.append(f"| {k} | {rc['rhs_us']:.2f} | {'-' if wo is None else f'{wo:.2f}'} |")
    md += ["", "Reading: " + READING.format(
        fm=c7o["fastest_mode"][0], d_steps=c7o["dp5"]["steps"],
        stab=c7o["dp5_stability_steps"], s_steps=c7s["dp5"]["steps"],
        r_steps=c7o["radau"]["steps"], r_rhs=c7o["radau"]["rhs"], d_rhs=c7o["dp5"]["rhs"],
        r_jac=c7o["radau"]["jacobians"], r_lu=c7o["radau"]["lu"],
        t_d=c7o["dp5"]["median"], t_r=c7o["radau"]["median"], t_s=c7s["dp5"]["median"],
        ratio_d=ratios["ch7_nl3_output / ch7_nl3_state (dp5)"],
        ratio_b=med["ch7_nl3_output", best["ch7_nl3_output"]] / med[
            "ch7_nl3_state", best["ch7_nl3_state"]],
        per_rhs=ratios["ch7_nl3_output per RHS / ch7_nl3_state per RHS (dp5)"],
        us_r=c7o["radau"]["us_per_rhs"], us_d=c7o["dp5"]["us_per_rhs"],
        rhs_ratio=c7o["radau"]["rhs"] / c7s["dp5"]["rhs"],
        cost_ratio=(c7o["radau"]["median"] / c7o["radau"]["rhs"])
        / (c7s["dp5"]["median"] / c7s["dp5"]["rhs"]),
        us_o=c7o["rhs_cost"]["rhs_us"], us_s=c7s["rhs_cost"]["rhs_us"],
        us_o0=c7o["rhs_cost"]["rhs_us_without_dynamic_map"])]
    write_results("sim_output_feedback", out, "\n".join(md) + "\n")
    print("\n".join(md))
    return 0


READING = (
    "the compiled loop evaluates an observer-based controller's state map and torque law as "
    "one map on one monomial tree and splits off the B H(xi) term (H evaluated once), so the "
    "cost per RHS of the polynomial output-feedback loop is that of the state-feedback loop "
    "plus the linear observer and the doubled state (the 'per RHS' ratios); for the linear, "
    "cubic and quintic pairs the rest of the total ratio is the step count, spent in the "
    "transient (the longer runs: in the second half the output loops take about as many "
    "steps as the state loops), resolved at rtol 1e-8: accuracy steps, not stability steps "
    "(their fastest modes are the arm's deflection modes, |lambda| ~ 292 /s, in both loops), "
    "so DP5 stays the better integrator there.  The noisy loop's cost comes from resolving "
    "the noise at rtol 1e-8 (steps do not cross its 5 ms sample times).\n\n"
    "The ch7_nl3 pair (the loops of the fb.ch7.output_nl3 claims) is of another kind: its "
    "observer (the series controller with integral action) has one fast real mode "
    "({fm:.4g} /s) and DP5 is stability-limited on it: {d_steps} steps where the stability "
    "bound alone forces {stab:.0f}, against {s_steps} for the state-feedback loop (time "
    "ratio {ratio_d:.1f} = {per_rhs:.2f} per RHS times the RHS ratio).  Radau IIA, stable on "
    "that mode, needs {r_steps} steps, {r_rhs} RHS evaluations (against {d_rhs}; "
    "{r_jac} Jacobians, {r_lu} LU pairs) and {t_r:.3f} s against {t_d:.3f} s for DP5: the "
    "output/state ratio with the best integrator for each loop is {ratio_b:.1f} (the target "
    "is 2).  Where the rest goes: the Radau run costs {us_r:.1f} us per RHS evaluation "
    "(RHS, Newton solves and factorisations together) against {us_d:.1f} us for DP5 on the "
    "same loop, so the best ratio {ratio_b:.1f} is {rhs_ratio:.2f} (RHS evaluations, "
    "Radau on the output loop / DP5 on the state loop) times {cost_ratio:.2f} (time per "
    "evaluation).  The RHS count: Radau at rtol 1e-8 is accuracy-limited by the arm's "
    "lightly damped 292 /s modes and takes more steps there than DP5 ({r_steps} against "
    "the state loop's {s_steps}), about 7 evaluations per step (2 Newton iterations of 3 "
    "stages, the new f, the output samples, the Jacobians).  The time per evaluation: one "
    "RHS of this observer loop costs {us_o:.2f} us against {us_s:.2f} us for the state "
    "loop, and {us_o0:.2f} us without its dynamic map: the map (10 dense outputs on 431 "
    "monomials of [y, xi], 4310 multiply-adds per evaluation, the dense state map of the "
    "series observer) is most of it.  Evaluating those outputs four at a time in registers "
    "(the same sums in the same order) measured no faster and was not kept; a reordered "
    "(SIMD) sum would change DP5's results at rounding level, and with them the pinned "
    "claim values.  Reaching 2x needs a cheaper observer map (fewer monomials: a design "
    "property) on top of the implicit integrator.")


if __name__ == "__main__":
    sys.exit(main())
