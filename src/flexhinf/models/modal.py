r"""Linear modal model (6.5)-(6.7) and the plant / unmodeled-dynamics split (6.8)-(6.12).

The model is the *exact* Jacobian of the nonlinear arm at the origin (Coulomb friction
linearised to C_coul kappa / 2, unless the arm was built with ``friction=False``),
brought to the block-diagonal modal form of (6.5) by a similarity transformation
(thesis App. C: "T_2 is a matrix that diagonalizes the resulting representation"):

1. the eigen-decomposition of A splits the state into the 2-D invariant subspace of
   the rigid motion (eigenvalues 0 and -alpha) and one 2-D subspace per deflection
   mode (complex pair, ordered by natural frequency);
2. each 2 x 2 block is put in the companion form of (6.6),
   ``A_0 = [[0, 1], [0, -alpha]]``, ``A_i = [[0, 1], [-omega_i^2, -2 zeta_i omega_i]]``,
   with its coordinates scaled so that the tip output has the form of (2.9)/(6.6):
   ``y = theta_r + sum_i c_i delta_i`` with ``c_i = phi_i(1) / L0`` (rad) or
   ``phi_i(1)`` (m) and the rigid coordinate theta_r contributing 1 (rad) or L0 (m);
3. the transformation T_X of App. C replaces theta_r by the tip position:
   ``X = [y, theta_r', delta_1, delta_1', ..., delta_m, delta_m']`` (6.7).

Because hub damping couples the modes (non-proportional damping), the modal
coordinates are not exactly the physical delta_i; (omega_i, zeta_i) are the natural
frequencies and damping ratios of the *coupled* linearised arm (what Table A.2 /
Table A.3 report), and the poles of the model are exactly -zeta omega +- j omega
sqrt(1 - zeta^2), 0 and -alpha.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ..exceptions import ArgumentError, ModelError
from .arm import ArmModel

TipUnit = Literal["rad", "m"]


@dataclass(frozen=True)
class PlantSplit:
    """Plant (6.11) and unmodeled dynamics (6.12) for first unmodeled mode ``i``.

    ``x = [y, theta', delta_1, delta_1', ..., delta_{i-1}, delta_{i-1}']`` and
    ``v = [delta_i, delta_i', ..., delta_m, delta_m']``.  ``A_v``, ``B_v``, ``C_v`` are empty
    (0 rows) when ``i = m + 1`` (no unmodeled dynamics: the "standard model").
    """

    i: int
    A_x: NDArray[np.float64]
    A_xv: NDArray[np.float64]
    B_x: NDArray[np.float64]
    C_x: NDArray[np.float64]
    A_v: NDArray[np.float64]
    B_v: NDArray[np.float64]
    C_v: NDArray[np.float64]

    @property
    def n_x(self) -> int:
        """Plant order."""
        return int(self.A_x.shape[0])

    @property
    def n_v(self) -> int:
        """Order of the unmodeled dynamics."""
        return int(self.A_v.shape[0])

    def plant_modes(self) -> int:
        """Number of deflection modes kept in the plant (i - 1)."""
        return self.i - 1

    def unmodeled_statespace(self) -> control.StateSpace:
        """(A_v, B_v, C_v, 0) as a ``control.StateSpace`` (6.12)."""
        if self.n_v == 0:
            raise ModelError("no unmodeled dynamics: i = m + 1")
        return control.ss(self.A_v, self.B_v, self.C_v, np.zeros((1, 1)))


@dataclass(frozen=True)
class ModalModel:
    """Linear modal model in the coordinates (6.7).

    Attributes
    ----------
    A, B, C : ndarray
        ``X' = A X + B u``, ``y = C X`` with ``C = e_1`` (tip position first).
    T : ndarray
        ``X = T x_phys`` with x_phys the physical state of (2.10).
    omega, zeta : ndarray (m,)
        Natural frequencies [rad/s] and damping ratios of the coupled deflection modes.
    alpha : float
        Rigid pole: the rigid block is [[0, 1], [0, -alpha]].
    tip_coefficients : ndarray (m,)
        c_i in y = theta_r + sum c_i delta_i (the scaling of the modal coordinates).
    unit : str
        Output unit of y, ``"rad"`` or ``"m"``.
    block_residual : float
        max |off-block entry| / max |A| before the exact zeros were imposed.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    T: NDArray[np.float64]
    omega: NDArray[np.float64]
    zeta: NDArray[np.float64]
    alpha: float
    tip_coefficients: NDArray[np.float64]
    unit: TipUnit
    block_residual: float

    @property
    def m(self) -> int:
        """Number of deflection modes."""
        return int(self.omega.size)

    @property
    def n(self) -> int:
        """State dimension 2 (m + 1)."""
        return int(self.A.shape[0])

    def statespace(self) -> control.StateSpace:
        """The model as ``control.StateSpace(A, B, C, 0)`` with output y (tip)."""
        return control.ss(self.A, self.B, self.C, np.zeros((1, 1)))

    def poles(self) -> NDArray[np.complex128]:
        """Poles implied by (omega, zeta, alpha), sorted like ``np.sort_complex``."""
        p: list[complex] = [0.0, -self.alpha]
        for w, z in zip(self.omega, self.zeta):
            wd = w * np.sqrt(max(0.0, 1.0 - z * z))
            p += [complex(-z * w, wd), complex(-z * w, -wd)]
        return np.sort_complex(np.array(p, dtype=complex))

    def split(self, i: int) -> PlantSplit:
        """Plant / unmodeled split (6.8)-(6.12) with first unmodeled mode ``i`` (1..m+1)."""
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 1 <= i <= self.m + 1:
            raise ArgumentError(
                f"i: first unmodeled mode must be an integer in 1..{self.m + 1} "
                f"(m = {self.m}; i = m + 1 means no unmodeled dynamics), got {i!r}")
        nx = 2 * int(i)
        A, B = self.A, self.B
        if np.any(A[nx:, :nx] != 0.0):
            raise ModelError("A is not block upper triangular (A_vx != 0)")
        A_xv = A[:nx, nx:].copy()
        return PlantSplit(
            i=int(i), A_x=A[:nx, :nx].copy(), A_xv=A_xv, B_x=B[:nx].copy(),
            C_x=self.C[:, :nx].copy(), A_v=A[nx:, nx:].copy(), B_v=B[nx:].copy(),
            C_v=A_xv[:1].copy(),
        )


def _companion(Ab: NDArray[np.float64], c: NDArray[np.float64], scale: float,
               name: str) -> NDArray[np.float64]:
    """T_b with T_b A_b T_b^-1 companion and first coordinate (c . z) / scale."""
    O = np.vstack([c, c @ Ab]) / scale
    if abs(np.linalg.det(O)) <= 1e-12 * max(1.0, float(np.linalg.norm(O)) ** 2):
        raise ModelError(f"{name} is not observable from the tip position: cannot form the "
                         f"companion coordinates of (6.6)")
    return O


def modal_model(arm: ArmModel, *, unit: TipUnit = "rad") -> ModalModel:
    """Linear modal model (6.5)-(6.7) of ``arm`` linearised at the origin.

    Parameters
    ----------
    arm
        The nonlinear arm (its ``friction`` flag decides whether the Coulomb slope
        C_coul kappa / 2 is part of the hub damping).
    unit
        Unit of the tip output y: ``"rad"`` (2.9) or ``"m"`` (6.6).

    Raises
    ------
    ModelError
        If a deflection mode is over-damped (real eigenvalues) or unobservable from the
        tip, so that the block structure of (6.5) does not exist.
    """
    if unit not in ("rad", "m"):
        raise ArgumentError(f"unit: must be 'rad' or 'm', got {unit!r}")
    Ap, Bp = arm.linearization()
    n, m = arm.n, arm.m
    L0 = arm.structure.length
    scale_out = 1.0 if unit == "rad" else L0
    c_out = np.zeros(n)
    c_out[0] = scale_out
    c_out[1:m + 1] = scale_out * arm.structure.tip_rad

    lam, W, V = sla.eig(Ap, left=True, right=True)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
    cplx = np.nonzero(lam.imag > tol)[0]
    if cplx.size != m:
        raise ModelError(
            f"expected {m} lightly damped deflection modes (complex pole pairs), found "
            f"{cplx.size}: some mode is over-damped, so the modal form (6.5) does not apply")
    cplx = cplx[np.argsort(np.abs(lam[cplx]))]
    blocks = []
    left_rows = []
    for k in cplx:
        blocks.append(np.column_stack([V[:, k].real, V[:, k].imag]))
        left_rows += [W[:, k].conj().real, W[:, k].conj().imag]
    # rigid subspace: annihilated by all left eigenvectors of the deflection modes
    _, _, vh = np.linalg.svd(np.array(left_rows))
    rigid = vh[-2:].T
    Vfull = np.column_stack([rigid] + blocks)
    Abd = np.linalg.solve(Vfull, Ap @ Vfull)
    cbd = c_out @ Vfull
    mask = np.zeros((n, n), dtype=bool)
    for b in range(m + 1):
        mask[2 * b:2 * b + 2, 2 * b:2 * b + 2] = True
    amax = float(np.max(np.abs(Abd)))
    off = float(np.max(np.abs(Abd[~mask]))) / amax

    # companion form per block, coordinates scaled like (2.9)
    coeff = np.concatenate([[scale_out], scale_out * arm.structure.tip_rad])
    Tc = np.zeros((n, n))
    for b in range(m + 1):
        sl = slice(2 * b, 2 * b + 2)
        name = "the rigid mode" if b == 0 else f"deflection mode {b}"
        Tc[sl, sl] = _companion(Abd[sl, sl], cbd[sl], coeff[b], name)
    Tmodal = Tc @ np.linalg.inv(Vfull)  # z = Tmodal x_phys
    # App. C: T_X replaces theta_r by y = sum coeff_b z_{2b}
    TX = np.eye(n)
    TX[0, 0::2] = coeff
    T = TX @ Tmodal
    A = T @ Ap @ np.linalg.inv(T)
    B = T @ Bp
    # impose the exact structure of (6.8): rigid pole at 0 (theta is cyclic), blocks
    structure = np.zeros((n, n), dtype=bool)
    structure[0, :] = True
    structure[1, 1] = True
    for b in range(1, m + 1):
        structure[2 * b:2 * b + 2, 2 * b:2 * b + 2] = True
    structure[:, 0] = False
    resid = float(np.max(np.abs(A[~structure]))) / float(np.max(np.abs(A)))
    off = max(off, resid)
    if off > 1e-8:
        raise ModelError(f"modal block-diagonalisation failed: off-block residual {off:.2e}")
    A = np.where(structure, A, 0.0)
    for b in range(1, m + 1):  # exact companion rows
        A[2 * b, 2 * b:2 * b + 2] = (0.0, 1.0)
    B = np.array(B)
    B[0] = 0.0  # tip output has relative degree 2: C B = 0 exactly
    lamc = lam[cplx]
    omega = np.abs(lamc)
    zeta = -lamc.real / omega
    alpha = float(-A[1, 1])
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return ModalModel(A=A, B=B, C=C, T=T, omega=omega, zeta=zeta, alpha=alpha,
                      tip_coefficients=coeff[1:].copy(), unit=unit, block_residual=off)
