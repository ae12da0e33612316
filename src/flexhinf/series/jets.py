r"""Elementary functions and linear algebra on truncated power series ("jets").

A smooth function g of a series a = a0 + h (h without constant term) is evaluated as
``g(a) = sum_k c_k h^k`` truncated at the series order, where ``c_k = g^(k)(a0) / k!`` are
univariate Taylor coefficients computed by the usual recurrences (Horner scheme: ``order``
series products).  Component-wise for vector/matrix series.

:func:`solve` solves ``A(x) X(x) = b(x)`` for a matrix series ``A`` with invertible
constant term by the fixed point ``X <- A0^-1 (b - (A - A0) X)``, which gains one degree
per sweep and is exact after ``order`` sweeps (no symbolic inverse is ever formed).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .series import Series


# --------------------------------------------------------- univariate coefficient rules
def _factorials(D: int) -> np.ndarray:
    return np.array([math.factorial(k) for k in range(D + 1)], dtype=float)


def _bshape(a0: np.ndarray, D: int) -> tuple[int, ...]:
    return (D + 1,) + a0.shape


def _uni_pow(w: np.ndarray, r: float) -> np.ndarray:
    """Univariate series w(t)^r (w[0] != 0) by J.C.P. Miller's recurrence."""
    D = w.shape[0] - 1
    y = np.zeros_like(w, dtype=np.result_type(w.dtype, float))
    w0 = w[0]
    y[0] = np.power(w0, r)
    for k in range(1, D + 1):
        acc = np.zeros_like(y[0])
        for j in range(1, k + 1):
            acc = acc + ((r + 1.0) * j - k) * w[j] * y[k - j]
        y[k] = acc / (k * w0)
    return y


def _uni_div(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Univariate series num(t) / den(t)."""
    D = num.shape[0] - 1
    q = np.zeros(np.broadcast_shapes(num.shape, den.shape), dtype=float)
    for k in range(D + 1):
        acc = num[k].copy() if np.ndim(num[k]) else np.asarray(num[k], dtype=float)
        for j in range(1, k + 1):
            acc = acc - den[j] * q[k - j]
        q[k] = acc / den[0]
    return q


def _uni_integrate(c0: np.ndarray, deriv: np.ndarray) -> np.ndarray:
    """Coefficients of g with g(a0) = c0 and g' = deriv (univariate)."""
    D = deriv.shape[0]
    out = np.zeros((D + 1,) + np.shape(c0))
    out[0] = c0
    for k in range(D):
        out[k + 1] = deriv[k] / (k + 1)
    return out


def _poly_in_t(a0: np.ndarray, D: int, coeffs: list) -> np.ndarray:
    """Univariate series of a polynomial in (a0 + t): coeffs[j] multiplies (a0 + t)^j."""
    out = np.zeros(_bshape(a0, D))
    # (a0 + t)^j = sum_k C(j, k) a0^(j-k) t^k
    for j, cj in enumerate(coeffs):
        for k in range(min(j, D) + 1):
            out[k] = out[k] + cj * math.comb(j, k) * np.power(a0, j - k)
    return out


def taylor_coefficients(name: str, a0: ArrayLike, D: int, *, exponent: float | None = None
                        ) -> np.ndarray:
    """c_k = g^(k)(a0) / k!, k = 0..D, for the elementary function ``name``.

    ``name`` is one of exp, log, sin, cos, tan, sinh, cosh, tanh, atan, asin, acos, atanh,
    asinh, sqrt, pow (with ``exponent``), reciprocal.

    Raises
    ------
    ArithmeticError
        When the function is not analytic at a0 (log / sqrt / pow of a non-positive
        number, reciprocal of 0, asin / acos / atanh outside the open unit interval).
    """
    a0 = np.asarray(a0, dtype=float)
    fact = _factorials(D).reshape((-1,) + (1,) * a0.ndim)
    k = np.arange(D + 1).reshape((-1,) + (1,) * a0.ndim)
    if name == "exp":
        return np.exp(a0) / fact * np.ones(_bshape(a0, D))
    if name in ("sin", "cos", "sinh", "cosh"):
        s, c = (np.sin(a0), np.cos(a0)) if name in ("sin", "cos") else (np.sinh(a0),
                                                                        np.cosh(a0))
        out = np.zeros(_bshape(a0, D))
        for j in range(D + 1):
            if name == "sin":
                v = [s, c, -s, -c][j % 4]
            elif name == "cos":
                v = [c, -s, -c, s][j % 4]
            elif name == "sinh":
                v = [s, c][j % 2]
            else:
                v = [c, s][j % 2]
            out[j] = v / math.factorial(j)
        return out
    if name == "log":
        if np.any(a0 <= 0):
            raise ArithmeticError(f"log is not analytic at {a0.tolist()} (needs a positive "
                                  f"value at the expansion point)")
        out = np.zeros(_bshape(a0, D))
        out[0] = np.log(a0)
        for j in range(1, D + 1):
            out[j] = (-1.0) ** (j + 1) / (j * a0**j)
        return out
    if name in ("sqrt", "pow", "reciprocal"):
        r = {"sqrt": 0.5, "reciprocal": -1.0}.get(name, exponent)
        if r is None:
            raise ValueError("pow needs an exponent")
        if float(r).is_integer() and r >= 0:
            out = np.zeros(_bshape(a0, D))
            for j in range(min(int(r), D) + 1):
                out[j] = math.comb(int(r), j) * a0 ** (int(r) - j)
            return out
        if float(r).is_integer():
            if np.any(a0 == 0):
                raise ArithmeticError("division by a series that vanishes at the expansion "
                                      "point (reciprocal / negative power of 0)")
        elif np.any(a0 <= 0):
            raise ArithmeticError(f"non-integer power {r} is not analytic at "
                                  f"{a0.tolist()} (needs a positive value)")
        out = np.zeros(_bshape(a0, D))
        binom = 1.0
        for j in range(D + 1):
            out[j] = binom * np.power(a0, r - j)
            binom = binom * (r - j) / (j + 1)
        return out
    if name in ("tan", "tanh"):
        sgn = 1.0 if name == "tan" else -1.0
        y = np.zeros(_bshape(a0, D))
        y[0] = np.tan(a0) if name == "tan" else np.tanh(a0)
        for j in range(D):
            conv = np.zeros_like(y[0])
            for i in range(j + 1):
                conv = conv + y[i] * y[j - i]
            y[j + 1] = ((1.0 if j == 0 else 0.0) + sgn * conv) / (j + 1)
        return y
    if name in ("atan", "atanh"):
        if name == "atanh" and np.any(np.abs(a0) >= 1):
            raise ArithmeticError(f"atanh is not analytic at {a0.tolist()}")
        sgn = 1.0 if name == "atan" else -1.0
        den = _poly_in_t(a0, D, [1.0, 0.0, sgn])  # 1 +- (a0 + t)^2
        num = np.zeros(_bshape(a0, D))
        num[0] = 1.0
        d = _uni_div(num, den)
        c0 = np.arctan(a0) if name == "atan" else np.arctanh(a0)
        return _uni_integrate(c0, d[:D])
    if name in ("asin", "acos", "asinh"):
        if name != "asinh" and np.any(np.abs(a0) >= 1):
            raise ArithmeticError(f"{name} is not analytic at {a0.tolist()}")
        sgn = -1.0 if name != "asinh" else 1.0
        w = _poly_in_t(a0, D, [1.0, 0.0, sgn])  # 1 -+ (a0 + t)^2
        d = _uni_pow(w, -0.5)
        if name == "asin":
            return _uni_integrate(np.arcsin(a0), d[:D])
        if name == "asinh":
            return _uni_integrate(np.arcsinh(a0), d[:D])
        return _uni_integrate(np.arccos(a0), -d[:D])
    del k
    raise ValueError(f"unknown elementary function {name!r}")


# ------------------------------------------------------------------ series functions
def apply_function(name: str, a: Series, *, exponent: float | None = None) -> Series:
    """g(a) for the elementary function ``name`` (see :func:`taylor_coefficients`)."""
    D = a.order
    a0 = np.real_if_close(a.constant_term())
    c = taylor_coefficients(name, a0, D, exponent=exponent)
    h = a.copy()
    h.blocks[0] = None
    result = Series.constant(c[D], a.nvars, D)
    for k in range(D - 1, -1, -1):
        result = result * h + c[k]
    return result


def exp(a: Series) -> Series:
    """exp of a series."""
    return apply_function("exp", a)


def log(a: Series) -> Series:
    """log of a series (positive constant term)."""
    return apply_function("log", a)


def sin(a: Series) -> Series:
    """sin of a series."""
    return apply_function("sin", a)


def cos(a: Series) -> Series:
    """cos of a series."""
    return apply_function("cos", a)


def tan(a: Series) -> Series:
    """tan of a series."""
    return apply_function("tan", a)


def tanh(a: Series) -> Series:
    """tanh of a series."""
    return apply_function("tanh", a)


def atan(a: Series) -> Series:
    """atan of a series."""
    return apply_function("atan", a)


def sqrt(a: Series) -> Series:
    """sqrt of a series (positive constant term)."""
    return apply_function("sqrt", a)


def reciprocal(a: Series) -> Series:
    """1 / a (non-zero constant term)."""
    return apply_function("reciprocal", a)


def power(a: Series, r: float) -> Series:
    """a ** r for real r (positive constant term unless r is an integer)."""
    if float(r).is_integer() and r >= 0:
        return a ** int(r)
    return apply_function("pow", a, exponent=float(r))


# --------------------------------------------------------------------- linear algebra
def _left_apply(M: np.ndarray, s: Series) -> Series:
    """Constant matrix M (k, k) applied to the first component axis of s."""
    blocks = [None if b is None else np.einsum("ij,nj...->ni...", M, b) for b in s.blocks]
    return Series(s.nvars, s.order, blocks, shape=(M.shape[0],) + s.shape[1:],
                  dtype=np.result_type(M.dtype, s.dtype))


def solve(A: Series, b: Series) -> Series:
    """Solve A(x) X(x) = b(x) for matrix series A (k, k) and b (k,) or (k, j).

    Raises
    ------
    ArithmeticError
        If the constant term A(0) is singular.
    """
    if len(A.shape) != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be a square matrix series, got shape {A.shape}")
    if b.shape[:1] != A.shape[:1]:
        raise ValueError(f"b has shape {b.shape}, A has shape {A.shape}")
    order = min(A.order, b.order)
    A0 = np.real_if_close(A.constant_term())
    cond = np.linalg.cond(A0)
    if not np.isfinite(cond) or cond > 1e14:
        raise ArithmeticError(f"matrix series with singular constant term (cond {cond:.3g})")
    A0inv = np.linalg.inv(A0)
    A1 = A.truncate(order).copy()
    A1.blocks[0] = None
    bt = b.truncate(order)
    X = _left_apply(A0inv, bt)
    if A1.mindeg > order:
        return X
    sub = "ij,j->i" if len(b.shape) == 1 else "ij,jk->ik"
    for _ in range(order):
        X = _left_apply(A0inv, bt - A1.contract(X, sub))
    return X


def inverse(A: Series) -> Series:
    """Matrix inverse of a square matrix series."""
    k = A.shape[0]
    return solve(A, Series.constant(np.eye(k), A.nvars, A.order))
