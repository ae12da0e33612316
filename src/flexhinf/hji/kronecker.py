r"""Kronecker-form baseline of the power-series recursion (for benchmarks and cross-checks).

This is the formulation of the MATLAB Taylor-series tools for polynomial systems
``x' = A x + F2 x^(2) + F3 x^(3) + ... + B u + K w`` (``x^(k)`` = k-fold Kronecker power),
cost ``x'Qx + u'Ru - gamma^2 |w|^2``: the value function is ``V = sum_k v_k' x^(k)`` with one
unknown per *Kronecker index* (``n^k`` per degree instead of ``C(n+k-1, k)``), and each
degree solves the k-way Kronecker-sum equation

    (A_cl' (+) A_cl' (+) ... (+) A_cl') v_k = -r_k,     A_cl = A + (KK'/gamma^2 - B R^-1 B')P,

here by complex Schur decomposition and a triangular sweep over all n^k indices (the
tensor analogue of Bartels-Stewart), after symmetrising the right-hand side by averaging
over index permutations ("kronMonomialSymmetrize").  The recursion and conventions are
those of :mod:`flexhinf.hji.solver`; only the representation differs.  It is *not* the
default solver -- use :func:`flexhinf.hji.solve_hji`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numba import njit
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ..series.monomials import count, rank
from ..validation import as_float_array
from . import _riccati


@njit(cache=True)
def _kron_sum_triangular(T, r, k, out):
    """Solve (T (+) ... (+) T) y = r for upper-triangular T (n x n), y, r of length n^k.

    Row-major flat index I = i_1 n^(k-1) + ... + i_k; processed from the last index down.
    """
    n = T.shape[0]
    N = r.shape[0]
    idx = np.zeros(k, dtype=np.int64)
    strides = np.empty(k, dtype=np.int64)
    s = 1
    for l in range(k - 1, -1, -1):
        strides[l] = s
        s *= n
    for I in range(N - 1, -1, -1):
        rem = I
        for l in range(k):
            idx[l] = rem // strides[l]
            rem -= idx[l] * strides[l]
        acc = r[I]
        lam = 0.0 * T[0, 0]
        for l in range(k):
            il = idx[l]
            lam += T[il, il]
            base = I - il * strides[l]
            for j in range(il + 1, n):
                acc -= T[il, j] * out[base + j * strides[l]]
        out[I] = acc / lam


def _orbit_ids(n: int, k: int) -> NDArray[np.int64]:
    """Monomial rank of the multiset of each Kronecker index of x^(k)."""
    cols = np.arange(n**k)
    digits = np.unravel_index(cols, (n,) * k)
    cnt = np.zeros((cols.size, n), dtype=np.int64)
    for dg in digits:
        np.add.at(cnt, (cols, dg), 1)
    return rank(cnt)


def symmetrize(v: NDArray[np.float64], n: int, k: int,
               ids: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
    """Symmetric representative of the polynomial ``v' x^(k)`` (average over orbits)."""
    ids = _orbit_ids(n, k) if ids is None else ids
    N = count(n, k)
    sums = np.bincount(ids, weights=v.real, minlength=N)
    cnts = np.bincount(ids, minlength=N)
    out = (sums / cnts)[ids]
    if np.iscomplexobj(v):
        si = np.bincount(ids, weights=v.imag, minlength=N)
        out = out + 1j * (si / cnts)[ids]
    return out


def to_monomial(v: NDArray[np.float64], n: int, k: int,
                ids: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
    """Monomial coefficients (N_k(n),) of ``v' x^(k)``."""
    ids = _orbit_ids(n, k) if ids is None else ids
    return np.asarray(np.bincount(ids, weights=v, minlength=count(n, k)), dtype=np.float64)


def _mode_transform(v: NDArray[np.float64], M: NDArray[np.float64], n: int,
                    k: int) -> NDArray[np.float64]:
    """(M (x) M (x) ... (x) M) v for a k-way tensor v (row-major)."""
    t = v.reshape((n,) * k)
    for _ in range(k):
        # contract the first axis with M and move the result to the end
        t = np.tensordot(t, M, axes=(0, 1))
    return t.reshape(-1)


@dataclass(frozen=True)
class KroneckerResult:
    """Kronecker-form solution: ``V = sum_k v[k]' x^(k)``, ``u = sum_j U[j] x^(j)``.

    ``v[k]`` (symmetric, length n^k) for k = 2..degree; ``U[j]`` (m, n^j), ``W[j]`` (r, n^j)
    for j = 1..degree-1 (in the original input units); timings in seconds.
    """

    v: dict
    U: dict
    W: dict
    P: NDArray[np.float64]
    timings: dict

    def value_monomials(self, n: int) -> dict:
        """Monomial coefficients of V by degree."""
        return {k: to_monomial(vk, n, k) for k, vk in self.v.items()}

    def control_monomials(self, n: int) -> dict:
        """Monomial coefficients (N_j, m) of u by degree."""
        return {j: np.stack([to_monomial(row, n, j) for row in Uj], axis=1)
                for j, Uj in self.U.items()}

    def disturbance_monomials(self, n: int) -> dict:
        """Monomial coefficients (N_j, r) of w by degree."""
        return {j: np.stack([to_monomial(row, n, j) for row in Wj], axis=1)
                if Wj.shape[0] else np.zeros((count(n, j), 0)) for j, Wj in self.W.items()}


def solve_kronecker(A: NDArray[np.float64], F: Sequence[NDArray[np.float64]],
                    B: NDArray[np.float64], *,
                    Q: NDArray[np.float64] | None = None, R: NDArray[np.float64] | None = None,
                    K: NDArray[np.float64] | None = None, gamma: float = math.inf,
                    degree: int) -> KroneckerResult:
    """Kronecker-form power-series solution, V to degree ``degree`` (u, w to degree-1)."""
    t_all = time.perf_counter()
    A = as_float_array("A", A)
    n = A.shape[0]
    B = as_float_array("B", B).reshape(n, -1)
    m = B.shape[1]
    Km = np.zeros((n, 0)) if K is None else as_float_array("K", K).reshape(n, -1)
    Q = np.eye(n) if Q is None else as_float_array("Q", Q)
    R = np.eye(m) if R is None else as_float_array("R", R)
    if degree < 2:
        raise ArgumentError(f"degree: must be >= 2, got {degree}")
    L = np.linalg.cholesky(R)
    Tu = np.linalg.inv(L.T)
    Bt = B @ Tu
    Fk = {i: as_float_array(f"F{i}", M) for i, M in enumerate(F, start=2)}
    g2inv = 0.0 if math.isinf(gamma) else 1.0 / gamma**2
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    w_, Vq = np.linalg.eigh(0.5 * (Q + Q.T))
    J = (Vq * np.sqrt(np.clip(w_, 0, None))).T
    P = _riccati.solve_hinf_riccati(A, Bt, Km, J, gamma).P
    Acl = A + (g2inv * Km @ Km.T - Bt @ Bt.T) @ P
    timings["riccati"] = time.perf_counter() - t0
    T, Z = sla.schur(Acl.T.astype(complex), output="complex")
    v = {2: P.reshape(-1).copy()}
    U = {1: -Bt.T @ P}  # u~1
    W = {1: g2inv * Km.T @ P}
    for k in range(3, degree + 1):
        t0 = time.perf_counter()
        r = np.zeros(n**k)
        for j in range(2, k):
            i = k + 1 - j
            Vj = v[j].reshape(n, n ** (j - 1))
            Di = Fk.get(i, np.zeros((n, n**i))).copy()
            if i <= k - 2:
                Di = Di + Bt @ U[i] + Km @ W[i]
            r += j * (Di.T @ Vj).reshape(-1)
        for a in range(2, k - 1):
            b = k - a
            r += (U[a].T @ U[b]).reshape(-1)
            if Km.shape[1] and g2inv:
                r -= (W[a].T @ W[b]).reshape(-1) / g2inv
        ids = _orbit_ids(n, k)
        r = symmetrize(r, n, k, ids)
        rt = _mode_transform(r.astype(complex), Z.conj().T, n, k)
        y = np.zeros_like(rt)
        _kron_sum_triangular(np.ascontiguousarray(T), -rt, k, y)
        vk = _mode_transform(y, Z, n, k).real
        v[k] = vk
        Vk = vk.reshape(n, n ** (k - 1))
        U[k - 1] = -0.5 * k * Bt.T @ Vk
        W[k - 1] = 0.5 * k * g2inv * Km.T @ Vk
        timings[f"degree_{k}"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_all
    Uo = {j: Tu @ Uj for j, Uj in U.items()}
    return KroneckerResult(v=v, U=Uo, W=W, P=P, timings=timings)
