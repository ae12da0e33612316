"""Plain-data polynomial maps ``(exponents, coefficients)`` and their fast evaluation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ShapeError
from ..validation import as_float_array
from . import _kernels as K


@dataclass(frozen=True, eq=False)
class PolyMap:
    """Polynomial map ``out_j(x) = sum_k coefficients[k, j] prod_i x_i ** exponents[k, i]``.

    Attributes
    ----------
    exponents : ndarray of int64, shape (K, n)
    coefficients : ndarray of float64, shape (K, p)
    names : tuple of str
        Names of the n input coordinates (may be empty).
    """

    exponents: NDArray[np.int64]
    coefficients: NDArray[np.float64]
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        e = np.ascontiguousarray(self.exponents, dtype=np.int64)
        c = np.ascontiguousarray(self.coefficients, dtype=np.float64)
        if c.ndim == 1:
            c = c[:, None].copy()
        if e.ndim != 2 or c.ndim != 2 or e.shape[0] != c.shape[0]:
            raise ShapeError(f"exponents (K, n) and coefficients (K, p) must have the same "
                             f"number of rows, got {e.shape} and {c.shape}")
        e.setflags(write=False)
        c.setflags(write=False)
        object.__setattr__(self, "exponents", e)
        object.__setattr__(self, "coefficients", c)

    @property
    def n_in(self) -> int:
        """Number of input coordinates."""
        return int(self.exponents.shape[1])

    @property
    def n_out(self) -> int:
        """Number of outputs."""
        return int(self.coefficients.shape[1])

    @property
    def degree(self) -> int:
        """Highest total degree."""
        return int(self.exponents.sum(axis=1).max()) if self.exponents.size else 0

    def batch(self, X: ArrayLike) -> NDArray[np.float64]:
        """Evaluate at points X (P, n) -> (P, p)."""
        Xa = np.ascontiguousarray(as_float_array("X", X))
        if Xa.ndim != 2 or Xa.shape[1] != self.n_in:
            raise ShapeError(f"X: expected shape (P, {self.n_in}), got {Xa.shape}")
        out = np.empty((Xa.shape[0], self.n_out))
        if self.exponents.shape[0] == 0:
            out[:] = 0.0
            return out
        K.eval_monomials(Xa, self.exponents, self.coefficients, out)
        return out

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        """Evaluate at one point x (n,) -> (p,)."""
        xa = as_float_array("x", x)
        if xa.shape != (self.n_in,):
            raise ShapeError(f"x: expected shape ({self.n_in},), got {xa.shape}")
        return self.batch(xa[None, :])[0]

    def truncated(self, degree: int) -> PolyMap:
        """The terms of total degree <= degree."""
        keep = self.exponents.sum(axis=1) <= degree
        return PolyMap(exponents=self.exponents[keep], coefficients=self.coefficients[keep],
                       names=self.names)

    def to_dict(self) -> dict:
        """JSON-ready: one list per output of ``{"exponents": [...], "coef": c}`` terms."""
        out = []
        for j in range(self.n_out):
            terms = [{"exponents": [int(v) for v in self.exponents[k]],
                      "coef": float(self.coefficients[k, j])}
                     for k in range(self.exponents.shape[0]) if self.coefficients[k, j] != 0]
            out.append(terms)
        return {"names": list(self.names), "channels": out}
