r"""The filter Hamilton-Jacobi equation for plants not affine in (u, w) (Isidori & Kang 1995).

Plant (the solver's convention, weighted inputs ``u~``, ``w~``, :mod:`flexhinf.hji.problem`),
with the scaled measurement ``y~ = h2~(x) + k21~ w~`` (``k21~ k21~' = I``)::

    x' = f(x, u~, w~),   L(x, u~, w~) = q(x) + |u~|^2 - gamma^2 |w~|^2,
    H(x, p, u~, w~) = p' f(x, u~, w~) + L(x, u~, w~).

The noise directions do not drive the state: ``d f / d w~ (x, u~, w~) k21~' = 0`` for every
(x, u~, w~) (checked on the series, :func:`noise_direction_residual`).  With V the solution of
the state-feedback HJI, the filter equation is written for ``U = V + Q``::

    K(x) = max_w~ H(x, U_x', 0, w~) - gamma^2 |h2~(x)|^2 = 0,        Q = U - V,

that is, U solves the (uncontrolled, u~ = 0) HJ equation of ``x' = f(x, 0, w~)`` with the
indefinite running cost ``q(x) - gamma^2 |h2~(x)|^2``.  The output-injection gain is the same
as in the affine case, ``Q_x G~ = 2 gamma^2 h2~'``.  For an affine plant
``f = f0 + g1 w~ + g2 u~`` the equation ``K = 0`` is, term by term, the affine filter
equation H2 of :mod:`flexhinf.hji.filter_hj` once the state-feedback HJI is subtracted
(``docs/nonlinear-output-feedback.md`` section 2a gives the derivation); the quadratic part
of U is ``gamma^2 Y^-1 = X + P_Q`` (Y the DGKF filter Riccati solution).

The maximiser ``w^(x)`` of ``w~ -> H(x, U_x', 0, w~)`` is found, degree by degree, from the
stationarity condition ``2 gamma^2 w~ = (d f / d w~)(x, 0, w~)' U_x'`` (a contraction in the
degree, because ``U_x = O(|x|)``); the Hessian there is ``-2 gamma^2 I + O(|x|)``, so the
maximum exists locally for every plant.  The degree-m part of K depends on the unknown
``U_m`` only through ``grad U_m . A_q x`` with ``A_q = A + gamma^-2 B1 B1' (X + P_Q)``
(envelope theorem), which is anti-Hurwitz when the Riccati conditions hold; it is solved by
the same triangular Lie solver as the state-feedback recursion.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..series import Series
from ..series.monomials import count, derivative_table, exponents, rank
from ..series.series import block_gradient
from .filter_hj import FilterSeries, injection_gain
from .lie import LieSolver
from .problem import quadratic_block
from .solver import input_powers


def nonaffine_size(C: list[Series]) -> float:
    """Largest coefficient of the terms of degree >= 2 in the inputs, relative to the
    largest of degrees 0 and 1 (0 for a plant affine in (u, w))."""
    ref = max([float(np.max(c.norms(), initial=0.0)) for c in C[:2]] + [1.0])
    top = max([float(np.max(c.norms(), initial=0.0)) for c in C[2:]] + [0.0])
    return top / ref


def restrict_to_disturbance(C: list[Series], m: int, r: int
                            ) -> tuple[list[Series], NDArray[np.intp]]:
    """The input split of ``f(x, 0, w~)`` in the w~ components that f depends on.

    ``C[b]`` has components ``(n, N_b(m + r))`` (monomials in ``c = (u~, w~)``).  Returns
    ``(Cw, used)``: ``used`` are the indices of the w~ components that appear in
    ``f(x, 0, w~)`` (the others, e.g. measurement noise, have a zero maximiser and drop out
    of K), and ``Cw[b]`` has components ``(n, N_b(len(used)))``: the monomials without a u~
    factor and without an unused component, re-indexed as monomials in ``w~[used]``.
    """
    nc = m + r
    rows: list[tuple[NDArray[np.int64], NDArray[np.intp]]] = []
    present = np.zeros(r, dtype=bool)
    for b, Cb in enumerate(C):
        E = exponents(nc, b).astype(np.int64)
        sel = np.nonzero(E[:, :m].sum(axis=1) == 0)[0]
        rows.append((E[sel, m:], sel))
        for blk in Cb.blocks:
            if blk is None or sel.size == 0:
                continue
            nz = np.any(blk[..., sel] != 0, axis=tuple(range(blk.ndim - 1)))
            if np.any(nz):
                present |= np.any(E[sel[nz], m:] > 0, axis=0)
    used = np.nonzero(present)[0].astype(np.intp)
    ru = int(used.size)
    out: list[Series] = []
    for b, Cb in enumerate(C):
        Ew, sel = rows[b]
        keep = np.nonzero(Ew[:, np.setdiff1d(np.arange(r), used)].sum(axis=1) == 0)[0] \
            if ru < r else np.arange(Ew.shape[0])
        pos = rank(Ew[keep][:, used]) if (ru and b) else np.zeros(keep.size, np.int64)
        src = sel[keep]
        nb = count(ru, b)
        blocks: list[NDArray[np.float64] | None] = []
        for blk in Cb.blocks:
            if blk is None:
                blocks.append(None)
                continue
            new = np.zeros(blk.shape[:-1] + (nb,), dtype=blk.dtype)
            new[..., pos] = blk[..., src]
            blocks.append(new)
        out.append(Series(Cb.nvars, Cb.order, blocks, shape=Cb.shape[:-1] + (nb,),
                          dtype=Cb.dtype))
    return out, used


def noise_direction_residual(C: list[Series], directions: NDArray[np.float64]) -> float:
    """max |d f / d c (x, c) . d_j| over the coefficients of every input power (b >= 1).

    ``directions`` is ``(m + r, ny)``: the noise directions in the input space c = (u~, w~).
    Zero means that f does not depend on the inputs along those directions at all.
    """
    worst = 0.0
    for b in range(1, len(C)):
        Cb = C[b]
        nc = int(directions.shape[0])
        src, fac = derivative_table(nc, b)
        for blk in Cb.blocks:
            if blk is None:
                continue
            D = np.einsum("antj,jy->anty", blk[..., src] * fac, directions)
            worst = max(worst, float(np.max(np.abs(D), initial=0.0)))
    return worst


class _Hamiltonian:
    """``K`` of a truncated U: the maximiser w^, then ``U_x f(x, 0, w^) + qK - gamma^2|w^|^2``."""

    def __init__(self, n: int, r: int, gamma: float, Cw: list[Series], qK: Series):
        self.n, self.r, self.g2 = n, r, gamma * gamma
        self.Cw, self.qK = Cw, qK
        self.tables = [derivative_table(r, b) if b >= 1 and r else None
                       for b in range(len(Cw))]

    def _s(self, p: Series, D: int) -> list[Series | None]:
        """``s_b = p . Cw_b`` (components N_b(r)) to degree D."""
        out: list[Series | None] = []
        for Cb in self.Cw:
            if Cb.maxdeg < 0:
                out.append(None)
                continue
            out.append(p.with_order(D).contract(Cb.with_order(D), "k,kj->j"))
        return out

    def maximiser(self, p: Series, D: int, w0: Series | None = None,
                  iterations: int | None = None) -> Series:
        """w^ to degree D: the fixed point of ``w = (d f/d w~)' p / (2 gamma^2)``.

        Each pass fixes one more degree (the degree-j part of the map depends on w up to
        degree j - 1 and on p up to degree j), so ``iterations`` passes from a ``w0`` exact
        through degree ``D - iterations`` give w^ exact through degree D (default: D passes
        from 0).
        """
        n, r = self.n, self.r
        w = Series.zeros(n, D, (r,)) if w0 is None else w0.with_order(D)
        if r == 0:
            return w
        s = self._s(p, D)
        # d (p . Cw_b c^b) / dc as coefficients of c^[b-1], with b
        grads: list[tuple[int, Series]] = []
        for b in range(1, len(self.Cw)):
            sb = s[b]
            tab = self.tables[b]
            if sb is None or tab is None:
                continue
            src, fac = tab
            blocks = [None if blk is None else blk[:, src] * fac for blk in sb.blocks]
            grads.append((b, Series(n, sb.order, blocks, shape=src.shape)))  # (N_{b-1}, r)
        for _ in range(D if iterations is None else iterations):
            P = input_powers(w, max(len(self.Cw) - 2, 0))
            acc = Series.zeros(n, D, (r,))
            for b, gb in grads:
                acc = acc + gb.contract(P[b - 1].with_order(D), "tj,t->j")
            w = acc.scale(0.5 / self.g2)
        return w

    def evaluate(self, U: Series, D: int, wdeg: int, w0: Series | None = None,
                 iterations: int | None = None) -> tuple[list[Series], Series]:
        """The terms of K to degree D (p from U, w^ to degree ``wdeg``) and w^."""
        n = self.n
        p = U.gradient().with_order(D)
        w = self.maximiser(p.truncate(wdeg), wdeg, w0, iterations).with_order(D)
        P = input_powers(w, len(self.Cw) - 1)
        pf = Series.zeros(n, D, ())
        for b, Cb in enumerate(self.Cw):
            if Cb.maxdeg < 0:
                continue
            fb = Cb.with_order(D).contract(P[b].with_order(D), "kj,j->k")
            pf = pf + p.dot(fb)
        ww = w.dot(w).scale(-self.g2)
        return [pf, self.qK.with_order(D), ww], w


def solve_general_filter_series(*, n: int, r: int, order: int, gamma: float, Cw: list[Series],
                                qK: Series, h2: Series, value: Series,
                                U2: NDArray[np.float64], PQ: NDArray[np.float64],
                                Aq: NDArray[np.float64],
                                resonance_rtol: float = 1e-9) -> FilterSeries:
    """Solve ``K = 0`` for ``U = V + Q`` to degree ``order + 1``; Q and G~ from it.

    Parameters
    ----------
    n, r, order, gamma
        States, number of disturbance components in ``Cw``, order k, finite attenuation
        level.
    Cw : list of Series
        Input split of ``f(x, 0, w~)`` (:func:`restrict_to_disturbance`), to degree k + 1.
    qK : Series
        ``q(x) - gamma^2 |h2~(x)|^2`` to degree k + 2.
    h2 : Series
        Scaled measurement h2~ (components (ny,)) to degree k.
    value : Series
        V of the state-feedback HJI (degrees 2 .. k + 1).
    U2, PQ, Aq : ndarray
        ``X + P_Q`` (quadratic part of U), ``P_Q`` and the linear part of the Hamiltonian
        flow of K.

    Returns
    -------
    FilterSeries
        ``form = "general"``; the residual is that of K (degrees 2 .. k + 2), which equals
        the affine H2 when the plant is affine (up to the state-feedback residual).
    """
    k = order
    lie = LieSolver(Aq, resonance_rtol=resonance_rtol)
    margin = math.inf
    for d in range(3, k + 2):
        margin = min(margin, lie.check(d))
    ham = _Hamiltonian(n, r, gamma, Cw, qK)
    Ub: list[NDArray[np.float64] | None] = [None, None, quadratic_block(U2)]
    imag_max = 0.0
    w_prev: Series | None = None
    for m in range(3, k + 2):
        U = Series(n, m - 1, Ub[:m], shape=())
        # w^ through degree m - 2: one pass from the previous step's (exact through m - 3)
        terms, w_prev = ham.evaluate(U, m, m - 2, w0=w_prev, iterations=1)
        Rm = sum((t.block(m) for t in terms), np.zeros(count(n, m)))
        Um, imag = lie.solve(-Rm, m)
        imag_max = max(imag_max, imag / max(1.0, float(np.max(np.abs(Um), initial=0.0))))
        Ub.append(Um)
    U = Series(n, k + 1, Ub, shape=())
    terms, _ = ham.evaluate(U, k + 2, k, w0=w_prev, iterations=1 if w_prev is not None else k)
    degs = np.arange(2, k + 3)
    sizes, rels = [], []
    for dg in degs:
        blocks = [t.block(int(dg)) for t in terms]
        Hd = sum(blocks, np.zeros(count(n, int(dg))))
        sz = float(np.max(np.abs(Hd), initial=0.0))
        sc = max(float(np.max(np.abs(b), initial=0.0)) for b in blocks)
        sizes.append(sz)
        rels.append(sz / sc if sc > 0 else (0.0 if sz == 0 else math.inf))
    Vb = value.with_order(k + 1)
    Qb: list[NDArray[np.float64] | None] = [None, None, quadratic_block(PQ)]
    for m in range(3, k + 2):
        Qb.append(Ub[m] - Vb.block(m))
    Q = Series(n, k + 1, Qb, shape=())
    p: list[NDArray[np.float64] | None] = [None]
    for m in range(2, k + 2):
        blk = Qb[m]
        p.append(None if blk is None else block_gradient(n, blk, m))
    gain, idres = injection_gain(n=n, order=k, gamma=gamma, p=p, h2=h2, PQ=PQ)
    return FilterSeries(value=Q, gain=gain, residual_degrees=degs,
                        residual_size=np.array(sizes), residual_relative=np.array(rels),
                        identity_residual=idres, resonance_margin=margin,
                        imag_residue=imag_max, form="general")
