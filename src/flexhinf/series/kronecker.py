r"""The Kronecker convention of MATLAB Taylor-series tools (PPR, NLbalancing, QQR), both ways.

flexhinf stores a homogeneous polynomial of degree k in ``n`` variables as one coefficient
per monomial (the lex-descending basis of :mod:`flexhinf.series.monomials`).  The MATLAB tools
write the same polynomial as a row vector (or a matrix, for a vector of polynomials) over the
Kronecker power ``x^(k) = x (x) x (x) ... (x) x`` (``n^k`` entries, row-major ``kron`` order:
entry ``i1 n^(k-1) + ... + ik`` is ``x_i1 ... x_ik``)::

    V(x) = sum_k v_k x^(k)          (v_k of shape (1, n^k))
    u(x) = sum_k U_k x^(k)          (U_k of shape (m, n^k))

Many Kronecker coefficient vectors give the same polynomial; :func:`monomial_to_kronecker`
returns the *symmetric* one (the coefficient of a monomial spread equally over the
``k! / alpha!`` index tuples that produce it), which is what those tools produce when they
symmetrise.  :func:`kronecker_to_monomial` accepts any (symmetric or not).
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import ProblemTooLargeError, ShapeError
from .monomials import count, exponents, rank
from .series import Series

__all__ = ["MAX_KRONECKER_ENTRIES", "kronecker_to_monomial", "kronecker_to_series",
           "monomial_to_kronecker", "series_to_kronecker"]

#: largest Kronecker block (components x n^k) produced or read
MAX_KRONECKER_ENTRIES = 2**27


def _index_ranks(n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """For every Kronecker column, the rank of its monomial and that monomial's multiplicity.

    Built degree by degree: column ``i n^(d-1) + j`` of ``x^(d) = kron(x, x^(d-1))`` is
    ``x_i`` times the monomial of column ``j`` of ``x^(d-1)``, so its rank is
    ``mul[i, rank_(d-1)[j]]`` with ``mul`` the (n, N_(d-1)) table of "multiply by x_i";
    the multiplicity ``k! / alpha!`` is computed once per monomial.
    """
    if n == 0:
        return np.zeros(1 if k == 0 else 0, np.int64), np.ones(1 if k == 0 else 0)
    r = np.zeros(1, dtype=np.int64)  # degree 0: one column, the monomial 1
    for d in range(1, k + 1):
        shifted = np.repeat(np.asarray(exponents(n, d - 1), dtype=np.int64)[None], n, axis=0)
        shifted[np.arange(n), :, np.arange(n)] += 1
        mul = rank(shifted.reshape(-1, n)).reshape(n, -1)
        r = mul[:, r].reshape(-1)
    fact = np.array([math.factorial(i) for i in range(k + 1)], dtype=float)
    mult_k = math.factorial(k) / np.prod(fact[np.asarray(exponents(n, k), dtype=np.int64)],
                                         axis=1)
    return r, mult_k[r]


def _check_size(n: int, k: int, p: int) -> None:
    size = p * n**k
    if size > MAX_KRONECKER_ENTRIES:
        raise ProblemTooLargeError(
            f"the Kronecker form of degree {k} in {n} variables has {p} x {n}^{k} = {size} "
            f"entries, more than the cap {MAX_KRONECKER_ENTRIES} (use the monomial form)")


def monomial_to_kronecker(block: np.ndarray, n: int, k: int) -> np.ndarray:
    """Symmetric Kronecker matrix ``(p, n^k)`` of a degree-k block ``(N_k(n), p)`` or ``(N_k,)``.

    Raises
    ------
    ShapeError
        The block does not have ``N_k(n)`` rows.
    ProblemTooLargeError
        More than :data:`MAX_KRONECKER_ENTRIES` entries.
    """
    b = np.asarray(block, dtype=float)
    if b.ndim == 1:
        b = b[:, None]
    if b.ndim != 2 or b.shape[0] != count(n, k):
        raise ShapeError(f"block: expected {count(n, k)} rows (monomials of degree {k} in {n} "
                         f"variables), got shape {np.shape(block)}")
    _check_size(n, k, b.shape[1])
    r, mult = _index_ranks(n, k)
    return (b[r] / mult[:, None]).T.copy()


def kronecker_to_monomial(Fk: np.ndarray, n: int, k: int) -> np.ndarray:
    """Degree-k block ``(N_k(n), p)`` of ``Fk @ x^(k)`` (``Fk`` of shape ``(p, n^k)``)."""
    F = np.asarray(Fk, dtype=float)
    if F.ndim == 1:
        F = F[None, :]
    if F.ndim != 2 or F.shape[1] != n**k:
        raise ShapeError(f"Kronecker matrix: expected {n}^{k} = {n**k} columns, got shape "
                         f"{np.shape(Fk)}")
    _check_size(n, k, F.shape[0])
    r, _ = _index_ranks(n, k)
    out = np.zeros((count(n, k), F.shape[0]))
    for i in range(F.shape[0]):
        out[:, i] = np.bincount(r, weights=F[i], minlength=count(n, k))
    return out


def series_to_kronecker(s: Series) -> dict[int, np.ndarray]:
    """``{k: (p, n^k)}`` for every non-zero degree of a scalar or vector :class:`Series`."""
    if len(s.shape) > 1:
        raise ShapeError(f"series: expected a scalar or vector series, got component shape "
                         f"{s.shape}")
    out: dict[int, np.ndarray] = {}
    for k, b in enumerate(s.blocks):
        if b is not None and np.any(b):
            out[k] = monomial_to_kronecker(np.real(b), s.nvars, k)
    return out


def kronecker_to_series(blocks: dict[int, np.ndarray], n: int, *, scalar: bool) -> Series:
    """Inverse of :func:`series_to_kronecker` (``scalar``: one component, shape ``()``)."""
    if not blocks:
        raise ShapeError("blocks: no Kronecker coefficient given")
    order = max(blocks)
    mono = {k: kronecker_to_monomial(F, n, k) for k, F in blocks.items()}
    p = {m.shape[1] for m in mono.values()}
    if len(p) != 1:
        raise ShapeError(f"blocks: the degrees have different numbers of components {sorted(p)}")
    bl: list[np.ndarray | None] = [None] * (order + 1)
    for k, m in mono.items():
        bl[k] = m[:, 0] if scalar else m
    if scalar and p != {1}:
        raise ShapeError(f"blocks: a scalar series needs one row per degree, got {p.pop()}")
    return Series(n, order, bl, shape=() if scalar else (p.pop(),))
