"""NumPy paths of the kernels of :mod:`flexhinf.series._kernels`.

Each function computes what the compiled kernel of the same name computes and is used for
the calls its ``use`` predicate accepts (:meth:`flexhinf._jit.LazyKernel.numpy_path`), so
that a process that solves a problem of moderate size never imports numba (1.3-2.5 s of
CPU with the first cached kernel; see ``bench/startup.py``).

* The scatters add in the kernels' order (index by index, each target starting from its
  old value), so their results are **bit-identical** to the compiled loops; they run one
  component at a time through ``np.add.at`` on 1-D arrays, NumPy's fast path (as fast as
  the compiled loop; 2-D targets are 6-20x slower).
* The substitution by plane rotations sums in the kernel's order (``einsum``'s own loop)
  and gave the kernel's results to the bit in every test.
* The triangular solve and the polynomial evaluation agree with the kernels to rounding
  (``tests/series/test_kernels_numpy.py``): they sum in another order (levels of the
  triangular order, BLAS products).

``flexhinf._jit.NUMPY_PATHS = False`` sends every call to numba.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as K

#: largest monomial block (coefficients) of a triangular solve taken by the small-block
#: form (a per-entry dependency structure), that of earlier versions (same results to
#: the bit); above: the per-weight-level gathers of _lie_solve_pairs, faster for a
#: first call from a few hundred monomials on (CPU of structure + solve against the
#: pairs form, one BLAS thread: 6.6 / 4.0 ms at n = 8, degree 5 (792 monomials);
#: 43 / 12 ms at n = 12, degree 5; 85 / 20 ms at n = 18, degree 4); the structure is
#: cached, so repeated solves of one size favour it (1.1 against 3.9 ms at n = 8,
#: degree 5), but those switch to the compiled kernel after the budget anyway
BLOCK_MAX = 500
#: largest points x terms x variables of a NumPy polynomial evaluation
EVAL_MAX = 2_000_000  # (a temporary of 16 MB)
#: work charged to the budget of :mod:`flexhinf._jit` per element of a NumPy-path call:
#: the time the NumPy path takes *more* than the compiled kernel, in units of about 67 ns
#: (1 s / flexhinf._jit.NUMPY_BUDGET).  Calibrated on the benchmark machine (2 cores,
#: shared) with kernel micro-benchmarks at n = 18, degrees 4-7, and checked on a whole
#: solve: the warm n = 18, V degree 6 solve took 1.24-1.32 s of CPU through the NumPy
#: paths and 0.82-0.94 s compiled (0.38-0.42 s more, about 6 million units; one BLAS
#: thread, medians of 3, two runs) and is charged 9.5 million units.  Per element: the
#: 1-D ``np.add.at`` scatters are as fast as the loop; a rotation costs a few ns more per
#: coefficient; the triangular solve about 30 ns more per (monomial x variable) for
#: large blocks, per (monomial x variable^2) for small ones; the chain tables about 15 ns
#: per entry
SCATTER_WEIGHT = 0.05
ROTATE_WEIGHT = 0.1
LIE_WEIGHT = 0.5
CHAIN_WEIGHT = 0.25

def _scatter(out: np.ndarray, idx: np.ndarray, vals: np.ndarray) -> None:
    """out[idx[i], ...] += vals[i, ...] in index order, one component at a time: NumPy's
    ``np.add.at`` is fast (as fast as the compiled loop, numpy >= 2) only for a 1-D target,
    1-D indices and 1-D values, 6-20x slower for 2-D ones."""
    idx = idx.reshape(-1)
    M = idx.shape[0]
    if out.ndim == 1:
        np.add.at(out, idx, vals.reshape(-1))
        return
    o2 = out.reshape(out.shape[0], -1)
    v2 = vals.reshape(M, -1)
    for k in range(o2.shape[1]):
        np.add.at(o2[:, k], idx, v2[:, k])
    if not np.may_share_memory(o2, out):  # (reshape copied)
        out[...] = o2.reshape(out.shape)


def _always(*args) -> bool:
    return True


@K.scatter_add.numpy_path(_always, lambda out, idx, vals: SCATTER_WEIGHT * vals.size)
def scatter_add(out, idx, vals):
    """out[idx[i], :] += vals[i, :]."""
    _scatter(out, idx, vals)


@K.scatter_add_1d.numpy_path(_always, lambda out, idx, vals: SCATTER_WEIGHT * vals.size)
def scatter_add_1d(out, idx, vals):
    """out[idx[i]] += vals[i]."""
    _scatter(out, idx, vals)


@K.scatter_table.numpy_path(_always, lambda out, table, vals: SCATTER_WEIGHT * vals.size)
def scatter_table(out, table, vals):
    """out[table[s, t], k] += vals[s, t, k] (``vals`` may be a strided view)."""
    _scatter(out, table.reshape(-1), vals.reshape(-1, out.shape[1]))


@K.outer_scatter.numpy_path(_always, lambda out, table, a, b: SCATTER_WEIGHT * table.size)
def outer_scatter(out, table, a, b):
    """out[table[s, t]] += a[s] * b[t] (the kernel skips zero rows a[s] == 0: adding
    0 * b[t] changes nothing unless b[t] is not finite, so the rows are dropped here too)."""
    keep = a != 0
    if not np.all(keep):
        table, a = table[keep], a[keep]
    _scatter(out, table.reshape(-1), np.multiply.outer(a, b).reshape(-1))


@K.dot_scatter.numpy_path(_always,
                          lambda out, table, A, B: SCATTER_WEIGHT * table.size * A.shape[1])
def dot_scatter(out, table, A, B):
    """out[table[s, t]] += sum_k A[s, k] * B[t, k] (large tables: the products by einsum's
    own loop, summed over k in order as the kernel does, not by BLAS)."""
    prod = A @ B.T if table.size <= _DOT_BLAS_MAX else np.einsum("sk,tk->st", A, B)
    _scatter(out, table.reshape(-1), prod.reshape(-1))


#: largest table of dot_scatter whose products go through BLAS (as in earlier versions)
_DOT_BLAS_MAX = 200_000


@K.chain_table.numpy_path(_always, lambda prev, m1, par, var, out: CHAIN_WEIGHT * out.size)
def chain_table(prev, m1, par, var, out):
    """out[s, t] = m1[var[t], prev[s, par[t]]] (integers: identical to the kernel)."""
    out[...] = m1[var[None, :], prev[:, par]]


#: identity-keyed caches of index structures built from the (cached, read-only) monomial
#: tables the kernels receive; an entry keeps its key arrays alive, so ids stay valid
_CACHE_SIZE = 1024  # chains: one entry per (n, degree, rotated pair)
_chain_cache: dict[tuple, tuple] = {}
_binary_cache: dict[int, tuple] = {}


def _remember(cache: dict, key, value) -> None:
    if len(cache) >= _CACHE_SIZE:
        cache.pop(next(iter(cache)))
    cache[key] = value


def _distinct(values: np.ndarray) -> list[int]:
    """The distinct values of an array of non-negative integers, ascending (what
    ``np.unique`` gives, without its first call importing ``numpy.ma``: 15-60 ms of a
    whole-process ``flexhinf hji``)."""
    if values.size == 0:
        return []
    return np.flatnonzero(np.bincount(values)).tolist()


def _chains(heads, sums, down_r):
    """Index matrices (one per chain length s + 1) of the chains of rotate_pairs."""
    # down_r is a fresh view of a cached table at every call: keyed by its data pointer
    key = (id(heads), id(sums), down_r.__array_interface__["data"][0], down_r.shape)
    hit = _chain_cache.get(key)
    if hit is not None and hit[0] is heads and hit[1] is sums:
        return hit[3]
    groups = []
    for s in _distinct(sums):
        idx = np.empty((int(np.count_nonzero(sums == s)), s + 1), dtype=np.int64)
        idx[:, 0] = heads[sums == s]
        for q in range(s):
            idx[:, q + 1] = down_r[idx[:, q]]
        groups.append((s, idx))
    _remember(_chain_cache, key, (heads, sums, down_r, groups))
    return groups


@K.rotate_pairs.numpy_path(_always,
                           lambda block, heads, sums, down_r, smats: ROTATE_WEIGHT * block.size)
def rotate_pairs(block, heads, sums, down_r, smats):
    """In-place substitution on the chains head, down(head), ... (see the kernel); the
    chains of different heads are disjoint, so all chains of one length go at once, one
    ``einsum`` per chain length.

    einsum's own loop sums ``smats[s, q, p] * block[idx[p]]`` over p in order, as the
    kernel does: the results equal the compiled kernel's to the bit (checked in
    ``tests/series/test_kernels_numpy.py``), and it is 2-4x faster than the batched matmul
    of earlier versions (whose BLAS products differed from the kernel by up to 1e-12) and
    than a BLAS product per chain length (whose threads cost more than these small products
    compute, on a loaded machine many times more).
    """
    if block.ndim == 2 and block.shape[1] == 1:
        b1 = block[:, 0]
        for s, idx in _chains(heads, sums, down_r):
            b1[idx] = np.einsum("cp,qp->cq", b1[idx], smats[s, :s + 1, :s + 1])
        return
    for s, idx in _chains(heads, sums, down_r):
        block[idx] = np.einsum("cpk,qp->cqk", block[idx], smats[s, :s + 1, :s + 1])


def _binary_terms(smax: int):
    """For out[s, q, p] = sum_j P1[s - p, j] P2[p, q - j]: flat target / factor indices."""
    hit = _binary_cache.get(smax)
    if hit is not None:
        return hit
    tgt, a, b = [], [], []
    D = smax + 1
    for s in range(D):
        for p in range(s + 1):
            for j in range(s - p + 1):
                for i in range(p + 1):  # i = q - j
                    tgt.append((s * D + (j + i)) * D + p)
                    a.append((s - p) * D + j)
                    b.append(p * D + i)
    terms = (np.array(tgt), np.array(a), np.array(b))
    _remember(_binary_cache, smax, terms)
    return terms


@K.binary_form_matrices.numpy_path(lambda g00, g01, g10, g11, smax, out: smax <= 16,
                                    lambda g00, g01, g10, g11, smax, out: (smax + 1) ** 3)
def binary_form_matrices(g00, g01, g10, g11, smax, out):
    """out[s, q, p] = coefficient of y^q in (g00 + g01 y)^(s-p) (g10 + g11 y)^p."""
    D = smax + 1
    P1 = np.zeros((D, D), dtype=out.dtype)  # P1[k, j]: y^j in (g00 + g01 y)^k
    P2 = np.zeros((D, D), dtype=out.dtype)
    P1[0, 0] = P2[0, 0] = 1.0
    for k in range(1, D):
        P1[k, :] = P1[k - 1] * g00
        P1[k, 1:] += P1[k - 1, :-1] * g01
        P2[k, :] = P2[k - 1] * g10
        P2[k, 1:] += P2[k - 1, :-1] * g11
    tgt, a, b = _binary_terms(smax)
    res = np.zeros(D * D * D, dtype=out.dtype)
    np.add.at(res, tgt, P1.reshape(-1)[a] * P2.reshape(-1)[b])
    res = res.reshape(D, D, D)
    for s in range(D):
        out[s, :s + 1, :s + 1] = res[s, :s + 1, :s + 1]


_lie_cache: dict[tuple[int, int], tuple] = {}


def _lie_structure(exps, term):
    """Dependencies of the triangular solve: for every coefficient b and pair i < j with
    beta_j >= 1 the index g of beta + e_i - e_j and the factor beta_i + 1, grouped in
    levels of the weight sum_t t beta_t (each dependency has a smaller weight)."""
    key = (id(exps), id(term))
    hit = _lie_cache.get(key)
    if hit is not None and hit[0] is exps and hit[1] is term:
        return hit[2]
    N, n = exps.shape
    ex = exps.astype(np.int64)
    s = np.zeros((N, n + 1), dtype=np.int64)
    s[:, 0] = ex.sum(axis=1)
    for t in range(n):
        s[:, t + 1] = s[:, t] - ex[:, t]
    cols = np.arange(n)
    tt = term[cols[None, :], s[:, :n], ex]
    ok = (s[:, :n] >= 1) & (ex <= s[:, :n] - 1)
    prev = np.where(ok, term[cols[None, :], np.maximum(s[:, :n] - 1, 0),
                             np.minimum(ex, term.shape[2] - 1)], 0)
    dd = np.zeros((N, n + 1), dtype=np.int64)
    dd[:, 1:] = np.cumsum(np.where(ok, prev - tt, 0), axis=1)
    # every pair i < j at once (j outer, i inner: the order of the entries, which fixes
    # the order of the sums in np.add.at): arrays (pairs, N), masked by beta_j >= 1 and
    # flattened row by row -- the entries of a loop over j, i and the selected b in turn
    pj_, pi_ = np.nonzero(np.tri(n, n, -1, dtype=bool))  # (j, i), j ascending, then i
    mask = ex[:, pj_].T >= 1
    top = term.shape[1] - 1
    dj = (term[pj_[:, None], np.maximum(s[:, pj_].T - 1, 0),
               np.maximum(ex[:, pj_].T - 1, 0)] - tt[:, pj_].T)
    di = (term[pi_[:, None], s[:, pi_].T, np.minimum(ex[:, pi_].T + 1, top)]
          - tt[:, pi_].T)
    g2 = np.arange(N, dtype=np.int64)[None, :] + di + (dd[:, pj_].T - dd[:, pi_ + 1].T) + dj
    rows = np.broadcast_to(np.arange(N, dtype=np.int64), mask.shape)[mask]
    gs = g2[mask]
    fac = (ex[:, pi_].T + 1).astype(float)[mask]
    pi = np.broadcast_to(pi_.astype(np.int64)[:, None], mask.shape)[mask]
    pj = np.broadcast_to(pj_.astype(np.int64)[:, None], mask.shape)[mask]
    weight = ex @ np.arange(n)
    levels = []
    order = np.argsort(weight[rows], kind="stable")
    rows, gs, fac, pi, pj = rows[order], gs[order], fac[order], pi[order], pj[order]
    wr = weight[rows]
    by_weight = np.argsort(weight, kind="stable")  # the members of each level, ascending
    ws = weight[by_weight]
    w = np.asarray(_distinct(weight), dtype=np.int64)
    mb = np.searchsorted(ws, np.stack([w, w + 1], axis=1)).tolist()  # all levels at once
    rb = np.searchsorted(wr, np.stack([w, w + 1], axis=1)).tolist()
    for (m0, m1), (lo, hi) in zip(mb, rb):
        levels.append((by_weight[m0:m1], rows[lo:hi], gs[lo:hi], fac[lo:hi], pi[lo:hi],
                       pj[lo:hi]))
    st = (ex, levels)
    _remember(_lie_cache, key, (exps, term, st))
    return st


_gamma_cache: dict[tuple[int, int], tuple] = {}


def _gamma_levels(n: int, d: int):
    """For the large-block triangular solve: the degree-(d-1) monomials gamma sorted by
    their weight ``w(gamma) = sum_t t gamma_t`` (stable), with their rows of
    ``src, fac`` = :func:`~flexhinf.series.monomials.derivative_table` (``src[gamma, i]``
    = rank of gamma + e_i, ``fac[gamma, i] = gamma_i + 1``) and the start of each weight.
    """
    hit = _gamma_cache.get((n, d))
    if hit is not None:
        return hit
    from .monomials import derivative_table, exponents

    src, fac = derivative_table(n, d)
    wg = exponents(n, d - 1).astype(np.int64) @ np.arange(n)
    order = np.argsort(wg, kind="stable")
    starts = np.searchsorted(wg[order], np.arange(int(wg.max(initial=0)) + 2))
    hit = (np.ascontiguousarray(src[order]), np.ascontiguousarray(fac[order]), starts)
    if len(_gamma_cache) >= _CACHE_SIZE:
        _gamma_cache.pop(next(iter(_gamma_cache)))
    _gamma_cache[(n, d)] = hit
    return hit


def _lie_solve_pairs(exps, T, rhs, out) -> float:
    """The triangular solve for large blocks, one weight level at a time, without a
    per-entry structure.

    With ``beta = gamma + e_j`` (gamma of degree d - 1) the coupling terms of the equation
    of ``beta`` are ``sum_{i < j} (gamma_i + 1) T_ij c_(gamma + e_i)``.  For a fixed j the
    map gamma -> gamma + e_j is one-to-one, so the terms of level ``L`` (the weight of
    beta) with a given j are one gather ``c[src[G, :j]]`` over the gammas G of weight
    ``L - j`` (a contiguous run of the weight-sorted gammas), a product with
    ``fac[G, :j]`` and a matrix-vector product with ``T[:j, j]``, subtracted at the
    distinct rows ``src[G, j]``.  Everything gathered has a smaller weight than L, so it is
    final.  About (n - 1) d levels times n - 1 values of j, each a handful of NumPy calls
    on the 4 million (gamma, i < j) pairs of degree 6 in 18 variables in all.
    """
    N, n = exps.shape
    ex = exps.astype(np.int64)
    d = int(ex[0].sum()) if N else 0
    weight = ex @ np.arange(n)
    lam = ex @ np.diag(T)
    acc = rhs.astype(out.dtype, copy=True)
    order = np.argsort(weight, kind="stable")
    wstart = np.searchsorted(weight[order], np.arange(int(weight.max(initial=0)) + 2))
    if d >= 1 and n >= 2:
        src, fac, gstart = _gamma_levels(n, d)
        gmax = gstart.shape[0] - 2
    for L in range(wstart.shape[0] - 1):
        members = order[wstart[L]:wstart[L + 1]]
        if members.size == 0:
            continue
        if d >= 1 and n >= 2:
            for j in range(1, n):
                u = L - j
                if u < 0:
                    break
                if u > gmax:
                    continue
                g0, g1 = gstart[u], gstart[u + 1]
                if g0 == g1:
                    continue
                # (einsum's own loop: a BLAS matrix-vector product per call costs more
                # in thread start-up than it computes, 100x more on a loaded machine)
                acc[src[g0:g1, j]] -= np.einsum("gi,gi,i->g", out[src[g0:g1, :j]],
                                                fac[g0:g1, :j], T[:j, j])
        out[members] = acc[members] / lam[members]
    return float(np.min(np.abs(lam))) if lam.size else np.inf


@K.lie_triangular_solve.numpy_path(_always,
                                   lambda exps, term, T, rhs, out: exps.size * (
                                       LIE_WEIGHT * (1 if exps.shape[0] > BLOCK_MAX
                                                     else exps.shape[1])))
def lie_triangular_solve(exps, term, T, rhs, out):
    """Solve grad(V) . (T y) = rhs on one degree, T upper triangular (see the kernel),
    one level of the weight sum_t t beta_t at a time; returns min |lambda_beta|.

    Blocks of up to BLOCK_MAX monomials use a per-entry dependency structure (the sums
    of a level in ``np.add.at`` order); larger ones :func:`_lie_solve_pairs`."""
    if exps.shape[0] > BLOCK_MAX:
        return _lie_solve_pairs(exps, T, rhs, out)
    ex, levels = _lie_structure(exps, term)
    lam = ex @ np.diag(T)
    for members, rows, gs, fac, pi, pj in levels:
        acc = rhs[members].astype(out.dtype, copy=True)
        if rows.size:
            contrib = np.zeros(out.shape[0], dtype=out.dtype)
            np.add.at(contrib, rows, fac * T[pi, pj] * out[gs])
            acc -= contrib[members]
        out[members] = acc / lam[members]
    return float(np.min(np.abs(lam))) if lam.size else np.inf


@K.eval_monomials.numpy_path(
    lambda X, exps, coefs, out: X.shape[0] * exps.shape[0] * max(exps.shape[1], 1) <= EVAL_MAX,
    lambda X, exps, coefs, out: X.shape[0] * exps.shape[0] * max(exps.shape[1], 1))
def eval_monomials(X, exps, coefs, out):
    """out[p, j] = sum_k coefs[k, j] prod_i X[p, i]^exps[k, i]."""
    if exps.shape[0] == 0:
        out[:] = 0.0
        return
    mono = np.prod(X[:, None, :] ** exps[None, :, :], axis=2)
    out[:] = mono @ coefs
