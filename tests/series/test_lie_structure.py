"""The dependency structure of the NumPy triangular Lie solve (``_lie_structure``), built
for all pairs i < j at once since the start-up work of issue 13, equals entry for entry
(values *and* order, which fixes the order of the sums in ``np.add.at`` and so the bits of
the solution) the structure of the earlier loop over j, i, kept here verbatim as the
reference; and every dependency is what its definition says (reference: the rank of
beta + e_i - e_j computed by :func:`flexhinf.series.monomials.rank`)."""

from __future__ import annotations

import numpy as np
import pytest

from flexhinf.series import _kernels_numpy as KN
from flexhinf.series.monomials import exponents, rank, term_table


def _reference(exps, term):
    """The loop implementation of _lie_structure before the vectorisation (verbatim)."""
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
    for w in np.unique(weight):
        members = np.nonzero(weight == w)[0]
        lo, hi = np.searchsorted(wr, [w, w + 1])
        levels.append((members, rows[lo:hi], gs[lo:hi], fac[lo:hi], pi[lo:hi], pj[lo:hi]))
    return ex, levels


CASES = [(1, 3), (2, 1), (2, 5), (3, 4), (4, 3), (4, 6), (5, 5), (8, 3), (8, 4), (12, 3),
         (18, 2), (30, 1)]


@pytest.mark.parametrize(("n", "d"), CASES)
def test_structure_equals_the_loop(n, d):
    e, t = exponents(n, d), term_table(n, d + 2)  # (a larger term table, as callers pass)
    KN._lie_cache.clear()
    ex, levels = KN._lie_structure(e, t)
    ex0, levels0 = _reference(e, t)
    assert np.array_equal(ex, ex0)
    assert len(levels) == len(levels0)
    for got, ref in zip(levels, levels0):
        for a, b in zip(got, ref):
            assert a.dtype.kind == b.dtype.kind
            assert np.array_equal(a, b)


@pytest.mark.parametrize(("n", "d"), [(3, 4), (5, 3), (8, 3)])
def test_dependencies_by_definition(n, d):
    e = exponents(n, d).astype(np.int64)
    KN._lie_cache.clear()
    _, levels = KN._lie_structure(exponents(n, d), term_table(n, d))
    w = e @ np.arange(n)
    assert sorted(np.concatenate([lv[0] for lv in levels]).tolist()) == list(range(e.shape[0]))
    for members, rows, gs, fac, pi, pj in levels:
        assert np.unique(w[members]).size == 1 and np.isin(rows, members).all()
        assert np.all(w[gs] < w[members[0]])  # every dependency is of a smaller weight
        for b, g, f, i, j in zip(rows, gs, fac, pi, pj):
            assert i < j and e[b, j] >= 1
            moved = e[b].copy()
            moved[i] += 1
            moved[j] -= 1
            assert g == rank(moved[None, :])[0]
            assert f == e[b, i] + 1
