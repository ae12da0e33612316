r"""Time signals used as references and disturbances, compiled for the simulator.

A :class:`Signal` is plain data (a kind code and parameters) evaluated inside the compiled
integrator by :func:`signal_value`.  Kinds:

* ``zero`` -- r(t) = 0;
* ``step`` -- r(t) = A for t >= t0 (0 before);
* ``sine`` -- r(t) = offset + A sin(omega t + phase)  (Ch. 6 uses omega = 1 and 4 rad/s);
* ``table`` -- piecewise-linear interpolation of samples (t_k, r_k), held constant outside;
  any Python callable becomes a table through :func:`from_callable` (sampled on a stated
  grid; the sampling step is the only approximation).
* ``pulse`` -- r(t) = A for t0 <= t < t1.

Each kind also provides r'(t) (0 for steps and pulses; the table's slope), used when a
measurement subtracts a reference velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Union, get_args

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, ArgumentTypeError
from ..validation import as_float_array, check_scalar

#: the kinds of signal (module docstring)
SignalKind = Literal["zero", "step", "sine", "table", "pulse"]
#: what a reference / disturbance argument accepts (:func:`as_signal`): a Signal, a number
#: (a step at t = 0) or None (zero)
SignalLike = Union["Signal", float, None]
#: integer code of each kind, read by the compiled kernel :func:`signal_eval`
KIND_CODES: dict[SignalKind, int] = {"zero": 0, "step": 1, "sine": 2, "table": 3, "pulse": 4}


@dataclass(frozen=True)
class Signal:
    """A scalar time signal (see the module docstring for kinds).

    Build with :func:`zero`, :func:`step`, :func:`sine`, :func:`pulse`, :func:`table` or
    :func:`from_callable`.  ``params`` holds ``[A, t0]`` (step), ``[A, omega, phase,
    offset]`` (sine) or ``[A, t0, t1]`` (pulse); ``times``/``values`` hold the table.
    """

    kind: SignalKind
    params: tuple[float, ...] = ()
    times: tuple[float, ...] = ()
    values: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in get_args(SignalKind):
            raise ArgumentError(f"kind: must be one of {', '.join(get_args(SignalKind))}, got "
                                f"{self.kind!r}")

    @property
    def code(self) -> int:
        """Integer kind code used by the compiled kernel."""
        return KIND_CODES[self.kind]

    def packed(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(params (4,) with the kind code appended last, times, values) for the kernel."""
        p = np.zeros(5)
        p[:len(self.params)] = self.params
        p[4] = self.code
        t = np.asarray(self.times if self.times else (0.0,), dtype=float)
        v = np.asarray(self.values if self.values else (0.0,), dtype=float)
        return p, t, v

    def scaled(self, factor: float) -> Signal:
        """The signal multiplied by ``factor`` (amplitude scaling of steps / sines / tables)."""
        f = float(factor)
        if self.kind in ("step", "pulse"):
            return Signal(kind=self.kind, params=(self.params[0] * f,) + self.params[1:])
        if self.kind == "sine":
            a, w, ph, off = self.params
            return Signal(kind="sine", params=(a * f, w, ph, off * f))
        if self.kind == "table":
            return Signal(kind="table", times=self.times,
                          values=tuple(f * v for v in self.values))
        return self

    @property
    def amplitude(self) -> float:
        """The amplitude A (0 for ``zero``; max |value| for tables)."""
        if self.kind == "zero":
            return 0.0
        if self.kind == "table":
            return float(np.max(np.abs(self.values)))
        return float(self.params[0])

    def __call__(self, t: ArrayLike) -> NDArray[np.float64] | float:
        """Evaluate at times ``t`` (NumPy, for plots and tests): an array for an array ``t``,
        a float for a scalar."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        p, ts, vs = self.packed()
        out = np.array([signal_value(float(x), p, ts, vs)[0] for x in tt])
        return out if np.ndim(t) else out[0]


def zero() -> Signal:
    """r(t) = 0."""
    return Signal(kind="zero")


def step(amplitude: float, *, t0: float = 0.0) -> Signal:
    """Step of ``amplitude`` at ``t0``."""
    return Signal(kind="step", params=(check_scalar("amplitude", amplitude),
                                       check_scalar("t0", t0, nonnegative=True)))


def sine(amplitude: float, omega: float, *, phase: float = 0.0, offset: float = 0.0) -> Signal:
    """offset + amplitude sin(omega t + phase)."""
    return Signal(kind="sine", params=(check_scalar("amplitude", amplitude),
                                       check_scalar("omega", omega, nonnegative=True),
                                       check_scalar("phase", phase),
                                       check_scalar("offset", offset)))


def pulse(amplitude: float, t0: float, t1: float) -> Signal:
    """amplitude on [t0, t1), 0 elsewhere."""
    a = check_scalar("amplitude", amplitude)
    t0 = check_scalar("t0", t0, nonnegative=True)
    t1 = check_scalar("t1", t1)
    if not t1 > t0:
        raise ArgumentError(f"t1: must be > t0 = {t0}, got {t1!r}")
    return Signal(kind="pulse", params=(a, t0, t1))


def table(times: ArrayLike, values: ArrayLike) -> Signal:
    """Piecewise-linear signal through (times, values); times strictly increasing."""
    t = as_float_array("times", times)
    v = as_float_array("values", values)
    if t.ndim != 1 or t.size < 2 or v.shape != t.shape:
        raise ArgumentError(f"times, values: expected two 1-D arrays of equal length >= 2, "
                            f"got shapes {t.shape} and {v.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ArgumentError("times, values: must be finite")
    if np.any(np.diff(t) <= 0):
        raise ArgumentError("times: must be strictly increasing")
    return Signal(kind="table", times=tuple(map(float, t)), values=tuple(map(float, v)))


def from_callable(func: Callable[[float], float], t_final: float, *,
                  dt: float = 1e-3) -> Signal:
    """Tabulate a Python callable r(t) on [0, t_final] with step ``dt`` (linear interpolation).

    The compiled integrator cannot call Python; the table is exact at the samples and its
    interpolation error is at most dt^2/8 max|r''|.
    """
    if not callable(func):
        raise ArgumentTypeError(f"func: expected a callable r(t), got {type(func).__name__}")
    tf = check_scalar("t_final", t_final, positive=True)
    h = check_scalar("dt", dt, positive=True)
    n = max(2, int(math.ceil(tf / h)) + 1)
    ts = np.linspace(0.0, tf, n)
    vs = np.array([float(func(float(x))) for x in ts])
    return table(ts, vs)


def as_signal(value: object, name: str = "reference") -> Signal:
    """Accept a Signal, a number (a step at t = 0) or None (zero)."""
    if value is None:
        return zero()
    if isinstance(value, Signal):
        return value
    if isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool):
        return step(float(value))
    raise ArgumentTypeError(
        f"{name}: expected a Signal (step/sine/table/pulse/from_callable), a number (step) or "
        f"None, got {type(value).__name__}; wrap a callable with sim.signals.from_callable")


def signal_value(t: float, p: NDArray[np.float64], ts: NDArray[np.float64],
                 vs: NDArray[np.float64]) -> tuple[float, float]:
    """(r(t), r'(t)) for packed params ``p`` (kind code in p[4]) and table (ts, vs)."""
    fl = np.concatenate([p, ts, vs])
    return signal_eval(float(t), fl, 0, 5, ts.size, 5 + ts.size)


@njit(cache=True, inline="always")
def signal_eval(t, fl, op, ot, nt, ov):
    """(r(t), r'(t)) reading params fl[op:op+5] and the table fl[ot:ot+nt], fl[ov:ov+nt]."""
    kind = int(fl[op + 4])
    a = fl[op]
    if kind == 1:
        return (a if t >= fl[op + 1] else 0.0), 0.0
    if kind == 2:
        w = fl[op + 1]
        ph = fl[op + 2]
        return fl[op + 3] + a * math.sin(w * t + ph), a * w * math.cos(w * t + ph)
    if kind == 3:
        if t <= fl[ot]:
            return fl[ov], 0.0
        if t >= fl[ot + nt - 1]:
            return fl[ov + nt - 1], 0.0
        lo = 0
        hi = nt - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if fl[ot + mid] <= t:
                lo = mid
            else:
                hi = mid
        sl = (fl[ov + hi] - fl[ov + lo]) / (fl[ot + hi] - fl[ot + lo])
        return fl[ov + lo] + sl * (t - fl[ot + lo]), sl
    if kind == 4:
        return (a if fl[op + 1] <= t < fl[op + 2] else 0.0), 0.0
    return 0.0, 0.0
