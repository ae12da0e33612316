"""Drawing helpers shared by the chapters' figures (they compute nothing new).

Step responses carry the reference and the tolerance band of the "settled" status
(:mod:`flexhinf.sim.status`: |y - r| <= abs_tol + rel_tol |r| over the last ``window``
seconds); legends carry the run statuses; bar charts of searched values mark the values at a
scan limit as lower bounds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..sim.status import REACHED_END, RunStatus, run_status

if TYPE_CHECKING:
    from matplotlib.axes import Axes


def reference_band(ax: Axes, t: ArrayLike, r: ArrayLike, *, abs_tol: float, rel_tol: float,
                   window: float, label: bool = True) -> None:
    """Draw r(t) (dotted black) and the settled band r +- (abs_tol + rel_tol |r|) over the
    last ``window`` seconds of ``t`` (green)."""
    tt, rr = np.asarray(t, float), np.asarray(r, float)
    if tt.size == 0:
        return
    ax.plot(tt, rr, ":", color="k", lw=1.0, label="reference r" if label else None)
    sel = tt >= tt[-1] - window
    b = abs_tol + rel_tol * np.abs(rr[sel])
    ax.fill_between(tt[sel], rr[sel] - b, rr[sel] + b, color="tab:green", alpha=0.3, lw=0,
                    label=(f"settled band: |y - r| <= {abs_tol:g} + {rel_tol:g}|r| over the "
                           f"last {window:g} s") if label else None)


def longest(runs: list[Any]) -> Any:
    """The run that reached the latest time (its t and reference span the plot)."""
    return max(runs, key=lambda r: r.t[-1] if r.t.size else -np.inf)


def mark_lower_bounds(ax: Axes, x: ArrayLike, values: list[float], cap: float) -> None:
    """An upward arrow on bars whose value is at the scan limit ``cap`` (a lower bound)."""
    lab = "at the scan limit: lower bound"
    first = lab not in [ln.get_label() for ln in ax.get_lines()]
    for xi, v in zip(np.asarray(x, dtype=float), values):
        if np.isfinite(v) and v >= cap - 1e-9:
            ax.annotate("", (xi, v * 1.06), (xi, v * 0.97),
                        arrowprops=dict(arrowstyle="-|>", color="k", lw=1.2))
            ax.plot([xi], [v], "k^", ms=5, label=lab if first else None)
            first = False


def status_of(run: Any, crit: Any = None) -> RunStatus:
    """The status a legend shows: the run's own status, or, for a run that reached its end
    and a criterion with ``abs_tol``, ``rel_tol``, ``window``, "settled" / "not_settled" by
    the band that :func:`reference_band` draws for that criterion."""
    st = run_status(str(run.status), "run status")
    if crit is None or st not in REACHED_END or run.t.size < 2:
        return st
    sel = run.t >= run.t[-1] - crit.window
    err = np.abs(run.tip_rad[sel] - run.reference[sel])
    ok = np.all(err <= crit.abs_tol + crit.rel_tol * np.abs(run.reference[sel]))
    return "settled" if bool(ok) else "not_settled"
