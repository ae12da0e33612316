"""Input validation shared by every layer.

One validator, :func:`check_matrix`, checks type, shape, finiteness, symmetry (with a
tolerance scaled to the matrix) and definiteness, gathers every problem of one input
and raises once with a message that names the argument, what was expected and what
was found.  Small helpers build on it for scalars and square systems.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, overload

import numpy as np
from numpy.typing import NDArray

from .exceptions import (
    ArgumentError,
    ArgumentTypeError,
    NonFiniteError,
    ShapeError,
)

Definiteness = Literal["pd", "psd", "nd", "nsd"]


def _shape_str(shape: tuple[int, ...]) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ")"


def as_float_array(name: str, value: object) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array or raise a specific error.

    Complex input is *not* cast silently (NumPy would drop the imaginary part with only a
    ``ComplexWarning``): an array (or sequence) of complex numbers with any non-zero
    imaginary part raises :class:`ArgumentTypeError` naming the first such entry.  A complex
    array whose imaginary parts are all exactly zero represents a real matrix without any
    rounding (e.g. the output of an eigen-solver on real data) and is accepted as its real
    part.  A NaN imaginary part is left to the finiteness checks (its real part is NaN too
    when NumPy converts ``None`` or ``nan``).

    Raises
    ------
    ArgumentTypeError
        Strings, non-numeric objects, ragged sequences, or complex entries with a non-zero
        imaginary part.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        return value  # the common case, unchanged (no copy)
    if isinstance(value, str | bytes):
        raise ArgumentTypeError(f"{name}: expected a numeric array, got {type(value).__name__}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raw = None
    if raw is not None and raw.dtype.kind in "USV":
        raise ArgumentTypeError(f"{name}: expected a numeric array, got an array of dtype "
                                f"{raw.dtype} (text or raw bytes)")
    if raw is not None and raw.dtype == object:
        try:
            raw = np.asarray(value, dtype=complex)
        except (TypeError, ValueError, OverflowError):
            raw = None
    if raw is not None and raw.dtype.kind == "c":
        imag = raw.imag
        nonzero = (imag != 0) & ~np.isnan(imag)
        if np.any(nonzero):
            bad = np.argwhere(nonzero)
            first = tuple(int(i) for i in bad[0]) if raw.ndim else ()
            raise ArgumentTypeError(
                f"{name}: expected a real array, got complex entries with non-zero imaginary "
                f"part ({len(bad)} of them, first at index {first}: {complex(raw[first])}); "
                f"flexhinf works with real matrices: pass the real form of the system "
                f"(e.g. a real block [[Re, -Im], [Im, Re]] realization)")
        value = raw.real
    elif raw is not None and raw.dtype.kind in "biuf":
        return raw.astype(float, copy=False)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ArgumentTypeError(
            f"{name}: expected a numeric array, got {type(value).__name__} ({exc})"
        ) from None
    return arr


def check_matrix(
    name: str,
    value: object,
    *,
    shape: Sequence[int | None] | None = None,
    ndim: int | None = 2,
    square: bool = False,
    symmetric: bool = False,
    definite: Definiteness | None = None,
    finite: bool = True,
    rtol: float = 1e-10,
) -> NDArray[np.float64]:
    """Validate an array argument and return it as a float64 ndarray.

    Parameters
    ----------
    name
        Argument name used in messages.
    value
        Array-like input (typed ``object``: this is the runtime check that turns anything
        else into an :class:`ArgumentTypeError` naming it).
    shape
        Expected shape; ``None`` entries match any size.
    ndim
        Expected number of dimensions (ignored when ``shape`` is given).  ``None``
        accepts any.  1-D input with ``ndim=2`` is *not* silently reshaped.
    square, symmetric, definite
        Structural requirements.  Symmetry is tested as
        ``||M - M'||_max <= rtol * max(1, ||M||_max)``; definiteness by the
        eigenvalues of the symmetric part against the same scaled tolerance.
    finite
        Reject NaN / inf.
    rtol
        Relative tolerance for symmetry and semi-definiteness.

    Raises
    ------
    ArgumentTypeError, ShapeError, NonFiniteError, ArgumentError
        The first category of problem found; all problems of that category for this
        argument are listed in one message.
    """
    arr = as_float_array(name, value)
    if shape is not None:
        exp = tuple(shape)
        ok = arr.ndim == len(exp) and all(e is None or e == s for e, s in zip(exp, arr.shape))
        if not ok:
            want = _shape_str(tuple(-1 if e is None else e for e in exp)).replace("-1", "any")
            raise ShapeError(f"{name}: expected shape {want}, got {_shape_str(arr.shape)}")
    elif ndim is not None and arr.ndim != ndim:
        raise ShapeError(
            f"{name}: expected a {ndim}-D array, got {arr.ndim}-D with shape "
            f"{_shape_str(arr.shape)}"
        )
    if finite and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))
        first = tuple(int(i) for i in bad[0])
        raise NonFiniteError(
            f"{name}: {len(bad)} non-finite entr{'y' if len(bad) == 1 else 'ies'} "
            f"(first at index {first}: {arr[first]!r}); all entries must be finite"
        )
    problems: list[str] = []
    if square or symmetric or definite is not None:
        if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
            raise ShapeError(f"{name}: expected a square matrix, got shape {_shape_str(arr.shape)}")
    scale = max(1.0, float(np.max(np.abs(arr)))) if arr.size else 1.0
    if symmetric:
        asym = float(np.max(np.abs(arr - arr.T))) if arr.size else 0.0
        if asym > rtol * scale:
            problems.append(
                f"not symmetric: max |M - M^T| = {asym:.3g} > {rtol:.1e} * {scale:.3g}"
            )
    if definite is not None and arr.size:
        eig = np.linalg.eigvalsh(0.5 * (arr + arr.T))
        tol = rtol * scale
        lo, hi = float(eig[0]), float(eig[-1])
        rules = {
            "pd": (lo > tol, f"not positive definite: smallest eigenvalue {lo:.6g}"),
            "psd": (lo >= -tol, f"not positive semidefinite: smallest eigenvalue {lo:.6g}"),
            "nd": (hi < -tol, f"not negative definite: largest eigenvalue {hi:.6g}"),
            "nsd": (hi <= tol, f"not negative semidefinite: largest eigenvalue {hi:.6g}"),
        }
        ok, msg = rules[definite]
        if not ok:
            problems.append(msg)
    if problems:
        raise ArgumentError(f"{name}: " + "; ".join(problems))
    return arr


@overload
def check_scalar(name: str, value: object, *, positive: bool = ..., nonnegative: bool = ...,
                 integer: Literal[True], low: float | None = ..., high: float | None = ...,
                 allow_inf: bool = ...) -> int: ...


@overload
def check_scalar(name: str, value: object, *, positive: bool = ..., nonnegative: bool = ...,
                 integer: Literal[False] = ..., low: float | None = ..., high: float | None = ...,
                 allow_inf: bool = ...) -> float: ...


def check_scalar(
    name: str,
    value: object,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    integer: bool = False,
    low: float | None = None,
    high: float | None = None,
    allow_inf: bool = False,
) -> float:
    """Validate a real scalar (``bool`` is rejected) and return it as float (int if
    ``integer``).

    ``value`` is typed ``object``: this is the runtime type check itself (a non-number raises
    :class:`ArgumentTypeError` naming it)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ArgumentTypeError(f"{name}: expected a real number, got {type(value).__name__}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise NonFiniteError(f"{name}: must be finite, got {value!r}")
    if integer and (not float(v).is_integer()):
        raise ArgumentError(f"{name}: must be an integer, got {value!r}")
    if positive and not v > 0:
        raise ArgumentError(f"{name}: must be > 0, got {value!r}")
    if nonnegative and not v >= 0:
        raise ArgumentError(f"{name}: must be >= 0, got {value!r}")
    if low is not None and v < low:
        raise ArgumentError(f"{name}: must be >= {low}, got {value!r}")
    if high is not None and v > high:
        raise ArgumentError(f"{name}: must be <= {high}, got {value!r}")
    return int(v) if integer else v


def check_square(name: str, value: object) -> NDArray[np.float64]:
    """A finite square float matrix (the message names the matrix and its shape)."""
    return check_matrix(name, value, square=True)


def check_rows(name: str, value: object, n: int, ref: str, *, cols: int | None = None,
               allow_1d: bool = False) -> NDArray[np.float64]:
    """A finite 2-D matrix with ``n`` rows (and ``cols`` columns if given), e.g. the input
    matrix B of an n-state system whose A is named ``ref``.

    ``allow_1d`` reads a 1-D array as one column.  The message names both matrices and both
    shapes.

    Raises
    ------
    ArgumentTypeError, NonFiniteError, ShapeError
        As :func:`check_matrix`; ``ShapeError`` also for the wrong number of rows / columns.
    """
    arr = as_float_array(name, value)
    if arr.ndim == 1 and allow_1d:
        arr = arr.reshape(-1, 1)
    arr = check_matrix(name, arr, ndim=2)
    if arr.shape[0] != n or (cols is not None and arr.shape[1] != cols):
        want = f"({n}, {cols if cols is not None else 'any'})"
        raise ShapeError(f"{name}: expected shape {want} to match {ref} ({n} x {n}), "
                         f"got {arr.shape}")
    return arr


def check_cols(name: str, value: object, n: int, ref: str) -> NDArray[np.float64]:
    """A finite 2-D matrix with ``n`` columns (an output matrix C of an n-state system whose
    A is named ``ref``); the message names both matrices and both shapes."""
    arr = check_matrix(name, value, ndim=2)
    if arr.shape[1] != n:
        raise ShapeError(f"{name}: expected shape (any, {n}) to match {ref} ({n} x {n}), "
                         f"got {arr.shape}")
    return arr


def check_system(
    a: object, b: object, *, names: tuple[str, str] = ("A", "B")
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a pair (A, B): A square n x n, B n x m; returns float arrays."""
    na, nb = names
    A = check_matrix(na, a, square=True)
    B = as_float_array(nb, b)
    if B.ndim == 1:
        raise ShapeError(
            f"{nb}: expected a 2-D array of shape ({A.shape[0]}, m), got 1-D shape "
            f"{_shape_str(B.shape)}; reshape a single input column with B.reshape(-1, 1)"
        )
    B = check_matrix(nb, B, ndim=2)
    if B.shape[0] != A.shape[0]:
        raise ShapeError(
            f"{nb}: has {B.shape[0]} rows but {na} is {A.shape[0]} x {A.shape[1]} "
            f"(shapes {na}{_shape_str(A.shape)}, {nb}{_shape_str(B.shape)})"
        )
    return A, B
