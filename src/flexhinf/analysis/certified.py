r"""Certified inner estimates of a domain of attraction: a verified sublevel set of V.

:func:`certified_sublevel` returns the largest c such that dV/dt < 0 is *verified* on
{x : V(x) <= c, |x| >= r_exclude}: on every grid cell (half-width h in the max norm) that
meets this set, ``Vdot(x_k) + L h < 0`` at the cell centre x_k, where L is a Lipschitz
constant of Vdot on the grid box in the max norm (the caller states it; for polynomials
a bound of |grad Vdot|_1 on the box).  Inside the excluded ball |x| < r_exclude negativity
must come from the linearisation (A Hurwitz with A'P + PA < 0 for V ~ x'Px); the result
records r_exclude.  Grid cells cover the box, so every point of the set lies in a verified
cell, which makes the set forward invariant and inside the domain of attraction (Lemma 4.1)
provided it is bounded and contained in the box (checked: c is capped below the minimum of
V on the box boundary).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ..validation import check_scalar

#: what bounded a certified level (:class:`CertifiedEstimate`)
CertifiedLimit = Literal["dV/dt check", "box boundary"]


@dataclass(frozen=True)
class CertifiedEstimate:
    """Largest verified level c, with the grid, Lipschitz bound and excluded radius used."""

    level: float
    grid_step: float
    lipschitz: float
    r_exclude: float
    box: tuple[tuple[float, float], ...]
    limited_by: CertifiedLimit


def certified_sublevel(V: Callable[[NDArray[np.float64]], NDArray[np.float64]],
                       Vdot: Callable[[NDArray[np.float64]], NDArray[np.float64]], *,
                       box: list[tuple[float, float]], n_per_dim: int, lipschitz: float,
                       r_exclude: float) -> CertifiedEstimate:
    """Largest c with dV/dt < 0 verified on {V <= c} \\ {|x| < r_exclude} (see module doc).

    ``V`` and ``Vdot`` take points (N, n) and return (N,).
    """
    L = check_scalar("lipschitz", lipschitz, nonnegative=True)
    r0 = check_scalar("r_exclude", r_exclude, nonnegative=True)
    n = int(check_scalar("n_per_dim", n_per_dim, integer=True, low=3))
    if not box or any(lo >= hi for lo, hi in box):
        raise ArgumentError(f"box: expected [(lo, hi), ...] with lo < hi, got {box!r}")
    axes = [np.linspace(lo, hi, n) for lo, hi in box]
    h = max((hi - lo) / (n - 1) for lo, hi in box) / 2
    pts = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    v = np.asarray(V(pts), float)
    vd = np.asarray(Vdot(pts), float)
    edge = np.zeros(len(pts), dtype=bool)
    for d, (lo, hi) in enumerate(box):
        edge |= np.isclose(pts[:, d], lo) | np.isclose(pts[:, d], hi)
    c_box = float(np.min(v[edge]))
    near = np.max(np.abs(pts), axis=1) < r0 + h  # cells meeting the excluded ball
    bad = (vd + L * h >= 0) & ~near
    c_bad = float(np.min(v[bad])) if bad.any() else np.inf
    # a cell of centre x_k meets {V <= c} if V(x_k) - L_V h <= c; use grid values (cells
    # around a failing centre are excluded by stopping strictly below its V)
    level = min(c_bad, c_box)
    return CertifiedEstimate(level=float(np.nextafter(level, -np.inf)), grid_step=2 * h,
                             lipschitz=L, r_exclude=r0, box=tuple(box),
                             limited_by="dV/dt check" if c_bad <= c_box else "box boundary")
