"""Benchmark: compiled closed-loop simulation vs scipy.integrate.solve_ivp, batch, sweep.

Closed loop: default 6-mode nonlinear arm (friction on), order-3 polynomial state feedback
u = -K s - 0.01 (K s)^3 (dense cubic over all 14 states: 14 linear + 680 cubic monomials,
K = LQR gain), step of 1 rad, 10 s.  Both integrators are Dormand-Prince 5(4) with
rtol = 1e-8, atol = 1e-10; the baseline is solve_ivp(method="RK45") with a plain-Python
right-hand side (NumPy polynomial evaluation + the model's rhs).

Truth model (``--truth``, issue 10): the Ch. 5 order-3 HJI regulator (designed on the
thesis model, 1 mode, design coordinates (5.3)) and the Ch. 7 order-3 regulator (6-mode
modal design) simulated on the 10-mode thesis arm and on the 10-mode stiffened arm (same
step, horizon, tolerances; runs interleaved in one process), medians and ratio.

Run:  .venv/bin/python bench/sim.py  [--quick] [--truth]
Writes bench/results/sim.json and bench/results/sim.md (``--truth``: only the truth-model
comparison, bench/results/sim_truth.json / .md).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from flexhinf.experiments.sweep_tasks import arm_step
from flexhinf.models import default_arm
from flexhinf.sim import signals as S
from flexhinf.sim import standins as SI
from flexhinf.sim.closed_loop import ClosedLoop, simulate, simulate_batch
from flexhinf.sim.sweep import run_sweep

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import environment, write_results  # noqa: E402

RTOL, ATOL, TF = 1e-8, 1e-10, 10.0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repetitions, 200-run sweep")
    ap.add_argument("--truth", action="store_true",
                    help="only the designed-on-thesis / simulated-on-stiffened comparison")
    args = ap.parse_args()
    if args.truth:
        return truth(quick=args.quick)
    arm = default_arm(6)
    ctrl = SI.cubic_feedback(arm, beta=0.01)
    loop = ClosedLoop.build(arm, ctrl, reference=S.step(1.0))
    E = np.asarray(ctrl.exponents)
    c = np.asarray(ctrl.coefficients)[:, 0]
    xref = np.zeros(arm.n)
    xref[0] = 1.0

    def py_rhs(t: float, x: np.ndarray) -> np.ndarray:
        s = x - xref
        u = float(c @ np.prod(s[None, :] ** E, axis=1))
        return arm.rhs(x, u)

    simulate(loop, t_final=0.1)  # compile / load cache
    reps_ours, reps_base = (3, 1) if args.quick else (7, 3)
    ours_t, base_t = [], []
    for _ in range(reps_ours):
        r = simulate(loop, t_final=TF, rtol=RTOL, atol=ATOL, dt_out=TF)
        ours_t.append(r.wall_time)
    for _ in range(reps_base):
        t0 = time.perf_counter()
        b = solve_ivp(py_rhs, (0.0, TF), np.zeros(arm.n), method="RK45", rtol=RTOL, atol=ATOL)
        base_t.append(time.perf_counter() - t0)
    diff = float(np.max(np.abs(r.x[-1] - b.y[:, -1])))
    # batch: many step amplitudes at once on 2 numba threads
    scales = np.linspace(0.2, 2.0, 100 if args.quick else 200)
    simulate_batch(loop, t_final=0.1, reference_scales=scales[:2], threads=2)
    batch_t = []
    for _ in range(2 if args.quick else 3):
        bb = simulate_batch(loop, t_final=TF, reference_scales=scales, threads=2, dt_out=0.1)
        batch_t.append(bb.wall_time)
    # sweep: N runs of the order-3 loop (6 modes, 10 s, rtol 1e-6) on 2 local workers
    n_sweep = 200 if args.quick else 1000
    specs = [dict(arm_step.PARAMS, amplitude=float(a), order=3)
             for a in np.linspace(0.1, 3.0, n_sweep)]
    with tempfile.TemporaryDirectory() as d:
        sw = run_sweep(specs, arm_step, db=Path(d) / "bench.sqlite", workers=2,
                       executor="process", progress=False)
        sw_dask = None
        if not args.quick:
            sw_dask = run_sweep(specs, arm_step, db=Path(d) / "bench_dask.sqlite", workers=2,
                                executor="dask", progress=False)
    med_o, med_b = statistics.median(ours_t), statistics.median(base_t)
    out = {
        "benchmark": "closed-loop simulation, 6-mode arm, order-3 polynomial feedback, 10 s",
        "command": " ".join([os.path.basename(sys.executable)] + sys.argv),
        "machine": environment(),
        "tolerances": {"rtol": RTOL, "atol": ATOL},
        "ours_seconds": ours_t, "ours_median": med_o, "ours_steps": r.n_steps,
        "ours_rhs": r.n_rhs,
        "solve_ivp_seconds": base_t, "solve_ivp_median": med_b, "solve_ivp_nfev": int(b.nfev),
        "speedup_median": med_b / med_o,
        "final_state_max_abs_diff": diff,
        "batch_runs": int(scales.size), "batch_seconds": batch_t,
        "batch_runs_per_s_median": scales.size / statistics.median(batch_t),
        "sweep_runs": n_sweep, "sweep_workers": 2, "sweep_seconds_process": sw.wall_time,
        "sweep_statuses": sw.by_status(),
        "sweep_seconds_dask": sw_dask.wall_time if sw_dask else None,
    }
    res = Path(__file__).parent / "results"
    res.mkdir(exist_ok=True)
    (res / "sim.json").write_text(json.dumps(out, indent=2))
    md = [
        "# bench/sim.py: compiled closed loop vs solve_ivp", "",
        f"Command: `{out['command']}`  ",
        f"Machine: {out['machine']['cpu']}, {out['machine']['cpus']} cpus, load "
        f"{out['machine']['load_average_at_start']}  ",
        f"Versions: {out['machine']['packages']}", "",
        "Loop: 6-mode arm (friction), order-3 dense polynomial feedback (694 monomials), "
        f"1 rad step, {TF:g} s, DP5(4) rtol {RTOL:g} atol {ATOL:g}.", "",
        "| measure | ours | solve_ivp (RK45, Python RHS) | ratio |", "|---|---|---|---|",
        f"| seconds per run (median of {reps_ours} / {reps_base}) | {med_o:.4f} | {med_b:.3f} | "
        f"{med_b / med_o:.0f}x |",
        f"| steps / RHS evaluations | {r.n_steps} / {r.n_rhs} | nfev {b.nfev} | |",
        f"| max abs difference of final states | {diff:.2e} | | |", "",
        f"Batch: {scales.size} runs in {statistics.median(batch_t):.2f} s on 2 numba threads "
        f"= {out['batch_runs_per_s_median']:.0f} runs/s (median of {len(batch_t)}).", "",
        f"Sweep: {n_sweep} runs (order 3, 6 modes, 10 s, rtol 1e-6) on 2 local worker "
        f"processes: {sw.wall_time:.1f} s (process pool, incl. worker start-up)"
        + (f"; Dask LocalCluster: {sw_dask.wall_time:.1f} s" if sw_dask else "") + ".",
    ]
    (res / "sim.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


def truth(*, quick: bool) -> int:
    """Thesis-model designs simulated on the thesis vs the stiffened 10-mode arm."""
    import math

    from flexhinf.experiments import steps

    reps = 3 if quick else 7
    amp, tf = 0.2, 20.0
    rows = []
    for ch, extra in (("ch5", dict(gamma=10.0)),
                      ("ch7", dict(gamma=0.0, i=4, perturbation=0.0))):
        loops = {}
        for kind in ("thesis", "stiffened"):
            cfg = steps.config(chapter=ch, order=3, sim_modes=10, plant_kind=kind, **extra)
            loops[kind] = steps.closed_loop(cfg, amp)
            simulate(loops[kind], t_final=0.1)  # compile / load cache
        times: dict[str, list[float]] = {"thesis": [], "stiffened": []}
        last = {}
        for _ in range(reps):  # interleaved, so that load changes hit both
            for kind, loop in loops.items():
                r = simulate(loop, t_final=tf, dt_out=0.01, deflection_bound=None)
                times[kind].append(r.wall_time)
                last[kind] = r
        med = {k: statistics.median(v) for k, v in times.items()}
        rows.append({
            "chapter": ch, "step_rad": amp, "t_final": tf,
            "seconds": times, "median": med, "ratio_stiffened_over_thesis":
                med["stiffened"] / med["thesis"],
            "steps": {k: r.n_steps for k, r in last.items()},
            "rhs": {k: r.n_rhs for k, r in last.items()},
            "status": {k: r.status for k, r in last.items()},
            "peak_deflection_rel": {k: r.peak_deflection for k, r in last.items()},
            "min_mass_denominator": {k: r.min_mass_denominator for k, r in last.items()},
            "per_rhs_us": {k: 1e6 * med[k] / last[k].n_rhs for k in med},
        })
        assert all(math.isfinite(v) for v in med.values())
    out = {"benchmark": "thesis-model HJI designs on the thesis vs stiffened 10-mode arm",
           "command": " ".join([os.path.basename(sys.executable)] + sys.argv),
           "machine": environment(), "rows": rows}
    md = ["# bench/sim.py --truth: designed on the thesis model, simulated on the stiffened "
          "truth model", "",
          f"Command: `{out['command']}`  ",
          f"Machine: {out['machine']['cpu']}, {out['machine']['cpus']} cpus, load "
          f"{out['machine']['load_average_at_start']}  ",
          f"Versions: {out['machine']['packages']}", "",
          f"Order-3 HJI regulators of ch5 / ch7 (designed on the thesis model), {amp:g} rad "
          f"step, {tf:g} s, rtol 1e-6, atol 1e-9, on the 10-mode thesis arm vs the 10-mode "
          f"stiffened arm (friction on), median of {reps} interleaved runs.", "",
          "| design | plant | s per run | accepted steps | RHS evals | us per RHS | status | "
          "peak w(L0)/L0 |", "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        for k in ("thesis", "stiffened"):
            md.append(f"| {row['chapter']} order 3 | {k} (10 modes) | {row['median'][k]:.3f} | "
                      f"{row['steps'][k]} | {row['rhs'][k]} | {row['per_rhs_us'][k]:.2f} | "
                      f"{row['status'][k]} | {row['peak_deflection_rel'][k]:.4f} |")
        md.append(f"| | **ratio stiffened / thesis** | "
                  f"**{row['ratio_stiffened_over_thesis']:.2f}** | | | | | |")
    write_results("sim_truth", out, "\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
