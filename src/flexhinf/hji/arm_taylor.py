r"""The flexible arm evaluated on truncated power series (Taylor coefficients without
symbolic algebra).

The equations are those of :mod:`flexhinf.models.arm` (``ArmStructure``)::

    M(delta) = M0 + (delta' N delta) e1 e1',
    M(delta) q'' = [u - 2 theta' delta'N delta' - C tanh(kappa theta'/2) - Fh theta';
                    theta'^2 N delta - K delta - Fs delta'],

and in Hamiltonian / design coordinates (2.11), (5.3) (``p = M(delta) q'``,
``y = theta + K_tip . delta``)::

    q' = M(delta)^-1 p,   p_theta' = u - C tanh(kappa theta'/2) - Fh theta',
    p_delta' = theta'^2 N delta - K delta - Fs delta',   y' = theta' + K_tip . delta'.

``M(delta)^-1`` is applied with the Sherman-Morrison formula on series
(``M^-1 p = M0^-1 p - s (g'p) / (1 + s g0) g``, ``s = delta'N delta``, ``g = M0^-1 e1``), so
the cost grows polynomially with the number of modes -- nothing like a symbolic inverse.

Parametric uncertainty (5.2) of the four parameters of 5.6.1, each as ``P = P0 (1 + w_i)``:
payload mass (``M0 = M0_fixed + M_L0 (1 + w1) M0_per_payload``, ``N`` likewise -- then
``M0^-1`` depends on w1 and is obtained by a matrix solve on series), hub viscous friction
``Fh (1 + w2)``, structural damping ``Fs (1 + w3)``, Coulomb amplitude ``C (1 + w4)``.  The
mode shapes (and with them ``K_tip`` and the design transformation) are those of the
nominal payload.  The result is not affine in w.

Note: the Coulomb sigmoid ``C tanh(kappa w / 2)`` has a Taylor series that converges only
for ``|theta'| < pi / kappa`` (0.21 rad/s for kappa = 15); controllers designed with friction
inherit that radius.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..models.arm import ArmModel
from ..series import Series, jets


def concat(items: list[Series]) -> Series:
    """Concatenate scalar and vector series (see :meth:`Series.concat`)."""
    return Series.concat(items)


def _row(v: Series, c: NDArray[np.float64]) -> Series:
    """c . v for a constant vector c and a vector series v."""
    return v.map_components(np.asarray(c, dtype=float)[None, :])[0]


def _mass_solve(arm: ArmModel, delta: Series, rhs: Series, w_payload: Series | None,
                ) -> tuple[Series, Series]:
    """(M(delta)^-1 rhs, s) with Sherman-Morrison; rhs vector series (nq,)."""
    st = arm.structure
    nq = st.m + 1
    ML0 = arm.params.payload_mass
    if w_payload is None:
        N = st.N
        Nd = delta.map_components(N)
        s = delta.dot(Nd)
        M0inv = np.linalg.inv(st.M0)
        M0inv = 0.5 * (M0inv + M0inv.T)
        g = M0inv[:, 0]
        y0 = rhs.map_components(M0inv)
        c = s * y0[0] / (s * g[0] + 1.0)
        return y0 - c.reshape(()) * Series.constant(g, rhs.nvars, rhs.order), s
    # payload-dependent M0 and N: series matrices
    M0 = (Series.constant(st.M0_fixed + ML0 * st.M0_per_payload, rhs.nvars, rhs.order)
          + w_payload.scale(ML0 * st.M0_per_payload))
    Ns = (Series.constant(st.N_fixed + ML0 * st.N_per_payload, rhs.nvars, rhs.order)
          + w_payload.scale(ML0 * st.N_per_payload))
    Nd = Ns.matvec(delta)
    s = delta.dot(Nd)
    e1 = np.zeros(nq)
    e1[0] = 1.0
    B = Series.stack([rhs, Series.constant(e1, rhs.nvars, rhs.order)], axis=1)  # (nq, 2)
    X = jets.solve(M0, B)
    y0, gs = X[:, 0], X[:, 1]
    c = s * y0[0] / (s * gs[0] + 1.0)
    return y0 - gs * c, s


def design_vector_field(arm: ArmModel, xd: Series, u: Series, *,
                        w_payload: Series | None = None, w_hub: Series | None = None,
                        w_struct: Series | None = None, w_coulomb: Series | None = None,
                        v_add: Series | None = None, friction: bool | None = None) -> Series:
    """f-bar(x) + G u (+ v) of (5.3)-(5.5) on series; ``xd`` = [y, delta, p_theta, p_delta].

    ``w_*`` are the relative parameter deviations of (5.2) (scalar series or None);
    ``v_add`` an additive disturbance on all design states (5.9).  ``friction`` overrides
    ``arm.friction`` (Coulomb term on/off).
    """
    st = arm.structure
    m = st.m
    nq = m + 1
    fric = arm.friction if friction is None else friction
    y = xd[0]
    delta = xd[1:m + 1]
    p = xd[m + 1:]
    qd, s = _mass_solve(arm, delta, p, w_payload)
    thd = qd[0]
    dd = qd[1:]
    Fh = st.Fh if w_hub is None else (w_hub + 1.0).scale(st.Fh)
    p_th = u - thd * Fh if isinstance(Fh, Series) else u - thd.scale(Fh)
    if fric and st.C != 0.0:
        tnh = jets.tanh(thd.scale(0.5 * st.kappa))
        Cc = tnh.scale(st.C) if w_coulomb is None else tnh * (w_coulomb + 1.0).scale(st.C)
        p_th = p_th - Cc
    if w_payload is None:
        Nd = delta.map_components(st.N)
    else:
        ML0 = arm.params.payload_mass
        Ns = (Series.constant(st.N_fixed + ML0 * st.N_per_payload, xd.nvars, xd.order)
              + w_payload.scale(ML0 * st.N_per_payload))
        Nd = Ns.matvec(delta)
    Fs_dd = dd.scale(st.Fs) if w_struct is None else dd.scale(st.Fs) * (w_struct + 1.0)
    p_d = (thd * thd) * Nd - delta.scale(st.K) - Fs_dd
    y_dot = thd + _row(dd, st.tip_rad)
    del y, nq, s
    f = concat([y_dot, dd, p_th, p_d])
    if v_add is not None:
        f = f + v_add
    return f


def physical_vector_field(arm: ArmModel, x: Series, u: Series, *,
                          friction: bool | None = None) -> Series:
    """f(x, u) of (2.10) on series, x = [theta, delta, theta', delta']."""
    st = arm.structure
    m = st.m
    nq = m + 1
    fric = arm.friction if friction is None else friction
    delta = x[1:nq]
    thd = x[nq]
    dd = x[nq + 1:]
    Nd = delta.map_components(st.N)
    Ndd = dd.map_components(st.N)
    r0 = u - (thd * delta.dot(Ndd)).scale(2.0) - thd.scale(st.Fh)
    if fric and st.C != 0.0:
        r0 = r0 - jets.tanh(thd.scale(0.5 * st.kappa)).scale(st.C)
    rd = (thd * thd) * Nd - delta.scale(st.K) - dd.scale(st.Fs)
    acc, _ = _mass_solve(arm, delta, concat([r0, rd]), None)
    return concat([x[nq:], acc])
