r"""The planar n-link arm evaluated on truncated power series (for the HJI engine).

The same closed form as the compiled kernel (:mod:`flexhinf.models._multilink_kernels`,
docs/multilink.md), written with :class:`~flexhinf.series.Series` arithmetic: per link the
base Jacobian JP and bias acceleration bP are propagated, ``M(q)`` and ``h(q, q')`` are
assembled from the link's Gram-matrix constants, and ``M(q) q'' = u - h - K q - F q' - C
tanh(kappa q' / 2)`` is solved by :func:`flexhinf.series.jets.solve`.  ``x = [q, q']`` are
physical coordinates; the configuration offset ``theta0`` expands about a set-point.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..models.multilink import MultiLinkModel
from ..series import Series, jets


def _outer(a: Series, b: NDArray[np.float64], n: int) -> Series:
    """Series vector a (n,) times constant vector b: a_i b_j."""
    return a.reshape((n, 1)).scale(np.asarray(b)[None, :])


def multilink_vector_field(model: MultiLinkModel, x: Series, u: Series, *,
                           theta0: ArrayLike | None = None) -> Series:
    """f(x, u) of the n-link arm on series; ``x`` (2 nq,), ``u`` (n_links,).

    ``theta0`` (n_links,) shifts the joint angles: the series is f at
    ``[theta0 + theta, delta, q']`` (a set-point as origin).

    With ``model.stiffening`` the geometric-stiffening terms of the kernel are included
    (``M += -(d' S d) a a'``, ``h += -2 al' (d' S d') a + al'^2 S d``, docs/multilink.md).
    """
    c = model.closed_form_constants()
    stiff = bool(getattr(model, "stiffening", False))
    nl, nq = model.n_links, model.nq
    nv, order = x.nvars, x.order
    q = x[:nq]
    qd = x[nq:]
    off = np.zeros(nq)
    if theta0 is not None:
        off[:nl] = np.asarray(theta0, dtype=float)
    M = Series.constant(c["MCONST"], nv, order)
    h = Series.zeros(nv, order, (nq,))
    JP0 = Series.zeros(nv, order, (nq,))
    JP1 = Series.zeros(nv, order, (nq,))
    bP0 = Series.zeros(nv, order)
    bP1 = Series.zeros(nv, order)
    for i in range(nl):
        a = c["A"][i]
        al = q.map_components(a[None])[0] + float(a @ off)
        ald = qd.map_components(a[None])[0]
        cs, sn = jets.cos(al), jets.sin(al)
        g00, g01, L = float(c["g00"][i]), float(c["g01"][i]), float(c["L"][i])
        G0 = c["G0"][i]
        g0d = q.map_components(G0[None])[0]
        g0dd = qd.map_components(G0[None])[0]
        Gd = q.map_components(c[f"GPP_{i}"])
        gdd = q.dot(Gd)
        gddd = qd.dot(Gd)
        pr0 = -sn.scale(g01) - g0d * cs
        pr1 = cs.scale(g01) - g0d * sn
        p = JP0 * pr0 + JP1 * pr1
        t = -(JP0 * sn) + JP1 * cs
        M = (M + (JP0.contract(JP0, "i,j->ij") + JP1.contract(JP1, "i,j->ij")).scale(g00)
             + _outer(p, a, nq) + _outer(p, a, nq).contract(
                 Series.constant(np.eye(nq), nv, order), "ij,ik->jk")
             + gdd.scale(np.outer(a, a)) + _outer(t, G0, nq)
             + _outer(t, G0, nq).contract(Series.constant(np.eye(nq), nv, order),
                                          "ij,ik->jk"))
        ald2 = ald * ald
        bx = -ald2.scale(g01) - (g0dd * ald).scale(2.0)
        by = -(g0d * ald2)
        v0 = cs * bx - sn * by
        v1 = sn * bx + cs * by
        sc = pr0 * bP0 + pr1 * bP1 + (ald * gddd).scale(2.0)
        r2b = -(sn * bP0) + cs * bP1
        h = (h + sc.scale(a) + (JP0 * bP0 + JP1 * bP1).scale(g00) + JP0 * v0 + JP1 * v1
             + r2b.scale(G0) - Gd * ald2)
        if stiff:
            Sd = q.map_components(c[f"SG_{i}"])
            M = M - q.dot(Sd).scale(np.outer(a, a))
            h = h - (ald * qd.dot(Sd)).scale(2.0 * a) + Sd * ald2
        TP = c["TP"][i]
        s1 = q.map_components(TP[None])[0]
        s1d = qd.map_components(TP[None])[0]
        ux = -(cs * s1) - sn.scale(L)
        uy = -(sn * s1) + cs.scale(L)
        vx = -ald2.scale(L) - (s1d * ald).scale(2.0)
        vy = -(s1 * ald2)
        JP0 = JP0 + ux.scale(a) - sn.scale(TP)
        JP1 = JP1 + uy.scale(a) + cs.scale(TP)
        bP0 = bP0 + cs * vx - sn * vy
        bP1 = bP1 + sn * vx + cs * vy
    E = np.zeros((nq, nl))
    E[:nl, :nl] = np.eye(nl)
    r = u.map_components(E) - h - q.scale(c["K"]) - qd.scale(c["F"])
    if np.any(c["C"] != 0):
        r = r - jets.tanh(qd.scale(0.5 * c["KAP"])).scale(c["C"])
    qdd = jets.solve(M, r)
    return Series.concat([qd, qdd])
