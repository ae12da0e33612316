r"""Sensors of a flexible arm: what a real arm measures, as measurement matrices (6.7, Ch. 8).

Every controller of the thesis feeds back all modal amplitudes and rates; a real arm measures a
few outputs.  A :class:`SensorSet` names them, with a noise level each, and produces the
measurement of the physical state ``x = [theta, delta, theta', delta']`` of (2.10):

=================  ==============================================================  =========
name               measurement                                                     unit
=================  ==============================================================  =========
hub_angle          theta                                                           rad
hub_velocity       theta'                                                          rad/s
tip_position       theta + Phi_e' delta / L0 (2.9), or L0 theta + Phi_e' delta     rad | m
tip_velocity       the time derivative of tip_position                             rad/s | m/s
tip_acceleration   L0 theta'' + Phi_e' delta'' (tangential, rotating frame)          m/s^2
root_strain        (h / 2) w_xx(0) = (h / 2) sum_i phi_i''(0) delta_i / L0^2       1 (strain)
=================  ==============================================================  =========

All but ``tip_acceleration`` are linear in x (``y = C x``); the acceleration is
``C_v f(x, u)`` with ``C_v`` the tip-velocity row, so its linearisation has a feedthrough
``D = C_v B`` (:meth:`SensorSet.linear`).  ``root_strain`` needs the link thickness ``h`` (the
surface strain of a beam of thickness h is h/2 times the curvature).

Configuration (TOML, ``[[sensor]]`` tables, parsed as data with a whitelist of keys)::

    [[sensor]]
    name = "hub_angle"
    noise = 1e-4          # standard deviation, in the sensor's unit

    [[sensor]]
    name = "root_strain"
    thickness = 0.004     # m
    location = 0.05       # m from the hub (default 0: the root)

    [[sensor]]
    name = "tip_position"
    unit = "m"
    location = 0.9        # a point of the link (default: the tip, x = L0)

Keys: ``name`` (above), ``noise`` (standard deviation, >= 0, in the sensor's unit; the
simulator's :func:`flexhinf.sim.noise.sensor_noise` draws seeded noise with it), ``unit``
(``rad`` or ``m`` for tip position / velocity), ``thickness`` (root strain only) and
``location`` (where a ``tip_*`` or strain sensor acts, in m from the hub, within the link;
a ``tip_*`` sensor at x measures the point x of the link, ``theta + w(x) / x`` in rad or
``x theta + w(x)`` in m, with ``w(x) = sum_i phi_i(x / L0) delta_i``).  They are the
``[[sensor]]`` tables of the arm configuration file (:func:`load_sensors`), beside
``[arm]``, ``[damping]`` and ``[model]``.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import ArgumentError, ConfigError, NotDetectableError, ShapeError
from ..validation import as_float_array, check_scalar
from .arm import ArmModel

SensorName = Literal["hub_angle", "hub_velocity", "tip_position", "tip_velocity",
                     "tip_acceleration", "root_strain"]
SENSOR_NAMES: tuple[str, ...] = ("hub_angle", "hub_velocity", "tip_position", "tip_velocity",
                                 "tip_acceleration", "root_strain")
_KEYS = ("name", "noise", "unit", "thickness", "location")
_LOCATED = ("tip_position", "tip_velocity", "tip_acceleration", "root_strain")
_UNITS = {"tip_position": ("rad", "m"), "tip_velocity": ("rad", "m")}
MAX_SENSORS = 64

__all__ = ["SENSOR_NAMES", "Sensor", "SensorSet", "load_sensors", "sensor_set",
           "sensors_from_config"]


@dataclass(frozen=True)
class Sensor:
    """One sensor: its name, noise standard deviation and options."""

    name: SensorName
    noise: float = 0.0
    unit: str = ""
    thickness: float | None = None
    location: float | None = None

    def at(self, arm: ArmModel) -> float:
        """Where the sensor acts [m from the hub]: ``location``, or its default (the tip for
        ``tip_*``, the root for ``root_strain``, the hub for the hub sensors).

        Raises
        ------
        ConfigError
            If ``location`` lies beyond the link length of ``arm``.
        """
        L0 = arm.structure.length
        if self.location is None:
            return 0.0 if self.name in ("root_strain", "hub_angle", "hub_velocity") else L0
        if self.location > L0 * (1 + 1e-12):
            raise ConfigError(f"sensor {self.name}: location {self.location:g} m lies beyond "
                              f"the link (length {L0:g} m); allowed: 0..{L0:g} m")
        return min(float(self.location), L0)

    @property
    def label(self) -> str:
        """Name with unit, e.g. ``tip_position [m]``."""
        return f"{self.name} [{self.unit}]"


def _did_you_mean(word: str, options: Sequence[str]) -> str:
    m = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean {m[0]!r}?)" if m else ""


def _sensor(entry: object, k: int) -> Sensor:
    where = f"sensor {k + 1}"
    if isinstance(entry, str):
        entry = {"name": entry}
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: expected a sensor name or a table with keys "
                          f"{', '.join(_KEYS)}, got {type(entry).__name__}")
    for key in entry:
        if key not in _KEYS:
            raise ConfigError(f"{where}: unknown key {key!r}; allowed: {', '.join(_KEYS)}"
                              + _did_you_mean(str(key), _KEYS))
    name = entry.get("name")
    if not isinstance(name, str):
        raise ConfigError(f"{where}: 'name' must be one of {', '.join(SENSOR_NAMES)}, got "
                          f"{name!r}")
    if name not in SENSOR_NAMES:
        raise ConfigError(f"{where}: unknown sensor {name!r}; the model provides "
                          f"{', '.join(SENSOR_NAMES)}" + _did_you_mean(name, SENSOR_NAMES))
    noise = entry.get("noise", 0.0)
    try:
        noise = check_scalar(f"{where} ({name}): noise", noise, nonnegative=True)
    except (ArgumentError, TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from None
    unit = entry.get("unit")
    allowed = _UNITS.get(name)
    if unit is not None and (allowed is None or unit not in allowed):
        raise ConfigError(f"{where} ({name}): unit must be one of {allowed}, got {unit!r}"
                          if allowed else f"{where} ({name}): takes no 'unit' option")
    default_unit = {"hub_angle": "rad", "hub_velocity": "rad/s", "tip_acceleration": "m/s^2",
                    "root_strain": "1"}
    if allowed:
        u = unit or "rad"
        unit_s = u if name == "tip_position" else f"{u}/s"
    else:
        unit_s = default_unit[name]
    thick = entry.get("thickness")
    if name == "root_strain":
        if thick is None:
            raise ConfigError(f"{where} (root_strain): needs 'thickness' (link thickness h in "
                              f"m; the surface strain is h/2 times the curvature)")
        try:
            thick = check_scalar(f"{where} (root_strain): thickness", thick, positive=True)
        except (ArgumentError, TypeError, ValueError) as exc:
            raise ConfigError(str(exc)) from None
    elif thick is not None:
        raise ConfigError(f"{where} ({name}): takes no 'thickness' option")
    loc = entry.get("location")
    if loc is not None:
        if name not in _LOCATED:
            raise ConfigError(f"{where} ({name}): takes no 'location' option (a hub sensor); "
                              f"'location' applies to {', '.join(_LOCATED)}")
        try:
            loc = check_scalar(f"{where} ({name}): location [m from the hub]", loc,
                               nonnegative=True)
        except (ArgumentError, TypeError, ValueError) as exc:
            raise ConfigError(str(exc)) from None
        if name != "root_strain" and loc <= 0:
            raise ConfigError(f"{where} ({name}): location must be > 0 m (a point on the "
                              f"link away from the hub), got {loc!r}")
        loc = float(loc)
    return Sensor(name=name, noise=float(noise), unit=unit_s, thickness=thick,  # type: ignore[arg-type]
                  location=loc)


def sensor_set(spec: Sequence[object] | SensorSet) -> SensorSet:
    """A :class:`SensorSet` from names, mappings (``[[sensor]]`` tables) or :class:`Sensor` s.

    Raises
    ------
    ConfigError
        Unknown sensor name (with a suggestion), unknown key, bad noise / unit / thickness,
        an empty set, a repeated sensor, more than 64 sensors.
    """
    if isinstance(spec, SensorSet):
        return spec
    if isinstance(spec, str | bytes) or not isinstance(spec, Sequence):
        raise ConfigError(f"sensors: expected a list of sensor names or tables, got "
                          f"{type(spec).__name__}")
    if not 1 <= len(spec) <= MAX_SENSORS:
        raise ConfigError(f"sensors: need 1..{MAX_SENSORS} sensors, got {len(spec)}")
    out = tuple(s if isinstance(s, Sensor) else _sensor(s, k) for k, s in enumerate(spec))
    seen: set[tuple[str, str, float | None]] = set()
    for s in out:
        key = (s.name, s.unit, s.location)
        if key in seen:
            where = "" if s.location is None else f" at {s.location:g} m"
            raise ConfigError(f"sensors: {s.label}{where} is listed twice")
        seen.add(key)
    return SensorSet(out)


def sensors_from_config(data: Mapping[str, object]) -> SensorSet | None:
    """The ``[[sensor]]`` tables of a parsed arm configuration (None when it has none).

    Raises
    ------
    ConfigError
        As :func:`sensor_set` (unknown names with a suggestion, unknown keys, ...), or if
        ``sensor`` is not an array of tables.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"configuration must be a table/mapping, got {type(data).__name__}")
    raw = data.get("sensor")
    if raw is None:
        return None
    if not isinstance(raw, list):
        raise ConfigError(f"sensor: must be an array of tables ([[sensor]]), got "
                          f"{type(raw).__name__}")
    return sensor_set(raw)


def load_sensors(path: str | Path) -> SensorSet | None:
    """The ``[[sensor]]`` tables of the arm TOML file ``path`` (None when it has none)."""
    from ..params import read_toml

    return sensors_from_config(read_toml(path))


@dataclass(frozen=True)
class SensorSet:
    """An ordered set of sensors; the measurement vector follows this order."""

    sensors: tuple[Sensor, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """Sensor names in order."""
        return tuple(s.name for s in self.sensors)

    @property
    def labels(self) -> tuple[str, ...]:
        """Names with units."""
        return tuple(s.label for s in self.sensors)

    @property
    def noise(self) -> np.ndarray:
        """Noise standard deviations (p,)."""
        return np.array([s.noise for s in self.sensors])

    def __len__(self) -> int:
        return len(self.sensors)

    # ------------------------------------------------------------------ matrices
    def _rows(self, arm: ArmModel) -> tuple[np.ndarray, np.ndarray]:
        """(C_pos, C_vel_of) rows: C for the linear sensors and velocity rows for accel."""
        m, n, L0 = arm.m, arm.n, arm.structure.length
        C = np.zeros((len(self), n))
        V = np.zeros((len(self), n))  # velocity rows whose derivative is measured
        for k, s in enumerate(self.sensors):
            xs = s.at(arm)
            if s.name.startswith("tip_"):
                # the point at xs from the hub: w(xs) = phi(xs / L0)' delta, seen from the
                # hub as the angle theta + w(xs) / xs (2.9) or the arc xs theta + w(xs)
                L0 = xs
                tip = (arm.structure.tip_rad if s.location is None
                       else arm.modes.shape(xs / arm.structure.length) / xs)
            if s.name == "hub_angle":
                C[k, 0] = 1.0
            elif s.name == "hub_velocity":
                C[k, m + 1] = 1.0
            elif s.name in ("tip_position", "tip_velocity"):
                scale = L0 if s.unit.startswith("m") else 1.0
                off = 0 if s.name == "tip_position" else m + 1
                C[k, off] = scale
                C[k, off + 1:off + 1 + m] = scale * tip
            elif s.name == "tip_acceleration":
                V[k, m + 1] = L0
                V[k, m + 2:] = L0 * tip
            else:  # root_strain
                Ls = arm.structure.length
                d2 = arm.modes.shape(xs / Ls, derivative=2)
                C[k, 1:m + 1] = 0.5 * float(s.thickness) * d2 / Ls**2  # type: ignore[arg-type]
        return C, V

    def linear(self, arm: ArmModel) -> tuple[np.ndarray, np.ndarray]:
        """``(C, D)`` of the measurement linearised at the origin: ``y = C x + D u``.

        Exact for every sensor but ``tip_acceleration``, whose rows are ``C_v A`` and
        ``C_v B`` with (A, B) the Jacobians of f at the origin (2.10).
        """
        C, V = self._rows(arm)
        D = np.zeros((len(self), 1))
        if np.any(V):
            A, B = arm.linearization()
            acc = np.any(V, axis=1)
            C[acc] = V[acc] @ A
            D[acc] = V[acc] @ B
        return C, D

    def modal(self, arm: ArmModel, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(C, D)`` in other coordinates ``X = T x`` (e.g. the modal model's ``T``)."""
        C, D = self.linear(arm)
        T_ = as_float_array("T", T)
        if T_.shape != (arm.n, arm.n):
            raise ShapeError(f"T: expected shape ({arm.n}, {arm.n}), got {T_.shape}")
        return np.linalg.solve(T_.T, C.T).T, D

    def measure(self, arm: ArmModel, x: object, u: object = 0.0) -> np.ndarray:
        """The nonlinear measurement at state(s) ``x`` (n,) or (N, n) and input(s) u."""
        X = as_float_array("x", x)
        one = X.ndim == 1
        X2 = np.atleast_2d(X)
        if X2.ndim != 2 or X2.shape[1] != arm.n:
            raise ShapeError(f"x: expected shape ({arm.n},) or (N, {arm.n}), got {X.shape}")
        C, V = self._rows(arm)
        Y = X2 @ C.T
        if np.any(V):
            U = np.broadcast_to(as_float_array("u", u), (X2.shape[0],))
            F = arm.rhs_batch(X2, U)
            Y = Y + F @ V.T
        return Y[0] if one else Y

    def noise_samples(self, t: object, *, seed: int) -> np.ndarray:
        """Seeded white Gaussian noise samples (len(t), p) with the sensors' deviations."""
        tt = as_float_array("t", t)
        if tt.ndim != 1:
            raise ShapeError(f"t: expected a 1-D array of times, got shape {tt.shape}")
        s = int(check_scalar("seed", seed, integer=True, nonnegative=True))
        rng = np.random.default_rng(s)
        return rng.standard_normal((tt.size, len(self))) * self.noise

    def check_detectable(self, arm: ArmModel) -> None:
        """The linearised arm must be detectable from these sensors (PBH test).

        Raises
        ------
        NotDetectableError
            Naming the undetectable eigenvalue and the sensors (e.g. hub velocity alone
            cannot observe the rigid-body angle).
        """
        A, _ = arm.linearization()
        C, _ = self.linear(arm)
        lam, V = np.linalg.eig(A)
        scale = max(1.0, float(np.max(np.abs(lam))))
        for k, lm in enumerate(lam):
            if lm.real < -1e-9 * scale:
                continue
            v = V[:, k] / np.linalg.norm(V[:, k])
            if float(np.linalg.norm(C @ v)) <= 1e-9 * max(1.0, float(np.linalg.norm(C))):
                raise NotDetectableError(
                    f"sensors {', '.join(self.names)}: the arm is not detectable from them "
                    f"(eigenvalue {lm:.6g} is unobservable); add hub_angle or tip_position")
