"""The observer-based controller for plants not affine in (u, w) (Isidori & Kang 1995; the
general filter equation of :mod:`flexhinf.hji.filter_general`).

Reference values, all independent of the series code:

* the reduction: an affine plant through the general filter equation must give the affine
  (Isidori-Astolfi) result of :mod:`flexhinf.hji.filter_hj` to rounding (the two equations
  are algebraically equal once the state-feedback HJI holds, docs section 2a);
* a scalar plant non-affine in u and w, ``x' = x + x^2/2 + (1 + x/2) sin w + w^2/2 + u +
  u^2/4``: at each x the two HJ equations and their stationarity conditions are a small
  algebraic system in (V_x, u*, w*) and (U_x, w^), solved by ``mpmath.findroot`` at 40 digits
  on the branch through the linearisation; Taylor coefficients by ``mpmath.taylor``.  No
  series arithmetic and no recursion is involved;
* the linear level: the DGKF central controller of the linearised plant
  (:func:`flexhinf.linear.hinf_output_feedback`, itself checked against SLICOT SB10AD).
"""

import mpmath as mp
import numpy as np
import pytest
import sympy as sp

from flexhinf.exceptions import SynthesisAssumptionError
from flexhinf.hji.measurement import measurement_from_sympy
from flexhinf.hji.output_feedback import design_observer_controller
from flexhinf.hji.spec import from_sympy
from flexhinf.linear.output_feedback import hinf_output_feedback
from flexhinf.series import Series

x, u, w, v = sp.symbols("x u w v", real=True)
x1, x2 = sp.symbols("x1 x2", real=True)
GAMMA = 3.0


def _coef(s: Series, d: int) -> float:
    return float(np.ravel(s.block(d))[0]) if d <= s.order and s.blocks[d] is not None else 0.0


# ------------------------------------------------------------------ reduction (affine)
def _affine_two_state():
    f = [x2 + x1**2 / 2 + (1 + x2 / 3) * w,
         -x1 + x1 * x2 / 4 + (1 + x1**2 / 2) * u + 0.5 * w]
    prob = from_sympy([x1, x2], [u], [w, v], f, [x1, x2])
    meas = measurement_from_sympy([x1, x2], [w, v], [x1 + x2**2 / 3], [[0, 1]])
    return prob, meas


@pytest.mark.parametrize("order", [1, 3, 5])
def test_affine_plant_through_the_general_form_gives_the_affine_result(order):
    prob, meas = _affine_two_state()
    a = design_observer_controller(prob, meas, gamma=GAMMA, order=order, filter_form="affine")
    b = design_observer_controller(prob, meas, gamma=GAMMA, order=order, filter_form="general")
    assert (a.filter.form, b.filter.form) == ("affine", "general")
    assert a.status == b.status == "ok"
    for s_a, s_b in ((a.filter.value, b.filter.value), (a.gain, b.gain), (a.drift, b.drift)):
        ref = max(float(np.max(s_a.norms())), 1.0)
        assert float(np.max((s_a - s_b).norms())) <= 1e-12 * ref
    # both residuals vanish through degree k + 1
    assert np.all(b.filter.residual_relative[:-1] < 1e-12)
    # auto takes the affine form here
    assert design_observer_controller(prob, meas, gamma=GAMMA, order=1).filter.form == "affine"


# -------------------------------------------------------------- scalar non-affine plant
def _f_sym(X, U, W):
    return X + X**2 / 2 + (1 + X / 2) * sp.sin(W) + W**2 / 2 + U + U**2 / 4


def _scalar():
    prob = from_sympy([x], [u], [w, v], [_f_sym(x, u, w)], [x])
    meas = measurement_from_sympy([x], [w, v], [x + x**2 / 3], [[0, 1]])
    return prob, meas


def _mf(X, U, W):
    return X + X**2 / 2 + (1 + X / 2) * mp.sin(W) + W**2 / 2 + U + U**2 / 4


def _mf_u(X, U, W):
    return 1 + U / 2


def _mf_w(X, U, W):
    return (1 + X / 2) * mp.cos(W) + W


def _pointwise(X, g):
    """(V_x, u*, U_x, G) at x = X from the pointwise algebraic equations (see module doc).

    HJI: p f + x^2 + u^2 - g^2 w^2 = 0, p f_u + 2u = 0, p f_w - 2 g^2 w = 0;
    filter (U = V + Q): P f(x, 0, w) + x^2 - g^2 h2^2 - g^2 w^2 = 0, P f_w(x, 0, w) = 2 g^2 w;
    G = 2 g^2 h2 / (P - p).  Linearisation: X = Y solve 2X + (g^-2 - 1) X^2 + 1 = 0."""
    if X == 0:
        return mp.mpf(0), mp.mpf(0), mp.mpf(0), 2 * g**2 / (2 * g**2 / _ric(g) - 2 * _ric(g))
    Xr = _ric(g)
    h2 = X + X**2 / 3

    def hji(p, uu, ww):
        return [p * _mf(X, uu, ww) + X**2 + uu**2 - g**2 * ww**2,
                p * _mf_u(X, uu, ww) + 2 * uu, p * _mf_w(X, uu, ww) - 2 * g**2 * ww]

    p, uu, _ = mp.findroot(hji, (2 * Xr * X, -Xr * X, Xr * X / g**2))

    def fil(P, ww):
        return [P * _mf(X, 0, ww) + X**2 - g**2 * h2**2 - g**2 * ww**2,
                P * _mf_w(X, 0, ww) - 2 * g**2 * ww]

    U2 = g**2 / Xr
    P, _ = mp.findroot(fil, (2 * U2 * X, U2 * X / g**2))
    return p, uu, P, 2 * g**2 * h2 / (P - p)


def _ric(g):
    a = 1 / g**2 - 1
    return (-2 - mp.sqrt(4 - 4 * a)) / (2 * a)  # the positive root


def test_scalar_nonaffine_coefficients_match_the_pointwise_solution():
    prob, meas = _scalar()
    k = 5
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=k)
    assert oc.filter.form == "general" and oc.status == "ok"
    with mp.workdps(40):
        g = mp.mpf(GAMMA)
        ref = [mp.taylor(lambda X, i=i: _pointwise(X, g)[i], 0, k) for i in range(4)]
    Vx = oc.state_feedback.value.gradient()
    Qx = oc.filter.value.gradient()
    for d in range(1, k + 1):
        assert _coef(Vx, d) == pytest.approx(float(ref[0][d]), rel=1e-9, abs=1e-11)
        assert _coef(oc.state_feedback.control, d) == pytest.approx(float(ref[1][d]),
                                                                    rel=1e-9, abs=1e-11)
        assert _coef(Qx, d) == pytest.approx(float(ref[2][d] - ref[0][d]), rel=1e-9,
                                             abs=1e-11)
    for d in range(k):
        assert _coef(oc.gain, d) == pytest.approx(float(ref[3][d]), rel=1e-9)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_scalar_nonaffine_residuals_and_gain_error_at_the_predicted_order(order):
    prob, meas = _scalar()
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=order)
    d = oc.to_dict()
    # both equations: exact through degree k + 1, first non-zero residual at k + 2
    assert d["filter_residual"]["lowest_degree"] == order + 2
    assert d["state_feedback_residual"]["lowest_degree"] == order + 2
    assert d["injection_identity_residual"] < 1e-12
    # G to degree k - 1: |G_k(x) - G(x)| = O(x^k), halving x divides the error by ~2^k
    # (x0 small: the coefficients of G grow ~9x per degree, so at 0.02 the next term biases
    # the ratio by ~0.15; measured at 0.005: 1.03, 2.03, 3.03, 4.03, 5.03)
    x0 = 0.005
    with mp.workdps(30):
        exact = {X: float(_pointwise(mp.mpf(X), mp.mpf(GAMMA))[3]) for X in (x0, x0 / 2)}
    e1, e2 = (abs(float(oc.gain.evaluate(np.array([X]))[0, 0]) - exact[X]) for X in (x0, x0 / 2))
    assert np.log2(e1 / e2) == pytest.approx(order, abs=0.08)


def test_scalar_nonaffine_linear_part_is_the_dgkf_central_controller():
    prob, meas = _scalar()
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=3)
    # linearisation: A = 1, B1 = [1, 0], B2 = 1, C1 = [1; 0], D12 = [0; 1], C2 = 1, D21 = [0, 1]
    plant = (np.array([[1.0]]), np.array([[1.0, 0.0, 1.0]]), np.array([[1.0], [0.0], [1.0]]),
             np.array([[0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]]))
    lin = hinf_output_feedback(plant, 1, 1, gamma=GAMMA)
    Ak, Bk, Ck, Dk = oc.linear_controller()
    for s in (0.1j, 1.0j, 3.0 + 1.0j):
        ours = Ck @ np.linalg.solve(s * np.eye(1) - Ak, Bk) + Dk
        ref = lin.C @ np.linalg.solve(s * np.eye(lin.A.shape[0]) - lin.A, lin.B) + lin.D
        assert np.allclose(ours, ref, rtol=1e-9)


def test_scalar_nonaffine_closed_loop_attenuates_and_converges():
    """The conclusion of the theorem, checked by simulation (SciPy solve_ivp of the exact
    non-affine plant with the polynomial controller, independent of the series): from
    x = xi = 0, int |z|^2 <= gamma^2 int |w|^2 for a decaying two-channel disturbance, and
    the loop returns to 0 from x(0) = 0.2 with w = 0."""
    from scipy.integrate import solve_ivp

    prob, meas = _scalar()
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=5)
    Fm, Hm = oc.controller_maps()

    def rhs(t, s, amp):
        X, xi = s[0], s[1]
        w_ = amp * np.sin(2 * t) * np.exp(-t / 4)
        v_ = 0.5 * amp * np.cos(3 * t) * np.exp(-t / 4)
        u_ = Hm(np.array([xi]))[0]
        y = X + X**2 / 3 + v_
        fx = X + X**2 / 2 + (1 + X / 2) * np.sin(w_) + w_**2 / 2 + u_ + u_**2 / 4
        return [fx, Fm(np.array([xi, y]))[0], X * X + u_ * u_, w_ * w_ + v_ * v_]

    sol = solve_ivp(rhs, (0, 40), [0, 0, 0, 0], args=(0.1,), rtol=1e-9, atol=1e-12)
    assert sol.status == 0
    ratio = np.sqrt(sol.y[2, -1] / sol.y[3, -1])
    assert ratio < GAMMA
    sol = solve_ivp(rhs, (0, 30), [0.2, 0, 0, 0], args=(0.0,), rtol=1e-9, atol=1e-12)
    assert abs(sol.y[0, -1]) < 1e-8 and abs(sol.y[1, -1]) < 1e-8


# ------------------------------------------------------------------------ bad input
def test_noise_entering_the_dynamics_nonlinearly_is_refused():
    # the linearisation has no v column (B1 k21' = 0), but f depends on v through w v
    prob = from_sympy([x], [u], [w, v], [_f_sym(x, u, w) + w * v], [x])
    meas = measurement_from_sympy([x], [w, v], [x + x**2 / 3], [[0, 1]])
    with pytest.raises(SynthesisAssumptionError, match=r"noise channels must not drive"):
        design_observer_controller(prob, meas, gamma=GAMMA, order=3)
    # the same through u (a noise-dependent input gain)
    prob = from_sympy([x], [u], [w, v], [_f_sym(x, u, w) + u * v**2], [x])
    with pytest.raises(SynthesisAssumptionError, match=r"f_w k21'"):
        design_observer_controller(prob, meas, gamma=GAMMA, order=3)


# ------------------------------------------------- the Ch. 5 arm with parametric uncertainty
def _ch5(disturbance):
    from flexhinf.hji.arm_output_feedback import ch5_observer_problem
    from flexhinf.hji.measurement import Measurement
    from flexhinf.hji.noise_inputs import with_noise_inputs
    from flexhinf.hji.regulators import ch5_problem

    _, madd, info = ch5_observer_problem()  # its sensors (hub angle, velocity, tip) and h2
    base = ch5_problem(disturbance=disturbance, integrator=False, friction=False)
    ny = madd.ny
    prob = with_noise_inputs(base, ny, names=[f"n_{s}" for s in madd.names])
    k21 = np.hstack([np.zeros((ny, base.r)), np.diag(info["noise"])])
    return prob, Measurement(ny=ny, h2_fn=madd.h2_fn, k21=k21, names=madd.names)


def test_ch5_arm_with_parametric_and_additive_disturbance():
    """Thesis Ch. 5, disturbance (5.6) + (5.9): f is not affine in the parametric w."""
    from flexhinf.hji.filter_general import nonaffine_size

    prob, meas = _ch5("both")
    assert nonaffine_size(prob.split(3)) > 1e-3  # terms of degree 2 and 3 in the inputs
    gamma = 3.714  # twice the output-feedback optimum of the linearisation (1.857)
    oc = design_observer_controller(prob, meas, gamma=gamma, order=3)
    assert oc.filter.form == "general" and oc.status == "ok"
    # both residuals vanish through degree k + 2 = 5 (the arm is odd: no even-degree terms)
    assert np.all(oc.filter.residual_relative < 1e-12)
    assert np.all(oc.state_feedback.residual.relative < 1e-12)
    assert oc.filter.identity_residual < 1e-10
    # linear part: the DGKF central controller of the linearisation (the parametric
    # channels have zero linear input columns)
    F, G, K, _ = prob.linearization()
    C2 = meas.h2(1).block(1).T
    n, r, ny = prob.n, prob.r, meas.ny
    Cz = np.vstack([np.eye(1, n) * 1.0, np.zeros((1, n))])  # z = [rho e; u], rho = 1
    Dz = np.zeros((2, r + 1))
    Dz[1, r] = 1.0
    plant = (F, np.hstack([K, G]), np.vstack([Cz, C2]),
             np.vstack([Dz, np.hstack([meas.k21, np.zeros((ny, 1))])]))
    lin = hinf_output_feedback(plant, ny, 1, gamma=gamma)
    Ak, Bk, Ck, Dk = oc.linear_controller()
    for s in (0.3j, 2.0j, 1.0 + 5.0j):
        ours = Ck @ np.linalg.solve(s * np.eye(n) - Ak, Bk) + Dk
        ref = lin.C @ np.linalg.solve(s * np.eye(lin.A.shape[0]) - lin.A, lin.B) + lin.D
        assert np.allclose(ours, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())


def test_ch5_arm_with_parametric_disturbance_alone_has_no_filter():
    # the parametric w of (5.6) multiplies the state: B1 = 0 at the linearisation, so the
    # filter Riccati equation has no stabilising solution (the rigid mode is not excited)
    prob, meas = _ch5("parametric")
    assert not np.any(prob.linearization()[2])
    with pytest.raises(SynthesisAssumptionError, match="filter Riccati equation has no"):
        design_observer_controller(prob, meas, gamma=4.0, order=3)


def test_ch7_split_is_accepted_as_non_affine_but_y_is_singular():
    """Thesis Ch. 7 (7.26)-(7.29): v = the unmodelled modes as the disturbance.  f is far from
    affine in v, which the general form accepts; with sensors on the design states only
    (e, theta_r', eta) the filter Riccati solution is singular: v does not reach every state
    direction (B1 has rank 6 of 7)."""
    from flexhinf.hji.filter_general import nonaffine_size
    from flexhinf.hji.measurement import measurement_from_matrices
    from flexhinf.hji.noise_inputs import with_noise_inputs
    from flexhinf.hji.regulators import ch7_problem

    prob0 = ch7_problem(friction=False)[0]
    assert nonaffine_size(prob0.split(3)) > 0.1
    assert np.linalg.matrix_rank(prob0.linearization()[2]) == prob0.n - 1
    ny, n = 3, prob0.n
    C = np.zeros((ny, n))
    C[0, 0] = C[1, 1] = C[2, n - 1] = 1.0
    meas = measurement_from_matrices(C, np.hstack([np.zeros((ny, prob0.r)), 1e-3 * np.eye(ny)]))
    with pytest.raises(SynthesisAssumptionError, match="Y is singular"):
        design_observer_controller(with_noise_inputs(prob0, ny), meas, gamma=7.44, order=1)


# ---------------------------------------------------------------- with_noise_inputs
def test_with_noise_inputs_leaves_the_dynamics_unchanged():
    from flexhinf.exceptions import ArgumentError
    from flexhinf.hji.noise_inputs import with_noise_inputs
    from flexhinf.hji.solver import compose_dynamics

    base = from_sympy([x1, x2], [u], [w], [x2 + sp.sin(w) * x1 + u**2, -x1 + w * u], [x1, x2])
    prob = with_noise_inputs(base, 2)
    assert prob.r == 3 and prob.disturbance_names == ("w", "noise_1", "noise_2")
    D = 4
    uu = Series.linear(np.array([[0.3, -0.2]]), D)
    ww = Series.linear(np.array([[0.5, 0.1]]), D)
    nn = Series.linear(np.array([[1.0, 2.0], [-3.0, 0.7]]), D)
    f_new = compose_dynamics(prob, uu, Series.concat([ww, nn]), D)
    f_old = compose_dynamics(base, uu, ww, D)  # reference: the problem without noise inputs
    assert float(np.max((f_new - f_old).norms())) < 1e-14
    assert float(np.max(f_old.norms())) > 0.1
    with pytest.raises(ArgumentError, match="ny: expected a number of noise inputs >= 1"):
        with_noise_inputs(base, 0)
    with pytest.raises(ArgumentError, match="w already name"):
        with_noise_inputs(base, 1, names=["w"])


def test_two_state_nonaffine_equations_hold_pointwise_to_the_predicted_order():
    """Two states, two process disturbances entering through sin w, w^2, w2^2, w w2, a control
    entering through u^2, nonlinear h2 (no closed form).  The filter equation K and the
    injection identity are evaluated pointwise with the exact f and h2 (SymPy lambdify, not
    the series; the maximiser w^ by Newton's method on the exact stationarity condition) and
    the truncated U_x = V_x + Q_x and G: along a ray |K(s x)| = O(s^(k+2)) and
    |Q_x G - 2 gamma^2 h2~'| = O(s^(k+1)).  (Measured log2 ratios, s = 0.01 vs 0.005:
    2.999 / 4.002 / 4.996 for K.)"""
    wb = sp.Symbol("w2", real=True)
    f = [-0.4 * x1 + x2 + 0.7 * x1**2 + (1 + 0.5 * x2) * sp.sin(w) + 0.3 * w**2 * x1,
         0.3 * x1 - 0.8 * x2 + 0.6 * x2**2 * x1 + (1 + 0.4 * x1) * u + 0.5 * u**2 + wb
         + 0.4 * wb**2 + 0.3 * w * wb]
    h2e = x1 + 0.5 * x2**2 - 0.3 * x1 * x2
    prob = from_sympy([x1, x2], [u], [w, wb, v], f, [x1, x2])
    meas = measurement_from_sympy([x1, x2], [w, wb, v], [h2e], [[0, 0, 0.5]])
    g = 4.0
    fw0 = [e.subs({u: 0, v: 0}) for e in f]
    F0 = sp.lambdify((x1, x2, w, wb), fw0)
    Jw = sp.lambdify((x1, x2, w, wb), sp.Matrix(fw0).jacobian([w, wb]))
    Hw = [sp.lambdify((x1, x2, w, wb), sp.hessian(e, [w, wb])) for e in fw0]
    h2f = sp.lambdify((x1, x2), h2e)
    direction = np.array([0.6, -0.8])
    for k in (1, 2, 3):
        oc = design_observer_controller(prob, meas, gamma=g, order=k)
        assert oc.status == "ok" and oc.filter.form == "general"
        Vx = oc.state_feedback.value.gradient()
        Qx = oc.filter.value.gradient()

        def errors(s, Vx=Vx, Qx=Qx, oc=oc):
            X = s * direction
            vx, qx = Vx.evaluate(X), Qx.evaluate(X)
            ux = vx + qx
            c = np.zeros(2)
            for _ in range(30):  # Newton on U_x f_w(x, 0, w) - 2 g^2 w = 0
                grad = ux @ np.array(Jw(*X, *c), float) - 2 * g**2 * c
                hess = sum(ux[i] * np.array(Hw[i](*X, *c), float) for i in range(2))
                c = c - np.linalg.solve(hess - 2 * g**2 * np.eye(2), grad)
            h = h2f(*X) / 0.5  # y~ = y / 0.5
            K = ux @ np.array(F0(*X, *c), float) + X @ X - g**2 * c @ c - g**2 * h * h
            Gy = oc.gain.evaluate(X)[:, 0] / 2.0  # G~ = G / 2
            return abs(K), abs(qx @ Gy - 2 * g**2 * h)

        (k_a, i_a), (k_b, i_b) = errors(0.01), errors(0.005)
        assert np.log2(k_a / k_b) == pytest.approx(k + 2, abs=0.1)
        assert np.log2(i_a / i_b) == pytest.approx(k + 1, abs=0.1)
