r"""Empirical domains of attraction: maximum stable step and 2-D region-of-attraction slices.

:func:`max_stable_step` scans step amplitudes on a coarse grid (all in one compiled batch
when the loop family is a reference scaling) and bisects the first stable -> unstable
transition to ``resolution``.  The stable set along a ray need not be an interval, so the
result also lists every stable island found by the scan beyond the first failure.

A run is *stable* by :class:`StabilityCriterion`: it reached the horizon (status
``settled`` or ``not_settled``) and over the last ``window`` seconds |y - r| <=
``abs_tol + rel_tol |r|`` (y the tip in rad), i.e. it settled at the set point.  Used with
the real controllers by the Ch. 5 (linear, orders 2, 3, 5) and Ch. 7 (linear, order 3)
experiments.

A run that leaves the simulated model's validity (status ``outside_validity``: the mass
matrix lost definiteness or the tip deflection passed the bound) is *not* an instability:
:class:`StepSearchResult` says whether the stable interval ended at an instability or at
the model's validity (``limited_by``), and :class:`RegionSlice` keeps the per-point status.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError
from ..sim.closed_loop import ClosedLoop, SimResult, simulate, simulate_batch
from ..sim.status import REACHED_END, RunStatus, run_status
from ..validation import check_scalar

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: what ended the first stable interval of a step search
Boundary = Literal["instability", "outside_validity", "scan_limit", "none_stable"]


@dataclass(frozen=True)
class StabilityCriterion:
    """Stable = reached the horizon and |y - r| <= abs_tol + rel_tol |r| over the last window.

    With ``decay`` set, a run that has not settled yet still counts as stable when its
    tracking error is decaying: max |y - r| over the last ``window`` seconds is at most
    ``decay`` times max |y - r| over the first ``window`` seconds (slow but convergent
    loops are not unstable).
    """

    window: float = 1.0
    abs_tol: float = 0.01
    rel_tol: float = 0.02
    decay: float | None = None

    def judge(self, t: NDArray[np.float64], y: NDArray[np.float64], r: NDArray[np.float64],
              status: str) -> bool:
        """Verdict for one run."""
        if status not in REACHED_END or t.size < 2:
            return False
        sel = t >= t[-1] - self.window
        err = np.abs(y[sel] - r[sel])
        if not np.all(np.isfinite(err)):
            return False
        bound = self.abs_tol + self.rel_tol * np.abs(r[sel])
        if np.all(err <= bound):
            return True
        if self.decay is None:
            return False
        first = np.abs(y[t <= t[0] + self.window] - r[t <= t[0] + self.window])
        return bool(first.size and np.max(err) <= self.decay * np.max(first))


@dataclass(frozen=True)
class StepSearchResult:
    """Result of :func:`max_stable_step`.

    ``max_stable`` is the bisected boundary of the first stable interval starting at the
    smallest amplitude (``nan`` if the smallest is unstable); ``first_failure`` the smallest
    unstable amplitude found; ``islands`` the (lo, hi) scan intervals judged stable beyond
    it; ``amplitudes`` / ``stable`` the scan; ``resolution`` the bisection width.

    ``limited_by`` says what ended the first stable interval: ``"instability"`` (the run at
    ``first_failure`` diverged, failed to settle, hit a limit or failed to integrate),
    ``"outside_validity"`` (it left the simulated model's validity: ``max_stable`` is then
    only the largest step *the model can judge*, not a stability boundary),
    ``"scan_limit"`` (stable up to the largest amplitude: a lower bound) or
    ``"none_stable"``.  ``peak_deflection`` (per scanned amplitude, |Phi_e' delta| / L0) and
    ``first_invalid`` (smallest scanned amplitude outside the model's validity, NaN if none)
    report the validity of the scan.
    """

    max_stable: float
    first_failure: float
    islands: list[tuple[float, float]]
    amplitudes: NDArray[np.float64]
    stable: NDArray[np.bool_]
    statuses: list[RunStatus]
    resolution: float
    horizon: float
    evaluations: int
    criterion: StabilityCriterion
    limited_by: Boundary = "instability"
    failure_status: RunStatus | Literal[""] = ""
    peak_deflection: NDArray[np.float64] | None = None
    first_invalid: float = math.nan


def max_stable_step(make_closed_loop: Callable[[float], ClosedLoop] | ClosedLoop, *,
                    amplitudes: Sequence[float], resolution: float = 0.01,
                    horizon: float = 10.0, torque_limit: float | None = None,
                    criterion: StabilityCriterion | None = None, rtol: float = 1e-6,
                    atol: float = 1e-9, dt_out: float = 0.01,
                    state_bound: float | None = 1e3, max_steps: int = 1_000_000,
                    threads: int | None = None, deflection_bound: float | None = None
                    ) -> StepSearchResult:
    """Largest step amplitude the closed loop settles from (coarse scan + bisection).

    Parameters
    ----------
    make_closed_loop
        ``amplitude -> ClosedLoop`` (any family, e.g. a controller redesigned per
        amplitude), or one ClosedLoop whose reference is scaled to each amplitude (then
        the scan runs in one compiled batch; the reference should have amplitude 1).
    amplitudes
        Increasing coarse scan amplitudes [rad].
    resolution
        Bisection stops when the bracket is narrower than this [rad].
    horizon
        Simulated time per run [s].
    torque_limit
        Only for a single ClosedLoop: rebuild it with this saturation [N m].
    criterion
        Stability verdict (default :class:`StabilityCriterion`).
    max_steps
        Integration step budget per run; a run that exhausts it (status ``max_steps``)
        counts as not stable.
    threads
        numba threads for the batched scan (default: all cores).
    deflection_bound
        Validity bound on |Phi_e' delta| / L0 passed to the simulator (None: only the
        mass-matrix check); runs beyond it are ``outside_validity``, never unstable.
    """
    amps = np.asarray(amplitudes, dtype=float)
    if amps.ndim != 1 or amps.size < 1 or np.any(np.diff(amps) <= 0):
        raise ArgumentError("amplitudes: expected an increasing 1-D sequence")
    res = check_scalar("resolution", resolution, positive=True)
    crit = criterion or StabilityCriterion()
    base: ClosedLoop | None
    family: Callable[[float], ClosedLoop] | None
    if isinstance(make_closed_loop, ClosedLoop):
        base = make_closed_loop
        if torque_limit is not None:
            base = ClosedLoop.build(base.plant, base.controller,
                                    reference=base.reference, disturbance=base.disturbance,
                                    perturbation=base.perturbation, torque_limit=torque_limit,
                                    torque_mode=base.torque_mode)
        family = None
    else:
        base = None
        family = make_closed_loop
    n_eval = 0

    def judge_many(a: NDArray[np.float64]
                   ) -> tuple[NDArray[np.bool_], list[RunStatus], NDArray[np.float64]]:
        nonlocal n_eval
        n_eval += a.size
        if base is not None:
            b = simulate_batch(base, reference_scales=a, threads=threads, t_final=horizon,
                               dt_out=dt_out, rtol=rtol, atol=atol, state_bound=state_bound,
                               max_steps=max_steps, deflection_bound=deflection_bound)
            out = [crit.judge(b.t, b.tip_rad[k], b.reference[k], str(b.status[k]))
                   for k in range(a.size)]
            return (np.array(out, dtype=bool), [run_status(str(s)) for s in b.status],
                    b.peak_deflection)
        assert family is not None  # base is None exactly when a family was given
        outs: list[bool] = []
        sts: list[RunStatus] = []
        pk: list[float] = []
        for amp in a:
            loop = family(float(amp))
            r = simulate(loop, t_final=horizon, dt_out=dt_out, rtol=rtol, atol=atol,
                         state_bound=state_bound, max_steps=max_steps,
                         deflection_bound=deflection_bound)
            outs.append(crit.judge(r.t, r.tip_rad, r.reference, r.status))
            sts.append(r.status)
            pk.append(r.peak_deflection)
        return np.array(outs, dtype=bool), sts, np.array(pk, dtype=float)

    stable, statuses, peaks = judge_many(amps)
    inval = [i for i, s in enumerate(statuses) if s == "outside_validity"]
    first_inv = float(amps[inval[0]]) if inval else math.nan
    if not stable[0]:
        return StepSearchResult(max_stable=float("nan"), first_failure=float(amps[0]),
                                islands=_islands(amps, stable, 0), amplitudes=amps,
                                stable=stable, statuses=statuses, resolution=res,
                                horizon=horizon, evaluations=n_eval, criterion=crit,
                                limited_by="none_stable", failure_status=statuses[0],
                                peak_deflection=peaks, first_invalid=first_inv)
    bad = np.nonzero(~stable)[0]
    if bad.size == 0:
        return StepSearchResult(max_stable=float(amps[-1]), first_failure=float("nan"),
                                islands=[], amplitudes=amps, stable=stable, statuses=statuses,
                                resolution=res, horizon=horizon, evaluations=n_eval,
                                criterion=crit, limited_by="scan_limit", failure_status="",
                                peak_deflection=peaks, first_invalid=first_inv)
    i = int(bad[0])
    lo, hi = float(amps[i - 1]), float(amps[i])
    hi_status = statuses[i]
    while hi - lo > res:
        mid = 0.5 * (lo + hi)
        ok, st, _ = judge_many(np.array([mid]))
        if ok[0]:
            lo = mid
        else:
            hi, hi_status = mid, st[0]
    lim: Boundary = "outside_validity" if hi_status == "outside_validity" else "instability"
    return StepSearchResult(max_stable=lo, first_failure=hi,
                            islands=_islands(amps, stable, i), amplitudes=amps, stable=stable,
                            statuses=statuses, resolution=res, horizon=horizon,
                            evaluations=n_eval, criterion=crit, limited_by=lim,
                            failure_status=hi_status, peak_deflection=peaks,
                            first_invalid=first_inv)


def _islands(amps: NDArray[np.float64], stable: NDArray[np.bool_],
             start: int) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    k = start
    while k < amps.size:
        if stable[k]:
            j = k
            while j + 1 < amps.size and stable[j + 1]:
                j += 1
            out.append((float(amps[k]), float(amps[j])))
            k = j + 1
        else:
            k += 1
    return out


@dataclass(frozen=True)
class RegionSlice:
    """Region-of-attraction slice: ``stable[i, j]`` for initial state with state ``i_index``
    = ``xs[i]`` and ``j_index`` = ``ys[j]`` (others from ``base``)."""

    xs: NDArray[np.float64]
    ys: NDArray[np.float64]
    stable: NDArray[np.bool_]
    status: NDArray[np.str_]
    i_index: int
    j_index: int
    base: NDArray[np.float64]
    horizon: float
    peak_deflection: NDArray[np.float64] | None = None

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Grid points whose run stayed within the simulated model's validity."""
        return self.status != "outside_validity"

    def fractions(self) -> dict[str, float]:
        """Fractions of the grid: ``stable``, ``unstable`` (valid and not stable) and
        ``outside_validity``."""
        n = max(self.stable.size, 1)
        inv = float(np.sum(~self.valid)) / n
        st = float(np.sum(self.stable)) / n
        return {"stable": st, "unstable": 1.0 - st - inv, "outside_validity": inv}

    def figure(self, *, labels: tuple[str, str] = ("x_i", "x_j"), title: str = "") -> Figure:
        """Matplotlib figure of the slice (stable = filled)."""
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 4))
        ax.contourf(self.xs, self.ys, self.stable.T.astype(float), levels=[-0.5, 0.5, 1.5],
                    colors=["#f4c7c3", "#b7e1cd"])
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_title(title or f"Region of attraction slice (horizon {self.horizon:g} s)")
        fig.tight_layout()
        return fig


def roa_slice(loop: ClosedLoop, *, i_index: int, j_index: int, xs: ArrayLike,
              ys: ArrayLike, base: ArrayLike | None = None, horizon: float = 10.0,
              tol: float = 1e-2, rtol: float = 1e-6, atol: float = 1e-9,
              state_bound: float | None = 1e3, deflection_bound: float | None = None
              ) -> RegionSlice:
    """2-D slice of the region of attraction of the loop's equilibrium (reference as given):
    initial plant states on the grid (xs x ys) in states ``i_index``, ``j_index``; stable if
    the run reaches the horizon and |x(T) - x_eq| <= tol with x_eq the final state from
    ``base``.  Points whose run left the model's validity (``deflection_bound`` as in
    :func:`flexhinf.sim.closed_loop.simulate`, None: mass-matrix check only) keep the
    status ``outside_validity`` and are not stable (see :meth:`RegionSlice.fractions`)."""
    n = loop.n_plant
    x0 = np.zeros(n) if base is None else np.asarray(base, dtype=float)
    X, Y = np.meshgrid(np.asarray(xs, float), np.asarray(ys, float), indexing="ij")
    Z0 = np.repeat(x0[None, :], X.size, axis=0)
    Z0[:, i_index] = X.ravel()
    Z0[:, j_index] = Y.ravel()
    eq = simulate(loop, t_final=horizon, x0=x0, rtol=rtol, atol=atol,
                  deflection_bound=None).x[-1]
    b = simulate_batch(loop, t_final=horizon, x0=Z0, dt_out=horizon, rtol=rtol, atol=atol,
                       state_bound=state_bound, deflection_bound=deflection_bound)
    fin = b.x[:, -1, :]
    ok = np.isin(b.status, REACHED_END) & np.all(np.abs(fin - eq) <= tol, axis=1)
    return RegionSlice(xs=np.asarray(xs, float), ys=np.asarray(ys, float),
                       stable=ok.reshape(X.shape), status=b.status.reshape(X.shape),
                       i_index=i_index, j_index=j_index, base=x0, horizon=horizon,
                       peak_deflection=b.peak_deflection.reshape(X.shape))


def step_response_figure(results: Sequence[SimResult], labels: Sequence[str], *,
                         title: str, unit: Literal["rad", "m"] = "rad") -> Figure:
    """Tip position and torque of several SimResults (for Ch. 5-7 step/sine figures)."""
    if unit not in ("rad", "m"):
        raise ArgumentError(f"unit: must be 'rad' (tip angle) or 'm' (tip position), got "
                            f"{unit!r}")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for r, lab in zip(results, labels):
        y = r.tip_rad if unit == "rad" else r.tip_m
        a1.plot(r.t, y, label=lab)
        a2.plot(r.t, r.u, label=lab)
    if results:
        a1.plot(results[0].t, results[0].reference, "k--", lw=0.8, label="reference")
    a1.set_ylabel(f"tip position [{unit}]")
    a2.set_ylabel("hub torque [N m]")
    a2.set_xlabel("time [s]")
    a1.set_title(title)
    a1.legend(fontsize=8)
    fig.tight_layout()
    return fig
