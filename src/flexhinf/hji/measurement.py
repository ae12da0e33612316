r"""The measured output of a nonlinear H-infinity problem: ``y = h2(x) + k21 w``.

Used by the observer-based (measurement-feedback) controller of
:mod:`flexhinf.hji.output_feedback` (Isidori & Astolfi 1992; see
``docs/nonlinear-output-feedback.md``).  ``h2`` is a vector series in the states (Taylor data,
``h2(0) = 0``); ``k21`` is a constant ``(ny, r)`` matrix acting on the problem's disturbance
vector ``w`` (in its original units), so measurement noise is a disturbance component that
enters y and not the dynamics.

TOML (a ``[measurement]`` table in the spec of :mod:`flexhinf.hji.spec`)::

    [measurement]
    outputs = ["y"]               # names of the measured outputs
    h2 = ["x + x**2/3"]           # one expression per output, in the states only
    k21 = [[0, 1]]                # ny rows of r constants (numbers or constant expressions)

Expressions go through the safe parser :func:`flexhinf.hji.spec.parse_expression` (never
``eval``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._lazy import deferred_module
from ..exceptions import NonFiniteError, ShapeError, SpecError
from ..series import Series
from ..validation import check_matrix

if TYPE_CHECKING:
    import sympy

sp = deferred_module("sympy")  # SymPy is imported at first use (a .npz spec needs none)

MEASUREMENT_KEYS = ("outputs", "h2", "k21")


@dataclass(frozen=True, eq=False)
class Measurement:
    """Measured output ``y = h2(x) + k21 w`` (``ny`` outputs).

    Attributes
    ----------
    ny : int
        Number of measured outputs.
    h2_fn : callable
        ``D -> Series`` (n variables, components ``(ny,)``): the Taylor polynomial of h2 to
        degree D.
    k21 : ndarray, shape (ny, r)
        Constant noise / disturbance feed-through, in the problem's original w units.
    names : tuple of str
        Names of the measured outputs.
    """

    ny: int
    h2_fn: Callable[[int], Series] = field(repr=False)
    k21: NDArray[np.float64]
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.names:
            object.__setattr__(self, "names", tuple(f"y{i + 1}" for i in range(self.ny)))

    def h2(self, D: int) -> Series:
        """h2 to degree D."""
        return self.h2_fn(D)


def measurement_from_matrices(C2: ArrayLike, D21: ArrayLike, *,
                              names: Sequence[str] | None = None) -> Measurement:
    """The linear measurement ``y = C2 x + D21 w`` (C2 (ny, n), D21 (ny, r))."""
    C = check_matrix("C2", C2, ndim=2)
    D = check_matrix("D21", D21, ndim=2)
    if D.shape[0] != C.shape[0]:
        raise ShapeError(f"D21: expected {C.shape[0]} rows (one per measured output, as C2), "
                         f"got shape {D.shape}")
    ny, n = C.shape

    def h2_fn(order: int) -> Series:
        return Series.linear(C, order)

    return Measurement(ny=ny, h2_fn=h2_fn, k21=D.copy(), names=_names(names, ny))


def measurement_from_sympy(states: Sequence[sympy.Symbol],
                           disturbances: Sequence[sympy.Symbol],
                           h2: Sequence[sympy.Expr], k21: ArrayLike, *,
                           names: Sequence[str] | None = None) -> Measurement:
    """Measurement from SymPy expressions ``h2`` (in ``states`` only) and a constant k21."""
    xs = list(states)
    r = len(list(disturbances))
    if len(h2) == 0:
        raise SpecError("measurement: 'h2' must have at least one expression (one per "
                        "measured output)")
    ny = len(h2)
    for i, e in enumerate(h2):
        bad = e.free_symbols - set(xs)
        if bad:
            raise SpecError(f"measurement: h2[{i}] = {e} depends on "
                            f"{', '.join(sorted(map(str, bad)))}; h2 must depend on the states "
                            f"only (noise enters through k21)")
        v = complex(sp.N(e.subs({s: 0 for s in xs})))
        if not np.isfinite(v) or abs(v) > 1e-12:
            raise SpecError(f"measurement: h2[{i}](0) = {v.real:.6g}; the measurement must "
                            f"vanish at the origin")
    K = np.asarray(k21, dtype=float)
    if not np.all(np.isfinite(K)):
        raise NonFiniteError(f"measurement: k21 has non-finite entries: {K.tolist()}")
    if K.shape != (ny, r):
        raise ShapeError(f"measurement: k21 must have shape ({ny}, {r}) (one row per "
                         f"measured output, one column per disturbance), got {K.shape}")

    def h2_fn(order: int) -> Series:
        from ..series.sympy_bridge import UnsupportedExpressionError, taylor_from_sympy

        try:
            return taylor_from_sympy(list(h2), xs, order)
        except (UnsupportedExpressionError, ArithmeticError) as exc:
            raise SpecError(f"measurement: h2 cannot be expanded at the origin: {exc}"
                            ) from None

    return Measurement(ny=ny, h2_fn=h2_fn, k21=K, names=_names(names, ny))


def measurement_from_mapping(table: object, *, states: Sequence[str],
                             disturbances: Sequence[str], source: str = "spec") -> Measurement:
    """The ``[measurement]`` table of a TOML spec (see the module docstring)."""
    from .spec import parse_expression

    where = f"{source}: [measurement]"
    if not isinstance(table, Mapping):
        raise SpecError(f"{where} must be a table with keys {', '.join(MEASUREMENT_KEYS)}")
    unknown = sorted(set(table) - set(MEASUREMENT_KEYS))
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; allowed "
                        f"keys are {', '.join(MEASUREMENT_KEYS)}")
    for key in ("h2", "k21"):
        if key not in table:
            raise SpecError(f"{where}: missing required key {key!r}")
    h2s = table["h2"]
    if not isinstance(h2s, list) or not h2s or not all(isinstance(e, str) for e in h2s):
        raise SpecError(f"{where}: 'h2' must be a non-empty list of expression strings (one "
                        f"per measured output), got {h2s!r}")
    ny = len(h2s)
    names = table.get("outputs")
    if names is not None:
        if not isinstance(names, list) or not all(isinstance(s, str) for s in names):
            raise SpecError(f"{where}: 'outputs' must be a list of names, got {names!r}")
        if len(names) != ny:
            raise SpecError(f"{where}: 'outputs' names {len(names)} output(s) but 'h2' has "
                            f"{ny} expression(s)")
        if len(set(names)) != len(names):
            raise SpecError(f"{where}: 'outputs' has repeated names: {names}")
    xs = {s: sp.Symbol(s, real=True) for s in states}
    ws = {s: sp.Symbol(s, real=True) for s in disturbances}
    syms = {**xs, **ws}
    h2 = [parse_expression(e, syms, where=f"{where}: h2[{i}]") for i, e in enumerate(h2s)]
    r = len(disturbances)
    k = table["k21"]
    if (not isinstance(k, list) or len(k) != ny
            or not all(isinstance(row, list) and len(row) == r for row in k)):
        raise SpecError(f"{where}: 'k21' must be a list of {ny} row(s) (one per measured "
                        f"output) of {r} entries (one per disturbance: "
                        f"{', '.join(disturbances) or 'none'}), got {k!r}")
    K = np.zeros((ny, r))
    for i, row in enumerate(k):
        for j, e in enumerate(row):
            at = f"{where}: k21[{i}][{j}]"
            if isinstance(e, bool) or not isinstance(e, int | float | str):
                raise SpecError(f"{at}: expected a number or a constant expression, got {e!r}")
            ex = parse_expression(e, syms, where=at) if isinstance(e, str) else sp.Float(e)
            if ex.free_symbols:
                raise SpecError(f"{at} = {ex} depends on "
                                f"{', '.join(sorted(map(str, ex.free_symbols)))}; only a "
                                f"constant k21 is supported (see "
                                f"docs/nonlinear-output-feedback.md)")
            v = complex(sp.N(ex))
            if not np.isfinite(v) or v.imag != 0:
                raise SpecError(f"{at} = {ex} is not a finite real number")
            K[i, j] = v.real
    return measurement_from_sympy(list(xs.values()), list(ws.values()), h2, K,
                                  names=names)


def _names(names: Sequence[str] | None, ny: int) -> tuple[str, ...]:
    if names is None:
        return tuple(f"y{i + 1}" for i in range(ny))
    out = tuple(names)
    if len(out) != ny:
        raise ShapeError(f"names: expected {ny} measured-output names, got {len(out)}")
    return out
