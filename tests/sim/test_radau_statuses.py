"""Radau runs end with the same statuses as DP5 runs on cases that trigger each of them
(the cases and their independent reasons are those of test_closed_loop / test_validity)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexhinf.models import default_arm
from flexhinf.models.arm import ArmModel
from flexhinf.params import ArmParameters, DampingSpec
from flexhinf.sim import controllers as C
from flexhinf.sim import signals as S
from flexhinf.sim import standins as SI
from flexhinf.sim.closed_loop import ClosedLoop, LinearPlant, simulate
from flexhinf.sim.noise import gaussian_noise
from flexhinf.sim.status import MASS_MARGIN

UNDAMPED = ArmParameters(hub_viscous_friction=0.0, coulomb_amplitude=0.0,
                         damping=DampingSpec(coefficient=0.0))


def _both(loop, **kw):
    return simulate(loop, **kw), simulate(loop, method="radau", **kw)


@pytest.fixture(scope="module")
def arm6() -> ArmModel:
    return default_arm(6)


def test_diverged_at_the_analytic_time():
    # analytic: x' = x from 1e-3 reaches the bound 1e3 at t = ln(1e6) = 13.8155 s
    plant = LinearPlant(np.array([[1.0]]), np.array([1.0]))
    loop = ClosedLoop.build(plant, C.LinearController.state_feedback(
        [[0.0]], measurement=C.physical(1)))
    for r in _both(loop, t_final=100.0, x0=[1e-3], divergence_bound=1e3, rtol=1e-10,
                   atol=1e-14):
        assert r.status == "diverged" and "divergence bound" in r.message
        assert abs(r.t_end - math.log(1e6)) < 0.05  # first accepted step beyond the bound


def test_saturated_unstable_plant_threshold_same_statuses():
    # analytic: x' = x + sat(u), u = -2 (x - A), |u| <= 1 holds x iff A < 0.5
    plant = LinearPlant(np.array([[1.0]]), np.array([1.0]))
    ctrl = C.LinearController.state_feedback([[2.0]], measurement=C.physical(1))
    for amp, expect in ((0.45, "not_settled"), (0.55, "diverged")):
        loop = ClosedLoop.build(plant, ctrl, reference=S.step(amp), torque_limit=1.0)
        d, r = _both(loop, t_final=40.0, divergence_bound=1e3)
        assert d.status == r.status == expect
    d, r = _both(ClosedLoop.build(plant, ctrl, reference=S.step(0.45), torque_limit=1.0),
                 t_final=40.0)
    assert abs(r.x[-1, 0] - 0.9) < 1e-6  # equilibrium x = 2 A


def test_torque_stop_state_bound_and_max_steps(arm6):
    stop = ClosedLoop.build(arm6, SI.lqr_feedback(arm6), reference=S.step(1.0),
                            torque_limit=2.0, torque_mode="stop")
    d, r = _both(stop, t_final=5.0)
    assert d.status == r.status == "limit" and "torque limit" in r.message
    # the LQR torque of a 1 rad step exceeds 2 N m at once: both stop in the first steps
    assert r.t_end < 0.05 and d.t_end < 0.05
    sat = ClosedLoop.build(arm6, SI.lqr_feedback(arm6), reference=S.step(1.0),
                           torque_limit=2.0)
    d, r = _both(sat, t_final=5.0)
    assert r.reached_end and np.max(np.abs(r.u)) <= 2.0 + 1e-12 and r.saturated_steps > 0
    loop = ClosedLoop.build(arm6, SI.lqr_feedback(arm6), reference=S.step(1.0))
    d, r = _both(loop, t_final=5.0, state_bound=0.5)
    assert d.status == r.status == "limit" and "state bound" in r.message
    assert abs(r.t_end - d.t_end) < 0.05  # the hub angle crosses 0.5 rad at one time
    d, r = _both(loop, t_final=10.0, max_steps=50)
    assert d.status == r.status == "integration_failed" and "max_steps" in r.message
    assert r.n_steps == 50


def test_deflection_bound_is_outside_validity():
    # positive feedback on the 1-mode undamped thesis arm (A + B K unstable): with the 10 %
    # deflection bound the run leaves the model's validity before it diverges
    arm = ArmModel.from_params(UNDAMPED, modes=1, friction=False)
    K = SI.lqr_gain(arm)
    loop = ClosedLoop.build(arm, C.LinearController.state_feedback(
        -K, measurement=C.physical(arm.n)), reference=S.step(0.1))
    d, r = _both(loop, t_final=100.0, divergence_bound=100.0, deflection_bound=0.1)
    assert d.status == r.status == "outside_validity" and "deflection" in r.message
    assert abs(r.t_end - d.t_end) < 0.05 * d.t_end and 0.1 < r.peak_deflection < 0.2
    d, r = _both(loop, t_final=100.0, divergence_bound=100.0, deflection_bound=None)
    assert d.status == r.status == "diverged"


def test_lost_mass_matrix_is_outside_validity():
    # 1-mode arm with N = -nu: M(delta) is singular at |delta| = 0.01 (Sherman-Morrison
    # denominator 1 - nu delta^2 [M0^-1]_00); a push 30 x omega crit drives it there
    arm0 = ArmModel.from_params(UNDAMPED, modes=1, friction=False)
    g0 = float(np.linalg.inv(arm0.structure.M0)[0, 0])
    crit = 0.01
    N = np.array([[-1.0 / (g0 * crit**2)]])
    omega = float(np.max(np.abs(np.linalg.eigvals(arm0.linearization()[0]).imag)))
    st = dataclasses.replace(arm0.structure, N=N, N_fixed=N, N_per_payload=np.zeros_like(N))
    arm = ArmModel(params=arm0.params, modes=arm0.modes, structure=st, friction=False)
    object.__setattr__(arm, "_consts", arm._make_consts())
    loop = ClosedLoop.build(arm, C.LinearController.state_feedback(
        np.zeros((1, arm.n)), measurement=C.physical(arm.n)))
    d, r = _both(loop, t_final=5.0, x0=[0.0, 0.0, 0.0, 30.0 * omega * crit], dt_out=1e-4,
                 deflection_bound=None)
    assert d.status == r.status == "outside_validity" and "mass matrix" in r.message
    assert r.t_end < 0.1 and MASS_MARGIN < r.min_mass_denominator < 0.01
    assert np.all(np.abs(r.x[:, 1]) < crit)


def test_noise_sample_times_are_not_crossed():
    # with measurement noise the step is cut at each 5 ms sample time: over 1 s at least 200
    # accepted steps, and the noisy loop still matches DP5 at tight tolerance
    arm = default_arm(2)
    K = SI.lqr_gain(arm)
    noise = gaussian_noise(np.full(arm.n, 1e-4), t_final=1.0, seed=1)
    loop = ClosedLoop.build(arm, C.LinearController.state_feedback(
        K, measurement=C.physical(arm.n)), reference=S.step(0.2), noise=noise)
    d, r = _both(loop, t_final=1.0, rtol=1e-10, atol=1e-12, deflection_bound=None)
    assert r.reached_end and r.n_steps >= 200
    assert np.max(np.abs(r.x - d.x)) < 1e-7
