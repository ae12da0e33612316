r"""Give a problem extra disturbance inputs that do not enter the dynamics (sensor noise).

The observer-based controller (:mod:`flexhinf.hji.output_feedback`) needs measurement noise
as disturbance components that reach the measured output only (``y = h2(x) + k21 w``) and not
the state (``(d f / d w) k21' = 0``).  :func:`with_noise_inputs` appends ``ny`` such
components to any :class:`~flexhinf.hji.problem.HJIProblem`, affine in the inputs or not:
every input power ``C_b`` of the split dynamics is re-indexed from the monomials in
``(u, w)`` to those in ``(u, w, n)`` with zero exponent on the new variables.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ..series import Series
from ..series.monomials import count, exponents, rank
from .problem import HJIProblem


def _embed_split(C: list[Series], nc: int, ny: int) -> list[Series]:
    out: list[Series] = []
    for b, Cb in enumerate(C):
        E = exponents(nc, b).astype(np.int64)
        Ez = np.hstack([E, np.zeros((E.shape[0], ny), np.int64)])
        pos = rank(Ez) if b else np.zeros(E.shape[0], np.int64)
        nb = count(nc + ny, b)
        blocks: list[NDArray[np.float64] | None] = []
        for blk in Cb.blocks:
            if blk is None:
                blocks.append(None)
                continue
            new = np.zeros(blk.shape[:-1] + (nb,), dtype=blk.dtype)
            new[..., pos] = blk
            blocks.append(new)
        out.append(Series(Cb.nvars, Cb.order, blocks, shape=Cb.shape[:-1] + (nb,),
                          dtype=Cb.dtype))
    return out


def with_noise_inputs(problem: HJIProblem, ny: int, *,
                      names: Sequence[str] | None = None) -> HJIProblem:
    """``problem`` with ``ny`` new disturbance components (last) that f does not depend on.

    Parameters
    ----------
    problem : HJIProblem
        Any problem (dynamics affine in the inputs or not).
    ny : int
        Number of noise components to append (>= 1).
    names : sequence of str, optional
        Their names (default ``noise_1 ..``).

    Returns
    -------
    HJIProblem
        Same states, controls, cost; disturbances ``(w, noise)``; the disturbance weight map
        is ``blockdiag(problem.disturbance_map, I)``.
    """
    if isinstance(ny, bool) or not isinstance(ny, int | np.integer) or ny < 1:
        raise ArgumentError(f"ny: expected a number of noise inputs >= 1, got {ny!r}")
    nm = tuple(names) if names is not None else tuple(f"noise_{i + 1}" for i in range(ny))
    if len(nm) != ny:
        raise ArgumentError(f"names: expected {ny} names, got {len(nm)}")
    clash = set(nm) & set(problem.disturbance_names + problem.state_names
                          + problem.control_names)
    if clash:
        raise ArgumentError(f"names: {', '.join(sorted(clash))} already name(s) a variable of "
                            f"the problem")
    base = problem
    nc = base.nc

    def split_fn(D: int) -> list[Series]:
        return _embed_split(base.split(D), nc, int(ny))

    r = base.r + int(ny)
    dmap = np.eye(r)
    dmap[:base.r, :base.r] = base.disturbance_map
    return HJIProblem(n=base.n, m=base.m, r=r, split_fn=split_fn, cost_fn=base.cost,
                      state_names=base.state_names, control_names=base.control_names,
                      disturbance_names=base.disturbance_names + nm,
                      control_map=base.control_map, disturbance_map=dmap,
                      description=base.description + f"; {ny} noise input(s)",
                      exact_order=base.exact_order, max_order=base.max_order)
