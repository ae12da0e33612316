"""The compiled evaluation of a polynomial dynamic controller (issue 15 item 4: the
observer-based loop at compiled speed): the state map q and the torque law p evaluated as one
map [q; p] on one monomial tree, dense columns fused, sparse columns as triples, the B p part
of q split off (``sim.closed_loop._dynamic_map_blocks``, ``sim._loop._dyn_eval``).

References are independent NumPy evaluations of the same (exponents, coefficients) and a
SciPy ``solve_ivp`` run of the same controller equations written out by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexhinf.sim import _loop
from flexhinf.sim import _protocol as P
from flexhinf.sim import controllers as C
from flexhinf.sim.closed_loop import ClosedLoop, LinearPlant, simulate
from flexhinf.sim.polynomial import monomials


def _numpy_map(E: np.ndarray, Cf: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sum_k C[k] prod_i v_i ** E[k, i] and the sum of |terms| (the scale of rounding)."""
    mono = np.prod(v[None, :] ** E, axis=1)
    return mono @ Cf, np.abs(mono) @ np.abs(Cf)


def _controller(rng: np.random.Generator, n_s: int, n_eta: int, b: np.ndarray | None):
    """Random degree-<=3 dynamic controller in [s, eta]: dense, sparse and (with ``b``)
    b * p columns (the observer input term); exponents with duplicates."""
    nv = n_s + n_eta
    E = monomials(nv, 3, min_degree=1)
    E = np.vstack([E, E[:5]])                      # duplicated monomials are summed
    K = E.shape[0]
    Cq = rng.standard_normal((K, n_eta))
    Cq[:, 1] *= rng.random(K) < 0.05               # a sparse column
    Cq[:, 2] = 0.0
    Cq[3, 2] = 0.7                                 # a single-entry column (an integrator)
    Ep = E[rng.permutation(K)[: K // 2]]           # p on a subset of the monomials
    Cp = rng.standard_normal((Ep.shape[0], 1))
    if b is not None:                              # q += b p (plus the random rest above)
        Eq = np.vstack([E, Ep])
        Cq = np.vstack([Cq * (rng.random((K, 1)) < 0.1), np.outer(Cp[:, 0], b)])
    else:
        Eq = E
    meas = C.physical(n_s, e_ref=np.zeros(n_s))
    ctrl = C.PolynomialDynamicController(Eq, Cq, Ep, Cp, n_eta, measurement=meas)
    return ctrl, (Eq, Cq, Ep, Cp)


@pytest.mark.parametrize("with_factor", [False, True])
def test_kernel_matches_numpy_on_random_points(with_factor):
    rng = np.random.default_rng(3)
    n_s, n_eta = 3, 5
    b = np.array([0.0, 0.0, 0.0, 1.5, -0.25]) if with_factor else None
    ctrl, (Eq, Cq, Ep, Cp) = _controller(rng, n_s, n_eta, b)
    plant = LinearPlant(np.zeros((n_s, n_s)), np.zeros(n_s))
    loop = ClosedLoop.build(plant, ctrl)
    fl, il, consts = loop.packed()
    h, blocks, _ = P.unpack(fl, il)
    assert h.n_poly == 0 and h.n_dpoly > 0          # p is a column of the dynamic map
    assert 0 < h.n_ddense < n_eta + 1 and h.n_dsparse > 0
    if with_factor:  # the b p part was split off (the columns 3, 4 then are sparse)
        np.testing.assert_allclose(blocks["dbu"], b, rtol=1e-14)
    out = np.empty(n_s + n_eta)
    for _ in range(20):
        z = rng.uniform(-1.5, 1.5, n_s + n_eta)
        u, u_raw, _ = _loop.loop_rhs(0.0, z, fl, il, consts, 1.0, out)
        q_ref, q_abs = _numpy_map(Eq, Cq, z)
        p_ref, p_abs = _numpy_map(Ep, Cp, z)
        assert abs(u_raw - p_ref[0]) <= 1e-12 * p_abs[0]
        assert np.all(np.abs(out[n_s:] - q_ref) <= 1e-12 * np.maximum(q_abs, 1e-300))
        assert np.all(out[:n_s] == 0.0)  # A = 0, B = 0


def test_observer_form_closed_loop_matches_solve_ivp():
    # plant x' = A x + B u (2 states), y = C x; observer xi' = (A - L C) xi + L y + B H(xi),
    # u = H(xi) = -k xi - 0.3 (k xi)^3: written out by hand for solve_ivp (DOP853)
    A = np.array([[0.0, 1.0], [-1.0, -0.2]])
    B = np.array([0.0, 1.0])
    Cm = np.array([[1.0, 0.0]])
    L = np.array([[3.0], [2.0]])
    k = np.array([1.2, 0.8])
    E1 = np.eye(2, dtype=np.int64)
    E3 = monomials(2, 3, min_degree=3)
    c3 = np.array([np.prod(k ** e) * {3: 1, 2: 3, 1: 3, 0: 1}[int(e[0])] for e in E3])
    Hx = np.vstack([E1, E3])
    Hc = np.r_[-k, -0.3 * c3][:, None]
    Ex = np.c_[np.zeros((Hx.shape[0], 1), dtype=np.int64), Hx]   # variables [y, xi]
    Ey = np.array([[1, 0, 0]])
    Fx = Hc @ B[None, :]
    Fx[:2] += (A - L @ Cm).T
    ctrl = C.PolynomialDynamicController(np.vstack([Ey, Ex]), np.vstack([L.T, Fx]), Ex, Hc,
                                         2, measurement=C.physical(2, select=Cm,
                                                                   e_ref=np.zeros(1)))
    loop = ClosedLoop.build(LinearPlant(A, B), ctrl)
    _, blocks, _ = P.unpack(*loop.packed()[:2])
    np.testing.assert_allclose(blocks["dbu"], B, atol=1e-15)  # B H(xi) split off
    z0 = [0.9, -0.4, 0.2, 0.1]
    res = simulate(loop, t_final=6.0, x0=z0[:2], eta0=z0[2:], rtol=1e-11, atol=1e-13)

    def f(t, z):
        x, xi = z[:2], z[2:]
        kx = k @ xi
        u = -kx - 0.3 * kx ** 3
        return np.r_[A @ x + B * u, (A - L @ Cm) @ xi + L[:, 0] * (Cm @ x) + B * u]

    ref = solve_ivp(f, (0, 6.0), z0, t_eval=res.t, rtol=1e-12, atol=1e-14, method="DOP853")
    np.testing.assert_allclose(np.c_[res.x, res.eta], ref.y.T, atol=1e-6)
