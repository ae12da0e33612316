r"""Compiled evaluation of multivariate polynomials given as (exponents, coefficients).

The controller protocol passes a polynomial map p: R^n -> R^q as

* ``exponents``: int64 (K, n), row k the exponents of monomial k;
* ``coefficients``: float64 (K, q);

so that ``out_j(s) = sum_k coefficients[k, j] prod_i s_i ** exponents[k, i]``.

For speed (:class:`PackedPolynomial`) the monomials are arranged in a tree (each monomial
is a lower one times one variable, graded order), so one evaluation costs one
multiplication and one multiply-add per node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, ShapeError
from ..validation import as_float_array


@dataclass(frozen=True)
class PackedPolynomial:
    """Monomial tree of a polynomial map, for :func:`poly_eval`.

    Node k holds the monomial ``value[k] = value[parent[k]] * s[var[k]]`` (``parent = -1``:
    the constant 1), nodes ordered by degree, and ``coef[k]`` (q,) its coefficients (zero
    for intermediate monomials that only serve as parents).  One multiplication per node.
    ``exponents`` keeps the original (K, n) rows, ``n_vars`` and ``degree``.
    """

    parent: NDArray[np.int64]
    var: NDArray[np.int64]
    coef: NDArray[np.float64]
    exponents: NDArray[np.int64]
    coefficients: NDArray[np.float64]
    n_vars: int
    degree: int

    @property
    def n_out(self) -> int:
        """Number of outputs q."""
        return int(self.coef.shape[1])

    @property
    def n_terms(self) -> int:
        """Number of monomials K."""
        return int(self.exponents.shape[0])


def pack_polynomial(exponents: ArrayLike, coefficients: ArrayLike, *, n_vars: int | None = None,
                    name: str = "polynomial") -> PackedPolynomial:
    """Validate ``(exponents (K, n), coefficients (K, q) or (K,))`` and pack it.

    Raises
    ------
    ShapeError
        If the shapes disagree (or ``n_vars`` is given and differs from n).
    ArgumentError
        If an exponent is negative or non-integer, or a coefficient non-finite.
    """
    e = np.asarray(exponents)
    c = as_float_array(f"{name} coefficients", coefficients)
    if e.ndim != 2:
        raise ShapeError(f"{name} exponents: expected a 2-D integer array (K, n), got shape "
                         f"{e.shape}")
    if c.ndim == 1:
        c = c[:, None]
    if c.ndim != 2 or c.shape[0] != e.shape[0]:
        raise ShapeError(f"{name} coefficients: expected shape ({e.shape[0]}, q) to match "
                         f"exponents {e.shape}, got {c.shape}")
    if n_vars is not None and e.shape[1] != n_vars:
        raise ShapeError(f"{name} exponents: expected {n_vars} columns (variables), got "
                         f"{e.shape[1]}")
    ef = np.asarray(e, dtype=float)
    if e.size and (np.any(ef < 0) or np.any(ef != np.round(ef))):
        raise ArgumentError(f"{name} exponents: must be non-negative integers")
    if not np.all(np.isfinite(c)):
        raise ArgumentError(f"{name} coefficients: must be finite")
    e = ef.astype(np.int64)
    q = c.shape[1]
    index: dict[tuple[int, ...], int] = {}
    nodes: list[tuple[int, int, tuple[int, ...]]] = []  # (parent key index, var, key)
    coefs: dict[tuple[int, ...], NDArray[np.float64]] = {}

    def node(key: tuple[int, ...]) -> int:
        if key in index:
            return index[key]
        nz = [i for i, v in enumerate(key) if v]
        if not nz:
            par, var = -1, -1
        else:
            var = nz[-1]
            pk = list(key)
            pk[var] -= 1
            par = node(tuple(pk))
        index[key] = len(nodes)
        nodes.append((par, var, key))
        return index[key]

    for k in range(e.shape[0]):
        key = tuple(int(v) for v in e[k])
        node(key)
        coefs[key] = coefs.get(key, np.zeros(q)) + c[k]
    order = sorted(range(len(nodes)), key=lambda i: (sum(nodes[i][2]), i))
    pos = {old: new for new, old in enumerate(order)}
    parent = np.array([pos[nodes[i][0]] if nodes[i][0] >= 0 else -1 for i in order],
                      dtype=np.int64)
    var = np.array([nodes[i][1] for i in order], dtype=np.int64)
    coef = np.zeros((len(order), q))
    for new, old in enumerate(order):
        key = nodes[old][2]
        if key in coefs:
            coef[new] = coefs[key]
    deg = int(e.sum(axis=1).max()) if e.size else 0
    return PackedPolynomial(parent=parent, var=var, coef=coef, exponents=e,
                            coefficients=np.array(c), n_vars=int(e.shape[1]), degree=deg)


def empty_polynomial(n_vars: int, n_out: int = 1) -> PackedPolynomial:
    """The zero polynomial of ``n_vars`` variables."""
    return PackedPolynomial(parent=np.zeros(0, dtype=np.int64), var=np.zeros(0, dtype=np.int64),
                            coef=np.zeros((0, n_out)),
                            exponents=np.zeros((0, n_vars), dtype=np.int64),
                            coefficients=np.zeros((0, n_out)), n_vars=int(n_vars), degree=0)


@njit(cache=True)
def poly_eval(parent, var, coef, s, out, val):
    """out[j] += sum_k coef[k, j] value_k, value_k = value_parent * s[var] (accumulates).

    ``val`` is scratch of length >= number of nodes.
    """
    K = parent.shape[0]
    q = coef.shape[1]
    for k in range(K):
        p = parent[k]
        v = 1.0 if p < 0 else val[p] * s[var[k]]
        val[k] = v
        for j in range(q):
            out[j] += coef[k, j] * v


def evaluate(poly: PackedPolynomial, s: ArrayLike) -> NDArray[np.float64]:
    """Evaluate at one point (n,) or many points (N, n); returns (q,) or (N, q)."""
    a = as_float_array("s", s)
    one = a.ndim == 1
    a2 = np.atleast_2d(a)
    if a2.shape[1] != poly.n_vars:
        raise ShapeError(f"s: expected {poly.n_vars} variables, got shape {a.shape}")
    out = np.zeros((a2.shape[0], poly.n_out))
    for i in range(a2.shape[0]):
        poly_eval(poly.parent, poly.var, poly.coef, np.ascontiguousarray(a2[i]), out[i],
                  np.empty(max(1, poly.parent.size)))
    return out[0] if one else out


def monomials(n_vars: int, degree: int, *, min_degree: int = 1) -> NDArray[np.int64]:
    """All exponent rows of total degree min_degree..degree in ``n_vars`` variables (graded)."""
    rows: list[tuple[int, ...]] = []

    def rec(prefix: list[int], left: int, d: int) -> None:
        if len(prefix) == n_vars - 1:
            rows.append(tuple(prefix + [left]))
            return
        for e in range(left, -1, -1):
            rec(prefix + [e], left - e, d)

    for d in range(min_degree, degree + 1):
        rec([], d, d)
    return np.array(rows, dtype=np.int64).reshape(-1, n_vars)
