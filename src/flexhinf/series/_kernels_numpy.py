"""NumPy paths of the kernels of :mod:`flexhinf.series._kernels` for small arguments.

Each function computes what the compiled kernel of the same name computes (up to the
order of floating-point additions) and is used for the calls its ``use`` predicate
accepts (:meth:`flexhinf._jit.LazyKernel.numpy_path`): below those sizes NumPy is about as
fast as the compiled loop and a process that solves a small problem never imports numba
(1.3-2.5 s of CPU with the first cached kernel; see ``bench/startup.py``).
``flexhinf._jit.NUMPY_PATHS = False`` sends every call to numba
(``tests/series/test_kernels_numpy.py`` compares the two).
"""

from __future__ import annotations

import numpy as np

from . import _kernels as K

#: largest number of scattered values (rows x columns) taken by the NumPy scatters
SCATTER_MAX = 200_000
#: largest monomial block (coefficients) of a substitution / triangular solve in NumPy
BLOCK_MAX = 8_000
#: largest points x terms x variables of a NumPy polynomial evaluation
EVAL_MAX = 2_000_000  # (a temporary of 16 MB)


@K.scatter_add.numpy_path(lambda out, idx, vals: vals.size <= SCATTER_MAX,
                           lambda out, idx, vals: vals.size)
def scatter_add(out, idx, vals):
    """out[idx[i], :] += vals[i, :]."""
    np.add.at(out, idx, vals)


@K.scatter_add_1d.numpy_path(lambda out, idx, vals: vals.size <= SCATTER_MAX,
                              lambda out, idx, vals: vals.size)
def scatter_add_1d(out, idx, vals):
    """out[idx[i]] += vals[i]."""
    np.add.at(out, idx, vals)


@K.scatter_table.numpy_path(lambda out, table, vals: vals.size <= SCATTER_MAX,
                             lambda out, table, vals: vals.size)
def scatter_table(out, table, vals):
    """out[table[s, t], k] += vals[s, t, k] (``vals`` may be a strided view)."""
    np.add.at(out, table.reshape(-1), vals.reshape(-1, out.shape[1]))


@K.outer_scatter.numpy_path(lambda out, table, a, b: table.size <= SCATTER_MAX,
                             lambda out, table, a, b: table.size)
def outer_scatter(out, table, a, b):
    """out[table[s, t]] += a[s] * b[t]."""
    np.add.at(out, table, np.multiply.outer(a, b))


@K.dot_scatter.numpy_path(lambda out, table, A, B: table.size <= SCATTER_MAX,
                           lambda out, table, A, B: table.size * A.shape[1])
def dot_scatter(out, table, A, B):
    """out[table[s, t]] += sum_k A[s, k] * B[t, k]."""
    np.add.at(out, table, A @ B.T)


#: identity-keyed caches of index structures built from the (cached, read-only) monomial
#: tables the kernels receive; an entry keeps its key arrays alive, so ids stay valid
_CACHE_SIZE = 64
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


@K.rotate_pairs.numpy_path(lambda block, heads, sums, down_r, smats: block.size <= BLOCK_MAX,
                            lambda block, heads, sums, down_r, smats: block.size)
def rotate_pairs(block, heads, sums, down_r, smats):
    """In-place substitution on the chains head, down(head), ... (see the kernel); the
    chains of different heads are disjoint, so all chains of one length go at once."""
    for s, idx in _chains(heads, sums, down_r):
        block[idx] = np.matmul(smats[s, :s + 1, :s + 1], block[idx])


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
    rows, gs, fac, pair_i, pair_j = [], [], [], [], []
    b_all = np.arange(N, dtype=np.int64)
    for j in range(1, n):
        sel = np.nonzero(ex[:, j] >= 1)[0]
        if sel.size == 0:
            continue
        dj = term[j, s[sel, j] - 1, ex[sel, j] - 1] - tt[sel, j]
        for i in range(j):
            di = term[i, s[sel, i], ex[sel, i] + 1] - tt[sel, i]
            g = b_all[sel] + di + (dd[sel, j] - dd[sel, i + 1]) + dj
            rows.append(sel)
            gs.append(g)
            fac.append((ex[sel, i] + 1).astype(float))
            pair_i.append(np.full(sel.size, i))
            pair_j.append(np.full(sel.size, j))
    def cat(x, dt):
        return np.concatenate(x) if x else np.zeros(0, dtype=dt)

    rows, gs = cat(rows, np.int64), cat(gs, np.int64)
    fac, pi, pj = cat(fac, float), cat(pair_i, np.int64), cat(pair_j, np.int64)
    weight = ex @ np.arange(n)
    levels = []
    order = np.argsort(weight[rows], kind="stable")
    rows, gs, fac, pi, pj = rows[order], gs[order], fac[order], pi[order], pj[order]
    wr = weight[rows]
    for w in _distinct(weight):
        members = np.nonzero(weight == w)[0]
        lo, hi = np.searchsorted(wr, [w, w + 1])
        levels.append((members, rows[lo:hi], gs[lo:hi], fac[lo:hi], pi[lo:hi], pj[lo:hi]))
    st = (ex, levels)
    _remember(_lie_cache, key, (exps, term, st))
    return st


@K.lie_triangular_solve.numpy_path(lambda exps, term, T, rhs, out: exps.shape[0] <= BLOCK_MAX,
                                    lambda exps, term, T, rhs, out: exps.size * exps.shape[1])
def lie_triangular_solve(exps, term, T, rhs, out):
    """Solve grad(V) . (T y) = rhs on one degree, T upper triangular (see the kernel),
    one level of the weight sum_t t beta_t at a time; returns min |lambda_beta|."""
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
