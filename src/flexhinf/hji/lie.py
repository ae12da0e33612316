r"""Homogeneous Lie-derivative equations ``grad V(x) . F x = R(x)`` (thesis (3.13)).

For a homogeneous polynomial V of degree d, the operator ``L V = grad V . F x`` maps degree-d
polynomials to degree-d polynomials; its eigenvalues are the sums
``lambda_beta = sum_i beta_i lambda_i(F)`` over multi-indices |beta| = d.

With the complex Schur form ``F = Z T Z^H`` (T upper triangular) and ``x = Z y``, the
equation becomes ``grad W(y) . T y = R(Z y)`` for ``W(y) = V(Z y)``.  On the monomial
``y^alpha`` the operator gives ``lambda_alpha y^alpha`` plus terms
``alpha_i T_ij y^(alpha - e_i + e_j)`` with ``i < j`` -- monomials that come *later* in the
lex-descending order -- so the coefficient equations are triangular:

    lambda_beta c_beta + sum_{i<j, beta_j>=1} (beta_i + 1) T_ij c_(beta + e_i - e_j) = r_beta

and are solved in one forward sweep (:func:`flexhinf.series._kernels.lie_triangular_solve`).
The change of variables uses :mod:`flexhinf.series.linsub` (plane rotations), so no
``N_d x N_d`` matrix is ever formed.  The smallest ``|lambda_beta|`` (the resonance
margin) is returned; :class:`~flexhinf.exceptions.ResonanceError` is raised when it is
numerically zero.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ResonanceError
from ..linear.dense import schur_complex
from ..series import _kernels as K
from ..series.linsub import givens_plan, substitute
from ..series.monomials import count, exponents, float_exponents, term_table
from ..validation import as_float_array


class LieSolver:
    """Solver of ``grad V . F x = R`` on homogeneous blocks for a fixed matrix F.

    Parameters
    ----------
    F
        Square real matrix (the closed-loop matrix F_* of (3.10)).
    resonance_rtol
        ``ResonanceError`` when ``min |lambda_beta| <= resonance_rtol * d * max|lambda_i|``.
    """

    def __init__(self, F: NDArray[np.float64], *, resonance_rtol: float = 1e-9):
        F = as_float_array("F", F)
        self.n = F.shape[0]
        T, Z = schur_complex(F)
        self.T = np.ascontiguousarray(T)
        self.Z = Z
        self.eigs = np.diag(T).copy()
        self.plan = givens_plan(Z)
        self.resonance_rtol = float(resonance_rtol)
        self.scale = float(max(np.max(np.abs(self.eigs)), 1e-300))
        self.margins: dict[int, float] = {}

    def margin(self, d: int) -> float:
        """min over |beta| = d of |sum beta_i lambda_i| (computed by enumeration)."""
        if d in self.margins:
            return self.margins[d]
        e = float_exponents(self.n, d)
        # two real products (e @ complex eigs would first copy e to complex)
        lam = e @ self.eigs.real + 1j * (e @ self.eigs.imag)
        m = float(np.min(np.abs(lam)))
        self.margins[d] = m
        return m

    def check(self, d: int) -> float:
        """Raise ResonanceError if degree d is (numerically) resonant; return the margin."""
        m = self.margin(d)
        thr = self.resonance_rtol * d * self.scale
        if not m > thr:
            e = exponents(self.n, d).astype(float)
            k = int(np.argmin(np.abs(e @ self.eigs)))
            beta = exponents(self.n, d)[k].tolist()
            raise ResonanceError(
                f"the degree-{d} homogeneous equation (3.13) is resonant: the sum of "
                f"eigenvalues of F_* with multiplicities {beta} is {e[k] @ self.eigs:.3e} "
                f"(|.| = {m:.3e} <= {thr:.3e}); eigenvalues of F_*: "
                f"{np.array2string(self.eigs, precision=4)}")
        return m

    def solve(self, rhs: NDArray[np.float64], d: int) -> tuple[NDArray[np.float64], float]:
        """V (degree-d block, real) with ``grad V . F x = rhs``; returns (V, max |imag part|).

        The imaginary part left by the complex transformation is a round-off diagnostic.
        """
        self.check(d)
        n = self.n
        if rhs.shape != (count(n, d),):
            raise ValueError(f"rhs: expected shape ({count(n, d)},), got {rhs.shape}")
        Rt = substitute(rhs, n, d, self.plan)
        out = np.zeros(Rt.shape[0], dtype=complex)
        K.lie_triangular_solve(exponents(n, d), term_table(n, d), self.T, Rt, out)
        V = substitute(out, n, d, self.plan, adjoint=True)
        imag = float(np.max(np.abs(V.imag), initial=0.0))
        return np.ascontiguousarray(V.real), imag
