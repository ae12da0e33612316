r"""Integral action for the observer-based (Isidori-Astolfi) controller.

The Ch. 5 / Ch. 7 state-feedback regulators remove the steady error that Coulomb friction
leaves by an integrator of the tip error, ``x_I' = e`` (thesis (5.9)-(5.14), 5.5.1; (7.26)).
The observer-based controller of :mod:`flexhinf.hji.output_feedback` gets the same integrator
here (``docs/nonlinear-output-feedback.md``, section 5b):

* plant: ``[x; x_I]' = [f(x) + g1 w + g2 u; h2_j(x)]`` with ``h2_j`` the measured output
  that is the regulated error (the tip position minus the reference);
* cost: ``q(x) + rho_I^2 x_I^2`` (``z`` gains the entry ``rho_I x_I``);
* measurement: ``[y; x_I] = [h2(x); x_I] + [[k21, 0], [0, sigma_I]] [w; v_I]``.

The integrator state is computed by the controller from its own input, so it is known to it;
it is treated as a measured state.  The Isidori-Astolfi construction needs a measurement
noise of full row rank, so ``x_I`` is measured with a noise weight ``sigma_I`` (a small
regularisation, a stated design choice; the simulated integrator is exact).  In simulation
the controller carries ``x_I`` as one more state, ``x_I' = y_j`` (the measured, possibly
noisy, tip error), and feeds it to its observer as the last measured output
(:class:`IntegralObserverController`).  At any equilibrium of the closed loop ``x_I' = 0``,
so the measured tip error is zero whatever the friction: the integral-action property.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ..series import Series
from ..validation import check_scalar
from .measurement import Measurement
from .output_feedback import ObserverController
from .problem import HJIProblem, quadratic_block

__all__ = ["IntegralObserverController", "with_integrator"]


def _pad(S: Series, n_new: int, rows: int, cols: int | None) -> Series:
    """Embed ``S`` (series in n variables, components (n, k) or (n,)) into ``n_new``
    variables (the old ones first) and pad the component axes with zeros to
    ``(rows, cols)``."""
    E = S.embed(n_new, list(range(S.nvars)))
    blocks: list[NDArray[np.float64] | None] = []
    for b in E.blocks:
        if b is None:
            blocks.append(None)
            continue
        shape = (b.shape[0], rows) + (() if cols is None else (cols,))
        B = np.zeros(shape, dtype=b.dtype)
        B[(slice(None), slice(0, b.shape[1])) + (() if cols is None
                                                 else (slice(0, b.shape[2]),))] = b
        blocks.append(B)
    shape = (rows,) if cols is None else (rows, cols)
    return Series(n_new, E.order, blocks, shape=shape, dtype=E.dtype)


def with_integrator(problem: HJIProblem, measurement: Measurement, *, source: int,
                    weight: float, noise: float) -> tuple[HJIProblem, Measurement]:
    """Augment a measured problem with an integrator of one measured output.

    Parameters
    ----------
    problem, measurement
        The plant ``x' = f + g1 w + g2 u`` (input columns ``[u, w]``) and ``y = h2 + k21 w``.
    source
        Index j of the measured output integrated: ``x_I' = h2_j(x)`` (the tip error).
    weight
        ``rho_I > 0``: the cost gains ``rho_I^2 x_I^2``.
    noise
        ``sigma_I > 0``: noise weight on the measured integrator state (needed for a full
        row rank noise matrix; see the module docstring).

    Returns
    -------
    (HJIProblem, Measurement)
        States ``[x, x_I]``, disturbances ``[w, v_I]``, outputs ``[y, x_I]``.

    Raises
    ------
    ArgumentError
        ``source`` not an index of the measured outputs; non-positive weight or noise.
    """
    ny = measurement.ny
    if isinstance(source, bool) or not isinstance(source, int | np.integer) or not (
            0 <= int(source) < ny):
        raise ArgumentError(f"source: expected the index of a measured output in 0..{ny - 1} "
                            f"({', '.join(measurement.names)}), got {source!r}")
    j = int(source)
    rho = check_scalar("weight", weight, positive=True)
    sig = check_scalar("noise", noise, positive=True)
    n, m, r = problem.n, problem.m, problem.r
    n1, r1, nc1 = n + 1, r + 1, problem.nc + 1

    def split_fn(D: int) -> list[Series]:
        C = problem.split(D)
        f0 = _pad(C[0].reshape((n,)), n1, n1, None)
        hj = measurement.h2(D)[j].embed(n1, list(range(n)))
        blocks = list(f0.blocks)
        for d, b in enumerate(hj.blocks):
            if b is None or d >= len(blocks):
                continue
            bd = blocks[d]
            if bd is None:
                bd = blocks[d] = np.zeros((b.shape[0], n1), dtype=b.dtype)
            bd[:, n] = b
        out = [Series(n1, D, blocks, shape=(n1,)).reshape((n1, 1))]
        for c in C[1:]:
            if c.shape[1] == problem.nc:  # degree 1 in the inputs: one new (zero) column
                out.append(_pad(c, n1, n1, nc1))
            else:  # higher powers of the inputs (zero for affine plants): keep the shape
                out.append(_pad(c, n1, n1, c.shape[1]))
        return out

    Qi = np.zeros((n1, n1))
    Qi[n, n] = rho * rho
    qI = quadratic_block(Qi)

    def cost_fn(D: int) -> Series:
        base = problem.cost(D).embed(n1, list(range(n)))
        extra = Series(n1, D, [None, None, qI] if D >= 2 else [], shape=())
        return base + extra

    dmap = np.zeros((r1, r1))
    dmap[:r, :r] = problem.disturbance_map
    dmap[r, r] = 1.0
    aug = HJIProblem(n=n1, m=m, r=r1, split_fn=split_fn, cost_fn=cost_fn,
                     state_names=problem.state_names + ("x_I",),
                     control_names=problem.control_names,
                     disturbance_names=problem.disturbance_names + ("v_x_I",),
                     control_map=problem.control_map, disturbance_map=dmap,
                     description=(problem.description + f"; integrator x_I' = "
                                  f"{measurement.names[j]} (weight {rho:g}, measured with "
                                  f"noise weight {sig:g})"))

    def h2_fn(D: int) -> Series:
        h = measurement.h2(D)
        H = _pad(h, n1, ny + 1, None)
        xI = Series.variable(n1, n, D)
        blocks = list(H.blocks)
        for d, b in enumerate(xI.blocks):
            if b is None or d >= len(blocks):
                continue
            bd = blocks[d]
            if bd is None:
                bd = blocks[d] = np.zeros((b.shape[0], ny + 1))
            bd[:, ny] = b
        return Series(n1, D, blocks, shape=(ny + 1,))

    k21 = np.zeros((ny + 1, r1))
    k21[:ny, :r] = measurement.k21
    k21[ny, r] = sig
    meas = Measurement(ny=ny + 1, h2_fn=h2_fn, k21=k21,
                       names=measurement.names + ("x_I",))
    return aug, meas


@dataclass(frozen=True, eq=False)
class IntegralObserverController:
    """The observer-based controller of an integrator-augmented plant, in simulator form.

    States ``[xi (n + 1: the estimate of [x, x_I]), x_I]``, inputs the ``ny`` sensors::

        xi'  = F(xi, [y; x_I]),   x_I' = y_source,   u = H(xi)

    Attributes
    ----------
    observer : ObserverController
        The design on the augmented plant (:func:`with_integrator`).
    source : int
        The integrated sensor (index into y).
    """

    observer: ObserverController
    source: int

    def polynomials(self) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64],
                                   NDArray[np.float64]]:
        """``(F_exps (K1, n + 2 + ny), F_coefs (K1, n + 2), H_exps (K2, n + 2), H_coefs)``
        over the variables ``(xi, x_I, y)`` (the contract of
        :meth:`ObserverController.polynomials`: controller states first)."""
        Fe, Fc, He, Hc = self.observer.polynomials()
        n1 = Fc.shape[1]  # n + 1 observer states
        ny = Fe.shape[1] - n1 - 1  # sensors (the last measured output is x_I)
        E = np.c_[Fe[:, :n1], Fe[:, n1 + ny], Fe[:, n1:n1 + ny]]
        C = np.c_[Fc, np.zeros(Fc.shape[0])]
        e_src = np.zeros((1, n1 + 1 + ny), np.int64)
        e_src[0, n1 + 1 + self.source] = 1
        c_src = np.zeros((1, n1 + 1))
        c_src[0, n1] = 1.0
        F_exps = np.ascontiguousarray(np.vstack([E, e_src]), dtype=np.int64)
        F_coefs = np.ascontiguousarray(np.vstack([C, c_src]), dtype=np.float64)
        H_exps = np.ascontiguousarray(np.c_[He, np.zeros(He.shape[0], np.int64)],
                                      dtype=np.int64)
        return F_exps, F_coefs, H_exps, np.ascontiguousarray(Hc, dtype=np.float64)
