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


def _rotation_matrices(G: np.ndarray, d: int) -> np.ndarray:
    """The binary-form matrices of one 2x2 rotation ``G`` up to degree ``d``, by the
    kernel's recurrence (:func:`flexhinf.series._kernels.binary_form_matrices`)."""
    smats = np.zeros((d + 1, d + 1, d + 1), dtype=complex)
    K.binary_form_matrices(complex(G[0, 0]), complex(G[0, 1]), complex(G[1, 0]),
                           complex(G[1, 1]), d, smats)
    return smats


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
    if not adjoint:
        for r, G in plan.rotations:
            _apply_rotation(work, n, d, r, _rotation_matrices(G, d))
        _apply_diag(work, n, d, plan.diag)
    else:
        _apply_diag(work, n, d, plan.diag.conj())
        for r, G in reversed(plan.rotations):
            _apply_rotation(work, n, d, r, _rotation_matrices(G.conj().T, d))
    return work.reshape(shp)


def plan_matrix(plan: RotationPlan) -> np.ndarray:
    """Reassemble Z from its plan (for checks and the degree-1 shortcut)."""
    Z = np.diag(plan.diag).astype(complex)
    for r, G in reversed(plan.rotations):
        Z[r:r + 2, :] = G @ Z[r:r + 2, :]
    return Z
