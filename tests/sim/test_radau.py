"""The compiled Radau IIA (5) integrator (sim/_radau.py, ``simulate(method="radau")``):
accuracy against independent references (matrix exponential, SciPy's solve_ivp), the
property that the error falls with rtol, the batch path and the method argument."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from flexhinf.exceptions import SimulationSetupError
from flexhinf.models import default_arm
from flexhinf.sim import controllers as C
from flexhinf.sim import signals as S
from flexhinf.sim import standins as SI
from flexhinf.sim._radau import lu_factor, lu_solve
from flexhinf.sim.closed_loop import ClosedLoop, LinearPlant, simulate, simulate_batch

A_PLANT = np.array([[0.0, 1.0], [-4.0, -0.4]])
B_PLANT = np.array([0.0, 1.0])


def _stiff_linear_loop(fast: float = 3000.0) -> tuple[ClosedLoop, np.ndarray]:
    """Oscillator x'' = -4 x - 0.4 x' + u with a controller that filters the position through
    a fast first-order lag (pole -fast): eta' = -fast eta + fast x1, u = -2 eta - x2.
    Returns the loop and its closed-loop matrix (assembled here by hand)."""
    F = np.array([[-fast]])
    G = np.array([[fast, 0.0]])
    Cc = np.array([[-2.0]])
    Dc = np.array([[0.0, -1.0]])
    ctrl = C.LinearController(F, G, Cc, Dc, measurement=C.physical(2, e_ref=np.zeros(2)))
    loop = ClosedLoop.build(LinearPlant(A_PLANT, B_PLANT), ctrl)
    Acl = np.zeros((3, 3))
    Acl[:2, :2] = A_PLANT + np.outer(B_PLANT, Dc[0])
    Acl[:2, 2] = B_PLANT * Cc[0, 0]
    Acl[2, :2] = G[0]
    Acl[2, 2] = F[0, 0]
    return loop, Acl


def _expm_solution(Acl: np.ndarray, z0: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.array([scipy.linalg.expm(Acl * tk) @ z0 for tk in t])


def test_lu_factor_solve_real_and_complex_against_numpy():
    # reference: numpy.linalg.solve (LAPACK gesv) on random well-conditioned systems
    rng = np.random.default_rng(3)
    for dtype in (np.float64, np.complex128):
        A = rng.standard_normal((9, 9)) + 3 * np.eye(9)
        if dtype is np.complex128:
            A = A + 1j * rng.standard_normal((9, 9))
        b = rng.standard_normal(9).astype(dtype)
        LU = A.astype(dtype).copy()
        piv = np.zeros(9, dtype=np.int64)
        assert lu_factor(LU, piv)
        x = b.copy()
        lu_solve(LU, piv, x)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)
    assert not lu_factor(np.zeros((3, 3)), np.zeros(3, dtype=np.int64))  # singular


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_stiff_linear_loop_matches_matrix_exponential(rtol):
    # reference: z(t) = expm(A_cl t) z0 (scipy.linalg.expm), closed-loop eigenvalue -3000
    loop, Acl = _stiff_linear_loop()
    assert np.min(np.linalg.eigvals(Acl).real) < -2900  # the stiff mode is there
    z0 = np.array([1.0, 0.0, 0.0])
    r = simulate(loop, t_final=5.0, x0=z0[:2], rtol=rtol, atol=rtol * 1e-3, dt_out=0.05,
                 method="radau")
    assert r.reached_end and r.method == "radau"
    ref = _expm_solution(Acl, z0, r.t)
    err = np.max(np.abs(np.c_[r.x, r.eta] - ref))
    # global error of an error-per-step controlled method: a small multiple of rtol here
    # (|z| <= 1 on the run)
    assert err < 20 * rtol
    # the implicit method is not bound by the stiff mode's stability limit
    # (explicit DP5 needs >= 5 s * 3000 / 3.3 ~ 4500 steps)
    d = simulate(loop, t_final=5.0, x0=z0[:2], rtol=rtol, atol=rtol * 1e-3, dt_out=0.05)
    assert d.method == "dp5" and d.n_jacobians == 0 and d.n_lu == 0
    assert d.n_steps > 4000
    assert r.n_steps < d.n_steps / 4
    assert 1 <= r.n_jacobians <= r.n_steps and 1 <= r.n_lu


@settings(max_examples=8, deadline=None)
@given(fast=st.floats(100.0, 2e4), x10=st.floats(-2.0, 2.0), x20=st.floats(-2.0, 2.0))
def test_error_decreases_with_rtol(fast, x10, x20):
    # property: against the matrix exponential, the error at rtol 1e-4 exceeds the one at
    # rtol 1e-7, which exceeds the one at 1e-10; the last is below 1e-7 (|z0| <= 2 sqrt 2)
    loop, Acl = _stiff_linear_loop(fast)
    z0 = np.array([x10, x20, 0.0])
    errs = []
    for rt in (1e-4, 1e-7, 1e-10):
        r = simulate(loop, t_final=3.0, x0=z0[:2], rtol=rt, atol=rt * 1e-2, dt_out=0.1,
                     method="radau")
        assert r.reached_end
        errs.append(np.max(np.abs(np.c_[r.x, r.eta] - _expm_solution(Acl, z0, r.t))))
    if max(abs(x10), abs(x20)) > 1e-3:
        assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-7


def test_nonlinear_state_feedback_loop_matches_dop853_and_dp5():
    # references: scipy.integrate.solve_ivp(method="DOP853", rtol=1e-11) of ClosedLoop.rhs,
    # and our DP5 at rtol 1e-11 (6-mode arm with friction, LQR state feedback, 1 rad step)
    arm = default_arm(6)
    loop = ClosedLoop.build(arm, SI.lqr_feedback(arm), reference=S.step(1.0))
    kw = dict(t_final=3.0, dt_out=0.05, deflection_bound=None)
    r = simulate(loop, rtol=1e-9, atol=1e-11, method="radau", **kw)
    assert r.reached_end
    ref = solve_ivp(loop.rhs, (0.0, 3.0), np.zeros(loop.n_states), method="DOP853",
                    rtol=1e-11, atol=1e-13, t_eval=r.t)
    assert ref.success
    zr = np.c_[r.x, r.eta]
    scale = np.max(np.abs(ref.y), axis=1)  # per-component size
    assert np.max(np.abs(zr - ref.y.T) / np.maximum(scale, 1e-3)) < 1e-6
    d = simulate(loop, rtol=1e-11, atol=1e-13, **kw)
    assert np.max(np.abs(r.tip_rad - d.tip_rad)) < 1e-7
    assert np.max(np.abs(r.u - d.u)) < 1e-5 * max(1.0, np.max(np.abs(d.u)))


@pytest.fixture(scope="module")
def ch7_output_loop() -> ClosedLoop:
    """The Ch. 7 order-3 observer loop of bench/sim_output_feedback.py (fb.ch7.output_nl3)."""
    from flexhinf.experiments import feedback as FB
    from flexhinf.experiments import steps as ST
    from flexhinf.hji.arm_output_feedback import arm_observer_controller

    ch7 = {k: v for k, v in FB.SETTINGS["ch7"].items() if k != "design_modes"}
    cfg7 = ST.config(order=1, **ch7)
    rho = float(cfg7["weight"])
    d7 = arm_observer_controller(order=3, weight=rho, integral_weight=rho,
                                 gamma_factor=FB.GAMMA_FACTOR,
                                 modes=int(FB.SETTINGS["ch7"]["design_modes"]))
    return FB.nonlinear_output_loop(cfg7, d7, 1.0)


@pytest.mark.slow
def test_ch7_observer_loop_matches_scipy_radau_and_dp5(ch7_output_loop):
    # references: scipy.integrate.solve_ivp(method="Radau", rtol=1e-11) of ClosedLoop.rhs
    # (SciPy's own implementation, Python, numerical Jacobian) and our DP5 at rtol 1e-11;
    # the loop has a real closed-loop mode near -3690 /s (bench/results/sim_output_feedback.md)
    loop = ch7_output_loop
    T = 1.0
    kw = dict(t_final=T, dt_out=0.02, deflection_bound=None)
    r = simulate(loop, rtol=1e-9, atol=1e-11, method="radau", **kw)
    assert r.reached_end
    ref = solve_ivp(loop.rhs, (0.0, T), np.zeros(loop.n_states), method="Radau",
                    rtol=1e-11, atol=1e-13, t_eval=r.t)
    assert ref.success
    zr = np.c_[r.x, r.eta]
    scale = np.maximum(np.max(np.abs(ref.y), axis=1), 1e-3)
    assert np.max(np.abs(zr - ref.y.T) / scale) < 1e-6
    d = simulate(loop, rtol=1e-11, atol=1e-13, **kw)
    assert np.max(np.abs(zr - np.c_[d.x, d.eta]) / scale) < 1e-6
    # the point of the method: at a moderate tolerance DP5 is held by the stability bound of
    # that mode (T |lambda| / 3.3066 = 1116 steps for the real-axis bound of DP5), Radau is
    # not (500 against 1124 steps measured); at rtol 1e-9 both are accuracy-limited in this
    # transient and Radau takes more steps than DP5 (the saving is over the long run, see
    # bench/sim_output_feedback.py)
    d6 = simulate(loop, rtol=1e-6, atol=1e-9, **kw)
    r6 = simulate(loop, rtol=1e-6, atol=1e-9, method="radau", **kw)
    assert d6.n_steps > 1000
    assert r6.n_steps < d6.n_steps / 2


@pytest.mark.slow
def test_batch_radau_matches_single_runs():
    # the batch kernel runs the same integrator: bitwise-equal trajectories per run
    # (slow only on a cold numba cache: compiling the parallel batch kernel takes ~1 min)
    loop, _ = _stiff_linear_loop()
    X0 = np.array([[1.0, 0.0], [0.0, 1.0], [-0.5, 0.3]])
    b = simulate_batch(loop, t_final=2.0, x0=X0, dt_out=0.1, method="radau", threads=1)
    assert b.method == "radau"
    for k in range(3):
        r = simulate(loop, t_final=2.0, x0=X0[k], dt_out=0.1, method="radau")
        np.testing.assert_array_equal(b.x[k], r.x)
        assert b.n_steps[k] == r.n_steps and b.status[k] == r.status
    d = simulate_batch(loop, t_final=2.0, x0=X0, dt_out=0.1, threads=1)
    assert d.method == "dp5"


@pytest.mark.parametrize("bad", ["rk45", "Radau", "", None, 3])
def test_bad_method_is_a_specific_error(bad):
    loop, _ = _stiff_linear_loop()
    with pytest.raises(SimulationSetupError, match="method: must be one of 'dp5', 'radau'"):
        simulate(loop, t_final=1.0, method=bad)
    with pytest.raises(SimulationSetupError, match="method: must be one of 'dp5', 'radau'"):
        simulate_batch(loop, t_final=1.0, method=bad)
