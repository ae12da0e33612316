"""Small dense decompositions with a NumPy path, so that small problems need no SciPy.

Importing :mod:`scipy.linalg` costs about 0.3 s of CPU (its array-API layer imports
``numpy.testing`` and more), more than a small HJI solve.  NumPy has no Schur
decomposition, but for the small, diagonalisable matrices of most problems one is obtained
from the eigenvectors: with ``A V = V diag(w)`` and ``V = Q R`` (Householder QR, Q unitary
to machine precision), ``T = Q^H A Q = R diag(w) R^-1`` is upper triangular.  Each NumPy
result here is *verified* (the part that must vanish is measured against ``||A||``) and
the SciPy (LAPACK) routine is used instead when the check fails -- a defective or nearly
defective matrix, ill-conditioned eigenvectors -- or the matrix is larger than
:data:`NUMPY_MAX_ORDER`.  Results agree with SciPy's to rounding up to a unitary change of
basis (the order of the eigenvalues may differ), which the callers do not depend on.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: largest order of a matrix that takes the NumPy path
NUMPY_MAX_ORDER = 64
#: relative size (to ||A||_F) of the part a NumPy result must leave below which it is used
RTOL = 1e-12


def _fro(A: NDArray[np.float64]) -> float:
    return float(np.linalg.norm(A)) if A.size else 0.0


def balance(A: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Diagonal balancing ``B = D^-1 A D`` by powers of 2 (Parlett-Reinsch, no permutation).

    Returns ``(B, d)`` with ``D = diag(d)``: the rows and columns of A brought to similar
    norms, as LAPACK ``xGEBAL`` with job 'S' (``scipy.linalg.matrix_balance(A,
    permute=False)``) does, up to the choice of the scaling; exact in floating point.
    """
    B = np.array(A, dtype=float, copy=True)
    n = B.shape[0]
    d = np.ones(n)
    for _ in range(100):
        done = True
        for i in range(n):
            c = float(np.linalg.norm(np.delete(B[:, i], i)))
            r = float(np.linalg.norm(np.delete(B[i, :], i)))
            if c == 0.0 or r == 0.0:
                continue
            s, f = c + r, 1.0
            while c < r / 2:
                c, r, f = c * 2, r / 2, f * 2
            while c >= r * 2:
                c, r, f = c / 2, r * 2, f / 2
            if c + r < 0.95 * s:
                done = False
                d[i] *= f
                B[:, i] *= f
                B[i, :] /= f
        if done:
            break
    return B, d


def schur_complex(A: ArrayLike) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """Complex Schur form ``A = Z T Z^H`` (T upper triangular, Z unitary) of a square matrix.

    As ``scipy.linalg.schur(A, output="complex")``, computed from the eigenvectors in NumPy
    when that is verified (see the module docstring), else by SciPy.
    """
    A = np.asarray(A)
    n = A.shape[0]
    if 0 < n <= NUMPY_MAX_ORDER and np.all(np.isfinite(A)):
        w, V = np.linalg.eig(A)
        Z, _ = np.linalg.qr(V.astype(complex))
        T = Z.conj().T @ A @ Z
        if _fro(np.tril(T, -1)) <= RTOL * max(_fro(A), 1e-300) * n:
            return np.triu(T), Z
    import scipy.linalg as sla

    return sla.schur(A.astype(complex), output="complex")


def eig_left_right(A: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.complex128],
                                                    NDArray[np.complex128]]:
    """Eigenvalues with left and right eigenvectors (unit columns): ``A VR = VR diag(w)``,
    ``VL^H A = diag(w) VL^H`` -- as ``scipy.linalg.eig(A, left=True, right=True)``.

    NumPy path: the right eigenvectors of A and of A^H, paired by nearest eigenvalue and
    verified (``||A^H VL - VL diag(conj w)||`` small), else SciPy.
    """
    A = np.asarray(A)
    n = A.shape[0]
    if 0 < n <= NUMPY_MAX_ORDER and np.all(np.isfinite(A)):
        w, VR = np.linalg.eig(A)
        mu, W = np.linalg.eig(A.conj().T)
        free = np.ones(n, dtype=bool)
        perm = np.empty(n, dtype=np.int64)
        target = np.conj(mu)
        for k in range(n):
            dist = np.where(free, np.abs(target - w[k]), np.inf)
            j = int(np.argmin(dist))
            perm[k], free[j] = j, False
        VL = W[:, perm]
        scale = max(_fro(A), 1e-300) * n
        if (_fro(A.conj().T @ VL - VL * np.conj(w)[None, :]) <= RTOL * scale
                and _fro(A @ VR - VR * w[None, :]) <= RTOL * scale):
            return w, VL, VR
    import scipy.linalg as sla

    return sla.eig(A, left=True, right=True)


def stable_subspace(H: NDArray[np.float64]) \
        -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """Basis U of the invariant subspace of the real matrix H for its eigenvalues with
    negative real part, and all eigenvalues of H.

    H is balanced (:func:`balance`) first; ``U = D Z`` with Z an orthonormal basis of the
    subspace of the balanced matrix (as the leading columns of
    ``scipy.linalg.schur(Hb, output="real", sort="lhp")``).  NumPy path: the stable
    eigenvectors, a real orthonormal basis of their (conjugation-closed) span and a check
    of its invariance; else SciPy's ordered real Schur form.
    """
    H = np.asarray(H, dtype=float)
    N = H.shape[0]
    Hb, d = balance(H)
    if 0 < N <= 2 * NUMPY_MAX_ORDER and np.all(np.isfinite(Hb)):
        w, V = np.linalg.eig(Hb)
        st = w.real < 0
        k = int(np.count_nonzero(st))
        if k == 0:
            return np.zeros((N, 0)), w
        Q, _ = np.linalg.qr(V[:, st])
        M = np.hstack([Q.real, Q.imag])
        Ur, s, _ = np.linalg.svd(M, full_matrices=False)
        Z = Ur[:, :k]
        closed = s.size <= k or s[k] <= 1e-8 * s[0]
        if closed and _fro(Hb @ Z - Z @ (Z.T @ Hb @ Z)) <= RTOL * max(_fro(Hb), 1e-300) * N:
            return d[:, None] * Z, w
    import scipy.linalg as sla

    Hb, (scale, _perm) = sla.matrix_balance(H, permute=False, separate=True)
    T, Z, sdim = sla.schur(Hb, output="real", sort="lhp")
    return scale[:, None] * Z[:, :sdim], np.linalg.eigvals(T)
