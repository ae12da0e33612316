r"""Closed loops of the nonlinear arm (or a linear plant) with any controller of the protocol.

A :class:`ClosedLoop` is assembled from

* a plant: an :class:`~flexhinf.models.arm.ArmModel` (the full nonlinear model (2.2),
  (2.8)-(2.10), any number of modes, with its friction and damping) or a :class:`LinearPlant`
  (e.g. the modal model (6.7) with a constant perturbation k Delta_A, Ch. 6);
* a controller (:mod:`flexhinf.sim.controllers`), with its measurement; the design model of
  the measurement may have fewer modes than the simulated arm, and may have been designed
  without friction while the simulated arm has it (5.6.2);
* a reference r(t) and an additive disturbance torque d(t) (:mod:`flexhinf.sim.signals`);
* optionally a time-varying parametric perturbation P_i(t) = P_i0 (1 + a_i sin(w_i t + phi_i))
  of payload mass, hub damping, structural damping and Coulomb amplitude (5.6.1); the payload
  mass enters M0 and N through ``ArmStructure.M0_fixed/M0_per_payload`` (N likewise);
* an optional torque limit (``saturate`` the torque or ``stop`` the run with status ``limit``).

:func:`simulate` integrates one run, :func:`simulate_batch` many (initial states and/or
reference scalings) in compiled code on numba threads.  Both use the Dormand-Prince 5(4)
integrator of :mod:`flexhinf.sim._loop` (``method="dp5"``, the default) or, opt-in, the
implicit Radau IIA (5) of :mod:`flexhinf.sim._radau` (``method="radau"``, for loops with fast
controller modes) with the stated tolerances; divergence (non-finite
state, state beyond ``divergence_bound``, step-size underflow) is a status, never an
exception, and ``max_steps`` bounds the work so that no run can hang.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from ..exceptions import ArgumentError, SimulationSetupError
from ..models.arm import ArmModel
from ..validation import as_float_array, check_matrix, check_scalar
from . import _loop, _radau
from . import _protocol as P_
from .controllers import ControllerForm, Measurement, as_controller
from .noise import MeasurementNoise
from .polynomial import PackedPolynomial, empty_polynomial, pack_polynomial
from .signals import Signal, as_signal
from .status import DEFLECTION_BOUND, MASS_MARGIN, REACHED_END, RunStatus, SettleSpec

TorqueMode = Literal["saturate", "stop"]
#: the integrators of :func:`simulate` / :func:`simulate_batch` (``method=``): the explicit
#: Dormand-Prince 5(4) pair (default) and the implicit Radau IIA of order 5 (stiff loops)
Method = Literal["dp5", "radau"]
METHODS: tuple[Method, ...] = ("dp5", "radau")
PERTURBED_PARAMETERS = ("payload_mass", "hub_damping", "structural_damping", "coulomb")


@dataclass(frozen=True, eq=False)
class LinearPlant:
    """Linear plant x' = A x + B (u + d), y = C x (e.g. a modal model with k Delta_A)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray | None = None
    names: tuple[str, ...] = ()

    @classmethod
    def from_modal(cls, mm: object, *, delta_A: object = None, k: float = 0.0) -> LinearPlant:
        """Modal model (6.7) ``mm`` with the constant perturbation A + k Delta_A (Ch. 6)."""
        A = np.array(mm.A, dtype=np.float64)  # type: ignore[attr-defined]
        if delta_A is not None:
            dA = check_matrix("delta_A", delta_A, shape=A.shape)
            A = A + check_scalar("k", k) * dA
        return cls(A, np.asarray(mm.B, np.float64).reshape(-1),  # type: ignore[attr-defined]
                   np.asarray(mm.C, np.float64))  # type: ignore[attr-defined]

    @property
    def n(self) -> int:
        """State dimension."""
        return int(np.asarray(self.A).shape[0])


@dataclass(frozen=True)
class ParametricPerturbation:
    """P_i(t) = P_i0 (1 + amplitude_i sin(omega_i t + phase_i)) of (5.2) / 5.6.1.

    Each field is ``(amplitude, omega [rad/s], phase [rad])``; (0, 0, 0) leaves a parameter
    at its nominal value.  The thesis uses sine deviations of amplitude 0.2 (20 %).
    """

    payload_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hub_damping: tuple[float, float, float] = (0.0, 0.0, 0.0)
    structural_damping: tuple[float, float, float] = (0.0, 0.0, 0.0)
    coulomb: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def uniform(cls, amplitude: float = 0.2, omega: float = 1.0) -> ParametricPerturbation:
        """All four parameters varied by ``amplitude`` at ``omega`` (phases 0, pi/2, pi, 3pi/2)."""
        a = check_scalar("amplitude", amplitude, nonnegative=True, high=0.99)
        w = check_scalar("omega", omega, nonnegative=True)
        return cls(*[(a, w, k * math.pi / 2) for k in range(4)])

    def array(self) -> np.ndarray:
        """(4, 3) array in the order of ``PERTURBED_PARAMETERS``."""
        a = np.array([self.payload_mass, self.hub_damping, self.structural_damping,
                      self.coulomb], dtype=float)
        if a.shape != (4, 3) or not np.all(np.isfinite(a)):
            raise ArgumentError("perturbation: each entry must be a finite "
                                "(amplitude, omega, phase) triple")
        if np.any(np.abs(a[:, 0]) >= 1.0):
            raise ArgumentError(f"perturbation: amplitudes must lie in (-1, 1) so that "
                                f"parameters keep their sign, got {a[:, 0].tolist()}")
        return a

    @property
    def active(self) -> bool:
        """Whether any amplitude is non-zero."""
        return bool(np.any(self.array()[:, 0] != 0.0))


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """A plant, a controller (normal form with its measurement), reference and disturbance.

    Build with :meth:`build`.
    """

    plant: ArmModel | LinearPlant
    controller: ControllerForm
    reference: Signal
    disturbance: Signal
    perturbation: ParametricPerturbation | None = None
    torque_limit: float = math.inf
    torque_mode: TorqueMode = "saturate"
    noise: MeasurementNoise | None = None
    _packed: tuple = field(default=(), repr=False)

    @classmethod
    def build(cls, plant: ArmModel | LinearPlant, controller: object, *,
              measurement: Measurement | None = None, reference: object = None,
              disturbance: object = None, perturbation: ParametricPerturbation | None = None,
              torque_limit: float | None = None, torque_mode: TorqueMode = "saturate",
              noise: MeasurementNoise | None = None) -> ClosedLoop:
        """Assemble and check a closed loop.

        Parameters
        ----------
        plant
            ``ArmModel`` (nonlinear) or ``LinearPlant``.
        controller
            Any controller of :mod:`flexhinf.sim.controllers` (or ``control.StateSpace``,
            or ``(exponents, coefficients)``).
        measurement
            Overrides the controller's declared measurement.
        reference, disturbance
            :class:`Signal`, a number (a step at t = 0) or None (zero).  The disturbance is
            an additive hub torque [N m].
        perturbation
            Time-varying parameter perturbation (nonlinear arm only).
        torque_limit
            |u| bound [N m]; ``None`` for none.
        torque_mode
            ``"saturate"`` clips the torque; ``"stop"`` ends the run with status ``limit``.
        noise
            Measurement noise added to what the controller sees, ``s + n(t)``
            (:class:`~flexhinf.sim.noise.MeasurementNoise`, one column per entry of s).

        Raises
        ------
        ControllerTypeError, SimulationSetupError
            Unknown controller type; dimension mismatch between controller, measurement and
            plant, or noise with a column count other than the measurement's (the message
            names both sides).
        """
        if not isinstance(plant, ArmModel | LinearPlant):
            raise SimulationSetupError(
                f"plant: expected an ArmModel or a LinearPlant, got {type(plant).__name__}")
        form = as_controller(controller, measurement=measurement)
        meas = form.measurement
        assert meas is not None
        if isinstance(plant, LinearPlant):
            if meas.kind != "physical":
                raise SimulationSetupError(
                    f"measurement: a {meas.kind} measurement needs the nonlinear arm; for a "
                    "LinearPlant use sim.controllers.physical(n)")
            if perturbation is not None and perturbation.active:
                raise SimulationSetupError("perturbation: time-varying parametric perturbation "
                                           "needs the nonlinear arm; perturb A for a LinearPlant")
        if meas.kind == "physical" and meas.n_coords != _plant_n(plant):
            raise SimulationSetupError(
                f"controller/model dimension mismatch: the controller's physical measurement "
                f"has {meas.n_coords} coordinates but the plant "
                f"({_plant_name(plant)}) has {_plant_n(plant)} states")
        if meas.kind in ("design", "modal"):
            if not isinstance(plant, ArmModel):
                raise SimulationSetupError("measurement: design/modal coordinates need an arm")
            if meas.design_modes > plant.m:
                raise SimulationSetupError(
                    f"controller/model dimension mismatch: the controller's design model has "
                    f"{meas.design_modes} modes but the simulated arm only {plant.m}")
        tl = math.inf if torque_limit is None else check_scalar("torque_limit", torque_limit,
                                                                 positive=True, allow_inf=True)
        if torque_mode not in ("saturate", "stop"):
            raise ArgumentError(f"torque_mode: must be 'saturate' or 'stop', got "
                                f"{torque_mode!r}")
        if noise is not None:
            if not isinstance(noise, MeasurementNoise):
                raise SimulationSetupError(
                    f"noise: expected a flexhinf.sim.noise.MeasurementNoise (gaussian_noise / "
                    f"sensor_noise / MeasurementNoise.from_samples), got {type(noise).__name__}")
            if noise.n_meas != meas.n_meas:
                raise SimulationSetupError(
                    f"noise/measurement dimension mismatch: the noise has {noise.n_meas} "
                    f"column(s) but the {meas.kind} measurement has {meas.n_meas} entries "
                    f"({', '.join(meas.names)})")
        obj = cls(plant, form, as_signal(reference, "reference"),
                  as_signal(disturbance, "disturbance"), perturbation, tl, torque_mode, noise)
        object.__setattr__(obj, "_packed", obj._pack())
        return obj

    # ----------------------------------------------------------------- packing
    @property
    def n_plant(self) -> int:
        """Plant state dimension."""
        return _plant_n(self.plant)

    @property
    def n_states(self) -> int:
        """Closed-loop state dimension (plant + controller)."""
        return self.n_plant + self.controller.n_states

    def _pack(self) -> tuple:
        p, f, meas = self.plant, self.controller, self.controller.measurement
        assert meas is not None
        n = self.n_plant
        blocks: dict[str, np.ndarray] = {}
        if isinstance(p, ArmModel):
            st = p.structure
            consts = tuple(np.array(a, dtype=float) for a in p.kernel_consts())
            blocks.update(M0_fixed=st.M0_fixed, M0_per=st.M0_per_payload, N_fixed=st.N_fixed,
                          N_per=st.N_per_payload)
            blocks.update(_payload_rank_one(st.M0_fixed, st.M0_per_payload))
            kind = P_.PLANT_ARM
            sc = consts[5]
            fp_tail = np.r_[sc[1], sc[2], consts[4]]
            payload = p.params.payload_mass
            blocks["tipp"] = st.tip_rad
        else:
            consts = (np.eye(1), np.zeros(1), np.zeros((0, 0)), np.zeros(0), np.zeros(0),
                      np.zeros(4))
            blocks["Ap"] = check_matrix("A", p.A, square=True)
            blocks["Bp"] = check_matrix("B", np.reshape(p.B, -1), shape=(n,))
            kind = P_.PLANT_LINEAR
            fp_tail = np.zeros(2)
            payload = 0.0
        pert = (self.perturbation.array() if self.perturbation is not None
                else np.zeros((4, 3)))
        pert_on = int(self.perturbation is not None and self.perturbation.active)
        if meas.kind == "design":
            da = meas.design_arm
            blocks.update(Md0=da.structure.M0, Nd=da.structure.N,  # type: ignore[attr-defined]
                          tipd=da.structure.tip_rad)  # type: ignore[attr-defined]
        elif meas.kind == "modal":
            blocks["Td"] = meas.modal_model.T  # type: ignore[attr-defined]
        P, Q = f.poly, f.dpoly
        dyn = _dynamic_map_blocks(P, Q, f.n_states)
        if dyn is not None:  # the torque polynomial is the last output of the dynamic map
            P = empty_polynomial(P.n_vars)
        rp, rt, rv = self.reference.packed()
        dp, dt, dv = self.disturbance.packed()
        nz = self.noise
        blocks.update(
            fp=np.r_[self.torque_limit, payload, 1e6, math.inf, fp_tail], pert=pert,
            Sel=meas.select, er=meas.e_ref, erd=meas.e_ref_rate, F=f.F, G=f.G, Cc=f.Cc,
            Dc=f.Dc, coef=P.coef[:, 0] if P.coef.size else np.zeros(0),
            ref_p=rp, ref_t=rt,
            ref_v=rv, dist_p=dp, dist_t=dt, dist_v=dv,
            valid=np.array([math.inf, MASS_MARGIN, nz.dt if nz is not None else 0.0]))
        if nz is not None:
            blocks["noise"] = nz.samples
        ints = {"parent": P.parent, "var": P.var}
        if dyn is not None:
            blocks.update(dcoef=dyn["dcoef"], dsc=dyn["dsc"], dbu=dyn["dbu"])
            ints.update({k: dyn[k] for k in ("dparent", "dvar", "dcols", "dsk", "dsj")})
        header = P_.Header(
            plant_kind=kind, n_plant=n, meas_kind=P_.MEAS_CODES[meas.kind],
            n_coords=meas.n_coords, n_meas=meas.n_meas, n_eta=f.n_states,
            m_design=meas.design_modes,
            torque_mode=P_.TORQUE_SATURATE if self.torque_mode == "saturate" else P_.TORQUE_STOP,
            perturbation_on=pert_on, n_poly=P.parent.size,
            n_dpoly=0 if dyn is None else dyn["dparent"].size,
            noise_kind=P_.NOISE_NONE if nz is None else P_.NOISE_LINEAR,
            noise_samples=0 if nz is None else nz.samples.shape[0],
            n_ddense=0 if dyn is None else dyn["dcols"].size,
            n_dsparse=0 if dyn is None else dyn["dsk"].size)
        fl, il = P_.pack(header, blocks, ints)
        return fl, il, consts

    def packed(self, *, divergence_bound: float = 1e6, state_bound: float = math.inf,
               deflection_bound: float = math.inf) -> tuple[np.ndarray, np.ndarray, tuple]:
        """(fl, il, consts) consumed by :mod:`flexhinf.sim._loop` (with run bounds set)."""
        fl, il, consts = self._packed
        fl = fl.copy()
        o = il[P_.O_FP]
        fl[o + P_.FP_DIVERGENCE_BOUND] = divergence_bound
        fl[o + P_.FP_STATE_BOUND] = state_bound
        fl[il[P_.O_VALID] + P_.VALID_DEFLECTION] = deflection_bound
        return fl, il, consts

    def with_reference(self, reference: object) -> ClosedLoop:
        """Same loop with another reference (Signal, number or None)."""
        obj = ClosedLoop(self.plant, self.controller, as_signal(reference, "reference"),
                         self.disturbance, self.perturbation, self.torque_limit,
                         self.torque_mode, self.noise)
        object.__setattr__(obj, "_packed", obj._pack())
        return obj

    def rhs(self, t: float, z: object, *, scale: float = 1.0) -> np.ndarray:
        """Closed-loop derivative (for tests and for use with other integrators)."""
        zz = np.ascontiguousarray(as_float_array("z", z))
        if zz.shape != (self.n_states,):
            raise SimulationSetupError(f"z: expected shape ({self.n_states},), got {zz.shape}")
        fl, il, consts = self.packed()
        out = np.empty(self.n_states)
        _loop.loop_rhs(float(t), zz, fl, il, consts, float(scale), out)
        return out


def _payload_rank_one(M0_fixed: np.ndarray, M0_per: np.ndarray) -> dict[str, np.ndarray]:
    """Blocks for the Sherman-Morrison payload update of the perturbation (5.6.1) when
    ``M0_per_payload = v v'`` (a point payload): ``pw = [M0_fixed^-1 v, v' M0_fixed^-1 v]``
    and ``M0fi = M0_fixed^-1``; empty (general inverse at call time) otherwise."""
    P = np.asarray(M0_per, float)
    lam, V = np.linalg.eigh(0.5 * (P + P.T))
    k = int(np.argmax(np.abs(lam)))
    if lam[k] <= 0:
        return {}
    v = V[:, k] * math.sqrt(lam[k])
    if not np.allclose(np.outer(v, v), P, rtol=1e-12, atol=1e-14 * max(1.0, lam[k])):
        return {}
    Ai = np.linalg.inv(np.asarray(M0_fixed, float))
    Ai = 0.5 * (Ai + Ai.T)
    w = Ai @ v
    return {"pw": np.r_[w, v @ w], "M0fi": Ai}


def _plant_n(p: object) -> int:
    return p.n  # type: ignore[attr-defined]


def _plant_name(p: object) -> str:
    if isinstance(p, ArmModel):
        return f"nonlinear arm with {p.m} mode(s)"
    return f"linear plant of order {_plant_n(p)}"


# ------------------------------------------------------------------------------ results
@dataclass(frozen=True, eq=False)
class SimResult:
    """One closed-loop run.

    Attributes
    ----------
    t : ndarray (N,)
        Output times (uniform, ``dt_out``; fewer when the run stopped early).
    x : ndarray (N, n)
        Plant state (physical [theta, delta, theta', delta'] for the arm).
    eta : ndarray (N, n_eta)
        Controller states.
    u : ndarray (N,)
        Applied torque (after the torque limit) [N m].
    reference : ndarray (N,)
        r(t).
    coords : ndarray (N, n_coords)
        The controller's coordinates (design (5.3) / modal (6.7) / physical), computed
        with the design model from the simulated plant's state.
    measurement : ndarray (N, n_meas)
        The controller's input s.
    tip_rad, tip_m : ndarray (N,)
        Tip position (2.9) [rad] and [m] (for a linear plant: C x, and NaN in m).
    disturbance : ndarray (N,)
        d(t) [N m].
    status : RunStatus
        One of :data:`flexhinf.sim.status.RUN_STATUSES` (``settled`` by ``settle``,
        ``not_settled``, ``diverged``, ``outside_validity``, ``integration_failed``,
        ``limit``).
    message : str
        Why the run stopped.
    t_end : float
        Time reached.
    z_end : ndarray
        Closed-loop state [x, eta] at ``t_end`` (the state that blew up when diverged).
    n_steps, n_rejected, n_rhs : int
        Integrator work.
    saturated_steps : int
        Accepted steps on which |u| exceeded the torque limit.
    rtol, atol : float
        Tolerances used.
    wall_time : float
        Seconds.
    peak_deflection : float
        max |Phi_e' delta| / L0 over the accepted steps (tip deflection relative to the
        link length; NaN for a linear plant).
    min_mass_denominator : float
        min of 1 + (delta' N delta) [M0^-1]_00 over the accepted steps (> 0 iff M(delta)
        stayed positive definite; 1 for a model whose N is positive semidefinite at
        delta = 0 and NaN for a linear plant).
    deflection_bound : float
        The validity bound on ``peak_deflection`` used (inf: none).
    settle : SettleSpec
        The settling test behind ``settled`` / ``not_settled``.
    method : Method
        The integrator used (``"dp5"`` or ``"radau"``).
    n_jacobians, n_lu : int
        Radau only (0 for DP5): finite-difference Jacobians of the closed-loop RHS (each
        n_z RHS evaluations, included in ``n_rhs``) and factorisations of the pair of
        iteration matrices (one real, one complex n_z x n_z LU).
    """

    t: np.ndarray
    x: np.ndarray
    eta: np.ndarray
    u: np.ndarray
    reference: np.ndarray
    coords: np.ndarray
    measurement: np.ndarray
    tip_rad: np.ndarray
    tip_m: np.ndarray
    disturbance: np.ndarray
    status: RunStatus
    message: str
    t_end: float
    z_end: np.ndarray
    n_steps: int
    n_rejected: int
    n_rhs: int
    saturated_steps: int
    rtol: float
    atol: float
    wall_time: float
    coord_names: tuple[str, ...] = ()
    peak_deflection: float = math.nan
    min_mass_denominator: float = math.nan
    deflection_bound: float = math.inf
    settle: SettleSpec = SettleSpec()
    method: Method = "dp5"
    n_jacobians: int = 0
    n_lu: int = 0

    @property
    def ok(self) -> bool:
        """Status is ``settled``."""
        return self.status == "settled"

    @property
    def reached_end(self) -> bool:
        """The integration reached ``t_final`` (status ``settled`` or ``not_settled``)."""
        return self.status in REACHED_END

    def design_states(self, design_arm: ArmModel) -> np.ndarray:
        """Design coordinates (5.3) of ``design_arm`` along the run (first m_d modes)."""
        md = design_arm.m
        m = (self.x.shape[1] // 2) - 1
        if md > m:
            raise SimulationSetupError(f"design_arm: {md} modes > simulated {m}")
        xs = np.concatenate([self.x[:, :md + 1], self.x[:, m + 1:m + 2 + md]], axis=1)
        return design_arm.to_design(xs)

    def z_signal(self, *, output_weight: float = 1.0, input_weight: float = 1.0
                 ) -> np.ndarray:
        """Controlled output z = [w_y (y - y_ref), w_u u] (N, 2) (tip in rad)."""
        return np.column_stack([output_weight * (self.tip_rad - self.reference),
                                input_weight * self.u])

    def v_signal(self, *, rows: object = None) -> np.ndarray:
        """Disturbance signal v: the disturbance torque and, if ``rows`` is given, those
        columns of ``coords`` (e.g. the unmodeled modal states of the split (6.12))."""
        cols = [self.disturbance[:, None]]
        if rows is not None:
            cols.append(self.coords[:, np.asarray(rows, dtype=int)])
        return np.concatenate(cols, axis=1)


def _check_run_args(loop: ClosedLoop, t_final: float, dt_out: float, rtol: float,
                    atol: float, max_steps: int, h_max: float | None) -> tuple:
    tf = check_scalar("t_final", t_final)
    if not tf > 0:
        raise SimulationSetupError(f"t_final: must be > 0, got {t_final!r}")
    dto = check_scalar("dt_out", dt_out, positive=True)
    rt = check_scalar("rtol", rtol)
    if not 1e-13 <= rt <= 0.1:
        raise SimulationSetupError(f"rtol: must lie in [1e-13, 0.1], got {rtol!r}")
    at = check_scalar("atol", atol)
    if not 0 < at <= 1.0:
        raise SimulationSetupError(f"atol: must lie in (0, 1], got {atol!r}")
    ms = check_scalar("max_steps", max_steps, integer=True, low=1)
    hm = math.inf if h_max is None else check_scalar("h_max", h_max, positive=True)
    nout = int(math.floor(tf / dto + 1e-9)) + 1
    t_out = np.arange(nout) * dto
    return tf, t_out, rt, at, int(ms), hm


def _check_bounds(divergence_bound: float, state_bound: float | None,
                  deflection_bound: float | None, settle: SettleSpec | None
                  ) -> tuple[float, float, float, SettleSpec]:
    db = check_scalar("divergence_bound", divergence_bound, positive=True)
    sb = math.inf if state_bound is None else check_scalar("state_bound", state_bound,
                                                            positive=True, allow_inf=True)
    fb = math.inf if deflection_bound is None else check_scalar(
        "deflection_bound", deflection_bound, positive=True, allow_inf=True)
    if settle is not None and not isinstance(settle, SettleSpec):
        raise ArgumentError(f"settle: expected a flexhinf.sim.status.SettleSpec, got "
                            f"{type(settle).__name__}")
    return db, sb, fb, settle or SettleSpec()


def _initial(loop: ClosedLoop, x0: object, eta0: object) -> np.ndarray:
    n, ne = loop.n_plant, loop.controller.n_states
    x = np.zeros(n) if x0 is None else as_float_array("x0", x0)
    if x.shape != (n,):
        raise SimulationSetupError(f"x0: expected shape ({n},) for the plant "
                                   f"({_plant_name(loop.plant)}), got {x.shape}")
    e = np.zeros(ne) if eta0 is None else as_float_array("eta0", eta0)
    if e.shape != (ne,):
        raise SimulationSetupError(f"eta0: expected shape ({ne},) (controller states), got "
                                   f"{e.shape}")
    z = np.concatenate([x, e])
    if not np.all(np.isfinite(z)):
        bad = int(np.nonzero(~np.isfinite(z))[0][0])
        raise SimulationSetupError(f"x0/eta0: initial state must be finite, entry {bad} is "
                                   f"{z[bad]!r}")
    return z


#: an output column of the dynamic map is evaluated densely (one fused axpy over all nodes)
#: when more than this fraction of the nodes have a nonzero coefficient in it, otherwise
#: from its (node, output, value) triples (a gathered multiply-add costs a few dense ones)
DENSE_FRACTION = 0.125


def _dynamic_map_blocks(P: PackedPolynomial, Q: PackedPolynomial | None,
                        n_eta: int) -> dict[str, np.ndarray] | None:
    """Protocol blocks of the dynamic map [q; p]([s, eta]) of a polynomial dynamic
    controller (None without a state polynomial q).

    q (n_eta outputs) and the torque polynomial p share one monomial tree (the union of
    their monomials, so each monomial of [s, eta] is evaluated once per right-hand side);
    the part of q that is a constant vector times p is split off (:func:`_torque_factor`);
    the outputs with more than :data:`DENSE_FRACTION` nonzero coefficients go to the dense
    block ``dcoef`` (nodes x dense outputs, row-major), the others to (node, output, value)
    triples.  The values are those of q and p (only regrouped): see ``_loop._dyn_eval``.
    """
    if Q is None or Q.parent.size == 0:
        return None
    nq = Q.coefficients.shape[1]
    E = np.vstack([Q.exponents, P.exponents]) if P.exponents.size else Q.exponents
    Cm = np.zeros((E.shape[0], nq + 1))
    Cm[:Q.exponents.shape[0], :nq] = Q.coefficients
    Cm[Q.exponents.shape[0]:, nq] = P.coefficients[:, 0] if P.coefficients.size else 0.0
    T = pack_polynomial(E, Cm, name="dynamic map")
    C = T.coef.copy()
    bu = _torque_factor(C, nq)
    nnz = np.count_nonzero(C, axis=0)
    dense = np.nonzero(nnz > DENSE_FRACTION * C.shape[0])[0].astype(np.int64)
    sparse = np.setdiff1d(np.arange(C.shape[1]), dense)
    kk, jj = np.nonzero(C[:, sparse].T)  # (output, node) pairs, each output in node order
    return {"dparent": T.parent, "dvar": T.var, "dcols": dense,
            "dcoef": np.ascontiguousarray(C[:, dense]),
            "dsk": jj.astype(np.int64), "dsj": sparse[kk].astype(np.int64),
            "dsc": C[:, sparse].T[kk, jj].copy(), "dbu": bu}


def _torque_factor(C: np.ndarray, nq: int) -> np.ndarray:
    """Split ``C[:, j] = r_j + b_j C[:, nq]`` (the state-map columns j < nq against the torque
    column nq; b_j the median ratio on the support of column nq) where that makes column j at
    least twice as sparse; ``C`` is overwritten
    with the r_j, the b_j (zero elsewhere) are returned.

    An observer-based controller's state map holds ``g2 u`` with u = p the torque law; with
    g2 constant, b = g2 and r is the rest (``eta'_j = r_j + b_j p``, p evaluated once).
    Entries of r_j with ``|r| <= 8 eps (|C_kj| + |b_j C_k,nq|)`` are the rounding of the
    split and are set to zero: each output changes by at most ~16 eps times the sum of the
    absolute values of its terms.
    """
    bu = np.zeros(nq)
    p = C[:, nq]
    sup = p != 0
    if not np.any(sup):
        return bu
    eps = np.finfo(float).eps
    for j in range(nq):
        c = C[:, j]
        b = float(np.median(c[sup] / p[sup]))  # the ratio on most of p's support
        if b == 0.0:
            continue
        r = c - b * p
        r[np.abs(r) <= 8 * eps * (np.abs(c) + np.abs(b * p))] = 0.0
        if 2 * np.count_nonzero(r) <= np.count_nonzero(c):
            C[:, j] = r
            bu[j] = b
    return bu


_REASONS = {
    _loop.REASON_NONE: "reached t_final",
    _loop.REASON_NONFINITE: "state became non-finite",
    _loop.REASON_BOUND: "state exceeded the divergence bound",
    _loop.REASON_STEP_UNDERFLOW: "step size underflow with a finite state",
    _loop.REASON_TORQUE: "torque limit reached (torque_mode='stop')",
    _loop.REASON_STATE: "plant state bound reached",
    _loop.REASON_MAX_STEPS: "max_steps reached before t_final",
    _loop.REASON_MASS: "the mass matrix M(delta) lost definiteness (outside the model's "
                       "validity)",
    _loop.REASON_DEFLECTION: "tip deflection beyond the validity bound (outside the model's "
                             "validity)",
}


def _settled(t: np.ndarray, y: np.ndarray, r: np.ndarray, spec: SettleSpec) -> bool:
    if t.size == 0:
        return False
    sel = t >= t[-1] - spec.window - 1e-12
    err = np.abs(y[sel] - r[sel])
    return bool(np.all(np.isfinite(err))
                and np.all(err <= spec.abs_tol + spec.rel_tol * np.abs(r[sel])))


def _status(code: int, t: np.ndarray, y: np.ndarray, r: np.ndarray,
            spec: SettleSpec) -> RunStatus:
    if code != _loop.STATUS_END:
        return _loop.STATUS_NAMES[code]  # type: ignore[return-value]
    return "settled" if _settled(t, y, r, spec) else "not_settled"


def simulate(loop: ClosedLoop, *, t_final: float, x0: object = None, eta0: object = None,
             dt_out: float = 0.01, rtol: float = 1e-6, atol: float = 1e-9,
             max_steps: int = 1_000_000, h_max: float | None = None,
             divergence_bound: float = 1e6, state_bound: float | None = None,
             deflection_bound: float | None = DEFLECTION_BOUND,
             settle: SettleSpec | None = None, reference_scale: float = 1.0,
             method: Method = "dp5") -> SimResult:
    """Integrate one closed-loop run from t = 0 to ``t_final``.

    Parameters
    ----------
    loop
        The closed loop.
    t_final
        Final time [s] (> 0).
    x0, eta0
        Initial plant and controller states (zeros by default).
    dt_out
        Output sampling step [s] (dense output; does not limit the integration step).
    rtol, atol
        Tolerances of the integrator's error control (rtol in [1e-13, 0.1], atol in
        (0, 1]; the same error norm for both methods).
    max_steps
        Bound on accepted steps (status ``integration_failed`` when reached).
    h_max
        Largest step [s] (none by default).
    divergence_bound
        |z|_inf beyond which the run is ``diverged``.
    state_bound
        |x|_inf (plant) beyond which the run stops with status ``limit``.
    deflection_bound
        Validity bound on the tip deflection |Phi_e' delta| / L0 (a fraction of the link
        length, default 0.1); the run stops with status ``outside_validity`` beyond it.
        ``None`` (or inf) keeps only the mass-matrix check, which is always on.
    settle
        The settling test of a run that reached ``t_final`` (default :class:`SettleSpec`:
        |y - r| <= 0.01 + 0.02|r| over the last 1 s).
    reference_scale
        Multiplies the reference signal.
    method
        ``"dp5"`` (default): the explicit Dormand-Prince 5(4) pair of
        :mod:`flexhinf.sim._loop`; ``"radau"``: the implicit Radau IIA of order 5 of
        :mod:`flexhinf.sim._radau` (Hairer & Wanner IV.8), for loops with fast (stiff)
        controller modes, where DP5's step is bounded by stability (docs/sim.md).

    Returns
    -------
    SimResult

    Raises
    ------
    SimulationSetupError
        Bad times, tolerances, initial states, or a ``method`` other than the allowed ones.
    """
    meth = _check_method(method)
    tf, t_out, rt, at, ms, hm = _check_run_args(loop, t_final, dt_out, rtol, atol, max_steps,
                                                h_max)
    z0 = _initial(loop, x0, eta0)
    db, sb, fb, spec = _check_bounds(divergence_bound, state_bound, deflection_bound, settle)
    fl, il, consts = loop.packed(divergence_bound=db, state_bound=sb, deflection_bound=fb)
    nz = z0.size
    Z = np.full((t_out.size, nz), np.nan)
    U = np.full(t_out.size, np.nan)
    R = np.full(t_out.size, np.nan)
    t0 = time.perf_counter()
    nj = nl = 0
    if meth == "radau":
        st, rs, no, te, ze, ns, nr, nf, nsat, pk, dm, nj, nl = _radau.integrate_radau(
            fl, il, consts, z0, 0.0, tf, t_out, rt, at, hm, ms, float(reference_scale), Z, U,
            R)
    else:
        st, rs, no, te, ze, ns, nr, nf, nsat, pk, dm = _loop.integrate(
            fl, il, consts, z0, 0.0, tf, t_out, rt, at, hm, ms, float(reference_scale), Z, U,
            R)
    wall = time.perf_counter() - t0
    res = _make_result(loop, (fl, il, consts), t_out[:no], Z[:no], U[:no], R[:no], int(st),
                       int(rs), float(te), np.array(ze), int(ns), int(nr), int(nf),
                       int(nsat), rt, at, wall, float(reference_scale), float(pk), float(dm),
                       fb, spec)
    if meth == "dp5":
        return res
    return replace(res, method=meth, n_jacobians=int(nj), n_lu=int(nl))


def _check_method(method: object) -> Method:
    """The integrator name, or a :class:`SimulationSetupError` naming the allowed ones."""
    if not isinstance(method, str) or method not in METHODS:
        raise SimulationSetupError(f"method: must be one of {', '.join(map(repr, METHODS))}, "
                                   f"got {method!r}")
    return method


def _make_result(loop: ClosedLoop, L: tuple, t: np.ndarray, Z: np.ndarray, U: np.ndarray,
                 R: np.ndarray, st: int, rs: int, te: float, ze: np.ndarray, ns: int, nr: int,
                 nf: int, nsat: int, rt: float, at: float, wall: float, scale: float,
                 peak: float, dmin: float, fb: float, spec: SettleSpec) -> SimResult:
    n = loop.n_plant
    meas = loop.controller.measurement
    assert meas is not None
    C = np.zeros((t.size, meas.n_coords))
    S = np.zeros((t.size, meas.n_meas))
    if t.size:
        fl_, il_, consts_ = L
        _loop.loop_outputs(fl_, il_, consts_, np.ascontiguousarray(t), np.ascontiguousarray(Z),
                           scale, C, S)
    x = Z[:, :n]
    plant = loop.plant
    arm = isinstance(plant, ArmModel)
    if isinstance(plant, ArmModel):
        tip = plant.tip(x, "rad") if t.size else np.zeros(0)
        tip_m = plant.structure.length * tip
    else:
        Cp = plant.C
        tip = (x @ np.asarray(Cp, float).reshape(-1, n)[0]) if Cp is not None else x[:, 0]
        tip_m = np.full(t.size, np.nan)
    d = loop.disturbance(t) if t.size else np.zeros(0)
    tip = np.asarray(tip, float)
    status = _status(st, t, tip, R, spec)
    msg = _REASONS.get(rs, "")
    if status not in REACHED_END:
        msg = f"{msg} at t = {te:.6g} s"
    elif status == "not_settled":
        msg = f"{msg}, not settled ({spec.describe()})"
    return SimResult(t=t, x=x, eta=Z[:, n:], u=U, reference=R, coords=C, measurement=S,
                     tip_rad=tip, tip_m=np.asarray(tip_m, float),
                     disturbance=np.asarray(d, float), status=status, message=msg, t_end=te,
                     z_end=ze, n_steps=ns, n_rejected=nr, n_rhs=nf, saturated_steps=nsat,
                     rtol=rt, atol=at, wall_time=wall, coord_names=meas.names,
                     peak_deflection=peak if arm else math.nan,
                     min_mass_denominator=dmin if arm else math.nan, deflection_bound=fb,
                     settle=spec)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Many runs of one closed loop: per-run status and sampled trajectories.

    ``x`` (R, N, n), ``eta`` (R, N, n_eta), ``u`` (R, N), ``reference`` (R, N) are sampled at
    ``t`` (N,); samples after a run stopped are NaN.  ``status`` (R,) run statuses
    (:data:`flexhinf.sim.status.RUN_STATUSES`, settling judged at the samples with
    ``settle``), ``t_end``, ``z_end`` (R, n_z), ``n_steps``, ``n_rhs``, ``saturated_steps``,
    ``peak_deflection`` (|Phi_e' delta| / L0, NaN for a linear plant) and
    ``min_mass_denominator`` (R,) as in :class:`SimResult`.
    """

    t: np.ndarray
    x: np.ndarray
    eta: np.ndarray
    u: np.ndarray
    reference: np.ndarray
    tip_rad: np.ndarray
    status: np.ndarray
    t_end: np.ndarray
    z_end: np.ndarray
    n_steps: np.ndarray
    n_rhs: np.ndarray
    saturated_steps: np.ndarray
    scales: np.ndarray
    wall_time: float
    peak_deflection: np.ndarray = field(default_factory=lambda: np.zeros(0))
    min_mass_denominator: np.ndarray = field(default_factory=lambda: np.zeros(0))
    deflection_bound: float = math.inf
    settle: SettleSpec = SettleSpec()
    method: Method = "dp5"

    @property
    def runs(self) -> int:
        """Number of runs."""
        return int(self.status.size)


def simulate_batch(loop: ClosedLoop, *, t_final: float, x0: object = None,
                   reference_scales: object = None, eta0: object = None, dt_out: float = 0.05,
                   rtol: float = 1e-6, atol: float = 1e-9, max_steps: int = 1_000_000,
                   h_max: float | None = None, divergence_bound: float = 1e6,
                   state_bound: float | None = None,
                   deflection_bound: float | None = DEFLECTION_BOUND,
                   settle: SettleSpec | None = None, threads: int | None = None,
                   method: Method = "dp5") -> BatchResult:
    """Run many initial states (``x0`` (R, n)) and/or reference scalings (R,) in compiled
    code, in parallel on numba threads (``threads``: default all cores).

    A single x0 (n,) is broadcast over the scalings and vice versa.  Other arguments as
    :func:`simulate` (settling is judged at the ``dt_out`` samples; ``method`` selects the
    integrator, recorded in ``BatchResult.method``).
    """
    import numba

    meth = _check_method(method)
    tf, t_out, rt, at, ms, hm = _check_run_args(loop, t_final, dt_out, rtol, atol, max_steps,
                                                h_max)
    n, ne = loop.n_plant, loop.controller.n_states
    X0 = np.zeros((1, n)) if x0 is None else np.atleast_2d(as_float_array("x0", x0))
    if X0.shape[1] != n:
        raise SimulationSetupError(f"x0: expected shape (R, {n}), got {X0.shape}")
    sc = (np.ones(1) if reference_scales is None
          else np.atleast_1d(as_float_array("reference_scales", reference_scales)))
    R = max(X0.shape[0], sc.size)
    if X0.shape[0] not in (1, R) or sc.size not in (1, R):
        raise SimulationSetupError(f"x0 has {X0.shape[0]} rows and reference_scales "
                                   f"{sc.size} entries: they must agree or be 1")
    X0 = np.broadcast_to(X0, (R, n))
    sc = np.ascontiguousarray(np.broadcast_to(sc, (R,)), dtype=float)
    E0 = np.zeros((R, ne)) if eta0 is None else np.broadcast_to(
        np.atleast_2d(as_float_array("eta0", eta0)), (R, ne))
    Z0 = np.ascontiguousarray(np.concatenate([X0, E0], axis=1))
    if not np.all(np.isfinite(Z0)) or not np.all(np.isfinite(sc)):
        raise SimulationSetupError("x0/eta0/reference_scales: initial states and scales must "
                                   "be finite")
    db, sb, fb, spec = _check_bounds(divergence_bound, state_bound, deflection_bound, settle)
    fl, il, consts = loop.packed(divergence_bound=db, state_bound=sb, deflection_bound=fb)
    nz = Z0.shape[1]
    ZO = np.full((R, t_out.size, nz), np.nan)
    UO = np.full((R, t_out.size), np.nan)
    RO = np.full((R, t_out.size), np.nan)
    info = np.zeros((R, 10))
    zend = np.zeros((R, nz))
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(int(check_scalar("threads", threads, integer=True, low=1)))
    t0 = time.perf_counter()
    try:
        batch = _radau.integrate_radau_batch if meth == "radau" else _loop.integrate_batch
        batch(fl, il, consts, Z0, 0.0, tf, t_out, rt, at, hm, ms, sc, ZO, UO, RO, info, zend)
    finally:
        numba.set_num_threads(old)
    wall = time.perf_counter() - t0
    x = ZO[:, :, :n]
    plant = loop.plant
    arm = isinstance(plant, ArmModel)
    if isinstance(plant, ArmModel):
        tip = x[..., 0] + x[..., 1:plant.m + 1] @ plant.structure.tip_rad
    else:
        Cp = plant.C
        tip = x @ np.asarray(Cp, float).reshape(-1, n)[0] if Cp is not None else x[..., 0]
    status = np.array([_status(int(info[k, 0]), t_out[:int(info[k, 2])],
                               tip[k, :int(info[k, 2])], RO[k, :int(info[k, 2])], spec)
                       for k in range(R)])
    nan = np.full(R, np.nan)
    return BatchResult(t=t_out, x=x, eta=ZO[:, :, n:], u=UO, reference=RO, tip_rad=tip,
                       status=status, t_end=info[:, 3].copy(), z_end=zend,
                       n_steps=info[:, 4].astype(int), n_rhs=info[:, 6].astype(int),
                       saturated_steps=info[:, 7].astype(int), scales=sc, wall_time=wall,
                       peak_deflection=info[:, 8].copy() if arm else nan,
                       min_mass_denominator=info[:, 9].copy() if arm else nan.copy(),
                       deflection_bound=fb, settle=spec, method=meth)
