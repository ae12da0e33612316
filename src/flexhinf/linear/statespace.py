"""Accept a ``control.StateSpace`` wherever the linear layer takes ``(A, B, C, D)``.

Every public linear function whose first arguments are state-space matrices also accepts a
python-control ``StateSpace`` in place of ``A`` (with ``B``, ``C``, ``D`` omitted), e.g.
``hinf_norm(ss)``; :func:`unpack` does the conversion once for all of them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, TypeAlias, Union, overload

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ArgumentError, ArgumentTypeError

if TYPE_CHECKING:
    import control

__all__ = ["SystemLike", "unpack"]

#: a state matrix, or a ``control.StateSpace`` given in its place (python-control ships no
#: type information, so to the checker the second member is ``Any``)
SystemLike: TypeAlias = Union[ArrayLike, "control.StateSpace"]  # noqa: UP007 (a string member)


def _is_statespace(obj: object) -> bool:
    try:
        import control
    except ImportError:  # pragma: no cover - control is a dependency
        return False
    return isinstance(obj, control.StateSpace)


@overload
def unpack(A: SystemLike, B: ArrayLike | None, C: ArrayLike | None,
           D: ArrayLike | None = None, *, names: str = ...,
           with_d: Literal[True] = ...) -> tuple[ArrayLike, ArrayLike, ArrayLike,
                                                ArrayLike | None]: ...


@overload
def unpack(A: SystemLike, B: ArrayLike | None, C: ArrayLike | None,
           D: ArrayLike | None = None, *, names: str = ...,
           with_d: Literal[False]) -> tuple[ArrayLike, ArrayLike, ArrayLike]: ...


def unpack(A: SystemLike, B: ArrayLike | None, C: ArrayLike | None,
           D: ArrayLike | None = None, *, names: str = "A, B, C, D",
           with_d: bool = True) -> (tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike | None]
                                    | tuple[ArrayLike, ArrayLike, ArrayLike]):
    """``(A, B, C, D)`` from matrices or from a ``control.StateSpace`` given as ``A``.

    Parameters
    ----------
    A
        The state matrix, or a ``control.StateSpace`` (then ``B``, ``C``, ``D`` must be None).
    B, C, D
        The other matrices (``D`` may be None: zero feed-through).
    names
        How the caller calls the four arguments (for messages).
    with_d
        Return four matrices (True) or ``(A, B, C)`` only; with ``False`` a system with a
        non-zero D is rejected (the callee has no feed-through).

    Raises
    ------
    ArgumentError
        A ``StateSpace`` together with explicit matrices, a discrete-time system, or a
        non-zero D where the callee has none.
    ArgumentTypeError
        A missing matrix when ``A`` is not a ``StateSpace``.
    """
    first = names.split(",")[0].strip()
    if _is_statespace(A):
        given = [n.strip() for n, v in zip(names.split(",")[1:], (B, C, D)) if v is not None]
        if given:
            raise ArgumentError(f"{first}: a control.StateSpace was given, so "
                                f"{', '.join(given)} must be omitted")
        dt = getattr(A, "dt", 0)
        if dt not in (0, None):
            raise ArgumentError(f"{first}: a continuous-time StateSpace is required, got "
                                f"dt = {dt}")
        a, b, c, d = (np.asarray(getattr(A, k), dtype=float) for k in "ABCD")
        if not with_d:
            if d.size and np.any(d != 0):
                raise ArgumentError(f"{first}: this function takes (A, B, C) only; the "
                                    f"StateSpace has a non-zero D (max |D| = "
                                    f"{float(np.max(np.abs(d))):.3g})")
            return a, b, c
        return a, b, c, d
    if B is None or C is None:
        missing = [n.strip() for n, v in zip(names.split(",")[1:3], (B, C)) if v is None]
        raise ArgumentTypeError(f"{', '.join(missing)}: required unless {first} is a "
                                f"control.StateSpace")
    return (A, B, C, D) if with_d else (A, B, C)
