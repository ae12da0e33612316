"""Benchmark: the general (non-affine) filter equation against the affine one, Ch. 5 arm.

Ch. 5 setting (1-mode arm, design coordinates (5.3), sensors hub angle + hub velocity + tip
position, noise 1e-3; gamma = 3.714, twice the output-feedback optimum of the linearisation),
orders 3 and 5, side by side in one run:

* ``additive / affine``: disturbance (5.9) only; the plant is affine in (u, w) and the
  default (``filter_form="auto"``) solves the affine filter equation;
* ``additive / general``: the same plant forced through ``filter_form="general"`` (what the
  general form costs on a problem the affine form can do; same coefficients to rounding);
* ``parametric + additive / general``: disturbances (5.6) + (5.9), not affine in w: only the
  general form applies.

Each row also times :func:`flexhinf.hji.solve_hji` alone on the same problem (the
state-feedback part).  Each timed call builds its problem afresh (no cached Taylor data).

Run: python bench/nl_output_feedback_nonaffine.py [--repeat N]
     -> bench/results/nl_output_feedback_nonaffine.{json,md}
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import environment, times, write_results  # noqa: E402

GAMMA = 3.714


def _problem(disturbance: str):
    import numpy as np

    from flexhinf.hji.arm_output_feedback import ch5_observer_problem
    from flexhinf.hji.measurement import Measurement
    from flexhinf.hji.noise_inputs import with_noise_inputs
    from flexhinf.hji.regulators import ch5_problem

    _, madd, info = ch5_observer_problem()
    base = ch5_problem(disturbance=disturbance, integrator=False, friction=False)
    ny = madd.ny
    prob = with_noise_inputs(base, ny, names=[f"n_{s}" for s in madd.names])
    k21 = np.hstack([np.zeros((ny, base.r)), np.diag(info["noise"])])
    return prob, Measurement(ny=ny, h2_fn=madd.h2_fn, k21=k21, names=madd.names)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from flexhinf.hji.output_feedback import design_observer_controller
    from flexhinf.hji.solver import solve_hji

    cases = [("additive / affine", "additive", "auto"),
             ("additive / general", "additive", "general"),
             ("parametric + additive / general", "both", "general")]
    prob, meas = _problem("both")
    design_observer_controller(prob, meas, gamma=GAMMA, order=1)  # warm-up (numba caches)
    rows = []
    for order in (3, 5):
        for label, dist, form in cases:
            def oc(dist=dist, form=form, order=order):
                p, m = _problem(dist)
                return design_observer_controller(p, m, gamma=GAMMA, order=order,
                                                  filter_form=form)

            def sf(dist=dist, order=order):
                p, _ = _problem(dist)
                return solve_hji(p, gamma=GAMMA, order=order)

            res = oc()
            t_oc, t_sf = times(oc, args.repeat), times(sf, args.repeat)
            rows.append(dict(order=order, case=label, form=res.filter.form, status=res.status,
                             state_feedback_s=statistics.median(t_sf),
                             observer_s=statistics.median(t_oc),
                             filter_part_s=statistics.median(t_oc) - statistics.median(t_sf),
                             times=dict(observer=t_oc, state_feedback=t_sf),
                             filter_residual_max=float(max(res.filter.residual_relative))))
    env = environment()
    md = ["# General (Isidori-Kang) vs affine filter equation: Ch. 5 arm design time", "",
          f"{env['date']}, {env['cpu']}, {env['cpus']} cpus, load "
          f"{env['load_average_at_start']}, `{env['command']}`; single-threaded BLAS; medians "
          f"of {args.repeat} (shared, noisy machine); gamma = {GAMMA}.", "",
          "| order | plant / filter form | state feedback [s] | observer controller [s] | "
          "filter part [s] | ratio to additive / affine | max filter residual | status |",
          "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        base = next(b for b in rows if b["order"] == r["order"]
                    and b["case"] == "additive / affine")
        md.append(f"| {r['order']} | {r['case']} | {r['state_feedback_s']:.3f} | "
                  f"{r['observer_s']:.3f} | {r['filter_part_s']:.3f} | "
                  f"{r['observer_s'] / base['observer_s']:.2f} | "
                  f"{r['filter_residual_max']:.1e} | {r['status']} |")
    md += ["", "'filter part' = observer controller minus state feedback (medians). The "
           "parametric + additive plant has 8 + 3 disturbances and input terms of degree 2 and "
           "3, so its state-feedback part is dearer too.", ""]
    write_results("nl_output_feedback_nonaffine", {"environment": env, "rows": rows},
                  "\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
