"""Conversion between :class:`~flexhinf.series.Series` and SymPy expressions.

:func:`taylor_from_sympy` evaluates a SymPy expression tree directly in truncated-series
arithmetic (no symbolic differentiation, no ``sympy.series``): every symbol becomes a
first-degree series, every node an operation on series.  This gives all Taylor
coefficients of, e.g., ``f(x, u, w)`` in one pass.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp

from . import jets
from .monomials import exponents
from .series import Series

#: SymPy function classes evaluated on series, by name of the jet rule
FUNCTIONS: dict[type, str] = {
    sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.exp: "exp", sp.log: "log",
    sp.sinh: "sinh", sp.cosh: "cosh", sp.tanh: "tanh", sp.atan: "atan", sp.asin: "asin",
    sp.acos: "acos", sp.atanh: "atanh", sp.asinh: "asinh",
}


class UnsupportedExpressionError(ValueError):
    """A node of the expression cannot be evaluated on power series."""


def _as_sympy(e: object) -> sp.Basic:
    """SymPy objects as given, real Python numbers exactly; strings are refused (turning a
    string into an expression is the job of ``flexhinf.hji.spec.parse_expression``: never
    ``sympify``, which evaluates Python)."""
    if isinstance(e, sp.Basic):
        return e
    if isinstance(e, int) and not isinstance(e, bool):
        return sp.Integer(e)
    if isinstance(e, float):
        return sp.Float(repr(e), 17)
    raise UnsupportedExpressionError(
        f"expected a SymPy expression or a real number, got {type(e).__name__} {e!r:.60}"
        + ("; parse strings with flexhinf.hji.spec.parse_expression" if isinstance(e, str)
           else ""))


def _evaluate(expr: sp.Expr, env: Mapping[sp.Symbol, Series], nvars: int, order: int,
              memo: dict) -> Series | float:
    hit = memo.get(expr)
    if hit is not None:
        return hit
    res: Series | float
    if expr.is_Symbol:
        if expr not in env:
            raise UnsupportedExpressionError(f"unknown symbol {expr}")
        res = env[expr]
    elif expr.is_Number or expr in (sp.pi, sp.E) or expr.is_NumberSymbol:
        val = complex(sp.N(expr, 17))
        if val.imag != 0:
            raise UnsupportedExpressionError(f"complex constant {expr}")
        res = float(val.real)
    elif expr.is_Add:
        res = 0.0
        for arg in expr.args:
            res = res + _evaluate(arg, env, nvars, order, memo)
    elif expr.is_Mul:
        res = 1.0
        for arg in expr.args:
            v = _evaluate(arg, env, nvars, order, memo)
            res = v * res if isinstance(v, Series) else res * v
    elif expr.is_Pow:
        base, ex = expr.args
        b = _evaluate(base, env, nvars, order, memo)
        if ex.free_symbols:
            e = _evaluate(ex, env, nvars, order, memo)
            bs = b if isinstance(b, Series) else Series.constant(b, nvars, order)
            res = jets.exp(jets.log(bs) * e)
        else:
            r = float(ex)
            if not isinstance(b, Series):
                res = float(b) ** r
            elif r.is_integer() and r >= 0:
                res = b ** int(r)
            elif r.is_integer():
                res = jets.reciprocal(b) ** int(-r)
            else:
                res = jets.power(b, r)
    elif expr.func in FUNCTIONS:
        (arg,) = expr.args
        a = _evaluate(arg, env, nvars, order, memo)
        if isinstance(a, Series):
            res = jets.apply_function(FUNCTIONS[expr.func], a)
        else:
            res = float(expr.func(a))
    else:
        raise UnsupportedExpressionError(
            f"cannot expand {sp.srepr(expr.func) if hasattr(expr, 'func') else expr} "
            f"({expr}) as a power series; supported: + - * / **, "
            + ", ".join(sorted(FUNCTIONS.values())))
    memo[expr] = res
    return res


def taylor_from_sympy(exprs: sp.Expr | Sequence[sp.Expr], symbols: Sequence[sp.Symbol],
                      order: int, *, point: Sequence[float] | None = None,
                      linear_map: np.ndarray | None = None) -> Series:
    """Taylor series (to ``order``) of scalar or vector expressions in ``symbols``.

    The series variables ``y`` are the deviations ``symbols - point`` (default point 0), or,
    with ``linear_map`` M (len(symbols) x k), ``symbols = point + M y`` in k variables.

    Raises
    ------
    UnsupportedExpressionError
        For a node that is not one of the supported operations / functions.
    ArithmeticError
        If a function is not analytic at the expansion point (e.g. ``log(x)`` at 0).
    """
    syms = list(symbols)
    pt = np.zeros(len(syms)) if point is None else np.asarray(point, dtype=float)
    if linear_map is None:
        n = len(syms)
        env = {s: Series.variable(n, i, order, offset=float(pt[i])) for i, s in enumerate(syms)}
    else:
        M = np.asarray(linear_map, dtype=float)
        n = M.shape[1]
        lin = Series.linear(M, order, offset=pt)
        env = {s: lin[i] for i, s in enumerate(syms)}
    scalar = isinstance(exprs, sp.Basic)
    items = [exprs] if scalar else list(exprs)
    memo: dict = {}
    out = []
    for e in items:
        v = _evaluate(_as_sympy(e), env, n, order, memo)
        out.append(v if isinstance(v, Series) else Series.constant(v, n, order))
    if scalar:
        return out[0]
    if not out:
        return Series.zeros(n, order, (0,))
    return Series.stack(out)


def series_to_sympy(s: Series, symbols: Sequence[sp.Symbol]) -> sp.Expr | sp.Matrix:
    """SymPy polynomial(s) of a series (floats as coefficients)."""
    syms = list(symbols)
    if len(syms) != s.nvars:
        raise ValueError(f"need {s.nvars} symbols, got {len(syms)}")
    flat = int(np.prod(s.shape)) if s.shape else 1
    polys = [sp.Integer(0)] * flat
    for d, b in enumerate(s.blocks):
        if b is None:
            continue
        E = exponents(s.nvars, d)
        C = np.asarray(b).reshape(b.shape[0], flat)
        for t in range(E.shape[0]):
            mono = sp.Mul(*[syms[i] ** int(E[t, i]) for i in range(s.nvars) if E[t, i]])
            for j in range(flat):
                c = C[t, j]
                if c != 0:
                    polys[j] += sp.Float(float(np.real(c)), 17) * mono
    if not s.shape:
        return polys[0]
    return sp.Matrix(np.array(polys, dtype=object).reshape(s.shape).tolist())


def series_from_sympy(expr: sp.Expr | Sequence[sp.Expr], symbols: Sequence[sp.Symbol],
                      order: int) -> Series:
    """Alias of :func:`taylor_from_sympy` (exact for polynomials of degree <= order)."""
    return taylor_from_sympy(expr, symbols, order)
