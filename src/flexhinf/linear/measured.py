r"""Linear H-infinity set-point regulator from measured outputs only (thesis Ch. 8).

The state-feedback regulators of Ch. 5 / Ch. 7 use every modal amplitude and rate; this one
uses a :class:`~flexhinf.models.sensors.SensorSet` (e.g. hub angle, hub velocity, tip
position).  Design model: the arm linearised at the origin in the physical coordinates of
(2.10), ``x' = A x + B (u + d)``, with an integrator of the tip error ``xi' = e = y_tip - r``
(the internal model of a step, Def. 6.1) and the generalised plant (inputs ``[w; u]``, outputs
``[z; y]``)::

    w = [d / w_d; n; n_xi]                       (torque disturbance, sensor noise)
    z = [rho e; rho_xi xi; r_u u]
    y = [C_s x + diag(sigma) n; xi + sigma_xi n_xi]

``xi`` is the controller's own state, so it is measured exactly; the small noise weight
``sigma_xi`` only makes D21 full row rank (assumption A2 of the two-Riccati synthesis).  The
controller is :func:`~flexhinf.linear.output_feedback.hinf_output_feedback` at
``gamma = gamma_factor * gamma_opt``; the returned regulator has the states
``[xi, x_K]`` and is driven by the sensor vector minus the reference on the angle sensors
(hub angle and tip position equal r at the set point), the form of
:class:`flexhinf.sim.controllers.LinearController`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ..models.arm import ArmModel
from ..models.sensors import SensorSet, sensor_set
from ..validation import check_scalar
from .output_feedback import OutputFeedbackResult, hinf_output_feedback

__all__ = ["MeasuredRegulator", "measured_regulator"]


@dataclass(frozen=True)
class MeasuredRegulator:
    """A linear output-feedback set-point regulator.

    Attributes
    ----------
    A, B, C, D : ndarray
        ``eta' = A eta + B s``, ``u = C eta + D s`` with ``eta = [xi, x_K]`` and
        ``s = y_sensors - r e_ref``.
    e_ref : ndarray (p,)
        Where the reference enters s (1 on angle sensors in rad, L0 on the tip in m).
    sensors : SensorSet
    synthesis : OutputFeedbackResult
        The H-infinity design (gamma, gamma_opt, independently checked closed-loop norm).
    design_arm : ArmModel
    settings : dict
        Weights and noise levels used.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    e_ref: NDArray[np.float64]
    sensors: SensorSet
    synthesis: OutputFeedbackResult
    design_arm: ArmModel
    settings: dict


def measured_regulator(design_arm: ArmModel, sensors: Sequence[object] | SensorSet, *,
                       weight: float = 5.0,
                       xi_weight: float | None = None, control_weight: float = 1.0,
                       disturbance_weight: float = 1.0, xi_noise: float = 1e-3,
                       gamma_factor: float = 2.0, gamma: float | None = None
                       ) -> MeasuredRegulator:
    """Design the regulator described in the module docstring.

    Parameters
    ----------
    design_arm
        The design model (e.g. ``default_arm(3, friction=False)``).
    sensors
        A :class:`SensorSet` or its configuration (names / tables); must contain
        ``tip_position`` (the regulated output) and must not contain ``tip_acceleration``
        (a feedthrough the simulator's measurement does not carry); every sensor needs a
        positive ``noise`` (the design's noise weights; A2).
    weight, xi_weight, control_weight
        ``rho``, ``rho_xi`` (default ``rho``) and ``r_u`` in z.
    disturbance_weight
        ``w_d``: the torque disturbance is ``w_d`` times the first disturbance input.
    xi_noise
        ``sigma_xi`` (see the module docstring).
    gamma_factor
        Design at this multiple of the optimal level (>= 1).
    gamma
        Design at this level instead (must be above the output-feedback optimum;
        ``gamma_factor`` is then ignored).

    Raises
    ------
    ArgumentError
        Missing tip_position, a tip_acceleration sensor, a zero noise level.
    NotDetectableError, SynthesisAssumptionError, InfeasibleGammaError
        From the synthesis (InfeasibleGammaError: ``gamma`` below the optimum, named).
    """
    if not isinstance(design_arm, ArmModel):
        raise ArgumentError(f"design_arm: expected an ArmModel, got {type(design_arm).__name__}")
    ss = sensor_set(sensors)
    if "tip_position" not in ss.names:
        raise ArgumentError(f"sensors: the regulated output tip_position must be measured "
                            f"(got {', '.join(ss.names)})")
    if "tip_acceleration" in ss.names:
        raise ArgumentError("sensors: tip_acceleration (a measurement with feedthrough) is not "
                            "supported by the set-point regulator yet")
    if np.any(ss.noise <= 0):
        bad = [s.name for s in ss.sensors if s.noise <= 0]
        raise ArgumentError(f"sensors: every sensor needs a positive noise level for the "
                            f"design (assumption A2 of the synthesis); zero for {bad}")
    rho = check_scalar("weight", weight, positive=True)
    rho_xi = rho if xi_weight is None else check_scalar("xi_weight", xi_weight, positive=True)
    ru = check_scalar("control_weight", control_weight, positive=True)
    wd = check_scalar("disturbance_weight", disturbance_weight, positive=True)
    sxi = check_scalar("xi_noise", xi_noise, positive=True)
    gf = check_scalar("gamma_factor", gamma_factor, low=1.0)
    ss.check_detectable(design_arm)

    A, Bu = design_arm.linearization()
    n, p = design_arm.n, len(ss)
    Cs, _ = ss.linear(design_arm)
    k_tip = ss.names.index("tip_position")
    tip_unit_m = ss.sensors[k_tip].unit == "m"
    L0 = design_arm.structure.length
    c_tip = Cs[k_tip] / (L0 if tip_unit_m else 1.0)        # tip error in rad
    na = n + 1
    Aa = np.zeros((na, na))
    Aa[:n, :n] = A
    Aa[n, :n] = c_tip
    Ba = np.zeros((na, 1))
    Ba[:n] = Bu
    nw = 1 + p + 1
    B1 = np.zeros((na, nw))
    B1[:n, 0] = wd * Bu[:, 0]
    C1 = np.zeros((3, na))
    C1[0, :n] = rho * c_tip
    C1[1, n] = rho_xi
    D12 = np.array([[0.0], [0.0], [ru]])
    C2 = np.zeros((p + 1, na))
    C2[:p, :n] = Cs
    C2[p, n] = 1.0
    D21 = np.zeros((p + 1, nw))
    D21[:p, 1:1 + p] = np.diag(ss.noise)
    D21[p, 1 + p] = sxi
    Bfull = np.hstack([B1, Ba])
    Cfull = np.vstack([C1, C2])
    Dfull = np.zeros((3 + p + 1, nw + 1))
    Dfull[:3, nw:] = D12
    Dfull[3:, :nw] = D21
    if gamma is not None:
        g = check_scalar("gamma", gamma, positive=True)
        syn = hinf_output_feedback((Aa, Bfull, Cfull, Dfull), p + 1, 1, gamma=g)
    else:
        syn0 = hinf_output_feedback((Aa, Bfull, Cfull, Dfull), p + 1, 1)
        syn = hinf_output_feedback((Aa, Bfull, Cfull, Dfull), p + 1, 1,
                                   gamma=gf * syn0.gamma_opt) if gf > 1.0 else syn0
    AK, BK, CK, DK = syn.A, syn.B, syn.C, syn.D
    nk = AK.shape[0]
    # controller states eta = [xi, x_K]; input s = y_sensors - r e_ref
    Ac = np.zeros((1 + nk, 1 + nk))
    Ac[1:, 0] = BK[:, p]
    Ac[1:, 1:] = AK
    Bc = np.zeros((1 + nk, p))
    Bc[0, k_tip] = 1.0 / (L0 if tip_unit_m else 1.0)
    Bc[1:] = BK[:, :p]
    Cc = np.hstack([DK[:, p:p + 1], CK])
    Dc = DK[:, :p]
    e_ref = np.zeros(p)
    for k, s in enumerate(ss.sensors):
        if s.name == "hub_angle":
            e_ref[k] = 1.0
        elif s.name == "tip_position":
            e_ref[k] = L0 if tip_unit_m else 1.0
    settings = dict(weight=rho, xi_weight=rho_xi, control_weight=ru,
                    disturbance_weight=wd, xi_noise=sxi, gamma_factor=gf,
                    noise=ss.noise.tolist(), sensors=list(ss.labels))
    return MeasuredRegulator(A=Ac, B=Bc, C=Cc, D=Dc, e_ref=e_ref, sensors=ss, synthesis=syn,
                             design_arm=design_arm, settings=settings)
