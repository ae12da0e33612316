r"""Observer-based nonlinear H-infinity controller of the flexible arm from its sensors (an
extension of thesis Ch. 7 / Ch. 8: the thesis designs only full-state feedback).

Design model: the full nonlinear m-mode arm of :mod:`flexhinf.models.arm` (friction off by
default, see docs/hji.md section 5) in the modal coordinates (6.7) ``X = T x_phys``
(:func:`flexhinf.models.modal.modal_model`), in error form (``X[0] = e = y_tip - y_ref``: the
dynamics are invariant under a rigid rotation).  It is affine in the torque, with a
state-dependent input field ``g2(X)`` (the inverse inertia ``M(delta)^-1``)::

    X' = f(X) + g2(X) (u + d) + eps w_p,      z = [rho e; u],
    y  = C X + diag(sigma) v                  (C from flexhinf.models.sensors, modal rows)

with the disturbance ``w = [d, w_p, v]``: a torque disturbance d matched with u, a small
process disturbance ``eps w_p`` on every modal state (E = I) and the sensor noise v with the
sensors' noise levels sigma as weights.  The process disturbance is needed: the torque alone
excites the lightly damped high modes so weakly that the filter Riccati solution Y is
numerically singular (smallest eigenvalue 3e-11), and then Q = x'(gamma^2 Y^-1 - X)x + ...
does not exist.  A disturbance on the rate coordinates theta_r', delta_j' only is not enough
either (smallest eigenvalue 1e-11 relative, in the well-measured rigid-body direction).  The
dynamics are never expanded jointly in the 2n + 4 inputs: ``f`` and ``g2`` are evaluated on
series in X only (``g2 = f(X, 1) - f(X, 0)``, exact because the arm is affine in u).

The controller is fed ``y_sensor - reference_gain * y_ref`` (the sensors' rows of the rigid
shift: 1 for hub angle and tip position in rad, 0 for the hub velocity).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ..models.arm import ArmModel
from ..series import Series
from ..validation import check_scalar
from .arm_taylor import physical_vector_field
from .integral_action import IntegralObserverController, with_integrator
from .measurement import Measurement, measurement_from_matrices
from .output_feedback import ObserverController, design_observer_controller
from .problem import HJIProblem, quadratic_block
from .regulators import _arm_with_friction

if TYPE_CHECKING:
    from ..models.sensors import SensorSet

DEFAULT_SENSORS: tuple[str, ...] = ("hub_angle", "hub_velocity", "tip_position")
#: noise levels used for sensors whose configured noise is 0 [rad, rad/s, rad]
DEFAULT_NOISE = 1e-3


@dataclass(frozen=True, eq=False)
class ArmObserverDesign:
    """An observer-based controller of the arm with what the simulator needs to run it.

    Attributes
    ----------
    controller : ObserverController
        ``xi' = F(xi, y_c)``, ``u = H(xi)`` (:meth:`ObserverController.polynomials`), with
        ``y_c = y_sensor - reference_gain * y_ref``; xi are modal error coordinates.
    arm : ArmModel
    coordinates : {"modal", "design"}
        The controller's coordinates: modal (6.7), ``X = T x_phys``, or the design
        coordinates (5.3) (``ArmModel.to_design``; nonlinear in x_phys).
    T : ndarray or None
        ``X = T x_phys`` for modal coordinates, None for design coordinates.
    sensors : SensorSet
    C : ndarray (ny, n)
        Measurement rows in modal coordinates.
    noise : ndarray (ny,)
        Noise weights sigma used in the design.
    reference_gain : ndarray (ny,)
    gamma_opt : float
        Output-feedback optimum of the linearisation, to 1e-4 relative
        (:func:`flexhinf.linear.output_feedback_gamma`).
    problem : HJIProblem
    measurement : Measurement
        With integral action: the integrator-augmented problem / measurement
        (:func:`flexhinf.hji.integral_action.with_integrator`).
    integral : IntegralObserverController or None
        The controller with its integrator state (what the simulator runs), or None without
        integral action.
    """

    controller: ObserverController
    arm: ArmModel
    coordinates: Literal["modal", "design"]
    T: NDArray[np.float64] | None
    sensors: SensorSet
    C: NDArray[np.float64]
    noise: NDArray[np.float64]
    reference_gain: NDArray[np.float64]
    gamma_opt: float
    problem: HJIProblem
    measurement: Measurement
    integral: IntegralObserverController | None = None

    @property
    def simulator_controller(self) -> ObserverController | IntegralObserverController:
        """What the simulator runs (``polynomials()``): the integral form if there is one."""
        return self.controller if self.integral is None else self.integral


def arm_observer_problem(arm: ArmModel | None = None, *, sensors: Sequence[object] | SensorSet
                         = DEFAULT_SENSORS, weight: float = 1.0, process_noise: float = 1e-2,
                         noise: Sequence[float] | None = None, friction: bool | None = False,
                         modes: int = 6):
    """The design problem of the module docstring: ``(problem, measurement, info)``.

    ``info`` holds ``T``, ``C``, ``noise``, ``reference_gain``, ``sensors`` and ``arm``.

    Raises
    ------
    ArgumentError
        A sensor whose output depends on the torque (tip acceleration), a non-positive
        noise weight or process-noise level.
    ConfigError
        Unknown sensor names (from :func:`flexhinf.models.sensors.sensor_set`).
    """
    from ..models.modal import modal_model
    from ..models.sensors import sensor_set

    arm = _arm_with_friction(arm, modes, friction)
    sens = sensor_set(sensors)
    rho = check_scalar("weight", weight, positive=True)
    eps = check_scalar("process_noise", process_noise, positive=True)
    mm = modal_model(arm)
    T = mm.T
    Tinv = np.linalg.inv(T)
    n = arm.n
    C, D = sens.modal(arm, T)
    if np.any(D):
        bad = [s for s, dk in zip(sens.names, np.any(D, axis=1)) if dk]
        raise ArgumentError(f"sensors: {', '.join(bad)} depend(s) on the torque (feedthrough); "
                            f"the observer-based design needs y = h2(x) + k21 w")
    ny = C.shape[0]
    sig = _noise(sens, noise, ny)
    vel = np.arange(n)  # every modal state (see the module docstring)
    nv = vel.size
    r = 1 + nv + ny
    nc = 1 + r

    def field(X: Series, u: float) -> Series:
        uu = Series.constant(np.array(float(u)), n, X.order)
        return physical_vector_field(arm, X.map_components(Tinv), uu).map_components(T)

    def split_fn(Dg: int) -> list[Series]:
        X = Series.variables(n, Dg)
        f0 = field(X, 0.0)
        g2 = field(X, 1.0) - f0
        out = [f0.reshape((n, 1))]
        if Dg >= 1:
            g = g2.truncate(Dg - 1)
            blocks: list[NDArray[np.float64] | None] = []
            for d, b in enumerate(g.blocks):
                if b is None and d > 0:
                    blocks.append(None)
                    continue
                B = np.zeros((b.shape[0] if b is not None else 1, n, nc))
                if b is not None:
                    B[:, :, 0] = b
                    B[:, :, 1] = b
                if d == 0:
                    B[0, vel, 2 + np.arange(nv)] = eps
                blocks.append(B)
            out.append(Series(n, Dg - 1, blocks, shape=(n, nc)))
        return out

    qb = quadratic_block(np.diag([rho**2] + [0.0] * (n - 1)))

    def cost_fn(Dg: int) -> Series:
        return Series(n, Dg, [None, None, qb] if Dg >= 2 else [], shape=())

    names = ["e", "theta_r_dot"]
    for j in range(1, mm.m + 1):
        names += [f"delta_{j}", f"delta_{j}_dot"]
    dnames = (["d_torque"] + [f"w_{names[i]}" for i in vel]
              + [f"v_{s}" for s in sens.names])
    prob = HJIProblem(n=n, m=1, r=r, split_fn=split_fn, cost_fn=cost_fn,
                      state_names=tuple(names), control_names=("u",),
                      disturbance_names=tuple(dnames),
                      description=(f"arm ({mm.m} modes, friction "
                                   f"{'on' if arm.friction else 'off'}) in modal error "
                                   f"coordinates (6.7), z = [{rho:g} e; u], torque disturbance, "
                                   f"process disturbance {eps:g}, sensors "
                                   f"{', '.join(sens.names)}"))
    k21 = np.hstack([np.zeros((ny, 1 + nv)), np.diag(sig)])
    meas = measurement_from_matrices(C, k21, names=sens.names)
    info = {"T": T, "C": C, "noise": sig, "reference_gain": C[:, 0].copy(), "sensors": sens,
            "arm": arm}
    return prob, meas, info


def arm_observer_controller(arm: ArmModel | None = None, *, order: int,
                            gamma: float | None = None, gamma_factor: float = 2.0,
                            sensors: Sequence[object] | SensorSet = DEFAULT_SENSORS,
                            weight: float = 1.0, process_noise: float = 1e-2,
                            noise: Sequence[float] | None = None,
                            friction: bool | None = False, modes: int = 6,
                            allow_coupling_failure: bool = False,
                            integral_weight: float | None = None,
                            integral_noise: float = DEFAULT_NOISE) -> ArmObserverDesign:
    """Observer-based controller of the arm (module docstring) to ``order``.

    ``gamma=None`` designs at ``gamma_factor`` times the output-feedback optimum of the
    linearisation (a stated choice; the optimal controller itself is singular).
    ``integral_weight`` (rho_I > 0) adds integral action on the tip error
    (:mod:`flexhinf.hji.integral_action`; needs the tip_position sensor), the integrator
    state measured with noise weight ``integral_noise``.
    """
    prob, meas, info = arm_observer_problem(arm, sensors=sensors, weight=weight,
                                            process_noise=process_noise, noise=noise,
                                            friction=friction, modes=modes)
    src = None
    if integral_weight is not None:
        prob, meas, src = _integrate_tip(prob, meas, info, integral_weight, integral_noise)
        info["C"] = meas.h2(1).block(1).T.copy()
    gopt = _linear_gamma_opt(prob, meas, info["C"])
    if gamma is None:
        gf = check_scalar("gamma_factor", gamma_factor, low=1.0)
        g = gf * gopt
    else:
        g = check_scalar("gamma", gamma, positive=True)
    oc = design_observer_controller(prob, meas, gamma=g, order=order,
                                    allow_coupling_failure=allow_coupling_failure)
    return ArmObserverDesign(controller=oc, arm=info["arm"], coordinates="modal", T=info["T"],
                             sensors=info["sensors"], C=info["C"], noise=info["noise"],
                             reference_gain=info["reference_gain"], gamma_opt=gopt,
                             problem=prob, measurement=meas,
                             integral=None if src is None else IntegralObserverController(
                                 observer=oc, source=src))


def _integrate_tip(prob: HJIProblem, meas: Measurement, info: dict, weight: float,
                   noise: float) -> tuple[HJIProblem, Measurement, int]:
    names = tuple(info["sensors"].names)
    if "tip_position" not in names:
        raise ArgumentError(f"integral action integrates the tip error: the sensors must "
                            f"include tip_position, got {', '.join(names)}")
    src = names.index("tip_position")
    aug, am = with_integrator(prob, meas, source=src, weight=weight, noise=noise)
    return aug, am, src


# ------------------------------------------------------------------ Ch. 5 setting
def ch5_observer_problem(arm: ArmModel | None = None, *,
                         sensors: Sequence[object] | SensorSet = DEFAULT_SENSORS,
                         weight: float = 1.0, noise: Sequence[float] | None = None,
                         friction: bool | None = False
                         ) -> tuple[HJIProblem, Measurement, dict]:
    """The Ch. 5 plant with the additive disturbance (5.9), measured by ``sensors``:
    ``(problem, measurement, info)``.

    States: the design coordinates (5.3) in error form, ``[e, delta, p_theta, p_delta]``
    (:func:`flexhinf.hji.regulators.ch5_problem` with ``disturbance="additive"``,
    ``integrator=False``: the plant of the 5.5.1 construction, z = [rho e; u]); disturbance
    ``[v (5.9), sensor noise]``.  The measurement is nonlinear in these coordinates: the
    physical state is ``x = [e - K_tip delta, delta, M(delta)^-1 p]`` (+ y_ref on theta), and
    every sensor linear in x gives ``h2 = C x(xd)`` (the hub velocity is the first component
    of ``M(delta)^-1 p``).  ``info["reference_gain"]`` is the first column of C.
    """
    from ..models.sensors import sensor_set
    from .arm_taylor import _mass_solve
    from .regulators import ch5_problem

    base = ch5_problem(arm, weight=weight, disturbance="additive", friction=friction,
                       integrator=False)
    arm_ = _arm_with_friction(arm, 1, friction)
    sens = sensor_set(sensors)
    Cp, Dp = sens.linear(arm_)
    if np.any(Dp):
        bad = [s for s, dk in zip(sens.names, np.any(Dp, axis=1)) if dk]
        raise ArgumentError(f"sensors: {', '.join(bad)} depend(s) on the torque (feedthrough); "
                            f"the observer-based design needs y = h2(x) + k21 w")
    ny = Cp.shape[0]
    sig = _noise(sens, noise, ny)
    n, r0, mq = base.n, base.r, arm_.m
    tip = arm_.structure.tip_rad

    def split_fn(Dg: int) -> list[Series]:
        C = base.split(Dg)
        for b in range(2, len(C)):
            if float(np.max(C[b].norms(), initial=0.0)) > 1e-13:
                raise ArgumentError("the Ch. 5 additive-disturbance plant is not affine in "
                                    "(u, v) here (friction on?); design without friction")
        out = [C[0]]
        if Dg >= 1:
            c1 = C[1]
            blocks = [None if b is None else np.concatenate(
                [b, np.zeros(b.shape[:2] + (ny,))], axis=2) for b in c1.blocks]
            out.append(Series(n, c1.order, blocks, shape=(n, 1 + r0 + ny)))
        return out

    def h2_fn(Dg: int) -> Series:
        X = Series.variables(n, Dg)
        delta, p = X[1:mq + 1], X[mq + 1:]
        qd, _ = _mass_solve(arm_, delta, p, None)
        theta = X[0] - delta.map_components(tip[None, :])[0]
        xphys = Series.concat([theta, delta, qd])
        return xphys.map_components(Cp)

    prob = HJIProblem(n=n, m=1, r=r0 + ny, split_fn=split_fn, cost_fn=base.cost,
                      state_names=base.state_names, control_names=base.control_names,
                      disturbance_names=base.disturbance_names
                      + tuple(f"n_{s}" for s in sens.names),
                      description=base.description + f"; sensors {', '.join(sens.names)}")
    k21 = np.hstack([np.zeros((ny, r0)), np.diag(sig)])
    meas = Measurement(ny=ny, h2_fn=h2_fn, k21=k21, names=sens.names)
    info = {"C": Cp, "noise": sig, "reference_gain": Cp[:, 0].copy(), "sensors": sens,
            "arm": arm_}
    return prob, meas, info


def _noise(sens: SensorSet, noise: Sequence[float] | None, ny: int) -> NDArray[np.float64]:
    if noise is None:
        return np.where(sens.noise > 0, sens.noise, DEFAULT_NOISE)
    sig = np.asarray(noise, dtype=float)
    if sig.shape != (ny,) or not np.all(np.isfinite(sig)) or np.any(sig <= 0):
        raise ArgumentError(f"noise: expected {ny} positive noise weights (one per sensor: "
                            f"{', '.join(sens.names)}), got {noise!r}")
    return sig


def _linear_gamma_opt(prob: HJIProblem, meas: Measurement, C: NDArray[np.float64]) -> float:
    """Output-feedback optimum of the linearisation (z = [rho e; u]), to 1e-4 relative."""
    from ..linear.output_feedback import output_feedback_gamma

    F, G, K, Q = prob.linearization()
    n, m, r, ny = prob.n, prob.m, prob.r, meas.ny
    w, V = np.linalg.eigh(0.5 * (Q + Q.T))
    keep = w > 1e-14 * max(1.0, float(np.max(w, initial=0.0)))
    J = (V[:, keep] * np.sqrt(w[keep])).T  # J'J = Q (e, and x_I with integral action)
    p1 = J.shape[0]
    Cz = np.vstack([J, np.zeros((m, n))])
    Dz = np.zeros((p1 + m, r + m))
    Dz[p1:, r:] = np.eye(m)
    Dy = np.hstack([meas.k21, np.zeros((ny, m))])
    plant = (F, np.hstack([K, G]), np.vstack([Cz, C]), np.vstack([Dz, Dy]))
    return float(output_feedback_gamma(plant, ny, m, rtol=1e-4)[1])


def ch5_observer_controller(arm: ArmModel | None = None, *, order: int,
                            gamma: float | None = None, gamma_factor: float = 2.0,
                            sensors: Sequence[object] | SensorSet = DEFAULT_SENSORS,
                            weight: float = 1.0, noise: Sequence[float] | None = None,
                            friction: bool | None = False,
                            allow_coupling_failure: bool = False,
                            integral_weight: float | None = None,
                            integral_noise: float = DEFAULT_NOISE) -> ArmObserverDesign:
    """Observer-based controller in the Ch. 5 setting (:func:`ch5_observer_problem`).

    ``xi`` are design coordinates (5.3) in error form; feed the controller
    ``y_sensor - reference_gain * y_ref``.  ``gamma=None``: ``gamma_factor`` times the
    output-feedback optimum of the linearisation.  ``integral_weight``: integral action on
    the tip error as in :func:`arm_observer_controller`.
    """
    prob, meas, info = ch5_observer_problem(arm, sensors=sensors, weight=weight, noise=noise,
                                            friction=friction)
    src = None
    if integral_weight is not None:
        prob, meas, src = _integrate_tip(prob, meas, info, integral_weight, integral_noise)
    Clin = meas.h2(1).block(1).T.copy()
    gopt = _linear_gamma_opt(prob, meas, Clin)
    g = (check_scalar("gamma_factor", gamma_factor, low=1.0) * gopt if gamma is None
         else check_scalar("gamma", gamma, positive=True))
    oc = design_observer_controller(prob, meas, gamma=g, order=order,
                                    allow_coupling_failure=allow_coupling_failure)
    return ArmObserverDesign(controller=oc, arm=info["arm"], coordinates="design", T=None,
                             sensors=info["sensors"], C=Clin, noise=info["noise"],
                             reference_gain=info["reference_gain"], gamma_opt=gopt,
                             problem=prob, measurement=meas,
                             integral=None if src is None else IntegralObserverController(
                                 observer=oc, source=src))
