"""experiments.feedback (chapter fb): the loops it compares, its noise and its hook for (c)."""

from __future__ import annotations

import control
import numpy as np

from flexhinf.experiments import feedback as FB
from flexhinf.experiments import steps
from flexhinf.models import default_arm
from flexhinf.models.sensors import sensor_set
from flexhinf.sim import controllers as C
from flexhinf.sim.closed_loop import ClosedLoop, simulate


def _cfg(ch):
    s = {k: v for k, v in FB.SETTINGS[ch].items() if k != "design_modes"}
    return steps.config(order=1, **s, horizon=5.0)


def test_ch5_uses_the_primary_additive_reading():
    assert FB.SETTINGS["ch5"]["disturbance"] == "additive"
    assert _cfg("ch5")["disturbance"] == "additive"


def test_noisy_state_loop_has_noise_on_the_regulated_output_only():
    cfg = _cfg("ch5")
    loop = FB._state_loop(cfg, 1.0, noisy=True)
    quiet = FB._state_loop(cfg, 1.0)
    assert quiet.noise is None and loop.noise is not None
    S = loop.noise.samples
    assert S.shape[1] == loop.controller.n_inputs
    assert np.std(S[:, 0]) > 0 and np.all(S[:, 1:] == 0.0)
    assert loop.noise.t_end >= cfg["horizon"]
    out = FB._measured_loop(cfg, 1, 1.0, noisy=True)
    np.testing.assert_array_equal(out.noise.std, [s["noise"] for s in FB.SENSORS])


class _LinearObserver:
    """Observer-based linear controller in the polynomials() contract (variables xi, y)."""

    def __init__(self, A, B, Cm, K, L):
        self.Ak, self.L, self.K = A - B @ K - L @ Cm, L, K

    def polynomials(self):
        n, ny = self.Ak.shape[0], self.L.shape[1]
        return (np.eye(n + ny, dtype=np.int64), np.vstack([self.Ak.T, self.L.T]),
                np.eye(n, dtype=np.int64), -self.K.T)


def test_nonlinear_hook_runs_an_observer_controller_like_the_linear_one():
    # the hook's loop with a linear observer written as polynomials = the same observer as a
    # LinearController on the same sensors (independent route through the simulator)
    cfg = _cfg("ch5")
    arm = default_arm(1)
    A, B = arm.linearization()
    Cm, _ = sensor_set(list(FB.SENSORS)).linear(arm)
    K = np.asarray(control.lqr(A, B, np.diag([100.0, 1, 1, 1]), np.eye(1))[0])
    L = np.asarray(control.lqr(A.T, Cm.T, np.eye(arm.n), 1e-2 * np.eye(3))[0]).T
    loop = FB.nonlinear_output_loop(cfg, _LinearObserver(A, B, Cm, K, L), 0.5)
    ref = ClosedLoop.build(loop.plant, C.LinearController(
        A - B @ K - L @ Cm, L, -K, np.zeros((1, 3)), measurement=loop.controller.measurement),
        reference=loop.reference, torque_limit=loop.torque_limit, torque_mode=loop.torque_mode,
        perturbation=loop.perturbation)
    kw = dict(t_final=3.0, rtol=1e-10, atol=1e-12, deflection_bound=None)
    a, b = simulate(loop, **kw), simulate(ref, **kw)
    assert a.status == b.status and a.reached_end
    assert np.max(np.abs(a.tip_rad - b.tip_rad)) < 1e-7



def test_nl_scan_by_run_mode():
    # the budget rule of experiments.feedback: --fast searches NL_SCAN only, the default and
    # full runs NL_SCAN_DEFAULT, which contains every --fast pair (so no claim loses its scan)
    from pathlib import Path

    from flexhinf.experiments.base import RunContext

    fast = FB.nl_scan(RunContext(mode="fast", out_dir=Path(".")))
    default = FB.nl_scan(RunContext(mode="default", out_dir=Path(".")))
    assert fast == FB.NL_SCAN == (("ch5", 3),)
    assert default == FB.NL_SCAN_DEFAULT and set(fast) <= set(default)
    assert ("ch5", 5) in default
    # the noisy searches: none in --fast (its budget), a subset of the searched pairs otherwise
    assert FB.nl_scan_noise(RunContext(mode="fast", out_dir=Path("."))) == ()
    noisy = FB.nl_scan_noise(RunContext(mode="default", out_dir=Path(".")))
    assert noisy == FB.NL_SCAN_NOISE_DEFAULT and set(noisy) <= set(default)
