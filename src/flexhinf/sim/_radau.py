r"""Compiled Radau IIA (order 5) integrator for stiff closed loops (opt-in, ``method="radau"``).

The three-stage Radau IIA collocation method of order 5 with the simplified Newton iteration,
error estimate and step-size control of Hairer & Wanner, *Solving Ordinary Differential
Equations II* (2nd ed., Springer 1996), Sec. IV.8 (the code RADAU5), in the variant of
``scipy.integrate.solve_ivp(method="Radau")`` (same constants, same Newton stopping rule,
same error norm and step control; written anew here for the compiled loop of
:mod:`flexhinf.sim._loop`):

* stages at ``t + c_i h``, c = ((4 - sqrt 6)/10, (4 + sqrt 6)/10, 1); the collocation system
  for Z_i = y(t + c_i h) - y(t) is solved in the coordinates W = T^-1 Z that diagonalise the
  Radau matrix A^-1 = T diag(mu_r, mu_c, conj mu_c) T^-1 (H&W IV.8 (8.15)-(8.17)): per
  Newton iteration one real n x n system with ``mu_r / h I - J`` and one complex n x n system
  with ``mu_c / h I - J``; both are LU-factorised (own partial-pivoting LU below, real and
  complex) only when h changes or J is recomputed;
* J = dF/dz of the closed-loop right-hand side :func:`flexhinf.sim._loop.loop_eval` by forward
  differences (n_z evaluations, increment sqrt(eps max(1e-5, |z_j|)) as RADAU5), *reused*
  across steps and recomputed only after an accepted step whose Newton iteration converged
  slowly (more than 2 iterations and rate > 1e-3) or when the iteration fails with an old J;
* at most 6 Newton iterations, stopped when rate / (1 - rate) ||dW|| < max(10 eps / rtol,
  min(0.03, sqrt rtol)) and abandoned when it diverges or is predicted not to converge in
  time (then a fresh J, or h / 2); the starting value of Z is the previous step's
  collocation polynomial extrapolated;
* error estimate (H&W IV.8 (8.19)-(8.20)) err = (mu_r / h I - J)^-1 (f(t, y) + (e' Z) / h),
  e = (-13 - 7 sqrt 6, -13 + 7 sqrt 6, -1) / 3, after a rejection re-estimated once with
  f(t, y + err) (the "improved" estimate for stiff components); the norm is the same as for
  DP5 (:func:`flexhinf.sim._loop._rms_norm`: rms of err / (atol + rtol max(|y|, |y_new|)));
* step control: the predictive (Gustafsson) controller
  ``min(1, h/h_old (err_old/err)^(1/4)) err^(-1/4)`` with safety 0.9 (2 N_max + 1) /
  (2 N_max + n_iter), factors in [0.2, 10]; a proposed growth below 1.2 without a Jacobian
  update keeps h (and so the factorisations);
* dense output at the requested times from the collocation polynomial of the accepted step
  (cubic in theta = (t - t_n)/h, exact at the three stages).

Everything else is :func:`flexhinf.sim._loop.integrate`'s: statuses and reason codes, the
mass-matrix validity check (a trial whose stage evaluations visit d <= ``VALID_MASS_MARGIN``
is rejected with h / 5), the checks at accepted steps (torque limit, divergence and state
bounds, tip deflection), no step across a noise sample time, ``max_steps``.  Note that the
tolerances are used as given (as scipy does), not rescaled as RADAU5 does internally
(rtol -> 0.1 rtol^(2/3)), so that rtol / atol mean the same for both methods.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._loop import (
    REASON_MASS,
    REASON_MAX_STEPS,
    REASON_NONFINITE,
    REASON_STEP_UNDERFLOW,
    STATUS_DIVERGED,
    STATUS_END,
    STATUS_FAILED,
    STATUS_INVALID,
    _deflection,
    _initial_step,
    _rms_norm,
    cut_at_noise_sample,
    fill_start,
    loop_eval,
    make_consts,
    run_bounds,
    start_checks,
    step_checks,
    store_info,
    work_size,
)

EPS = float(np.finfo(np.float64).eps)
S6 = math.sqrt(6.0)
# nodes and error-estimate weights (H&W IV.8, Table 5.6 and (8.20))
RC_ = np.array([(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0])
RE_ = np.array([-13.0 - 7.0 * S6, -13.0 + 7.0 * S6, -1.0]) / 3.0
# eigenvalues of the inverse Radau IIA matrix: one real, one complex pair (H&W IV.8)
MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)
MU_CRE = 3.0 + 0.5 * (3.0 ** (1.0 / 3.0) - 3.0 ** (2.0 / 3.0))
MU_CIM = -0.5 * (3.0 ** (5.0 / 6.0) + 3.0 ** (7.0 / 6.0))
# the transformation A^-1 = T diag(mu) T^-1 (T's last row (1, 1, 0); values as in SciPy)
RT_ = np.array([
    [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
    [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
    [1.0, 1.0, 0.0]])
RTI_ = np.array([
    [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
    [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
    [0.50287263494578682, -2.57192694985560522, 0.59603920482822492]])
# collocation polynomial: Z(theta) = sum_k Q_k theta^(k+1), Q = Z' RP_ (rows: stages)
RP_ = np.array([
    [13.0 / 3.0 + 7.0 * S6 / 3.0, -23.0 / 3.0 - 22.0 * S6 / 3.0, 10.0 / 3.0 + 5.0 * S6],
    [13.0 / 3.0 - 7.0 * S6 / 3.0, -23.0 / 3.0 + 22.0 * S6 / 3.0, 10.0 / 3.0 - 5.0 * S6],
    [1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0]])
NEWTON_MAXITER = 6
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0


@njit(cache=True)
def lu_factor(A, piv):
    """In-place LU with partial pivoting (row swaps in ``piv``), real or complex ``A``.

    Returns False on an exactly zero pivot (singular matrix)."""
    n = A.shape[0]
    for k in range(n):
        p = k
        amax = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > amax:
                amax = v
                p = i
        piv[k] = p
        if amax == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            f = A[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return True


@njit(cache=True)
def lu_solve(LU, piv, b):
    """Solve (LU from :func:`lu_factor`) x = b in place."""
    n = LU.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= LU[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= LU[i, j] * b[j]
        b[i] = acc / LU[i, i]


@njit(cache=True)
def _jacobian(t, z, f0, fl, il, cw, scale, wk, J, zt, ft):
    """J[:, j] = (F(t, z + d_j e_j) - F(t, z)) / d_j, d_j = sqrt(eps max(1e-5, |z_j|))."""
    nz = z.shape[0]
    for i in range(nz):
        zt[i] = z[i]
    for j in range(nz):
        zt[j] = z[j] + math.sqrt(EPS * max(1e-5, abs(z[j])))
        d = zt[j] - z[j]  # the increment actually represented
        loop_eval(t, zt, fl, il, cw, scale, ft, wk)
        for i in range(nz):
            J[i, j] = (ft[i] - f0[i]) / d
        zt[j] = z[j]


@njit(cache=True)
def _factorise(J, h, LUr, pivr, LUc, pivc):
    """LUr = mu_r / h I - J and LUc = mu_c / h I - J, factorised; False if singular."""
    nz = J.shape[0]
    mr = MU_REAL / h
    mc = complex(MU_CRE / h, MU_CIM / h)
    for i in range(nz):
        for j in range(nz):
            LUr[i, j] = -J[i, j]
            LUc[i, j] = -J[i, j]
        LUr[i, i] += mr
        LUc[i, i] += mc
    ok = lu_factor(LUr, pivr)
    return lu_factor(LUc, pivc) and ok


@njit(cache=True)
def _newton(t, z, h, Zs, sc, tol, faccon, LUr, pivr, LUc, pivc, fl, il, cw, scale, wk, W, F,
            dW, ztmp, br, bc):
    """Simplified Newton iteration for the collocation system (Zs: start in, solution out).

    ``faccon`` is RADAU5's carried contraction factor theta / (1 - theta) of the previous
    iterations (H&W IV.8 (8.10)-(8.11)): the iteration stops when faccon ||dW|| < tol, so with
    the factor of the previous step it may stop after one iteration (SciPy's variant always
    takes two).  Returns (converged, n_iter, rate, faccon, min mass denominator of the last
    stage evaluations, all evaluations finite, RHS evaluations)."""
    nz = z.shape[0]
    idn = wk.shape[0] - 1
    mr = MU_REAL / h
    mc = complex(MU_CRE / h, MU_CIM / h)
    for s in range(3):
        for i in range(nz):
            W[s, i] = RTI_[s, 0] * Zs[0, i] + RTI_[s, 1] * Zs[1, i] + RTI_[s, 2] * Zs[2, i]
    dnorm_old = -1.0
    rate = -1.0
    converged = False
    dmin = np.inf
    finite = True
    nev = 0
    k = 0
    for k in range(NEWTON_MAXITER):
        dit = np.inf
        for s in range(3):
            for i in range(nz):
                ztmp[i] = z[i] + Zs[s, i]
            loop_eval(t + RC_[s] * h, ztmp, fl, il, cw, scale, F[s], wk)
            if wk[idn] < dit:
                dit = wk[idn]
        nev += 3
        for s in range(3):
            for i in range(nz):
                if not math.isfinite(F[s, i]):
                    finite = False
        if not finite:
            break
        dmin = dit
        for i in range(nz):
            br[i] = (RTI_[0, 0] * F[0, i] + RTI_[0, 1] * F[1, i] + RTI_[0, 2] * F[2, i]
                     - mr * W[0, i])
            fre = RTI_[1, 0] * F[0, i] + RTI_[1, 1] * F[1, i] + RTI_[1, 2] * F[2, i]
            fim = RTI_[2, 0] * F[0, i] + RTI_[2, 1] * F[1, i] + RTI_[2, 2] * F[2, i]
            bc[i] = complex(fre, fim) - mc * complex(W[1, i], W[2, i])
        lu_solve(LUr, pivr, br)
        lu_solve(LUc, pivc, bc)
        acc = 0.0
        for i in range(nz):
            dW[0, i] = br[i]
            dW[1, i] = bc[i].real
            dW[2, i] = bc[i].imag
            for s in range(3):
                v = dW[s, i] / sc[i]
                acc += v * v
        dnorm = math.sqrt(acc / (3 * nz))
        if not math.isfinite(dnorm):
            finite = False
            break
        if dnorm_old >= 0.0:
            rate = dnorm / dnorm_old if dnorm_old > 0.0 else np.inf
            if rate >= 0.99 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * dnorm > tol:
                break  # diverges, or is predicted not to converge within the iterations left
            faccon = rate / (1.0 - rate)
        for s in range(3):
            for i in range(nz):
                W[s, i] += dW[s, i]
        for s in range(3):
            for i in range(nz):
                Zs[s, i] = RT_[s, 0] * W[0, i] + RT_[s, 1] * W[1, i] + RT_[s, 2] * W[2, i]
        if dnorm == 0.0 or faccon * dnorm < tol:
            converged = True
            break
        dnorm_old = dnorm
    return converged, k + 1, rate, faccon, dmin, finite, nev


@njit(cache=True)
def _predict_factor(h, h_old, en, en_old):
    """Gustafsson's predictive step-size factor (H&W IV.8 (8.25)), before the safety factor."""
    if en == 0.0:
        return 1e10
    mult = 1.0
    if en_old >= 0.0 and h_old > 0.0:
        mult = h / h_old * (en_old / en) ** 0.25
    return min(1.0, mult) * en ** -0.25


@njit(cache=True)
def integrate_radau(fl, il, consts, z0, t0, tf, t_out, rtol, atol, h_max, max_steps, scale, Z,
                    U, R):
    """Integrate the closed loop from (t0, z0) to tf with Radau IIA (5); fill Z, U, R at
    the times t_out (as :func:`flexhinf.sim._loop.integrate`).

    Returns (status, reason, n_out_filled, t_end, z_end, n_steps, n_rejected, n_rhs,
    n_torque_saturated_steps, peak_deflection, min_mass_denominator, n_jacobians,
    n_lu) -- the first eleven as ``integrate``; n_rhs counts every evaluation (stages,
    finite differences, dense output); n_lu counts factorisations of the (real, complex)
    pair of iteration matrices.
    """
    (n, umax, div_bound, state_bound, defl_bound, margin, stop_on_torque,
     noise_dt) = run_bounds(fl, il)
    nz = z0.shape[0]
    h_free = 0.0
    wk = np.zeros(work_size(il))
    idn = wk.shape[0] - 1
    cw = make_consts(consts)
    z = z0.copy()
    f = np.empty(nz)
    fnew = np.empty(nz)
    ynew = np.empty(nz)
    yold = np.empty(nz)
    ztmp = np.empty(nz)
    ft = np.empty(nz)
    err = np.empty(nz)
    ze = np.empty(nz)
    sc = np.empty(nz)
    br = np.empty(nz)
    bc = np.empty(nz, dtype=np.complex128)
    Zs = np.zeros((3, nz))
    W = np.zeros((3, nz))
    F = np.zeros((3, nz))
    dW = np.zeros((3, nz))
    Q = np.zeros((nz, 3))
    J = np.zeros((nz, nz))
    LUr = np.zeros((nz, nz))
    LUc = np.zeros((nz, nz), dtype=np.complex128)
    pivr = np.zeros(nz, dtype=np.int64)
    pivc = np.zeros(nz, dtype=np.int64)
    t = t0
    n_out = t_out.shape[0]
    nrhs = 1
    nsat = 0
    njac = 0
    nlu = 0
    u, u_raw, r = loop_eval(t, z, fl, il, cw, scale, f, wk)
    dmin = wk[idn]
    peak = _deflection(z, fl, il)
    io = fill_start(t0, z, u, r, t_out, Z, U, R)
    status, reason = start_checks(dmin, margin, peak, defl_bound, u_raw, umax, stop_on_torque)
    if status != STATUS_END:
        return status, reason, io, t, z, 0, 0, nrhs, 0, peak, dmin, 0, 0
    span = tf - t0
    if span <= 0.0:
        return status, reason, io, t, z, 0, 0, nrhs, 0, peak, dmin, 0, 0
    h = _initial_step(t0, z, f, fl, il, cw, scale, wk, rtol, atol, span)
    nrhs += 1
    h = min(h, h_max)
    _jacobian(t, z, f, fl, il, cw, scale, wk, J, ztmp, ft)
    njac += 1
    nrhs += nz
    current_jac = True
    h_lu = -1.0  # step size of the current factorisations (-1: none)
    lu_ok = False
    newton_tol = max(10.0 * EPS / rtol, min(0.03, math.sqrt(rtol)))
    faccon = 1.0  # contraction factor carried across Newton solves (RADAU5)
    have_poly = False  # Q, yold, t_prev, h_prev hold the last accepted step's polynomial
    t_prev = t0
    h_prev = 1.0
    h_old = -1.0
    en_old = -1.0
    nsteps = 0
    nrej = 0
    singular_try = False  # the last rejected trial visited a singular M(delta)
    nonfinite_try = False  # the last rejected trial produced non-finite values
    rejected = False  # a trial of the current step was rejected (improved error estimate)
    while t < tf:
        if nsteps >= max_steps:
            status = STATUS_FAILED
            reason = REASON_MAX_STEPS
            break
        hmin = 10.0 * EPS * max(abs(t), 1.0)
        if h < hmin:
            if singular_try:
                status = STATUS_INVALID
                reason = REASON_MASS
            elif nonfinite_try:  # the trial states blew up: the solution escapes
                status = STATUS_DIVERGED
                reason = REASON_NONFINITE
            else:
                status = STATUS_FAILED
                reason = REASON_STEP_UNDERFLOW
            break
        if t + h > tf:
            h = tf - t
        h, cut_from = cut_at_noise_sample(t, h, tf, noise_dt)
        if cut_from > 0.0:
            h_free = cut_from
        # starting value: the last step's collocation polynomial, extrapolated
        if have_poly:
            for s in range(3):
                x = (t + RC_[s] * h - t_prev) / h_prev
                x2 = x * x
                x3 = x2 * x
                for i in range(nz):
                    Zs[s, i] = yold[i] + Q[i, 0] * x + Q[i, 1] * x2 + Q[i, 2] * x3 - z[i]
        else:
            for s in range(3):
                for i in range(nz):
                    Zs[s, i] = 0.0
        for i in range(nz):
            sc[i] = atol + abs(z[i]) * rtol
        converged = False
        n_iter = 0
        rate = 0.0
        dtry = np.inf
        finite = True
        while True:
            if h != h_lu:
                lu_ok = _factorise(J, h, LUr, pivr, LUc, pivc)
                nlu += 1
                h_lu = h
            if lu_ok:
                faccon = max(faccon, EPS) ** 0.8  # RADAU5: relax the carried factor
                converged, n_iter, rate, faccon, dtry, finite, nev = _newton(
                    t, z, h, Zs, sc, newton_tol, faccon, LUr, pivr, LUc, pivc, fl, il, cw,
                    scale, wk, W, F, dW, ztmp, br, bc)
                nrhs += nev
            if converged or current_jac:
                break
            _jacobian(t, z, f, fl, il, cw, scale, wk, J, ztmp, ft)
            njac += 1
            nrhs += nz
            current_jac = True
            h_lu = -1.0
            if have_poly:  # restart from the prediction (Zs was overwritten)
                for s in range(3):
                    x = (t + RC_[s] * h - t_prev) / h_prev
                    for i in range(nz):
                        Zs[s, i] = (yold[i] + Q[i, 0] * x + Q[i, 1] * x * x
                                    + Q[i, 2] * x * x * x - z[i])
            else:
                for s in range(3):
                    for i in range(nz):
                        Zs[s, i] = 0.0
        if not converged:
            nrej += 1
            nonfinite_try = not finite
            singular_try = dtry <= margin
            h *= 0.5
            continue
        if dtry <= margin:  # the stages visit an indefinite / singular mass matrix
            singular_try = True
            nonfinite_try = False
            nrej += 1
            h *= 0.2
            continue
        for i in range(nz):
            ynew[i] = z[i] + Zs[2, i]
            ze[i] = (RE_[0] * Zs[0, i] + RE_[1] * Zs[1, i] + RE_[2] * Zs[2, i]) / h
            err[i] = f[i] + ze[i]
        lu_solve(LUr, pivr, err)
        en = _rms_norm(err, z, ynew, rtol, atol)
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        if rejected and en > 1.0 and math.isfinite(en):
            for i in range(nz):
                ztmp[i] = z[i] + err[i]
            loop_eval(t, ztmp, fl, il, cw, scale, ft, wk)
            nrhs += 1
            for i in range(nz):
                err[i] = ft[i] + ze[i]
            lu_solve(LUr, pivr, err)
            en = _rms_norm(err, z, ynew, rtol, atol)
        if not math.isfinite(en) or en > 1.0:
            nrej += 1
            rejected = True
            singular_try = False
            nonfinite_try = not math.isfinite(en)
            if math.isfinite(en):
                h *= max(MIN_FACTOR, safety * _predict_factor(h, h_old, en, en_old))
            else:
                h *= MIN_FACTOR
            continue
        u, u_raw, r = loop_eval(t + h, ynew, fl, il, cw, scale, fnew, wk)
        nrhs += 1
        if wk[idn] <= margin:
            singular_try = True
            nonfinite_try = False
            nrej += 1
            h *= 0.2
            continue
        # accepted
        singular_try = False
        nonfinite_try = False
        rejected = False
        dmin = min(dmin, min(dtry, wk[idn]))
        recompute_jac = n_iter > 2 and rate > 1e-3
        factor = min(MAX_FACTOR, safety * _predict_factor(h, h_old, en, en_old))
        if not recompute_jac and factor < 1.2:
            factor = 1.0
        for i in range(nz):
            for kq in range(3):
                Q[i, kq] = RP_[0, kq] * Zs[0, i] + RP_[1, kq] * Zs[1, i] + RP_[2, kq] * Zs[2, i]
        tn = t + h
        while io < n_out and t_out[io] <= tn + 1e-12 * max(1.0, abs(tn)):
            x = (t_out[io] - t) / h
            x2 = x * x
            x3 = x2 * x
            for i in range(nz):
                Z[io, i] = z[i] + Q[i, 0] * x + Q[i, 1] * x2 + Q[i, 2] * x3
            uu, _, rr = loop_eval(t_out[io], Z[io], fl, il, cw, scale, ft, wk)
            nrhs += 1
            U[io] = uu
            R[io] = rr
            io += 1
        for i in range(nz):
            yold[i] = z[i]
            z[i] = ynew[i]
            f[i] = fnew[i]
        t_prev = t
        h_prev = h
        have_poly = True
        t = tn
        nsteps += 1
        h_old = h
        en_old = en
        if recompute_jac:
            _jacobian(t, z, f, fl, il, cw, scale, wk, J, ztmp, ft)
            njac += 1
            nrhs += nz
            current_jac = True
            h_lu = -1.0
        else:
            current_jac = False
        dfl = _deflection(z, fl, il)
        if dfl > peak:
            peak = dfl
        status, reason, saturated = step_checks(z, n, u_raw, umax, stop_on_torque, dfl,
                                                div_bound, defl_bound, state_bound)
        if saturated:
            nsat += 1
        if status != STATUS_END:
            break
        h = min(max(h * factor, h_free), h_max)  # after a step cut at a noise sample time,
        h_free = 0.0                              # resume with the step size proposed before
    return (status, reason, io, t, z, nsteps, nrej, nrhs, nsat, peak, dmin, njac, nlu)


@njit(cache=True, parallel=True)
def integrate_radau_batch(fl, il, consts, Z0, t0, tf, t_out, rtol, atol, h_max, max_steps,
                          scales, ZO, UO, RO, info, z_end):
    """Run :func:`integrate_radau` for every row of Z0 / entry of ``scales`` (numba threads);
    ``info`` as :func:`flexhinf.sim._loop.integrate_batch`."""
    N = Z0.shape[0]
    for kk in prange(N):
        st, rs, no, te, ze, ns, nr, nf, nsat, pk, dm, _nj, _nl = integrate_radau(
            fl, il, consts, Z0[kk], t0, tf, t_out, rtol, atol, h_max, max_steps, scales[kk],
            ZO[kk], UO[kk], RO[kk])
        store_info(info, kk, st, rs, no, te, ns, nr, nf, nsat, pk, dm)
        z_end[kk, :] = ze
