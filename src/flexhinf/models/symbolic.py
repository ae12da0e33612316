r"""SymPy export of the nonlinear arm model (same equations as :mod:`flexhinf.models.arm`).

Both kinds (thesis (2.2) and stiffened, :mod:`flexhinf.models.stiffened`) share the
structure M(delta) = M0 + (delta' N delta) e1 e1'; only N differs, so one export serves both.

The mass-matrix inverse is written with the Sherman-Morrison formula,
``M(delta)^-1 = M0^-1 - s g g' / (1 + s g0)`` with ``s = delta' N delta``, ``g = M0^-1 e1``,
so the expressions stay compact rational functions of the state for any number of modes
(no symbolic inversion of M(delta)).  Numeric constants are embedded as SymPy Floats.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ..params import ModelKind
from .arm import ArmModel

Coordinates = Literal["physical", "hamiltonian", "design"]


@dataclass(frozen=True)
class SymbolicModel:
    """``x' = f(x, u)`` as SymPy expressions.

    Attributes
    ----------
    states : tuple of sympy.Symbol
        State symbols in the order of the chosen coordinates.
    control : sympy.Symbol
        The hub torque ``u``.
    f : sympy.Matrix
        Right-hand side (n x 1).
    tip : sympy.Expr
        Tip position (2.9) in rad.
    coordinates : str
        ``"physical"`` (2.10), ``"hamiltonian"`` (2.12) or ``"design"`` (5.3).
    kind : str
        The model's kind, ``"thesis"`` or ``"stiffened"`` (the equations differ only in
        the centrifugal matrix N, embedded numerically).
    """

    states: tuple[sp.Symbol, ...]
    control: sp.Symbol
    f: sp.Matrix
    tip: sp.Expr
    coordinates: Coordinates
    kind: ModelKind = "thesis"

    def lambdify(self) -> Callable[[NDArray[np.float64], float], NDArray[np.float64]]:
        """``sympy.lambdify`` of f as a function ``(x, u) -> ndarray (n,)``."""
        fn = sp.lambdify((self.states, self.control), list(self.f), modules="numpy")

        def call(x: NDArray[np.float64], u: float) -> NDArray[np.float64]:
            return np.array(fn(tuple(x), u), dtype=float)

        return call


def _mat(a: NDArray[np.float64]) -> sp.Matrix:
    return sp.Matrix(a.shape[0], a.shape[1], [sp.Float(float(v), 17) for v in a.ravel()])


def _vec(a: NDArray[np.float64]) -> sp.Matrix:
    return sp.Matrix([sp.Float(float(v), 17) for v in np.ravel(a)])


def symbolic_model(arm: ArmModel, *, coordinates: Coordinates = "physical") -> SymbolicModel:
    """Build the SymPy form of ``arm`` in the requested coordinates.

    Parameters
    ----------
    arm
        Numeric model (its friction setting is respected).
    coordinates
        ``"physical"``: x = [theta, delta, theta', delta'] (2.10);
        ``"hamiltonian"``: [theta, delta, p_theta, p_delta] (2.12);
        ``"design"``: [y, delta, p_theta, p_delta] (5.3), y = theta + K_tip delta.
    """
    if coordinates not in ("physical", "hamiltonian", "design"):
        raise ArgumentError(
            f"coordinates: must be 'physical', 'hamiltonian' or 'design', got {coordinates!r}")
    s_ = arm.structure
    m = s_.m
    M0inv_np, g_np, _, _, _, scal = arm.kernel_consts()
    M0inv, g = _mat(M0inv_np), _vec(g_np)
    g0 = sp.Float(float(scal[0]), 17)
    N = _mat(np.asarray(s_.N))
    Kd = _vec(s_.K)
    Fs = _vec(s_.Fs)
    Fh = sp.Float(float(s_.Fh), 17)
    C = sp.Float(float(s_.C if arm.friction else 0.0), 17)
    kap = sp.Float(float(s_.kappa), 17)
    tip = _vec(s_.tip_rad)
    u = sp.Symbol("u", real=True)
    def syms(fmt: str) -> sp.Matrix:
        return sp.Matrix([sp.Symbol(fmt.format(i), real=True) for i in range(1, m + 1)])

    d = syms("delta{}")
    Nd = N * d
    sval = (d.T * Nd)[0, 0]

    def minv(vec: sp.Matrix) -> sp.Matrix:
        y = M0inv * vec
        return y - g * (sval * y[0] / (1 + sval * g0))

    def fric(w: sp.Expr) -> sp.Expr:
        return C * sp.tanh(kap * w / 2) + Fh * w

    if coordinates == "physical":
        th = sp.Symbol("theta", real=True)
        thd = sp.Symbol("theta_dot", real=True)
        dd = syms("delta{}_dot")
        r0 = u - 2 * thd * (dd.T * Nd)[0, 0] - fric(thd)
        rd = thd**2 * Nd - sp.diag(*Kd) * d - sp.diag(*Fs) * dd
        qdd = minv(sp.Matrix([r0, *rd]))
        states = (th, *d, thd, *dd)
        f = sp.Matrix([thd, *dd, *qdd])
        tip_e = th + (tip.T * d)[0, 0]
    else:
        pth = sp.Symbol("p_theta", real=True)
        pd = syms("p_delta{}")
        if coordinates == "hamiltonian":
            th = sp.Symbol("theta", real=True)
            first = th
        else:
            first = sp.Symbol("y", real=True)
            th = first - (tip.T * d)[0, 0]
        qd = minv(sp.Matrix([pth, *pd]))
        pth_dot = u - fric(qd[0])
        pd_dot = qd[0] ** 2 * Nd - sp.diag(*Kd) * d - sp.diag(*Fs) * sp.Matrix(qd[1:])
        first_dot = qd[0] if coordinates == "hamiltonian" else \
            qd[0] + (tip.T * sp.Matrix(qd[1:]))[0, 0]
        states = (first, *d, pth, *pd)
        f = sp.Matrix([first_dot, *qd[1:], pth_dot, *pd_dot])
        tip_e = th + (tip.T * d)[0, 0]
    return SymbolicModel(states=tuple(states), control=u, f=f, tip=sp.sympify(tip_e),
                         coordinates=coordinates, kind=arm.kind)
