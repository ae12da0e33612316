r"""Linearisation of the n-link arm about a configuration; coupled frequencies per link.

The linear model depends on the configuration: with no gravity every ``theta*`` (with
delta = 0, at rest) is an equilibrium, and ``M(theta*)`` changes with the inner joint angles
(theta_2..theta_n; theta_1 is a symmetry).  :func:`linearize` returns the exact Jacobian at
``x* = [theta*, 0, 0]`` (Coulomb friction linearised to its slope C kappa / 2, as the
single-link model (6.5)) and its modal data:

* the damped poles (eigenvalues of A) with natural frequencies and damping ratios of the
  oscillatory pairs, ordered by frequency;
* the undamped coupled frequencies of the free-joint arm, ``K phi = omega^2 M(theta*) phi``
  (n_links zero frequencies for the rigid motion, then the flexible ones);
* the link each flexible mode belongs to: the link holding the largest share of the mode's
  strain energy ``1/2 k_ij phi_ij^2`` (the per-link attribution used to count plant modes
  per link, docs/multilink.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from .multilink import MultiLinkModel

LinearStatus = Literal["ok", "overdamped_modes"]


@dataclass(frozen=True)
class MultiLinkLinearization:
    """Linear model of the n-link arm at ``theta`` (module docstring).

    Attributes
    ----------
    theta : ndarray (n_links,)
        Configuration linearised about.
    A, B : ndarray
        Jacobians at the equilibrium (physical coordinates [q, q']).
    poles : ndarray (complex)
        Eigenvalues of A.
    omega, zeta : ndarray
        Natural frequencies [rad/s] and damping ratios of the oscillatory pole pairs, by
        increasing frequency.
    omega_undamped : ndarray
        Nonzero undamped coupled frequencies of the free-joint arm [rad/s].
    shapes : ndarray (nq, n_flex)
        Their mode shapes (mass-normalised, ``shapes' M shapes = I``).
    link_of_mode : ndarray of int (n_flex,)
        Link (0-based) with the largest strain-energy share of each flexible mode.
    strain_share : ndarray (n_flex, n_links)
        Strain-energy shares (rows sum to 1).
    status : {"ok", "overdamped_modes"}
        ``overdamped_modes`` when fewer oscillatory pairs than flexible modes exist.
    """

    theta: NDArray[np.float64]
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    poles: NDArray[np.complex128]
    omega: NDArray[np.float64]
    zeta: NDArray[np.float64]
    omega_undamped: NDArray[np.float64]
    shapes: NDArray[np.float64]
    link_of_mode: NDArray[np.int64]
    strain_share: NDArray[np.float64]
    status: LinearStatus

    def modes_of_link(self, i: int) -> NDArray[np.int64]:
        """Indices (into ``omega_undamped``) of the flexible modes attributed to link i."""
        return np.nonzero(self.link_of_mode == i)[0]


def linearize(model: MultiLinkModel, theta: ArrayLike) -> MultiLinkLinearization:
    """Linearise ``model`` about the configuration ``theta`` (module docstring)."""
    x0 = model.equilibrium(theta)
    A, B = model.jacobian(x0, np.zeros(model.n_links))
    poles = np.linalg.eigvals(A).astype(np.complex128)  # complex even if all are real
    tol = 1e-9 * max(1.0, float(np.max(np.abs(poles))))
    osc = poles[poles.imag > tol]
    w = np.abs(osc)
    order = np.argsort(w)
    omega = w[order]
    zeta = -osc.real[order] / omega
    nl, nq = model.n_links, model.nq
    M = model.mass_matrix(x0[:nq])
    Kd = model.stiffness
    w2, V = sla.eigh(np.diag(Kd), M)
    flex = np.argsort(w2)[nl:]
    om_u = np.sqrt(np.maximum(w2[flex], 0.0))
    shapes = V[:, flex]
    energy = 0.5 * Kd[:, None] * shapes**2
    share = np.zeros((flex.size, nl))
    for i in range(nl):
        share[:, i] = energy[model.delta_slice(i)].sum(axis=0)
    share /= share.sum(axis=1, keepdims=True)
    status: LinearStatus = "ok" if omega.size == flex.size else "overdamped_modes"
    return MultiLinkLinearization(theta=x0[:nl].copy(), A=A, B=B, poles=poles, omega=omega,
                                  zeta=zeta, omega_undamped=om_u, shapes=shapes,
                                  link_of_mode=np.argmax(share, axis=1).astype(np.int64),
                                  strain_share=share, status=status)


def frequencies_vs_configuration(model: MultiLinkModel, theta2: ArrayLike, *,
                                 count: int | None = None) -> NDArray[np.float64]:
    """Undamped coupled frequencies [rad/s] for each elbow angle in ``theta2`` (the other
    joints at 0); shape (len(theta2), count) (default: all flexible modes)."""
    th2 = np.atleast_1d(np.asarray(theta2, dtype=float))
    rows = []
    for a in th2:
        th = np.zeros(model.n_links)
        if model.n_links > 1:
            th[1] = a
        lin = linearize(model, th)
        rows.append(lin.omega_undamped[:count] if count else lin.omega_undamped)
    return np.array(rows)


def multilink_summary(model: MultiLinkModel, theta: ArrayLike | None = None) -> dict:
    """What ``flexhinf model --config <multi-link file>`` reports, as plain data."""
    th = np.zeros(model.n_links) if theta is None else np.asarray(theta, dtype=float)
    lin = linearize(model, th)
    links = []
    for i, lm in enumerate(model.links):
        ms = lm.modes
        links.append({"modes": ms.m, "beta": ms.beta, "omega_clamped": ms.omega,
                      "phi_tip": ms.phi_tip, "dphi_tip": ms.dphi_tip, "k": ms.k,
                      "structural_damping": lm.damping, "tip_mass": lm.tip_mass,
                      "tip_inertia": lm.tip_inertia,
                      "coupled_modes": lin.modes_of_link(i)})
    return {"kind": "multilink", "n_links": model.n_links, "modes": list(model.modes),
            "theta": th, "links": links, "coupled_omega_undamped": lin.omega_undamped,
            "coupled_omega": lin.omega, "coupled_zeta": lin.zeta,
            "link_of_mode": lin.link_of_mode, "status": lin.status,
            "units": {"omega": "rad/s", "k": "N/m", "tip_mass": "kg",
                      "tip_inertia": "kg m^2", "theta": "rad"}}


@dataclass(frozen=True)
class MultiLinkSplit:
    """Plant / unmodeled split of the linearised n-link arm with plant modes per link.

    Modal coordinates ``eta = Phi' M q`` (``Phi`` = M-orthonormal rigid basis of the joint
    directions, then the mass-normalised flexible shapes), state ``z = [eta; eta']`` with the
    exact linearisation transformed, ``z' = T A T^-1 z + T B u``.  Plant state
    ``x = [eta_rigid, eta_rigid', (eta_k, eta_k') for the plant modes]``, unmodeled
    ``v = (eta_k, eta_k')`` for the others:

        x' = A_x x + A_xv v + B_x u,   v' = A_vx x + A_v v + B_v u,
        theta - theta* = C_x x + C_v v.

    ``A_xv`` and ``A_vx`` come only from non-proportional damping (joint friction); they
    vanish for an undamped arm.  ``T_x`` / ``T_v`` map a physical state deviation
    ``x_phys - x*`` to x / v.
    """

    theta: NDArray[np.float64]
    plant_modes: tuple[int, ...]
    plant_mode_indices: NDArray[np.int64]
    A_x: NDArray[np.float64]
    A_xv: NDArray[np.float64]
    A_vx: NDArray[np.float64]
    A_v: NDArray[np.float64]
    B_x: NDArray[np.float64]
    B_v: NDArray[np.float64]
    C_x: NDArray[np.float64]
    C_v: NDArray[np.float64]
    T_x: NDArray[np.float64]
    T_v: NDArray[np.float64]

    @property
    def n_x(self) -> int:
        """Plant order."""
        return self.A_x.shape[0]

    @property
    def full(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(A, B, C) of the whole linear model in the [x; v] coordinates."""
        A = np.block([[self.A_x, self.A_xv], [self.A_vx, self.A_v]])
        return A, np.vstack([self.B_x, self.B_v]), np.hstack([self.C_x, self.C_v])


def split_per_link(model: MultiLinkModel, theta: ArrayLike,
                   plant_modes: tuple[int, ...] | list[int]) -> MultiLinkSplit:
    """Split the linearisation at ``theta`` keeping ``plant_modes[i]`` coupled modes of link
    i (the lowest-frequency modes attributed to it, :func:`linearize`).

    Raises
    ------
    ArgumentError
        If ``plant_modes`` does not have one non-negative entry per link, or asks for more
        modes of a link than the model attributes to it.
    """
    from ..exceptions import ArgumentError

    pm = tuple(int(k) for k in plant_modes)
    nl, nq = model.n_links, model.nq
    if len(pm) != nl or any(k < 0 for k in pm):
        raise ArgumentError(f"plant_modes: one integer >= 0 per link ({nl}) expected, got "
                            f"{list(plant_modes)!r}")
    lin = linearize(model, theta)
    keep: list[int] = []
    for i, k in enumerate(pm):
        own = lin.modes_of_link(i)
        if k > own.size:
            raise ArgumentError(f"plant_modes[{i}] = {k}: link {i} has only {own.size} "
                                f"coupled mode(s) in this model (modes per link "
                                f"{list(model.modes)})")
        keep.extend(int(j) for j in own[:k])
    keep_arr = np.array(sorted(keep), dtype=np.int64)
    M = model.mass_matrix(model.equilibrium(lin.theta)[:nq])
    E = np.zeros((nq, nl))
    E[:nl, :nl] = np.eye(nl)
    S = E.T @ M @ E
    ev, U = np.linalg.eigh(S)
    R = E @ (U / np.sqrt(ev)) @ U.T  # M-orthonormal basis of the joint directions
    # rigid directions must be M-orthogonal to the flexible shapes: project them out
    Phi_f = lin.shapes
    R = R - Phi_f @ (Phi_f.T @ M @ R)
    Phi = np.hstack([R, Phi_f])
    Tq = Phi.T @ M
    T = np.block([[Tq, np.zeros_like(Tq)], [np.zeros_like(Tq), Tq]])
    Ti = np.block([[Phi, np.zeros_like(Phi)], [np.zeros_like(Phi), Phi]])
    Az = T @ lin.A @ Ti
    Bz = T @ lin.B
    Cz = np.hstack([Phi[:nl], np.zeros((nl, nq))])  # joint angles
    nf = Phi_f.shape[1]
    xi = list(range(nl)) + [nq + j for j in range(nl)]
    for j in keep_arr:
        xi += [nl + int(j), nq + nl + int(j)]
    vi = []
    for j in range(nf):
        if j not in set(keep_arr.tolist()):
            vi += [nl + j, nq + nl + j]
    xi_a, vi_a = np.array(xi), np.array(vi, dtype=int)
    return MultiLinkSplit(
        theta=lin.theta, plant_modes=pm, plant_mode_indices=keep_arr,
        A_x=Az[np.ix_(xi_a, xi_a)], A_xv=Az[np.ix_(xi_a, vi_a)], A_vx=Az[np.ix_(vi_a, xi_a)],
        A_v=Az[np.ix_(vi_a, vi_a)], B_x=Bz[xi_a], B_v=Bz[vi_a], C_x=Cz[:, xi_a],
        C_v=Cz[:, vi_a], T_x=T[xi_a], T_v=T[vi_a])


@dataclass(frozen=True)
class MultiLinkModalForm:
    """The n-link analogue of the modal model (6.7) (:func:`modal_form`).

    ``X = [y (n), r' (n), (delta_b, delta_b') per coupled flexible mode b]`` with ``y`` the
    tip angles of the links (``y_i = theta_i + phi_i(1) . delta_i / L_i``, each in its own
    base frame), ``r`` the rigid-motion coordinates (``y`` minus the flexible contributions),
    and one companion block (6.6) per coupled mode, ordered by frequency.  ``X' = A X + B u``;
    the flexible blocks enter the plant only through the ``y`` rows (``A`` block upper
    triangular: ``A[flex, :]`` has no entry outside the block's own columns).
    """

    theta: NDArray[np.float64]
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    T: NDArray[np.float64]
    omega: NDArray[np.float64]
    zeta: NDArray[np.float64]
    link_of_mode: NDArray[np.int64]
    block_residual: float

    @property
    def n_links(self) -> int:
        """Number of links (outputs / inputs)."""
        return int(self.B.shape[1])

    def modes_of_link(self, i: int) -> NDArray[np.int64]:
        """Indices (into ``omega``) of link i's coupled modes, lowest first."""
        return np.nonzero(self.link_of_mode == i)[0]

    def block(self, b: int) -> slice:
        """Rows / columns of coupled mode b in X."""
        s = 2 * self.n_links + 2 * b
        return slice(s, s + 2)


def modal_form(model: MultiLinkModel, theta: ArrayLike) -> MultiLinkModalForm:
    """Bring the linearisation at ``theta`` to the form (6.7), one output per link.

    The construction of :func:`flexhinf.models.modal.modal_model` with n outputs: the
    eigen-decomposition of A splits the state into the 2n-dimensional rigid subspace and one
    2-D subspace per complex pole pair (damping included, so the blocks are exactly
    decoupled even with non-proportional joint friction); each flexible block is put in the
    companion form (6.6) with respect to the tip output of the link it belongs to (strain
    energy, :func:`linearize`), scaled so that the link's tip contains ``c delta_b`` with
    ``c`` the tip coefficient ``phi(1) / L`` of the link's assumed mode of the same rank (as
    (2.9)); the rigid coordinates are ``(C_r z, C_r A_r z)`` and ``T_X`` (App. C) replaces
    them by the tip angles.  For one link this is ``modal_model`` (tested).

    Raises
    ------
    ModelError
        Over-damped modes, or a block unobservable from its link's tip.
    """
    from ..exceptions import ModelError
    from .modal import _companion

    lin = linearize(model, theta)
    Ap, Bp = lin.A, lin.B
    nl, nq, n = model.n_links, model.nq, model.n
    nf = nq - nl
    Cy = np.zeros((nl, n))
    for i in range(nl):
        Cy[i, i] = 1.0
        Cy[i, model.delta_slice(i)] = (model.links[i].modes.phi_tip
                                       / model.params.links[i].length)
    lam, W, V = sla.eig(Ap, left=True, right=True)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
    cplx = np.nonzero(lam.imag > tol)[0]
    if cplx.size != nf:
        raise ModelError(f"expected {nf} lightly damped coupled modes (complex pole pairs), "
                         f"found {cplx.size}: some mode is over-damped")
    cplx = cplx[np.argsort(np.abs(lam[cplx]))]
    Kd = model.stiffness
    owner = np.zeros(nf, dtype=np.int64)
    blocks, left_rows = [], []
    for b, k in enumerate(cplx):
        vq = V[:nq, k]
        e = [float(np.sum(Kd[model.delta_slice(i)] * np.abs(vq[model.delta_slice(i)])**2))
             for i in range(nl)]
        owner[b] = int(np.argmax(e))
        blocks.append(np.column_stack([V[:, k].real, V[:, k].imag]))
        left_rows += [W[:, k].conj().real, W[:, k].conj().imag]
    _, _, vh = np.linalg.svd(np.array(left_rows)) if left_rows else (None, None,
                                                                     np.eye(n))
    rigid = vh[-2 * nl:].T
    Vfull = np.column_stack([rigid] + blocks)
    Abd = np.linalg.solve(Vfull, Ap @ Vfull)
    Cbd = Cy @ Vfull
    rank = np.zeros(nl, dtype=int)
    Tc = np.zeros((n, n))
    r = slice(0, 2 * nl)
    Orig = np.vstack([Cbd[:, r], Cbd[:, r] @ Abd[r, r]])
    if abs(np.linalg.det(Orig)) <= 1e-12 * max(1.0, float(np.linalg.norm(Orig)) ** (2 * nl)):
        raise ModelError("the rigid motion is not observable from the tip angles")
    Tc[r, r] = Orig
    coeff = np.zeros(nf)
    for b in range(nf):
        i = owner[b]
        coeff[b] = model.links[i].modes.phi_tip[rank[i]] / model.params.links[i].length
        rank[i] += 1
        sl = slice(2 * nl + 2 * b, 2 * nl + 2 * b + 2)
        Tc[sl, sl] = _companion(Abd[sl, sl], Cbd[i, sl], coeff[b], f"coupled mode {b + 1}")
    Tmodal = Tc @ np.linalg.inv(Vfull)
    # T_X: y = r + sum_b (contribution of block b); in block coordinates zc_b the tip of
    # link i reads Cbd[i, b] Tc_b^-1 zc_b
    TX = np.eye(n)
    for b in range(nf):
        sl = slice(2 * nl + 2 * b, 2 * nl + 2 * b + 2)
        TX[:nl, sl] = Cbd[:, sl] @ np.linalg.inv(Tc[sl, sl])
    T = TX @ Tmodal
    A = T @ Ap @ np.linalg.inv(T)
    B = T @ Bp
    structure = np.zeros((n, n), dtype=bool)
    structure[:nl, :] = True
    structure[nl:2 * nl, nl:2 * nl] = True
    for b in range(nf):
        sl = slice(2 * nl + 2 * b, 2 * nl + 2 * b + 2)
        structure[sl, sl] = True
    structure[:, :nl] = False
    amax = float(np.max(np.abs(A)))
    off = float(np.max(np.abs(A[~structure]))) / amax if (~structure).any() else 0.0
    if off > 1e-8:
        raise ModelError(f"modal block-diagonalisation failed: off-block residual {off:.2e}")
    A = np.where(structure, A, 0.0)
    for b in range(nf):
        s = 2 * nl + 2 * b
        A[s, s:s + 2] = (0.0, 1.0)
    B = np.array(B)
    B[:nl] = 0.0  # the tip angles have relative degree 2
    lamc = lam[cplx]
    om = np.abs(lamc)
    return MultiLinkModalForm(theta=lin.theta, A=A, B=B, T=T, omega=om, zeta=-lamc.real / om,
                              link_of_mode=owner, block_residual=off)
