r"""The largest-stable-step claim family shared by Ch. 5, Ch. 7 and their redo on the
stiffened truth model (:mod:`~flexhinf.experiments.ch5`, :mod:`~flexhinf.experiments.ch7`,
:mod:`~flexhinf.experiments.large_motion`).

The thesis judges its set-point regulators by the largest hub step they perform stably
(Sec. 5.6.1 / Fig. 5.6: the linear law fails beyond 3.6 rad, the third-order law performs
2 pi; Sec. 7.7 / Figs. 7.5-7.6: the linearised law fails at 2 pi, the third-order one does
not; second order "does not improve considerably"; the nonlinear region is "almost twice"
the linear one).  Each statement is one verdict rule here, applied to a :class:`Step`: a
largest stable step read with what is known about it.

Two readings of a step search (:class:`~flexhinf.experiments.steps.Searches`):

* :class:`Capped` (the thesis chapters): a value at the scan limit ``cap`` is only a lower
  bound, any other value is exact (an instability ended the stable interval);
* :class:`Bound` (the stiffened model): the search row says what ended the interval; only
  ``"instability"`` gives an exact value, the model's validity limit and the scan limit
  give lower bounds.

The chapters keep their own ids, thesis sentences and ``how`` texts (which name the
chapter's settings); the verdicts are computed here only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from . import steps
from .base import Claim, FigureOut
from .plotting import mark_lower_bounds

TWO_PI = 2 * math.pi

__all__ = ["TWO_PI", "Bound", "Capped", "Step", "at_least", "below", "close", "less",
           "law_differs_text", "maxstep_figure", "odd_law_text", "order2_holds", "ratio_in",
           "region_ratio_holds", "step_claim"]


class Step(Protocol):
    """A largest stable step [rad] with the verdict rules of the family."""

    value: float

    @property
    def measured(self) -> float | str:
        """What a claim's ``measured`` field shows."""

    @property
    def unit(self) -> str:
        """The unit of :attr:`measured`."""

    def at_least(self, thr: float) -> bool | None:
        """Is the stability boundary >= ``thr``?  (None: undecidable)"""

    def below(self, thr: float) -> bool | None:
        """Is there an instability below ``thr``?"""

    def near(self, target: float, rel: float) -> bool | None:
        """Is the boundary within ``rel`` x ``target`` of ``target``?"""

    def close(self, ref: Any, *, rel: float, res: float) -> bool | None:
        """|self - ref| <= max(rel |ref|, res)?"""

    def less(self, other: Any, *, res: float) -> bool | None:
        """Is this boundary smaller than ``other``'s by more than ``res``?"""

    def ratio_in(self, den: Any, lo: float, hi: float) -> bool | None:
        """lo <= self / den <= hi?"""


class Capped:
    """A largest stable step of a scan capped at ``cap``: exact below the cap, a lower
    bound at it (NaN: no stable step / infeasible design)."""

    unit = "rad"

    def __init__(self, value: float, cap: float):
        self.value = float(value)
        self.cap = float(cap)

    @property
    def measured(self) -> float:
        return self.value

    def at_least(self, thr: float) -> bool | None:
        return None if math.isnan(self.value) else self.value >= thr

    def below(self, thr: float) -> bool | None:
        return None if math.isnan(self.value) else self.value < thr

    def near(self, target: float, rel: float) -> bool | None:
        return None if math.isnan(self.value) else abs(self.value - target) <= rel * target

    def close(self, ref: Capped, *, rel: float, res: float) -> bool | None:
        return steps.close_to(self.value, ref.value, self.cap, rel=rel, res=res)

    def less(self, other: Capped, *, res: float) -> bool | None:
        return steps.less_than(self.value, other.value, self.cap, res=res)

    def ratio_in(self, den: Capped, lo: float, hi: float) -> bool | None:
        return steps.ratio_in(self.value, den.value, self.cap, lo, hi)


class Bound:
    """A largest stable step read with its meaning: ``exact`` when an instability ended
    the stable interval, else a lower bound (validity or scan limit); NaN when none."""

    unit = ""

    def __init__(self, row: dict[str, Any]):
        v = row.get("max_stable", math.nan)
        self.value = math.nan if v is None else float(v)
        self.limited_by = str(row.get("limited_by", "none_stable"))
        self.exact = self.limited_by == "instability"
        self.row = row

    @property
    def lower(self) -> bool:
        """Only a lower bound of the stability boundary is known."""
        return not self.exact and not math.isnan(self.value)

    @property
    def measured(self) -> str:
        return self.text()

    def text(self) -> str:
        """For a ``measured`` string."""
        if math.isnan(self.value):
            st = self.row.get("failure_status") or "not stable"
            return f"none stable and valid (smallest step: {st})"
        kind = {"instability": "then unstable", "outside_validity":
                "then outside the model's validity", "scan_limit": "scan limit"}[self.limited_by]
        pk = self.row.get("peak_deflection_stable_rel", math.nan)
        return (f"{'>= ' if self.lower else ''}{self.value:.3f} rad ({kind}; peak |w(L0)|/L0 "
                f"of the stable steps {pk:.3g})")

    def at_least(self, thr: float) -> bool | None:
        return at_least(self, thr)

    def below(self, thr: float) -> bool | None:
        return below(self, thr)

    def near(self, target: float, rel: float) -> bool | None:
        if self.exact:
            return abs(self.value - target) <= rel * target
        return False if self.lower and self.value > target * (1 + rel) else None

    def close(self, ref: Bound, *, rel: float, res: float) -> bool | None:
        return close(self, ref, rel=rel, res=res)

    def less(self, other: Bound, *, res: float) -> bool | None:
        return less(self, other, res)

    def ratio_in(self, den: Bound, lo: float, hi: float) -> bool | None:
        return ratio_in(self, den, lo, hi)


def at_least(a: Bound, thr: float) -> bool | None:
    """Is the stability boundary >= thr?"""
    if math.isnan(a.value):
        return None if a.limited_by == "none_stable" and a.row.get(
            "failure_status") == "outside_validity" else False
    if a.value >= thr:
        return True
    return False if a.exact else None


def below(a: Bound, thr: float) -> bool | None:
    """Is the stability boundary < thr (an instability below thr)?"""
    r = at_least(a, thr)
    return None if r is None else not r


def less(a: Bound, b: Bound, res: float) -> bool | None:
    """Is a's boundary smaller than b's by more than ``res``?"""
    if math.isnan(a.value) or math.isnan(b.value):
        return None
    if a.exact and a.value < b.value - res:
        return True  # b's boundary is >= b.value
    if b.exact and a.value >= b.value - res:
        return False  # a's boundary is >= a.value
    return None


def close(a: Bound, b: Bound, *, rel: float, res: float) -> bool | None:
    """|a - b| <= max(rel b, res), decidable only where the bounds allow it."""
    if math.isnan(a.value) or math.isnan(b.value):
        return None
    tol = max(rel * abs(b.value), res)
    if a.exact and b.exact:
        return abs(a.value - b.value) <= tol
    if a.lower and b.exact and a.value > b.value + tol:
        return False
    if b.lower and a.exact and b.value > a.value + tol:
        return False
    return None


def ratio_in(num: Bound, den: Bound, lo: float, hi: float) -> bool | None:
    """lo <= num / den <= hi with both read as bounds."""
    if math.isnan(num.value) or math.isnan(den.value) or den.value <= 0 or not den.exact:
        return None
    r = num.value / den.value
    if num.exact:
        return lo <= r <= hi
    return False if r > hi else None


def odd_law_text(extra: float, diff: float) -> str:
    """The ``how`` of an order-2 claim decided by construction (:func:`steps.same_law`)."""
    return (f"FACT (by construction, not a simulated verdict): the design vector field is "
            f"odd, so the degree-2 coefficients of u* vanish (max |c| of degree 2 / max |c| "
            f"= {extra:.1e}, linear terms equal to {diff:.1e}): the order-2 law IS the "
            f"linear law")


def law_differs_text(extra: float) -> str:
    """The tail of an order-2 ``how`` when the order-2 law is not the linear one."""
    return f"(the order-2 law differs from the linear one: {extra:.2e})"


def step_claim(cid: str, thesis: str, step: Step, holds: bool | None, how: str, *,
               figure: str | None = None) -> Claim:
    """A claim whose ``measured`` is the largest stable step ``step`` itself."""
    return Claim(id=cid, thesis=thesis, measured=step.measured, unit=step.unit, holds=holds,
                 how=how, figure=figure)


def order2_holds(o2: Step, lin: Step, law: tuple[bool, float, float] | None, *,
                 res: float) -> bool | None:
    """Sec. 5.6.1 / 7.7 "order 2 does not improve considerably": a fact when the order-2
    law is the linear law (``law`` from :func:`steps.same_law`), else within 10 % of the
    linear step."""
    if law is not None and law[0]:
        return True
    return o2.close(lin, rel=0.1, res=res)


def region_ratio_holds(o3: Step, lin: Step) -> bool | None:
    """Sec. 5.7 "almost twice": order-3 / linear step in [1.5, 2.5]."""
    return o3.ratio_in(lin, 1.5, 2.5)


def maxstep_figure(name: str, caption: str, orders: Sequence[int],
                   groups: Sequence[tuple[str, Sequence[float]]], *, cap: float,
                   lines: Sequence[tuple[float, dict[str, Any]]], title: str,
                   offsets: Sequence[float], width: float, figsize: tuple[float, float],
                   legend: dict[str, Any]) -> FigureOut:
    """Bars of the largest stable steps by controller order (one bar per group and order,
    values at the scan limit ``cap`` marked as lower bounds), with horizontal ``lines``
    (value, ``axhline`` keywords): the figure of the max-step claims (Figs. 5.6 / 7.5-7.6
    statements)."""
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    xs = np.arange(len(orders))
    for off, (lab, vals) in zip(offsets, groups):
        ax.bar(xs + off, np.nan_to_num(vals), width=width, label=lab)
        mark_lower_bounds(ax, xs + off, list(vals), cap)
    for y, kw in lines:
        ax.axhline(y, **kw)
    ax.set(xticks=xs, xticklabels=[f"order {k}" for k in orders],
           ylabel="largest stable step (rad)", title=title)
    ax.legend(**legend)
    return FigureOut(name, fig, caption)
