r"""Our controllers driving the exact-beam truth model (:mod:`flexhinf.models.exact_beam`).

Any controller of the protocol (:mod:`flexhinf.sim.controllers`) is reduced to its normal
form eta' = F eta + G s, u = Cc eta + Dc s + p([s, eta]) and run as a *sampled* controller
at the beam's time step h (default 1 ms): at the start of each step the beam's sensors give
theta, theta' and the projected modal amplitudes delta, delta' on the design model's modes;
from the physical design state x_d = [theta, delta, theta', delta'] the controller's
coordinates are formed exactly as the assumed-modes simulator forms them (design coordinates
(5.3) p = M_d(delta) q', y = theta + K_tip delta; modal coordinates (6.7) X = T x_d; or x_d
itself), then s = Sel c - r e_r - r' e_rd; the torque u is held over the step and the
controller state advances by the exact zero-order-hold discretisation
eta_{k+1} = e^{F h} eta_k + (int_0^h e^{F tau} d tau) G s_k.

The projection basis is the design arm's own mode set for design coordinates; for modal
coordinates it is the first m_d modes of the beam's parameters (the modal model must have
been built from the same parameters).  Disturbance torques and parametric perturbations of
the assumed-modes simulator are not applied here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from ..beam import ModeSet, compute_modes
from ..exceptions import SimulationSetupError
from ..models.arm import ArmModel
from ..models.exact_beam import BeamState, ExactBeam, ExactBeamResult
from ..models.modal import ModalModel
from .closed_loop import TorqueMode
from .controllers import ControllerForm, Measurement, as_controller
from .polynomial import poly_eval
from .signals import Signal, SignalLike, as_signal, signal_value
from .status import RunStatus, SettleSpec, run_status


@dataclass(frozen=True, eq=False)
class ExactLoopResult:
    """A closed-loop run on the exact beam.

    Attributes
    ----------
    beam : ExactBeamResult
        The beam's record (t, theta, tip deflection, torque, status, ...).
    reference : ndarray (N,)
        r(t) at the output times.
    eta : ndarray (N, n_eta)
        Controller states.
    """

    beam: ExactBeamResult
    reference: NDArray[np.float64]
    eta: NDArray[np.float64]

    @property
    def t(self) -> NDArray[np.float64]:
        """Output times."""
        return self.beam.t

    @property
    def status(self) -> RunStatus:
        """A status of the closed set :data:`~flexhinf.sim.status.RUN_STATUSES`: the beam's
        own, with a run that reached the end ``settled`` when the tip error satisfies
        :class:`~flexhinf.sim.status.SettleSpec` (default tolerances) over its last window."""
        st = run_status(self.beam.status, "beam status")
        t, y, r = self.beam.t, self.beam.tip_rad, self.reference
        if st != "not_settled" or t.size < 2:
            return st
        spec = SettleSpec()
        sel = t >= t[-1] - spec.window
        err = np.abs(y[sel] - r[sel])
        tol = spec.abs_tol + spec.rel_tol * np.abs(r[sel])
        ok = bool(np.all(np.isfinite(err)) and np.all(err <= tol))
        return "settled" if ok else "not_settled"

    @property
    def tip_rad(self) -> NDArray[np.float64]:
        """Tip position theta + w_tip / L0 [rad] (what y of (2.9) measures)."""
        return self.beam.tip_rad

    @property
    def peak_deflection_ratio(self) -> float:
        """max |w_tip| / L0."""
        return self.beam.peak_deflection_ratio


class _Sampled:
    """The controller's normal form as a sampled (ZOH) law over BeamState (internal)."""

    def __init__(self, form: ControllerForm, reference: Signal, h: float,
                 modes: ModeSet | None):
        self.f = form
        meas = form.measurement
        assert meas is not None
        self.meas = meas
        self.md = meas.design_modes if meas.kind != "physical" else meas.n_coords // 2 - 1
        self.rp, self.rt, self.rv = reference.packed()
        ne = form.n_states
        self.eta = np.zeros(ne)
        self.eta_next = np.zeros(ne)
        self.t_last = -math.inf
        if ne:
            M = np.zeros((ne + form.n_inputs, ne + form.n_inputs))
            M[:ne, :ne] = form.F * h
            M[:ne, ne:] = form.G * h
            E = expm(M)
            self.Ad, self.Bd = E[:ne, :ne], E[:ne, ne:]
        self.val = np.empty(max(1, form.poly.parent.size))
        self.out = np.zeros(1)
        self.sv = np.empty(form.n_inputs + ne)
        self.modes = modes

    def coords(self, st: BeamState) -> NDArray[np.float64]:
        md = self.md
        x = np.concatenate([[st.theta], st.delta[:md], [st.theta_dot], st.delta_dot[:md]])
        k = self.meas.kind
        if k == "design":
            return _design_arm(self.meas).to_design(x)
        if k == "modal":
            return _modal_model(self.meas).T @ x
        return x

    def __call__(self, st: BeamState) -> float:
        f = self.f
        r, rd = signal_value(st.t, self.rp, self.rt, self.rv)
        s = self.meas.select @ self.coords(st) - r * self.meas.e_ref - rd * self.meas.e_ref_rate
        ni = f.n_inputs
        self.sv[:ni] = s
        if f.n_states:
            # commit the previous step's update only when time has advanced: the engine
            # calls the law again at the same time when it retries a step
            if st.t > self.t_last:
                self.eta = self.eta_next
            self.sv[ni:] = self.eta
            u = float(f.Cc @ self.eta + f.Dc @ s)
            self.eta_next = self.Ad @ self.eta + self.Bd @ s
        else:
            u = float(f.Dc @ s)
        self.t_last = st.t
        if f.poly.parent.size:
            self.out[0] = 0.0
            poly_eval(f.poly.parent, f.poly.var, f.poly.coef, self.sv, self.out, self.val)
            u += float(self.out[0])
        return u


def _design_arm(meas: Measurement) -> ArmModel:
    arm = meas.design_arm
    if not isinstance(arm, ArmModel):
        raise SimulationSetupError(f"measurement: a design measurement needs its ArmModel, got "
                                   f"{type(arm).__name__}")
    return arm


def _modal_model(meas: Measurement) -> ModalModel:
    mm = meas.modal_model
    if not isinstance(mm, ModalModel):
        raise SimulationSetupError(f"measurement: a modal measurement needs its ModalModel, "
                                   f"got {type(mm).__name__}")
    return mm


def projection_modes(beam: ExactBeam, form: ControllerForm) -> ModeSet | None:
    """Mode set the beam's deflection is projected on for this controller."""
    meas = form.measurement
    assert meas is not None
    if meas.kind == "design":
        return _design_arm(meas).modes
    md = meas.design_modes if meas.kind == "modal" else meas.n_coords // 2 - 1
    if md < 1:
        raise SimulationSetupError(
            f"measurement: a {meas.kind} measurement of {meas.n_coords} coordinates has no "
            "deflection modes to project the beam on")
    return compute_modes(beam.params, int(md))


def simulate_exact(beam: ExactBeam, controller: object, *, reference: SignalLike,
                   t_final: float, dt_out: float = 0.01, step: float = 1e-3,
                   torque_limit: float = math.inf,
                   torque_mode: TorqueMode = "saturate",
                   divergence_bound: float = 1e6) -> ExactLoopResult:
    """Close the loop of ``controller`` (any kind of the protocol) around the exact beam.

    Parameters
    ----------
    beam : ExactBeam
        From :func:`flexhinf.models.exact_beam.exact_beam`.
    controller : object
        LinearController, PolynomialFeedback, PolynomialRegulator, control.StateSpace or a
        ControllerForm, with its measurement (physical / design / modal).
    reference : Signal or float
        Hub/tip set point r(t).
    t_final, dt_out, step, torque_limit, torque_mode, divergence_bound
        As :meth:`ExactBeam.run`.

    Returns
    -------
    ExactLoopResult

    Raises
    ------
    ControllerTypeError, SimulationSetupError
        As :func:`flexhinf.sim.controllers.as_controller`, or a measurement without modes.
    MissingDependencyError
        If Exudyn is not installed.
    """
    if not isinstance(beam, ExactBeam):
        raise SimulationSetupError(f"beam: expected an ExactBeam, got {type(beam).__name__}")
    form = as_controller(controller)
    ref = as_signal(reference, "reference")
    modes = projection_modes(beam, form)
    law = _Sampled(form, ref, float(step), modes)
    res = beam.run(t_final=t_final, torque=law, modes=modes, dt_out=dt_out, step=step,
                   torque_limit=torque_limit, torque_mode=torque_mode,
                   divergence_bound=divergence_bound, record=lambda: law.eta.copy())
    r = np.array([signal_value(float(t), law.rp, law.rt, law.rv)[0] for t in res.t])
    eta = res.extra if res.extra.shape[1] else np.zeros((res.t.size, 0))
    return ExactLoopResult(beam=res, reference=r, eta=eta)
