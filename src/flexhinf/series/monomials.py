r"""Monomial bases of homogeneous polynomials and their index tables.

A homogeneous polynomial of degree ``d`` in ``n`` variables is stored as one coefficient
per monomial ``x^alpha`` (|alpha| = d), i.e. ``N_d(n) = C(n + d - 1, d)`` numbers -- not one
per Kronecker index (``n^d``).  Monomials of one degree are ordered **lexicographically,
descending**: ``x1^d, x1^(d-1) x2, ..., xn^d``.  Two properties of this order are used:

* the monomials whose first exponent is ``k`` form one contiguous segment, and inside it the
  remaining exponents are again in lex-descending order (so tables can be built by
  recursion on the number of variables, with NumPy block copies);
* moving one unit of exponent from a later variable to an earlier one
  (``alpha + e_i - e_j``, ``i < j``) gives a monomial that comes *earlier*; hence the
  Lie-derivative operator of an upper-triangular linear field is triangular in this basis
  (see :mod:`flexhinf.hji.lie`).

The rank (position) of a monomial follows from the combinatorial number system:
``rank(alpha) = sum_t TERM[t, s_t, alpha_t]`` with ``s_t = d - alpha_1 - ... - alpha_{t-1}``
and ``TERM[t, s, a]`` the number of monomials of the trailing variables ``t..n-1`` of total
degree ``s`` whose first exponent exceeds ``a``.

All tables are cached (product tables under a byte budget, see :func:`set_table_budget`).
"""

from __future__ import annotations

import sys
import threading
from collections import OrderedDict
from functools import cache
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: exponents are stored as int8 (degree <= 127)
EXP_DTYPE = np.int8
MAX_DEGREE = 127


@cache
def count(n: int, d: int) -> int:
    """Number of monomials of degree ``d`` in ``n`` variables, C(n + d - 1, d)."""
    if d < 0:
        return 0
    if n == 0:
        return 1 if d == 0 else 0
    return comb(n + d - 1, d)


def count_upto(n: int, d: int) -> int:
    """Number of monomials of degree ``0..d`` in ``n`` variables, C(n + d, d)."""
    return comb(n + d, d) if d >= 0 else 0


@cache
def exponents(n: int, d: int) -> NDArray[np.int8]:
    """Exponent array (N_d(n), n) of all degree-``d`` monomials, lex-descending (read-only)."""
    if d > MAX_DEGREE:
        raise ValueError(f"degree {d} exceeds the supported maximum {MAX_DEGREE}")
    if n == 0:
        out = np.zeros((1 if d == 0 else 0, 0), dtype=EXP_DTYPE)
    elif n == 1:
        out = np.array([[d]], dtype=EXP_DTYPE)
    elif d == 0:
        out = np.zeros((1, n), dtype=EXP_DTYPE)
    else:
        parts = []
        for k in range(d, -1, -1):
            rest = exponents(n - 1, d - k)
            head = np.full((rest.shape[0], 1), k, dtype=EXP_DTYPE)
            parts.append(np.hstack([head, rest]))
        out = np.vstack(parts)
    out.setflags(write=False)
    return out


@cache
def term_table(n: int, dmax: int) -> NDArray[np.int64]:
    """TERM[t, s, a] (int64, shape (n, dmax + 1, dmax + 1)) of the rank formula."""
    T = np.zeros((max(n, 1), dmax + 1, dmax + 1), dtype=np.int64)
    for t in range(n):
        v = n - t - 1
        for s in range(dmax + 1):
            for a in range(s + 1):
                T[t, s, a] = sum(count(v, s - ap) for ap in range(a + 1, s + 1))
    T.setflags(write=False)
    return T


def rank(exps: ArrayLike) -> NDArray[np.int64]:
    """Positions of monomials (rows of ``exps``, all of one degree) in the lex-desc basis."""
    e = np.asarray(exps, dtype=np.int64)
    if e.ndim != 2:
        raise ValueError("exps must be a 2-D array")
    K, n = e.shape
    if K == 0:
        return np.zeros(0, dtype=np.int64)
    d = int(e[0].sum())
    if n == 0:
        return np.zeros(K, dtype=np.int64)
    T = term_table(n, d)
    s = d - np.concatenate([np.zeros((K, 1), np.int64), np.cumsum(e, axis=1)[:, :-1]], axis=1)
    return T[np.arange(n)[None, :], s, e].sum(axis=1)


@cache
def segment_starts(n: int, d: int) -> NDArray[np.int64]:
    """start[k] of the segment of degree-``d`` monomials whose first exponent is ``k``.

    ``start[k] .. start[k] + N_{d-k}(n-1)`` (k = 0..d); ``start[d] = 0`` (read-only, cached).
    """
    st = np.zeros(d + 2, dtype=np.int64)
    acc = 0
    for k in range(d, -1, -1):
        st[k] = acc
        acc += count(n - 1, d - k)
    st[d + 1] = 0
    st.setflags(write=False)
    return st


# --------------------------------------------------------------------- product tables
def _build_table(n: int, a: int, b: int, memo: dict) -> NDArray[np.int32]:
    """T[s, t] = rank(alpha_s + beta_t) for degree-a and degree-b monomials (a <= b)."""
    key = (n, a, b)
    hit = memo.get(key)
    if hit is not None:
        return hit
    Na, Nb = count(n, a), count(n, b)
    if a == 0:
        out = np.arange(Nb, dtype=np.int32)[None, :]
    elif n == 1:
        out = np.zeros((1, 1), dtype=np.int32)
    else:
        out = np.empty((Na, Nb), dtype=np.int32)
        sa, sb, sc = segment_starts(n, a), segment_starts(n, b), segment_starts(n, a + b)
        for k in range(a, -1, -1):
            r0, r1 = sa[k], sa[k] + count(n - 1, a - k)
            for l in range(b, -1, -1):
                c0, c1 = sb[l], sb[l] + count(n - 1, b - l)
                aa, bb = a - k, b - l
                if aa <= bb:
                    sub = _build_table(n - 1, aa, bb, memo)
                else:
                    sub = _build_table(n - 1, bb, aa, memo).T
                np.add(sub, np.int32(sc[k + l]), out=out[r0:r1, c0:c1])
    memo[key] = out
    return out


#: product tables with at least this many entries (and a >= 2) are built by
#: :func:`_chain_build` (the recursion's memo of sub-tables peaks at several times the table)
#: when numba is loaded (its compiled gather is 5-10x faster than NumPy's) ...
CHAIN_MIN_ENTRIES = 1 << 22
#: ... and otherwise from this size on (below it the recursion, NumPy block copies, is
#: 1.6-9x faster than the chain through NumPy gathers and does not need numba: 0.1 s
#: against 0.23 s for the (2, 5) table in 18 variables, 4.5 million entries)
CHAIN_MIN_ENTRIES_NUMPY = 1 << 25


def _chain_build(n: int, a: int, b: int) -> NDArray[np.int32]:
    """T[s, t] = rank(alpha_s + beta_t) built degree by degree in beta from the
    multiply-by-x_i tables ``product_table(n, 1, d)`` (compiled loop; peak memory: the
    table, its degree-(b-1) predecessor and the multiply tables)."""
    from . import _kernels as K

    T = np.arange(count(n, a), dtype=np.int32)[:, None]
    for j in range(1, b + 1):
        par, var = parent_table(n, j)
        m1 = product_table(n, 1, a + j - 1)  # (n, N_{a+j-1})
        out = np.empty((T.shape[0], count(n, j)), dtype=np.int32)
        K.chain_table(T, m1, par, var, out)
        T = out
    return T


#: sub-tables of the recursion of :func:`_build_table` kept between top-level builds (the
#: tables of one solve share most of their sub-tables in fewer variables), up to
#: SUB_MEMO_ENTRIES entries each and SUB_MEMO_BYTES in all (then the memo starts afresh)
SUB_MEMO_ENTRIES = 1 << 18
SUB_MEMO_BYTES = 64 * 2**20


class _BoundedMemo(dict):
    """The persistent memo: keeps only small tables, forgets everything when full."""

    nbytes = 0

    def __setitem__(self, key: tuple[int, int, int], value: NDArray[np.int32]) -> None:
        if value.size > SUB_MEMO_ENTRIES:
            return
        self.nbytes += value.nbytes
        if self.nbytes > SUB_MEMO_BYTES:
            self.clear()
            self.nbytes = value.nbytes
        super().__setitem__(key, value)


_MEMO = _BoundedMemo()
_MEMO_LOCK = threading.Lock()


class _TableCache:
    """LRU cache of product tables with a byte budget (thread-safe)."""

    def __init__(self, budget: int):
        self.budget = budget
        self.used = 0
        self.data: OrderedDict[tuple[int, int, int], NDArray[np.int32]] = OrderedDict()
        self.lock = threading.Lock()

    def get(self, n: int, a: int, b: int) -> NDArray[np.int32]:
        key = (n, a, b)
        with self.lock:
            t = self.data.get(key)
            if t is not None:
                self.data.move_to_end(key)
                return t
        entries = count(n, a) * count(n, b)
        if a >= 2 and n >= 2 and entries >= (CHAIN_MIN_ENTRIES if "numba" in sys.modules
                                             else CHAIN_MIN_ENTRIES_NUMPY):
            t = _chain_build(n, a, b)
        elif _MEMO_LOCK.acquire(blocking=False):  # the shared memo is not thread-safe
            try:
                t = _build_table(n, a, b, _MEMO)
            finally:
                _MEMO_LOCK.release()
        else:
            t = _build_table(n, a, b, {})
        t.setflags(write=False)
        with self.lock:
            if key not in self.data:
                self.data[key] = t
                self.used += t.nbytes
                while self.used > self.budget and len(self.data) > 1:
                    _, old = self.data.popitem(last=False)
                    self.used -= old.nbytes
        return t


_TABLES = _TableCache(budget=768 * 2**20)


def set_table_budget(nbytes: int) -> None:
    """Set the byte budget of the product-table cache (default 768 MiB)."""
    _TABLES.budget = int(nbytes)


def product_table(n: int, a: int, b: int) -> NDArray[np.int32]:
    """int32 (N_a(n), N_b(n)): position of ``x^alpha_s * x^beta_t`` in the degree-(a+b) basis.

    The table for ``a > b`` is returned as a transposed view of the ``(b, a)`` table.
    """
    if a <= b:
        return _TABLES.get(n, a, b)
    return _TABLES.get(n, b, a).T


def table_bytes(n: int, a: int, b: int) -> int:
    """Size in bytes of :func:`product_table` (for memory estimates)."""
    return 4 * count(n, a) * count(n, b)


# ------------------------------------------------------------------ derivative tables
@cache
def derivative_table(n: int, d: int) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Gather table for the gradient of a degree-``d`` block.

    Returns ``(src, fac)`` of shape (N_{d-1}, n): ``d/dx_i`` of ``sum_alpha c_alpha x^alpha``
    has the coefficient ``c[src[t, i]] * fac[t, i]`` at the degree-(d-1) monomial ``t``.
    """
    if d < 1:
        raise ValueError("derivative_table needs d >= 1")
    src = np.ascontiguousarray(product_table(n, d - 1, 1)).astype(np.intp)  # (N_{d-1}, n)
    fac = exponents(n, d - 1).astype(np.float64) + 1.0
    src.setflags(write=False)
    fac.setflags(write=False)
    return src, fac


@cache
def parent_table(n: int, d: int) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """For evaluation: monomial ``t`` of degree ``d`` equals ``parent[t]`` (degree d-1) times
    ``x[var[t]]`` (``var`` = first variable with a non-zero exponent)."""
    e = exponents(n, d).astype(np.int64)
    var = np.argmax(e > 0, axis=1)
    pe = e.copy()
    pe[np.arange(e.shape[0]), var] -= 1
    par = rank(pe) if d > 1 else np.zeros(e.shape[0], dtype=np.int64)
    var.setflags(write=False)
    par.setflags(write=False)
    return par, var


@cache
def down_table(n: int, d: int) -> NDArray[np.int64]:
    """int64 (n - 1, N_d): ``D[r, t] = rank(alpha_t - e_r + e_{r+1})`` or -1 if alpha_r = 0.

    Built from the multiplication table by single variables: ``alpha = beta + e_r`` for every
    degree-(d-1) monomial ``beta``, whose image under the move is ``beta + e_{r+1}``.
    """
    N = count(n, d)
    D = np.full((max(n - 1, 0), N), -1, dtype=np.int64)
    if d >= 1 and n >= 2:
        T1 = product_table(n, d - 1, 1)  # (N_{d-1}, n)
        for r in range(n - 1):
            D[r, T1[:, r]] = T1[:, r + 1]
    D.setflags(write=False)
    return D


@cache
def float_exponents(n: int, d: int) -> NDArray[np.float64]:
    """:func:`exponents` as float64 (cached)."""
    e = exponents(n, d).astype(np.float64)
    e.setflags(write=False)
    return e
