r"""Euler-Bernoulli beam modes of a link clamped at the hub with a tip payload (Ch. 2).

Boundary conditions (2.5)-(2.6), with xi = eta / L0 and primes d/dxi::

    phi(0) = 0,  phi'(0) = 0
    phi''(1)  =  j  beta^4 phi'(1),      j  = J_L / (rho L0^3)
    phi'''(1) = -mu beta^4 phi(1),       mu = M_L / (rho L0)

With phi = C1 (sin - sinh) + C2 (cos - cosh) the tip conditions give Q(beta) [C1, C2]' = 0
and the frequency equation is ``det Q(beta) = 0``, i.e.

    1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b)
      - j b^3 (sin b cosh b + cos b sinh b) + mu j b^4 (1 - cos b cosh b) = 0.

It reduces to the clamped-free equation (2.7), ``1 + cos b cosh b = 0``, only when
M_L = J_L = 0 (the thesis prints (2.7) for the general case).

Numerics: everything is evaluated in the basis
``{sin(b xi), cos(b xi), exp(-b xi), exp(-b (1 - xi))}`` whose coefficients are O(1) for
any b, so shapes are accurate for large b (no cosh/cosh cancellation); the frequency
equation is the determinant of the 4 x 4 boundary matrix in that basis (a non-vanishing
multiple of det Q).  Shapes are normalised by ``int_0^1 phi_i^2 dxi = 1`` (thesis) with
the sign chosen so that ``phi_i(1) > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial.legendre import leggauss
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from .exceptions import ArgumentError
from .params import MAX_MODES, ArmParameters


def frequency_determinant(beta: ArrayLike, mu: float, j: float) -> NDArray[np.float64]:
    """Scaled frequency determinant; zero exactly at the admissible beta (vectorised).

    Parameters
    ----------
    beta
        Positive beta values.
    mu, j
        Dimensionless payload mass M_L / (rho L0) and inertia J_L / (rho L0^3).
    """
    b = np.asarray(beta, dtype=float)
    return np.linalg.det(_boundary_matrix(b, mu, j))


def _basis(b: NDArray[np.float64], x: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """k-th xi-derivative of the 4 basis functions at x (broadcast); shape (..., 4)."""
    bx = b * x
    s, c = np.sin(bx), np.cos(bx)
    e0, e1 = np.exp(-bx), np.exp(-b * (1.0 - x))
    trig = ((s, c), (c, -s), (-s, -c), (-c, s))[k % 4]
    return np.stack((trig[0], trig[1], (-1.0) ** k * e0, e1), axis=-1) * (b**k)[..., None]


def _evaluate(beta: NDArray[np.float64], coef: NDArray[np.float64], xi: NDArray[np.float64],
              k: int) -> NDArray[np.float64]:
    """phi_i^(k)(xi) for coefficient rows ``coef`` (m, 4); shape (m,) + xi.shape."""
    x = np.asarray(xi, dtype=float)
    b = beta.reshape((-1,) + (1,) * x.ndim)
    basis = _basis(b, x[None, ...], k)
    c = coef.reshape((coef.shape[0],) + (1,) * x.ndim + (4,))
    return np.sum(basis * c, axis=-1)


def _boundary_matrix(b: NDArray[np.float64], mu: float, j: float) -> NDArray[np.float64]:
    b = np.asarray(b, dtype=float)
    one, zero = np.ones_like(b), np.zeros_like(b)
    e = np.exp(-b)
    r1 = np.stack((zero, one, one, e), axis=-1)            # phi(0) = 0
    r2 = np.stack((one, zero, -one, e), axis=-1)           # phi'(0) / b = 0
    p0, p1, p2, p3 = (_basis(b, one, k) for k in range(4))
    r3 = (p2 - (j * b**4)[..., None] * p1) / (b**2)[..., None]
    r4 = (p3 + (mu * b**4)[..., None] * p0) / (b**3)[..., None]
    return np.stack((r1, r2, r3, r4), axis=-2)


@lru_cache(maxsize=256)
def frequency_roots(m: int, mu: float, j: float) -> NDArray[np.float64]:
    """First ``m`` positive roots beta_1 < ... < beta_m of the frequency equation.

    The scaled determinant is sampled on a grid of spacing pi/64 (consecutive roots are
    at least ~pi/2 apart for these boundary conditions) and every sign change is refined
    with Brent's method to ~1e-14.
    """
    if not 1 <= m <= MAX_MODES:
        raise ArgumentError(f"m: number of modes must be in 1..{MAX_MODES}, got {m}")
    if mu < 0 or j < 0:
        raise ArgumentError(f"payload ratios must be >= 0, got mu={mu}, j={j}")
    roots: list[float] = []
    hi = (m + 2) * np.pi
    grid = np.linspace(1e-3, hi, int(64 * (m + 2)) + 1)
    while True:
        vals = frequency_determinant(grid, mu, j)
        idx = np.nonzero(np.signbit(vals[:-1]) != np.signbit(vals[1:]))[0]
        roots = [
            brentq(lambda x: float(frequency_determinant(np.array([x]), mu, j)[0]),
                   grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15, maxiter=200)
            for i in idx
        ]
        if len(roots) >= m:
            break
        grid = np.linspace(1e-3, hi * 2, int(128 * (m + 2)) + 1)
        hi *= 2
    out = np.array(roots[:m])
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class ModeSet:
    """Assumed modes of the link and the modal constants of Ch. 2.

    Attributes
    ----------
    beta : ndarray (m,)
        Roots of the frequency equation.
    omega : ndarray (m,)
        Clamped-mode frequencies beta^2 sqrt(EI / (rho L0^4)) [rad/s] (2.3).
    phi_tip, dphi_tip : ndarray (m,)
        phi_i(1) and dphi_i/dxi(1) (dimensionless; slope at the tip is dphi_tip / L0).
    gram : ndarray (m, m)
        int_0^1 phi_i phi_j dxi (identity for clamped-free modes only).
    sigma : ndarray (m,)
        sigma_i = rho L0^2 int_0^1 xi phi_i dxi [kg m].
    k : ndarray (m,)
        Modal stiffness k_i = EI / L0^3 int_0^1 (phi_i'')^2 dxi [N/m].
    modal_mass : ndarray (m,)
        rho L0 (1 + mu phi_i(1)^2 + j phi_i'(1)^2): diagonal of the modal mass [kg].
    mu, j : float
        Payload ratios used in the boundary conditions.
    """

    beta: NDArray[np.float64]
    omega: NDArray[np.float64]
    phi_tip: NDArray[np.float64]
    dphi_tip: NDArray[np.float64]
    gram: NDArray[np.float64]
    sigma: NDArray[np.float64]
    k: NDArray[np.float64]
    modal_mass: NDArray[np.float64]
    mu: float
    j: float
    _coef: NDArray[np.float64]  # (m, 4) basis coefficients, normalised

    @property
    def m(self) -> int:
        """Number of modes."""
        return int(self.beta.size)

    def shape(self, xi: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """phi_i^(derivative)(xi) for every mode; shape (m,) + shape(xi).

        Derivatives are with respect to xi (0..4).
        """
        if derivative not in (0, 1, 2, 3, 4):
            raise ArgumentError(f"derivative: must be 0..4, got {derivative}")
        x = np.asarray(xi, dtype=float)
        if np.any((x < -1e-12) | (x > 1 + 1e-12)):
            raise ArgumentError("xi: must lie in [0, 1]")
        return _evaluate(self.beta, self._coef, x, derivative)


def _quadrature(beta_max: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n = int(64 + 4 * np.ceil(beta_max))
    x, w = leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def compute_modes(params: ArmParameters, m: int | None = None) -> ModeSet:
    """Compute the first ``m`` (default ``params.modes``) assumed modes of the arm."""
    m = params.modes if m is None else m
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or not 1 <= m <= MAX_MODES:
        raise ArgumentError(f"m: number of modes must be an integer in 1..{MAX_MODES}, got {m!r}")
    rho, L0 = params.mass_per_length, params.length
    mu = params.payload_mass / (rho * L0)
    j = params.payload_inertia / (rho * L0**3)
    beta = np.asarray(frequency_roots(int(m), float(mu), float(j)), dtype=float).copy()
    coefs = np.empty((m, 4))
    for i, b in enumerate(beta):
        Q = _boundary_matrix(np.array([b]), mu, j)[0]
        _, _, vt = np.linalg.svd(Q)
        coefs[i] = vt[-1]
    xq, wq = _quadrature(float(beta[-1]))
    norm = np.sqrt(_evaluate(beta, coefs, xq, 0) ** 2 @ wq)
    coefs /= norm[:, None]
    coefs *= np.where(_evaluate(beta, coefs, np.asarray(1.0), 0) < 0, -1.0, 1.0)[:, None]
    phi = _evaluate(beta, coefs, xq, 0)
    d2 = _evaluate(beta, coefs, xq, 2)
    phi_tip = _evaluate(beta, coefs, np.asarray(1.0), 0)
    dphi_tip = _evaluate(beta, coefs, np.asarray(1.0), 1)
    gram = (phi * wq) @ phi.T
    sigma = rho * L0**2 * (phi @ (wq * xq))
    k = params.flexural_rigidity / L0**3 * (d2**2 @ wq)
    omega = beta**2 * np.sqrt(params.flexural_rigidity / (rho * L0**4))
    modal_mass = rho * L0 * (1.0 + mu * phi_tip**2 + j * dphi_tip**2)
    arrays = [beta, omega, phi_tip, dphi_tip, gram, sigma, k, modal_mass, coefs]
    for a in arrays:
        a.setflags(write=False)
    return ModeSet(beta=beta, omega=omega, phi_tip=phi_tip, dphi_tip=dphi_tip, gram=gram,
                   sigma=sigma, k=k, modal_mass=modal_mass, mu=float(mu), j=float(j),
                   _coef=coefs)
