"""The observer-based nonlinear H-infinity controller (Isidori & Astolfi 1992).

References used here, all independent of the series code:

* linear-quadratic plants: the DGKF / Glover-Doyle central controller of
  :func:`flexhinf.linear.hinf_output_feedback` (two Riccati equations, loop shifting; verified
  there against SLICOT SB10AD), compared through its transfer function (basis-invariant);
* a scalar nonlinear plant: both Hamilton-Jacobi equations are quadratic in the gradient at
  each x, so V_x, Q_x and G = 2 gamma^2 h2 / Q_x have closed forms (quadratic formula, the
  root with a positive slope); their Taylor coefficients are taken with mpmath.taylor at 50
  digits.
"""

import mpmath as mp
import numpy as np
import pytest
import sympy as sp

from flexhinf.exceptions import (
    ArgumentError,
    CouplingConditionError,
    InfeasibleGammaError,
    NotDetectableError,
    ShapeError,
    SynthesisAssumptionError,
)
from flexhinf.hji.measurement import (
    Measurement,
    measurement_from_matrices,
    measurement_from_sympy,
)
from flexhinf.hji.output_feedback import STATUSES, design_observer_controller
from flexhinf.hji.problem import from_kronecker
from flexhinf.hji.spec import from_sympy
from flexhinf.linear.output_feedback import hinf_output_feedback
from flexhinf.series import Series

x, u, w, v = sp.symbols("x u w v", real=True)


def _tf(A, B, C, D, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


def _linear_case(seed, n=3, m=1, r1=2, ny=1, p1=2):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    B2 = rng.normal(size=(n, m))
    B1 = rng.normal(size=(n, r1))
    C1 = rng.normal(size=(p1, n))
    C2 = rng.normal(size=(ny, n))
    K = np.hstack([B1, np.zeros((n, ny))])  # w = [process; noise]
    D21 = np.hstack([np.zeros((ny, r1)), np.eye(ny)])
    prob = from_kronecker(A, [], B2, Q=C1.T @ C1, K=K)
    meas = measurement_from_matrices(C2, D21)
    Bp = np.hstack([K, B2])
    Cp = np.vstack([C1, np.zeros((m, n)), C2])
    Dp = np.zeros((p1 + m + ny, r1 + ny + m))
    Dp[p1:p1 + m, r1 + ny:] = np.eye(m)
    Dp[p1 + m:, :r1 + ny] = D21
    return prob, meas, (A, Bp, Cp, Dp), ny, m


@pytest.mark.parametrize("seed", [3, 11, 29])
def test_linear_quadratic_case_is_the_dgkf_central_controller(seed):
    prob, meas, plant, ny, m = _linear_case(seed, ny=2 if seed == 29 else 1)
    lin = hinf_output_feedback(plant, ny, m)  # reference: two-Riccati central controller
    oc = design_observer_controller(prob, meas, gamma=lin.gamma, order=3)
    assert oc.status == "ok"
    Ak, Bk, Ck, Dk = oc.linear_controller()
    for s in (0.05j, 0.7j, 2.0 + 1.5j, 10j):
        ours, ref = _tf(Ak, Bk, Ck, Dk, s), _tf(lin.A, lin.B, lin.C, lin.D, s)
        assert np.allclose(ours, ref, rtol=1e-9, atol=1e-11 * np.abs(ref).max())
    assert np.allclose(np.sort_complex(np.linalg.eigvals(Ak)),
                       np.sort_complex(np.linalg.eigvals(lin.A)), rtol=1e-8)
    # coupling diagnostic = the linear tool's rho(XY)/gamma^2
    assert oc.coupling.ratio == pytest.approx(lin.spectral_radius, rel=1e-7)
    # a linear plant: the series stop at the linear / quadratic terms
    Fe, Fc, He, Hc = oc.polynomials()
    assert Fe.sum(axis=1).max() == 1 and He.sum(axis=1).max() == 1


def test_polynomials_interface_layout():
    prob, meas, plant, ny, m = _linear_case(3)
    oc = design_observer_controller(prob, meas, gamma=12.0, order=2)
    Fe, Fc, He, Hc = oc.polynomials()
    n = prob.n
    assert Fe.dtype == np.int64 and He.dtype == np.int64
    assert Fc.dtype == np.float64 and Hc.dtype == np.float64
    assert Fe.shape[1] == n + ny and Fc.shape == (Fe.shape[0], n)
    assert He.shape[1] == n and Hc.shape == (He.shape[0], m)
    Ak, Bk, Ck, _ = oc.linear_controller()
    rng = np.random.default_rng(0)
    xi, y = rng.normal(size=n), rng.normal(size=ny)
    vv = np.concatenate([xi, y])
    F = (Fc * np.prod(vv ** Fe, axis=1)[:, None]).sum(axis=0)
    H = (Hc * np.prod(xi ** He, axis=1)[:, None]).sum(axis=0)
    assert np.allclose(F, Ak @ xi + Bk @ y, rtol=1e-12)
    assert np.allclose(H, Ck @ xi, rtol=1e-12)
    assert oc.status in STATUSES


# ------------------------------------------------------------- scalar nonlinear plant
GAMMA = 3.0


def _scalar():
    prob = from_sympy([x], [u], [w, v], [x + x**2 / 2 + (1 + x / 2) * w + u], [x])
    meas = measurement_from_sympy([x], [w, v], [x + x**2 / 3], [[0, 1]])
    return prob, meas


def _closed_form(X, g):
    """x' = x + x^2/2 + (1 + x/2) w + u, z = (x, u), y = x + x^2/3 + v; all divided by x.

    H1: a p^2 + b p + c = 0 with a = (g1^2/g^2 - 1)/4, b = f, c = x^2 (p = V_x);
    H2: a2 q^2 + b2 q + c2 = 0 with a2 = g1^2/(4 g^2), b2 = f + g1 alpha1,
    c2 = alpha2^2 - g^2 h2^2 (q = Q_x); G = 2 g^2 h2 / q.  Writing b = x beta, c = x^2 kappa,
    the roots with positive slope are p = -x beta (1 + sqrt(1 - 4 a kappa / beta^2)) / (2a)
    (a < 0) and q = -x beta2 (1 - sqrt(1 - 4 a2 kappa2 / beta2^2)) / (2 a2) (kappa2 < 0)."""
    g1 = 1 + X / 2
    beta = 1 + X / 2
    a = (g1**2 / g**2 - 1) / 4
    pt = -beta * (1 + mp.sqrt(1 - 4 * a / beta**2)) / (2 * a)
    a1t, a2t = g1 * pt / (2 * g**2), -pt / 2
    beta2 = beta + g1 * a1t
    kap2 = a2t**2 - g**2 * (1 + X / 3) ** 2
    a2 = g1**2 / (4 * g**2)
    qt = -beta2 * (1 - mp.sqrt(1 - 4 * a2 * kap2 / beta2**2)) / (2 * a2)
    return pt, qt, 2 * g**2 * (1 + X / 3) / qt


def _coef(s: Series, d: int) -> float:
    return float(np.ravel(s.block(d))[0]) if d <= s.order and s.blocks[d] is not None else 0.0


def test_scalar_nonlinear_coefficients_match_closed_form():
    prob, meas = _scalar()
    k = 6
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=k)
    assert oc.status == "ok"
    with mp.workdps(50):
        g = mp.mpf(GAMMA)
        ref = [mp.taylor(lambda X, i=i: _closed_form(X, g)[i], 0, k) for i in range(3)]
    Vx = oc.state_feedback.value.gradient()
    Qx = oc.filter.value.gradient()
    for d in range(1, k + 1):  # V_x = x * pt, degrees 1..k
        assert _coef(Vx, d) == pytest.approx(float(ref[0][d - 1]), rel=1e-10, abs=1e-12)
        assert _coef(Qx, d) == pytest.approx(float(ref[1][d - 1]), rel=1e-10, abs=1e-12)
    for d in range(k):  # G, degrees 0..k-1 (coefficients grow: relative check)
        assert _coef(oc.gain, d) == pytest.approx(float(ref[2][d]), rel=1e-10)
    # controller: u = -V_x / 2
    for d in range(1, k + 1):
        assert _coef(oc.state_feedback.control, d) == pytest.approx(
            -0.5 * float(ref[0][d - 1]), rel=1e-10, abs=1e-12)


def test_scalar_gain_error_shrinks_at_the_truncation_order():
    """|G_k(x) - G(x)| = O(x^k) (G to degree k - 1): halving x divides it by ~2^k."""
    prob, meas = _scalar()
    x0 = 0.02
    with mp.workdps(30):
        exact = {X: float(_closed_form(mp.mpf(X), mp.mpf(GAMMA))[2]) for X in (x0, x0 / 2)}
    for k in (2, 3, 4):
        oc = design_observer_controller(prob, meas, gamma=GAMMA, order=k)
        e1, e2 = (abs(float(oc.gain.evaluate(np.array([X]))[0, 0]) - exact[X])
                  for X in (x0, x0 / 2))
        assert np.log2(e1 / e2) == pytest.approx(k, abs=0.15)


def test_residual_lowest_degree_is_order_plus_two():
    prob, meas = _scalar()
    for k in (1, 2, 4):
        d = design_observer_controller(prob, meas, gamma=GAMMA, order=k).to_dict()
        assert d["filter_residual"]["lowest_degree"] == k + 2
        assert d["state_feedback_residual"]["lowest_degree"] == k + 2
        assert d["injection_identity_residual"] < 1e-12


# ------------------------------------------------------------------------ bad input
def test_wrong_measurement_dimensions():
    prob, _ = _scalar()
    with pytest.raises(ShapeError, match=r"k21 must be \(1, 2\)"):
        design_observer_controller(prob, measurement_from_matrices([[1.0]], [[1.0]]),
                                   gamma=GAMMA, order=2)
    with pytest.raises(ShapeError, match="1 states"):
        design_observer_controller(prob, measurement_from_matrices([[1.0, 0.0]], [[0, 1.0]]),
                                   gamma=GAMMA, order=2)
    offset = Measurement(ny=1, h2_fn=lambda D: Series(1, D, [np.ones((1, 1)), np.ones((1, 1))]),
                         k21=np.array([[0.0, 1.0]]))
    with pytest.raises(ArgumentError, match=r"h2\(0\) must vanish"):
        design_observer_controller(prob, offset, gamma=GAMMA, order=2)


def test_gamma_below_output_feedback_optimum():
    prob, meas = _scalar()
    # linear output-feedback optimum of this plant (independent tool)
    plant = (np.array([[1.0]]), np.array([[1.0, 0.0, 1.0]]),
             np.array([[1.0], [0.0], [1.0]]),
             np.array([[0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]]))
    gopt = hinf_output_feedback(plant, 1, 1).gamma_opt
    # analytic: X = Y = (1 + sqrt(2 - g^-2)) / (1 - g^-2) from 2X + (g^-2 - 1) X^2 + 1 = 0,
    # and rho(XY) = X^2 = g^2 at g = 1 + sqrt(3)
    assert gopt == pytest.approx(1 + np.sqrt(3), rel=1e-6)
    g = 0.97 * gopt
    with pytest.raises(InfeasibleGammaError) as ei:  # CouplingConditionError is a subclass
        design_observer_controller(prob, meas, gamma=g, order=3)
    assert ei.value.gamma_opt == pytest.approx(gopt, rel=1e-4)
    # just below the optimum the filter Riccati exists and the coupling fails
    gc = 0.999 * gopt
    with pytest.raises(CouplingConditionError, match="rho"):
        design_observer_controller(prob, meas, gamma=gc, order=3)
    oc = design_observer_controller(prob, meas, gamma=gc, order=3, allow_coupling_failure=True)
    assert oc.status == "coupling_failed" and oc.coupling.ratio >= 1


def test_undetectable_measurement():
    # x2 is unstable and does not reach y = x1 + v
    A = np.array([[-1.0, 0.0], [0.0, 0.5]])
    prob = from_kronecker(A, [], np.eye(2), K=np.array([[1.0, 0], [1.0, 0]]))
    meas = measurement_from_matrices([[1.0, 0.0]], [[0.0, 1.0]])
    with pytest.raises(NotDetectableError, match="not detectable"):
        design_observer_controller(prob, meas, gamma=10.0, order=2)


def test_noise_driving_the_state_and_rank_deficient_k21():
    prob, _ = _scalar()
    with pytest.raises(SynthesisAssumptionError, match="noise"):
        design_observer_controller(prob, measurement_from_sympy([x], [w, v], [x], [[1, 1]]),
                                   gamma=GAMMA, order=2)
    with pytest.raises(SynthesisAssumptionError, match="full row rank"):
        design_observer_controller(prob, measurement_from_sympy([x], [w, v], [x], [[0, 0]]),
                                   gamma=GAMMA, order=2)


def test_non_affine_plant_is_refused_by_the_affine_filter_form():
    prob = from_sympy([x], [u], [w, v], [x + sp.sin(u) + w], [x])
    meas = measurement_from_sympy([x], [w, v], [x], [[0, 1]])
    with pytest.raises(SynthesisAssumptionError, match="affine in \\(u, w\\).*degree 3"):
        design_observer_controller(prob, meas, gamma=GAMMA, order=3, filter_form="affine")
    with pytest.raises(ArgumentError, match="filter_form: must be one of auto, affine"):
        design_observer_controller(prob, meas, gamma=GAMMA, order=3, filter_form="kang")
    # the default (auto) takes the general form (tests/hji/test_output_feedback_nonaffine.py)
    assert design_observer_controller(prob, meas, gamma=GAMMA, order=3).filter.form == "general"


def test_scalar_controller_vector_field_matches_closed_form():
    """xi' = F0(xi) + G(xi) y with F0 = f + g1 alpha1 + g2 alpha2 - G h2 (k21 w* = 0 here:
    w* has no noise component), alpha1 = g1 V_x / (2 gamma^2), alpha2 = -V_x / 2, all from
    the closed form of _closed_form; compared coefficient by coefficient."""
    prob, meas = _scalar()
    k = 5
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=k)
    Fe, Fc, He, Hc = oc.polynomials()

    def F0(X, g):
        pt, qt, G = _closed_form(X, g)
        p = X * pt
        g1 = 1 + X / 2
        return X + X**2 / 2 + g1 * g1 * p / (2 * g**2) - p / 2 - G * (X + X**2 / 3)

    with mp.workdps(50):
        ref = mp.taylor(lambda X: F0(X, mp.mpf(GAMMA)), 0, k)
    drift = {int(e[0]): c[0] for e, c in zip(Fe, Fc) if e[1] == 0}
    for d in range(k + 1):
        assert drift.get(d, 0.0) == pytest.approx(float(ref[d]), rel=1e-9, abs=1e-11)
    gain = {int(e[0]): c[0] for e, c in zip(Fe, Fc) if e[1] == 1}
    assert set(gain) == set(range(k))
    assert all(e[1] <= 1 for e in Fe)  # affine in y
    assert He[:, 0].tolist() == list(range(1, k + 1))


def test_scalar_closed_loop_attenuates_and_converges():
    """Isidori-Astolfi's conclusion, checked by simulation (SciPy, independent of the series):
    from x = xi = 0 the closed loop satisfies int |z|^2 <= gamma^2 int |w|^2 (here for a
    decaying two-channel disturbance), and it returns to 0 from x(0) = 0.3 with w = 0."""
    from scipy.integrate import solve_ivp

    prob, meas = _scalar()
    oc = design_observer_controller(prob, meas, gamma=GAMMA, order=5)
    Fm, Hm = oc.controller_maps()

    def rhs(t, s, amp):
        x, xi = s[0], s[1]
        w_ = amp * np.sin(2 * t) * np.exp(-t / 4)
        v_ = 0.5 * amp * np.cos(3 * t) * np.exp(-t / 4)
        u_ = Hm(np.array([xi]))[0]
        y = x + x**2 / 3 + v_
        return [x + x**2 / 2 + (1 + x / 2) * w_ + u_, Fm(np.array([xi, y]))[0],
                x * x + u_ * u_, w_ * w_ + v_ * v_]

    sol = solve_ivp(rhs, (0, 40), [0, 0, 0, 0], args=(0.3,), rtol=1e-9, atol=1e-12)
    assert sol.status == 0
    assert np.sqrt(sol.y[2, -1] / sol.y[3, -1]) < GAMMA
    sol = solve_ivp(rhs, (0, 30), [0.3, 0, 0, 0], args=(0.0,), rtol=1e-9, atol=1e-12)
    assert abs(sol.y[0, -1]) < 1e-8 and abs(sol.y[1, -1]) < 1e-8


def test_control_weight_and_noise_scaling_match_dgkf():
    """R != I (u = L^-T u~ inside the solver) and k21 = [0, diag(0.1, 0.3)] (the y~ = T y
    rescaling) on a plant with 2 controls and 2 measurements; reference as above, with
    D12 = [0; L'] (u'Ru = |L'u|^2)."""
    rng = np.random.default_rng(5)
    n, m, r1, ny, p1 = 3, 2, 2, 2, 2
    A, B2, B1 = rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(n, r1))
    C1, C2 = rng.normal(size=(p1, n)), rng.normal(size=(ny, n))
    R = np.array([[4.0, 1.0], [1.0, 2.0]])
    L = np.linalg.cholesky(R)
    K = np.hstack([B1, np.zeros((n, ny))])
    D21 = np.hstack([np.zeros((ny, r1)), np.diag([0.1, 0.3])])
    prob = from_kronecker(A, [], B2, Q=C1.T @ C1, R=R, K=K)
    Dp = np.zeros((p1 + m + ny, r1 + ny + m))
    Dp[p1:p1 + m, r1 + ny:] = L.T
    Dp[p1 + m:, :r1 + ny] = D21
    plant = (A, np.hstack([K, B2]), np.vstack([C1, np.zeros((m, n)), C2]), Dp)
    lin = hinf_output_feedback(plant, ny, m)
    oc = design_observer_controller(prob, measurement_from_matrices(C2, D21), gamma=lin.gamma,
                                    order=2)
    Ak, Bk, Ck, Dk = oc.linear_controller()
    for s in (0.1j, 1j, 5j, 1.0 + 1j):
        ref = _tf(lin.A, lin.B, lin.C, lin.D, s)
        assert np.allclose(_tf(Ak, Bk, Ck, Dk, s), ref, rtol=1e-9,
                           atol=1e-11 * np.abs(ref).max())


def test_non_finite_k21():
    from flexhinf.exceptions import NonFiniteError

    with pytest.raises(NonFiniteError, match="k21"):
        measurement_from_sympy([x], [w, v], [x], [[0, float("nan")]])


def test_two_state_equations_hold_pointwise_to_the_predicted_order():
    """Two states, state-dependent g1 and g2, nonlinear h2 (no closed form).  The filter
    equation H2 and the injection identity are evaluated pointwise with the exact f, g1, g2,
    h2 (SymPy lambdify, not the series) and the truncated V_x, Q_x, G: along a ray,
    |H2(s x)| = O(s^(k+2)) and |Q_x G - 2 gamma^2 h2~'| = O(s^(k+1)), so halving s divides
    them by 2^(k+2) and 2^(k+1)."""
    x1, x2 = sp.symbols("x1 x2", real=True)
    f = [-0.4 * x1 + x2 + 0.7 * x1**2 + (1 + 0.5 * x2) * w,
         0.3 * x1 - 0.8 * x2 + 0.6 * x2**2 * x1 + (1 + 0.4 * x1) * u]
    h2e = x1 + 0.5 * x2**2 - 0.3 * x1 * x2
    prob = from_sympy([x1, x2], [u], [w, v], f, [x1, x2])
    meas = measurement_from_sympy([x1, x2], [w, v], [h2e], [[0, 0.5]])
    g = 4.0
    zero = {u: 0, w: 0, v: 0}
    f0 = sp.lambdify((x1, x2), [e.subs(zero) for e in f])
    g1 = sp.lambdify((x1, x2), [[sp.diff(e, s) for s in (w, v)] for e in f])
    g2 = sp.lambdify((x1, x2), [[sp.diff(e, u)] for e in f])
    h2f = sp.lambdify((x1, x2), h2e)
    direction = np.array([0.6, -0.8])
    for k in (2, 3):
        oc = design_observer_controller(prob, meas, gamma=g, order=k)
        assert oc.status == "ok"
        Vx = oc.state_feedback.value.gradient()
        Qx = oc.filter.value.gradient()

        def errors(s, Vx=Vx, Qx=Qx, oc=oc):
            X = s * direction
            G1, G2 = np.array(g1(*X), float), np.array(g2(*X), float)
            vx, qx = Vx.evaluate(X), Qx.evaluate(X)
            a1 = G1.T @ vx / (2 * g**2)
            a2 = -G2.T @ vx / 2
            h = h2f(*X) / 0.5  # y~ = y / 0.5 (k21 k21' = 0.25)
            H2 = (qx @ (np.array(f0(*X)) + G1 @ a1) + (qx @ G1) @ (G1.T @ qx) / (4 * g**2)
                  + a2 @ a2 - g**2 * h * h)
            Gy = oc.gain.evaluate(X)[:, 0] / 2.0  # G = G~ T with T = 2: G~ = G / 2
            return abs(H2), abs(qx @ Gy - 2 * g**2 * h)

        (h_a, i_a), (h_b, i_b) = errors(0.02), errors(0.01)
        assert np.log2(h_a / h_b) == pytest.approx(k + 2, abs=0.2)
        assert np.log2(i_a / i_b) == pytest.approx(k + 1, abs=0.2)
