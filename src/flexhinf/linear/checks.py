"""Structural tests and shape checks shared by the linear layer and the packages above it.

Public (issue 14): :mod:`flexhinf.hji` and :mod:`flexhinf.linear.detectability` use the
stabilisability and imaginary-axis tests; the shape helpers build on
:func:`flexhinf.validation.check_matrix` and name both matrices in their messages.

- :func:`check_stabilizable`: PBH test, no uncontrollable eigenvalue with Re >= 0.
- :func:`check_no_imaginary_unobservable`: PBH test, no unobservable eigenvalue on the
  imaginary axis (the condition under which (3.7) can have a stabilising solution).
- ``square``, ``rows_match``, ``cols_match``: the shape checks of a state-space quadruple
  (:func:`flexhinf.validation.check_square`, :func:`~flexhinf.validation.check_rows`,
  :func:`~flexhinf.validation.check_cols` under short names); :func:`scale_tol`: a
  tolerance scaled to the matrices.

Invariant zeros and the rank test (5.7) are in :mod:`flexhinf.linear.detectability`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..exceptions import NotDetectableError, NotStabilizableError
from ..validation import check_cols, check_rows, check_square
from .dense import eig_left_right

__all__ = ["check_no_imaginary_unobservable", "check_stabilizable", "cols_match", "rows_match",
           "scale_tol", "square"]


# shape helpers: generic, so they live in flexhinf.validation; the short names are kept for
# the linear modules
square = check_square
rows_match = check_rows
cols_match = check_cols


def scale_tol(*mats: NDArray[np.float64], rtol: float = 1e-9) -> float:
    """An absolute tolerance ``rtol * max(1, max |entry|)`` over the given matrices."""
    s = 1.0
    for m in mats:
        if m.size:
            s = max(s, float(np.max(np.abs(m))))
    return rtol * s


def _eigen_tests(A: NDArray[np.float64], M: NDArray[np.float64], select, *, left: bool,
                 rtol: float):
    """Eigenvalues selected by ``select`` whose (left / right) eigenspace is annihilated by M.

    PBH in eigenvector form: ``lambda`` is uncontrollable from B iff some left eigenvector
    w has ``w^* B = 0`` (unobservable from C iff some right eigenvector v has ``C v = 0``).
    Scale-free for stiff modal systems (unlike an SVD of ``[A - lambda I, B]``).
    """
    lam, VL, VR = eig_left_right(A)
    V = VL if left else VR
    out = []
    done = np.zeros(lam.size, dtype=bool)
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    mnorm = max(1e-300, float(np.linalg.norm(M)))
    for k, lm in enumerate(lam):
        if done[k] or not select(lm):
            continue
        grp = np.abs(lam - lm) <= 1e-8 * scale
        done |= grp
        Vk = V[:, grp]
        Vk = Vk / np.linalg.norm(Vk, axis=0)
        # orthonormal basis of the numerical eigenspace: a defective eigenvalue (Jordan
        # block, e.g. a double integrator) returns nearly parallel eigenvectors whose span
        # is only g-dimensional (g = geometric multiplicity)
        U, s_v, _ = np.linalg.svd(Vk, full_matrices=False)
        need = int(np.count_nonzero(s_v > 1e-6 * s_v[0]))
        Q = U[:, :need]
        P = (Q.conj().T @ M) if left else (M @ Q)
        sv = np.linalg.svd(np.atleast_2d(P), compute_uv=False)
        smin = float(sv[need - 1]) if sv.size >= need else 0.0
        if smin <= rtol * mnorm:
            out.append((complex(lm), smin / mnorm))
    return out


def check_stabilizable(A: NDArray[np.float64], B: NDArray[np.float64], *,
                       names: tuple[str, str] = ("A", "B"),
                       rtol: float = 1e-10) -> None:
    """PBH test: no eigenvalue with Re lambda >= 0 is uncontrollable from B.

    Raises
    ------
    NotStabilizableError
        Naming the first uncontrollable eigenvalue in the closed right half-plane.
    """
    if A.shape[0] == 0:
        return
    tol_re = scale_tol(A, rtol=1e-12)
    bad = _eigen_tests(A, B, lambda lm: lm.real >= -tol_re, left=True, rtol=rtol)
    if bad:
        lm, r = bad[0]
        raise NotStabilizableError(
            f"({names[0]}, {names[1]}) is not stabilizable: the eigenvalue {lm:.6g} of "
            f"{names[0]} (Re >= 0) is uncontrollable from {names[1]} (|w* {names[1]}| / "
            f"|{names[1]}| = {r:.3g} for its left eigenvector w)")


def check_no_imaginary_unobservable(A: NDArray[np.float64], C: NDArray[np.float64], *,
                                    names: tuple[str, str] = ("A", "C"),
                                    rtol: float = 1e-10) -> None:
    """PBH test: no eigenvalue of A on the imaginary axis is unobservable from C.

    Raises
    ------
    NotDetectableError
        Naming the offending frequency omega (lambda = j omega).
    """
    if A.shape[0] == 0:
        return
    lam = np.linalg.eigvals(A)
    tol_re = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
    bad = _eigen_tests(A, C, lambda lm: abs(lm.real) <= tol_re, left=False, rtol=rtol)
    if bad:
        lm, _ = bad[0]
        raise NotDetectableError(
            f"({names[1]}, {names[0]}) has an unobservable mode on the imaginary axis at "
            f"omega = {abs(lm.imag):.6g} rad/s (eigenvalue {lm:.6g} of {names[0]}); "
            f"the H-infinity Riccati equation has no stabilising solution for any gamma")
