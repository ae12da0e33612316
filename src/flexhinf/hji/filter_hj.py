r"""Power series of the second (filter) Hamilton-Jacobi equation of Isidori & Astolfi (1992).

In the solver's weighted inputs (``u~``, ``w~``, see :mod:`flexhinf.hji.problem`) and the
scaled measurement ``y~ = h2~(x) + k21~ w~`` with ``k21~ k21~' = I`` and ``g1(x) k21~' = 0``,
with ``alpha1 = w~*(x)``, ``alpha2 = u~*(x)`` from the state-feedback HJI, the equation is

    H2(x) = Q_x(x) F2(x) + 1/(4 gamma^2) Q_x g1(x) g1(x)' Q_x' + |alpha2(x)|^2
            - gamma^2 |h2~(x)|^2 = 0,          F2(x) = f(x) + g1(x) alpha1(x),

and the output-injection gain G~(x) (n x ny) is any solution of ``Q_x(x) G~(x) = 2 gamma^2
h2~(x)'``.  ``Q = x'P_Q x + Q3 + ...`` with ``P_Q = gamma^2 Y^-1 - X`` (X = P of the state
feedback, Y the filter Riccati solution); the linear part of the Hamiltonian flow is
``A_q = A_t + gamma^-2 B1 B1' P_Q`` (anti-Hurwitz), so ``grad Q_m . A_q x = -R_m`` is solved by
the same triangular Lie solver as the state-feedback recursion.  See
``docs/nonlinear-output-feedback.md`` for the derivation, the conventions and the choice of
G~ (Euler's formula, degree by degree).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..series import Series
from ..series.monomials import count
from ..series.series import block_contract, block_gradient
from .lie import LieSolver
from .problem import quadratic_block

FilterForm = Literal["affine", "general"]


@dataclass(frozen=True)
class FilterSeries:
    """Power series of the filter equation (internal coordinates).

    Attributes
    ----------
    value : Series
        Q(x), degrees 2 .. order + 1.
    gain : Series
        G~(x), components (n, ny), degrees 0 .. order - 1 (for the scaled output y~).
    residual_degrees, residual_size, residual_relative : ndarray
        H2 of the truncated Q expanded to degree order + 2, by degree 2 .. order + 2.
    identity_residual : float
        max coefficient of ``Q_x G~ - 2 gamma^2 h2~'`` over degrees 1 .. order, relative to
        the largest coefficient of ``2 gamma^2 h2~``.
    resonance_margin : float
        min |sum beta_i lambda_i(A_q)| over degrees 3 .. order + 1.
    imag_residue : float
        Largest imaginary residue of the complex Schur solves (round-off diagnostic).
    form : {"affine", "general"}
        Which equation was solved: H2 of the affine plant (this module) or the general
        equation ``K = 0`` for ``U = V + Q`` (:mod:`flexhinf.hji.filter_general`).
    """

    value: Series
    gain: Series
    residual_degrees: NDArray[np.intp]
    residual_size: NDArray[np.float64]
    residual_relative: NDArray[np.float64]
    identity_residual: float
    resonance_margin: float
    imag_residue: float
    form: FilterForm = "affine"


class _Blocks:
    """Degree-restricted products for H2 (only the needed homogeneous blocks are formed).

    The quadratic term is ``p'g1 g1'p = |t|^2`` with ``t = g1'p`` (r components), which
    avoids forming the n x n series g1 g1'.
    """

    def __init__(self, n: int, F2: Series, g1: Series, qf: Series):
        self.n = n
        self.F2, self.qf = F2, qf
        self.r = g1.shape[1]
        # per degree, only the disturbance columns that are non-zero there (e.g. the arm:
        # a constant process-noise field at degree 0, one state-dependent column above it)
        self.g1: list[tuple[NDArray[np.intp], NDArray[np.float64]] | None] = []
        for b in g1.blocks:
            if b is None:
                self.g1.append(None)
                continue
            cols = np.nonzero(np.any(b != 0, axis=(0, 1)))[0]
            self.g1.append(None if cols.size == 0
                           else (cols, np.ascontiguousarray(b[:, :, cols])))
        self.p: list[NDArray[np.float64] | None] = [None]
        self.t_cache: dict[tuple[int, int], NDArray[np.float64] | None] = {}

    def t(self, j: int, pmax: int) -> NDArray[np.float64] | None:
        """Degree-j block of g1' p with p up to degree pmax."""
        amax = min(j, pmax, len(self.p) - 1)
        key = (j, amax)
        if key in self.t_cache:
            return self.t_cache[key]
        out = None
        for a in range(1, amax + 1):
            c = j - a
            gc = self.g1[c] if c < len(self.g1) else None
            pa = self.p[a]
            if gc is None or pa is None:
                continue
            if out is None:
                out = np.zeros((count(self.n, j), self.r))
            cols, blk = gc
            out[:, cols] += block_contract(self.n, blk, c, pa, a, "ik,i->k")
        self.t_cache[key] = out
        return out

    def hamiltonian(self, d: int, pmax: int, gamma: float) -> tuple[NDArray[np.float64], float]:
        """Degree-d block of H2 with p up to degree pmax, and the largest term there."""
        n = self.n
        t1 = np.zeros(count(n, d))
        t2 = np.zeros(count(n, d))
        for a in range(1, min(pmax, d - 1, len(self.p) - 1) + 1):
            pa = self.p[a]
            Fb = self.F2.blocks[d - a] if d - a <= self.F2.order else None
            if pa is not None and Fb is not None:
                block_contract(n, pa, a, Fb, d - a, "k,k->", out=t1)
        for a in range(1, d // 2 + 1):
            ta, tb = self.t(a, pmax), self.t(d - a, pmax)
            if ta is None or tb is None:
                continue
            f = 1.0 if 2 * a == d else 2.0
            t2 += f * block_contract(n, ta, a, tb, d - a, "k,k->")
        t2 *= 0.25 / gamma**2
        qd = self.qf.blocks[d] if d <= self.qf.order else None
        q = qd if qd is not None else np.zeros(count(n, d))
        scale = max(float(np.max(np.abs(t), initial=0.0)) for t in (t1, t2, q))
        return t1 + t2 + q, scale


def solve_filter_series(*, n: int, order: int, gamma: float, F2: Series, g1: Series,
                        qf: Series, h2: Series, PQ: NDArray[np.float64], Aq: NDArray[np.float64],
                        resonance_rtol: float = 1e-9) -> FilterSeries:
    """Solve H2 = 0 for Q to degree ``order + 1`` and G~ to degree ``order - 1``.

    Parameters
    ----------
    n, order, gamma
        States, order k, attenuation level (finite).
    F2 : Series
        ``f(x) + g1(x) alpha1(x)`` (components (n,)) to degree ``order + 1``.
    g1 : Series
        Disturbance input field (n, r) to degree ``order``.
    qf : Series
        ``|alpha2|^2 - gamma^2 |h2~|^2`` to degree ``order + 2``.
    h2 : Series
        Scaled measurement h2~ (components (ny,)) to degree ``order``.
    PQ, Aq : ndarray
        Quadratic part of Q and the linear part of the Hamiltonian flow.
    """
    k = order
    lie = LieSolver(Aq, resonance_rtol=resonance_rtol)
    margin = math.inf
    for d in range(3, k + 2):
        margin = min(margin, lie.check(d))
    H = _Blocks(n, F2, g1, qf)
    Qb: list[NDArray[np.float64] | None] = [None, None, quadratic_block(PQ)]
    H.p.append(2.0 * PQ)
    imag_max = 0.0
    for m in range(3, k + 2):
        Rm, _ = H.hamiltonian(m, m - 2, gamma)
        Qm, imag = lie.solve(-Rm, m)
        imag_max = max(imag_max, imag / max(1.0, float(np.max(np.abs(Qm), initial=0.0))))
        Qb.append(Qm)
        H.p.append(block_gradient(n, Qm, m))
    value = Series(n, k + 1, Qb, shape=())
    # residual of the truncated Q, degrees 2 .. k + 2
    degs = np.arange(2, k + 3)
    sizes, rels = [], []
    for dg in degs:
        Hd, sc = H.hamiltonian(int(dg), k, gamma)
        sz = float(np.max(np.abs(Hd), initial=0.0))
        sizes.append(sz)
        rels.append(sz / sc if sc > 0 else (0.0 if sz == 0 else math.inf))
    gain, idres = injection_gain(n=n, order=k, gamma=gamma, p=H.p, h2=h2, PQ=PQ)
    return FilterSeries(value=value, gain=gain, residual_degrees=degs,
                        residual_size=np.array(sizes), residual_relative=np.array(rels),
                        identity_residual=idres, resonance_margin=margin,
                        imag_residue=imag_max, form="affine")


def injection_gain(*, n: int, order: int, gamma: float, p: list[NDArray[np.float64] | None],
                   h2: Series, PQ: NDArray[np.float64]) -> tuple[Series, float]:
    """G~ (degrees 0 .. order - 1) from ``Q_x G~ = 2 gamma^2 h2~'``, degree by degree.

    ``p[a]`` is the degree-a block ``(N_a, n)`` of ``Q_x'`` (``p[1] = 2 P_Q x``).  At degree
    d + 1 the identity reads ``x' P_Q G~_d = s`` (per column), with ``s`` the degree-(d + 1)
    block of ``gamma^2 h2~ - p' G~ / 2`` over the G~ blocks already known; by Euler's formula
    for homogeneous polynomials (``x . grad s = (d + 1) s``) one solution is
    ``G~_d = P_Q^-1 grad s / (d + 1)``, the choice used throughout.  Returns G~ and
    the residual of the identity over degrees 1 .. order, relative to the larger of
    ``2 gamma^2 |h2~|`` and the terms of ``Q_x G~`` (``|Q_x| |G~|``, coefficient-wise), so
    that round-off in a sum of large cancelling terms is not reported as an error.
    """
    k = order
    ny = h2.shape[0]
    PQinv = np.linalg.inv(PQ)
    g2 = gamma**2
    Gb: list[NDArray[np.float64]] = []

    def pG(d: int) -> NDArray[np.float64]:
        """Degree-d block of p' G with the G blocks known so far."""
        out = np.zeros((count(n, d), ny))
        for e, Ge in enumerate(Gb):
            a = d - e
            pa = p[a] if 1 <= a < len(p) else None
            if pa is not None:
                block_contract(n, pa, a, Ge, e, "i,ij->j", out=out)
        return out

    for d in range(k):
        s = g2 * _block(h2, d + 1, ny, n) - 0.5 * pG(d + 1)  # (N_{d+1}, ny)
        grads = block_gradient(n, s, d + 1)  # (N_d, ny, n)
        Gb.append(np.einsum("il,kjl->kij", PQinv, grads) / (d + 1))
    gain = Series(n, max(k - 1, 0), Gb, shape=(n, ny))
    idres, ref = 0.0, 0.0
    for d in range(1, k + 1):
        hd = 2 * g2 * _block(h2, d, ny, n)
        ref = max(ref, float(np.max(np.abs(hd), initial=0.0)))
        idres = max(idres, float(np.max(np.abs(pG(d) - hd), initial=0.0)))
    # scale of the terms that cancel in p' G (|p|' |G|): with large higher-degree gains
    # (P_Q close to singular) they exceed 2 gamma^2 |h2| by many orders of magnitude and
    # the identity can only hold to round-off relative to them (componentwise backward
    # error); measured against |h2| alone, round-off of 1e-16 looked like 1e-8 at order 3
    # and 1e-3 at order 5 on a two-state draw (tests/hji/test_output_feedback_property.py)
    pabs = [None if b is None else np.abs(b) for b in p]
    scale = ref
    for d in range(1, k + 1):
        out = np.zeros((count(n, d), ny))
        for e, Ge in enumerate(Gb):
            a = d - e
            pa = pabs[a] if 1 <= a < len(pabs) else None
            if pa is not None:
                block_contract(n, pa, a, np.abs(Ge), e, "i,ij->j", out=out)
        scale = max(scale, float(np.max(out, initial=0.0)))
    return gain, idres / max(scale, 1e-300)


def _block(s: Series, d: int, ny: int, n: int) -> NDArray[np.float64]:
    b = s.blocks[d] if d <= s.order else None
    return np.zeros((count(n, d), ny)) if b is None else b
