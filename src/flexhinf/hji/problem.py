r"""HJI problem data: Taylor coefficients of ``f(x, u, w)`` and of the running cost.

Convention (used throughout :mod:`flexhinf.hji`)::

    x' = f(x, u, w),   f(0, 0, 0) = 0,
    z  = [h(x); u]  (after the optional weights),
    L(x, u, w) = q(x) + |u|^2 - gamma^2 |w|^2,   q(x) = |h(x)|^2  (or x'Qx),
    H(x, p, u, w) = p' f(x, u, w) + L(x, u, w),   p = V_x'.

Control weights ``u' R u`` are handled by the change of variables ``u = L^-T u~``
(``R = L L'``): the solver works with ``u~`` and :attr:`HJIProblem.control_map` maps back.

Internally the dynamics are stored *split by their dependence on the inputs*: with
``c = (u, w)`` (``n_c = m + r`` variables),

    f(x, u, w) = sum_b sum_{|beta| = b} C_b[beta](x) c^beta,

``C_b`` a series in x with components ``(n, N_b(n_c))``.  This makes the substitution
``u = u*(x), w = w*(x)`` a sum of ``D`` vectorised series products (see
:mod:`flexhinf.hji.solver`).  Systems affine in u and w with constant input matrices have
only ``C_0`` and a constant ``C_1``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ShapeError, SpecError
from ..series import Series
from ..series.kronecker import kronecker_to_monomial
from ..series.monomials import count, exponents, rank
from ..series.series import Block
from ..validation import check_matrix


def split_joint(fz: Series, n: int, nc: int) -> list[Series]:
    """Split a joint series in (x, c) (n + nc variables, components (n,)) by powers of c.

    Returns ``[C_0, ..., C_D]``: ``C_b`` is a series in x (order D - b) with components
    ``(n, N_b(nc))``.
    """
    D = fz.order
    nz = n + nc
    if fz.nvars != nz:
        raise ValueError(f"joint series has {fz.nvars} variables, expected {nz}")
    comp = fz.shape
    blocks: list[list[NDArray[np.float64] | None]] = [[None] * (D - b + 1) for b in range(D + 1)]
    for dz in range(D + 1):
        B = fz.blocks[dz]
        if B is None:
            continue
        E = exponents(nz, dz).astype(np.int64)
        ea, eb = E[:, :n], E[:, n:]
        bdeg = eb.sum(axis=1)
        for b in np.unique(bdeg):
            b = int(b)
            a = dz - b
            sel = np.nonzero(bdeg == b)[0]
            ra = rank(ea[sel]) if n else np.zeros(sel.size, np.int64)
            rb = rank(eb[sel]) if nc else np.zeros(sel.size, np.int64)
            tgt = blocks[b][a]
            if tgt is None:
                tgt = np.zeros((count(n, a),) + comp + (count(nc, b),), dtype=B.dtype)
                blocks[b][a] = tgt
            tgt[ra, ..., rb] += B[sel]
    out = []
    for b in range(D + 1):
        out.append(Series(n, D - b, blocks[b], shape=comp + (count(nc, b),), dtype=fz.dtype))
    return out


def quadratic_block(Q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Degree-2 block of x'Qx (Q symmetrised)."""
    n = Q.shape[0]
    Qs = 0.5 * (Q + Q.T)
    E = exponents(n, 2).astype(np.int64)
    out = np.empty(E.shape[0])
    for t, e in enumerate(E):
        idx = np.nonzero(e)[0]
        out[t] = Qs[idx[0], idx[0]] if idx.size == 1 else 2.0 * Qs[idx[0], idx[1]]
    return out


def quadratic_matrix(block: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """Inverse of :func:`quadratic_block`: symmetric Q with x'Qx."""
    E = exponents(n, 2).astype(np.int64)
    Q = np.zeros((n, n))
    for t, e in enumerate(E):
        idx = np.nonzero(e)[0]
        if idx.size == 1:
            Q[idx[0], idx[0]] = block[t]
        else:
            Q[idx[0], idx[1]] = Q[idx[1], idx[0]] = 0.5 * block[t]
    return Q


#: the default of :attr:`HJIProblem.control_map` / ``disturbance_map`` (a marker, compared
#: by identity): ``__post_init__`` replaces it (or ``None``) by the identity of the right size,
#: so the attributes are always arrays
_IDENTITY: NDArray[np.float64] = np.zeros((0, 0))


def _identity_marker() -> NDArray[np.float64]:
    return _IDENTITY


@dataclass(frozen=True, eq=False)
class HJIProblem:
    """A nonlinear H-infinity (or, with r = 0, optimal-control) problem in Taylor form.

    Build with :func:`from_kronecker`, :func:`from_sympy`, :func:`from_function` or
    :func:`from_joint_series`; solve with :func:`flexhinf.hji.solve_hji`.

    Attributes
    ----------
    n, m, r : int
        Numbers of states, controls and disturbances.
    state_names, control_names, disturbance_names : tuple of str
    control_map, disturbance_map : ndarray
        ``u = control_map @ u~``, ``w = disturbance_map @ w~`` (weights).
    description : str
    exact_order : int | None
        If the dynamics are polynomial of this degree (Taylor series exact).
    """

    n: int
    m: int
    r: int
    split_fn: Callable[[int], list[Series]] = field(repr=False)
    cost_fn: Callable[[int], Series] = field(repr=False)
    state_names: tuple[str, ...] = ()
    control_names: tuple[str, ...] = ()
    disturbance_names: tuple[str, ...] = ()
    control_map: NDArray[np.floating[Any]] = field(default_factory=_identity_marker)
    disturbance_map: NDArray[np.floating[Any]] = field(default_factory=_identity_marker)
    description: str = ""
    exact_order: int | None = None
    max_order: int | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not self.state_names:
            object.__setattr__(self, "state_names", tuple(f"x{i + 1}" for i in range(self.n)))
        if not self.control_names:
            object.__setattr__(self, "control_names",
                               tuple(f"u{i + 1}" for i in range(self.m)))
        if not self.disturbance_names:
            object.__setattr__(self, "disturbance_names",
                               tuple(f"w{i + 1}" for i in range(self.r)))
        if self.control_map is None or self.control_map is _IDENTITY:
            object.__setattr__(self, "control_map", np.eye(self.m))
        if self.disturbance_map is None or self.disturbance_map is _IDENTITY:
            object.__setattr__(self, "disturbance_map", np.eye(self.r))

    @property
    def nc(self) -> int:
        """Number of inputs m + r."""
        return self.m + self.r

    def split(self, D: int) -> list[Series]:
        """``[C_0..C_D]`` of the dynamics to total degree D (cached)."""
        if self.max_order is not None and D > self.max_order:
            raise SpecError(f"the dynamics are only known to degree {self.max_order}; "
                            f"degree {D} was requested (lower the order)")
        hit = self._cache.get(("split", D))
        if hit is None:
            best = [k for (tag, k) in self._cache if tag == "split" and k > D]
            if best:
                big = self._cache[("split", min(best))]
                hit = [c.truncate(D - b) for b, c in enumerate(big[:D + 1])]
            else:
                hit = self.split_fn(D)
            self._cache[("split", D)] = hit
        return hit

    def cost(self, D: int) -> Series:
        """Running cost q(x) to degree D (cached)."""
        hit = self._cache.get(("cost", D))
        if hit is None:
            hit = self.cost_fn(D)
            self._cache[("cost", D)] = hit
        return hit

    def linearization(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                                     NDArray[np.float64]]:
        """(F, G, K, Q): f ~ F x + G u~ + K w~, q ~ x'Qx (in the weighted inputs)."""
        C = self.split(1)
        n = self.n
        F = C[0].block(1)[:, :, 0].T.copy() if n else np.zeros((0, 0))
        GK = C[1].block(0)[0] if len(C) > 1 else np.zeros((n, self.nc))
        Q = quadratic_matrix(self.cost(2).block(2), n)
        return F, GK[:, :self.m].copy(), GK[:, self.m:].copy(), Q

    def origin_residual(self) -> float:
        """max |f(0, 0, 0)|."""
        return float(np.max(np.abs(self.split(0)[0].block(0)), initial=0.0))


# ----------------------------------------------------------------------- builders
def _names(names: Sequence[str] | None, k: int, prefix: str) -> tuple[str, ...]:
    if names is None:
        return tuple(f"{prefix}{i + 1}" for i in range(k))
    names = tuple(names)
    if len(names) != k:
        raise ShapeError(f"{prefix}: expected {k} names, got {len(names)}")
    return names


def from_kronecker(A: ArrayLike, F: Sequence[ArrayLike] = (), B: ArrayLike | None = None, *,
                   Q: ArrayLike | None = None, R: ArrayLike | None = None,
                   K: ArrayLike | None = None,
                   state_names: Sequence[str] | None = None,
                   control_names: Sequence[str] | None = None,
                   disturbance_names: Sequence[str] | None = None,
                   description: str = "polynomial system in Kronecker form") -> HJIProblem:
    """Polynomial system ``x' = A x + F2 (x(x)x) + F3 (x(x)x(x)x) + ... + B u + K w``.

    Cost ``x'Qx + u'Ru - gamma^2 |w|^2`` (the format of the MATLAB Taylor-series tools;
    Q defaults to I, R to I).  ``F`` lists F2, F3, ... (``Fk`` of shape (n, n^k)); K is an
    optional disturbance input (n, r).
    """
    A = check_matrix("A", A, square=True)
    n = A.shape[0]
    Fs = []
    for k, Fk in enumerate(F, start=2):
        M = check_matrix(f"F{k}", Fk, ndim=2)
        if M.shape != (n, n**k):
            raise ShapeError(f"F{k}: expected shape ({n}, {n**k}), got {M.shape}")
        Fs.append(M)
    Bm = np.zeros((n, 0)) if B is None else check_matrix("B", B, ndim=2)
    if Bm.shape[0] != n:
        raise ShapeError(f"B: expected {n} rows, got shape {Bm.shape}")
    m = Bm.shape[1]
    Km = np.zeros((n, 0)) if K is None else check_matrix("K", K, ndim=2)
    if Km.shape[0] != n:
        raise ShapeError(f"K: expected {n} rows, got shape {Km.shape}")
    r = Km.shape[1]
    Qm = np.eye(n) if Q is None else check_matrix("Q", Q, shape=(n, n), symmetric=True,
                                                 definite="psd")
    Rm = np.eye(m) if R is None else check_matrix("R", R, shape=(m, m), symmetric=True,
                                                 definite="pd")
    L = np.linalg.cholesky(0.5 * (Rm + Rm.T)) if m else np.zeros((0, 0))
    Tu = np.linalg.inv(L.T) if m else np.zeros((0, 0))  # u = Tu u~
    Bt = Bm @ Tu if m else Bm
    GK = np.hstack([Bt, Km])
    blocks0 = {1: A.T.copy()}
    for k, M in enumerate(Fs, start=2):
        blocks0[k] = kronecker_to_monomial(M, n, k)
    top = max(blocks0)
    nc = m + r

    def split_fn(D: int) -> list[Series]:
        b0: list[Block] = [None] * (D + 1)
        for k, blk in blocks0.items():
            if k <= D:
                b0[k] = blk[:, :, None]
        out = [Series(n, D, b0, shape=(n, 1))]
        if D >= 1:
            out.append(Series(n, D - 1, [GK[None, :, :]], shape=(n, nc)))
        for b in range(2, D + 1):
            out.append(Series.zeros(n, D - b, (n, count(nc, b))))
        return out

    return HJIProblem(n=n, m=m, r=r, split_fn=split_fn, cost_fn=_quadratic_cost(n, Qm),
                      state_names=_names(state_names, n, "x"),
                      control_names=_names(control_names, m, "u"),
                      disturbance_names=_names(disturbance_names, r, "w"),
                      control_map=Tu, description=description, exact_order=top)


def _quadratic_cost(n: int, Qm: NDArray[np.float64]):
    """The running cost x'Qx as a series builder ``D -> Series`` (truncated at degree D)."""
    qb = quadratic_block(Qm)

    def cost_fn(D: int) -> Series:
        return Series(n, D, [None, None, qb] if D >= 2 else [], shape=())

    return cost_fn


def from_joint_series(fz: Series, q: Series, n: int, m: int, r: int, *,
                      state_names: Sequence[str] | None = None,
                      control_names: Sequence[str] | None = None,
                      disturbance_names: Sequence[str] | None = None,
                      control_map: NDArray[np.float64] | None = None,
                      description: str = "") -> HJIProblem:
    """Problem from fixed-order Taylor series: ``fz`` in (x, u, w) (components (n,)) and the
    running cost ``q`` in x.  Orders above ``fz.order - 1`` cannot be solved with residual."""
    if fz.nvars != n + m + r or fz.shape != (n,):
        raise ShapeError(f"fz: expected a series in {n + m + r} variables with shape ({n},), "
                         f"got {fz.nvars} variables and shape {fz.shape}")
    if q.nvars != n or q.shape != ():
        raise ShapeError(f"q: expected a scalar series in {n} variables")

    def split_fn(D: int) -> list[Series]:
        return split_joint(fz.truncate(D), n, m + r)

    def cost_fn(D: int) -> Series:
        return q.with_order(D) if D <= q.order else q.with_order(D)

    return HJIProblem(n=n, m=m, r=r, split_fn=split_fn, cost_fn=cost_fn,
                      state_names=_names(state_names, n, "x"),
                      control_names=_names(control_names, m, "u"),
                      disturbance_names=_names(disturbance_names, r, "w"),
                      control_map=_IDENTITY if control_map is None else control_map,
                      description=description, max_order=fz.order)


def from_function(fun: Callable[[Series], Series], n: int, m: int, r: int, *,
                  cost: Callable[[Series], Series] | NDArray[np.float64],
                  state_names: Sequence[str] | None = None,
                  control_names: Sequence[str] | None = None,
                  disturbance_names: Sequence[str] | None = None,
                  control_map: NDArray[np.float64] | None = None,
                  disturbance_map: NDArray[np.float64] | None = None,
                  description: str = "") -> HJIProblem:
    """Problem from a function evaluated on truncated series (jets).

    ``fun(z)`` receives the vector series ``z = (x, u~, w~)`` (``n + m + r`` components, the
    identity map) and returns ``f`` as a vector series with n components -- any code using
    Series arithmetic and :mod:`flexhinf.series.jets` works, so models are expanded without
    symbolic algebra.  ``cost`` is a symmetric matrix Q (q = x'Qx) or a function of the
    vector series x returning the scalar series q(x).
    """
    nz = n + m + r

    def split_fn(D: int) -> list[Series]:
        z = Series.variables(nz, D)
        f = fun(z)
        if not isinstance(f, Series) or f.shape != (n,) or f.nvars != nz:
            raise ShapeError(f"the dynamics function must return a Series with shape ({n},) "
                             f"in {nz} variables")
        return split_joint(f.truncate(D), n, m + r)

    if callable(cost):
        def cost_fn(D: int) -> Series:
            qs = cost(Series.variables(n, D))
            return qs.truncate(D)
    else:
        cost_fn = _quadratic_cost(n, check_matrix("cost", cost, shape=(n, n), symmetric=True,
                                                  definite="psd"))

    return HJIProblem(n=n, m=m, r=r, split_fn=split_fn, cost_fn=cost_fn,
                      state_names=_names(state_names, n, "x"),
                      control_names=_names(control_names, m, "u"),
                      disturbance_names=_names(disturbance_names, r, "w"),
                      control_map=_IDENTITY if control_map is None else control_map,
                      disturbance_map=_IDENTITY if disturbance_map is None else disturbance_map,
                      description=description)
