r"""Geometric-stiffness matrices of the assumed modes (centrifugal tension of the link).

The definitions and their derivation are in :mod:`flexhinf.models.stiffened` and
docs/models.md; this module holds only the integrals, so that both
:mod:`flexhinf.models.arm` (which assembles the structure) and
:mod:`flexhinf.models.stiffened` can use them.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.polynomial.legendre import leggauss
from numpy.typing import NDArray

from ..beam import ModeSet, compute_modes
from ..params import ArmParameters


@lru_cache(maxsize=32)
def _gauss(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    x, w = leggauss(n)
    xi, wq = 0.5 * (x + 1.0), 0.5 * w
    xi.setflags(write=False)
    wq.setflags(write=False)
    return xi, wq


def _slopes(modes: ModeSet) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Gauss-Legendre nodes / weights on [0, 1] and phi_i'(xi) there (m, n_quad).

    The integrands are products of two slopes (oscillating at most like 2 beta_m xi)
    with a quadratic weight: 64 + 4 ceil(beta_m) nodes integrate them to round-off.
    """
    xi, wq = _gauss(int(64 + 4 * np.ceil(float(modes.beta[-1]))))
    return xi, wq, modes.shape(xi, 1)


def slope_gram(modes: ModeSet) -> NDArray[np.float64]:
    """``int_0^1 phi_i'(xi) phi_j'(xi) dxi`` (dimensionless): the payload's stiffening per kg.

    ``M_L * slope_gram(modes)`` is the payload part of :func:`geometric_stiffness`
    (the tension M_L L0 theta'^2 acting over the whole link).
    """
    _, wq, d = _slopes(modes)
    out = (d * wq) @ d.T
    out = 0.5 * (out + out.T)
    out.setflags(write=False)
    return out


def link_geometric_stiffness(params: ArmParameters, modes: ModeSet) -> NDArray[np.float64]:
    """Link part of S: ``int_0^1 rho L0 (1 - xi^2) / 2 phi_i' phi_j' dxi`` [kg].

    The geometric stiffness of the link's own centrifugal tension
    ``rho theta'^2 (L0^2 - x^2) / 2`` per unit theta'^2.
    """
    xi, wq, d = _slopes(modes)
    wt = wq * params.mass_per_length * params.length * 0.5 * (1.0 - xi**2)
    out = (d * wt) @ d.T
    out = 0.5 * (out + out.T)
    out.setflags(write=False)
    return out


def geometric_stiffness(params: ArmParameters, modes: ModeSet | None = None) -> NDArray[np.float64]:
    r"""Geometric-stiffness matrix S of the centrifugal tension, per unit theta'^2 [kg].

    ``S_ij = int_0^1 [rho L0 (1 - xi^2) / 2 + M_L] phi_i'(xi) phi_j'(xi) dxi`` (module
    docstring; the tension of a uniform link spinning at theta' with a tip mass).  The
    delta equations of the stiffened model carry ``theta'^2 S delta``.

    Parameters
    ----------
    params
        Arm parameters (rho, L0, M_L are used).
    modes
        Assumed modes; by default ``compute_modes(params)``.
    """
    modes = compute_modes(params) if modes is None else modes
    out = link_geometric_stiffness(params, modes) + params.payload_mass * slope_gram(modes)
    out.setflags(write=False)
    return out


def centrifugal_matrix(params: ArmParameters, modes: ModeSet | None = None) -> NDArray[np.float64]:
    """N = rho L0 G + M_L Phi_e Phi_e' - S of the stiffened model [kg] (m11 = M0_00 + d'Nd)."""
    modes = compute_modes(params) if modes is None else modes
    out = (params.mass_per_length * params.length * np.asarray(modes.gram)
           + params.payload_mass * np.outer(modes.phi_tip, modes.phi_tip)
           - geometric_stiffness(params, modes))
    out = 0.5 * (out + out.T)
    out.setflags(write=False)
    return out
