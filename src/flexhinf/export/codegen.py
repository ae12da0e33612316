r"""Code generation for every controller: C99, MATLAB and plain Python.

The polynomial ``u = p(z)`` (and ``V = q(z)``) of a
:class:`~flexhinf.export.data.ControllerData` is written in a nested (multivariate Horner)
form: the monomials are grouped by their first variable,

.. math::  p(z) = c_0 + \sum_i z_i \, p_i(z_i, \dots, z_{n-1}),

recursively, so each monomial costs one multiply-add, every coefficient appears once as a
round-trip (``repr``) literal, and there are no powers.  Generated files:

* C: ``PREFIX.h`` / ``PREFIX.c`` (self-contained, C99, ``-lm`` not needed) with
  ``void PREFIX_u(const double *x, double *u)``, ``double PREFIX_V(const double *x)`` (HJI
  results), ``void PREFIX_eta_dot(const double *x, double *eta_dot)`` (controllers with
  states, ``eta' = F eta + G s``) and ``PREFIX_driver.c``, a test driver reading points from
  stdin and printing u (and V) with 17 significant digits;
* MATLAB (and GNU Octave): function files ``PREFIX_u.m``, ``PREFIX_V.m``,
  ``PREFIX_eta_dot.m`` (1-based) and, for controllers with states, the sampled controller
  ``st = PREFIX_init()`` / ``[u, st] = PREFIX_step(st, y, r, dt)``;
* Python: ``PREFIX.py`` with ``u(x)``, ``V(x)``, ``eta_dot(x)`` (no imports) and, for
  controllers with states, ``Controller().init()`` / ``.step(y, r, dt)``.

The sampled controllers (``init`` / ``step``) of the three languages do the same arithmetic
in the same order as :class:`flexhinf.export.discrete.DiscreteController`.

``x`` is always ``z = [s, eta]`` in the order of ``input_names`` (stated in every file).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import ExportError
from .data import ControllerData
from .discrete import max_substep
from .files import write_atomic

__all__ = ["check_export_dir", "check_prefix", "export_c", "export_matlab", "export_python",
           "nested_terms"]

_PREFIX = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,39}$")
_C_KEYWORDS = {"auto", "break", "case", "char", "const", "continue", "default", "do",
               "double", "else", "enum", "extern", "float", "for", "goto", "if", "inline",
               "int", "long", "register", "restrict", "return", "short", "signed", "sizeof",
               "static", "struct", "switch", "typedef", "union", "unsigned", "void",
               "volatile", "while"}


@dataclass
class _Node:
    const: float = 0.0
    children: list[tuple[int, _Node]] = field(default_factory=list)


def _build(E: np.ndarray, c: np.ndarray) -> _Node:
    node = _Node()
    if E.shape[0] == 0:
        return node
    deg = E.sum(axis=1)
    node.const = float(c[deg == 0].sum())
    rest = deg > 0
    E, c = E[rest], c[rest]
    if E.shape[0] == 0:
        return node
    first = np.argmax(E > 0, axis=1)
    for i in np.unique(first):
        sel = first == i
        Ei = E[sel].copy()
        Ei[:, i] -= 1
        node.children.append((int(i), _build(Ei, c[sel])))
    return node


def nested_terms(exponents: np.ndarray, coefficients: np.ndarray) -> int:
    """Number of multiply-adds of the nested form of one output (= monomials kept)."""
    E = np.asarray(exponents)
    c = np.asarray(coefficients, dtype=float).reshape(E.shape[0], -1)[:, 0]
    keep = c != 0
    return int(keep.sum())


def _lit(v: float) -> str:
    r = repr(float(v))
    return r if any(ch in r for ch in ".en") else r + ".0"


class _Emitter:
    """Straight-line code of the nested form in one language."""

    def __init__(self, var: str, decl: str, end: str, one_based: bool, tag: str = "t"):
        self.var, self.decl, self.end, self.one_based = var, decl, end, one_based
        self.tag = tag
        self.lines: list[str] = []
        self.count = 0

    def x(self, i: int) -> str:
        return f"{self.var}({i + 1})" if self.one_based else f"{self.var}[{i}]"

    def expr(self, node: _Node) -> str:
        terms: list[str] = [_lit(node.const)] if node.const != 0.0 else []
        for i, ch in node.children:
            if not ch.children:
                if ch.const != 0.0:
                    terms.append(f"{_lit(ch.const)}*{self.x(i)}")
            else:
                terms.append(f"{self.x(i)}*{self.temp(ch)}")
        if not terms:
            return "0.0"
        return _wrap(_pairwise(terms))

    def temp(self, node: _Node) -> str:
        e = self.expr(node)
        name = f"{self.tag}{self.count}"
        self.count += 1
        self.lines.append(f"    {self.decl}{name} = {e}{self.end}")
        return name


def _pairwise(terms: list[str]) -> str:
    """Sum in a balanced tree: short dependency chains (fast) and pairwise rounding."""
    if len(terms) == 1:
        return terms[0]
    mid = len(terms) // 2
    return f"({_pairwise(terms[:mid])} + {_pairwise(terms[mid:])})"


def _wrap(e: str, width: int = 84) -> str:
    """Break a long sum after ' + ' separators (continuation lines indented 8)."""
    if len(e) <= width:
        return e
    out, line = [], ""
    for tok in e.split(" + "):
        piece = tok if not line else " + " + tok
        if line and len(line) + len(piece) > width:
            out.append(line + " +")
            line = tok
        else:
            line += piece
    out.append(line)
    return "\n        ".join(out)


def _channel(E: np.ndarray, c: np.ndarray, em: _Emitter) -> str:
    keep = c != 0
    return em.expr(_build(E[keep], c[keep]))


def check_prefix(prefix: str, language: str = "c") -> str:
    """``prefix`` if it names functions in ``language`` ("c", "matlab" or "python").

    C: ``[A-Za-z_][A-Za-z0-9_]*``, at most 40 characters, not a C keyword; MATLAB also
    needs a letter first (MATLAB identifiers cannot start with ``_``); Python: a C prefix
    that is not a Python keyword (the file ``PREFIX.py`` is imported as a module).

    Raises
    ------
    ExportError
        ``prefix`` is not such a name (the message says what is allowed).
    """
    import keyword

    if not isinstance(prefix, str) or not _PREFIX.match(prefix) or prefix in _C_KEYWORDS:
        raise ExportError(f"prefix: must be a C identifier of at most 40 characters "
                          f"([A-Za-z_][A-Za-z0-9_]*, not a C keyword), got {prefix!r}")
    if language == "matlab" and not prefix[0].isalpha():
        raise ExportError(f"prefix: a MATLAB function name must start with a letter "
                          f"([A-Za-z][A-Za-z0-9_]*), got {prefix!r}")
    if language == "python" and keyword.iskeyword(prefix):
        raise ExportError(f"prefix: {prefix!r} is a Python keyword; the generated module "
                          f"{prefix}.py could not be imported")
    return prefix


def check_export_dir(out_dir: str | Path, option: str = "export directory") -> Path:
    """``out_dir`` as a folder to write code into (it may not exist yet).

    Raises
    ------
    ExportError
        ``out_dir`` exists and is not a folder.
    """
    d = Path(out_dir)
    if d.exists() and not d.is_dir():
        raise ExportError(f"{option} {str(d)!r} exists and is not a directory")
    return d


def _check_target(out_dir: str | Path, prefix: str, language: str = "c") -> Path:
    check_prefix(prefix, language)
    d = check_export_dir(out_dir)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportError(f"export directory {str(d)!r} cannot be created: {exc.strerror}"
                          ) from None
    return d


def _comment(ctrl: ControllerData, lead: str) -> str:
    names = ", ".join(f"{k}: {n}" for k, n in enumerate(ctrl.input_names))
    gamma = "inf" if ctrl.gamma == float("inf") else f"{ctrl.gamma:.17g}"
    lines = [
        f"Generated by flexhinf {ctrl.version} ({ctrl.kind} controller, order {ctrl.order}, "
        f"gamma = {gamma}).",
        f"Design model: {ctrl.description}",
        f"Model hash: {ctrl.model_hash}; measurement: {ctrl.measurement}.",
        f"Input x = z = [s, eta], {ctrl.n_inputs} entries (0-based): {names}.",
        f"s = measurement ({ctrl.n_meas} entries, first = y - y_ref for set-point "
        f"regulators); eta = controller states ({ctrl.n_states}), eta' = F eta + G s.",
        f"Controls u ({len(ctrl.control_names)}): {', '.join(ctrl.control_names)}.",
        "Units: " + "; ".join(f"{k} [{v}]" for k, v in ctrl.units.items()) + ".",
    ]
    out = []
    for ln in lines:
        ln = ln.replace("*/", "* /")
        while len(ln) > 92:
            cut = ln.rfind(" ", 0, 92)
            cut = cut if cut > 20 else 92
            out.append(lead + ln[:cut])
            ln = ln[cut:].lstrip()
        out.append(lead + ln)
    return "\n".join(out)


def _linear_rows(ctrl: ControllerData, em: _Emitter, target: str, assign: str) -> list[str]:
    """eta' = F eta + G s as straight-line code."""
    nm = ctrl.n_meas
    rows = []
    for r in range(ctrl.n_states):
        parts = []
        for j in range(nm):
            if ctrl.G[r, j] != 0:
                parts.append(f"{_lit(ctrl.G[r, j])}*{em.x(j)}")
        for j in range(ctrl.n_states):
            if ctrl.F[r, j] != 0:
                parts.append(f"{_lit(ctrl.F[r, j])}*{em.x(nm + j)}")
        rhs = " + ".join(parts) if parts else "0.0"
        idx = f"({r + 1})" if em.one_based else f"[{r}]"
        rows.append(f"    {target}{idx} {assign} {rhs}{em.end}")
    return rows


def _poly_rows(ctrl: ControllerData, em: _Emitter, target: str) -> list[str]:
    """``target[r] = target[r] + h_r(z)``: the polynomial part of eta' (raw lines; the
    temporaries are in ``em.lines`` order, each channel's before its update)."""
    rows: list[str] = []
    for r in range(ctrl.n_states):
        c = ctrl.eta_coefficients[:, r]
        if not np.any(c != 0):
            continue
        start = len(em.lines)
        e = _channel(ctrl.eta_exponents, c, em)
        rows += em.lines[start:]
        idx = f"({r + 1})" if em.one_based else f"[{r}]"
        rows.append(f"    {target}{idx} = {target}{idx} + {e}{em.end}")
    return rows


def _h_max_literal(ctrl: ControllerData) -> str | None:
    h = max_substep(ctrl)
    return None if math.isinf(h) else _lit(h)


def _c_step(ctrl: ControllerData, P: str) -> list[str]:
    """``PREFIX_init`` / ``PREFIX_step`` (module :mod:`flexhinf.export.discrete`)."""
    nm, ns, ni = ctrl.n_meas, ctrl.n_states, ctrl.n_inputs
    hm = _h_max_literal(ctrl)
    nsub = ([f"    n = (int)(dt / {P.upper()}_H_MAX);",
             f"    if ((double)n * {P.upper()}_H_MAX < dt) ++n;", "    if (n < 1) n = 1;"]
            if hm is not None else ["    n = 1;"])
    return [
        f"const double {P}_reference_gain[{nm}] = {{"
        + ", ".join(_lit(v) for v in ctrl.reference_gain) + "};", "",
        f"void {P}_init({P}_state *st)\n{{",
        f"    for (int i = 0; i < {ns}; ++i) st->eta[i] = 0.0;", "}", "",
        f"void {P}_step({P}_state *st, const double *y, double r, double dt, double *u)\n{{",
        f"    double z[{ni}], zt[{ni}], k1[{ns}], k2[{ns}], k3[{ns}], k4[{ns}], h;",
        "    int i, j, n;",
        f"    for (i = 0; i < {nm}; ++i) z[i] = y[i] - r * {P}_reference_gain[i];",
        f"    for (i = 0; i < {ns}; ++i) z[{nm} + i] = st->eta[i];",
        f"    {P}_u(z, u);", *nsub, "    h = dt / n;",
        f"    for (i = 0; i < {nm}; ++i) zt[i] = z[i];",
        "    for (j = 0; j < n; ++j) {",
        f"        {P}_eta_dot(z, k1);",
        f"        for (i = 0; i < {ns}; ++i) zt[{nm} + i] = z[{nm} + i] + 0.5 * h * k1[i];",
        f"        {P}_eta_dot(zt, k2);",
        f"        for (i = 0; i < {ns}; ++i) zt[{nm} + i] = z[{nm} + i] + 0.5 * h * k2[i];",
        f"        {P}_eta_dot(zt, k3);",
        f"        for (i = 0; i < {ns}; ++i) zt[{nm} + i] = z[{nm} + i] + h * k3[i];",
        f"        {P}_eta_dot(zt, k4);",
        f"        for (i = 0; i < {ns}; ++i)",
        f"            z[{nm} + i] = z[{nm} + i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i]"
        " + k4[i]);",
        "    }",
        f"    for (i = 0; i < {ns}; ++i) st->eta[i] = z[{nm} + i];", "}", ""]


def _c_step_driver(ctrl: ControllerData, P: str) -> list[str]:
    U = P.upper()
    return [f"/* Sampled-controller driver for {P}: reads dt, then per sample r and "
            f"{U}_N_MEAS sensor",
            " * readings y from stdin; prints u_k per sample with 17 significant digits. */",
            "#include <stdio.h>", f'#include "{P}.h"', "", "int main(void)", "{",
            f"    double y[{U}_N_MEAS], u[{U}_N_CONTROLS], r, dt;", f"    {P}_state st;",
            "    if (scanf(\"%lf\", &dt) != 1) return 1;", f"    {P}_init(&st);",
            "    for (;;) {", "        if (scanf(\"%lf\", &r) != 1) return 0;",
            f"        for (int i = 0; i < {U}_N_MEAS; ++i)",
            "            if (scanf(\"%lf\", &y[i]) != 1) return 0;",
            f"        {P}_step(&st, y, r, dt, u);",
            f"        for (int j = 0; j < {U}_N_CONTROLS; ++j) printf(\"%.17g \", u[j]);",
            "        printf(\"\\n\");", "    }", "}", ""]


def export_c(ctrl: ControllerData, out_dir: str | Path, *, prefix: str = "flexhinf"
             ) -> dict[str, Path]:
    """Write ``PREFIX.h``, ``PREFIX.c`` and ``PREFIX_driver.c`` (C99) into ``out_dir``.

    Returns the paths by role (``header``, ``source``, ``driver``).

    Raises
    ------
    ExportError
        ``out_dir`` is a file or cannot be created, or ``prefix`` is not a C identifier.
    """
    d = _check_target(out_dir, prefix)
    P = prefix
    guard = f"{P.upper()}_H"
    nu = len(ctrl.control_names)
    hdr = [f"/*\n{_comment(ctrl, ' * ')}\n */", f"#ifndef {guard}", f"#define {guard}", "",
           f"#define {P.upper()}_N_INPUTS {ctrl.n_inputs}",
           f"#define {P.upper()}_N_MEAS {ctrl.n_meas}",
           f"#define {P.upper()}_N_STATES {ctrl.n_states}",
           f"#define {P.upper()}_N_CONTROLS {nu}",
           f"#define {P.upper()}_HAS_V {1 if ctrl.has_value else 0}", "",
           f"extern const char *const {P}_input_names[{ctrl.n_inputs}];",
           f"extern const char *const {P}_control_names[{nu}];",
           f"extern const char {P}_model_hash[];", "",
           "/* u = p(x), x = [s, eta] (see above) */",
           f"void {P}_u(const double *x, double *u);"]
    if ctrl.has_value:
        hdr += ["/* value function V(x) of the HJI solution */", f"double {P}_V(const double *x);"]
    if ctrl.n_states:
        hm = _h_max_literal(ctrl)
        hdr += ["/* controller states: eta_dot = F eta + G s + h(x) */",
                f"void {P}_eta_dot(const double *x, double *eta_dot);", "",
                "/* Sampled controller (flexhinf.export.discrete): s = y - r reference_gain,",
                " * u_k = p([s, eta_k]) (held), eta advanced over dt by RK4 with s held, in",
                f" * ceil(dt / {P.upper()}_H_MAX) equal substeps.  dt > 0 [s]. */"]
        if hm is not None:
            hdr.append(f"#define {P.upper()}_H_MAX {hm}")
        hdr += [f"typedef struct {{ double eta[{ctrl.n_states}]; }} {P}_state;",
                f"extern const double {P}_reference_gain[{ctrl.n_meas}];",
                f"void {P}_init({P}_state *st);",
                f"void {P}_step({P}_state *st, const double *y, double r, double dt, "
                f"double *u);"]
    hdr += ["", f"#endif /* {guard} */", ""]
    src = [f"/*\n{_comment(ctrl, ' * ')}\n */", f'#include "{P}.h"', ""]
    src.append(f"const char *const {P}_input_names[{ctrl.n_inputs}] = {{"
               + ", ".join(f'"{n}"' for n in ctrl.input_names) + "};")
    src.append(f"const char *const {P}_control_names[{nu}] = {{"
               + ", ".join(f'"{n}"' for n in ctrl.control_names) + "};")
    src.append(f'const char {P}_model_hash[] = "{ctrl.model_hash}";')
    src.append("")
    src.append(f"void {P}_u(const double *x, double *u)\n{{")
    for j in range(nu):
        em = _Emitter("x", "const double ", ";", False, tag=f"u{j}_")
        e = _channel(ctrl.u_exponents, ctrl.u_coefficients[:, j], em)
        src += em.lines + [f"    u[{j}] = {e};"]
    src += ["}", ""]
    if ctrl.has_value:
        em = _Emitter("x", "const double ", ";", False)
        e = _channel(ctrl.v_exponents, ctrl.v_coefficients[:, 0], em)
        src += [f"double {P}_V(const double *x)\n{{"] + em.lines + [f"    return {e};", "}",
                                                                    ""]
    if ctrl.n_states:
        em = _Emitter("x", "", ";", False)
        src += [f"void {P}_eta_dot(const double *x, double *eta_dot)\n{{"]
        src += _linear_rows(ctrl, em, "eta_dot", "=")
        em = _Emitter("x", "const double ", ";", False, tag="h")
        src += _poly_rows(ctrl, em, "eta_dot") + ["}", ""]
        src += _c_step(ctrl, P)
    drv = [f"/* Test driver for {P}: reads {P.upper()}_N_INPUTS numbers per point from stdin,",
           " * prints u (and V) per point with 17 significant digits. */",
           "#include <stdio.h>", f'#include "{P}.h"', "", "int main(void)", "{",
           f"    double x[{P.upper()}_N_INPUTS], u[{P.upper()}_N_CONTROLS];",
           "    for (;;) {",
           f"        for (int i = 0; i < {P.upper()}_N_INPUTS; ++i)",
           "            if (scanf(\"%lf\", &x[i]) != 1) return 0;",
           f"        {P}_u(x, u);",
           f"        for (int j = 0; j < {P.upper()}_N_CONTROLS; ++j) printf(\"%.17g \", u[j]);"]
    if ctrl.has_value:
        drv.append(f"        printf(\"%.17g\", {P}_V(x));")
    drv += ["        printf(\"\\n\");", "    }", "}", ""]
    out = {"header": d / f"{P}.h", "source": d / f"{P}.c", "driver": d / f"{P}_driver.c"}
    if ctrl.n_states:
        out["step_driver"] = d / f"{P}_step_driver.c"
        write_atomic(out["step_driver"], "\n".join(_c_step_driver(ctrl, P)).encode())
    write_atomic(out["header"], "\n".join(hdr).encode())
    write_atomic(out["source"], "\n".join(src).encode())
    write_atomic(out["driver"], "\n".join(drv).encode())
    return out


def export_matlab(ctrl: ControllerData, out_dir: str | Path, *, prefix: str = "flexhinf"
                  ) -> dict[str, Path]:
    """Write MATLAB function files ``PREFIX_u.m`` (and ``PREFIX_V.m``, ``PREFIX_eta_dot.m``,
    ``PREFIX_init.m``, ``PREFIX_step.m``).

    ``x`` is a vector in the order of ``input_names`` (1-based: ``x(1)`` is entry 0).  For a
    controller with states, ``st = PREFIX_init()`` returns the state struct (``st.eta``, a
    column of zeros) and ``[u, st] = PREFIX_step(st, y, r, dt)`` is one sample of
    :class:`flexhinf.export.discrete.DiscreteController` (same substep rule and order of
    operations); the files run in MATLAB and GNU Octave.

    Returns the paths by role (``u``, ``V``, ``eta_dot``, ``init``, ``step``).

    Raises
    ------
    ExportError
        ``out_dir`` is a file or cannot be created, or ``prefix`` is not a MATLAB
        identifier (letter first).
    """
    d = _check_target(out_dir, prefix, "matlab")
    P = prefix
    head = _comment(ctrl, "% ")
    out: dict[str, Path] = {}
    nu = len(ctrl.control_names)
    lines = [f"function u = {P}_u(x)", f"%{P.upper()}_U  control law u = p(x).", head,
             f"u = zeros({nu}, 1);"]
    for j in range(nu):
        em = _Emitter("x", "", ";", True, tag=f"u{j}_")
        e = _channel(ctrl.u_exponents, ctrl.u_coefficients[:, j], em)
        lines += [ln.replace("\n        ", " ...\n        ") for ln in em.lines]
        lines.append(f"u({j + 1}) = {e};".replace("\n        ", " ...\n        "))
    lines.append("end\n")
    out["u"] = write_atomic(d / f"{P}_u.m", "\n".join(lines).encode())
    if ctrl.has_value:
        em = _Emitter("x", "", ";", True)
        e = _channel(ctrl.v_exponents, ctrl.v_coefficients[:, 0], em)
        lines = [f"function V = {P}_V(x)", f"%{P.upper()}_V  value function V(x).", head]
        lines += [ln.replace("\n        ", " ...\n        ") for ln in em.lines]
        lines += [f"V = {e};".replace("\n        ", " ...\n        "), "end\n"]
        out["V"] = write_atomic(d / f"{P}_V.m", "\n".join(lines).encode())
    if ctrl.n_states:
        em = _Emitter("x", "", ";", True)
        lines = [f"function eta_dot = {P}_eta_dot(x)",
                 f"%{P.upper()}_ETA_DOT  controller states: eta_dot = F eta + G s.", head,
                 f"eta_dot = zeros({ctrl.n_states}, 1);"]
        lines += [ln.strip() for ln in _linear_rows(ctrl, em, "eta_dot", "=")]
        em = _Emitter("x", "", ";", True, tag="h")
        lines += [ln.replace("\n        ", " ...\n        ")
                  for ln in _poly_rows(ctrl, em, "eta_dot")] + ["end\n"]
        out["eta_dot"] = write_atomic(d / f"{P}_eta_dot.m", "\n".join(lines).encode())
        init, step = _m_step(ctrl, P, head)
        out["init"] = write_atomic(d / f"{P}_init.m", "\n".join(init).encode())
        out["step"] = write_atomic(d / f"{P}_step.m", "\n".join(step).encode())
    return out


def _m_step(ctrl: ControllerData, P: str, head: str) -> tuple[list[str], list[str]]:
    """``PREFIX_init.m`` / ``PREFIX_step.m`` (module :mod:`flexhinf.export.discrete`)."""
    nm, ns, ni = ctrl.n_meas, ctrl.n_states, ctrl.n_inputs
    U = P.upper()
    hm = _h_max_literal(ctrl)
    gain = "; ".join(_lit(v) for v in ctrl.reference_gain)
    init = [f"function st = {P}_init()",
            f"%{U}_INIT  state of the sampled controller: st.eta = zeros({ns}, 1).",
            f"%   st = {P}_init() starts the controller (eta = 0, the design's initial state);",
            f"%   then [u, st] = {P}_step(st, y, r, dt) once per sample.", head,
            f"st = struct('eta', zeros({ns}, 1));", "end\n"]
    nsub = ([f"H_MAX = {hm};", "n = fix(dt / H_MAX);", "if n * H_MAX < dt", "    n = n + 1;",
             "end", "n = max(n, 1);"] if hm is not None else ["n = 1;"])
    e = f"{nm + 1}:{ni}"
    step = [f"function [u, st] = {P}_step(st, y, r, dt)",
            f"%{U}_STEP  one sample of the sampled controller (flexhinf.export.discrete).",
            f"%   [u, st] = {P}_step(st, y, r, dt): y = the {nm} measurements (in the order of",
            f"%   entries 0..{nm - 1} of x below), r = the reference, dt > 0 the sample period "
            "[s].",
            f"%   s = y - r * REFERENCE_GAIN; u = u_k = {P}_u([s; eta_k]) (hold it until the",
            "%   next sample); eta is advanced over dt by classical RK4 with s held, in",
            "%   N = ceil(dt / H_MAX) equal substeps (H_MAX = 0.5 / rho(A_eta), "
            "A_eta the state",
            f"%   Jacobian of the controller at 0).  Start with st = {P}_init().", head,
            f"REFERENCE_GAIN = [{gain}];",
            f"if numel(y) ~= {nm}",
            f"    error('{P}_step:y', 'y: expected {nm} measurements, got %d', numel(y));",
            "end",
            "if ~(isscalar(dt) && isfinite(dt) && dt > 0)",
            f"    error('{P}_step:dt', 'dt: the sample period must be positive and finite');",
            "end",
            "z = [y(:) - r * REFERENCE_GAIN; st.eta(:)];",
            f"u = {P}_u(z);", *nsub, "h = dt / n;", "zt = z;",
            "for j = 1:n",
            f"    k1 = {P}_eta_dot(z);",
            f"    zt({e}) = z({e}) + 0.5 * h * k1;",
            f"    k2 = {P}_eta_dot(zt);",
            f"    zt({e}) = z({e}) + 0.5 * h * k2;",
            f"    k3 = {P}_eta_dot(zt);",
            f"    zt({e}) = z({e}) + h * k3;",
            f"    k4 = {P}_eta_dot(zt);",
            f"    z({e}) = z({e}) + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);",
            "end",
            f"st.eta = z({e});", "end\n"]
    return init, step


def export_python(ctrl: ControllerData, out_dir: str | Path, *, prefix: str = "flexhinf"
                  ) -> dict[str, Path]:
    """Write ``PREFIX.py``: plain Python (no imports) with ``u(x)``, ``V(x)``, ``eta_dot(x)``
    and the constants ``INPUT_NAMES``, ``CONTROL_NAMES``, ``MODEL_HASH``, ``GAMMA``."""
    d = _check_target(out_dir, prefix, "python")
    head = _comment(ctrl, "# ")
    g = "float('inf')" if ctrl.gamma == float("inf") else repr(float(ctrl.gamma))
    lines = [head, "", f"INPUT_NAMES = {tuple(ctrl.input_names)!r}",
             f"CONTROL_NAMES = {tuple(ctrl.control_names)!r}",
             f"MODEL_HASH = {ctrl.model_hash!r}", f"GAMMA = {g}", "", "",
             "def u(x):", '    """Control law u = p(x), x = [s, eta] (list of floats)."""']
    outs = []
    for j in range(len(ctrl.control_names)):
        em = _Emitter("x", "", "", False, tag=f"u{j}_")
        e = _channel(ctrl.u_exponents, ctrl.u_coefficients[:, j], em)
        lines += [_py_wrap(ln) for ln in em.lines]
        lines.append(f"    u{j} = " + _py_wrap_expr(e))
        outs.append(f"u{j}")
    lines.append(f"    return [{', '.join(outs)}]")
    if ctrl.has_value:
        em = _Emitter("x", "", "", False)
        e = _channel(ctrl.v_exponents, ctrl.v_coefficients[:, 0], em)
        lines += ["", "", "def V(x):", '    """Value function V(x) of the HJI solution."""']
        lines += [_py_wrap(ln) for ln in em.lines] + ["    return " + _py_wrap_expr(e)]
    if ctrl.n_states:
        em = _Emitter("x", "", "", False)
        lines += ["", "", "def eta_dot(x):", '    """Controller states: eta_dot = F eta + G s."""',
                  f"    out = [0.0] * {ctrl.n_states}"]
        lines += _linear_rows(ctrl, em, "out", "=")
        em = _Emitter("x", "", "", False, tag="h")
        lines += [_py_wrap(ln) for ln in _poly_rows(ctrl, em, "out")] + ["    return out"]
        lines += _py_step(ctrl)
    return {"python": write_atomic(d / f"{prefix}.py", ("\n".join(lines) + "\n").encode())}


def _py_step(ctrl: ControllerData) -> list[str]:
    """``Controller.init`` / ``Controller.step`` (module :mod:`flexhinf.export.discrete`)."""
    nm, ns = ctrl.n_meas, ctrl.n_states
    hm = _h_max_literal(ctrl)
    nsub = (["        n = int(dt / H_MAX)", "        if n * H_MAX < dt:", "            n += 1",
             "        n = max(n, 1)"] if hm is not None else ["        n = 1"])
    return ["", "", f"REFERENCE_GAIN = ({', '.join(_lit(v) for v in ctrl.reference_gain)},)",
            "H_MAX = " + (hm if hm is not None else "float('inf')"), "", "",
            "class Controller:",
            '    """Sampled controller: s = y - r REFERENCE_GAIN, u_k = u([s, eta_k]) (held),',
            "    eta advanced over dt by RK4 with s held, in ceil(dt / H_MAX) equal substeps",
            '    (flexhinf.export.discrete)."""', "",
            "    def __init__(self):", "        self.init()", "",
            "    def init(self):", '        """Reset the state to eta = 0."""',
            f"        self.eta = [0.0] * {ns}", "",
            "    def step(self, y, r, dt):",
            '        """One sample: returns u_k (list); the state advances over dt [s]."""',
            f"        z = [y[i] - r * REFERENCE_GAIN[i] for i in range({nm})] + list(self.eta)",
            "        uk = u(z)", *nsub, "        h = dt / n",
            "        for _ in range(n):",
            "            k1 = eta_dot(z)",
            f"            k2 = eta_dot(z[:{nm}] + [z[{nm} + i] + 0.5 * h * k1[i] "
            f"for i in range({ns})])",
            f"            k3 = eta_dot(z[:{nm}] + [z[{nm} + i] + 0.5 * h * k2[i] "
            f"for i in range({ns})])",
            f"            k4 = eta_dot(z[:{nm}] + [z[{nm} + i] + h * k3[i] for i in range({ns})])",
            f"            z = z[:{nm}] + [z[{nm} + i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] "
            f"+ 2.0 * k3[i] + k4[i])",
            f"                         for i in range({ns})]",
            f"        self.eta = z[{nm}:]", "        return uk"]


def _py_wrap(line: str) -> str:
    name, _, e = line.partition(" = ")
    return f"{name} = " + _py_wrap_expr(e)


def _py_wrap_expr(e: str) -> str:
    return f"({e})" if "\n" in e else e
