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

from functools import cache

import numpy as np

from .._jit import numpy_paths_active
from . import _kernels as K
from .monomials import down_table, exponents, float_exponents


class RotationPlan:
    """Factorisation ``Z = G_1 ... G_K D`` (``rotations[k] = (r, 2x2 matrix of G_k)``).

    An internal helper of :class:`flexhinf.hji.lie.LieSolver`, not a result object: a plain
    class (creating a dataclass costs about 1 ms at import, on every ``flexhinf hji``).
    """

    __slots__ = ("n", "rotations", "diag", "_smats")

    def __init__(self, n: int, rotations: tuple[tuple[int, np.ndarray], ...],
                 diag: np.ndarray) -> None:
        self.n = n
        self.rotations = rotations
        self.diag = diag
        #: (adjoint, degree) -> the binary-form matrices of every rotation (see
        #: :func:`rotation_matrices`), filled on first use
        self._smats: dict = {}

    def __repr__(self) -> str:
        return f"RotationPlan(n={self.n}, {len(self.rotations)} rotations)"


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


def rotation_matrices(Gs: np.ndarray, smax: int) -> np.ndarray:
    """The binary-form matrices of R 2x2 matrices ``Gs`` (R, 2, 2) up to degree ``smax``:
    ``out[k, s, q, p]`` = coefficient of ``x^(s-q) y^q`` in ``(g00 x + g01 y)^(s-p)
    (g10 x + g11 y)^p`` for ``G = Gs[k]``.

    All R at once, with the arithmetic of the NumPy path of
    :func:`flexhinf.series._kernels.binary_form_matrices` element by element (the powers of
    the two linear forms by repeated multiplication, then the products of their
    coefficients summed in the same order), so each ``out[k]`` is bit-identical to that
    function's result for ``Gs[k]``; ``out[k, s]`` does not depend on ``smax``.
    """
    G = np.asarray(Gs, dtype=complex)
    R = G.shape[0]
    D = smax + 1
    if R == 0:
        return np.zeros((0, D, D, D), dtype=complex)
    P1 = np.zeros((R, D, D), dtype=complex)  # P1[k, e, j]: y^j in (g00 + g01 y)^e
    P2 = np.zeros((R, D, D), dtype=complex)
    P1[:, 0, 0] = P2[:, 0, 0] = 1.0
    g00, g01 = G[:, 0, 0, None], G[:, 0, 1, None]
    g10, g11 = G[:, 1, 0, None], G[:, 1, 1, None]
    for e in range(1, D):
        P1[:, e, :] = P1[:, e - 1] * g00
        P1[:, e, 1:] += P1[:, e - 1, :-1] * g01
        P2[:, e, :] = P2[:, e - 1] * g10
        P2[:, e, 1:] += P2[:, e - 1, :-1] * g11
    from ._kernels_numpy import _binary_terms  # the index lists of the NumPy path itself

    tgt, a, b = _binary_terms(smax)
    vals = P1.reshape(R, -1)[:, a] * P2.reshape(R, -1)[:, b]  # (R, terms)
    res = np.zeros(R * D**3, dtype=complex)
    np.add.at(res, (np.arange(R)[:, None] * D**3 + tgt[None, :]).reshape(-1),
              vals.reshape(-1))
    res = res.reshape(R, D, D, D)
    out = np.zeros((R, D, D, D), dtype=complex)
    for s in range(D):
        out[:, s, :s + 1, :s + 1] = res[:, s, :s + 1, :s + 1]
    return out


def _plan_matrices(plan: RotationPlan, d: int, adjoint: bool) -> np.ndarray:
    """The binary-form matrices of the plan's rotations (``G^H`` for the adjoint) up to
    degree d, cached on the plan per degree.

    While the kernels take their NumPy paths (:func:`flexhinf._jit.numpy_paths_active`)
    all at once by :func:`rotation_matrices` (bit-identical to the per-rotation NumPy
    path; one call instead of one per rotation), otherwise one kernel call per rotation
    (compiled: its own recurrence, whose rounding differs)."""
    key = (adjoint, d)
    hit = plan._smats.get(key)
    if hit is None:
        Gs = np.array([G.conj().T if adjoint else G for _, G in plan.rotations],
                      dtype=complex).reshape(-1, 2, 2)
        if numpy_paths_active() and d <= 16:
            hit = rotation_matrices(Gs, d)
        else:
            hit = np.zeros((Gs.shape[0], d + 1, d + 1, d + 1), dtype=complex)
            for k in range(Gs.shape[0]):
                K.binary_form_matrices(complex(Gs[k, 0, 0]), complex(Gs[k, 0, 1]),
                                       complex(Gs[k, 1, 0]), complex(Gs[k, 1, 1]), d,
                                       hit[k])
        plan._smats[key] = hit
    return hit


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
    smats = _plan_matrices(plan, d, adjoint)
    if not adjoint:
        for k, (r, _) in enumerate(plan.rotations):
            _apply_rotation(work, n, d, r, smats[k])
        _apply_diag(work, n, d, plan.diag)
    else:
        _apply_diag(work, n, d, plan.diag.conj())
        for k in range(len(plan.rotations) - 1, -1, -1):
            _apply_rotation(work, n, d, plan.rotations[k][0], smats[k])
    return work.reshape(shp)


def plan_matrix(plan: RotationPlan) -> np.ndarray:
    """Reassemble Z from its plan (for checks and the degree-1 shortcut)."""
    Z = np.diag(plan.diag).astype(complex)
    for r, G in reversed(plan.rotations):
        Z[r:r + 2, :] = G @ Z[r:r + 2, :]
    return Z
