r"""One plain-data description of every controller: what a controller file holds and what
the code generators read.

Every controller of the library (linear H-infinity, Theorem 6.3 (6.23), the Ch. 5 / Ch. 7
HJI regulators, a bare HJI solution of a spec) is reduced to

.. math::  z = [s, \eta], \qquad \eta' = F \eta + G s + h(z), \qquad u = p(z),
           \qquad V = q(z),

with ``s`` the measurement vector (first entry ``y - y_ref`` for the set-point regulators),
``eta`` the controller's own states (integrator / internal model / observer state), ``p`` the
control law, ``h`` the polynomial part of the state field (output-feedback controllers only)
and ``q`` (HJI results only) the value function, all polynomials given as
``(exponents (K, n_z), coefficients (K, n_out))``.

Output-feedback controllers (format 2, measurement ``"sensors"``) read the arm's sensors:
``s = y_sensors - r * reference_gain`` (``reference_gain`` is 1 on the angle sensors, L0 on
a tip position in m, 0 on rates), with the sensors stored as their ``[[sensor]]`` tables:

* ``"linear-output"``: the linear H-infinity regulator of
  :func:`flexhinf.linear.measured.measured_regulator`, ``eta = [xi, x_K]``,
  ``eta' = A_c eta + B_c s`` (``F = A_c, G = B_c``), ``u = C_c eta + D_c s`` (degree-1 terms
  of ``p``);
* ``"hji-output"``: the observer-based controller of
  :func:`flexhinf.hji.arm_output_feedback.arm_observer_controller` (Isidori & Astolfi 1992),
  ``eta = [x_hat, x_I]`` (observer state, then the tip-error integrator),
  ``x_hat' = f(x_hat) + g(x_hat) alpha(x_hat) + G(x_hat) (s - h(x_hat))``, ``u = alpha(x_hat)``,
  stored assembled as the polynomial ``h(z)`` (``F = G = 0``) of
  :meth:`flexhinf.hji.output_feedback.ObserverController.polynomials`.

The observer-based controller of an HJI spec with a ``[measurement]`` table
(``flexhinf hji SPEC --measure``, kind ``"hji-spec-output"``, measurement ``"outputs"``)
reads the spec's measured outputs ``y = h2(x) + k21 w`` as they are: ``s = y``
(``reference_gain = 0``: there is no reference), ``eta = xi`` (the observer state, in the
spec's state order), ``xi' = F(xi, y)``, ``u = H(xi)``.

How ``s`` is formed from the arm (``measurement``):

* ``"design"``: the design coordinates (5.3) ``[y, delta, p_theta, p_delta]`` of the design
  arm (nonlinear in the state; the design arm is rebuilt from ``model_params``);
* ``"modal"``: ``s = M x_d`` with ``M = measurement_matrix`` (rows of the modal transform
  (6.7) ``T``) and ``x_d = [theta, delta_1..m_d, theta', delta'_1..m_d]`` the first ``m_d``
  modes of the physical state (2.10);
* ``"state"``: the state of an HJI spec, as it is (``flexhinf hji``);
* ``"sensors"``: the arm's sensors (``sensors``, in order) minus the reference (above);
* ``"outputs"``: the measured outputs of an HJI spec's ``[measurement]`` table, in order.

``model_hash`` identifies the design model (parameters, modes, friction); a controller is
refused on another model unless the caller says so.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._version import __version__
from ..exceptions import ControllerFileError, ControllerTypeError

__all__ = ["FORMAT", "FORMAT_V1", "KINDS", "MEASUREMENTS", "OUTPUT_KINDS", "ControllerData",
           "from_hji_result", "from_measured", "from_observer", "from_regulator", "from_thm63",
           "model_hash", "sensor_tables"]

#: the newest file format (output-feedback controllers); static controllers are still
#: written as format 1 (FORMAT_V1) so that older readers keep reading them
FORMAT = "flexhinf-controller/2"
FORMAT_V1 = "flexhinf-controller/1"
Kind = Literal["linear", "thm63", "hji", "hji-spec", "linear-output", "hji-output",
               "hji-spec-output"]
KINDS: tuple[str, ...] = ("linear", "thm63", "hji", "hji-spec", "linear-output",
                          "hji-output", "hji-spec-output")
OUTPUT_KINDS: tuple[str, ...] = ("linear-output", "hji-output")
MeasurementKind = Literal["design", "modal", "state", "sensors", "outputs"]
MEASUREMENTS: tuple[str, ...] = ("design", "modal", "state", "sensors", "outputs")
#: keys of a stored sensor table (those of ``[[sensor]]``)
SENSOR_KEYS: tuple[str, ...] = ("name", "noise", "unit", "thickness", "location")

UNITS = {"u": "N m (hub torque)", "e, y": "rad (tip angle minus reference)",
         "xi, eta": "rad s (integral of the tip error)"}
UNITS_DESIGN = {**UNITS, "delta_j": "m (assumed-mode amplitude; tip = theta + phi_j(L)/L "
                                    "delta_j rad)",
                "p_theta": "kg m^2/s (generalised momentum (5.3))",
                "p_delta_j": "kg m/s (generalised momentum (5.3))"}
UNITS_MODAL = {**UNITS, "theta_r_dot": "rad/s",
               "delta_j, delta_j_dot": "modal coordinates (6.7) X = T x of the physical state "
                                       "x = [theta (rad), delta (m), theta' (rad/s), delta' "
                                       "(m/s)] (T stored as measurement_matrix)"}


def model_hash(arm: Any) -> str:
    """Short SHA-256 of a design model: its parameters, modes and friction switches.

    Two arms with equal hashes give the same equations of motion (2.2).
    """
    from ..models.arm import ArmModel

    if not isinstance(arm, ArmModel):
        raise ControllerTypeError(f"arm: expected an ArmModel, got {type(arm).__name__}")
    d = {"params": arm.params.with_(modes=arm.m).to_dict(), "friction": bool(arm.friction),
         "link_centrifugal": bool(arm.link_centrifugal)}
    text = json.dumps(d, sort_keys=True, separators=(",", ":"), default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _int2(name: str, a: Any, cols: int) -> NDArray[np.int64]:
    e = np.asarray(a)
    if e.size == 0:
        return np.zeros((0, cols), dtype=np.int64)
    if e.ndim != 2 or e.shape[1] != cols or e.dtype.kind not in "iuf":
        raise ControllerFileError(f"{name}: expected an integer array (K, {cols}), got shape "
                                  f"{e.shape} dtype {e.dtype}")
    if np.any(e != np.round(e)) or np.any(e < 0) or np.any(e > 64):
        raise ControllerFileError(f"{name}: exponents must be integers in 0..64")
    return np.ascontiguousarray(e, dtype=np.int64)


def _float2(name: str, a: Any, shape: tuple[int, int]) -> NDArray[np.float64]:
    c = np.asarray(a, dtype=float) if np.size(a) else np.zeros(shape)
    c = c.reshape(shape) if c.size == shape[0] * shape[1] else c
    if c.shape != shape:
        raise ControllerFileError(f"{name}: expected shape {shape}, got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ControllerFileError(f"{name}: entries must be finite")
    return np.ascontiguousarray(c)


@dataclass(frozen=True, eq=False)
class ControllerData:
    """A controller as plain data (see the module docstring for the normal form).

    Attributes
    ----------
    kind : {"linear", "thm63", "hji", "hji-spec", "linear-output", "hji-output", \
            "hji-spec-output"}
    description : str
        The design model and formulation, in words.
    input_names : tuple of str
        Names of the entries of ``z = [s, eta]`` (length ``n_meas + n_states``).
    control_names : tuple of str
    n_meas, n_states : int
    F, G : ndarray
        ``eta' = F eta + G s``: (n_states, n_states), (n_states, n_meas).
    u_exponents, u_coefficients : ndarray
        ``u = p(z)``: (K, n_z) int64, (K, n_u).
    v_exponents, v_coefficients : ndarray
        ``V = q(z)`` (K_v, n_z), (K_v, 1); empty when the controller has no value function.
    gamma : float
        The design's attenuation level (inf: LQR / HJB).
    order : int
        Degree of the control law.
    measurement : {"design", "modal", "state", "sensors", "outputs"}
    measurement_matrix : ndarray (n_meas, 2 (design_modes + 1))
        ``"modal"`` only (else empty).
    design_modes : int
        Modes of the design arm (0 for a spec).
    design_friction : bool
        Whether the design model contains the Coulomb sigmoid.
    model_params : dict
        ``ArmParameters.to_dict()`` of the design arm (empty for a spec).
    model_hash : str
        :func:`model_hash` of the design arm (for a spec: a hash of the spec's description).
    residuals : dict
        Diagnostics of the design (HJI residual by degree, Sylvester / LMI checks, ...).
    settings : dict
        The options of the design (weights, plant modes, ...).
    units : dict
    version : str
        flexhinf version that wrote it.
    eta_exponents, eta_coefficients : ndarray
        Polynomial part ``h(z)`` of ``eta'`` (K_h, n_z), (K_h, n_states); empty except for
        the observer-based controller (``"hji-output"``).
    reference_gain : ndarray (n_meas,)
        ``s = y - r * reference_gain``; default: 1 on the first entry (y - y_ref).
    sensors : tuple of dict
        ``"sensors"`` measurement only: the sensor tables (keys of ``[[sensor]]``), one per
        entry of s, in order.
    """

    kind: Kind
    description: str
    input_names: tuple[str, ...]
    control_names: tuple[str, ...]
    n_meas: int
    n_states: int
    F: np.ndarray
    G: np.ndarray
    u_exponents: np.ndarray
    u_coefficients: np.ndarray
    v_exponents: np.ndarray
    v_coefficients: np.ndarray
    gamma: float
    order: int
    measurement: MeasurementKind
    measurement_matrix: np.ndarray
    design_modes: int
    design_friction: bool
    model_params: dict = field(default_factory=dict)
    model_hash: str = ""
    residuals: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    units: dict = field(default_factory=lambda: dict(UNITS))
    version: str = __version__
    eta_exponents: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.int64))
    eta_coefficients: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    reference_gain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sensors: tuple[dict, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ControllerFileError(f"kind: must be one of {KINDS}, got {self.kind!r}")
        if self.measurement not in MEASUREMENTS:
            raise ControllerFileError(f"measurement: must be one of {MEASUREMENTS}, got "
                                      f"{self.measurement!r}")
        nm, ne = int(self.n_meas), int(self.n_states)
        if nm < 1 or ne < 0:
            raise ControllerFileError(f"n_meas, n_states: expected >= 1 and >= 0, got {nm}, "
                                      f"{ne}")
        nz = nm + ne
        if len(self.input_names) != nz:
            raise ControllerFileError(
                f"input_names: the state ordering has {len(self.input_names)} names "
                f"{list(self.input_names)} but z = [s, eta] has n_meas + n_states = {nz} "
                f"entries")
        ue = _int2("u_exponents", self.u_exponents, nz)
        nu = len(self.control_names)
        if nu < 1:
            raise ControllerFileError("control_names: at least one control is needed")
        uc = _float2("u_coefficients", self.u_coefficients, (ue.shape[0], nu))
        ve = _int2("v_exponents", self.v_exponents, nz)
        vc = _float2("v_coefficients", self.v_coefficients, (ve.shape[0], 1))
        F = _float2("F", self.F, (ne, ne))
        G = _float2("G", self.G, (ne, nm))
        if self.measurement == "modal":
            nc = 2 * (int(self.design_modes) + 1)
            M = _float2("measurement_matrix", self.measurement_matrix, (nm, nc))
        else:
            M = np.zeros((0, 0))
        he = _int2("eta_exponents", self.eta_exponents, nz)
        hc = _float2("eta_coefficients", self.eta_coefficients, (he.shape[0], ne))
        if he.shape[0] and ne == 0:
            raise ControllerFileError("eta_exponents: a polynomial state field needs "
                                      "n_states >= 1")
        rg = np.asarray(self.reference_gain, dtype=float).reshape(-1)
        if rg.size == 0:
            rg = np.zeros(nm)
            if self.measurement != "outputs":  # a spec's outputs have no reference
                rg[0] = 1.0
        if rg.shape != (nm,) or not np.all(np.isfinite(rg)):
            raise ControllerFileError(f"reference_gain: expected {nm} finite numbers (one per "
                                      f"measurement entry), got {rg.size}")
        sens = self._check_sensors(nm)
        if (self.kind in OUTPUT_KINDS) != (self.measurement == "sensors"):
            raise ControllerFileError(f"kind {self.kind!r} and measurement "
                                      f"{self.measurement!r}: the output-feedback kinds "
                                      f"{OUTPUT_KINDS} go with the 'sensors' measurement only")
        if (self.kind == "hji-spec-output") != (self.measurement == "outputs"):
            raise ControllerFileError(f"kind {self.kind!r} and measurement "
                                      f"{self.measurement!r}: kind 'hji-spec-output' goes with "
                                      f"the 'outputs' measurement only")
        g = float(self.gamma)
        if math.isnan(g) or g <= 0:
            raise ControllerFileError(f"gamma: must be positive (inf allowed), got {g}")
        for name, val in (("u_exponents", ue), ("u_coefficients", uc), ("v_exponents", ve),
                          ("v_coefficients", vc), ("F", F), ("G", G),
                          ("measurement_matrix", M), ("eta_exponents", he),
                          ("eta_coefficients", hc), ("reference_gain", rg)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "sensors", sens)
        object.__setattr__(self, "input_names", tuple(str(s) for s in self.input_names))
        object.__setattr__(self, "control_names", tuple(str(s) for s in self.control_names))

    def _check_sensors(self, nm: int) -> tuple[dict, ...]:
        if self.measurement != "sensors":
            if self.sensors:
                raise ControllerFileError(f"sensors: only the 'sensors' measurement stores "
                                          f"sensor tables, not {self.measurement!r}")
            return ()
        raw = self.sensors
        if not isinstance(raw, list | tuple) or len(raw) != nm:
            raise ControllerFileError(f"sensors: expected {nm} sensor tables (one per "
                                      f"measurement entry), got "
                                      f"{len(raw) if isinstance(raw, list | tuple) else raw!r}")
        out = []
        for k, t in enumerate(raw):
            if not isinstance(t, dict) or set(t) - set(SENSOR_KEYS):
                raise ControllerFileError(f"sensors[{k}]: expected a table with keys among "
                                          f"{SENSOR_KEYS}, got {t!r}")
            out.append({str(a): b for a, b in t.items() if b is not None})
        from ..exceptions import ConfigError
        from ..models.sensors import sensor_set

        try:
            sensor_set([_sensor_table(t) for t in out])
        except ConfigError as exc:
            raise ControllerFileError(f"sensors: {exc}") from None
        return tuple(out)

    @property
    def is_output_feedback(self) -> bool:
        """Whether this is an output-feedback controller of the arm's sensors (format 2)."""
        return self.measurement == "sensors"

    @property
    def has_state_polynomial(self) -> bool:
        """Whether ``eta'`` has a polynomial part ``h(z)``."""
        return self.eta_exponents.shape[0] > 0

    def sensor_set(self) -> Any:
        """The stored sensors as a :class:`~flexhinf.models.sensors.SensorSet`."""
        from ..models.sensors import sensor_set

        if not self.sensors:
            raise ControllerFileError(f"this {self.kind} controller stores no sensors")
        return sensor_set([_sensor_table(t) for t in self.sensors])

    def eta_dot(self, z: ArrayLike) -> NDArray[np.float64]:
        """``eta' = F eta + G s + h(z)`` at points z (n_z,) or (N, n_z) (NumPy reference)."""
        Z = np.asarray(z, dtype=float)
        one = Z.ndim == 1
        Z2 = np.atleast_2d(Z)
        if Z2.shape[1] != self.n_inputs:
            raise ControllerFileError(f"z: expected {self.n_inputs} entries per point, got "
                                      f"{Z2.shape[1]}")
        nm = self.n_meas
        out = Z2[:, :nm] @ self.G.T + Z2[:, nm:] @ self.F.T
        if self.has_state_polynomial:
            out = out + _evaluate(self.eta_exponents, self.eta_coefficients, Z2,
                                  self.n_inputs)
        return out[0] if one else out

    @property
    def n_inputs(self) -> int:
        """Length of z = [s, eta]."""
        return self.n_meas + self.n_states

    @property
    def has_value(self) -> bool:
        """Whether a value function V is included (HJI results)."""
        return self.v_exponents.shape[0] > 0

    def u(self, z: ArrayLike) -> NDArray[np.float64]:
        """Control ``p(z)`` at points z (n_z,) or (N, n_z) (NumPy reference evaluation)."""
        return _evaluate(self.u_exponents, self.u_coefficients, z, self.n_inputs)

    def V(self, z: ArrayLike) -> NDArray[np.float64]:
        """Value function ``q(z)`` (raises if there is none)."""
        if not self.has_value:
            raise ControllerFileError(f"this {self.kind} controller has no value function V")
        return _evaluate(self.v_exponents, self.v_coefficients, z, self.n_inputs)[..., 0]


def _sensor_table(t: dict) -> dict:
    """A stored sensor table as a ``[[sensor]]`` table (the unit without its '/s')."""
    d = dict(t)
    if "unit" in d:
        if d["name"] in ("tip_position", "tip_velocity"):
            d["unit"] = str(d["unit"]).split("/")[0]
        else:
            del d["unit"]
    return d


def _evaluate(E: np.ndarray, C: np.ndarray, z: ArrayLike, n: int) -> NDArray[np.float64]:
    Z = np.asarray(z, dtype=float)
    one = Z.ndim == 1
    Z = np.atleast_2d(Z)
    if Z.shape[1] != n:
        raise ControllerFileError(f"z: expected {n} entries per point, got {Z.shape[1]}")
    out = np.zeros((Z.shape[0], C.shape[1]))
    for k in range(E.shape[0]):
        out += np.prod(Z ** E[k], axis=1)[:, None] * C[k]
    return out[0] if one else out


# ---------------------------------------------------------------------- constructors
def _observer_residuals(oc: Any) -> dict[str, Any]:
    """The residuals of an observer-based controller: those of its state-feedback HJI and
    of its filter equation (with the injection-identity residual)."""
    res = _residuals_hji(oc.state_feedback)
    flt = oc.filter
    res["filter_residual"] = {
        "degrees": [int(d) for d in flt.residual_degrees],
        "relative": [float(v) for v in flt.residual_relative],
        "identity_residual": float(flt.identity_residual)}
    return res


def _residuals_hji(res: Any) -> dict:
    r = getattr(res, "residual", None)
    d: dict = {"status": str(getattr(res, "status", "")),
               "resonance_margin": float(getattr(res, "resonance_margin", math.nan))}
    if r is not None:
        d["hji_residual"] = r.to_dict()
    return d


def from_regulator(reg: Any, *, kind: Kind | None = None, settings: dict | None = None
                   ) -> ControllerData:
    """From a Ch. 5 / Ch. 7 :class:`flexhinf.hji.regulators.Regulator`.

    ``z = reg.coordinates`` (the last entry the integrator); ``kind`` defaults to
    ``"linear"`` for order 1 and ``"hji"`` otherwise.
    """
    from ..hji.regulators import Regulator

    if not isinstance(reg, Regulator):
        raise ControllerTypeError(f"reg: expected a Regulator, got {type(reg).__name__}")
    names = tuple(reg.coordinates)
    nm = len(names) - 1
    F, G1 = reg.internal_model
    G = np.zeros((1, nm))
    G[:, list(reg.error_rows)] = G1
    meas: MeasurementKind
    if reg.measurement_kind == "design":
        meas, M = "design", np.zeros((0, 0))
    else:
        T = reg.extras["modal"].T
        meas, M = "modal", T[list(reg.measurement_rows)]
    if reg.method == "augmented":
        ve, vc = reg.hji.value_map().exponents, reg.hji.value_map().coefficients
    else:  # 5.5.1: V is the plant's, not the regulator's W
        ve, vc = np.zeros((0, len(names)), np.int64), np.zeros((0, 1))
    res = _residuals_hji(reg.hji)
    res["max_re_closed_loop_eig"] = float(np.max(np.real(reg.closed_loop_eigs)))
    res["gamma_opt"] = float(reg.gamma_opt)
    desc = (f"{reg.chapter} regulator ({reg.method}): {reg.hji.convention}; "
            f"{reg.extras['problem'].description}; {reg.notes}")
    return ControllerData(
        kind=kind or ("linear" if reg.order == 1 else "hji"), description=desc,
        input_names=names, control_names=("u",), n_meas=nm, n_states=1, F=F, G=G,
        u_exponents=reg.control.exponents, u_coefficients=reg.control.coefficients,
        v_exponents=ve, v_coefficients=vc, gamma=float(reg.gamma), order=int(reg.order),
        measurement=meas, measurement_matrix=M, design_modes=reg.arm.m,
        design_friction=bool(reg.arm.friction), model_params=reg.arm.params.to_dict(),
        model_hash=model_hash(reg.arm), residuals=res, settings=dict(settings or {}),
        units=dict(UNITS_DESIGN if meas == "design" else UNITS_MODAL))


def from_thm63(result: Any, arm: Any, split: Any, *, settings: dict | None = None
               ) -> ControllerData:
    """From a Theorem 6.3 :class:`flexhinf.linear.regulator.RegulatorResult` (6.23).

    The controller reads ``e = x - x_ref``, x the plant part (first ``split.n_x`` rows) of
    the modal coordinates (6.7) of ``arm``; ``u = Cc xi + Dc e``, ``xi' = Ac xi + Bc e``.
    """
    from ..linear.regulator import RegulatorResult

    if not isinstance(result, RegulatorResult):
        raise ControllerTypeError(f"result: expected a RegulatorResult, got "
                                  f"{type(result).__name__}")
    from ..models.modal import modal_model

    ss = result.controller
    Ac, Bc, Cc, Dc = (np.asarray(getattr(ss, k), dtype=float) for k in "ABCD")
    nx, q = Bc.shape[1], Ac.shape[0]
    mm = modal_model(arm)
    M = mm.T[:nx]
    base = ["e", "theta_r_dot"] + [f"{p}_{j}{d}" for j in range(1, nx // 2)
                                   for p, d in (("delta", ""), ("delta", "_dot"))]
    names = tuple(base[:nx]) + tuple(f"xi_{k + 1}" for k in range(q))
    E = np.vstack([np.eye(nx + q, dtype=np.int64)])
    C = np.concatenate([Dc[0], Cc[0]])[:, None]
    res = {"status": result.status, "sylvester_residual": float(result.sylvester_residual),
           "lmi_max_eig": float(result.lmi_max_eig), "lmi_status": result.lmi_status,
           "riccati": str(result.riccati.message),
           "max_re_design_pole": float(np.max(np.real(result.design_poles)))}
    desc = (f"Theorem 6.3 robust regulator (6.23) on the modal model (6.7) of the "
            f"{arm.m}-mode arm (linear; Coulomb friction "
            f"{'linearised as C kappa/2' if arm.friction else 'not modelled'}); plant = modes "
            f"1..{nx // 2 - 1} ({nx} states), internal model of order {q}; {result.message}")
    return ControllerData(
        kind="thm63", description=desc, input_names=names, control_names=("u",), n_meas=nx,
        n_states=q, F=Ac, G=Bc, u_exponents=E, u_coefficients=C,
        v_exponents=np.zeros((0, nx + q), np.int64), v_coefficients=np.zeros((0, 1)),
        gamma=float(result.gamma), order=1, measurement="modal", measurement_matrix=M,
        design_modes=arm.m, design_friction=bool(arm.friction),
        model_params=arm.params.to_dict(), model_hash=model_hash(arm), residuals=res,
        settings=dict(settings or {}), units=dict(UNITS_MODAL))


def from_hji_result(res: Any, *, description: str = "", settings: dict | None = None
                    ) -> ControllerData:
    """From an :class:`flexhinf.hji.solver.HJIResult` of a spec: ``u*(x)`` and ``V(x)``
    with ``x`` in the spec's state order, controls in the order of its ``controls``."""
    from ..hji.solver import HJIResult

    if not isinstance(res, HJIResult):
        raise ControllerTypeError(f"res: expected an HJIResult, got {type(res).__name__}")
    cm, vm = res.control_map(), res.value_map()
    n = len(res.state_names)
    desc = description or f"HJI solution ({res.convention})"
    return ControllerData(
        kind="hji-spec", description=desc, input_names=tuple(res.state_names),
        control_names=tuple(res.control_names), n_meas=n, n_states=0, F=np.zeros((0, 0)),
        G=np.zeros((0, n)), u_exponents=cm.exponents, u_coefficients=cm.coefficients,
        v_exponents=vm.exponents, v_coefficients=vm.coefficients, gamma=float(res.gamma),
        order=int(res.order), measurement="state", measurement_matrix=np.zeros((0, 0)),
        design_modes=0, design_friction=False,
        model_hash=hashlib.sha256(desc.encode()).hexdigest()[:16],
        residuals=_residuals_hji(res), settings=dict(settings or {}),
        units={"x, u, V": "as in the spec"})


# ------------------------------------------------------------ output feedback (format 2)
def sensor_tables(sensors: Any) -> tuple[dict, ...]:
    """The ``[[sensor]]`` tables of a :class:`~flexhinf.models.sensors.SensorSet`, in order
    (``None`` options left out)."""
    out = []
    for s in sensors.sensors:
        d: dict[str, Any] = {"name": s.name, "noise": float(s.noise), "unit": s.unit}
        if s.thickness is not None:
            d["thickness"] = float(s.thickness)
        if s.location is not None:
            d["location"] = float(s.location)
        out.append(d)
    return tuple(out)


def _sensor_input_names(sensors: Any, gain: np.ndarray) -> list[str]:
    return [f"{n}-r" if g != 0 else n for n, g in zip(sensors.names, gain, strict=True)]


def from_measured(reg: Any, *, settings: dict | None = None) -> ControllerData:
    """From a linear output-feedback regulator
    (:func:`flexhinf.linear.measured.measured_regulator`, two-Riccati synthesis).

    ``z = [s, eta]`` with ``s = y_sensors - r e_ref`` and ``eta = [xi, x_K]``;
    ``eta' = A eta + B s`` (F, G), ``u = C eta + D s`` (the degree-1 terms of p).
    """
    from ..linear.measured import MeasuredRegulator

    if not isinstance(reg, MeasuredRegulator):
        raise ControllerTypeError(f"reg: expected a MeasuredRegulator, got "
                                  f"{type(reg).__name__}")
    A, B, C, D = (np.asarray(a, dtype=float) for a in (reg.A, reg.B, reg.C, reg.D))
    ne, p = B.shape
    names = (tuple(_sensor_input_names(reg.sensors, reg.e_ref)) + ("xi",)
             + tuple(f"x_K{k + 1}" for k in range(ne - 1)))
    syn = reg.synthesis
    arm = reg.design_arm
    res = {"status": str(getattr(syn, "status", "")), "gamma_opt": float(syn.gamma_opt),
           "closed_loop_norm": float(syn.closed_loop_norm),
           "spectral_radius": float(syn.spectral_radius),
           "max_re_closed_loop_eig": float(np.max(np.real(syn.closed_loop_eigs)))}
    desc = (f"linear H-infinity output-feedback regulator (two-Riccati, Ch. 8) on the "
            f"{arm.m}-mode arm linearised at the origin (2.10) "
            f"{'with' if arm.friction else 'without'} Coulomb friction, tip-error "
            f"integrator xi, sensors {', '.join(reg.sensors.labels)}")
    units = {**UNITS, "s": "sensor units (" + ", ".join(reg.sensors.labels) + ") minus "
             "r * reference_gain", "x_K": "controller states (no physical unit)"}
    return ControllerData(
        kind="linear-output", description=desc, input_names=names, control_names=("u",),
        n_meas=p, n_states=ne, F=A, G=B, u_exponents=np.eye(p + ne, dtype=np.int64),
        u_coefficients=np.concatenate([D[0], C[0]])[:, None],
        v_exponents=np.zeros((0, p + ne), np.int64), v_coefficients=np.zeros((0, 1)),
        gamma=float(syn.gamma), order=1, measurement="sensors",
        measurement_matrix=np.zeros((0, 0)), design_modes=arm.m,
        design_friction=bool(arm.friction), model_params=arm.params.to_dict(),
        model_hash=model_hash(arm), residuals=res,
        settings={**dict(reg.settings), **dict(settings or {})}, units=units,
        reference_gain=np.asarray(reg.e_ref, dtype=float),
        sensors=sensor_tables(reg.sensors))


def from_observer(design: Any, *, settings: dict | None = None, description: str = ""
                  ) -> ControllerData:
    """From an observer-based controller (Isidori & Astolfi 1992): of the arm
    (:func:`flexhinf.hji.arm_output_feedback.arm_observer_controller` /
    ``ch5_observer_controller``, kind ``"hji-output"``) or of an HJI spec
    (:func:`flexhinf.hji.output_feedback.design_observer_controller`, kind
    ``"hji-spec-output"``, see :func:`_from_spec_observer`; ``description`` names the spec).

    The controller the simulator runs (:attr:`ArmObserverDesign.simulator_controller`, with
    the tip-error integrator when there is one) is stored as ``eta' = h([s, eta])``,
    ``u = p([s, eta])`` (``p`` independent of s), ``eta`` its states (observer state
    x_hat, then the integrator), ``s = y_sensors - r * reference_gain``.
    """
    from ..hji.arm_output_feedback import ArmObserverDesign
    from ..hji.output_feedback import ObserverController

    if isinstance(design, ObserverController):
        return _from_spec_observer(design, description=description, settings=settings)
    if not isinstance(design, ArmObserverDesign):
        raise ControllerTypeError(f"design: expected an ArmObserverDesign (arm design) or an "
                                  f"ObserverController (HJI spec design), got "
                                  f"{type(design).__name__}")
    Fe, Fc, He, Hc = design.simulator_controller.polynomials()
    ne = Fc.shape[1]
    ny = Fe.shape[1] - ne
    sens: Any = design.sensors
    if ny != len(sens):
        raise ControllerTypeError(f"design: the controller reads {ny} outputs, the design "
                                  f"has {len(sens)} sensors")
    eta_e = np.c_[Fe[:, ne:], Fe[:, :ne]]
    u_e = np.c_[np.zeros((He.shape[0], ny), np.int64), He]
    oc = design.controller
    gain = np.array(design.reference_gain, dtype=float)
    # the rigid-shift rows C[:, 0] in modal coordinates: exactly 0 on rate sensors, but
    # computed through T^-1 with round-off (~1e-16); those entries are set to 0
    gain[np.abs(gain) <= 1e-12 * max(1.0, float(np.max(np.abs(gain), initial=0.0)))] = 0.0
    xnames = [f"xhat_{n}" for n in oc.state_names]
    xnames += [f"x_I{k + 1}" if k else "x_I" for k in range(ne - len(xnames))]
    names = tuple(_sensor_input_names(sens, gain)) + tuple(xnames)
    res = _observer_residuals(oc)
    res.update(observer_status=str(oc.status), coupling_ratio=float(oc.coupling.ratio),
               gamma_opt=float(design.gamma_opt), message=str(oc.message))
    arm = design.arm
    desc = (f"observer-based nonlinear H-infinity controller (Isidori & Astolfi 1992, Ch. 8) "
            f"of order {oc.order} on the {arm.m}-mode arm "
            f"{'with' if arm.friction else 'without'} Coulomb friction in "
            f"{design.coordinates} error coordinates"
            f"{', tip-error integrator' if design.integral is not None else ''}; "
            f"{design.problem.description}")
    units = {**UNITS, "s": "sensor units (" + ", ".join(sens.labels) + ") minus r * "
             "reference_gain", "xhat": f"{design.coordinates} error coordinates (estimate)"}
    return ControllerData(
        kind="hji-output", description=desc, input_names=names, control_names=("u",),
        n_meas=ny, n_states=ne, F=np.zeros((ne, ne)), G=np.zeros((ne, ny)), u_exponents=u_e,
        u_coefficients=Hc, v_exponents=np.zeros((0, ny + ne), np.int64),
        v_coefficients=np.zeros((0, 1)), gamma=float(oc.gamma), order=int(oc.order),
        measurement="sensors", measurement_matrix=np.zeros((0, 0)), design_modes=arm.m,
        design_friction=bool(arm.friction), model_params=arm.params.to_dict(),
        model_hash=model_hash(arm), residuals=res, settings=dict(settings or {}),
        units=units, eta_exponents=eta_e, eta_coefficients=Fc, reference_gain=gain,
        sensors=sensor_tables(sens))


def _from_spec_observer(oc: Any, *, description: str = "", settings: dict | None = None
                        ) -> ControllerData:
    """The observer-based controller of an HJI spec (``flexhinf hji SPEC --measure``).

    ``z = [y, xi]``: the measured outputs of the ``[measurement]`` table, then the observer
    state ``xi`` (spec state order); ``xi' = F(xi, y)`` stored as the polynomial ``h(z)``
    (``F = G = 0``), ``u = H(xi)`` as ``p(z)`` (independent of y), ``reference_gain = 0``;
    the arrays are those of
    :meth:`~flexhinf.hji.output_feedback.ObserverController.polynomials` with the columns
    reordered (y first).

    Raises
    ------
    ControllerTypeError
        The design's status is not ``"ok"`` (its coupling condition fails).
    """
    if oc.status != "ok":
        raise ControllerTypeError(f"design: the observer-based controller has status "
                                  f"{oc.status!r} ({oc.message}); only a design whose coupling "
                                  f"condition holds (status 'ok') is a controller")
    Fe, Fc, He, Hc = oc.polynomials()
    n = Fc.shape[1]
    ny = Fe.shape[1] - n
    nz = ny + n
    eta_e = np.c_[Fe[:, n:], Fe[:, :n]]
    u_e = np.c_[np.zeros((He.shape[0], ny), np.int64), He]
    names = tuple(oc.measurement_names) + tuple(f"xi_{s}" for s in oc.state_names)
    sf = oc.state_feedback
    res = _observer_residuals(oc)
    res.update(observer_status=str(oc.status), coupling_ratio=float(oc.coupling.ratio),
               message=str(oc.message))
    desc = (f"observer-based nonlinear H-infinity controller (Isidori & Astolfi 1992) of "
            f"order {oc.order} of the HJI spec {description or '(unnamed)'}; {sf.convention}")
    return ControllerData(
        kind="hji-spec-output", description=desc, input_names=names,
        control_names=tuple(oc.control_names), n_meas=ny, n_states=n, F=np.zeros((n, n)),
        G=np.zeros((n, ny)), u_exponents=u_e, u_coefficients=Hc,
        v_exponents=np.zeros((0, nz), np.int64), v_coefficients=np.zeros((0, 1)),
        gamma=float(oc.gamma), order=int(oc.order), measurement="outputs",
        measurement_matrix=np.zeros((0, 0)), design_modes=0, design_friction=False,
        model_hash=hashlib.sha256(desc.encode()).hexdigest()[:16], residuals=res,
        settings=dict(settings or {}), units={"y, xi, u": "as in the spec"},
        eta_exponents=eta_e, eta_coefficients=Fc, reference_gain=np.zeros(ny))
