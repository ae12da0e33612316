"""H-infinity output feedback (two-Riccati central controller) against independent results.

References used below:
* SLICOT ``SB10AD`` (through slycot), Glover-Doyle formulas with its own gamma iteration,
  for plants with D11 = 0 (where its bisection criterion is sound);
* the Gahinet-Apkarian (1994) LMI characterisation of the optimal output-feedback level
  (Theorem 4.3, D22 = 0), solved with cvxpy / Clarabel: a method that shares nothing with the
  Riccati route, used for D11 != 0;
* SLICOT ``AB13DD`` for the H-infinity norm of the closed loop we form.
"""

from __future__ import annotations

import control
import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg as sla
import slycot

from flexhinf.exceptions import (
    ArgumentError,
    InfeasibleGammaError,
    NotDetectableError,
    NotStabilizableError,
    SynthesisAssumptionError,
)
from flexhinf.linear.output_feedback import (
    GeneralizedPlant,
    hinf_output_feedback,
    lower_lft,
    output_feedback_gamma,
)
from flexhinf.models import default_arm
from flexhinf.models.modal import modal_model


def _random_plant(seed, n=4, m1=2, m2=1, p1=2, p2=1, *, d11=False, d22=False):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m1 + m2))
    C = rng.standard_normal((p1 + p2, n))
    D = np.zeros((p1 + p2, m1 + m2))
    D[:p1, m1:] = rng.standard_normal((p1, m2))
    D[p1:, :m1] = rng.standard_normal((p2, m1))
    if d11:
        D[:p1, :m1] = rng.standard_normal((p1, m1))
    if d22:
        D[p1:, m1:] = rng.standard_normal((p2, m2))
    return A, B, C, D


def _ab13dd(A, B, C, D):
    n = A.shape[0]
    return slycot.ab13dd("C", "I", "N", "D", n, B.shape[1], C.shape[0], A, np.eye(n), B, C, D,
                         tol=1e-12)[0]


def _lmi_gamma(A, B, C, D, m2, p2):
    """Gahinet & Apkarian (1994), Thm 4.3: min gamma s.t. the two projected LMIs and the
    coupling [R I; I S] >= 0 are feasible (D22 = 0)."""
    n = A.shape[0]
    m1, p1 = B.shape[1] - m2, C.shape[0] - p2
    B1, B2, C1, C2 = B[:, :m1], B[:, m1:], C[:p1], C[p1:]
    D11, D12, D21 = D[:p1, :m1], D[:p1, m1:], D[p1:, :m1]
    NR = sla.null_space(np.hstack([B2.T, D12.T]))
    NS = sla.null_space(np.hstack([C2, D21]))
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    M1 = cp.bmat([[A @ R + R @ A.T, R @ C1.T, B1], [C1 @ R, -g * np.eye(p1), D11],
                  [B1.T, D11.T, -g * np.eye(m1)]])
    M2 = cp.bmat([[A.T @ S + S @ A, S @ B1, C1.T], [B1.T @ S, -g * np.eye(m1), D11.T],
                  [C1, D11, -g * np.eye(p1)]])
    T1, T2 = sla.block_diag(NR, np.eye(m1)), sla.block_diag(NS, np.eye(p1))
    L1, L2 = T1.T @ M1 @ T1, T2.T @ M2 @ T2
    prob = cp.Problem(cp.Minimize(g), [(L1 + L1.T) / 2 << 0, (L2 + L2.T) / 2 << 0,
                                       cp.bmat([[R, np.eye(n)], [np.eye(n), S]]) >> 0])
    prob.solve(solver="CLARABEL")
    assert prob.status == "optimal"
    return float(g.value)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_gamma_opt_and_closed_loop_match_slycot(seed):
    # reference: SLICOT SB10AD (gamma_opt by its bisection to gtol = 1e-10, and its
    # controller at our design gamma, job = 4); D11 = 0 plants
    A, B, C, D = _random_plant(seed)
    r = hinf_output_feedback((A, B, C, D), 1, 1)
    ref = slycot.sb10ad(4, 3, 3, 1, 1, 1e6, A, B, C, D, job=1, gtol=1e-10)[0]
    assert r.gamma_opt == pytest.approx(ref, rel=1e-6)
    o4 = slycot.sb10ad(4, 3, 3, 1, 1, r.gamma, A, B, C, D, job=4)
    assert r.closed_loop_norm == pytest.approx(_ab13dd(*o4[5:9]), rel=1e-6)
    assert r.closed_loop_norm < r.gamma
    assert np.all(r.closed_loop_eigs.real < 0)
    assert r.spectral_radius < 1 and r.residual_X < 1e-8 and r.residual_Y < 1e-8


def test_d22_nonzero_matches_slycot():
    # reference: SB10AD handles D22 itself; our D22 removal K = K0 (I + D22 K0)^-1
    A, B, C, D = _random_plant(11, d22=True)
    r = hinf_output_feedback((A, B, C, D), 1, 1)
    ref = slycot.sb10ad(4, 3, 3, 1, 1, 1e6, A, B, C, D, job=1, gtol=1e-10)[0]
    assert r.gamma_opt == pytest.approx(ref, rel=1e-6)
    P = GeneralizedPlant.from_matrices(A, B, C, D, nmeas=1, ncon=1)
    cl = lower_lft(P, r.A, r.B, r.C, r.D)
    assert _ab13dd(*cl) == pytest.approx(r.closed_loop_norm, rel=1e-6)
    assert r.closed_loop_norm < r.gamma


def test_mimo_plant_matches_slycot():
    # reference: SB10AD, two controls and two measurements
    A, B, C, D = _random_plant(5, n=5, m1=3, m2=2, p1=3, p2=2)
    r = hinf_output_feedback((A, B, C, D), 2, 2)
    ref = slycot.sb10ad(5, 5, 5, 2, 2, 1e6, A, B, C, D, job=1, gtol=1e-10)[0]
    assert r.gamma_opt == pytest.approx(ref, rel=1e-6)
    assert r.closed_loop_norm < r.gamma


@pytest.mark.parametrize("seed", [100, 101, 102, 104, 107])
def test_d11_nonzero_matches_lmi(seed):
    # reference: the Gahinet-Apkarian LMI optimum (independent of any Riccati equation);
    # 1e-6 relative is the accuracy of the interior-point solution near the optimum
    A, B, C, D = _random_plant(seed, n=3, d11=True)
    r = hinf_output_feedback((A, B, C, D), 1, 1)
    assert r.gamma_opt == pytest.approx(_lmi_gamma(A, B, C, D, 1, 1), rel=1e-6)
    P = GeneralizedPlant.from_matrices(A, B, C, D, nmeas=1, ncon=1)
    assert _ab13dd(*lower_lft(P, r.A, r.B, r.C, r.D)) == pytest.approx(r.closed_loop_norm,
                                                                          rel=1e-6)
    assert r.closed_loop_norm < r.gamma


def test_slycot_gamma_wrong_with_d11_but_ours_verified():
    # SB10AD's gamma iteration tests closed-loop stability, not the H-infinity conditions:
    # on this D11 != 0 plant it returns gamma = 0.0704 while its own closed loop has norm
    # 19.2 (measured by AB13DD).  Our gamma_opt equals the LMI optimum and our closed loop
    # attains a norm between gamma_opt and the design gamma.
    A, B, C, D = _random_plant(107, n=3, d11=True)
    out = slycot.sb10ad(3, 3, 3, 1, 1, 1e6, A, B, C, D)
    assert _ab13dd(*out[5:9]) > 10 * out[0]            # slycot contradicts itself
    r = hinf_output_feedback((A, B, C, D), 1, 1)
    assert r.gamma_opt == pytest.approx(_lmi_gamma(A, B, C, D, 1, 1), rel=1e-6)
    assert r.gamma_opt <= r.closed_loop_norm < r.gamma


def _arm_plant(m, q=5.0, r=1.0, sig=0.01):
    """Arm (6.7) with z = [q y_tip; r u], y = [y_tip; theta_r'] + noise, w = [torque; noise]."""
    mm = modal_model(default_arm(m))
    A = np.asarray(mm.A)
    Bu = np.asarray(mm.B).reshape(-1, 1)
    n = A.shape[0]
    Ct = np.asarray(mm.C).reshape(1, -1)
    B = np.hstack([Bu, np.zeros((n, 2)), Bu])
    C = np.vstack([q * Ct, np.zeros((1, n)), Ct, np.eye(n)[1:2]])
    D = np.zeros((4, 4))
    D[1, 3], D[2, 1], D[3, 2] = r, sig, sig
    return A, B, C, D


@pytest.mark.parametrize("m", [6, 10, pytest.param(30, marks=pytest.mark.slow)])
def test_arm_plants_verified_by_independent_norm(m):
    # The lightly damped modal arm: the closed loop is checked by AB13DD (independent of our
    # norm code) and must be stable with a norm between gamma_opt and gamma.  SB10AD fails on
    # these plants (gamma_opt reported as 67, and our gamma ~1.01 "not admissible" although
    # the controller below attains it): see docs/output-feedback.md.
    A, B, C, D = _arm_plant(m)
    r = hinf_output_feedback((A, B, C, D), 2, 1)
    P = GeneralizedPlant.from_matrices(A, B, C, D, nmeas=2, ncon=1)
    cl = lower_lft(P, r.A, r.B, r.C, r.D)
    assert np.max(np.linalg.eigvals(cl[0]).real) < 0
    ab = _ab13dd(*cl)
    assert ab == pytest.approx(r.closed_loop_norm, rel=1e-6)
    assert r.gamma_opt * (1 - 1e-6) <= ab < r.gamma


def test_statespace_input_and_output():
    A, B, C, D = _random_plant(2)
    r1 = hinf_output_feedback(control.ss(A, B, C, D), 1, 1)
    r2 = hinf_output_feedback({"A": A, "B": B, "C": C, "D": D}, 1, 1)
    assert r1.gamma_opt == pytest.approx(r2.gamma_opt, rel=1e-12)
    K = r1.to_statespace()
    assert K.nstates == 4 and K.ninputs == 1 and K.noutputs == 1


def test_given_gamma_below_optimum_is_refused_naming_the_optimum():
    A, B, C, D = _random_plant(0)
    lo, hi = output_feedback_gamma((A, B, C, D), 1, 1)
    with pytest.raises(InfeasibleGammaError, match="below the optimal output-feedback level"):
        hinf_output_feedback((A, B, C, D), 1, 1, gamma=0.9 * lo)
    r = hinf_output_feedback((A, B, C, D), 1, 1, gamma=1.5 * hi)
    assert r.gamma == pytest.approx(1.5 * hi) and r.closed_loop_norm < r.gamma


def test_assumption_errors_each_named():
    A, B, C, D = _random_plant(0)
    D12 = D.copy()
    D12[:2, 2] = 0.0
    with pytest.raises(SynthesisAssumptionError, match="A2: D12"):
        hinf_output_feedback((A, B, C, D12), 1, 1)
    D21 = D.copy()
    D21[2, :2] = 0.0
    with pytest.raises(SynthesisAssumptionError, match="A2: D21"):
        hinf_output_feedback((A, B, C, D21), 1, 1)
    # an unstable mode that u cannot reach
    A1 = np.diag([1.0, -1.0, -2.0, -3.0])
    B1 = np.array(B)
    B1[0, 2] = 0.0
    with pytest.raises(NotStabilizableError):
        hinf_output_feedback((A1, B1, C, D), 1, 1)
    C1 = np.array(C)
    C1[2, 0] = 0.0
    with pytest.raises(NotDetectableError):
        hinf_output_feedback((A1, B, C1, D), 1, 1)


def test_imaginary_axis_zero_is_named():
    # (A3): z = [x1; u] with A having an undamped mode (+-2j) that z does not see
    A = np.array([[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[1.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
    C = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    D = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    with pytest.raises(SynthesisAssumptionError, match="A3.*omega = 2"):
        hinf_output_feedback((A, B, C, D), 1, 1)


def test_bad_partition_and_types():
    A, B, C, D = _random_plant(0)
    with pytest.raises(ArgumentError, match="ncon"):
        hinf_output_feedback((A, B, C, D), 1, 3)
    with pytest.raises(ArgumentError, match="nmeas"):
        hinf_output_feedback((A, B, C, D), 3, 1)
    with pytest.raises(ArgumentError, match="discrete-time"):
        hinf_output_feedback(control.ss(A, B, C, D, 0.1), 1, 1)
    with pytest.raises(ArgumentError, match="expected"):
        hinf_output_feedback("plant.mat", 1, 1)


def test_closed_loop_eigs_complex_dtype_even_when_all_real():
    # scalar plant x' = -x + w + u, z = [x; u], y = x + w: the closed loop of the central
    # controller has only real poles; closed_loop_eigs is documented complex (NumPy's eigvals
    # returns float64 then, which the result used to pass on).  Reference: the closed loop
    # built by hand from the lower LFT (D22 = 0: [[A + B2 Dk C2, B2 Ck], [Bk C2, Ak]]).
    A = np.array([[-1.0]])
    B = np.array([[1.0, 1.0]])
    C = np.array([[1.0], [0.0], [1.0]])
    D = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    r = hinf_output_feedback((A, B, C, D), 1, 1)
    B2, C2 = B[:, 1:], C[2:]
    Acl = np.block([[A + B2 @ r.D @ C2, B2 @ r.C], [r.B @ C2, r.A]])
    ref = np.sort(np.linalg.eigvals(Acl).real)
    assert np.all(np.linalg.eigvals(Acl).imag == 0)  # the case this test is about
    assert r.closed_loop_eigs.dtype == np.complex128
    np.testing.assert_allclose(np.sort(r.closed_loop_eigs.real), ref, rtol=1e-12)
    np.testing.assert_array_equal(r.closed_loop_eigs.imag, 0.0)
