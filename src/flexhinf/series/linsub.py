r"""Linear change of variables ``p(x) -> p(Z y)`` on homogeneous blocks, Z unitary.

A unitary matrix is factored into adjacent plane rotations and a diagonal,
``Z = G_1 G_2 ... G_K D`` (``G_k`` acts on coordinates ``(r, r + 1)`` only).  Since
``p o (A B) = (p o A) o B``, the substitution is applied one rotation at a time; a
rotation of ``(x_r, x_{r+1})`` mixes only the monomials that differ in the split of
``alpha_r + alpha_{r+1}``, i.e. small groups of ``s + 1`` coefficients with an
``(s + 1) x (s + 1)`` matrix (the rotation's action on binary forms of degree s).  The cost
is about ``n^2 / 2 * N_d * (1 + 2 d / n)`` multiply-adds, against ``N_d^2`` for a dense
substitution matrix or ``d n^(d+1)`` for the Kronecker (tensor) form.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from . import _kernels as K
from .monomials import down_table, exponents, float_exponents


@dataclass(frozen=True)
class RotationPlan:
    """Factorisation ``Z = G_1 ... G_K D`` (``rotations[k] = (r, 2x2 matrix of G_k)``)."""

    n: int
    rotations: tuple[tuple[int, np.ndarray], ...]
    diag: np.ndarray


def givens_plan(Z: np.ndarray, *, tol: float = 0.0) -> RotationPlan:
    """Factor a unitary matrix into adjacent plane rotations and a unit-modulus diagonal."""
    W = np.array(Z, dtype=complex)
    n = W.shape[0]
    rots: list[tuple[int, np.ndarray]] = []
    for c in range(n - 1):
        for r in range(n - 1, c, -1):
            a, b = W[r - 1, c], W[r, c]
            if abs(b) <= tol:
                continue
            rho = np.hypot(abs(a), abs(b))
            H = np.array([[np.conj(a), np.conj(b)], [-b, a]]) / rho
            W[r - 1:r + 1, :] = H @ W[r - 1:r + 1, :]
            rots.append((r - 1, H.conj().T.copy()))  # G = H^H
    d = np.diag(W).copy()
    return RotationPlan(n=n, rotations=tuple(rots), diag=d)


@cache
def _heads(n: int, d: int, r: int) -> tuple[np.ndarray, np.ndarray]:
    e = exponents(n, d)
    sel = np.nonzero((e[:, r + 1] == 0) & (e[:, r] >= 1))[0]
    s = e[sel, r].astype(np.int64)
    sel = sel.astype(np.int64)
    sel.setflags(write=False)
    s.setflags(write=False)
    return sel, s


@cache
def _binary_terms(smax: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a, b, tgt) with ``out.flat[tgt[i]] += P1.flat[a[i]] * P2.flat[b[i]]`` giving
    ``out[s, q, p] = sum_j P1[s - p, j] P2[p, q - j]`` for all s <= smax."""
    D = smax + 1
    tgt, a, b = [], [], []
    for s in range(D):
        for p in range(s + 1):
            for j in range(s - p + 1):
                for i in range(p + 1):  # i = q - j
                    tgt.append((s * D + (j + i)) * D + p)
                    a.append((s - p) * D + j)
                    b.append(p * D + i)
    ai, bi, ti = np.array(a), np.array(b), np.array(tgt)
    for arr in (ai, bi, ti):
        arr.setflags(write=False)
    return ai, bi, ti


def binary_form_stack(G: np.ndarray, smax: int) -> np.ndarray:
    """``out[k, s, q, p]``: coefficient of ``x^(s-q) y^q`` in
    ``(g00 x + g01 y)^(s-p) (g10 x + g11 y)^p`` for the 2x2 matrices ``G[k]``.

    The matrices of :func:`flexhinf.series._kernels.binary_form_matrices` for all rotations
    of a plan at once (one vectorised NumPy evaluation instead of one kernel call per
    rotation; entries with ``q > s`` or ``p > s`` are zero).
    """
    G = np.asarray(G, dtype=complex)
    K, D = G.shape[0], smax + 1
    P1 = np.zeros((K, D, D), dtype=complex)  # P1[k, m, j]: y^j in (g00 + g01 y)^m
    P2 = np.zeros((K, D, D), dtype=complex)
    P1[:, 0, 0] = P2[:, 0, 0] = 1.0
    g00, g01 = G[:, 0, 0, None], G[:, 0, 1, None]
    g10, g11 = G[:, 1, 0, None], G[:, 1, 1, None]
    for m in range(1, D):
        P1[:, m, :] = P1[:, m - 1] * g00
        P1[:, m, 1:] += P1[:, m - 1, :-1] * g01
        P2[:, m, :] = P2[:, m - 1] * g10
        P2[:, m, 1:] += P2[:, m - 1, :-1] * g11
    a, b, tgt = _binary_terms(smax)
    prod = (P1.reshape(K, D * D)[:, a] * P2.reshape(K, D * D)[:, b]).reshape(-1)
    # the sums over the terms of each target: bincount (a matrix product with a 0/1
    # matrix costs more, mostly in BLAS threads, for these small sizes)
    where = (np.arange(K)[:, None] * D ** 3 + tgt[None, :]).reshape(-1)
    out = np.bincount(where, prod.real, minlength=K * D ** 3) + 1j * np.bincount(
        where, prod.imag, minlength=K * D ** 3)
    return out.reshape(K, D, D, D)


#: rotation matrices of recently used plans: (id(plan), d, adjoint) -> (plan, stack); the
#: entry keeps its plan alive, so the id stays valid
_STACKS: dict[tuple[int, int, bool], tuple[RotationPlan, np.ndarray]] = {}
_STACKS_MAX = 32


def _plan_stack(plan: RotationPlan, d: int, adjoint: bool) -> np.ndarray:
    """:func:`binary_form_stack` of the plan's rotations (conjugate-transposed and in
    reverse order with ``adjoint``), cached per plan and degree."""
    key = (id(plan), d, adjoint)
    hit = _STACKS.get(key)
    if hit is not None and hit[0] is plan:
        return hit[1]
    Gs = [G for _, G in plan.rotations]
    if adjoint:
        Gs = [G.conj().T for G in reversed(Gs)]
    stack = binary_form_stack(np.array(Gs).reshape(-1, 2, 2), d)
    if len(_STACKS) >= _STACKS_MAX:
        _STACKS.pop(next(iter(_STACKS)))
    _STACKS[key] = (plan, stack)
    return stack


def _apply_rotation(block: np.ndarray, n: int, d: int, r: int, smats: np.ndarray) -> None:
    heads, sums = _heads(n, d, r)
    if heads.size == 0:
        return
    K.rotate_pairs(block, heads, sums, down_table(n, d)[r], smats)


def _apply_diag(block: np.ndarray, n: int, d: int, diag: np.ndarray) -> None:
    # prod_i diag_i ** alpha_i; |diag_i| = 1 for a unitary Z, so the angles add
    e = float_exponents(n, d)
    f = np.exp(1j * (e @ np.angle(diag)))
    mag = np.abs(diag)
    if np.any(np.abs(mag - 1.0) > 1e-12):
        f = f * np.exp(e @ np.log(mag))
    block *= f.reshape((-1,) + (1,) * (block.ndim - 1))


def substitute(block: np.ndarray, n: int, d: int, plan: RotationPlan, *,
               adjoint: bool = False) -> np.ndarray:
    """Coefficients of ``p(Z y)`` (or ``p(Z^H y)`` with ``adjoint``) for a degree-d block.

    ``block`` has shape ``(N_d(n), *comp)``; the result is complex, shape (N_d(n), K) reshaped
    back to the input component shape.
    """
    shp = block.shape
    work = np.array(block, dtype=complex).reshape(shp[0], -1)
    if d == 0 or n == 0:
        return work.reshape(shp)
    if d == 1:
        # linear forms: c' (Z y) -> (Z' c)' y
        M = plan_matrix(plan)
        M = M.conj().T if adjoint else M
        return (M.T @ work).reshape(shp)
    stack = _plan_stack(plan, d, adjoint)
    if not adjoint:
        for k, (r, _) in enumerate(plan.rotations):
            _apply_rotation(work, n, d, r, stack[k])
        _apply_diag(work, n, d, plan.diag)
    else:
        _apply_diag(work, n, d, plan.diag.conj())
        for k, (r, _) in enumerate(reversed(plan.rotations)):
            _apply_rotation(work, n, d, r, stack[k])
    return work.reshape(shp)


def plan_matrix(plan: RotationPlan) -> np.ndarray:
    """Reassemble Z from its plan (for checks and the degree-1 shortcut)."""
    Z = np.diag(plan.diag).astype(complex)
    for r, G in reversed(plan.rotations):
        Z[r:r + 2, :] = G @ Z[r:r + 2, :]
    return Z
