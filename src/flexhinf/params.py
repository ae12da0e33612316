"""Arm parameters: the embedded default (thesis Tables A.1/A.2), presets and TOML I/O.

The default is a *consistent reading* of Table A.1 (see ``docs/parameters.md``):

* ``mass_per_length`` rho = m_b / L0 = 1.13 kg/m (the table prints 1 kg/m, which
  disagrees with m_b = 1.356 kg and L0 = 1.2 m);
* ``link_inertia`` J0 = rho L0^3 / 3 = 0.6509 kg m^2 (the printed 0.109 kg m^2 is
  smaller than the inertia of the link's own distributed mass, and makes the mass
  matrix M(delta) of (2.8) indefinite for every number of modes >= 1);
* ``payload_inertia`` J_L = 0 (the printed 0.00852 kg m^2 would give a 45 g payload
  a 0.43 m radius of gyration and moves modes 2..6 far from Table A.2);
* structural damping by the Ch. 2 rule f_si = 0.2 sqrt(k_i).

With these values the linearised model reproduces the poles of Table A.3 and the
frequencies / damping ratios of Table A.2 to within 0.5 % / 1 %.  The printed values
are kept as the preset ``"table-a1-printed"``.

Over-determined quantities, when read from a mapping / TOML file:

* ``link_mass`` and ``length`` win over ``mass_per_length``: rho := m_b / L0
  (a :class:`~flexhinf.exceptions.ParameterConsistencyWarning` is issued if a
  ``mass_per_length`` is also given and differs by more than 1e-6 relative);
  if only ``mass_per_length`` is given, m_b := rho L0.
* ``link_inertia`` defaults to rho L0^3 / 3; an explicit value is used as given
  (extra hardware can make it larger) but a value that differs from rho L0^3 / 3 is
  warned about, and one below it is physically inconsistent (warned; the mass-matrix
  check then usually fails when a model is built).
"""

from __future__ import annotations

import difflib
import math
import sys
import tomllib
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from .exceptions import ConfigError, ParameterConsistencyWarning, PhysicalParameterError

DampingModel = Literal["sqrt_stiffness", "ratios"]
#: which equations of motion a model uses: the thesis's (2.2) or the consistent
#: second-order model with centrifugal (geometric) stiffening (docs/models.md)
ModelKind = Literal["thesis", "stiffened"]
MODEL_KINDS: tuple[str, ...] = ("thesis", "stiffened")

#: Table A.2 damping ratios of the first six deflection modes.
TABLE_A2_DAMPING = (0.1125, 0.0863, 0.0833, 0.0827, 0.0828, 0.0832)
#: Table A.2 frequencies (rad/s) as printed.
TABLE_A2_OMEGA = (3.0, 21.0, 60.0, 118.0, 196.0, 293.0)

MAX_MODES = 40
#: largest configuration file read [bytes]
MAX_CONFIG_BYTES = 4 * 2**20


@dataclass(frozen=True)
class DampingSpec:
    """Structural damping of the deflection modes.

    Attributes
    ----------
    model
        ``"sqrt_stiffness"``: f_si = coefficient * sqrt(k_i) (thesis Ch. 2, with
        coefficient 0.2 [kg^(1/2)]).  ``"ratios"``: f_si = 2 zeta_i sqrt(k_i m_ii) where
        m_ii is the modal mass of clamped mode i, i.e. zeta_i is the damping ratio of
        the *clamped* mode (modes beyond ``len(ratios)`` use the last ratio).
    coefficient
        The rule's coefficient (``sqrt_stiffness`` only).
    ratios
        Damping ratios (``ratios`` only), each in (0, 1).
    """

    model: DampingModel = "sqrt_stiffness"
    coefficient: float = 0.2
    ratios: tuple[float, ...] = TABLE_A2_DAMPING

    def ratio(self, i: int) -> float:
        """Damping ratio used for mode ``i`` (0-based) under the ``ratios`` model."""
        return float(self.ratios[min(i, len(self.ratios) - 1)])


@dataclass(frozen=True)
class ArmParameters:
    """Physical parameters of a single flexible link on a hub with a tip payload (SI).

    Attributes
    ----------
    length : float
        Link length L0 [m].
    cross_section_area : float
        Link cross-sectional area A0 [m^2] (informational; enters no equation).
    link_mass : float
        Link mass m_b [kg].
    mass_per_length : float
        Mass per unit length rho [kg/m]; used in the beam equation and modal masses.
    hub_inertia : float
        Joint actuator (hub) inertia I0 [kg m^2].
    link_inertia : float
        Link inertia about the joint J0 [kg m^2] (rho L0^3 / 3 for a uniform link).
    payload_mass : float
        Tip payload mass M_L [kg].
    payload_inertia : float
        Payload inertia J_L about its centre [kg m^2].
    flexural_rigidity : float
        EI [N m^2].
    hub_viscous_friction : float
        Viscous hub friction F_h [N m s/rad] (Table A.1's "F_c 0.59 N.m.s").
    coulomb_amplitude : float
        Amplitude C_coul of the sigmoid Coulomb friction [N m].
    coulomb_slope : float
        Slope kappa of the sigmoid [s/rad]: F_c = C_coul (2 / (1 + exp(-kappa w)) - 1).
    damping : DampingSpec
        Structural damping of the deflection modes.
    modes : int
        Number of assumed deflection modes m (1..40).
    kind : {"thesis", "stiffened"}
        Equations of motion: ``"thesis"`` (2.2), (2.8) as printed (the default, for
        reproducing the thesis) or ``"stiffened"`` (foreshortening kept: centrifugal
        stiffening and the link's own centrifugal terms; :mod:`flexhinf.models.stiffened`).
    """

    length: float = 1.2
    cross_section_area: float = 0.000976
    link_mass: float = 1.356
    mass_per_length: float = 1.356 / 1.2
    hub_inertia: float = 0.27
    link_inertia: float = 1.356 * 1.2**2 / 3.0
    payload_mass: float = 0.045
    payload_inertia: float = 0.0
    flexural_rigidity: float = 2.44
    hub_viscous_friction: float = 0.59
    coulomb_amplitude: float = 4.77
    coulomb_slope: float = 15.0
    damping: DampingSpec = field(default_factory=DampingSpec)
    modes: int = 6
    kind: ModelKind = "thesis"

    def __post_init__(self) -> None:
        problems = _scalar_problems(self)
        if problems:
            raise PhysicalParameterError(problems)
        if abs(self.mass_per_length * self.length - self.link_mass) > 1e-6 * self.link_mass:
            warnings.warn(
                f"mass_per_length * length = {self.mass_per_length * self.length:.6g} kg "
                f"differs from link_mass = {self.link_mass:.6g} kg; the dynamics use "
                f"mass_per_length (rho)",
                ParameterConsistencyWarning,
                stacklevel=3,
            )
        j_beam = self.mass_per_length * self.length**3 / 3.0
        if self.link_inertia < j_beam * (1 - 1e-6):
            warnings.warn(
                f"link_inertia = {self.link_inertia:.6g} kg m^2 is below rho L0^3/3 = "
                f"{j_beam:.6g} kg m^2, the inertia of the link's own distributed mass: "
                f"physically inconsistent (the mass matrix is then indefinite for enough modes)",
                ParameterConsistencyWarning,
                stacklevel=3,
            )

    # ------------------------------------------------------------------ helpers
    @property
    def total_inertia(self) -> float:
        """Rigid inertia about the joint, 1/beta = I0 + J0 + J_L + M_L L0^2 [kg m^2] (6.6)."""
        return (self.hub_inertia + self.link_inertia + self.payload_inertia
                + self.payload_mass * self.length**2)

    def with_(self, **changes: Any) -> ArmParameters:
        """Return a copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (TOML-ready sections ``arm``, ``damping``, ``model``)."""
        d = asdict(self)
        damping = d.pop("damping")
        modes = d.pop("modes")
        kind = d.pop("kind")
        if damping["model"] == "sqrt_stiffness":
            damping.pop("ratios")
        else:
            damping.pop("coefficient")
            damping["ratios"] = list(damping["ratios"])
        return {"arm": d, "damping": damping, "model": {"modes": modes, "kind": kind}}


# ---------------------------------------------------------------------- validation
_POSITIVE = ("length", "link_mass", "mass_per_length", "flexural_rigidity")
_NONNEG = ("cross_section_area", "hub_inertia", "link_inertia", "payload_mass",
           "payload_inertia", "hub_viscous_friction", "coulomb_amplitude", "coulomb_slope")


def is_real(v: object) -> bool:
    """A real number (int or float), not a bool (shared by every parameter check)."""
    return isinstance(v, int | float) and not isinstance(v, bool)


def _scalar_problems(p: ArmParameters) -> list[tuple[str, object, str]]:
    probs: list[tuple[str, object, str]] = []
    for name in _POSITIVE + _NONNEG:
        v = getattr(p, name)
        if not is_real(v):
            probs.append((name, v, f"must be a real number, got {type(v).__name__}"))
        elif not math.isfinite(v):
            probs.append((name, v, "must be finite"))
        elif name in _POSITIVE and not v > 0:
            probs.append((name, v, "must be > 0"))
        elif name in _NONNEG and not v >= 0:
            probs.append((name, v, "must be >= 0"))
    if not probs:
        probs.extend(_derived_problems(p))
    if isinstance(p.modes, bool) or not isinstance(p.modes, int):
        probs.append(("modes", p.modes, f"must be an integer in 1..{MAX_MODES}"))
    elif not 1 <= p.modes <= MAX_MODES:
        probs.append(("modes", p.modes, f"must be an integer in 1..{MAX_MODES}"))
    if p.kind not in MODEL_KINDS:
        probs.append(("kind", p.kind, kind_allowed(p.kind)))
    d = p.damping
    if not isinstance(d, DampingSpec):
        probs.append(("damping", d, "must be a DampingSpec"))
        return probs
    if d.model not in ("sqrt_stiffness", "ratios"):
        probs.append(("damping.model", d.model, "must be 'sqrt_stiffness' or 'ratios'"))
    elif d.model == "sqrt_stiffness":
        c = d.coefficient
        if not is_real(c) or not math.isfinite(c) or c < 0:
            probs.append(("damping.coefficient", c, "must be a finite number >= 0"))
    else:
        r = d.ratios
        if not isinstance(r, tuple | list) or len(r) == 0:
            probs.append(("damping.ratios", r, "must be a non-empty list of numbers in [0, 1)"))
        else:
            for i, z in enumerate(r):
                if not is_real(z) or not math.isfinite(z) or not 0 <= z < 1:
                    probs.append((f"damping.ratios[{i}]", z, "must be a number in [0, 1)"))
    return probs


def _derived(fn: Any) -> float:
    """``fn()`` as a float; NaN where it overflows, underflows into a division by 0, or is
    not a real number."""
    try:
        v = float(fn())
    except (OverflowError, ZeroDivisionError, ValueError, TypeError):
        return math.nan
    return v


#: quantities the models divide by or scale with: (name, function, which inputs set it)
_DERIVED: tuple[tuple[str, Any, str], ...] = (
    ("rho L0", lambda p: p.mass_per_length * p.length, "length"),
    ("rho L0^3", lambda p: p.mass_per_length * p.length**3, "length"),
    ("rho L0^4", lambda p: p.mass_per_length * p.length**4, "length"),
    ("EI / L0^3", lambda p: p.flexural_rigidity / p.length**3, "flexural_rigidity"),
    ("EI / (rho L0^4)",
     lambda p: p.flexural_rigidity / (p.mass_per_length * p.length**4), "flexural_rigidity"),
    ("M_L / (rho L0)", lambda p: 1.0 + p.payload_mass / (p.mass_per_length * p.length),
     "payload_mass"),
    ("J_L / (rho L0^3)", lambda p: 1.0 + p.payload_inertia / (p.mass_per_length * p.length**3),
     "payload_inertia"),
    ("total inertia I0 + J0 + J_L + M_L L0^2", lambda p: p.total_inertia, "length"),
)


def _derived_problems(p: ArmParameters) -> list[tuple[str, object, str]]:
    """Derived quantities must be positive normal floats (no overflow / underflow): catches
    e.g. ``length = 1e-300`` (rho L0^3 underflows to 0, dividing by zero in the modes) and
    ``length = 1e300`` (L0^3 overflows)."""
    out: list[tuple[str, object, str]] = []
    for label, fn, key in _DERIVED:
        v = _derived(lambda fn=fn: fn(p))
        if not (math.isfinite(v) and v >= sys.float_info.min):
            out.append((key, getattr(p, key),
                        f"the derived quantity {label} = {v:.3g} is not a positive finite "
                        f"number (overflow / underflow); give SI values of a physically "
                        f"meaningful size (length in m, masses in kg, EI in N m^2)"))
            break
    return out


# ------------------------------------------------------------------------- presets
def _printed() -> ArmParameters:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParameterConsistencyWarning)
        return ArmParameters(mass_per_length=1.0, link_inertia=0.109, payload_inertia=0.00852)


PRESETS: dict[str, str] = {
    "default": "consistent reading of Tables A.1/A.2 (rho = m_b/L0, J0 = rho L0^3/3, J_L = 0)",
    "table-a1-printed": "Table A.1 exactly as printed (rho = 1, J0 = 0.109, J_L = 0.00852); "
                        "inconsistent: its mass matrix is indefinite",
    "clamped-free": "default link without payload (M_L = J_L = 0): clamped-free modes (2.7)",
}


def preset(name: str) -> ArmParameters:
    """Return a named parameter set (see :data:`PRESETS`)."""
    if name == "default":
        return ArmParameters()
    if name == "table-a1-printed":
        return _printed()
    if name == "clamped-free":
        return ArmParameters(payload_mass=0.0, payload_inertia=0.0)
    raise ConfigError(
        f"unknown preset {name!r}; available: {', '.join(sorted(PRESETS))}"
        + did_you_mean(name, PRESETS)
    )


# ----------------------------------------------------------------------- TOML / dict
_ARM_KEYS = ("length", "cross_section_area", "link_mass", "mass_per_length", "hub_inertia",
             "link_inertia", "payload_mass", "payload_inertia", "flexural_rigidity",
             "hub_viscous_friction", "coulomb_amplitude", "coulomb_slope")
_DAMPING_KEYS = ("model", "coefficient", "ratios")
_MODEL_KEYS = ("modes", "kind")
_SECTIONS = {"arm": _ARM_KEYS, "damping": _DAMPING_KEYS, "model": _MODEL_KEYS}
#: the ``[[sensor]]`` array of tables (thesis Ch. 8): read by :func:`read_toml` and
#: :func:`flexhinf.models.sensors.sensors_from_config`; :func:`from_mapping` only checks that
#: it is an array of tables
SENSOR_SECTION = "sensor"


def kind_allowed(kind: object) -> str:
    """What a model ``kind`` may be, with a did-you-mean hint for ``kind``."""
    hint = did_you_mean(kind, MODEL_KINDS) if isinstance(kind, str) else ""
    return "must be one of " + ", ".join(repr(k) for k in MODEL_KINDS) + hint


def did_you_mean(key: str, options: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``options`` to a mistyped key, or ""."""
    m = difflib.get_close_matches(key, list(options), n=1, cutoff=0.6)
    return f" (did you mean {m[0]!r}?)" if m else ""


def from_mapping(data: Mapping[str, Any], *, base: ArmParameters | None = None) -> ArmParameters:
    """Build parameters from a mapping with sections ``arm``, ``damping``, ``model``.

    Missing keys take their value from ``base`` (the default arm when ``None``), with
    the over-determination rules of the module docstring.  All problems (unknown
    sections or keys, wrong types, non-physical values) are gathered and raised as one
    :class:`PhysicalParameterError`.
    """
    base = base or ArmParameters()
    probs: list[tuple[str, object, str]] = []
    if not isinstance(data, Mapping):
        raise ConfigError(f"configuration must be a table/mapping, got {type(data).__name__}")
    for sec, val in data.items():
        if sec == SENSOR_SECTION:  # [[sensor]] tables: parsed by flexhinf.models.sensors
            if not isinstance(val, list) or not all(isinstance(v, Mapping | str) for v in val):
                probs.append((sec, "<section>", "must be an array of tables ([[sensor]])"))
            continue
        if sec not in _SECTIONS:
            probs.append((sec, "<section>", "unknown section; allowed: "
                          + ", ".join((*_SECTIONS, SENSOR_SECTION))
                          + did_you_mean(sec, (*_SECTIONS, SENSOR_SECTION))))
            continue
        if not isinstance(val, Mapping):
            probs.append((sec, val, "must be a table"))
            continue
        for key in val:
            if key not in _SECTIONS[sec]:
                probs.append((f"{sec}.{key}", val[key], "unknown key"
                              + did_you_mean(key, _SECTIONS[sec])))
    arm = dict(data.get("arm", {})) if isinstance(data.get("arm", {}), Mapping) else {}
    damp = dict(data.get("damping", {})) if isinstance(data.get("damping", {}), Mapping) else {}
    model = dict(data.get("model", {})) if isinstance(data.get("model", {}), Mapping) else {}

    values: dict[str, Any] = {}
    for key in _ARM_KEYS:
        if key in arm:
            v = arm[key]
            if not is_real(v):
                probs.append((f"arm.{key}", v, f"must be a real number, got {type(v).__name__}"))
            else:
                values[key] = float(v)
    # over-determined: link_mass / length / mass_per_length
    length = values.get("length", base.length)
    if "link_mass" in values or "length" in values or "mass_per_length" in values:
        if "link_mass" in values:
            rho = _derived(lambda: values["link_mass"] / length) if length > 0 else math.nan
            if "mass_per_length" in values and length > 0 and math.isfinite(rho):
                given = values["mass_per_length"]
                if abs(given - rho) > 1e-6 * abs(rho):
                    warnings.warn(
                        f"arm.mass_per_length = {given:.6g} kg/m disagrees with link_mass / "
                        f"length = {rho:.6g} kg/m; link_mass wins (rho = {rho:.6g} kg/m)",
                        ParameterConsistencyWarning, stacklevel=2)
            values["mass_per_length"] = rho
        elif "mass_per_length" in values:
            values["link_mass"] = _derived(lambda: values["mass_per_length"] * length)
        else:  # only length changed: keep rho of the base, rescale m_b
            values["mass_per_length"] = base.mass_per_length
            values["link_mass"] = _derived(lambda: base.mass_per_length * length)
    rho = values.get("mass_per_length", base.mass_per_length)
    if "link_inertia" not in values:
        j_default = _derived(lambda: rho * length**3 / 3.0)
        if math.isfinite(j_default):  # else the derived-quantity check names the length
            values["link_inertia"] = j_default
    elif math.isfinite(rho) and length > 0:
        j_beam = _derived(lambda: rho * length**3 / 3.0)
        if math.isfinite(j_beam) and abs(values["link_inertia"] - j_beam) > 1e-6 * j_beam:
            warnings.warn(
                f"arm.link_inertia = {values['link_inertia']:.6g} kg m^2 differs from "
                f"rho L0^3/3 = {j_beam:.6g} kg m^2; the given value is used",
                ParameterConsistencyWarning, stacklevel=2)

    damping = base.damping
    if damp:
        dm = damp.get("model", "ratios" if "ratios" in damp else damping.model)
        if dm not in ("sqrt_stiffness", "ratios"):
            probs.append(("damping.model", dm, "must be 'sqrt_stiffness' or 'ratios'"
                          + (did_you_mean(dm, ("sqrt_stiffness", "ratios"))
                             if isinstance(dm, str) else "")))
        else:
            coef = damp.get("coefficient", damping.coefficient)
            ratios = damp.get("ratios", damping.ratios)
            if not is_real(coef):
                probs.append(("damping.coefficient", coef, "must be a real number"))
                coef = damping.coefficient
            if not isinstance(ratios, list | tuple) or not all(is_real(r) for r in ratios):
                probs.append(("damping.ratios", ratios, "must be a list of numbers"))
                ratios = damping.ratios
            damping = DampingSpec(model=dm, coefficient=float(coef),
                                  ratios=tuple(float(r) for r in ratios))
    modes = model.get("modes", base.modes)
    if isinstance(modes, bool) or not isinstance(modes, int):
        probs.append(("model.modes", modes, f"must be an integer in 1..{MAX_MODES}"))
        modes = base.modes
    kind = model.get("kind", base.kind)
    if kind not in MODEL_KINDS:
        probs.append(("model.kind", kind, kind_allowed(kind)))
        kind = base.kind

    if probs:
        # add the value-range problems of what could be parsed, then raise once
        try:
            _build(base, values, damping, modes, kind)
        except PhysicalParameterError as exc:
            probs.extend(_prefix(exc.problems))
        raise PhysicalParameterError(probs)
    try:
        return _build(base, values, damping, modes, kind)
    except PhysicalParameterError as exc:
        raise PhysicalParameterError(_prefix(exc.problems)) from None


def _prefix(problems: list[tuple[str, object, str]]) -> list[tuple[str, object, str]]:
    out = []
    for k, v, a in problems:
        if k in _ARM_KEYS:
            k = f"arm.{k}"
        elif k in ("modes", "kind"):
            k = f"model.{k}"
        out.append((k, v, a))
    return out


def _build(base: ArmParameters, values: dict[str, Any], damping: DampingSpec,
           modes: int, kind: ModelKind) -> ArmParameters:
    with warnings.catch_warnings():
        # consistency of rho / J0 was handled (and warned about) by from_mapping
        warnings.simplefilter("ignore", ParameterConsistencyWarning)
        return replace(base, **values, damping=damping, modes=modes, kind=kind)


def load_config(path: str | Path, *, base: ArmParameters | None = None) -> ArmParameters:
    """Read a TOML configuration file (sections ``[arm]``, ``[damping]``, ``[model]``; the
    ``[[sensor]]`` tables are read by :func:`flexhinf.models.sensors.load_sensors`)."""
    return from_mapping(read_toml(path), base=base)


def read_toml(path: str | Path) -> dict[str, Any]:
    """The TOML file as data (size-limited, UTF-8; errors as :class:`ConfigError`)."""
    p = Path(path)
    try:
        if p.is_dir():
            raise ConfigError(f"cannot read config file {str(p)!r}: it is a directory")
        if p.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"config file {str(p)!r} is larger than {MAX_CONFIG_BYTES} bytes")
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read config file {str(p)!r}: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not a UTF-8 text file (byte {raw[exc.start]:#04x} at offset "
                          f"{exc.start}); a TOML configuration must be UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{p}: invalid TOML: arrays or tables nested too deeply") from None
    return data


def to_toml(params: ArmParameters) -> str:
    """Full configuration as TOML text, with units in comments."""
    units = {
        "length": "m", "cross_section_area": "m^2", "link_mass": "kg",
        "mass_per_length": "kg/m (link_mass / length wins if both are given)",
        "hub_inertia": "kg m^2", "link_inertia": "kg m^2 (default rho L0^3 / 3)",
        "payload_mass": "kg", "payload_inertia": "kg m^2", "flexural_rigidity": "N m^2",
        "hub_viscous_friction": "N m s/rad", "coulomb_amplitude": "N m",
        "coulomb_slope": "s/rad",
    }
    d = params.to_dict()
    lines = ["# flexhinf arm configuration (SI units). Thesis Table A.1/A.2, consistent reading:",
             "# see docs/parameters.md.", "", "[arm]"]
    for k, v in d["arm"].items():
        lines.append(f"{k} = {toml_value(v)}  # {units[k]}")
    lines += ["", "[damping]",
              "# model = \"sqrt_stiffness\" (f_si = coefficient * sqrt(k_i), Ch. 2) or",
              "# model = \"ratios\" (clamped-mode damping ratios, e.g. Table A.2)"]
    for k, v in d["damping"].items():
        lines.append(f"{k} = {toml_value(v)}")
    lines += ["", "[model]", f"modes = {d['model']['modes']}  # number of deflection modes (1..40)",
              f"kind = {toml_value(d['model']['kind'])}  # \"thesis\" (2.2) or \"stiffened\" "
              "(centrifugal stiffening, docs/models.md)", ""]
    return "\n".join(lines)


def toml_value(v: Any) -> str:
    """A value as TOML text (floats keep a decimal point; strings quoted; lists)."""
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        t = f"{v:.15g}"
        return t if any(c in t for c in ".eEn") else t + ".0"
    return str(v)
