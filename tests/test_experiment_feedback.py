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
    # the budget rule of experiments.feedback: --fast searches NL_SCAN only, the default run
    # NL_SCAN_DEFAULT, which contains every --fast pair (so no claim loses its scan), and
    # --full every (chapter, order) pair with and without noise (issue 15 item 4)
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
    assert ("ch7", 3) in default
    every = {(c, k) for c in ("ch5", "ch7") for k in FB.NONLINEAR_ORDERS}
    full = RunContext(mode="full", out_dir=Path("."))
    assert set(FB.nl_scan(full)) == every == set(FB.nl_scan_noise(full))
    assert set(default) <= every and set(noisy) <= every


def _dp5_real_axis_bound():
    # the Dormand-Prince 5(4) stability function (Hairer & Wanner II, IV.2: the degree-6
    # polynomial sum_{k<=5} z^k/k! + z^6/600 of the 7-stage FSAL pair); its root of |R| = 1
    # on the negative real axis (-3.3066...) found by bisection here
    from math import factorial

    def R(x):
        return sum(x ** k / factorial(k) for k in range(6)) + x ** 6 / 600

    lo, hi = -4.0, -3.0  # |R(-4)| > 1, |R(-3)| < 1
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if abs(R(mid)) > 1 else (lo, mid)
    return hi


def test_ch7_nonlinear_output_loop_is_step_limited_by_its_fast_observer_mode():
    # the diagnosis of the module docstring: the Ch. 7 order-3 observer loop has one fast real
    # mode (Jacobian of the closed loop by central differences at the end of a settled run)
    # and DP5 takes the steps its stability bound allows on it: steps ~ T |lambda| / 3.3066
    # (independent: the stability polynomial above), ~10x those of the state-feedback loop
    d = FB._nl_design("ch7", 3, 5.0)
    cfg = _cfg("ch7")
    loop = FB.nonlinear_output_loop(cfg, d, 1.0)
    r = simulate(loop, t_final=5.0, deflection_bound=None)
    assert r.status == "settled" or r.reached_end
    z, t = np.array(r.z_end, dtype=float), 5.0
    J = np.empty((z.size, z.size))
    for i in range(z.size):
        h = 1e-6 * max(1.0, abs(z[i]))
        e = np.zeros(z.size)
        e[i] = h
        J[:, i] = (loop.rhs(t, z + e) - loop.rhs(t, z - e)) / (2 * h)
    lam = np.linalg.eigvals(J)
    fast = lam[np.argmax(np.abs(lam))]
    assert abs(fast.imag) < 1e-6 * abs(fast) and fast.real < -2000  # one fast real mode
    # the next fastest are the arm's deflection modes (|lambda| < 400 /s)
    assert np.sort(np.abs(lam))[-2] < 400
    predicted = 5.0 * abs(fast.real) / abs(_dp5_real_axis_bound())
    assert abs(r.n_steps - predicted) < 0.05 * predicted
    sf = simulate(steps.closed_loop(steps.config(
        order=3, **{k: v for k, v in FB.SETTINGS["ch7"].items() if k != "design_modes"},
        horizon=5.0), 1.0), t_final=5.0, deflection_bound=None)
    assert sf.n_steps < 0.25 * r.n_steps
