r"""System specs for the HJI solver: safe expression parsing, TOML specs, Kronecker files.

**Expressions are never evaluated as Python.**  ``sympy.sympify`` and ``parse_expr`` call
``eval``; here each expression is parsed with :func:`ast.parse` and the syntax tree is checked
against a whitelist *before* anything is built: numbers, the declared symbols, the constant
``pi``, the operators ``+ - * / **`` (binary and unary), parentheses, and calls of the
functions in :data:`FUNCTIONS` with one positional argument.  Anything else (attributes,
subscripts, other calls, keywords, lambdas, comparisons, strings, dunder names, ...) is
rejected with a :class:`~flexhinf.exceptions.SpecError` naming the offending piece and its
column.  The SymPy expression is then assembled node by node from that tree.

TOML spec (thesis 4.5 example)::

    states = ["x"]
    controls = ["u"]
    disturbances = ["w"]          # may be empty: HJB
    f = ["u + atan(x)*w"]         # one per state
    h = ["x"]                     # penalised output, states only
    control_weight = 1.0          # optional: R = diag(...) in u'Ru

    [measurement]                 # optional: measured outputs y = h2(x) + k21 w, read by
    outputs = ["y"]               # read_measurement (flexhinf hji --measure), ignored by
    h2 = ["x"]                    # the state-feedback problem; see
    k21 = [[0, 1]]                # flexhinf.hji.measurement

Kronecker file (``.mat`` via :mod:`flexhinf.matv5`, or ``.npz``): ``A`` (n, n),
``F2`` (n, n^2), ``F3`` (n, n^3), ..., ``B`` (n, m), ``Q`` (n, n), ``R`` (m, m); optional
``K`` (n, r) disturbance input (an extension of the MATLAB format).

**Files are data.**  Before anything is allocated, the size of the file and the declared
shape and type of every array are read from the headers (the ``numpy.lib.format`` header
of each ``.npy`` member of an ``.npz`` zip, :func:`flexhinf.matv5.list_variables` for
``.mat``) and
checked against the caps of :mod:`flexhinf.hji.spec_files`; ``.npz`` members
are never unpickled; text specs must be UTF-8 and at most ``MAX_SPEC_BYTES`` long.
See ``docs/security.md``.
"""

from __future__ import annotations

import ast
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._lazy import DeferredNames, deferred_module
from ..exceptions import ArgumentError, ProblemTooLargeError, SpecError
from ..series import Series
from .kron_spec import LoadedSpec, SpecConvention, load_kronecker_file, problem_from_arrays
from .problem import HJIProblem, split_joint
from .spec_files import MAX_SPEC_BYTES, read_toml

if TYPE_CHECKING:
    import sympy as sp

    from .measurement import Measurement
else:
    #: SymPy, imported on first use: a .mat / .npz spec (Kronecker arrays) never needs it
    sp = deferred_module("sympy")
#: functions allowed in spec expressions (all unary): name -> the SymPy function
FUNCTIONS = DeferredNames("sympy", ("sin", "cos", "tan", "exp", "log", "sqrt", "atan", "asin",
                                    "acos", "sinh", "cosh", "tanh", "atanh", "asinh"))
CONSTANTS = DeferredNames("sympy", ("pi",))
MAX_EXPRESSION_LENGTH = 20_000
MAX_DEPTH = 200
MAX_CONSTANT_EXPONENT = 1000
#: longest run of nested parentheses / unary signs accepted before parsing (see MAX_DEPTH)
_SIGNS = re.compile(r"[-+~](?:\s*[-+~])*")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
TOML_KEYS = ("states", "controls", "disturbances", "f", "h", "control_weight", "name",
             "description", "measurement")


def _caret(text: str, col: int) -> str:
    return f"\n    {text}\n    {' ' * max(col, 0)}^"


def _reject(what: str, node: ast.AST, text: str, where: str) -> SpecError:
    col = getattr(node, "col_offset", 0)
    return SpecError(f"{where}: {what} is not allowed (column {col + 1}); allowed are "
                     f"numbers, the declared symbols, pi, + - * / ** and the functions "
                     f"{', '.join(sorted(FUNCTIONS))}" + _caret(text, col))


def parse_expression(text: object, symbols: Mapping[str, sp.Symbol], *,
                     where: str = "expression") -> sp.Expr:
    """Parse one spec expression safely (whitelisted syntax tree, no ``eval``).

    Raises
    ------
    SpecError
        Unparsable text (with the position), a disallowed construct (named), or an
        unknown symbol (named, with the declared ones).
    """
    if not isinstance(text, str):
        raise SpecError(f"{where}: expected a string expression, got {type(text).__name__}")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise SpecError(f"{where}: expression longer than {MAX_EXPRESSION_LENGTH} characters")
    if not text.strip():
        raise SpecError(f"{where}: empty expression")
    src = text.strip()
    _check_nesting(src, where)
    try:
        tree = ast.parse(src, mode="eval")
    except SyntaxError as exc:
        col = (exc.offset or 1) - 1
        raise SpecError(f"{where}: cannot parse {text!r}: {exc.msg} at column {col + 1}"
                        + _caret(src, col)) from None
    except (MemoryError, RecursionError):  # the parser's own stack limit
        raise SpecError(f"{where}: expression nested too deeply for the parser (at most "
                        f"{MAX_DEPTH} levels of parentheses, signs and function calls)") from None

    def build(node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise _reject(f"nesting deeper than {MAX_DEPTH} levels (parentheses, signs, "
                          f"powers and function calls; sums and products of any length "
                          f"count as one level)", node, src, where)
        if isinstance(node, ast.Expression):
            return build(node.body, depth + 1)
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise _reject(f"the literal {v!r} ({type(v).__name__})", node, src, where)
            if isinstance(v, float) and not math.isfinite(v):
                raise _reject(f"the non-finite number {v!r}", node, src, where)
            return sp.Integer(v) if isinstance(v, int) else sp.Float(repr(v), 17)
        if isinstance(node, ast.Name):
            name = node.id
            if name.startswith("__"):
                raise _reject(f"the dunder name {name!r}", node, src, where)
            if name in symbols:
                return symbols[name]
            if name in CONSTANTS:
                return CONSTANTS[name]
            if name in FUNCTIONS:
                raise _reject(f"the function {name!r} without arguments", node, src, where)
            raise SpecError(f"{where}: unknown symbol {name!r} (column {node.col_offset + 1});"
                            f" declared symbols are {', '.join(symbols) or '(none)'}"
                            + _caret(src, node.col_offset))
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -build(node.operand, depth + 1)
            if isinstance(node.op, ast.UAdd):
                return build(node.operand, depth + 1)
            raise _reject(f"the unary operator {type(node.op).__name__}", node, src, where)
        if isinstance(node, ast.BinOp):
            ops = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
            op = ops.get(type(node.op))
            if op is None:
                hint = " (use ** for powers)" if isinstance(node.op, ast.BitXor) else ""
                raise _reject(f"the operator {type(node.op).__name__}{hint}", node, src, where)
            if op in "+-*/":
                return chain(node, depth)
            a = build(node.left, depth + 1)
            b = build(node.right, depth + 1)
            if b.is_number:
                ev = complex(sp.N(b))
                if ev.imag != 0 or abs(ev.real) > MAX_CONSTANT_EXPONENT:
                    raise _reject(f"the constant exponent {b} (|exponent| must be <= "
                                  f"{MAX_CONSTANT_EXPONENT})", node, src, where)
                if a.is_number:
                    try:
                        val = float(sp.N(a)) ** ev.real
                    except (OverflowError, ZeroDivisionError, TypeError) as exc:
                        raise _reject(f"the constant power {a}**{b} ({exc})", node, src,
                                      where) from None
                    if isinstance(val, complex) or not math.isfinite(val):
                        raise _reject(f"the constant power {a}**{b}", node, src, where)
                    return sp.Float(val, 17)
            return sp.Pow(a, b)
        if isinstance(node, ast.Call):
            fn = node.func
            if isinstance(fn, ast.Attribute):
                raise _reject(f"a call of the attribute {fn.attr!r} (attribute access)", node,
                              src, where)
            if not isinstance(fn, ast.Name):
                raise _reject(f"a call of a {type(fn).__name__} expression", node, src, where)
            if fn.id not in FUNCTIONS:
                raise _reject(f"a call of {fn.id!r}", node, src, where)
            if node.keywords:
                raise _reject(f"keyword arguments in the call of {fn.id!r}", node, src, where)
            if len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
                raise _reject(f"{fn.id}() with {len(node.args)} arguments (exactly one "
                              f"positional argument)", node, src, where)
            return FUNCTIONS[fn.id](build(node.args[0], depth + 1))
        names = {ast.Attribute: "attribute access", ast.Subscript: "subscripting",
                 ast.Lambda: "a lambda", ast.Compare: "a comparison", ast.BoolOp:
                 "a boolean operator", ast.IfExp: "a conditional expression",
                 ast.JoinedStr: "an f-string", ast.List: "a list", ast.Tuple: "a tuple",
                 ast.Dict: "a dict", ast.Set: "a set", ast.ListComp: "a comprehension",
                 ast.GeneratorExp: "a generator", ast.NamedExpr: "an assignment",
                 ast.Starred: "unpacking", ast.Await: "await", ast.Yield: "yield"}
        what = names.get(type(node), f"the construct {type(node).__name__}")
        raise _reject(what, node, src, where)

    def chain(node: ast.BinOp, depth: int) -> sp.Expr:
        """A left-associated chain a + b - c ... (or a * b / c ...) as ONE level: walked
        iteratively, so that a flat sum of many terms is not mistaken for deep nesting."""
        additive = isinstance(node.op, ast.Add | ast.Sub)
        kinds = (ast.Add, ast.Sub) if additive else (ast.Mult, ast.Div)
        right: list[tuple[ast.BinOp, ast.AST]] = []
        cur: ast.AST = node
        while isinstance(cur, ast.BinOp) and isinstance(cur.op, kinds):
            right.append((cur, cur.right))
            cur = cur.left
        items = [build(cur, depth + 1)]
        for op_node, r in reversed(right):
            b = build(r, depth + 1)
            if isinstance(op_node.op, ast.Sub):
                b = -b
            elif isinstance(op_node.op, ast.Div):
                if b.is_number and b == 0:
                    raise _reject("division by the constant 0", op_node, src, where)
                b = sp.Pow(b, -1)
            items.append(b)
        return sp.Add(*items) if additive else sp.Mul(*items)

    return build(tree, 0)


def _check_nesting(src: str, where: str) -> None:
    """Reject nesting beyond :data:`MAX_DEPTH` before :func:`ast.parse` sees it (CPython's
    parser raises MemoryError / RecursionError on a few thousand levels)."""
    depth = worst = 0
    for ch in src:
        if ch in "([{":
            depth += 1
            worst = max(worst, depth)
        elif ch in ")]}":
            depth -= 1
    run = max((m.group().count("-") + m.group().count("+") + m.group().count("~")
               for m in _SIGNS.finditer(src)), default=0)
    if worst > MAX_DEPTH or run > MAX_DEPTH:
        what = (f"{worst} nested parentheses" if worst > MAX_DEPTH
                else f"a run of {run} consecutive signs")
        raise SpecError(f"{where}: {what}: nesting deeper than {MAX_DEPTH} levels is not "
                        f"allowed")


def _name_list(spec: Mapping, key: str, *, required: bool) -> list[str]:
    if key not in spec:
        if required:
            raise SpecError(f"spec: missing required key {key!r}")
        return []
    v = spec[key]
    if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
        raise SpecError(f"spec: {key!r} must be a list of names (strings), got {v!r}")
    for s in v:
        if not _NAME.match(s) or s.startswith("__"):
            raise SpecError(f"spec: {key!r}: {s!r} is not a valid name (letters, digits, "
                            f"underscore; not starting with a digit or '__')")
        if s in FUNCTIONS or s in CONSTANTS:
            raise SpecError(f"spec: {key!r}: {s!r} is reserved (function or constant name)")
    return list(v)


def _symbols(kind: str, values: Sequence[object]) -> list[sp.Symbol]:
    if isinstance(values, sp.MatrixBase):
        values = list(values)
    if isinstance(values, str | bytes) or not isinstance(values, Sequence):
        raise SpecError(f"spec: {kind} must be a sequence of SymPy symbols, got "
                        f"{type(values).__name__}")
    out = list(values)
    for i, v in enumerate(out):
        if not isinstance(v, sp.Symbol):
            raise SpecError(f"spec: {kind}[{i}] must be a SymPy Symbol, got "
                            f"{type(v).__name__} {v!r}")
    return out


def _as_expr(e: object, symbols: Mapping[str, sp.Symbol], where: str) -> sp.Expr:
    """A SymPy expression from ``e``: SymPy objects as given, real Python numbers exactly,
    strings only through :func:`parse_expression` (never ``sympify``, which calls ``eval``)."""
    if isinstance(e, sp.Basic):
        return e
    if isinstance(e, str):
        return parse_expression(e, symbols, where=where)
    if isinstance(e, bool) or not isinstance(e, int | float):
        raise SpecError(f"{where}: expected a SymPy expression, a number or an expression "
                        f"string, got {type(e).__name__}")
    if isinstance(e, float) and not math.isfinite(e):
        raise SpecError(f"{where}: the number {e!r} is not finite")
    return sp.Integer(e) if isinstance(e, int) else sp.Float(repr(e), 17)


def _weight_matrix(control_weight: object, m: int) -> np.ndarray:
    """R of ``u'Ru`` from a scalar, ``m`` values (diagonal) or an m x m SPD matrix."""
    allowed = (f"a positive finite number, a list of {m} positive finite numbers or a "
               f"symmetric positive definite {m} x {m} matrix")
    if control_weight is None:
        return np.eye(m)
    cw = control_weight
    if isinstance(cw, bool | str | bytes):
        raise SpecError(f"spec: control_weight must be {allowed}, got {cw!r}")
    try:
        arr = np.asarray(cw)
        ok_dtype = arr.dtype.kind in "iuf"
        if ok_dtype:
            arr = arr.astype(float)
    except (TypeError, ValueError, OverflowError):
        ok_dtype = False
    if not ok_dtype:
        raise SpecError(f"spec: control_weight must be {allowed}, got {cw!r}")
    if not np.all(np.isfinite(arr)):
        raise SpecError(f"spec: control_weight must be {allowed}; got non-finite {cw!r}")
    if arr.ndim == 0:
        Rm = float(arr) * np.eye(m)
    elif arr.ndim == 1:
        if arr.size != m:
            raise SpecError(f"spec: control_weight has {arr.size} value(s) but there are {m} "
                            f"control(s); it must be {allowed}")
        Rm = np.diag(arr)
    elif arr.shape == (m, m):
        Rm = arr
    else:
        raise SpecError(f"spec: control_weight has shape {arr.shape}; it must be {allowed}")
    scale = max(1.0, float(np.max(np.abs(Rm)))) if Rm.size else 1.0
    if Rm.size and (not np.allclose(Rm, Rm.T, rtol=0, atol=1e-12 * scale)
                    or np.linalg.eigvalsh(0.5 * (Rm + Rm.T))[0] <= 0):
        raise SpecError(f"spec: control_weight must be {allowed}, got {cw!r}")
    return 0.5 * (Rm + Rm.T)


def from_sympy(states: Sequence[sp.Symbol], controls: Sequence[sp.Symbol],
               disturbances: Sequence[sp.Symbol], f: Sequence[sp.Expr | str],
               h: Sequence[sp.Expr | str], *, control_weight: object = None,
               description: str = "") -> HJIProblem:
    """Problem from SymPy expressions ``f`` (one per state) and ``h`` (penalised output).

    The running cost is ``q = |h(x)|^2``; ``control_weight`` gives R = diag(...) (or a
    full symmetric matrix) in ``u'Ru``.  ``states``, ``controls`` and ``disturbances`` are
    SymPy symbols; the entries of ``f`` and ``h`` are SymPy expressions, real numbers, or
    strings, which go through the safe parser :func:`parse_expression` with the declared
    symbols (a string is **never** passed to ``sympy.sympify``, which evaluates Python).

    Raises
    ------
    SpecError
        Wrong number of entries or types, no state or no control, h depending on u / w,
        f(0) != 0 or h(0) != 0, an invalid control weight, or an expression that cannot be
        expanded as a power series at the origin.
    """
    xs = _symbols("states", states)
    us = _symbols("controls", controls)
    ws = _symbols("disturbances", disturbances)
    n, m, r = len(xs), len(us), len(ws)
    if n == 0:
        raise SpecError("spec: at least one state is required")
    if m == 0:
        raise SpecError("spec: 'controls' is empty; at least one control input is required "
                        "(the HJI / HJB synthesis designs the feedback u*)")
    byname = {str(s): s for s in xs + us + ws}
    seqs = []
    for key, seq in (("f", f), ("h", h)):
        if isinstance(seq, sp.MatrixBase):
            seq = list(seq)
        if isinstance(seq, str | bytes | sp.Basic) or not isinstance(seq, Sequence):
            raise SpecError(f"spec: {key!r} must be a list of expressions, got "
                            f"{type(seq).__name__}")
        seqs.append([_as_expr(e, byname, f"spec: {key}[{i}]") for i, e in enumerate(seq)])
    f, h = seqs
    if len(f) != n:
        raise SpecError(f"spec: 'f' must have one expression per state ({n}: "
                        f"{', '.join(map(str, xs))}), got {len(f)}")
    if len(h) == 0:
        raise SpecError("spec: 'h' (the penalised output) must have at least one expression")
    allsyms = set(xs) | set(us) | set(ws)
    for i, e in enumerate(f):
        extra = e.free_symbols - allsyms
        if extra:
            raise SpecError(f"spec: f[{i}] uses undeclared symbol(s) "
                            f"{', '.join(sorted(map(str, extra)))}")
    for i, e in enumerate(h):
        bad = e.free_symbols - set(xs)
        if bad:
            raise SpecError(f"spec: h[{i}] = {e} depends on {', '.join(sorted(map(str, bad)))};"
                            f" h must depend on the states only (u is penalised in z = [h; u])")
    Rm = _weight_matrix(control_weight, m)
    L = np.linalg.cholesky(Rm) if m else np.zeros((0, 0))
    Tu = np.linalg.inv(L.T) if m else np.zeros((0, 0))
    syms = xs + us + ws
    nz = n + m + r
    # variables of the series: x, u~, w ; u = Tu u~
    lin = np.eye(nz)
    if m:
        lin[n:n + m, n:n + m] = Tu

    def check_origin(exprs: list[sp.Expr], label: str, zero_syms: list[sp.Symbol]) -> None:
        sub = {s: 0 for s in zero_syms}
        bad = []
        for i, e in enumerate(exprs):
            try:
                v = complex(sp.N(e.subs(sub)))
            except (TypeError, ValueError):
                raise SpecError(f"spec: {label}[{i}] = {e} cannot be evaluated at the "
                                f"origin") from None
            if not np.isfinite(v) or abs(v) > 1e-12:
                bad.append(f"{label}[{i}](0) = {v.real:.6g}")
        if bad:
            raise SpecError("spec: the origin must be an equilibrium with zero output: "
                            + "; ".join(bad))

    check_origin(f, "f", syms)
    check_origin(h, "h", xs)

    from ..series.sympy_bridge import UnsupportedExpressionError, taylor_from_sympy

    def expand(exprs, variables, D, linear=None):
        try:
            return taylor_from_sympy(exprs, variables, D, linear_map=linear)
        except UnsupportedExpressionError as exc:
            raise SpecError(f"spec: {exc}") from None
        except OverflowError as exc:
            raise ProblemTooLargeError(f"spec: the Taylor coefficients to degree {D} overflow "
                                       f"the floating-point range ({exc}); use a lower "
                                       f"order") from None
        except ArithmeticError as exc:
            raise SpecError(f"spec: an expression is not analytic at the origin: {exc}") from None

    def split_fn(D: int) -> list[Series]:
        fz = expand(f, syms, D, lin if m and not np.allclose(Tu, np.eye(m)) else None)
        return split_joint(fz, n, m + r)

    def cost_fn(D: int) -> Series:
        hs = expand(h, xs, D)
        return hs.dot(hs)

    return HJIProblem(n=n, m=m, r=r, split_fn=split_fn, cost_fn=cost_fn,
                      state_names=tuple(map(str, xs)), control_names=tuple(map(str, us)),
                      disturbance_names=tuple(map(str, ws)), control_map=Tu,
                      description=description)


def problem_from_mapping(spec: Mapping, *, source: str = "spec") -> HJIProblem:
    """Problem from a parsed TOML spec (see module docstring)."""
    if not isinstance(spec, Mapping):
        raise SpecError(f"{source}: expected a table of keys")
    unknown = sorted(set(spec) - set(TOML_KEYS))
    if unknown:
        raise SpecError(f"{source}: unknown key(s) {', '.join(map(repr, unknown))}; allowed "
                        f"keys are {', '.join(TOML_KEYS)}")
    states = _name_list(spec, "states", required=True)
    controls = _name_list(spec, "controls", required=True)
    dists = _name_list(spec, "disturbances", required=False)
    allnames = states + controls + dists
    dup = sorted({s for s in allnames if allnames.count(s) > 1})
    if dup:
        raise SpecError(f"{source}: name(s) declared more than once: {', '.join(dup)}")
    if not states:
        raise SpecError(f"{source}: 'states' must not be empty")
    for key in ("f", "h"):
        if key not in spec:
            raise SpecError(f"{source}: missing required key {key!r}")
        if not isinstance(spec[key], list):
            raise SpecError(f"{source}: {key!r} must be a list of expression strings")
    if len(spec["f"]) != len(states):
        raise SpecError(f"{source}: 'f' must have one expression per state ({len(states)}: "
                        f"{', '.join(states)}), got {len(spec['f'])}")
    if len(spec["h"]) == 0:
        raise SpecError(f"{source}: 'h' (the penalised output) must have at least one "
                        f"expression")
    syms = {s: sp.Symbol(s, real=True) for s in allnames}
    f = [parse_expression(e, syms, where=f"{source}: f[{i}]") for i, e in enumerate(spec["f"])]
    h = [parse_expression(e, syms, where=f"{source}: h[{i}]") for i, e in enumerate(spec["h"])]
    cw = spec.get("control_weight")
    if cw is not None and not (isinstance(cw, int | float) and not isinstance(cw, bool)
                               or isinstance(cw, list)):
        raise SpecError(f"{source}: control_weight must be a number or a list of numbers, "
                        f"got {type(cw).__name__} {cw!r}")
    if not controls:
        raise SpecError(f"{source}: 'controls' is empty; at least one control input is "
                        f"required (the HJI / HJB synthesis designs the feedback u*)")
    return from_sympy([syms[s] for s in states], [syms[s] for s in controls],
                      [syms[s] for s in dists], f, h, control_weight=cw,
                      description=str(spec.get("description", spec.get("name", source))))


def _kron_from_arrays(arrs: Mapping[str, np.ndarray], source: str) -> HJIProblem:
    """Problem of a mapping of Kronecker arrays (see :mod:`flexhinf.hji.kron_spec`)."""
    return problem_from_arrays(arrs, source)


def load_spec(path: str | Path, *, variables: Mapping[str, str] | None = None,
              convention: SpecConvention = "flexhinf") -> HJIProblem:
    """Load a ``.toml`` spec or a ``.mat`` / ``.npz`` Kronecker file (the problem of
    :func:`read_spec`)."""
    return read_spec(path, variables=variables, convention=convention).problem


def read_spec(path: str | Path, *, variables: Mapping[str, str] | None = None,
              convention: SpecConvention = "flexhinf") -> LoadedSpec:
    """Read a ``.toml`` spec or a ``.mat`` / ``.npz`` Kronecker file, with its notes.

    ``variables`` (our name -> the file's) and ``convention`` (``"flexhinf"`` or
    ``"ppr"``) apply to Kronecker files (:func:`flexhinf.hji.kron_spec.load_kronecker_file`,
    which also reports the variables it ignored); a TOML spec takes neither.

    The file must be a regular file of at most :data:`MAX_SPEC_BYTES`; array shapes and
    types are checked from the headers before any array data is read (see the module
    docstring).

    Raises
    ------
    SpecError
        Missing, unreadable, too large or malformed files (the message names the key /
        variable and what is allowed).
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise SpecError(f"spec file {str(p)!r} does not exist") from None
    except OSError as exc:
        raise SpecError(f"cannot read spec file {str(p)!r}: {exc.strerror or exc}") from None
    if p.is_dir():
        raise SpecError(f"spec file {str(p)!r} is a directory, not a file")
    if not p.is_file():
        raise SpecError(f"spec file {str(p)!r} is not a regular file")
    if st.st_size > MAX_SPEC_BYTES:
        raise SpecError(f"spec file {str(p)!r} is {st.st_size} bytes; at most "
                        f"{MAX_SPEC_BYTES} are read")
    suf = p.suffix.lower()
    if suf == ".toml":
        if variables:
            raise ArgumentError(f"{p.name}: --var renames variables of .mat / .npz files; a "
                                f"TOML spec names its symbols itself")
        if convention != "flexhinf":
            raise ArgumentError(f"{p.name}: the spec convention {convention!r} applies to "
                                f".mat / .npz files; a TOML spec states its cost itself")
        return LoadedSpec(problem_from_mapping(read_toml(p), source=p.name), "flexhinf", 1.0)
    if suf in (".mat", ".npz"):
        return load_kronecker_file(p, variables=variables, convention=convention)
    raise SpecError(f"{p.name}: unknown spec format {suf!r}; use .toml, .mat or .npz")


def read_measurement(path: str | Path, *, states: Sequence[str],
                     disturbances: Sequence[str]) -> Measurement:
    """The ``[measurement]`` table of a TOML file (a spec, or a file holding only that table).

    ``states`` and ``disturbances`` are the problem's names (``x1, ...``, ``w1, ...`` for a
    Kronecker file), in which h2 and the columns of k21 are written.

    Raises
    ------
    SpecError
        Not a readable TOML file, no ``[measurement]`` table, or a malformed table (see
        :func:`flexhinf.hji.measurement.measurement_from_mapping`).
    """
    p = Path(path)
    if p.suffix.lower() != ".toml":
        raise SpecError(f"{p.name}: a measurement is read from the [measurement] table of a "
                        f".toml file, got {p.suffix or '(no suffix)'!r}")
    try:
        st = p.stat()
    except OSError as exc:
        raise SpecError(f"cannot read measurement file {str(p)!r}: "
                        f"{exc.strerror or exc}") from None
    if not p.is_file():
        raise SpecError(f"measurement file {str(p)!r} is not a regular file")
    if st.st_size > MAX_SPEC_BYTES:
        raise SpecError(f"measurement file {str(p)!r} is {st.st_size} bytes; at most "
                        f"{MAX_SPEC_BYTES} are read")
    data = read_toml(p)
    if "measurement" not in data:
        raise SpecError(f"{p.name}: no [measurement] table (keys found: "
                        f"{', '.join(sorted(data)) or 'none'})")
    from .measurement import measurement_from_mapping

    return measurement_from_mapping(data["measurement"], states=list(states),
                                    disturbances=list(disturbances), source=p.name)
