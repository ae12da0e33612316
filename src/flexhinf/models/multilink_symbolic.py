r"""SymPy export of the planar n-link arm: the Lagrangian and the equations M(q) q'' = Q.

Derived by SymPy from the kinetic energy itself (not from the compiled closed form of
:mod:`flexhinf.models._multilink_kernels`, so the two are independent derivations of the
same model).  For link i the positions of its material points are ``r(x) = Pi(q) b(x)``
with ``b = [1, x, phi(x / L)]`` and ``Pi = [P_i, R(alpha_i) e1, R(alpha_i) e2 delta_i']``,
so its kinetic energy is ``1/2 tr(Pi' Gamma Pi'^T)`` with the link's Gram matrix Gamma
(:func:`flexhinf.models.multilink.link_gram`); hub rotors and the payload add
``1/2 J alpha'^2``; with the geometric-stiffening option each link adds
``-1/2 alpha_i'^2 delta_i' S_i delta_i``; the elastic energy is ``1/2 sum k delta^2``.
Lagrange's equations give

    M(q) q'' = u_joints - h(q, q') - K q - F q' - C tanh(kappa q' / 2),
    h = (d(M q')/dq) q' - dT/dq.

M(q) is not inverted symbolically (it is a dense nq x nq matrix of trigonometric
polynomials); :attr:`SymbolicMultiLink.mass_matrix` and :attr:`forcing` are exported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from numpy.typing import NDArray

from .multilink import MultiLinkModel, link_gram


@dataclass(frozen=True)
class SymbolicMultiLink:
    """Equations of motion of a :class:`MultiLinkModel` as SymPy expressions.

    Attributes
    ----------
    q, qd : tuple of sympy.Symbol
        Generalized coordinates [theta..., delta...] and their rates.
    u : tuple of sympy.Symbol
        Joint torques.
    kinetic, potential : sympy.Expr
        T(q, q') and V(q).
    mass_matrix : sympy.Matrix
        M(q) = d^2 T / dq'^2 (nq x nq).
    forcing : sympy.Matrix
        Right-hand side Q - h of M q'' = forcing (nq x 1).
    """

    q: tuple
    qd: tuple
    u: tuple
    kinetic: sp.Expr
    potential: sp.Expr
    mass_matrix: sp.Matrix
    forcing: sp.Matrix


def symbolic_multilink(model: MultiLinkModel) -> SymbolicMultiLink:
    """Derive the equations of ``model`` with SymPy (see the module docstring)."""
    p = model.params
    nl, nq = model.n_links, model.nq
    q = sp.symbols(f"q0:{nq}", real=True)
    qd = sp.symbols(f"qd0:{nq}", real=True)
    u = sp.symbols(f"u0:{nl}", real=True)
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)
    A = model.alpha_rows

    def fl(v: float) -> sp.Float:
        return sp.Float(float(v), 17)

    def dt(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, q[j]) * qd[j] for j in range(nq))

    T = sp.Integer(0)
    P = sp.Matrix([0, 0])
    for i, (lk, lm) in enumerate(zip(p.links, model.links, strict=True)):
        al = sum(fl(A[i, j]) * q[j] for j in range(nq) if A[i, j] != 0)
        R = sp.Matrix([[sp.cos(al), -sp.sin(al)], [sp.sin(al), sp.cos(al)]])
        sl = model.delta_slice(i)
        d = [q[j] for j in range(sl.start, sl.stop)]
        cols = [P, R[:, 0]] + [R[:, 1] * dj for dj in d]
        Pi = sp.Matrix.hstack(*cols)
        Pid = Pi.applyfunc(dt)
        tipm = p.links[i + 1].hub_mass if i + 1 < nl else p.payload_mass
        G = sp.Matrix(link_gram(lk, lm, tipm)).applyfunc(fl)
        T += sp.Rational(1, 2) * (Pid * G * Pid.T).trace()
        T += sp.Rational(1, 2) * fl(lk.hub_inertia) * dt(al) ** 2
        if model.stiffening:
            # foreshortening term of the stiffened option: -1/2 alpha_i'^2 d' S_i d
            S = model.geometric_stiffness_matrices()[i]
            T -= sp.Rational(1, 2) * dt(al) ** 2 * sum(
                fl(S[a, b]) * d[a] * d[b] for a in range(len(d)) for b in range(len(d)))
        phi_e = [fl(v) for v in lm.modes.phi_tip]
        P = P + R * sp.Matrix([fl(lk.length), sum(a * b for a, b in zip(phi_e, d, strict=True))])
        if i == nl - 1:
            slope = sum(fl(v / lk.length) * dj for v, dj in zip(lm.modes.dphi_tip, d,
                                                                 strict=True))
            T += sp.Rational(1, 2) * fl(p.payload_inertia) * dt(al + slope) ** 2
    Kd = model.stiffness
    Fd = model.viscous
    V = sp.Rational(1, 2) * sum(fl(Kd[j]) * q[j] ** 2 for j in range(nq) if Kd[j] != 0)
    M = sp.hessian(T, qdv)
    Mqd = M * qdv
    h = Mqd.jacobian(qv) * qdv - sp.Matrix([sp.diff(T, q[j]) for j in range(nq)])
    C, kap = model.coulomb
    Q = []
    for j in range(nq):
        e = -h[j] - fl(Kd[j]) * q[j] - fl(Fd[j]) * qd[j]
        if C[j] != 0:
            e -= fl(C[j]) * sp.tanh(fl(0.5 * kap[j]) * qd[j])
        if j < nl:
            e += u[j]
        Q.append(e)
    return SymbolicMultiLink(q=q, qd=qd, u=u, kinetic=T, potential=V, mass_matrix=M,
                             forcing=sp.Matrix(Q))


def lambdified(sym: SymbolicMultiLink):
    """NumPy callables ``(M(q), forcing(q, qd, u))`` of a symbolic model."""
    Mf = sp.lambdify([sym.q], sym.mass_matrix, modules="numpy")
    Ff = sp.lambdify([sym.q, sym.qd, sym.u], sym.forcing, modules="numpy")

    def rhs(x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        nq = len(sym.q)
        qq, qqd = x[:nq], x[nq:]
        M = np.array(Mf(qq), dtype=float)
        F = np.array(Ff(qq, qqd, u), dtype=float).ravel()
        return np.concatenate([qqd, np.linalg.solve(M, F)])

    return Mf, Ff, rhs
