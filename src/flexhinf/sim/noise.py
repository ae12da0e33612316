r"""Measurement noise of a closed loop: seeded, band-limited by a stated sample rate.

The controller of a :class:`~flexhinf.sim.closed_loop.ClosedLoop` sees ``s + n(t)``: its
measurement plus noise.  :class:`MeasurementNoise` holds samples ``n_k`` (one row per time
``t_k = k dt``, one column per measurement entry) and the compiled loop joins them linearly
(first-order hold)::

    n(t) = (1 - f) n_k + f n_{k+1},   k = floor(t / dt),  f = t / dt - k,

holding the last sample after the last time.  With independent Gaussian samples of standard
deviation sigma this is a continuous, band-limited noise: its power is concentrated below
the sample rate 1 / dt (the spectrum of the linear interpolant is sigma^2 dt sinc^4(f dt)),
its variance oscillates between sigma^2 (at the samples) and sigma^2 / 2 (midway).  A
continuous signal keeps the adaptive Dormand-Prince integrator efficient (white noise has no
meaning for an ODE, and a sample-and-hold would put a jump in every sample period); the
sample period is the one setting that says how fast the noise is, and it is stated with every
result.  The default period is 5 ms (noise band ~200 Hz, above the closed-loop bandwidths of
the Ch. 5 / Ch. 7 regulators); the integrator does not step across a sample time (the
interpolant's kinks), so the cost of a noisy run grows with 1 / dt
(``bench/results/sim_output_feedback.md``).

:func:`gaussian_noise` draws the samples from ``numpy.random.default_rng(seed)``: the same
seed gives the same noise, bit for bit.  :func:`sensor_noise` takes the deviations from a
:class:`~flexhinf.models.sensors.SensorSet` (``[[sensor]]`` ``noise`` of the configuration).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, ShapeError
from ..validation import as_float_array, check_scalar

if TYPE_CHECKING:
    from ..models.sensors import SensorSet

__all__ = ["DEFAULT_NOISE_DT", "MeasurementNoise", "gaussian_noise", "sensor_noise"]

#: default sample period of the noise [s]
DEFAULT_NOISE_DT = 5e-3
#: largest number of samples (rows) a noise record may hold
MAX_NOISE_SAMPLES = 50_000_000


@dataclass(frozen=True, eq=False)
class MeasurementNoise:
    """Noise samples ``samples[k]`` at ``t_k = k dt``, joined linearly (module docstring).

    Attributes
    ----------
    samples : ndarray (N, p)
        One row per sample time (N >= 2), one column per measurement entry.
    dt : float
        Sample period [s].
    seed : int or None
        The seed the samples were drawn with (None: given by the user).
    std : ndarray (p,)
        The deviations they were drawn with (empty when given by the user).
    """

    samples: NDArray[np.float64]
    dt: float
    seed: int | None = None
    std: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_samples(cls, samples: ArrayLike, dt: float) -> MeasurementNoise:
        """Noise from given samples (N, p), N >= 2, finite.

        Raises
        ------
        ShapeError
            If ``samples`` is not 2-D with at least two rows.
        ArgumentError
            If a sample is not finite or ``dt`` is not positive.
        """
        a = as_float_array("noise samples", samples)
        if a.ndim != 2 or a.shape[0] < 2 or a.shape[1] < 1:
            raise ShapeError(f"noise samples: expected a 2-D array (N, p) with N >= 2 sample "
                             f"times and p >= 1 measurement entries, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ArgumentError("noise samples: must be finite")
        d = check_scalar("noise dt", dt, positive=True)
        return cls(np.ascontiguousarray(a), float(d))

    @property
    def n_meas(self) -> int:
        """Number of measurement entries p."""
        return int(self.samples.shape[1])

    @property
    def t_end(self) -> float:
        """Time of the last sample [s]."""
        return (self.samples.shape[0] - 1) * self.dt

    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        """n(t) at times t (N_t,) -> (N_t, p), the interpolation the compiled loop uses."""
        tt = np.atleast_1d(as_float_array("t", t))
        x = tt / self.dt
        k = np.clip(np.floor(x).astype(np.int64), 0, self.samples.shape[0] - 2)
        f = np.clip(x - k, 0.0, 1.0)
        S = self.samples
        return (1.0 - f)[:, None] * S[k] + f[:, None] * S[k + 1]

    def describe(self) -> str:
        """One line for reports: deviations, sample period, seed."""
        std = (", ".join(f"{v:.3g}" for v in self.std) if self.std.size
               else "user samples")
        return (f"Gaussian samples (std {std}) every {self.dt:g} s joined linearly "
                f"(band-limited to ~{1 / self.dt:g} Hz), seed {self.seed}")


def gaussian_noise(std: ArrayLike, *, t_final: float, seed: int,
                   dt: float = DEFAULT_NOISE_DT) -> MeasurementNoise:
    """Seeded Gaussian noise samples of deviations ``std`` (p,) on [0, t_final].

    Parameters
    ----------
    std
        Standard deviation of each measurement entry (>= 0), in its unit.
    t_final
        Last time the noise is needed [s] (the last sample is held after it).
    seed
        Seed of ``numpy.random.default_rng`` (>= 0).
    dt
        Sample period [s] (module docstring).

    Raises
    ------
    ShapeError, ArgumentError
        ``std`` not 1-D, negative or non-finite; bad ``t_final``, ``seed``, ``dt``; more than
        ``MAX_NOISE_SAMPLES`` samples.
    """
    s = as_float_array("noise std", std)
    if s.ndim != 1 or s.size < 1:
        raise ShapeError(f"noise std: expected a 1-D array (p,) of standard deviations, got "
                         f"shape {s.shape}")
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ArgumentError(f"noise std: must be finite and >= 0, got {s.tolist()}")
    tf = check_scalar("t_final", t_final, positive=True)
    d = check_scalar("noise dt", dt, positive=True)
    sd = int(check_scalar("seed", seed, integer=True, nonnegative=True))
    n = int(math.ceil(tf / d - 1e-9)) + 1
    if n * s.size > MAX_NOISE_SAMPLES:
        raise ArgumentError(f"noise: {n} samples x {s.size} entries exceed "
                            f"{MAX_NOISE_SAMPLES}; use a longer dt (got {d:g} s)")
    rng = np.random.default_rng(sd)
    samples = rng.standard_normal((max(n, 2), s.size)) * s
    return MeasurementNoise(samples, float(d), sd, s.copy())


def sensor_noise(sensors: Sequence[object] | SensorSet, *, t_final: float, seed: int,
                 dt: float = DEFAULT_NOISE_DT) -> MeasurementNoise:
    """:func:`gaussian_noise` with the deviations of a sensor set (``[[sensor]]`` noise).

    ``sensors``: a :class:`~flexhinf.models.sensors.SensorSet` or its configuration.
    """
    from ..models.sensors import sensor_set

    ss = sensor_set(sensors)
    return gaussian_noise(ss.noise, t_final=t_final, seed=seed, dt=dt)
