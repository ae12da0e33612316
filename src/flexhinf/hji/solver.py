r"""Power-series solution of the Hamilton-Jacobi-Isaacs equation (thesis 3.5, (3.7)-(3.15)).

Problem (see :mod:`flexhinf.hji.problem` for the conventions)::

    x' = f(x, u, w),    H(x, p, u, w) = p' f(x, u, w) + q(x) + |u|^2 - gamma^2 |w|^2,
    find V(x) = V2 + V3 + ...,  u* = u1 + u2 + ...,  w* = w1 + w2 + ...  with
    H(x, V_x', u*, w*) = 0,  f_u' V_x' + 2 u* = 0,  f_w' V_x' - 2 gamma^2 w* = 0.

"Order k": u*, w* to degree k and V to degree k + 1.

**The recursion as implemented** (the corrected form of (3.10)-(3.15)).  Write
``p = V_x' = p1 + p2 + ...`` (``p_j = grad V_{j+1}``, degree j).

1. ``V2 = x'Px`` with P the stabilising solution of (3.7); ``p1 = 2 P x``;
   ``u1 = -1/2 G' p1 = -G'P x``, ``w1 = 1/(2 gamma^2) K' p1 = K'P x / gamma^2``;
   ``F_* = F + G K_u + K K_w = F + (K K'/gamma^2 - G G') P``.
2. For ``m = 3, ..., k + 1``:

   * ``R_m = [H(x, p_{<=m-2}, u_{<=m-2}, w_{<=m-2})]^[m]`` -- the degree-m part of the
     Hamiltonian evaluated with the terms already known (all of f, including its
     non-affine dependence on u and w, is composed with the truncated u*, w*);
   * solve ``grad V_m . F_* x = -R_m`` (3.13) on degree-m polynomials
     (:class:`~flexhinf.hji.lie.LieSolver`);
   * ``u_{m-1} = -1/2 [f_u(x, u*, w*)' p]^[m-1]``, ``w_{m-1} = 1/(2 gamma^2)
     [f_w(x, u*, w*)' p]^[m-1]`` with p up to degree m - 1 and u*, w* up to degree m - 2
     ((3.11)-(3.12) order by order; these are explicit because ``f_u - G`` and ``f_w - K``
     vanish at the origin).

   Two facts make this exact: the unknown ``p_{m-1}`` enters ``[H]^[m]`` only through
   ``p_{m-1}' F_* x`` (its products with higher-degree parts of f have degree > m), and the
   unknowns ``u_{m-1}, w_{m-1}`` do not enter ``[H]^[m]`` at all, because their first-order
   contributions ``(G'p1 + 2u1)' u_{m-1}`` and ``(K'p1 - 2 gamma^2 w1)' w_{m-1}`` vanish at
   the saddle point.  The thesis' (3.13) sums ``V_x^(k) [...]^(m+1-k)`` from ``k = 2``, which
   formally involves ``u_{m-1}, w_{m-1}``; they cancel, so R may (and here does) omit them.
   (3.14)-(3.15) are the same update written with ``p^(k+1) = grad V_{k+1}``.

   Note on (3.8)-(3.9): with V = x'Px and P from (3.7), the saddle point is
   ``u1 = -G'Px`` and ``w1 = K'Px / gamma^2`` (that is ``-1/2 G' V_x'`` and
   ``1/(2 gamma^2) K' V_x'``); the printed ``-1/2 G'Px`` and ``K'Px/(2 gamma^2)`` -- and the
   F_* of (3.10) built from them -- drop a factor 2.  See ``docs/hji.md``.

3. The residual ``H(x, V_x', u*, w*)`` of the truncated solution is expanded to degree
   ``k + 2``; its degrees ``<= k + 1`` vanish (to round-off) and its lowest non-zero degree
   is ``k + 2``.

Inputs are split as ``f = sum_b C_b(x) c^[b]`` (``c = (u, w)``); the powers
``c*(x)^beta`` for all |beta| = b form one vector series, so the composition
``f(x, u*(x), w*(x))`` and the derivatives ``f_u, f_w`` at the saddle point cost a handful of
vectorised block products per degree.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    NumericalAccuracyWarning,
    ProblemTooLargeError,
    SpecError,
)
from ..series.monomials import MAX_DEGREE, count, derivative_table, parent_table
from ..series.series import CHUNK_ELEMENTS, Series, block_contract, block_gradient, block_mul
from ..validation import as_float_array, check_scalar
from . import _riccati
from ._riccati import RiccatiResult
from .lie import LieSolver
from .problem import HJIProblem, quadratic_block

if TYPE_CHECKING:  # (imported where used: the JSON summary of ``flexhinf hji`` needs none)
    from ..series.polymap import PolyMap

CONVENTION = (
    "x' = f(x, u, w); z = [h(x); u]; L = |h(x)|^2 + |u|^2 - gamma^2 |w|^2 (weights folded in "
    "h and by u = L^-T u~ for u'Ru); H = V_x f + L; V = x'Px + V3 + ..., P the stabilising "
    "PSD solution of F'P + PF + P(KK'/gamma^2 - GG')P + J'J = 0 (3.7); saddle point "
    "u* = -1/2 f_u' V_x' (so u1 = -G'Px), w* = 1/(2 gamma^2) f_w' V_x' (w1 = K'Px/gamma^2); "
    "order k: u*, w* to degree k, V to degree k+1; gamma = inf: HJB (no disturbance)")

#: default caps for :func:`solve_hji` (refused above unless ``force=True``)
MAX_UNKNOWNS = 5_000_000
#: highest order k (the residual has degree k + 2, at most the series' MAX_DEGREE)
MAX_ORDER = MAX_DEGREE - 2
#: largest finite attenuation level (gamma^2 must be a finite float)
MAX_GAMMA = 1e150
MAX_MEMORY = 4 * 2**30


@dataclass(frozen=True)
class SizeEstimate:
    """Size of a solve: unknown coefficients and an estimate of the peak memory."""

    n: int
    order: int
    unknowns: int
    value_unknowns: int
    memory_bytes: int

    def describe(self) -> str:
        """One-line summary."""
        return (f"n = {self.n}, order {self.order}: {self.unknowns:,} unknown coefficients "
                f"({self.value_unknowns:,} in V), estimated peak memory "
                f"{self.memory_bytes / 2**20:,.0f} MiB")


def estimate_size(n: int, m: int, r: int, order: int, *, residual: bool = True) -> SizeEstimate:
    """Unknowns and peak-memory estimate of an order-``order`` solve in n states.

    Memory: the product index tables (int32) of the top degree (``order + 2`` with the
    residual), the product temporaries (float64; chunked to
    :data:`flexhinf.series.series.CHUNK_ELEMENTS` numbers, plus the scatter targets), the
    solution and the Taylor data.
    """
    k = order
    vu = sum(count(n, d) for d in range(2, k + 2))
    uu = (m + r) * sum(count(n, d) for d in range(1, k + 1))
    top = k + 2 if residual else k + 1
    pairs = [(a, top - a) for a in range(1, top)]
    tables = sum(4 * count(n, a) * count(n, b) for a, b in pairs if a <= b)
    temp = min(max((8 * count(n, a) * count(n, b) for a, b in pairs), default=0),
               8 * CHUNK_ELEMENTS) + 8 * count(n, top) * 4
    sol = 8 * (vu * (n + 2) + uu * 2)
    taylor = 8 * n * (m + r + 1) * sum(count(n, d) for d in range(0, k + 2))
    return SizeEstimate(n=n, order=k, unknowns=vu + uu, value_unknowns=vu,
                        memory_bytes=int(tables + 2 * temp + sol + taylor + 50 * 2**20))


@dataclass(frozen=True)
class ResidualReport:
    """HJI residual ``H(x, V_x', u*, w*)`` of the truncated solution, by degree.

    Attributes
    ----------
    degrees : ndarray of int
        2 .. order + 2.
    size : ndarray
        max |coefficient| of the residual at each degree.
    relative : ndarray
        ``size`` divided by the largest coefficient of the terms summed at that degree.
    lowest_degree : int | None
        Lowest degree with ``relative > rtol`` (``order + 2`` for a correct solution of a
        generic problem); ``None`` if the residual vanishes through degree ``order + 2``
        (the truncated solution is then exact to a higher order, e.g. by symmetry).
    lowest_size : float
        ``size`` at that degree.
    rtol : float
    series : Series
        The residual polynomial (degrees 2 .. order + 2).
    """

    degrees: np.ndarray
    size: np.ndarray
    relative: np.ndarray
    lowest_degree: int | None
    lowest_size: float
    rtol: float
    series: Series = field(repr=False)

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {"degrees": self.degrees.tolist(), "size": self.size.tolist(),
                "relative": self.relative.tolist(),
                "lowest_degree": None if self.lowest_degree is None else int(self.lowest_degree),
                "lowest_size": float(self.lowest_size), "rtol": self.rtol,
                "expected_lowest_degree": int(self.degrees[-1])}


@dataclass(frozen=True, eq=False)
class HJIResult:
    """Power-series solution of the HJI equation.

    Attributes
    ----------
    value : Series
        V(x), degrees 2 .. order + 1.
    control, disturbance : Series
        u*(x) (m components) and w*(x) (r components), degrees 1 .. order, in the
        problem's original (unweighted) input variables.
    gamma : float
    order : int
    P : ndarray
        Quadratic part V2 = x'Px.
    closed_loop : ndarray
        F_* (linear part of the worst-case closed loop x' = f(x, u*, w*)).
    closed_loop_eigs : ndarray
    resonance_margin : float
        min over degrees 3..order+1 of min |sum beta_i lambda_i(F_*)|.
    residual : ResidualReport | None
    timings : dict
        Seconds per stage (``"riccati"``, ``"taylor"``, ``"degree_3"``, ..., ``"residual"``,
        ``"total"``).
    convention : str
    riccati : RiccatiResult
    state_names, control_names, disturbance_names : tuple of str
    status : str
        ``"ok"`` or ``"inaccurate"`` (residual above the tolerance below degree order + 2).
    message : str
    """

    value: Series
    control: Series
    disturbance: Series
    gamma: float
    order: int
    P: np.ndarray
    closed_loop: np.ndarray
    closed_loop_eigs: np.ndarray
    resonance_margin: float
    residual: ResidualReport | None
    timings: dict
    convention: str
    riccati: RiccatiResult
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    status: str
    message: str

    # ------------------------------------------------------------- controllers
    def control_map(self, order: int | None = None) -> PolyMap:
        """u*(x) as a :class:`~flexhinf.series.PolyMap` (optionally truncated)."""
        s = self.control if order is None else self.control.truncate(order)
        e, c = s.to_monomials()
        from ..series.polymap import PolyMap

        return PolyMap(e, c, self.state_names)

    def disturbance_map(self, order: int | None = None) -> PolyMap:
        """w*(x) as a PolyMap."""
        s = self.disturbance if order is None else self.disturbance.truncate(order)
        e, c = s.to_monomials()
        from ..series.polymap import PolyMap

        return PolyMap(e, c, self.state_names)

    def value_map(self) -> PolyMap:
        """V(x) as a PolyMap (one output)."""
        e, c = self.value.to_monomials()
        from ..series.polymap import PolyMap

        return PolyMap(e, c, self.state_names)

    def u(self, x: ArrayLike) -> np.ndarray:
        """u*(x) at one state (n,) -> (m,)."""
        return self.control_map()(x)

    def u_batch(self, X: ArrayLike) -> np.ndarray:
        """u*(x) at states X (N, n) -> (N, m)."""
        return self.control_map().batch(X)

    def V(self, X: object) -> np.ndarray:
        """V at one state or a batch."""
        return self.value.evaluate(as_float_array("X", X))


# ------------------------------------------------------------------------ internals
class _State:
    """Blocks of the recursion (all in the weighted inputs u~, w~)."""

    def __init__(self, n: int, m: int, r: int, order: int, C: list[Series]):
        self.n, self.m, self.r, self.k = n, m, r, order
        self.nc = m + r
        self.C = C  # C[b]: series in x, components (n, N_b(nc))
        self.Cmin = [c.mindeg for c in C]
        top = order + 2
        self.V: list[np.ndarray | None] = [None] * (top + 1)
        self.p: list[np.ndarray | None] = [None] * (top + 1)  # p[d]: (N_d, n)
        self.uw: list[np.ndarray | None] = [None] * (top + 1)  # uw[d]: (N_d, nc)
        # Pw[b][d]: (N_d, N_b(nc)) -- powers c*^beta, |beta| = b
        self.Pw: list[list[np.ndarray | None]] = [[None] * (top + 1) for _ in range(len(C))]
        self.Pw[0][0] = np.ones((1, 1))
        # s_part[(b, d)] = (a_max included, partial sum of p_a . C_b[d - a]) (see s_block)
        self.s_part: dict[tuple[int, int], tuple[int, np.ndarray | None]] = {}
        # R[m], Rscale[m]: [H]^[m] of the recursion step m (known terms only) and the largest
        # term summed in it (for the residual, see hamiltonian_increment)
        self.R: dict[int, np.ndarray] = {}
        self.Rscale: dict[int, float] = {}
        self.scale_acc = 0.0

    # degree-d block of s_b = p . C_b using p up to degree pmax
    def s_block(self, b: int, d: int, pmax: int) -> np.ndarray | None:
        """Degree-d block of ``s_b = p . C_b`` with the terms ``p_a``, ``a <= pmax``.

        Partial sums are kept and extended when later calls allow more terms (``pmax`` only
        grows during a solve), so every product ``p_a . C_b[d - a]`` is formed once.  The
        returned array may be extended in place by a later call: use it before that.
        """
        Cb = self.C[b]
        amax = min(pmax, d - self.Cmin[b])
        key = (b, d)
        done, out = self.s_part.get(key, (0, None))
        if amax < done:  # not reached in a solve (pmax is non-decreasing): recompute
            done, out = 0, None
            keep = False
        else:
            keep = True
        for a in range(done + 1, amax + 1):
            pa = self.p[a]
            e = d - a
            if pa is None or e > Cb.order:
                continue
            cb = Cb.blocks[e]
            if cb is None:
                continue
            out = block_contract(self.n, pa, a, cb, e, "k,kj->j", out=out)
        if keep and amax > done:
            self.s_part[key] = (amax, out)
        return out

    def extend_powers(self, d: int) -> None:
        """After u*, w* of degree d are known: Pw[1][d] = c*[d] and Pw[b][d+1] for b >= 2.

        ``Pw[b][d+1] = sum_{a+e=d+1} Pw[b-1][a] * c*[e]`` (componentwise after gathering the
        parent monomial beta - e_var) only involves c* up to degree d, so every block is
        computed once, when it becomes final.
        """
        n = self.n
        if len(self.Pw) > 1:
            self.Pw[1][d] = self.uw[d]
        t = d + 1
        if t >= len(self.Pw[0]):
            return
        for b in range(2, len(self.Pw)):
            if t < b:
                continue
            par, var = parent_table(self.nc, b)
            out = None
            for a in range(b - 1, t):
                A = self.Pw[b - 1][a]
                e = t - a
                U = self.uw[e]
                if A is None or U is None:
                    continue
                out = block_mul(n, A[:, par], a, U[:, var], e, out=out)
            self.Pw[b][t] = out

    def hamiltonian(self, m: int, pmax: int, umax: int, q: Series, gamma: float,
                    track: list | None = None) -> np.ndarray:
        """[H]^[m] with p up to degree pmax and u*, w* up to umax.

        Every term of ``[H]^[m]`` is a component dot product of a degree-d block and a
        degree-(m - d) block: ``p_a . C_0[m - a]`` (the state part of ``p . f``),
        ``s_b[d] . c*^[b][m - d]`` (``s_b = p . C_b``, the input parts) and
        ``c*_a' W c*_{m-a}`` (``W = diag(1, -gamma^2)``).  Terms with the same degree split
        are summed in one pass (:func:`bilinear_sum`): their components are stacked, so each
        split costs one GEMM and one scatter of ``N_d x N_{m-d}`` products, however many
        terms share it.  ``track`` receives the largest coefficient of each split's sum
        (and of the cost term): the scale of the residual's relative size.
        """
        n = self.n
        terms: list[tuple[np.ndarray, int, np.ndarray, int]] = []
        C0 = self.C[0]
        for a in range(1, min(pmax, m - self.Cmin[0]) + 1):
            e = m - a
            pa = self.p[a]
            cb = C0.blocks[e] if e <= C0.order else None
            if pa is None or cb is None:
                continue
            terms.append((pa, a, cb.reshape(cb.shape[0], -1), e))
        for b in range(1, len(self.C)):
            for d in range(1, m - b + 1):
                e = m - d
                Pb = self.Pw[b][e]
                if Pb is None:
                    continue
                sb = self.s_block(b, d, pmax)
                if sb is not None:
                    terms.append((sb, d, Pb, e))
        g2 = 0.0 if math.isinf(gamma) else gamma**2
        wts = np.concatenate([np.ones(self.m), -g2 * np.ones(self.r)])
        for a in range(1, m):
            e = m - a
            ua, ue = self.uw[a], self.uw[e]
            if a > umax or e > umax or ua is None or ue is None:
                continue
            terms.append((ua * wts, a, ue, e))
        out = bilinear_sum(n, m, terms, track)
        qm = q.blocks[m] if m <= q.order else None
        if qm is not None:
            out += qm
            if track is not None:
                track.append(float(np.max(np.abs(qm))))
        return out

    def hamiltonian_increment(self, m: int, gamma: float, track: list) -> np.ndarray:
        """The terms of ``[H(x, V_x', u*, w*)]^[m]`` (full solution) missing from ``R[m]``.

        ``R[m]`` (step m of the recursion) used ``p`` and ``u*, w*`` up to degree m - 2 (and
        the powers ``Pw`` known then).  The full degree-m part differs by exactly the terms
        that contain ``p_a`` with ``a >= m - 1`` or ``c*_{m-1}``:

        * ``p_a . C_b[d - a] . Pw[b][m - d]`` for ``a in {m - 1, m}`` (in practice
          ``p_{m-1}' F x`` and ``p_{m-1}' C_1[0] c*_1``);
        * ``s_1[1] . c*_{m-1}`` (``p_1' C_1[0] c*_{m-1}``, ``Pw[1][m - 1] = c*_{m-1}``);
        * ``2 c*_1' W c*_{m-1}`` (``W = diag(1, -gamma^2)``).

        (``Pw[b][e]`` for ``b >= 2`` and ``e <= m - 1`` only involves ``c*`` up to degree
        ``m - 2``, so it is the same in both.)  ``R[m] + increment`` is the full block.
        """
        n = self.n
        out = np.zeros(count(n, m))
        for b in range(len(self.C)):
            Cb = self.C[b]
            for d in range(1, m - b + 1):
                Pb = self.Pw[b][m - d]
                if Pb is None:
                    continue
                s = None
                for a in (m - 1, m):
                    e = d - a
                    pa = self.p[a]
                    if a > self.k or e < 0 or e > Cb.order or pa is None:
                        continue
                    cb = Cb.blocks[e]
                    if cb is None:
                        continue
                    s = block_contract(n, pa, a, cb, e, "k,kj->j", out=s)
                if s is None:
                    continue
                term = block_contract(n, s, d, Pb, m - d, "j,j->")
                track.append(float(np.max(np.abs(term), initial=0.0)))
                out += term
        um1 = self.uw[m - 1]
        if len(self.C) > 1 and m - 1 < len(self.Pw[1]) and um1 is not None:
            s1 = self.s_block(1, 1, pmax=1)
            if s1 is not None:
                term = block_contract(n, s1, 1, um1, m - 1, "j,j->")
                track.append(float(np.max(np.abs(term), initial=0.0)))
                out += term
        g2 = 0.0 if math.isinf(gamma) else gamma**2
        wts = np.concatenate([np.ones(self.m), -g2 * np.ones(self.r)])
        A, B = self.uw[1], self.uw[m - 1]
        if self.nc and A is not None and B is not None:
            term = block_contract(n, A * wts, 1, B, m - 1, "k,k->") * 2.0
            track.append(float(np.max(np.abs(term), initial=0.0)))
            out += term
        return out

    def input_gradient(self, d: int, pmax: int) -> np.ndarray:
        """[f_c(x, c*)' p]^[d] (components nc), p up to pmax, c* as currently known."""
        n = self.n
        out = np.zeros((count(n, d), self.nc))
        for b in range(1, len(self.C)):
            src, fac = derivative_table(self.nc, b)  # (N_{b-1}, nc)
            for ds in range(1, d - (b - 1) + 1):
                s = self.s_block(b, ds, pmax)
                if s is None:
                    continue
                e = d - ds
                Pb = self.Pw[b - 1][e] if e < len(self.Pw[b - 1]) else None
                if Pb is None:
                    continue
                Sg = s[:, src] * fac  # (N_ds, N_{b-1}, nc)
                out += block_contract(n, Sg, ds, Pb, e, "tj,t->j")
        return out


def bilinear_sum(n: int, m: int, terms: list[tuple[np.ndarray, int, np.ndarray, int]],
                 track: list | None = None) -> np.ndarray:
    """``sum_i X_i . Y_i`` (component dot products of blocks) as a degree-m block.

    ``terms`` holds ``(X, dx, Y, dy)`` with ``dx + dy = m`` and X, Y of shapes (N_dx, K),
    (N_dy, K) (K may differ between terms).  Terms are grouped by the unordered degree split
    ``{dx, dy}``; each group's factors are stacked along the components and summed by one
    :func:`~flexhinf.series.series.block_contract` (a GEMM over the stacked components and
    one scatter).  ``track`` receives the max |coefficient| of each group's sum.
    """
    groups: dict[tuple[int, int], tuple[list[np.ndarray], list[np.ndarray]]] = {}
    for X, dx, Y, dy in terms:
        X2 = X.reshape(X.shape[0], -1)
        Y2 = Y.reshape(Y.shape[0], -1)
        if dx > dy:
            X2, dx, Y2, dy = Y2, dy, X2, dx
        gx, gy = groups.setdefault((dx, dy), ([], []))
        gx.append(X2)
        gy.append(Y2)
    out = np.zeros(count(n, m))
    for (dx, dy), (xs, ys) in sorted(groups.items()):
        A = xs[0] if len(xs) == 1 else np.hstack(xs)
        B = ys[0] if len(ys) == 1 else np.hstack(ys)
        if track is None:
            block_contract(n, A, dx, B, dy, "k,k->", out=out)
            continue
        part = block_contract(n, A, dx, B, dy, "k,k->")
        track.append(float(np.max(np.abs(part), initial=0.0)))
        out += part
    return out


def as_problem(problem: object) -> HJIProblem:
    """An :class:`HJIProblem` from a problem, a spec path (.toml / .mat / .npz), a TOML-like
    mapping (``states``, ``controls``, ``f``, ``h``, ...) or a mapping of Kronecker arrays
    (``A``, ``B``, ``F2``, ..., ``Q``, ``R``, ``K``)."""
    from collections.abc import Mapping
    from pathlib import Path

    if isinstance(problem, HJIProblem):
        return problem
    from . import spec as _spec
    if isinstance(problem, str | Path):
        return _spec.load_spec(problem)
    if isinstance(problem, Mapping):
        if "A" in problem:
            return _spec._kron_from_arrays(problem, "arrays")
        return _spec.problem_from_mapping(problem)
    raise ArgumentTypeError(f"problem: expected an HJIProblem, a spec path or a mapping (see "
                            f"flexhinf.hji.problem builders and flexhinf.hji.spec), got "
                            f"{type(problem).__name__}")


def _validate(problem: object, gamma: object, order: object) -> tuple[HJIProblem, float, int]:
    problem = as_problem(problem)
    if isinstance(order, bool) or not isinstance(order, int | np.integer):
        raise ArgumentTypeError(f"order: expected an integer >= 1, got {order!r}")
    if not 1 <= order <= MAX_ORDER:
        raise ArgumentError(f"order: must be in 1..{MAX_ORDER} (order k gives u*, w* to degree "
                            f"k, V to degree k + 1 and the residual to degree k + 2 <= "
                            f"{MAX_DEGREE}), got {order}")
    if gamma is None:
        gamma = math.inf
    g = check_scalar("gamma", gamma, positive=True, allow_inf=True)
    if math.isfinite(g) and g > MAX_GAMMA:
        raise ArgumentError(f"gamma: must be inf or at most {MAX_GAMMA:g} (gamma^2 must be a "
                            f"finite number), got {gamma!r}; at such levels the disturbance "
                            f"has no effect: use gamma = inf (HJB)")
    if problem.r == 0:
        g = math.inf  # no disturbance: HJB, gamma plays no role
    return problem, float(g), int(order)


def solve_hji(problem: HJIProblem | str | Mapping, *, gamma: float | None, order: int,
              residual: bool = True, residual_rtol: float = 1e-8,
              max_unknowns: int = MAX_UNKNOWNS, max_memory: int = MAX_MEMORY,
              force: bool = False, resonance_rtol: float = 1e-9) -> HJIResult:
    """Solve the HJI equation as a power series to order ``order`` (see module docstring).

    Parameters
    ----------
    problem
        The problem (Taylor data of f and of the running cost), a spec file path or a
        mapping (see :func:`as_problem`).
    gamma
        Attenuation level > 0; ``inf`` or ``None`` for the HJB equation.  Ignored (HJB)
        when the problem has no disturbance.
    order
        k >= 1: u*, w* to degree k, V to degree k + 1.
    residual
        Expand the residual to degree k + 2 (needs f to degree k + 1).
    residual_rtol
        Relative size below which a residual degree counts as zero.
    max_unknowns, max_memory, force
        Refuse (:class:`ProblemTooLargeError`) when the estimated number of unknowns or
        the peak memory exceeds the caps, unless ``force``.
    resonance_rtol
        Relative threshold of the resonance test (:class:`~flexhinf.hji.lie.LieSolver`).

    Raises
    ------
    ArgumentError, ArgumentTypeError
        Bad order / gamma.
    SpecError
        f(0, 0, 0) != 0.
    NotStabilizableError, NotDetectableError, InfeasibleGammaError
        From the Riccati step (3.7); the latter reports the optimal level.
    ResonanceError
        A degree-m homogeneous equation is (numerically) singular.
    ProblemTooLargeError
        Above the size caps.
    """
    t_start = time.perf_counter()
    problem, gamma, k = _validate(problem, gamma, order)
    n, m, r = problem.n, problem.m, problem.r
    est = estimate_size(n, m, r, k, residual=residual)
    if not force and (est.unknowns > max_unknowns or est.memory_bytes > max_memory):
        raise ProblemTooLargeError(
            f"order {k} is too large for this problem: {est.describe()}; caps are "
            f"{max_unknowns:,} unknowns and {max_memory / 2**30:.1f} GiB (--force on the "
            f"command line; force=True or larger max_unknowns / max_memory in Python) to "
            f"run anyway")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    D = k + 1 if residual else k
    C = problem.split(D)
    q = problem.cost(k + 2)
    timings["taylor"] = time.perf_counter() - t0
    f0 = float(np.max(np.abs(C[0].block(0)), initial=0.0))
    if f0 > 1e-12:
        raise SpecError(f"f(0, 0, 0) must vanish (the origin must be an equilibrium); "
                        f"max |f(0)| = {f0:.3g}")
    q01 = max(float(np.max(np.abs(q.block(0)), initial=0.0)),
              float(np.max(np.abs(q.block(1)), initial=0.0)))
    if q01 > 1e-12:
        raise SpecError(f"the running cost must vanish to second order at the origin "
                        f"(h(0) = 0); constant/linear part of size {q01:.3g}")

    # ---------------------------------------------------------------- Riccati
    t0 = time.perf_counter()
    F, G, Kd, Qm = problem.linearization()
    w, Vq = np.linalg.eigh(0.5 * (Qm + Qm.T))
    if w.size and w[0] < -1e-10 * max(1.0, float(np.max(np.abs(w)))):
        raise SpecError(f"the quadratic part of the running cost is indefinite (eigenvalue "
                        f"{w[0]:.3g})")
    J = (Vq * np.sqrt(np.clip(w, 0.0, None))).T
    ric = _riccati.solve_hinf_riccati(F, G, Kd, J, gamma)
    P = ric.P
    g2inv = 0.0 if math.isinf(gamma) else 1.0 / gamma**2
    Fstar = F + (g2inv * Kd @ Kd.T - G @ G.T) @ P
    timings["riccati"] = time.perf_counter() - t0

    # ------------------------------------------------------------- recursion
    st = _State(n, m, r, k, C)
    st.V[2] = quadratic_block(P)
    st.p[1] = 2.0 * P  # block of degree 1 of p = 2 P x: rows = monomials x_j, cols = comps
    nc = m + r
    wfac = np.concatenate([-0.5 * np.ones(m), 0.5 * g2inv * np.ones(r)])
    lie = LieSolver(Fstar, resonance_rtol=resonance_rtol)
    margin = math.inf
    for d in range(3, k + 2):
        margin = min(margin, lie.check(d))

    def update_inputs(d: int) -> None:
        grad = st.input_gradient(d, pmax=d)
        st.uw[d] = grad * wfac if nc else np.zeros((count(n, d), 0))
        st.extend_powers(d)

    update_inputs(1)
    imag_max = 0.0
    for mdeg in range(3, k + 2):
        t0 = time.perf_counter()
        rtrack: list[float] = []
        Rm = st.hamiltonian(mdeg, pmax=mdeg - 2, umax=mdeg - 2, q=q, gamma=gamma,
                            track=rtrack if residual else None)
        if residual:
            st.R[mdeg], st.Rscale[mdeg] = Rm, max(rtrack, default=0.0)
        Vm, imag = lie.solve(-Rm, mdeg)
        imag_max = max(imag_max, imag / max(1.0, float(np.max(np.abs(Vm), initial=0.0))))
        st.V[mdeg] = Vm
        st.p[mdeg - 1] = block_gradient(n, Vm, mdeg)
        update_inputs(mdeg - 1)
        timings[f"degree_{mdeg}"] = time.perf_counter() - t0

    # ---------------------------------------------------------------- results
    Vs = Series(n, k + 1, st.V[:k + 2], shape=())
    uw = Series(n, k, [None] + st.uw[1:k + 1], shape=(nc,))
    ctrl = (uw[:m].map_components(_weight_map(problem.control_map, m)) if m
            else Series.zeros(n, k, (0,)))
    dist = (uw[m:].map_components(_weight_map(problem.disturbance_map, r)) if r
            else Series.zeros(n, k, (0,)))

    rep = None
    status, msg = "ok", f"order {k} solution; {ric.message}"
    if residual:
        t0 = time.perf_counter()
        sizes, rels, blocks = [], [], [None, None]
        for d in range(2, k + 3):
            track: list[float] = []
            if d in st.R:  # degrees 3..k+1: the recursion's R_d plus the new terms
                Hd = st.R[d] + st.hamiltonian_increment(d, gamma, track)
                track.append(st.Rscale[d])
            else:  # degree 2 and the top degree k + 2: every term
                Hd = st.hamiltonian(d, pmax=k, umax=k, q=q, gamma=gamma, track=track)
            sz = float(np.max(np.abs(Hd), initial=0.0))
            sc = max(track, default=0.0)
            sizes.append(sz)
            rels.append(sz / sc if sc > 0 else (0.0 if sz == 0 else math.inf))
            blocks.append(Hd)
        rel = np.array(rels)
        degs = np.arange(2, k + 3)
        nz = np.nonzero(rel > residual_rtol)[0]
        low = int(degs[nz[0]]) if nz.size else None
        rep = ResidualReport(degrees=degs, size=np.array(sizes), relative=rel,
                             lowest_degree=low,
                             lowest_size=float(sizes[nz[0]]) if nz.size else 0.0,
                             rtol=residual_rtol, series=Series(n, k + 2, blocks, shape=()))
        timings["residual"] = time.perf_counter() - t0
        if low is not None and low < k + 2:
            status = "inaccurate"
            msg = (f"residual at degree {low} has relative size {rel[low - 2]:.2e} > "
                   f"{residual_rtol:.0e} (expected lowest degree {k + 2}); the solution is "
                   f"inaccurate (ill-conditioned closed loop?)")
            import warnings
            warnings.warn(msg, NumericalAccuracyWarning, stacklevel=2)
        elif low is None:
            msg += (f"; residual vanishes through degree {k + 2} (relative size <= "
                    f"{np.max(rel, initial=0.0):.1e})")
        else:
            msg += (f"; residual lowest degree {low} (relative size "
                    f"{rel[-1]:.2e}), below it <= {np.max(rel[:-1], initial=0.0):.1e}")
    if imag_max > 1e-6:
        msg += f"; warning: complex-arithmetic residue {imag_max:.1e}"
    timings["total"] = time.perf_counter() - t_start
    return HJIResult(
        value=Vs, control=ctrl, disturbance=dist, gamma=gamma, order=k, P=P,
        closed_loop=Fstar, closed_loop_eigs=np.linalg.eigvals(Fstar),
        resonance_margin=margin, residual=rep, timings=timings, convention=CONVENTION,
        riccati=ric, state_names=problem.state_names, control_names=problem.control_names,
        disturbance_names=problem.disturbance_names, status=status, message=msg)


def _weight_map(M: np.ndarray | None, k: int) -> np.ndarray:
    """The (k, k) input weight map of a problem (``HJIProblem.__post_init__`` sets it; None
    only types the field, it stands for the identity)."""
    return np.eye(k) if M is None else M


def input_powers(c: Series, bmax: int) -> list[Series]:
    """``[c^[0], ..., c^[bmax]]``: all monomials of degree b in the components of the vector
    series c (components ordered like :func:`~flexhinf.series.monomials.exponents`)."""
    nc = c.shape[0]
    out = [Series.constant(np.ones(1), c.nvars, c.order)]
    if bmax >= 1:
        out.append(c)
    for b in range(2, bmax + 1):
        par, var = parent_table(nc, b)
        out.append(out[b - 1][par] * c[var])
    return out


def compose_dynamics(problem: HJIProblem, u: Series, w: Series | None, order: int) -> Series:
    """``f(x, u(x), w(x))`` to degree ``order`` for series u (m,) and w (r,) in the problem's
    original input units (``w = None``: w = 0)."""
    n, m, r = problem.n, problem.m, problem.r
    C = problem.split(order)
    Tu_inv = np.linalg.inv(_weight_map(problem.control_map, m)) if m else np.zeros((0, 0))
    ut = u.truncate(order).map_components(Tu_inv) if m else Series.zeros(n, order, (0,))
    if r:
        if w is None:
            wt = Series.zeros(n, order, (r,))
        else:
            wt = w.truncate(order).map_components(
                np.linalg.inv(_weight_map(problem.disturbance_map, r)))
    else:
        wt = Series.zeros(n, order, (0,))
    c = Series.concat([ut, wt]) if (m + r) else Series.zeros(n, order, (0,))
    P = input_powers(c, len(C) - 1)
    f = Series.zeros(n, order, (n,))
    for b, Cb in enumerate(C):
        if Cb.maxdeg < 0:
            continue
        f = f + Cb.with_order(order).contract(P[b], "kj,j->k")
    return f
