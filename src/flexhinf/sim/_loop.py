r"""Compiled closed-loop right-hand side and Dormand-Prince 5(4) integrator.

The closed loop is passed to the kernels as two flat arrays ``fl`` (float64) and ``il``
(int64) plus the arm's kernel constants (built by
:meth:`flexhinf.sim.closed_loop.ClosedLoop.packed`), so one compiled kernel serves every
plant / measurement / controller combination and no tuple of arrays is passed per call
(numba passes tuples by value with reference counting, which cost ~1 us per evaluation).
The layout of both arrays (header slots ``H_*``, block offsets ``O_*``, fields ``FP_*``,
``PERT_*``, ``VALID_*``) is named once in :mod:`flexhinf.sim._protocol`; no position is
written as a bare number here.

The measurement (design / modal coordinates) is computed with the *design* model's blocks
(``Md0``, ``Nd``, ``tipd``, ``Td``) from the first m_d modes of the simulated (truth) plant,
whose own constants are ``consts``: a controller designed on one model runs against another.

Validity of the simulated arm (checked on every right-hand-side evaluation at no extra cost):
the kernel's Sherman-Morrison denominator d = 1 + (delta' N delta) [M0^-1]_00 is positive
iff M(delta) = M0 + (delta' N delta) e1 e1' is positive definite; a trial step that visits
d <= ``valid[VALID_MASS_MARGIN]`` is rejected (smaller step), and a run that can only
continue through such states stops with status ``outside_validity``.  The tip deflection
|tipp' delta| = |Phi_e' delta| / L0 is tracked at accepted steps against the bound
``valid[VALID_DEFLECTION]``.

The loop evaluated is::

    c = coordinates(x);  s = Sel c - r(t) e_r - r'(t) e_rd
    s += n(t)  (measurement noise, if any)
    u = sat(Cc eta + Dc s + p([s, eta]));  tau = u + d(t)
    x' = arm(x, tau) or Ap x + Bp tau;  eta' = F eta + G s + q([s, eta])

For a polynomial dynamic controller, q and p are one map [q; p] on one monomial tree
(:func:`_dyn_eval`: the monomials of [s, eta] evaluated once per right-hand side, dense
output columns as one fused axpy, sparse ones as (node, output, value) triples), and the part
of q that is a constant vector times p (an observer's input term g2 u) as ``dbu`` p.

The integrator is the Dormand-Prince 5(4) pair with the error norm and step-size control
of Hairer, Norsett & Wanner (II.4), the same as ``scipy.integrate.solve_ivp(method="RK45")``:
``err = rms(e_i / (atol + rtol max(|y_i|, |y_new_i|)))``, accepted when ``err <= 1``;
the step size follows Hairer's DOPRI5 PI controller (beta = 0.04, safety 0.9, factors in
[0.2, 10]), which avoids most rejections when the fast deflection modes limit the step by
stability; output at the requested times comes from the 4th-order dense output (the
interpolant scipy uses).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..models import kernels as K
from ._protocol import (
    FP_COULOMB,
    FP_DIVERGENCE_BOUND,
    FP_HUB_DAMPING,
    FP_PAYLOAD_MASS,
    FP_STATE_BOUND,
    FP_STRUCTURAL,
    FP_TORQUE_LIMIT,
    H_M_DESIGN,
    H_MEAS_KIND,
    H_N_COORDS,
    H_N_DDENSE,
    H_N_DPOLY,
    H_N_DSPARSE,
    H_N_ETA,
    H_N_MEAS,
    H_N_PLANT,
    H_N_POLY,
    H_NOISE_KIND,
    H_NOISE_SAMPLES,
    H_PERT_ON,
    H_PLANT_KIND,
    H_TORQUE_MODE,
    MEAS_DESIGN,
    MEAS_PHYSICAL,
    NOISE_NONE,
    O_AP,
    O_BP,
    O_CC,
    O_COEF,
    O_DBU,
    O_DC,
    O_DCOEF,
    O_DCOLS,
    O_DN,
    O_DP,
    O_DPAR,
    O_DSC,
    O_DSJ,
    O_DSK,
    O_DT,
    O_DV,
    O_DVAR,
    O_ER,
    O_ERD,
    O_F,
    O_FP,
    O_G,
    O_M0F,
    O_M0FI,
    O_M0P,
    O_MD0,
    O_ND,
    O_NF,
    O_NOISE,
    O_NP,
    O_PAR,
    O_PERT,
    O_PW,
    O_RN,
    O_RP,
    O_RT,
    O_RV,
    O_SEL,
    O_TD,
    O_TIPD,
    O_TIPP,
    O_VALID,
    O_VAR,
    PERT_AMP,
    PERT_COULOMB,
    PERT_HUB,
    PERT_OMEGA,
    PERT_PAYLOAD,
    PERT_PHASE,
    PERT_STRUCTURAL,
    PLANT_ARM,
    TORQUE_STOP,
    VALID_DEFLECTION,
    VALID_MASS_MARGIN,
    VALID_NOISE_DT,
)
from .signals import signal_eval

# integrator outcomes; a run that reached t_final is then judged "settled" / "not_settled"
# by flexhinf.sim.closed_loop (see flexhinf.sim.status for the closed set of statuses)
STATUS_END = 0
STATUS_DIVERGED = 1
STATUS_LIMIT = 2
STATUS_FAILED = 3
STATUS_INVALID = 4
STATUS_NAMES = ("end", "diverged", "limit", "integration_failed", "outside_validity")

# reason codes (why a run stopped), reported in the result message
REASON_NONE = 0
REASON_NONFINITE = 1
REASON_BOUND = 2
REASON_STEP_UNDERFLOW = 3
REASON_TORQUE = 4
REASON_STATE = 5
REASON_MAX_STEPS = 6
REASON_MASS = 7
REASON_DEFLECTION = 8

# Dormand-Prince 5(4) tableau (identical to scipy.integrate._ivp.rk.RK45)
C_ = np.array([0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0])
A_ = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [0.2, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0]])
B_ = np.array([35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0,
               11.0 / 84.0])
E_ = np.array([-71.0 / 57600.0, 0.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0,
               -22.0 / 525.0, 1.0 / 40.0])
P_ = np.array([
    [1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0,
     -12715105075.0 / 11282082432.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0,
     87487479700.0 / 32700410799.0],
    [0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0,
     -10690763975.0 / 1880347072.0],
    [0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0,
     701980252875.0 / 199316789632.0],
    [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0,
     -1453857185.0 / 822651844.0],
    [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0]])




@njit(cache=True)
def work_size(il):
    """Length of the scratch array: c, s, w, r, xt, poly values, dynamic-map node values,
    its dense accumulators and outputs, u, mass denominator (last)."""
    nq = il[H_N_PLANT] // 2 if il[H_PLANT_KIND] == PLANT_ARM else 1
    return (2 * il[H_N_COORDS] + 2 * il[H_N_MEAS] + il[H_N_ETA] + nq + max(il[H_N_POLY], 1)
            + max(il[H_N_DPOLY], 1) + il[H_N_DDENSE] + il[H_N_ETA] + 1 + 2)


@njit(cache=True)
def make_consts(consts):
    """Writable copies of the arm constants (updated in place under perturbation)."""
    return (consts[0].copy(), consts[1].copy(), consts[2].copy(), consts[3].copy(),
            consts[4].copy(), consts[5].copy())


@njit(cache=True, inline="always")
def coordinates(x, fl, il, wk, oc, oxt):
    """Measured coordinates c (in wk[oc:oc + n_coords]) of the plant state x."""
    kind = il[H_MEAS_KIND]
    nc = il[H_N_COORDS]
    if kind == MEAS_PHYSICAL:
        for i in range(nc):
            wk[oc + i] = x[i]
        return
    m = il[H_N_PLANT] // 2 - 1
    md = il[H_M_DESIGN]
    nqd = md + 1
    if kind == MEAS_DESIGN:
        oM, oN, oT = il[O_MD0], il[O_ND], il[O_TIPD]
        thd = x[1 + m]
        sN = 0.0
        y = x[0]
        for i in range(md):
            a = 0.0
            for j in range(md):
                a += fl[oN + i * md + j] * x[1 + j]
            sN += x[1 + i] * a
            y += fl[oT + i] * x[1 + i]
            wk[oc + 1 + i] = x[1 + i]
        wk[oc] = y
        for i in range(nqd):
            acc = fl[oM + i * nqd] * thd
            for j in range(md):
                acc += fl[oM + i * nqd + 1 + j] * x[2 + m + j]
            wk[oc + nqd + i] = acc
        wk[oc + nqd] += sN * thd
        return
    oTd = il[O_TD]
    wk[oxt] = x[0]
    wk[oxt + nqd] = x[1 + m]
    for i in range(md):
        wk[oxt + 1 + i] = x[1 + i]
        wk[oxt + nqd + 1 + i] = x[2 + m + i]
    for i in range(nc):
        acc = 0.0
        for j in range(nc):
            acc += fl[oTd + i * nc + j] * wk[oxt + j]
        wk[oc + i] = acc


@njit(cache=True, inline="always")
def _factor(t, fl, o):
    """1 + a sin(w t + phi) for the (amplitude, omega, phase) triple at fl[o]."""
    return 1.0 + fl[o + PERT_AMP] * math.sin(fl[o + PERT_OMEGA] * t + fl[o + PERT_PHASE])


@njit(cache=True)
def perturb_consts(t, fl, il, cw):
    """Update cw (arm constants) for P_i(t) = P_i0 (1 + a_i sin(w_i t + phi_i)) (5.6.1)."""
    M0inv_w, g_w, N_w, _K, Fs_w, scal_w = cw
    op = il[O_PERT]
    f0 = _factor(t, fl, op + PERT_PAYLOAD)
    f1 = _factor(t, fl, op + PERT_HUB)
    f2 = _factor(t, fl, op + PERT_STRUCTURAL)
    f3 = _factor(t, fl, op + PERT_COULOMB)
    base = il[O_FP]
    mL = fl[base + FP_PAYLOAD_MASS] * f0
    nq = M0inv_w.shape[0]
    m = nq - 1
    opw = il[O_PW]
    if il[O_M0FI] - opw == nq + 1:  # block pw = [w (nq), c] present
        # M0_per_payload = v v' (a point payload): (M0_fixed + mL v v')^-1 by
        # Sherman-Morrison from w = M0_fixed^-1 v, c = v' w (no inverse at call time)
        oFi = il[O_M0FI]
        f = mL / (1.0 + mL * fl[opw + nq])
        for i in range(nq):
            for j in range(nq):
                M0inv_w[i, j] = fl[oFi + i * nq + j] - f * fl[opw + i] * fl[opw + j]
            g_w[i] = M0inv_w[i, 0]
    else:
        M0 = np.empty((nq, nq))
        oF, oP = il[O_M0F], il[O_M0P]
        for i in range(nq):
            for j in range(nq):
                M0[i, j] = fl[oF + i * nq + j] + mL * fl[oP + i * nq + j]
        Minv = np.linalg.inv(M0)
        for i in range(nq):
            for j in range(nq):
                M0inv_w[i, j] = 0.5 * (Minv[i, j] + Minv[j, i])
            g_w[i] = M0inv_w[i, 0]
    oNF, oNP = il[O_NF], il[O_NP]
    for i in range(m):
        for j in range(m):
            N_w[i, j] = fl[oNF + i * m + j] + mL * fl[oNP + i * m + j]
    scal_w[0] = M0inv_w[0, 0]
    scal_w[1] = fl[base + FP_HUB_DAMPING] * f1
    scal_w[2] = fl[base + FP_COULOMB] * f3
    for i in range(m):
        Fs_w[i] = fl[base + FP_STRUCTURAL + i] * f2


@njit(cache=True)
def _measure(sel, er, erd, c, r, rd, s_out, w_out):
    """s = Sel c - r e_r - r' e_rd (Sel row-major, n_meas x n_coords), copied to w_out."""
    nm = s_out.shape[0]
    nc = c.shape[0]
    for i in range(nm):
        acc = 0.0
        for j in range(nc):
            acc += sel[i * nc + j] * c[j]
        v = acc - r * er[i] - rd * erd[i]
        s_out[i] = v
        w_out[i] = v


@njit(cache=True)
def _tree_eval(par, var, coef, s, val):
    """sum_k coef[k] value_k over the monomial tree (value_k = value_par[k] * s[var[k]])."""
    u = 0.0
    for k in range(par.shape[0]):
        p = par[k]
        v = 1.0 if p < 0 else val[p] * s[var[k]]
        val[k] = v
        u += coef[k] * v
    return u


@njit(cache=True)
def _dyn_eval(par, var, s, val, dcoef, cols, sk, sj, sc, acc, out):
    """The dynamic map [q; p]([s, eta]) into ``out`` (n_eta + 1 values, overwritten).

    One pass over the monomial tree (value_k = value_par[k] * s[var[k]], one multiplication
    per node) fused with the dense outputs: ``acc[j] += dcoef[k, j] value_k`` for the
    ``cols.shape[0]`` dense output columns (``dcoef`` (K, n_dense) row-major, so the inner
    loop is a contiguous axpy that the compiler vectorises without reordering any sum: each
    output is summed in node order); then the sparse outputs from their (node ``sk``,
    output ``sj``, value ``sc``) triples.  Cost: K multiplications, K n_dense multiply-adds
    and one multiply-add per sparse entry (instead of K (n_eta + 1) for a dense map).
    """
    K = par.shape[0]
    nd = cols.shape[0]
    for j in range(nd):
        acc[j] = 0.0
    for j in range(out.shape[0]):
        out[j] = 0.0
    if nd == 1:  # one dense output (the torque): the sum stays in a register
        a = 0.0
        for k in range(K):
            p = par[k]
            v = 1.0 if p < 0 else val[p] * s[var[k]]
            val[k] = v
            a += dcoef[k] * v
        acc[0] = a
    else:
        for k in range(K):
            p = par[k]
            v = 1.0 if p < 0 else val[p] * s[var[k]]
            val[k] = v
            o = k * nd
            for j in range(nd):
                acc[j] += dcoef[o + j] * v
    for j in range(nd):
        out[cols[j]] += acc[j]
    for e in range(sk.shape[0]):
        out[sj[e]] += sc[e] * val[sk[e]]


@njit(cache=True)
def _add_noise(t, fl, il, wk, os_, ow, n_meas):
    """Add the measurement noise at t to s (and its copy w): the samples (block ``noise``,
    (noise_samples, n_meas) row-major, sample k at t = k dt) joined linearly, the last one
    held (:mod:`flexhinf.sim.noise`)."""
    dt = fl[il[O_VALID] + VALID_NOISE_DT]
    ns = il[H_NOISE_SAMPLES]
    o = il[O_NOISE]
    x = t / dt
    k = int(math.floor(x))
    if k < 0:
        k = 0
        f = 0.0
    elif k >= ns - 1:
        k = ns - 2
        f = 1.0
    else:
        f = x - k
    for i in range(n_meas):
        v = (1.0 - f) * fl[o + k * n_meas + i] + f * fl[o + (k + 1) * n_meas + i]
        wk[os_ + i] += v
        wk[ow + i] += v


@njit(cache=True, inline="always")
def loop_eval(t, z, fl, il, cw, scale, dz, wk):
    """Closed-loop derivative dz = F(t, z); returns (u_applied, u_raw, reference r(t))."""
    n = il[H_N_PLANT]
    nc, n_meas, n_eta = il[H_N_COORDS], il[H_N_MEAS], il[H_N_ETA]
    oc = 0
    os_ = nc
    ow = os_ + n_meas
    orr = ow + n_meas + n_eta
    nq = n // 2 if il[H_PLANT_KIND] == PLANT_ARM else 1
    oxt = orr + nq
    ov = oxt + nc
    odv = ov + max(il[H_N_POLY], 1)
    oda = odv + max(il[H_N_DPOLY], 1)
    odo = oda + il[H_N_DDENSE]
    coordinates(z, fl, il, wk, oc, oxt)
    r, rd = signal_eval(t, fl, il[O_RP], il[O_RT], il[O_RN], il[O_RV])
    r *= scale
    rd *= scale
    oS, oE, oED = il[O_SEL], il[O_ER], il[O_ERD]
    _measure(fl[oS:oS + n_meas * nc], fl[oE:oE + n_meas], fl[oED:oED + n_meas],
             wk[oc:oc + nc], r, rd, wk[os_:os_ + n_meas], wk[ow:ow + n_meas])
    if il[H_NOISE_KIND] != NOISE_NONE:
        _add_noise(t, fl, il, wk, os_, ow, n_meas)
    for i in range(n_eta):
        wk[ow + n_meas + i] = z[n + i]
    oCc, oDc = il[O_CC], il[O_DC]
    u_raw = 0.0
    for i in range(n_eta):
        u_raw += fl[oCc + i] * z[n + i]
    for i in range(n_meas):
        u_raw += fl[oDc + i] * wk[os_ + i]
    nd = il[H_N_DPOLY]
    if nd > 0:  # dynamic map: eta' terms into wk[odo:odo + n_eta], torque term after them
        ndd, nsp = il[H_N_DDENSE], il[H_N_DSPARSE]
        oK, oS_ = il[O_DSK], il[O_DSJ]
        _dyn_eval(il[il[O_DPAR]:il[O_DPAR] + nd], il[il[O_DVAR]:il[O_DVAR] + nd],
                  wk[ow:ow + n_meas + n_eta], wk[odv:odv + nd],
                  fl[il[O_DCOEF]:il[O_DCOEF] + nd * ndd],
                  il[il[O_DCOLS]:il[O_DCOLS] + ndd], il[oK:oK + nsp], il[oS_:oS_ + nsp],
                  fl[il[O_DSC]:il[O_DSC] + nsp], wk[oda:oda + ndd],
                  wk[odo:odo + n_eta + 1])
        u_raw += wk[odo + n_eta]
    nn = il[H_N_POLY]
    if nn > 0:
        u_raw += _tree_eval(il[il[O_PAR]:il[O_PAR] + nn], il[il[O_VAR]:il[O_VAR] + nn],
                            fl[il[O_COEF]:il[O_COEF] + nn], wk[ow:ow + n_meas + n_eta],
                            wk[ov:ov + nn])
    ofp = il[O_FP]
    umax = fl[ofp + FP_TORQUE_LIMIT]
    u = u_raw
    if u > umax:
        u = umax
    elif u < -umax:
        u = -umax
    d, _ = signal_eval(t, fl, il[O_DP], il[O_DT], il[O_DN], il[O_DV])
    tau = u + d
    if il[H_PLANT_KIND] == PLANT_ARM:
        if il[H_PERT_ON] == 1:
            perturb_consts(t, fl, il, cw)
        for i in range(nq):
            dz[i] = z[nq + i]
        sN = K.accel(z[:nq], z[nq:n], tau, cw, dz[nq:n], wk[orr:orr + nq])
        wk[wk.shape[0] - 1] = 1.0 + sN * cw[5][0]
    else:
        wk[wk.shape[0] - 1] = 1.0
        oA, oB = il[O_AP], il[O_BP]
        for i in range(n):
            acc = fl[oB + i] * tau
            for j in range(n):
                acc += fl[oA + i * n + j] * z[j]
            dz[i] = acc
    oF, oG = il[O_F], il[O_G]
    for i in range(n_eta):
        acc = 0.0
        for j in range(n_eta):
            acc += fl[oF + i * n_eta + j] * z[n + j]
        for j in range(n_meas):
            acc += fl[oG + i * n_meas + j] * wk[os_ + j]
        dz[n + i] = acc
    if nd > 0:  # eta' terms of the dynamic map plus its torque factor times p
        obu = il[O_DBU]
        pu = wk[odo + n_eta]
        for i in range(n_eta):
            dz[n + i] += wk[odo + i] + fl[obu + i] * pu
    return u, u_raw, r


@njit(cache=True)
def _rms_norm(e, y0, y1, rtol, atol):
    acc = 0.0
    for i in range(e.shape[0]):
        sc = atol + rtol * max(abs(y0[i]), abs(y1[i]))
        v = e[i] / sc
        acc += v * v
    return math.sqrt(acc / e.shape[0])


@njit(cache=True)
def _initial_step(t0, z0, f0, fl, il, cw, scale, wk, rtol, atol, tdir_span):
    """Hairer's starting step (as scipy's ``select_initial_step``, order 4)."""
    nz = z0.shape[0]
    d0 = 0.0
    d1 = 0.0
    for i in range(nz):
        sc = atol + rtol * abs(z0[i])
        d0 += (z0[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / nz)
    d1 = math.sqrt(d1 / nz)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, tdir_span)
    z1 = z0 + h0 * f0
    f1 = np.empty(nz)
    loop_eval(t0 + h0, z1, fl, il, cw, scale, f1, wk)
    d2 = 0.0
    for i in range(nz):
        sc = atol + rtol * abs(z0[i])
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / nz) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.2
    return min(100.0 * h0, h1, tdir_span)


@njit(cache=True, inline="always")
def _deflection(z, fl, il):
    """|Phi_e' delta| / L0 of the plant state (0 for a linear plant)."""
    if il[H_PLANT_KIND] != PLANT_ARM:
        return 0.0
    m = il[H_N_PLANT] // 2 - 1
    o = il[O_TIPP]
    acc = 0.0
    for i in range(m):
        acc += fl[o + i] * z[1 + i]
    return abs(acc)


@njit(cache=True, inline="always")
def fill_start(t0, z, u, r, t_out, Z, U, R):
    """Store the initial state at the output times that are t0 (to rounding); returns the
    number of output rows filled."""
    io = 0
    while io < t_out.shape[0] and t_out[io] <= t0 + 1e-14 * max(1.0, abs(t0)):
        Z[io, :] = z
        U[io] = u
        R[io] = r
        io += 1
    return io


@njit(cache=True, inline="always")
def cut_at_noise_sample(t, h, tf, noise_dt):
    """Step size not crossing the next noise sample time (the noise is continuous with a
    kink there, and a step across it would be rejected by the error test): (h, h_free),
    h_free the step proposed before the cut (to resume with), 0 when not cut."""
    if noise_dt > 0.0:
        kn = math.floor(t / noise_dt * (1.0 + 1e-12) + 1e-9) + 1.0
        t_kink = kn * noise_dt
        if t_kink < tf and t + h > t_kink:
            return t_kink - t, h
    return h, 0.0


@njit(cache=True, inline="always")
def run_bounds(fl, il):
    """The run's bounds from the packed arrays: (n_plant, torque limit, divergence bound,
    state bound, deflection bound, mass margin, stop on torque, noise sample period or 0)
    -- shared by the integrators (this one and :mod:`flexhinf.sim._radau`)."""
    ofp = il[O_FP]
    ov = il[O_VALID]
    noise_dt = fl[ov + VALID_NOISE_DT] if il[H_NOISE_KIND] != NOISE_NONE else 0.0
    return (il[H_N_PLANT], fl[ofp + FP_TORQUE_LIMIT], fl[ofp + FP_DIVERGENCE_BOUND],
            fl[ofp + FP_STATE_BOUND], fl[ov + VALID_DEFLECTION], fl[ov + VALID_MASS_MARGIN],
            il[H_TORQUE_MODE] == TORQUE_STOP, noise_dt)


@njit(cache=True, inline="always")
def start_checks(dmin, margin, peak, defl_bound, u_raw, umax, stop_on_torque):
    """(status, reason) of the initial state: outside validity (mass matrix, deflection),
    the torque limit in stop mode, or (STATUS_END, REASON_NONE) to go on."""
    if dmin <= margin:
        return STATUS_INVALID, REASON_MASS
    if peak > defl_bound:
        return STATUS_INVALID, REASON_DEFLECTION
    if abs(u_raw) > umax and stop_on_torque:
        return STATUS_LIMIT, REASON_TORQUE
    return STATUS_END, REASON_NONE


@njit(cache=True, inline="always")
def step_checks(z, n, u_raw, umax, stop_on_torque, dfl, div_bound, defl_bound, state_bound):
    """Checks after an accepted step, in this order: torque limit (stop mode), divergence of
    the whole state, tip deflection, plant-state bound.  Returns (status, reason,
    saturated); status STATUS_END means go on."""
    saturated = abs(u_raw) > umax
    if saturated and stop_on_torque:
        return STATUS_LIMIT, REASON_TORQUE, saturated
    big = 0.0
    xb = 0.0
    for i in range(z.shape[0]):
        big = max(big, abs(z[i]))
        if i < n:
            xb = max(xb, abs(z[i]))
    if big > div_bound:
        return STATUS_DIVERGED, REASON_BOUND, saturated
    if dfl > defl_bound:
        return STATUS_INVALID, REASON_DEFLECTION, saturated
    if xb > state_bound:
        return STATUS_LIMIT, REASON_STATE, saturated
    return STATUS_END, REASON_NONE, saturated


@njit(cache=True, inline="always")
def store_info(info, kk, st, rs, no, te, ns, nr, nf, nsat, pk, dm):
    """Row ``kk`` of a batch's ``info`` array (see :func:`integrate_batch`)."""
    info[kk, 0] = st
    info[kk, 1] = rs
    info[kk, 2] = no
    info[kk, 3] = te
    info[kk, 4] = ns
    info[kk, 5] = nr
    info[kk, 6] = nf
    info[kk, 7] = nsat
    info[kk, 8] = pk
    info[kk, 9] = dm


@njit(cache=True)
def integrate(fl, il, consts, z0, t0, tf, t_out, rtol, atol, h_max, max_steps, scale, Z, U,
              R):
    """Integrate the closed loop from (t0, z0) to tf; fill Z, U, R at the times t_out.

    Returns (status, reason, n_out_filled, t_end, z_end, n_steps, n_rejected, n_rhs,
    n_torque_saturated_steps, peak_deflection, min_mass_denominator).
    """
    (n, umax, div_bound, state_bound, defl_bound, margin, stop_on_torque,
     noise_dt) = run_bounds(fl, il)
    nz = z0.shape[0]
    h_free = 0.0
    wk = np.zeros(work_size(il))
    idn = wk.shape[0] - 1
    cw = make_consts(consts)
    k = np.zeros((7, nz))
    z = z0.copy()
    znew = np.empty(nz)
    ztmp = np.empty(nz)
    err = np.empty(nz)
    t = t0
    n_out = t_out.shape[0]
    nrhs = 1
    nsat = 0
    u, u_raw, r = loop_eval(t, z, fl, il, cw, scale, k[0], wk)
    dmin = wk[idn]
    peak = _deflection(z, fl, il)
    io = fill_start(t0, z, u, r, t_out, Z, U, R)
    status, reason = start_checks(dmin, margin, peak, defl_bound, u_raw, umax, stop_on_torque)
    if status != STATUS_END:
        return status, reason, io, t, z, 0, 0, nrhs, 0, peak, dmin
    span = tf - t0
    if span <= 0.0:
        return status, reason, io, t, z, 0, 0, nrhs, 0, peak, dmin
    h = _initial_step(t0, z, k[0], fl, il, cw, scale, wk, rtol, atol, span)
    nrhs += 1
    h = min(h, h_max)
    nsteps = 0
    nrej = 0
    facold = 1e-4
    singular_try = False  # the last rejected trial step visited a singular M(delta)
    while t < tf:
        if nsteps >= max_steps:
            status = STATUS_FAILED
            reason = REASON_MAX_STEPS
            break
        hmin = 10.0 * np.finfo(np.float64).eps * max(abs(t), 1.0)
        if h < hmin:
            if singular_try:
                status = STATUS_INVALID
                reason = REASON_MASS
            else:
                status = STATUS_FAILED
                reason = REASON_STEP_UNDERFLOW
            break
        if t + h > tf:
            h = tf - t
        h, cut_from = cut_at_noise_sample(t, h, tf, noise_dt)
        if cut_from > 0.0:
            h_free = cut_from
        dtry = np.inf
        for st in range(1, 6):
            for i in range(nz):
                acc = z[i]
                for j in range(st):
                    acc += h * A_[st, j] * k[j, i]
                ztmp[i] = acc
            loop_eval(t + C_[st] * h, ztmp, fl, il, cw, scale, k[st], wk)
            if wk[idn] < dtry:  # (NaN from a blown-up trial is left to the error test)
                dtry = wk[idn]
        for i in range(nz):
            acc = z[i]
            for j in range(6):
                acc += h * B_[j] * k[j, i]
            znew[i] = acc
        u, u_raw, r = loop_eval(t + h, znew, fl, il, cw, scale, k[6], wk)
        if wk[idn] < dtry:
            dtry = wk[idn]
        nrhs += 6
        if dtry <= margin:  # the trial visits an indefinite / singular mass matrix
            singular_try = True
            nrej += 1
            h *= 0.2
            continue
        finite = True
        for i in range(nz):
            if not math.isfinite(znew[i]):
                finite = False
        if finite:
            for i in range(nz):
                acc = 0.0
                for j in range(7):
                    acc += E_[j] * k[j, i]
                err[i] = h * acc
            en = _rms_norm(err, z, znew, rtol, atol)
        else:
            en = np.inf
        if not math.isfinite(en) or en > 1.0:
            nrej += 1
            if math.isfinite(en):
                h /= min(5.0, en ** 0.17 / 0.9)
            else:
                h *= 0.2
            continue
        singular_try = False
        dmin = min(dmin, dtry)
        # accepted: dense output at the requested times in (t, t + h]
        tn = t + h
        while io < n_out and t_out[io] <= tn + 1e-12 * max(1.0, abs(tn)):
            th = (t_out[io] - t) / h
            q0 = th
            q1 = th * th
            q2 = q1 * th
            q3 = q2 * th
            for i in range(nz):
                acc = 0.0
                for j in range(7):
                    kp = k[j, i]
                    acc += kp * (P_[j, 0] * q0 + P_[j, 1] * q1 + P_[j, 2] * q2 + P_[j, 3] * q3)
                Z[io, i] = z[i] + h * acc
            uu, _, rr = loop_eval(t_out[io], Z[io], fl, il, cw, scale, ztmp, wk)
            nrhs += 1
            U[io] = uu
            R[io] = rr
            io += 1
        t = tn
        nsteps += 1
        for i in range(nz):
            z[i] = znew[i]
            k[0, i] = k[6, i]
        dfl = _deflection(z, fl, il)
        if dfl > peak:
            peak = dfl
        status, reason, saturated = step_checks(z, n, u_raw, umax, stop_on_torque, dfl,
                                                div_bound, defl_bound, state_bound)
        if saturated:
            nsat += 1
        if status != STATUS_END:
            break
        # PI step-size control (Hairer's DOPRI5, beta = 0.04): fewer rejections when the
        # step is limited by stability (the fast deflection modes) rather than accuracy
        fac = max(0.1, min(5.0, (max(en, 1e-10) ** 0.17 / facold ** 0.04) / 0.9))
        facold = max(en, 1e-4)
        h = min(max(h / fac, h_free), h_max)  # after a step cut at a noise sample time,
        h_free = 0.0                           # resume with the step size proposed before
    if status == STATUS_FAILED and reason == REASON_STEP_UNDERFLOW:
        fin = True
        for i in range(nz):
            if not math.isfinite(znew[i]):
                fin = False
        if not fin:  # the trial states blew up: the solution escapes
            status = STATUS_DIVERGED
            reason = REASON_NONFINITE
    return status, reason, io, t, z, nsteps, nrej, nrhs, nsat, peak, dmin


@njit(cache=True, parallel=True)
def integrate_batch(fl, il, consts, Z0, t0, tf, t_out, rtol, atol, h_max, max_steps, scales,
                    ZO, UO, RO, info, z_end):
    """Run :func:`integrate` for every row of Z0 / entry of ``scales`` (numba threads).

    ``info[k] = [status, reason, n_out, t_end, n_steps, n_rejected, n_rhs, n_sat,
    peak_deflection, min_mass_denominator]``.
    """
    N = Z0.shape[0]
    for kk in prange(N):
        st, rs, no, te, ze, ns, nr, nf, nsat, pk, dm = integrate(
            fl, il, consts, Z0[kk], t0, tf, t_out, rtol, atol, h_max, max_steps, scales[kk],
            ZO[kk], UO[kk], RO[kk])
        store_info(info, kk, st, rs, no, te, ns, nr, nf, nsat, pk, dm)
        z_end[kk, :] = ze


@njit(cache=True)
def loop_outputs(fl, il, consts, T, Z, scale, C_out, S_out):
    """Measured coordinates c and measurement s at stored samples (for results)."""
    wk = np.zeros(work_size(il))
    cw = make_consts(consts)
    dz = np.empty(Z.shape[1])
    nc, nm = il[H_N_COORDS], il[H_N_MEAS]
    for i in range(T.shape[0]):
        loop_eval(T[i], Z[i], fl, il, cw, scale, dz, wk)
        C_out[i, :] = wk[:nc]
        S_out[i, :] = wk[nc:nc + nm]


@njit(cache=True)
def loop_rhs(t, z, fl, il, consts, scale, out):
    """One evaluation of the closed-loop derivative (allocates its scratch)."""
    wk = np.zeros(work_size(il))
    cw = make_consts(consts)
    return loop_eval(t, z, fl, il, cw, scale, out, wk)
