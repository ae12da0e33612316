"""Parameters of a planar n-link flexible arm: links, payload, presets and TOML I/O.

A configuration file has one ``[[link]]`` table per link (base to tip), an optional
``[payload]`` table, an optional ``[damping]`` table (the single-link rules of
:class:`flexhinf.params.DampingSpec`, applied to every link) and an optional ``[model]``
table with ``modes`` (a list, one entry per link; it must agree with per-link ``modes``) and
``stiffening`` (a boolean, default false: the geometric (centrifugal) stiffening of every link,
docs/multilink.md)::

    [[link]]
    length = 0.5              # m
    mass_per_length = 0.2     # kg/m (or link_mass = 0.1, kg)
    flexural_rigidity = 1.0   # N m^2
    hub_inertia = 0.1         # kg m^2, actuator rotor of this link's joint
    hub_mass = 0.0            # kg, mass of this link's joint (at the tip of the previous link)
    modes = 2
    hub_viscous_friction = 0.0
    coulomb_amplitude = 0.0
    coulomb_slope = 15.0

    [payload]
    mass = 0.1
    inertia = 0.0005

Only whitelisted keys are accepted; every problem of one file is gathered and raised once
(:class:`~flexhinf.exceptions.PhysicalParameterError` for values,
:class:`~flexhinf.exceptions.ConfigError` for structure).  Data never runs code: TOML is
parsed with :mod:`tomllib` and only numbers / lists are read.

The preset ``"de-luca-siciliano-1991"`` is the two-link example of A. De Luca and
B. Siciliano, "Closed-form dynamic model of planar multilink lightweight robots", IEEE
Trans. Systems, Man, and Cybernetics 21(4):826-839, 1991 (Sec. V): l1 = l2 = 0.5 m,
rho1 = rho2 = 0.2 kg/m, (EI)1 = (EI)2 = 1 N m^2, J_h1 = J_h2 = 0.1 kg m^2, m_h2 = 1 kg,
M_p = 0.1 kg, J_p = 0.0005 kg m^2, two clamped-mass modes per link, no friction or damping.
The paper's clamped-mass eigenfrequencies are 0.48, 1.80 Hz (link 1) and 2.18, 15.91 Hz
(link 2); ``tests/models/test_multilink.py`` reproduces them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, PhysicalParameterError
from ..params import MAX_MODES, DampingSpec, did_you_mean, is_real, read_toml, toml_value

#: keys of a ``[[link]]`` table
LINK_KEYS = ("length", "mass_per_length", "link_mass", "flexural_rigidity", "hub_inertia",
             "hub_mass", "modes", "hub_viscous_friction", "coulomb_amplitude", "coulomb_slope")
PAYLOAD_KEYS = ("mass", "inertia")
DAMPING_KEYS = ("model", "coefficient", "ratios")
MODEL_KEYS = ("modes", "stiffening")
SECTIONS = ("link", "payload", "damping", "model")
MAX_LINKS = 8


@dataclass(frozen=True)
class LinkSpec:
    """One flexible link and the joint (hub) at its base (SI units).

    Attributes
    ----------
    length : float
        Link length L_i [m] (> 0).
    mass_per_length : float
        rho_i [kg/m] (> 0); uniform link.
    flexural_rigidity : float
        (EI)_i [N m^2] (> 0).
    hub_inertia : float
        Rotor inertia of joint i's actuator, turning with link i's base frame [kg m^2].
    hub_mass : float
        Mass of joint i, a point mass at the tip of link i-1 [kg] (no effect for i = 1,
        whose joint is fixed at the origin).
    modes : int
        Number of assumed (clamped-mass) modes of this link (1..40).
    hub_viscous_friction, coulomb_amplitude, coulomb_slope : float
        Joint friction F_h theta_i' + C tanh(kappa theta_i' / 2) (the single-link model's
        sigmoid, :mod:`flexhinf.models.arm`) on the relative joint rate.
    """

    length: float = 0.5
    mass_per_length: float = 0.2
    flexural_rigidity: float = 1.0
    hub_inertia: float = 0.1
    hub_mass: float = 0.0
    modes: int = 2
    hub_viscous_friction: float = 0.0
    coulomb_amplitude: float = 0.0
    coulomb_slope: float = 15.0

    @property
    def mass(self) -> float:
        """Link mass rho_i L_i [kg]."""
        return self.mass_per_length * self.length


@dataclass(frozen=True)
class MultiLinkParameters:
    """A planar n-link flexible arm (horizontal plane: no gravity, as thesis (2.2), F_g = 0).

    Attributes
    ----------
    links : tuple of LinkSpec
        Links from the base to the tip (1..8).
    payload_mass, payload_inertia : float
        Tip payload M_p [kg] and its inertia about its centre J_p [kg m^2].
    damping : DampingSpec
        Structural damping rule of every link's modes (f_s = coefficient sqrt(k) or
        clamped-mode damping ratios), as for the single link.
    stiffening : bool
        Whether the model includes the geometric (centrifugal) stiffening of every link
        (docs/multilink.md, "Geometric stiffening"); default False.
    """

    links: tuple[LinkSpec, ...] = ()
    payload_mass: float = 0.0
    payload_inertia: float = 0.0
    damping: DampingSpec = field(default_factory=lambda: DampingSpec(coefficient=0.0))
    stiffening: bool = False

    def __post_init__(self) -> None:
        problems = _problems(self)
        if problems:
            raise PhysicalParameterError(problems)

    @property
    def n_links(self) -> int:
        """Number of links."""
        return len(self.links)

    @property
    def modes(self) -> tuple[int, ...]:
        """Modes per link."""
        return tuple(lk.modes for lk in self.links)

    def with_modes(self, modes: tuple[int, ...] | list[int]) -> MultiLinkParameters:
        """Copy with another number of modes per link (one entry per link)."""
        modes = tuple(modes)
        if len(modes) != self.n_links:
            raise PhysicalParameterError([(
                "modes", list(modes),
                f"needs one entry per link ({self.n_links} link(s)), got {len(modes)}")])
        links = tuple(_replace(lk, modes=m) for lk, m in zip(self.links, modes, strict=True))
        return MultiLinkParameters(links=links, payload_mass=self.payload_mass,
                                   payload_inertia=self.payload_inertia, damping=self.damping,
                                   stiffening=self.stiffening)

    def to_toml(self) -> str:
        """Full configuration as TOML text (readable by :func:`load_multilink_config`)."""
        lines = ["# flexhinf planar multi-link arm (SI units); docs/multilink.md", ""]
        for lk in self.links:
            lines.append("[[link]]")
            for k in LINK_KEYS:
                if k == "link_mass":
                    continue
                lines.append(f"{k} = {toml_value(getattr(lk, k))}")
            lines.append("")
        lines += ["[payload]", f"mass = {toml_value(self.payload_mass)}",
                  f"inertia = {toml_value(self.payload_inertia)}", "", "[damping]",
                  f"model = \"{self.damping.model}\""]
        if self.damping.model == "sqrt_stiffness":
            lines.append(f"coefficient = {toml_value(self.damping.coefficient)}")
        else:
            lines.append("ratios = [" + ", ".join(toml_value(r) for r in self.damping.ratios) + "]")
        if self.stiffening:
            lines += ["", "[model]", "stiffening = true"]
        return "\n".join(lines) + "\n"


def _replace(lk: LinkSpec, **kw: Any) -> LinkSpec:
    return replace(lk, **kw)


_POSITIVE = ("length", "mass_per_length", "flexural_rigidity")
_NONNEG = ("hub_inertia", "hub_mass", "hub_viscous_friction", "coulomb_amplitude",
           "coulomb_slope")


def _problems(p: MultiLinkParameters) -> list[tuple[str, object, str]]:
    probs: list[tuple[str, object, str]] = []
    if not isinstance(p.links, tuple) or not p.links:
        return [("link", p.links, "at least one [[link]] table (a LinkSpec) is required")]
    if len(p.links) > MAX_LINKS:
        probs.append(("link", len(p.links), f"at most {MAX_LINKS} links"))
    for i, lk in enumerate(p.links):
        if not isinstance(lk, LinkSpec):
            probs.append((f"link[{i}]", lk, "must be a LinkSpec"))
            continue
        for name in _POSITIVE + _NONNEG:
            v = getattr(lk, name)
            key = f"link[{i}].{name}"
            if not is_real(v) or not math.isfinite(v):
                probs.append((key, v, "must be a finite real number"))
            elif name in _POSITIVE and not v > 0:
                probs.append((key, v, "must be > 0"))
            elif name in _NONNEG and not v >= 0:
                probs.append((key, v, "must be >= 0"))
        m = lk.modes
        if isinstance(m, bool) or not isinstance(m, int) or not 1 <= m <= MAX_MODES:
            probs.append((f"link[{i}].modes", m, f"must be an integer in 1..{MAX_MODES}"))
        if not probs and not (1e-6 < lk.length < 1e3 and lk.flexural_rigidity / lk.length**3
                              < 1e15 and lk.mass_per_length * lk.length > 1e-12):
            probs.append((f"link[{i}].length", lk.length,
                          "give SI values of a physically meaningful size (1e-6 < L < 1e3 m, "
                          "link mass > 1e-12 kg, EI / L^3 < 1e15 N/m)"))
    for name in ("payload_mass", "payload_inertia"):
        v = getattr(p, name)
        if not is_real(v) or not math.isfinite(v) or v < 0:
            probs.append((name, v, "must be a finite real number >= 0"))
    if not isinstance(p.stiffening, bool):
        probs.append(("stiffening", p.stiffening, "must be a boolean (True or False)"))
    if not isinstance(p.damping, DampingSpec):
        probs.append(("damping", p.damping, "must be a DampingSpec"))
    return probs


# ----------------------------------------------------------------------------- presets
def de_luca_siciliano_1991() -> MultiLinkParameters:
    """The two-link example of De Luca and Siciliano (1991), Sec. V (see module docstring)."""
    link1 = LinkSpec(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, hub_inertia=0.1,
                     hub_mass=0.0, modes=2)
    link2 = LinkSpec(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, hub_inertia=0.1,
                     hub_mass=1.0, modes=2)
    return MultiLinkParameters(links=(link1, link2), payload_mass=0.1, payload_inertia=0.0005,
                               damping=DampingSpec(coefficient=0.0))


MULTILINK_PRESETS: dict[str, str] = {
    "de-luca-siciliano-1991": "two-link example of De Luca & Siciliano, IEEE SMC 21(4), 1991 "
                              "(no friction, no damping)",
}


def multilink_preset(name: str) -> MultiLinkParameters:
    """A named multi-link parameter set (see :data:`MULTILINK_PRESETS`)."""
    if name == "de-luca-siciliano-1991":
        return de_luca_siciliano_1991()
    raise ConfigError(f"unknown multi-link preset {name!r}; available: "
                      f"{', '.join(sorted(MULTILINK_PRESETS))}"
                      + did_you_mean(name, MULTILINK_PRESETS))


# ----------------------------------------------------------------------------- TOML
def is_multilink_mapping(data: Mapping[str, Any]) -> bool:
    """Whether a parsed configuration describes a multi-link arm (has ``link`` tables)."""
    return isinstance(data, Mapping) and "link" in data


def multilink_from_mapping(data: Mapping[str, Any]) -> MultiLinkParameters:
    """Build :class:`MultiLinkParameters` from a parsed TOML mapping (see module docstring).

    Raises
    ------
    ConfigError
        Not a table, unknown sections, ``[[link]]`` missing or not an array of tables.
    PhysicalParameterError
        Unknown / mistyped keys or non-physical values (all gathered), or numbers of modes
        that disagree between ``[model] modes`` and the links.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"configuration must be a table, got {type(data).__name__}")
    unknown = [k for k in data if k not in SECTIONS]
    if unknown:
        raise ConfigError("unknown section(s) " + ", ".join(
            f"[{k}]" + did_you_mean(k, SECTIONS) for k in unknown)
            + f"; a multi-link configuration has {', '.join(SECTIONS)}")
    raw_links = data.get("link")
    if raw_links is None:
        raise ConfigError("missing [[link]] tables: a multi-link configuration needs one "
                          "[[link]] table per link (base to tip)")
    if not isinstance(raw_links, list) or not raw_links or not all(
            isinstance(t, Mapping) for t in raw_links):
        raise ConfigError("[[link]] must be a non-empty array of tables (write each link as "
                          "a [[link]] table)")
    probs: list[tuple[str, object, str]] = []
    links: list[LinkSpec] = []
    default = LinkSpec()
    for i, t in enumerate(raw_links):
        vals: dict[str, Any] = {}
        for k, v in t.items():
            key = f"link[{i}].{k}"
            if k not in LINK_KEYS:
                probs.append((key, v, "unknown key; allowed: " + ", ".join(LINK_KEYS)
                              + did_you_mean(k, LINK_KEYS)))
            elif k == "modes":
                if isinstance(v, bool) or not isinstance(v, int):
                    probs.append((key, v, f"must be an integer in 1..{MAX_MODES}"))
                else:
                    vals[k] = v
            elif not is_real(v):
                probs.append((key, v, "must be a real number"))
            else:
                vals[k] = float(v)
        if "length" not in vals and "length" not in [p[0].split(".")[-1] for p in probs]:
            probs.append((f"link[{i}].length", None, "is required (m, > 0)"))
        if "flexural_rigidity" not in vals:
            probs.append((f"link[{i}].flexural_rigidity", None, "is required (N m^2, > 0)"))
        if "link_mass" in vals:
            lm = vals.pop("link_mass")
            L = vals.get("length", 0.0)
            if "mass_per_length" in vals and L > 0 and abs(
                    vals["mass_per_length"] * L - lm) > 1e-9 * max(abs(lm), 1e-300):
                probs.append((f"link[{i}].link_mass", lm,
                              f"disagrees with mass_per_length * length = "
                              f"{vals['mass_per_length'] * L:.6g} kg; give one of them"))
            elif L > 0:
                vals["mass_per_length"] = lm / L
        elif "mass_per_length" not in vals:
            probs.append((f"link[{i}].mass_per_length", None,
                          "is required (kg/m), or give link_mass (kg)"))
        links.append(_replace(default, **vals))
    payload = data.get("payload", {})
    pm, pj = 0.0, 0.0
    if not isinstance(payload, Mapping):
        probs.append(("payload", payload, "must be a table"))
    else:
        for k, v in payload.items():
            if k not in PAYLOAD_KEYS:
                probs.append((f"payload.{k}", v, "unknown key; allowed: mass, inertia"
                              + did_you_mean(k, PAYLOAD_KEYS)))
            elif not is_real(v):
                probs.append((f"payload.{k}", v, "must be a real number"))
        pm = payload.get("mass", 0.0) if is_real(payload.get("mass", 0.0)) else 0.0
        pj = payload.get("inertia", 0.0) if is_real(payload.get("inertia", 0.0)) else 0.0
    damping = _damping(data.get("damping", {}), probs)
    model = data.get("model", {})
    stiff = False
    if not isinstance(model, Mapping):
        probs.append(("model", model, "must be a table"))
    else:
        for k, v in model.items():
            if k not in MODEL_KEYS:
                probs.append((f"model.{k}", v, "unknown key; allowed: modes, stiffening"
                              + did_you_mean(k, MODEL_KEYS)))
        stiff = model.get("stiffening", False)
        if not isinstance(stiff, bool):
            probs.append(("model.stiffening", stiff, "must be a boolean (true or false)"))
            stiff = False
        if "modes" in model:
            mm = model["modes"]
            if not isinstance(mm, list) or not all(
                    isinstance(x, int) and not isinstance(x, bool) for x in mm):
                probs.append(("model.modes", mm, "must be a list of integers, one per link"))
            elif len(mm) != len(raw_links):
                probs.append(("model.modes", mm, f"has {len(mm)} entries but there are "
                              f"{len(raw_links)} [[link]] tables: give one per link"))
            else:
                for i, (t, m) in enumerate(zip(raw_links, mm, strict=True)):
                    if "modes" in t and t["modes"] != m:
                        probs.append((f"model.modes[{i}]", m, f"disagrees with "
                                      f"link[{i}].modes = {t['modes']!r}; give one of them"))
                if not probs:
                    links = [_replace(lk, modes=m) for lk, m in zip(links, mm, strict=True)]
    if probs:
        try:
            MultiLinkParameters(links=tuple(links), payload_mass=float(pm),
                                payload_inertia=float(pj), damping=damping)
        except PhysicalParameterError as exc:
            probs.extend(q for q in exc.problems if q[0] not in {p[0] for p in probs})
        raise PhysicalParameterError(probs)
    return MultiLinkParameters(links=tuple(links), payload_mass=float(pm),
                               payload_inertia=float(pj), damping=damping, stiffening=stiff)


def _damping(d: object, probs: list[tuple[str, object, str]]) -> DampingSpec:
    base = DampingSpec(coefficient=0.0)
    if not isinstance(d, Mapping):
        probs.append(("damping", d, "must be a table"))
        return base
    for k, v in d.items():
        if k not in DAMPING_KEYS:
            probs.append((f"damping.{k}", v, "unknown key; allowed: model, coefficient, ratios"
                          + did_you_mean(k, DAMPING_KEYS)))
    if not d:
        return base
    model = d.get("model", "ratios" if "ratios" in d else "sqrt_stiffness")
    if model not in ("sqrt_stiffness", "ratios"):
        probs.append(("damping.model", model, "must be 'sqrt_stiffness' or 'ratios'"))
        return base
    if model == "sqrt_stiffness":
        c = d.get("coefficient", 0.2)
        if not is_real(c) or not math.isfinite(c) or c < 0:
            probs.append(("damping.coefficient", c, "must be a finite number >= 0"))
            return base
        return DampingSpec(model="sqrt_stiffness", coefficient=float(c))
    r = d.get("ratios")
    if not isinstance(r, list) or not r or not all(
            is_real(z) and 0 <= z < 1 for z in r):
        probs.append(("damping.ratios", r, "must be a non-empty list of numbers in [0, 1)"))
        return base
    return DampingSpec(model="ratios", ratios=tuple(float(z) for z in r))


def load_multilink_config(path: str | Path) -> MultiLinkParameters:
    """Read a multi-link TOML configuration (``[[link]]`` tables; module docstring); the
    file is read as :func:`flexhinf.params.read_toml` reads a single-link one."""
    return multilink_from_mapping(read_toml(path))
