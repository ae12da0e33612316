r"""Response metrics of closed-loop runs (step responses, energies, attenuation).

Definitions (stated because texts differ):

* rise time: first time y crosses 90 % of the step minus the first time it crosses 10 %
  (linear interpolation between samples);
* settling time: last time |y - r| exceeds ``band`` (default 2 %) of |r|, i.e. the first
  time after which the response stays in the band (the run's end if it never settles);
* overshoot: max(0, max((y - y0) sign(r - y0)) / |r - y0| - 1) in percent;
* steady-state error: |y - r| averaged over the last ``tail`` fraction of the run;
* control energy: integral of u^2 dt (trapezoid); peak torque: max |u|;
* attenuation ratio (Fig. 6.8): gamma(t) = sqrt(int_0^t |z|^2 / int_0^t |v|^2).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ShapeError
from ..validation import as_float_array, check_scalar


@dataclass(frozen=True)
class StepMetrics:
    """Step-response metrics (see the module docstring for definitions)."""

    rise_time: float
    settling_time: float
    overshoot_percent: float
    steady_state_error: float
    control_energy: float
    peak_torque: float
    final_value: float
    settled: bool

    def to_dict(self) -> dict[str, float | bool]:
        """Plain dict (for sweep rows)."""
        return asdict(self)


def _cross(t: NDArray[np.float64], y: NDArray[np.float64], level: float) -> float:
    idx = np.nonzero(y >= level)[0]
    if idx.size == 0:
        return float("nan")
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    return float(t[i - 1] + (level - y0) / (y1 - y0) * (t[i] - t[i - 1]))


def step_metrics(t: ArrayLike, y: ArrayLike, *, reference: float, u: ArrayLike | None = None,
                 band: float = 0.02, tail: float = 0.1) -> StepMetrics:
    """Metrics of a step response y(t) towards ``reference`` (from y(0)).

    Raises
    ------
    ShapeError
        If t and y (and u) differ in length or are not 1-D.
    """
    tt = as_float_array("t", t)
    yy = as_float_array("y", y)
    if tt.ndim != 1 or yy.shape != tt.shape or tt.size < 2:
        raise ShapeError(f"t, y: expected two 1-D arrays of equal length >= 2, got "
                         f"{tt.shape} and {yy.shape}")
    r = check_scalar("reference", reference)
    check_scalar("band", band, positive=True)
    check_scalar("tail", tail, positive=True, high=1.0)
    y0 = float(yy[0])
    span = r - y0
    sgn = 1.0 if span >= 0 else -1.0
    mag = abs(span) if span != 0 else 1.0
    yn = (yy - y0) * sgn / mag  # normalised: 0 -> 1
    rise = _cross(tt, yn, 0.9) - _cross(tt, yn, 0.1)
    err = np.abs(yy - r)
    out = np.nonzero(err > band * mag)[0]
    if out.size == 0:
        settle = float(tt[0])
    elif out[-1] == tt.size - 1:
        settle = float("nan")
    else:
        settle = float(tt[out[-1] + 1])
    over = max(0.0, float(np.max(yn)) - 1.0) * 100.0
    ntail = max(1, int(round(tail * tt.size)))
    sse = float(np.mean(err[-ntail:]))
    if u is not None:
        uu = as_float_array("u", u)
        if uu.shape != tt.shape:
            raise ShapeError(f"u: expected shape {tt.shape}, got {uu.shape}")
        energy = float(np.trapezoid(uu**2, tt))
        peak = float(np.max(np.abs(uu)))
    else:
        energy = peak = float("nan")
    return StepMetrics(rise_time=float(rise), settling_time=settle, overshoot_percent=over,
                       steady_state_error=sse, control_energy=energy, peak_torque=peak,
                       final_value=float(yy[-1]), settled=bool(np.isfinite(settle)))


def attenuation_ratio(t: ArrayLike, z: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """gamma(t) = sqrt(int_0^t |z|^2 dt / int_0^t |v|^2 dt) (trapezoid; NaN while int |v|^2 = 0).

    ``z`` (N,) or (N, p), ``v`` (N,) or (N, q); Fig. 6.8 plots the ratio of two such curves.
    """
    tt = as_float_array("t", t)
    zz = np.atleast_2d(as_float_array("z", z).T).T
    vv = np.atleast_2d(as_float_array("v", v).T).T
    if zz.shape[0] != tt.size or vv.shape[0] != tt.size:
        raise ShapeError(f"z, v: expected {tt.size} samples, got {zz.shape} and {vv.shape}")
    z2 = np.sum(zz**2, axis=1)
    v2 = np.sum(vv**2, axis=1)
    dt = np.diff(tt)
    Ez = np.concatenate([[0.0], np.cumsum(0.5 * (z2[1:] + z2[:-1]) * dt)])
    Ev = np.concatenate([[0.0], np.cumsum(0.5 * (v2[1:] + v2[:-1]) * dt)])
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.sqrt(Ez / Ev)
    g[Ev <= 0] = np.nan
    return g
