r"""Full nonlinear single-link flexible manipulator (thesis (2.2), (2.8)-(2.12)).

Equations of motion, generalized coordinates q = [theta, delta_1..delta_m]::

    M(delta) q'' + [n1; n2] + [F_c(theta') + F_h theta'; K_s delta + F_s delta'] = [u; 0]

with (2.8) written for general (not necessarily orthogonal) assumed modes phi_i,
slopes taken with respect to eta = xi L0 (so the payload rotation is
theta + Phi_e'^T delta / L0)::

    m11(delta) = I0 + J0 + J_L + M_L L0^2 + delta' N delta,    N = M_L Phi_e Phi_e'
    m_2        = sigma + M_L L0 Phi_e + (J_L / L0) Phi_e'
    M_3        = rho L0 G + M_L Phi_e Phi_e' + (J_L / L0^2) Phi_e' Phi_e''
    n1 = 2 theta' delta' N delta_dot,     n2 = -theta'^2 N delta

where G_ij = int phi_i phi_j dxi.  For clamped-free modes G = I and these are exactly
(2.8) (whose ``J_L phi'`` terms lack the 1/L0, 1/L0^2 needed for consistent units).  For
the exact clamped-mass modes the orthogonality relation makes M_3 diagonal, so the
off-diagonal ``m_ij`` printed in (2.8) (which omit the rho L0 G_ij part) would be wrong
there.  With ``link_centrifugal=True`` the link's own centrifugal term (omitted by the
thesis) is added: N += rho L0 G.  With ``kind="stiffened"`` the foreshortening of the
link is kept (:mod:`flexhinf.models.stiffened`, docs/models.md): N = rho L0 G + M_L Phi_e
Phi_e' - S with S the geometric-stiffness matrix of the centrifugal tension; everything
else (and every kernel) is the same.  N is then indefinite and M(delta) is positive
definite only while ``1 + (delta' N delta) [M0^-1]_00 > 0`` (:meth:`ArmModel.validity_margin`).

The sigmoid Coulomb friction is F_c = C_coul (2 / (1 + exp(-kappa theta')) - 1)
= C_coul tanh(kappa theta' / 2).  Its Taylor series converges only for
|theta'| < pi / kappa (0.21 rad/s with kappa = 15), which matters for power-series
controllers designed with friction.

State vectors
-------------
physical (2.10)  x  = [theta, delta, theta', delta']           (n = 2 (m + 1))
Hamiltonian (2.12) xh = [theta, delta, p_theta, p_delta],  p = M(delta) q'   (2.11)
design (5.3)     xd = [y, delta, p_theta, p_delta],  y = theta + K_tip delta   (rad)

In the Hamiltonian and design coordinates the input vector field is the constant
e_{p_theta}: p_theta' = u - F_c - F_h theta', p_delta' = theta'^2 N delta - K delta - F_s delta'.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..beam import ModeSet, compute_modes
from ..exceptions import ArgumentError, PhysicalParameterError, ShapeError
from ..params import MODEL_KINDS, ArmParameters, ModelKind, kind_allowed
from ..validation import as_float_array, check_scalar
from . import _kernels as K
from .geometric import link_geometric_stiffness, slope_gram

TipUnit = Literal["rad", "m"]


@dataclass(frozen=True)
class ArmStructure:
    """Constant matrices of the equations of motion (all SI).

    ``M0 = M0_fixed + payload_mass * M0_per_payload`` separates the part of the mass
    matrix that scales with the payload mass (for parametric uncertainty (5.2));
    likewise ``N = N_fixed + payload_mass * N_per_payload``.
    """

    m: int
    M0: NDArray[np.float64]
    M0_fixed: NDArray[np.float64]
    M0_per_payload: NDArray[np.float64]
    N: NDArray[np.float64]
    N_fixed: NDArray[np.float64]
    N_per_payload: NDArray[np.float64]
    K: NDArray[np.float64]
    Fs: NDArray[np.float64]
    Fh: float
    C: float
    kappa: float
    tip_rad: NDArray[np.float64]  # Phi_e / L0: y = theta + tip_rad . delta   (2.9), rad
    length: float

    @property
    def nq(self) -> int:
        """Number of generalized coordinates m + 1."""
        return self.m + 1

    @property
    def n(self) -> int:
        """State dimension 2 (m + 1)."""
        return 2 * (self.m + 1)


def structural_damping(params: ArmParameters, modes: ModeSet) -> NDArray[np.float64]:
    """Diagonal of F_s per the parameters' damping model (Ch. 2 rule or ratios)."""
    d = params.damping
    if d.model == "sqrt_stiffness":
        return d.coefficient * np.sqrt(modes.k)
    z = np.array([d.ratio(i) for i in range(modes.m)])
    return 2.0 * z * np.sqrt(modes.k * modes.modal_mass)


def build_structure(params: ArmParameters, modes: ModeSet, *,
                    link_centrifugal: bool = False, kind: ModelKind = "thesis") -> ArmStructure:
    """Assemble the constant matrices of (2.8) from parameters and modes.

    ``kind="stiffened"`` subtracts the geometric stiffness S (link part into ``N_fixed``,
    payload part per kg into ``N_per_payload``) and includes the link's centrifugal term
    whatever ``link_centrifugal`` says (:mod:`flexhinf.models.stiffened`).
    """
    m = modes.m
    L0, rho = params.length, params.mass_per_length
    phi, dphi = modes.phi_tip, modes.dphi_tip
    JL = params.payload_inertia
    nq = m + 1
    fixed = np.zeros((nq, nq))
    fixed[0, 0] = params.hub_inertia + params.link_inertia + JL
    fixed[0, 1:] = fixed[1:, 0] = modes.sigma + JL / L0 * dphi
    fixed[1:, 1:] = rho * L0 * modes.gram + JL / L0**2 * np.outer(dphi, dphi)
    per = np.zeros((nq, nq))
    per[0, 0] = L0**2
    per[0, 1:] = per[1:, 0] = L0 * phi
    per[1:, 1:] = np.outer(phi, phi)
    if kind == "stiffened":
        n_fixed = rho * L0 * modes.gram - link_geometric_stiffness(params, modes)
        n_per = np.outer(phi, phi) - slope_gram(modes)
    else:
        n_fixed = rho * L0 * modes.gram if link_centrifugal else np.zeros((m, m))
        n_per = np.outer(phi, phi)
    n_fixed = 0.5 * (n_fixed + n_fixed.T)
    n_per = 0.5 * (n_per + n_per.T)
    ML = params.payload_mass
    arrs = dict(
        M0=fixed + ML * per, M0_fixed=fixed, M0_per_payload=per,
        N=n_fixed + ML * n_per, N_fixed=n_fixed, N_per_payload=n_per,
        K=np.array(modes.k, dtype=float), Fs=structural_damping(params, modes),
        tip_rad=phi / L0,
    )
    for a in arrs.values():
        a.setflags(write=False)
    return ArmStructure(m=m, Fh=params.hub_viscous_friction, C=params.coulomb_amplitude,
                        kappa=params.coulomb_slope, length=L0, **arrs)


def _check_mass_matrix(params: ArmParameters, s: ArmStructure) -> None:
    eig = np.linalg.eigvalsh(s.M0)
    if eig[0] <= 1e-12 * eig[-1]:
        j_beam = params.mass_per_length * params.length**3 / 3.0
        raise PhysicalParameterError([(
            "link_inertia", params.link_inertia,
            f"mass matrix M(0) of (2.8) with {s.m} mode(s) is not positive definite "
            f"(smallest eigenvalue {eig[0]:.4g}); link_inertia must exceed the inertia the "
            f"modes already carry; for a uniform link J0 = rho L0^3 / 3 = {j_beam:.6g} kg m^2",
        )])


@dataclass(frozen=True, eq=False)
class ArmModel:
    """Nonlinear single-link model with ``m`` assumed modes.

    Build with :meth:`from_params`.  All evaluation methods accept a single state
    (shape ``(n,)``) or, in their ``*_batch`` form, ``N`` states ``(N, n)``.

    Attributes
    ----------
    params : ArmParameters
        The parameters the model was built from.
    modes : ModeSet
        Assumed modes (clamped at the hub, payload in the boundary conditions).
    structure : ArmStructure
        Constant matrices.
    friction : bool
        Whether Coulomb friction is included (hub viscous friction always is).
    link_centrifugal : bool
        Whether the link's own centrifugal term rho L0 G is in N (always for "stiffened").
    kind : {"thesis", "stiffened"}
        The equations: the thesis model (2.2) or the stiffened model
        (:mod:`flexhinf.models.stiffened`).  Equal to ``params.kind``.
    """

    params: ArmParameters
    modes: ModeSet
    structure: ArmStructure
    friction: bool = True
    link_centrifugal: bool = False
    kind: ModelKind = "thesis"
    _consts: tuple = field(default=(), repr=False)

    # ----------------------------------------------------------------- building
    @classmethod
    def from_params(cls, params: ArmParameters | None = None, *, modes: int | None = None,
                    friction: bool = True, link_centrifugal: bool = False,
                    kind: ModelKind | None = None) -> ArmModel:
        """Build the model; ``modes`` overrides ``params.modes``, ``kind`` ``params.kind``.

        Parameters
        ----------
        params
            Arm parameters (default: the consistent Table A.1 arm).
        modes
            Number of assumed modes (1..40); ``None`` keeps ``params.modes``.
        friction
            Whether the Coulomb friction sigmoid is included.
        link_centrifugal
            Thesis kind only: add the link's own centrifugal term (the "conventional"
            model without stiffening).  The stiffened kind always has it.
        kind
            ``"thesis"`` or ``"stiffened"``; ``None`` keeps ``params.kind`` (so a
            configuration's ``[model] kind`` is honoured).  The returned model's
            ``params.kind`` is set to the kind used.

        Raises
        ------
        ArgumentError
            If ``kind`` is not one of ``"thesis"``, ``"stiffened"``.
        PhysicalParameterError
            If ``modes`` is outside 1..40 or the mass matrix M(0) is not positive definite.
        """
        params = params or ArmParameters()
        if kind is not None:
            if kind not in MODEL_KINDS:
                raise ArgumentError(f"kind: {kind_allowed(kind)}, got {kind!r}")
            if kind != params.kind:
                params = params.with_(kind=kind)
        if modes is not None:
            params = params.with_(modes=modes)
        ms = compute_modes(params)
        stiff = params.kind == "stiffened"
        s = build_structure(params, ms, link_centrifugal=link_centrifugal, kind=params.kind)
        _check_mass_matrix(params, s)
        obj = cls(params=params, modes=ms, structure=s, friction=friction,
                  link_centrifugal=bool(link_centrifugal or stiff), kind=params.kind)
        object.__setattr__(obj, "_consts", obj._make_consts())
        return obj

    def _make_consts(self) -> tuple:
        s = self.structure
        M0inv = np.linalg.inv(s.M0)
        M0inv = 0.5 * (M0inv + M0inv.T)
        g = M0inv[:, 0].copy()
        scal = np.array([M0inv[0, 0], s.Fh, s.C if self.friction else 0.0, s.kappa])
        return (np.ascontiguousarray(M0inv), g, np.ascontiguousarray(s.N),
                s.K.copy(), s.Fs.copy(), scal)

    def kernel_consts(self) -> tuple:
        """Packed constants for the compiled kernels in :mod:`flexhinf.models._kernels`."""
        return self._consts

    @property
    def m(self) -> int:
        """Number of deflection modes."""
        return self.structure.m

    @property
    def n(self) -> int:
        """State dimension 2 (m + 1)."""
        return self.structure.n

    # ----------------------------------------------------------------- checking
    def _state(self, x: ArrayLike, name: str = "x") -> NDArray[np.float64]:
        a = as_float_array(name, x)
        if a.shape != (self.n,):
            raise ShapeError(f"{name}: expected shape ({self.n},) for {self.m} mode(s), "
                             f"got {a.shape}")
        return np.ascontiguousarray(a)

    def _states(self, X: ArrayLike, U: ArrayLike, name: str = "X") -> tuple[NDArray[np.float64],
                                                                            NDArray[np.float64]]:
        a = as_float_array(name, X)
        if a.ndim != 2 or a.shape[1] != self.n:
            raise ShapeError(f"{name}: expected shape (N, {self.n}), got {a.shape}")
        u = as_float_array("U", U)
        if u.ndim == 0:
            u = np.full(a.shape[0], float(u))
        if u.shape != (a.shape[0],):
            raise ShapeError(f"U: expected shape ({a.shape[0]},) or a scalar, got {u.shape}")
        return np.ascontiguousarray(a), np.ascontiguousarray(u)

    # ----------------------------------------------------------------- validity
    def validity_margin(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """``det M(delta) / det M(0) = 1 + (delta' N delta) [M0^-1]_00`` per state.

        M(delta) = M0 + s e1 e1' is positive definite exactly while this is > 0 (matrix
        determinant lemma; M0 is positive definite).  For the thesis kind N is positive
        semi-definite and the margin is >= 1 everywhere; for the stiffened kind it falls
        with deflection and reaching 0 marks the end of the second-order model's
        validity (docs/models.md).  Compiled code can use
        :func:`flexhinf.models._kernels.validity_margin` with :meth:`kernel_consts`
        (or ``1 + s g0`` from the ``s`` returned by ``accel``).

        Parameters
        ----------
        x
            One state (n,) or a batch (N, n) in physical (2.10) or Hamiltonian (2.12)
            coordinates (only delta = x[1:m+1] is used), or deflections alone ((m,) or
            (N, m)).

        Returns
        -------
        float or ndarray (N,)
        """
        a = as_float_array("x", x)
        m = self.m
        if a.ndim not in (1, 2) or a.shape[-1] not in (self.n, m):
            raise ShapeError(f"x: expected shape ({self.n},), (N, {self.n}), ({m},) or "
                             f"(N, {m}), got {a.shape}")
        d = a[..., 1:m + 1] if a.shape[-1] == self.n else a
        s = np.einsum("...i,ij,...j->...", d, self.structure.N, d)
        out = 1.0 + s * self._consts[5][0]
        return float(out) if out.ndim == 0 else out

    def tip_deflection_ratio(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """Tip deflection relative to the link length, ``|Phi_e' delta| / L0``, per state.

        Accepts the same inputs as :meth:`validity_margin` (a state or a batch, or
        deflections alone); the quantity to compare with a stated bound such as 0.1.
        """
        a = as_float_array("x", x)
        m = self.m
        if a.ndim not in (1, 2) or a.shape[-1] not in (self.n, m):
            raise ShapeError(f"x: expected shape ({self.n},), (N, {self.n}), ({m},) or "
                             f"(N, {m}), got {a.shape}")
        d = a[..., 1:m + 1] if a.shape[-1] == self.n else a
        out = np.abs(d @ self.structure.tip_rad)
        return float(out) if out.ndim == 0 else out

    def mass_matrix_definite(self, x: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether M(delta) is positive definite (``validity_margin(x) > 0``), per state."""
        mg = self.validity_margin(x)
        return bool(mg > 0.0) if isinstance(mg, float) else mg > 0.0

    # --------------------------------------------------------------- evaluation
    def mass_matrix(self, delta: ArrayLike) -> NDArray[np.float64]:
        """M(delta) of (2.8)."""
        d = as_float_array("delta", delta)
        if d.shape != (self.m,):
            raise ShapeError(f"delta: expected shape ({self.m},), got {d.shape}")
        M = np.array(self.structure.M0)
        M[0, 0] += d @ self.structure.N @ d
        return M

    def rhs(self, x: ArrayLike, u: float = 0.0) -> NDArray[np.float64]:
        """f(x, u) of (2.10) for one physical state."""
        xs = self._state(x)
        out = np.empty(self.n)
        K.rhs(xs, float(u), self._consts, out)
        return out

    def rhs_batch(self, X: ArrayLike, U: ArrayLike = 0.0) -> NDArray[np.float64]:
        """f(x_k, u_k) for states X (N, n) and inputs U (N,) or a scalar."""
        Xs, Us = self._states(X, U)
        out = np.empty_like(Xs)
        K.rhs_batch(Xs, Us, self._consts, out)
        return out

    def jacobian(self, x: ArrayLike, u: float = 0.0) -> tuple[NDArray[np.float64],
                                                              NDArray[np.float64]]:
        """Analytic Jacobians (A, B) = (df/dx, df/du) at (x, u); B has shape (n, 1)."""
        xs = self._state(x)
        A = np.empty((self.n, self.n))
        B = np.empty(self.n)
        K.jacobian(xs, float(u), self._consts, A, B)
        return A, B.reshape(-1, 1)

    def jacobian_batch(self, X: ArrayLike, U: ArrayLike = 0.0) -> tuple[NDArray[np.float64],
                                                                        NDArray[np.float64]]:
        """Jacobians for N states: A (N, n, n), B (N, n, 1)."""
        Xs, Us = self._states(X, U)
        A = np.empty((Xs.shape[0], self.n, self.n))
        B = np.empty((Xs.shape[0], self.n))
        K.jacobian_batch(Xs, Us, self._consts, A, B)
        return A, B[..., None]

    def tip(self, x: ArrayLike, unit: TipUnit = "rad") -> NDArray[np.float64] | float:
        """Tip position (2.9): theta + Phi_e' delta / L0 [rad], or L0 theta + Phi_e' delta [m].

        Accepts one state (n,) or a batch (N, n).
        """
        a = as_float_array("x", x)
        if a.shape[-1] != self.n or a.ndim > 2:
            raise ShapeError(f"x: expected shape ({self.n},) or (N, {self.n}), got {a.shape}")
        y = a[..., 0] + a[..., 1:self.m + 1] @ self.structure.tip_rad
        if unit == "rad":
            return y
        if unit == "m":
            return self.structure.length * y
        raise ArgumentError(f"unit: must be 'rad' or 'm', got {unit!r}")

    def energy(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """Mechanical energy 1/2 q'' M(delta) q' + 1/2 delta' K delta (single or batch)."""
        a = as_float_array("x", x)
        nq = self.m + 1
        if a.shape[-1] != self.n or a.ndim > 2:
            raise ShapeError(f"x: expected shape ({self.n},) or (N, {self.n}), got {a.shape}")
        q, qd = a[..., :nq], a[..., nq:]
        d = q[..., 1:]
        s = np.einsum("...i,ij,...j->...", d, self.structure.N, d)
        kin = (0.5 * np.einsum("...i,ij,...j->...", qd, self.structure.M0, qd)
               + 0.5 * s * qd[..., 0] ** 2)
        pot = 0.5 * np.einsum("...i,i,...i->...", d, self.structure.K, d)
        return kin + pot

    def friction_torque(self, theta_dot: ArrayLike) -> NDArray[np.float64]:
        """Hub friction F_c(theta') + F_h theta' (N m)."""
        w = np.asarray(theta_dot, dtype=float)
        C = self.structure.C if self.friction else 0.0
        return C * np.tanh(0.5 * self.structure.kappa * w) + self.structure.Fh * w

    # ------------------------------------------------------ coordinate changes
    def to_hamiltonian(self, x: ArrayLike) -> NDArray[np.float64]:
        """Nominal transformation (2.11): [q, q'] -> [q, M(delta) q'] (single or batch)."""
        a = as_float_array("x", x)
        nq = self.m + 1
        q, qd = a[..., :nq], a[..., nq:]
        p = qd @ self.structure.M0
        s = np.einsum("...i,ij,...j->...", q[..., 1:], self.structure.N, q[..., 1:])
        p = np.array(p)
        p[..., 0] += s * qd[..., 0]
        return np.concatenate([q, p], axis=-1)

    def from_hamiltonian(self, xh: ArrayLike) -> NDArray[np.float64]:
        """Inverse of (2.11): [q, p] -> [q, M(delta)^-1 p]."""
        a = as_float_array("xh", xh)
        nq = self.m + 1
        q, p = a[..., :nq], a[..., nq:]
        M0inv, g, N = self._consts[0], self._consts[1], self._consts[2]
        g0 = self._consts[5][0]
        s = np.einsum("...i,ij,...j->...", q[..., 1:], N, q[..., 1:])
        y = p @ M0inv
        qd = y - (s * y[..., 0] / (1.0 + s * g0))[..., None] * g
        return np.concatenate([q, qd], axis=-1)

    def rhs_hamiltonian(self, xh: ArrayLike, u: float = 0.0) -> NDArray[np.float64]:
        """f of (2.12) in Hamiltonian coordinates [theta, delta, p_theta, p_delta]."""
        xs = self._state(xh, "xh")
        out = np.empty(self.n)
        K.rhs_hamiltonian(xs, float(u), self._consts, out)
        return out

    def rhs_hamiltonian_batch(self, XH: ArrayLike, U: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Batched :meth:`rhs_hamiltonian`."""
        Xs, Us = self._states(XH, U, "XH")
        out = np.empty_like(Xs)
        K.rhs_hamiltonian_batch(Xs, Us, self._consts, out)
        return out

    @property
    def design_transform(self) -> NDArray[np.float64]:
        """S with xd = S xh: replaces theta by the tip position y = theta + K_tip delta (5.3)."""
        S = np.eye(self.n)
        S[0, 1:self.m + 1] = self.structure.tip_rad
        return S

    def to_design(self, x: ArrayLike) -> NDArray[np.float64]:
        """Physical state -> design coordinates [y, delta, p_theta, p_delta] of (5.3)."""
        return self.to_hamiltonian(x) @ self.design_transform.T

    def from_design(self, xd: ArrayLike) -> NDArray[np.float64]:
        """Design coordinates (5.3) -> physical state."""
        a = as_float_array("xd", xd)
        xh = a @ np.linalg.inv(self.design_transform).T
        return self.from_hamiltonian(xh)

    def rhs_design(self, xd: ArrayLike, u: float = 0.0) -> NDArray[np.float64]:
        """f-bar(x) + G u of (5.3)-(5.5) in design coordinates; G = e_{p_theta}."""
        xs = self._state(xd, "xd")
        S = self.design_transform
        xh = np.linalg.solve(S, xs)
        return S @ self.rhs_hamiltonian(xh, u)

    @property
    def input_vector_design(self) -> NDArray[np.float64]:
        """Constant input vector field G of (2.12)/(5.4): e_{p_theta}."""
        G = np.zeros(self.n)
        G[self.m + 1] = 1.0
        return G

    def jacobian_hamiltonian(self, xh: ArrayLike, u: float = 0.0) -> tuple[NDArray[np.float64],
                                                                           NDArray[np.float64]]:
        """Analytic Jacobians (A, B) of (2.12) in Hamiltonian coordinates at (xh, u)."""
        xs = self._state(xh, "xh")
        s_ = self.structure
        nq, n = self.m + 1, self.n
        M0inv, g, N = self._consts[0], self._consts[1], self._consts[2]
        g0 = self._consts[5][0]
        C = s_.C if self.friction else 0.0
        d, p = xs[1:nq], xs[nq:]
        sv = float(d @ N @ d)
        c = sv / (1.0 + sv * g0)
        Minv = M0inv - c * np.outer(g, g)
        qd = Minv @ p
        Nd = N @ d
        dqd = np.zeros((nq, n))  # d qd / d xh
        dqd[:, 1:nq] = -2.0 * qd[0] * np.outer(Minv[:, 0], Nd)
        dqd[:, nq:] = Minv
        A = np.zeros((n, n))
        A[:nq] = dqd
        sech2 = 1.0 / np.cosh(0.5 * s_.kappa * qd[0]) ** 2
        A[nq] = -(0.5 * C * s_.kappa * sech2 + s_.Fh) * dqd[0]
        A[nq + 1:] = (2.0 * qd[0] * np.outer(Nd, dqd[0]) - s_.Fs[:, None] * dqd[1:])
        A[nq + 1:, 1:nq] += qd[0] ** 2 * N - np.diag(s_.K)
        B = np.zeros((n, 1))
        B[nq, 0] = 1.0
        return A, B

    def jacobian_design(self, xd: ArrayLike, u: float = 0.0) -> tuple[NDArray[np.float64],
                                                                      NDArray[np.float64]]:
        """Analytic Jacobians (A, B) in the design coordinates (5.3) at (xd, u)."""
        xs = self._state(xd, "xd")
        S = self.design_transform
        Sinv = np.linalg.inv(S)
        A, B = self.jacobian_hamiltonian(Sinv @ xs, u)
        return S @ A @ Sinv, S @ B

    def perturbed(self, *, payload_mass: float = 0.0, hub_viscous_friction: float = 0.0,
                  structural_damping: float = 0.0, coulomb_amplitude: float = 0.0) -> ArmModel:
        """Model with parameters P_i = P_i0 (1 + w_i) (5.2), keeping the nominal mode shapes.

        The keyword values are the relative deviations w_i (e.g. 0.2 for +20 %).  The assumed
        modes stay those of the nominal payload (a fixed basis), so the payload mass enters
        only through M0 and N (for the stiffened kind N includes the payload's geometric
        stiffness -M_L int phi_i' phi_j', which scales with M_L too).  The kind is kept.
        """
        ws = {"payload_mass": payload_mass, "hub_viscous_friction": hub_viscous_friction,
              "structural_damping": structural_damping, "coulomb_amplitude": coulomb_amplitude}
        for k, v in ws.items():
            check_scalar(k, v, low=-1.0)
        s_ = self.structure
        ML = self.params.payload_mass * (1.0 + payload_mass)
        arrs = dict(
            M0=s_.M0_fixed + ML * s_.M0_per_payload, M0_fixed=s_.M0_fixed,
            M0_per_payload=s_.M0_per_payload, N=s_.N_fixed + ML * s_.N_per_payload,
            N_fixed=s_.N_fixed, N_per_payload=s_.N_per_payload, K=s_.K,
            Fs=s_.Fs * (1.0 + structural_damping), tip_rad=s_.tip_rad)
        structure = ArmStructure(m=s_.m, Fh=s_.Fh * (1.0 + hub_viscous_friction),
                                 C=s_.C * (1.0 + coulomb_amplitude), kappa=s_.kappa,
                                 length=s_.length, **arrs)
        params = self.params.with_(
            payload_mass=ML,
            hub_viscous_friction=self.params.hub_viscous_friction * (1.0 + hub_viscous_friction),
            coulomb_amplitude=self.params.coulomb_amplitude * (1.0 + coulomb_amplitude))
        _check_mass_matrix(params, structure)
        obj = ArmModel(params=params, modes=self.modes, structure=structure,
                       friction=self.friction, link_centrifugal=self.link_centrifugal,
                       kind=self.kind)
        object.__setattr__(obj, "_consts", obj._make_consts())
        return obj

    def linearization(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A, B) of (2.10) at the origin, physical coordinates."""
        return self.jacobian(np.zeros(self.n), 0.0)


def default_arm(modes: int = 6, *, kind: ModelKind = "thesis", friction: bool = True,
                link_centrifugal: bool = False) -> ArmModel:
    """The default (consistent Table A.1) arm with ``modes`` modes, of the given ``kind``."""
    check_scalar("modes", modes, integer=True, low=1)
    return ArmModel.from_params(ArmParameters(), modes=int(modes), kind=kind,
                                friction=friction, link_centrifugal=link_centrifugal)
