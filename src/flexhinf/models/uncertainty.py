r"""Parametric uncertainty of the arm: (5.2), the fractional form (5.6), Delta_AB (6.38)-(6.40).

* (5.2): each uncertain parameter is P_i = P_i0 (1 + w_i).  :class:`UncertainArm` evaluates
  f(x, u, w) for any subset of {payload mass, hub viscous friction, structural damping,
  Coulomb amplitude}.  The payload mass enters M(delta) (and hence M(delta)^-1), so f is
  *not* affine in w.  The assumed modes are kept at the nominal payload (a fixed basis).
* (5.6): for a constant deviation, v = (Delta G, Delta(x)) (u; x) with
  Delta(x) = int_0^1 d Delta f-bar(lambda x) / dx d lambda, in the design coordinates (5.3).
  There G = e_{p_theta} does not depend on any of the four parameters, so Delta G = 0.
* (6.38)-(6.40): Delta_AB = (Delta A_x : Delta A_xv : Delta B_x), the perturbation of the
  linear modal model expressed in the *nominal* modal coordinates (6.7).  The thesis assumes
  the unmodeled rows keep A_vx = 0; a perturbation in general makes Delta A_vx != 0, which is
  reported too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.legendre import leggauss
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, ShapeError
from ..validation import as_float_array
from .arm import ArmModel
from .modal import TipUnit, modal_model

#: the four uncertain parameters of Sec. 5.6.1, in the order of w
UNCERTAIN_PARAMETERS = ("payload_mass", "hub_viscous_friction", "structural_damping",
                        "coulomb_amplitude")


@dataclass(frozen=True)
class UncertainArm:
    """f(x, u, w) of (5.1)-(5.2) for deviations w of a subset of parameters.

    Parameters
    ----------
    arm
        Nominal model.
    parameters
        Names from :data:`UNCERTAIN_PARAMETERS`, in the order of the entries of ``w``.
    """

    arm: ArmModel
    parameters: tuple[str, ...] = UNCERTAIN_PARAMETERS

    def __post_init__(self) -> None:
        params = tuple(self.parameters)
        bad = [p for p in params if p not in UNCERTAIN_PARAMETERS]
        if bad or len(set(params)) != len(params) or not params:
            raise ArgumentError(
                f"parameters: must be distinct names from {UNCERTAIN_PARAMETERS}, got {params}")
        object.__setattr__(self, "parameters", params)

    @property
    def n_w(self) -> int:
        """Number of uncertain parameters."""
        return len(self.parameters)

    def model_at(self, w: Sequence[float] | NDArray[np.float64]) -> ArmModel:
        """The perturbed model for deviations ``w`` (P_i = P_i0 (1 + w_i))."""
        wa = as_float_array("w", w)
        if wa.shape != (self.n_w,):
            raise ShapeError(f"w: expected shape ({self.n_w},) for parameters "
                             f"{self.parameters}, got {wa.shape}")
        return self.arm.perturbed(**{p: float(v) for p, v in zip(self.parameters, wa)})

    def rhs(self, x: ArrayLike, u: float,
            w: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
        """f(x, u, w) in physical coordinates (2.10)."""
        return self.model_at(w).rhs(x, u)

    def rhs_design(self, xd: ArrayLike, u: float,
                   w: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
        """f(x, u, w) in the design coordinates (5.3) of the perturbed model."""
        return self.model_at(w).rhs_design(xd, u)


def fractional_delta(uarm: UncertainArm, w: Sequence[float] | NDArray[np.float64], xd: ArrayLike, *,
                     n_quad: int = 12) -> NDArray[np.float64]:
    """Delta(x) of (5.6) in design coordinates for a constant deviation ``w``.

    ``Delta(x) = int_0^1 d(f-bar_w - f-bar_0)(lambda x)/dx d lambda`` by Gauss-Legendre
    quadrature with ``n_quad`` nodes, so that ``Delta(x) x = f-bar_w(x) - f-bar_0(x)``
    (the identity is exact up to the quadrature error; a test checks it).
    """
    x = as_float_array("xd", xd)
    arm0 = uarm.arm
    if x.shape != (arm0.n,):
        raise ShapeError(f"xd: expected shape ({arm0.n},), got {x.shape}")
    armw = uarm.model_at(w)
    t, wt = leggauss(n_quad)
    t = 0.5 * (t + 1.0)
    wt = 0.5 * wt
    D = np.zeros((arm0.n, arm0.n))
    for lam, c in zip(t, wt):
        D += c * (armw.jacobian_design(lam * x)[0] - arm0.jacobian_design(lam * x)[0])
    return D


@dataclass(frozen=True)
class DeltaAB:
    """Perturbation of the linear modal model in nominal modal coordinates (6.38)-(6.40).

    ``delta_ab = [Delta A_x, Delta A_xv, Delta B_x]``; ``norm`` its largest singular value
    (the thesis's ||Delta_AB||_inf).  ``delta_a_vx`` is the coupling the fractional form
    (6.39) assumes to be zero; ``norm_vx`` its largest singular value.
    """

    delta_a: NDArray[np.float64]
    delta_b: NDArray[np.float64]
    delta_ab: NDArray[np.float64]
    norm: float
    delta_a_v: NDArray[np.float64]
    delta_b_v: NDArray[np.float64]
    delta_a_vx: NDArray[np.float64]
    norm_vx: float
    i: int


def delta_ab(uarm: UncertainArm, w: Sequence[float] | NDArray[np.float64], i: int, *,
             unit: TipUnit = "rad") -> DeltaAB:
    """Delta_AB of (6.40) for deviation ``w`` and first unmodeled mode ``i``."""
    nominal = modal_model(uarm.arm, unit=unit)
    nominal.split(i)  # validates i
    Ap, Bp = uarm.model_at(w).linearization()
    T = nominal.T
    Tinv = np.linalg.inv(T)
    dA = T @ Ap @ Tinv - nominal.A
    dB = T @ Bp - nominal.B
    nx = 2 * int(i)
    dab = np.hstack([dA[:nx, :nx], dA[:nx, nx:], dB[:nx]])
    dvx = dA[nx:, :nx]
    return DeltaAB(delta_a=dA, delta_b=dB, delta_ab=dab,
                   norm=float(np.linalg.norm(dab, 2)) if dab.size else 0.0,
                   delta_a_v=dA[nx:, nx:], delta_b_v=dB[nx:], delta_a_vx=dvx,
                   norm_vx=float(np.linalg.norm(dvx, 2)) if dvx.size else 0.0, i=int(i))
