r"""The sampled form of a dynamic controller: what the generated ``init`` / ``step`` compute.

A controller with states (:class:`~flexhinf.export.data.ControllerData`,
``eta' = F eta + G s + h([s, eta])``, ``u = p([s, eta])``) runs on a computer as a sampled
system.  At each sample (period ``dt``, a run-time parameter of ``step``) it

1. forms ``s_k = y_k - r_k * reference_gain`` from the sensor readings ``y_k`` and the
   reference ``r_k``;
2. outputs ``u_k = p([s_k, eta_k])`` (held by the actuator until the next sample: ZOH);
3. advances its state over ``dt`` with ``s`` held at ``s_k``, by the classical fourth-order
   Runge-Kutta scheme (RK4) in ``N = ceil(dt / h_max)`` equal substeps ``h = dt / N``.

``h_max`` (:func:`max_substep`) is fixed at export time from the controller's linear part:
``h_max = RK4_FRACTION / rho(A_eta)``, with ``A_eta = F + dh/deta(0)`` and ``rho`` its
spectral radius, so ``|lambda h| <= 0.5`` for every eigenvalue: well inside RK4's stability
region (|lambda h| < 2.78 on the real axis) and with a local error of order
``(lambda h)^5 / 120 <= 3e-4`` relative per substep.  For the linear controllers this is the
degree-4 Taylor approximation of the exact ZOH discretisation ``expm(A_eta h)`` per substep.
The same arithmetic (same order of operations) is written in C and in Python, and
:class:`DiscreteController` is the library's reference implementation of it.

Choosing ``dt``: the sampled loop approaches the continuous one as ``dt -> 0`` (the ZOH of u
delays it by about dt / 2); the tests quote the difference at 1 ms on the arm.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, ShapeError
from .data import ControllerData

__all__ = ["RK4_FRACTION", "DiscreteController", "max_substep", "substeps"]

#: |lambda| h_max of the fastest controller eigenvalue (see the module docstring)
RK4_FRACTION = 0.5


def _state_jacobian(ctrl: ControllerData) -> NDArray[np.float64]:
    """``F + dh/deta`` at z = 0 (the degree-1 terms of h in eta)."""
    A = np.array(ctrl.F, dtype=float)
    nm = ctrl.n_meas
    E, C = ctrl.eta_exponents, ctrl.eta_coefficients
    for k in range(E.shape[0]):
        e = E[k]
        if e.sum() == 1 and e[nm:].sum() == 1:
            j = int(np.argmax(e[nm:]))
            A[:, j] += C[k]
    return A


def max_substep(ctrl: ControllerData) -> float:
    """Largest RK4 substep ``h_max = RK4_FRACTION / rho(A_eta)`` [s] (inf without states or
    with a zero linear part)."""
    if ctrl.n_states == 0:
        return math.inf
    rho = float(np.max(np.abs(np.linalg.eigvals(_state_jacobian(ctrl)))))
    return RK4_FRACTION / rho if rho > 0 else math.inf


def substeps(dt: float, h_max: float) -> int:
    """``N = ceil(dt / h_max)`` (>= 1), computed as the generated code does."""
    if math.isinf(h_max):
        return 1
    n = int(dt / h_max)
    if n * h_max < dt:
        n += 1
    return max(n, 1)


class DiscreteController:
    """The sampled controller of the module docstring (NumPy reference implementation).

    Parameters
    ----------
    ctrl
        A controller with states (e.g. ``kind="linear-output"`` or ``"hji-output"``).

    Examples
    --------
    >>> dc = DiscreteController(ctrl)          # doctest: +SKIP
    >>> dc.init()                              # doctest: +SKIP
    >>> u = dc.step(y, r, 1e-3)                # doctest: +SKIP
    """

    def __init__(self, ctrl: ControllerData) -> None:
        if not isinstance(ctrl, ControllerData):
            raise ArgumentError(f"ctrl: expected a ControllerData, got {type(ctrl).__name__}")
        self.ctrl = ctrl
        self.h_max = max_substep(ctrl)
        self.eta = np.zeros(ctrl.n_states)

    def init(self) -> None:
        """Reset the controller state to eta = 0 (the design's initial state)."""
        self.eta = np.zeros(self.ctrl.n_states)

    def _f(self, s: NDArray[np.float64], eta: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.ctrl.eta_dot(np.concatenate([s, eta]))

    def step(self, y: ArrayLike, r: float, dt: float) -> NDArray[np.float64]:
        """One sample: returns ``u_k`` and advances the state over ``dt`` [s].

        Raises
        ------
        ShapeError
            ``y`` without one entry per measurement.
        ArgumentError
            ``dt`` not positive and finite.
        """
        c = self.ctrl
        yy = np.asarray(y, dtype=float).reshape(-1)
        if yy.shape != (c.n_meas,):
            raise ShapeError(f"y: expected {c.n_meas} sensor readings "
                             f"({', '.join(c.input_names[:c.n_meas])}), got {yy.size}")
        h_dt = float(dt)
        if not (math.isfinite(h_dt) and h_dt > 0):
            raise ArgumentError(f"dt: the sample period must be positive and finite, got {dt}")
        s = yy - float(r) * c.reference_gain
        u = c.u(np.concatenate([s, self.eta]))
        if c.n_states:
            n = substeps(h_dt, self.h_max)
            h = h_dt / n
            eta = self.eta
            for _ in range(n):
                k1 = self._f(s, eta)
                k2 = self._f(s, eta + 0.5 * h * k1)
                k3 = self._f(s, eta + 0.5 * h * k2)
                k4 = self._f(s, eta + h * k3)
                eta = eta + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            self.eta = eta
        return np.asarray(u, dtype=float)
