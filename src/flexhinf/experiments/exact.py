"""Extension (issue 10 item 6): the Ch. 5 / Ch. 7 large steps on the exact-beam truth model.

The regulators of :mod:`flexhinf.experiments.steps` (designed on the thesis model: 1 mode in
design coordinates for Ch. 5, 6 modes in modal coordinates for Ch. 7) drive the
geometrically exact beam of :mod:`flexhinf.models.exact_beam` through
:func:`flexhinf.sim.exact_loop.simulate_exact`.  Claim ids end in ``.exact``; the verdict
uses the same stability criterion as the thesis-model claims, and every claim reports the
peak tip deflection relative to L0.  A largest-stable-step search is run only in the full
mode, coarsely (one 20 s run costs 15-45 s); otherwise the printed step sizes are checked.
Skipped, with a note, when the optional engine (``flexhinf[truth]``) is not installed.
"""

from __future__ import annotations

import math
from typing import Any

from . import steps
from .base import ChapterResult, Claim, RunContext

TWO_PI = 2 * math.pi
#: (chapter, order, step name, amplitude, thesis statement, thesis says stable)
CASES = (
    ("ch5", 1, "3.6", 3.6, "Sec. 5.6: the linear controller is stable up to 3.6 rad", True),
    ("ch5", 1, "2pi", TWO_PI, "Sec. 5.6: the linear controller is unstable beyond 3.6 rad "
     "(so for 2 pi)", False),
    ("ch5", 3, "2pi", TWO_PI, "Sec. 5.6: the third-order controller performs the 2 pi step",
     True),
    ("ch7", 1, "2pi", TWO_PI, "Sec. 7.7: the linearised controller is unstable for a "
     "complete rotation", False),
    ("ch7", 3, "2pi", TWO_PI, "Sec. 7.7: the third-order controller performs a complete "
     "rotation", True),
    ("ch7", 3, "3.6", 3.6, "Sec. 7.7: the third-order controller is stable for 3.6 rad", True),
)


def _name(order: int) -> str:
    return "linear" if order == 1 else f"order{order}"


def _run_case(ch: str, order: int, amp: float, horizon: float) -> dict[str, Any]:
    from ..models.exact_beam import exact_beam
    from ..sim import signals as S
    from ..sim.exact_loop import simulate_exact

    cfg = steps.config(chapter=ch, order=order, sim_modes=1 if ch == "ch5" else 6,
                       perturbation=0.0, horizon=horizon)
    res = simulate_exact(exact_beam(), steps.controller(steps.regulator(cfg)),
                         reference=S.step(amp), t_final=horizon, dt_out=0.02,
                         torque_limit=steps.TORQUE_CAP, torque_mode="stop")
    stable = steps.criterion(cfg).judge(res.t, res.tip_rad, res.reference, res.status)
    return {"status": res.status, "stable": bool(stable),
            "peak": res.peak_deflection_ratio, "wall": res.beam.wall_time,
            "message": res.beam.message}


def run(ctx: RunContext) -> ChapterResult:
    """The ``.exact`` claims (extension beyond the thesis)."""
    from ..models.exact_beam import exudyn_available

    out = ChapterResult(chapter="exact",
                        title="Extension: Ch. 5 / Ch. 7 large steps on a geometrically "
                              "exact beam (Exudyn)")
    if not exudyn_available():
        out.notes = ("Skipped: the exact-beam truth model needs the optional engine Exudyn "
                     "(`pip install flexhinf[truth]`).")
        return out
    horizon = ctx.resolution(10.0, 20.0, 30.0)
    cases = [c for c in CASES if ctx.mode != "fast" or (c[0] == "ch5" and c[2] == "2pi")]
    for ch, order, sname, amp, thesis, th_stable in cases:
        ctx.progress(f"exact beam: {ch} {_name(order)} {sname} step")
        key = {"exp": "exact", "ch": ch, "order": order, "amp": amp, "h": horizon}
        def case(ch: str = ch, order: int = order, amp: float = amp) -> dict[str, Any]:
            return _run_case(ch, order, amp, horizon)

        r = ctx.cached(key, case)
        verdict = "stable" if r["stable"] else f"not stable ({r['status']})"
        peak = r["peak"]
        holds = None if r["status"] == "integration_failed" else (r["stable"] == th_stable)
        how = (f"EXTENSION beyond the thesis. Regulator as in {ch} (order {order}, gamma 10, "
               f"z = [5 e; 5 xi; u], designed on the thesis model, no parameter perturbation)"
               f" sampled at 1 ms on the Exudyn geometrically exact beam (16 elements, Table "
               f"A.1 link, hub friction), step {amp:.4g} rad, {horizon:g} s; stable = "
               f"settled or decaying by the thesis-model claims' criterion; runs asking > "
               f"{steps.TORQUE_CAP:g} N m stop (unstable). Peak |w_tip| / L0 = {peak:.3g}"
               f" (the beam is geometrically exact, so large deflections stay in its "
               f"validity; > 0.1 means the step bends the link far beyond the small-"
               f"deflection assumption of the design model). Run {r['wall']:.1f} s wall; "
               f"{r['message']}")
        out.claims.append(Claim(
            id=f"{ch}.step_{sname}.{_name(order)}.exact", thesis=thesis,
            measured=f"{verdict}; peak tip deflection {peak:.3g} L0", unit="",
            holds=holds, how=how))
    if ctx.mode == "full":
        out.claims.extend(_coarse_search(ctx, horizon))
    out.notes = ("Extension: large steps of the thesis regulators on a geometrically exact "
                 "beam (see docs/exact-beam.md). No largest-stable-step search on the exact "
                 "beam in the fast and default runs (too slow for their budget); the full "
                 "run adds a coarse scan (2 pi .. 6 pi in steps of pi) for the Ch. 5 regulators."
                 + (" Fast mode: the Ch. 5 2 pi step only." if ctx.mode == "fast" else ""))
    return out


#: coarse scan of the full run (rad)
SCAN = tuple(k * math.pi for k in (2, 3, 4, 5, 6))


def _coarse_search(ctx: RunContext, horizon: float) -> list[Claim]:
    """Largest stable step of the Ch. 5 regulators on the exact beam on the grid SCAN."""
    claims = []
    for order, thesis in ((1, "Sec. 5.6: the linear controller is stable up to 3.6 rad"),
                          (3, "Sec. 5.6: the third-order controller is stable for 2 pi")):
        best, peak, first_fail = math.nan, math.nan, math.nan
        for amp in SCAN:
            key = {"exp": "exact", "ch": "ch5", "order": order, "amp": amp,
                   "h": horizon}
            ctx.progress(f"exact beam scan: ch5 {_name(order)} {amp:.4g} rad")
            def scan_case(order: int = order, amp: float = amp) -> dict[str, Any]:
                return _run_case("ch5", order, amp, horizon)

            r = ctx.cached(key, scan_case)
            if not r["stable"]:
                first_fail = amp
                break
            best, peak = amp, r["peak"]
        capped = math.isnan(first_fail)
        found = not math.isnan(best)
        # linear: stable at 2 pi contradicts "up to 3.6 rad"; unstable at 2 pi is undecided
        # on this grid.  Order 3: the statement holds iff 2 pi is stable.
        holds = (False if found else None) if order == 1 else found
        end = ("a lower bound: the scan limit was reached" if capped
               else f"first unstable {first_fail:.4g} rad")
        measured = float(best) if found else None
        claims.append(Claim(
            id=f"ch5.max_step.{_name(order)}.exact", thesis=thesis, measured=measured,
            unit="rad", holds=holds,
            how=(f"EXTENSION beyond the thesis. Largest stable step of the Ch. 5 order-{order} "
                 f"regulator on the exact beam on the coarse grid 2 pi, 3 pi, .., 6 pi "
                 f"(resolution pi; {end}); "
                 f"peak |w_tip| / L0 at the largest stable step {peak:.3g}; settings as the "
                 f"step claims of this chapter")))
    return claims
