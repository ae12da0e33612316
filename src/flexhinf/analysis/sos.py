r"""Sum-of-squares certificates of sublevel sets inside the domain of attraction.

A polynomial ``p`` is a sum of squares (SOS) iff ``p(x) = z(x)' G z(x)`` for a vector ``z``
of monomials and a positive semidefinite *Gram matrix* G; matching the coefficients of the
two sides is a set of linear equations in G, so searching for G is a semidefinite program
(SDP, here through cvxpy with Clarabel or SCS).

**Level certificate** (S-procedure / Positivstellensatz multiplier).  For a polynomial
Lyapunov candidate V (V(0) = 0, positive definite quadratic part) and a polynomial closed
loop ``x' = f(x)``, the level c is certified if there are SOS polynomials ``s_1``, ``s_2``
and a polynomial ``lambda`` with

    -grad V . f - eps |x|^2 - s_1 (c - V) - s_2 (R^2 - x'Bx) = sigma_0 in SOS,    (L)
    V - c - eps_R - lambda (R^2 - x'Bx) = sigma_1 in SOS.                          (B)

(L) gives dV/dt <= -eps |x|^2 < 0 on ``{V <= c} ∩ {x'Bx <= R^2} \ {0}``; (B) gives V > c on
the ellipsoid ``x'Bx = R^2`` (B positive definite, default I), so the connected component
of {V <= c} containing 0 lies inside the ellipsoid; together it is compact, forward
invariant and inside the domain of attraction (Lyapunov; thesis Lemma 4.1 with the set
verified instead of estimated).  Without a radius R, (B) and the ``s_2`` term are dropped
and boundedness is the caller's business (e.g. V positive definite and radially
unbounded, such as a quadratic V).  The largest c is found by bisection (the SDP is built
once with c as a cvxpy parameter).

**A posteriori check** (does not trust the solver).  Multiplier Gram matrices are projected
on the PSD cone (eigenvalues clipped at 0), so the multipliers are SOS by construction; the
residual ``r`` of each identity is then recomputed by exact polynomial arithmetic on the
floating-point data (independent of the SDP matrices).  With ``n_a`` the number of entries
(i, j) of the Gram matrix whose monomial ``z_i z_j`` is ``x^a``, spreading ``r_a`` evenly on
them gives a symmetric E with ``z'(G + E)z = p`` and ``||E||_2 <= ||E||_F =
sqrt(sum_a r_a^2 / n_a)``; the identity is therefore exact with the PSD matrix G + E when
``lambda_min(G) > ||E||_F``.  ``margin = lambda_min(G) - ||E||_F`` is reported; the SDP asks for
``G >= delta I`` so that a true certificate has a positive margin.  (The check is in
floating point; rounding in the recomputation is ~1e-16 of the coefficients, far below the
margins reported.)

Registry check (``/work/.library/env/packages/pypi.tsv``): ``sumofsquares`` (over picos +
SymPy), ``sospy`` (a SOSTOOLS port) and ``sosopt`` exist; this module is a small Gram layer
over cvxpy (already a dependency) because the a posteriori check needs the Gram matrices and
monomial bases explicitly and the polynomials come from :class:`~flexhinf.series.Series`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
import scipy.sparse as sps
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, ProblemTooLargeError, SolverError
from ..hji.problem import quadratic_block
from ..series import Series
from ..series.monomials import exponents
from ..validation import check_scalar

if TYPE_CHECKING:
    from cvxpy import Variable

Poly = dict[tuple[int, ...], float]
#: outcome of one SOS certificate (:class:`SOSCertificate`)
CertificateStatus = Literal["verified", "rejected", "infeasible", "solver_failed"]
Status = CertificateStatus  # the name the module used first
#: outcome of a level bisection (:class:`LevelCertificate`)
LevelStatus = Literal["ok", "none_verified", "upper_verified"]
#: largest Gram matrix accepted (monomials in z)
MAX_GRAM = 220


# ------------------------------------------------------------------ polynomials
def poly_from_series(s: Series) -> Poly:
    """Scalar Series -> ``{exponent tuple: coefficient}`` (zeros dropped)."""
    e, c = s.to_monomials()
    return {tuple(int(v) for v in row): float(c[k, 0]) for k, row in enumerate(e)
            if c[k, 0] != 0.0}


def _add(p: Poly, q: Poly, a: float = 1.0) -> Poly:
    out = dict(p)
    for k, v in q.items():
        out[k] = out.get(k, 0.0) + a * v
    return out


def _mul(p: Poly, q: Poly) -> Poly:
    out: Poly = {}
    for k1, v1 in p.items():
        for k2, v2 in q.items():
            k = tuple(a + b for a, b in zip(k1, k2))
            out[k] = out.get(k, 0.0) + v1 * v2
    return out


def _const(n: int, c: float) -> Poly:
    return {(0,) * n: float(c)}


def _norm2(n: int) -> Poly:
    return {tuple(2 if j == i else 0 for j in range(n)): 1.0 for i in range(n)}


def _degree(p: Poly) -> int:
    return max((sum(k) for k, v in p.items() if v != 0.0), default=0)


def basis(n: int, dmin: int, dmax: int) -> NDArray[np.int64]:
    """Monomial exponents of degrees dmin..dmax (lex-descending within a degree)."""
    rows = [exponents(n, d).astype(np.int64) for d in range(dmin, dmax + 1)]
    return np.vstack(rows) if rows else np.zeros((0, n), dtype=np.int64)


def gram_poly(z: NDArray[np.int64], G: NDArray[np.float64]) -> Poly:
    """The polynomial z(x)' G z(x)."""
    out: Poly = {}
    m = len(z)
    for i in range(m):
        for j in range(m):
            if G[i, j] != 0.0:
                k = tuple(int(v) for v in z[i] + z[j])
                out[k] = out.get(k, 0.0) + float(G[i, j])
    return out


# ------------------------------------------------------------------ results
@dataclass(frozen=True, eq=False)
class GramBlock:
    """One Gram matrix of a certificate: ``sigma(x) = z(x)' gram z(x)``."""

    name: str
    basis: NDArray[np.int64]
    gram: NDArray[np.float64]
    min_eig: float


@dataclass(frozen=True, eq=False)
class IdentityCheck:
    """A posteriori check of one identity ``target - multipliers = z' G z``."""

    name: str
    residual: float
    residual_bound: float
    min_eig: float
    margin: float
    verified: bool


@dataclass(frozen=True, eq=False)
class SOSCertificate:
    """SOS certificate of the level ``level`` of V (identities (L) and, with a radius, (B)).

    Attributes
    ----------
    level : float
    status : {"verified", "rejected", "infeasible", "solver_failed"}
        ``verified``: the a posteriori check passes; ``rejected``: the SDP returned a
        solution that fails the check; ``infeasible``: the SDP found no certificate.
    grams : tuple of GramBlock
        sigma_0 (and sigma_1) and the SOS multipliers (projected on the PSD cone).
    free : dict
        Free multipliers (coefficient vectors with their bases), e.g. lambda of (B).
    checks : tuple of IdentityCheck
    margin : float
        min over identities of ``lambda_min(G) - ||E||_F`` (> 0 for a verified certificate).
    residual : float
        max |coefficient| of the identity residuals.
    eps : float
    radius : float | None
    solver, solver_status : str
    seconds : float
    message : str
    """

    level: float
    status: Status
    grams: tuple[GramBlock, ...]
    free: dict[str, tuple[NDArray[np.int64], NDArray[np.float64]]] = field(repr=False)
    checks: tuple[IdentityCheck, ...]
    margin: float
    residual: float
    eps: float
    radius: float | None
    solver: str
    solver_status: str
    seconds: float
    message: str


@dataclass(frozen=True, eq=False)
class LevelCertificate:
    """Largest SOS-certified level found by bisection.

    Attributes
    ----------
    level : float
        Largest level with a verified certificate (0.0 if none).
    certificate : SOSCertificate | None
        The certificate at ``level``.
    upper : float
        Smallest level tried without a verified certificate (the true largest certifiable
        level for these multiplier degrees lies in [level, upper]).
    iterations : int
    seconds : float
    status : {"ok", "none_verified", "upper_verified"}
        ``upper_verified``: even the upper starting level was certified (raise ``c_max``).
    message : str
    """

    level: float
    certificate: SOSCertificate | None
    upper: float
    iterations: int
    seconds: float
    status: LevelStatus
    message: str


# ------------------------------------------------------------------ the program
class Identity:
    """target(c) = sigma (Gram on z) + sum_k s_k g_k(c) + sum_j l_j h_j, coefficientwise."""

    def __init__(self, name: str, n: int, target0: Poly, target1: Poly, z: NDArray[np.int64],
                 sos_terms: list[tuple[str, Poly, Poly, NDArray[np.int64]]],
                 free_terms: list[tuple[str, Poly, NDArray[np.int64]]]):
        self.name, self.n = name, n
        self.target0, self.target1 = target0, target1
        self.z = z
        self.sos_terms = sos_terms
        self.free_terms = free_terms


def _sos_multiplier(s_basis: NDArray[np.int64], S: NDArray[np.float64]) -> Poly:
    return gram_poly(s_basis, S)


def _identity_residual(ident: Identity, c: float, G: NDArray[np.float64],
                       S_list: Sequence[NDArray[np.float64]],
                       l_list: Sequence[NDArray[np.float64]]) -> Poly:
    """target(c) - sum s_k g_k(c) - sum l_j h_j - z'Gz by polynomial arithmetic."""
    p = _add(ident.target0, ident.target1, c)
    for (_name, g0, g1, sb), S in zip(ident.sos_terms, S_list):
        p = _add(p, _mul(_sos_multiplier(sb, S), _add(g0, g1, c)), -1.0)
    for (_name, h, hb), lam in zip(ident.free_terms, l_list):
        lp = {tuple(int(v) for v in hb[k]): float(lam[k]) for k in range(len(hb))}
        p = _add(p, _mul(lp, h), -1.0)
    return _add(p, gram_poly(ident.z, G), -1.0)


def _pair_counts(z: NDArray[np.int64]) -> dict[tuple[int, ...], int]:
    cnt: dict[tuple[int, ...], int] = {}
    for i in range(len(z)):
        for j in range(len(z)):
            k = tuple(int(v) for v in z[i] + z[j])
            cnt[k] = cnt.get(k, 0) + 1
    return cnt


def check_identity(ident: Identity, c: float, G: ArrayLike, S_list: Sequence[ArrayLike],
                   l_list: Sequence[ArrayLike]) -> IdentityCheck:
    """A posteriori check of one identity (module doc): margin = lambda_min(G) - ||E||_F."""
    Ga = np.asarray(G, dtype=float)
    r = _identity_residual(ident, c, Ga, [np.asarray(S, dtype=float) for S in S_list],
                           [np.asarray(lam, dtype=float) for lam in l_list])
    cnt = _pair_counts(ident.z)
    bound2 = 0.0
    uncovered = 0.0
    for k, v in r.items():
        if k in cnt:
            bound2 += v * v / cnt[k]
        else:
            uncovered = max(uncovered, abs(v))
    Eb = math.sqrt(bound2) if uncovered == 0.0 else math.inf
    lmin = float(np.linalg.eigvalsh(0.5 * (Ga + Ga.T)).min()) if len(Ga) else 0.0
    res = max((abs(v) for v in r.values()), default=0.0)
    margin = lmin - Eb
    return IdentityCheck(name=ident.name, residual=res, residual_bound=Eb, min_eig=lmin,
                         margin=margin, verified=bool(margin > 0))


def _project_psd(S: NDArray[np.float64]) -> NDArray[np.float64]:
    S = 0.5 * (S + S.T)
    w, U = np.linalg.eigh(S)
    return (U * np.clip(w, 0.0, None)) @ U.T


def _row(mons: dict[tuple[int, ...], int], k: tuple[int, ...]) -> int:
    """Index of monomial k in the coefficient-matching rows (added if new)."""
    return mons.setdefault(k, len(mons))


def _mat(entries: list, nrow: int, ncol: int) -> sps.csr_matrix:
    if not entries:
        return sps.csr_matrix((nrow, ncol))
    r_, c_, v_ = zip(*entries)
    return sps.csr_matrix((v_, (r_, c_)), shape=(nrow, ncol))


class SOSProgram:
    """cvxpy program for a list of identities sharing the level parameter c."""

    def __init__(self, identities: list[Identity], *, delta: float,
                 objective: tuple[int, int] | None = None):
        import cvxpy as cp
        self.cp = cp
        self.identities = identities
        self.c = cp.Parameter(name="c")
        cons = []
        self.G, self.S, self.L = [], [], []
        for ident in identities:
            mons: dict[tuple[int, ...], int] = {}
            m = len(ident.z)
            if m > MAX_GRAM:
                raise ProblemTooLargeError(
                    f"identity {ident.name}: Gram matrix of {m} monomials exceeds the limit "
                    f"{MAX_GRAM} for the SDP solver; lower the degree of V, of f or of the "
                    f"multipliers")
            G = cp.Variable((m, m), symmetric=True, name=f"G_{ident.name}")
            cons.append(G - delta * np.eye(m) >> 0)
            ent = [(_row(mons, tuple(int(v) for v in ident.z[i] + ident.z[j])), i + j * m)
                   for i in range(m) for j in range(m)]
            terms_fixed, terms_c = [], []  # (matrix-builder, variable)
            Ss, Ls = [], []
            for name, g0, g1, sb in ident.sos_terms:
                ms = len(sb)
                S = cp.Variable((ms, ms), symmetric=True, name=f"S_{name}")
                cons.append(S >> 0)
                e0, e1 = [], []
                for i in range(ms):
                    for j in range(ms):
                        base = sb[i] + sb[j]
                        for k, v in g0.items():
                            e0.append((_row(mons, tuple(int(a) for a in base + np.array(k))),
                                       i + j * ms, v))
                        for k, v in g1.items():
                            e1.append((_row(mons, tuple(int(a) for a in base + np.array(k))),
                                       i + j * ms, v))
                terms_fixed.append((e0, S, ms * ms))
                terms_c.append((e1, S, ms * ms))
                Ss.append(S)
            for name, h, hb in ident.free_terms:
                lam = cp.Variable(len(hb), name=f"l_{name}")
                e0 = []
                for i in range(len(hb)):
                    for k, v in h.items():
                        e0.append((_row(mons, tuple(int(a) for a in hb[i] + np.array(k))), i, v))
                terms_fixed.append((e0, lam, len(hb)))
                Ls.append(lam)
            for k in list(ident.target0) + list(ident.target1):
                _row(mons, k)
            nm = len(mons)
            b0 = np.zeros(nm)
            b1 = np.zeros(nm)
            for k, v in ident.target0.items():
                b0[mons[k]] += v
            for k, v in ident.target1.items():
                b1[mons[k]] += v

            AG = _mat([(r_, c_, 1.0) for r_, c_ in ent], nm, m * m)
            lhs = AG @ cp.vec(G, order="F")
            for e, var, nc in terms_fixed:
                flat = cp.vec(var, order="F") if var.ndim == 2 else var
                lhs = lhs + _mat(e, nm, nc) @ flat
            for e, var, nc in terms_c:
                if e:
                    lhs = lhs + self.c * (_mat(e, nm, nc) @ cp.vec(var, order="F"))
            cons.append(lhs == b0 + self.c * b1)
            self.G.append(G)
            self.S.append(Ss)
            self.L.append(Ls)
        obj: cp.Minimize | cp.Maximize
        if objective is None:
            obj = cp.Minimize(0)
        else:
            i_id, j_free = objective
            obj = cp.Maximize(self.L[i_id][j_free][0])
        self.problem = cp.Problem(obj, cons)

    def solve(self, c: float, solver: str) -> tuple[str, float]:
        self.c.value = float(c)
        t0 = time.perf_counter()
        try:
            self.problem.solve(solver=solver)
            st = str(self.problem.status)
        except Exception as exc:  # solver failures are reported, not raised
            st = f"solver_error: {type(exc).__name__}: {exc}"
        return st, time.perf_counter() - t0


def _solved(var: Variable) -> NDArray[np.float64]:
    """The value of a cvxpy variable of a solved program, as a float array."""
    if var.value is None:
        raise SolverError(f"SDP: the solver reported success but left {var.name()} without a "
                          "value")
    return np.asarray(var.value, dtype=float)


def finish_certificate(prog: SOSProgram, c: float, st: str, secs: float, *, solver: str,
                       eps: float, radius: float | None) -> SOSCertificate:
    """Check a solved program a posteriori and wrap it as an :class:`SOSCertificate`."""
    if st not in ("optimal", "optimal_inaccurate"):
        status: Status = "infeasible" if "infeasible" in st else "solver_failed"
        return SOSCertificate(level=c, status=status, grams=(), free={}, checks=(),
                              margin=-math.inf, residual=math.inf, eps=eps, radius=radius,
                              solver=solver, solver_status=st, seconds=secs,
                              message=f"level {c:.6g}: SDP {st}, no certificate")
    grams: list[GramBlock] = []
    checks: list[IdentityCheck] = []
    free: dict[str, tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
    for ident, G, Ss, Ls in zip(prog.identities, prog.G, prog.S, prog.L):
        Gs = _solved(G)
        Gv = 0.5 * (Gs + Gs.T)
        Sp = [_project_psd(_solved(S)) for S in Ss]
        Lv = [_solved(lam) for lam in Ls]
        chk = check_identity(ident, c, Gv, Sp, Lv)
        checks.append(chk)
        grams.append(GramBlock(name=f"sigma_{ident.name}", basis=ident.z, gram=Gv,
                               min_eig=chk.min_eig))
        for (name, _g0, _g1, sb), S, Sv in zip(ident.sos_terms, Ss, Sp):
            Sv0 = _solved(S)
            grams.append(GramBlock(name=name, basis=sb, gram=Sv, min_eig=float(
                np.linalg.eigvalsh(0.5 * (Sv0 + Sv0.T)).min())))
        for (name, _h, hb), lv in zip(ident.free_terms, Lv):
            free[name] = (hb, lv)
    ok = all(ch.verified for ch in checks)
    margin = min(ch.margin for ch in checks)
    res = max(ch.residual for ch in checks)
    status = "verified" if ok else "rejected"
    msg = (f"level {c:.6g}: SDP {st}; a posteriori " + "; ".join(
        f"{ch.name}: lambda_min {ch.min_eig:.3g}, ||E||_F {ch.residual_bound:.3g}, "
        f"max residual {ch.residual:.3g}" for ch in checks) + f" -> {status}")
    return SOSCertificate(level=c, status=status, grams=tuple(grams), free=free,
                          checks=tuple(checks), margin=margin, residual=res, eps=eps,
                          radius=radius, solver=solver, solver_status=st, seconds=secs,
                          message=msg)


# ------------------------------------------------------------------ public entry points
def lyapunov_polys(V: Series, f: Series) -> tuple[int, Poly, Poly]:
    """Validate V, f and return (n, V, dV/dt = grad V . f) as polynomials."""
    if not isinstance(V, Series) or V.shape != ():
        raise ArgumentError(f"V: expected a scalar Series, got {type(V).__name__}"
                            + (f" of shape {V.shape}" if isinstance(V, Series) else ""))
    if not isinstance(f, Series) or f.shape != (f.nvars,) or f.nvars != V.nvars:
        raise ArgumentError(f"f: expected a Series of shape ({V.nvars},) in {V.nvars} "
                            f"variables")
    n = V.nvars
    if V.mindeg < 2:
        raise ArgumentError("V: must vanish to second order at 0 (no constant or linear "
                            "terms)")
    if np.any(f.constant_term() != 0):
        raise ArgumentError("f: f(0) must vanish")
    Vdot = V.gradient().with_order(V.order + f.order).dot(f.with_order(V.order + f.order))
    return n, poly_from_series(V), poly_from_series(Vdot)


def _quadratic_matrix(p: Poly, n: int) -> NDArray[np.float64]:
    M = np.zeros((n, n))
    for k, v in p.items():
        if sum(k) != 2:
            continue
        idx = [i for i in range(n) for _ in range(k[i])]
        if idx[0] == idx[1]:
            M[idx[0], idx[0]] += v
        else:
            M[idx[0], idx[1]] += v / 2
            M[idx[1], idx[0]] += v / 2
    return M


def ball_poly(n: int, radius: float, ball_matrix: ArrayLike | None = None) -> Poly:
    """The polynomial R^2 - x'Bx (B positive definite, default identity)."""
    R = float(check_scalar("radius", radius, positive=True))
    B = np.eye(n) if ball_matrix is None else np.asarray(ball_matrix, dtype=float)
    if B.shape != (n, n) or not np.all(np.isfinite(B)) or not (
            np.linalg.eigvalsh(0.5 * (B + B.T)).min() > 0):
        raise ArgumentError(f"ball_matrix: expected a positive definite ({n}, {n}) matrix, "
                            f"got shape {B.shape}")
    return _add(_const(n, R * R), poly_from_series(
        Series(n, 2, [None, None, quadratic_block(0.5 * (B + B.T))], shape=())), -1.0)


def even_up(d: int) -> int:
    """The smallest even integer >= d."""
    return d + (d % 2)


class LevelProblem:
    """The SDP of identities (L) (and (B) with a radius) for V and f, built once.

    Parameters
    ----------
    V, f
        Scalar Series V (degrees >= 2) and vector Series f (f(0) = 0) in n variables.
    radius
        R of (L)-(B); ``None``: no ball (see module doc).
    ball_matrix
        B of the ball ``x'Bx <= R^2`` that replaces ``|x| <= R`` (default identity); e.g.
        the P of V_2 so that the ball follows the scaling of the states.
    multiplier_degree
        Degree of s_1 (even, >= 2; default: the smallest that balances (L)).
    eps_rel
        eps = eps_rel * lambda_min of the quadratic part of -dV/dt (must be positive
        definite: V a strict Lyapunov function of the linearisation).
    delta_rel
        Gram matrices of sigma are asked to satisfy G >= delta I, delta = delta_rel times
        the largest coefficient of dV/dt.
    solver
        cvxpy solver name (``"CLARABEL"`` or ``"SCS"``).
    """

    def __init__(self, V: Series, f: Series, *, radius: float | None = None,
                 ball_matrix: ArrayLike | None = None,
                 multiplier_degree: int | None = None, eps_rel: float = 1e-3,
                 delta_rel: float = 1e-7, solver: str = "CLARABEL"):
        n, Vp, Vdp = lyapunov_polys(V, f)
        self.n, self.V, self.Vdot = n, Vp, Vdp
        self.solver = str(solver)
        H = -_quadratic_matrix(Vdp, n)
        lmin = float(np.linalg.eigvalsh(H).min())
        if not lmin > 0:
            raise ArgumentError(
                f"V: dV/dt is not negative definite to second order (smallest eigenvalue of "
                f"its quadratic part {-lmin:.4g} >= 0); no level of V can be certified -- use "
                f"a strict Lyapunov function of the linearisation (e.g. Zubov's V_2)")
        eps = float(check_scalar("eps_rel", eps_rel, positive=True)) * lmin
        scale = max(abs(v) for v in Vdp.values())
        delta = float(check_scalar("delta_rel", delta_rel, nonnegative=True)) * scale
        dv, dvd = _degree(Vp), _degree(Vdp)
        ds = multiplier_degree
        if ds is None:
            ds = max(2, even_up(dvd - dv))
        ds = int(check_scalar("multiplier_degree", ds, integer=True, low=2))
        if ds % 2:
            raise ArgumentError(f"multiplier_degree: must be even, got {ds}")
        self.eps, self.delta, self.radius = eps, delta, radius
        top = max(dvd, ds + dv)
        if radius is not None:
            R = float(check_scalar("radius", radius, positive=True))
            ball = ball_poly(n, R, ball_matrix)
            # s_2 of degree dV/dt - 2 (even) lets its -s_2 x'Bx term dominate the top degree
            ds2 = max(ds, even_up(dvd - 2))
            top = max(top, ds2 + 2)
        z = basis(n, 1, (top + 1) // 2)
        sb = basis(n, 1, ds // 2)
        target0 = _add({k: -v for k, v in Vdp.items()}, _norm2(n), -eps)
        negV = {k: -v for k, v in Vp.items()}
        sos_terms = [("s1", negV, _const(n, 1.0), sb)]
        idents = []
        if radius is not None:
            # s_2(0) = 0 is forced by (L) at x = 0, so its basis starts at degree 1
            sos_terms.append(("s2", ball, {}, basis(n, 1, ds2 // 2)))
        idents.append(Identity("L", n, target0, {}, z, sos_terms, []))
        if radius is not None:
            # V - c - eps_R = sigma_1 + lambda (R^2 - x'Bx)
            epsR = 1e-6 * max(abs(v) for v in Vp.values())
            zb = basis(n, 0, (dv + 1) // 2)
            hb = basis(n, 0, 2 * ((dv + 1) // 2) - 2)
            idents.append(Identity("B", n, _add(Vp, _const(n, -epsR)), _const(n, -1.0), zb,
                                    [], [("lambda", ball, hb)]))
        self.program = SOSProgram(idents, delta=delta)

    def certify(self, level: float) -> SOSCertificate:
        """Solve the SDP at level c and check the result a posteriori."""
        c = float(check_scalar("level", level, positive=True))
        st, secs = self.program.solve(c, self.solver)
        return finish_certificate(self.program, c, st, secs, solver=self.solver, eps=self.eps,
                       radius=self.radius)

    def recheck(self, cert: SOSCertificate, level: float) -> SOSCertificate:
        """Re-run the a posteriori check of ``cert``'s Gram matrices at another level
        (a certificate for one level presented as one for another must be rejected)."""
        grams = {g.name: g.gram for g in cert.grams}
        checks = []
        for ident in self.program.identities:
            G = grams[f"sigma_{ident.name}"]
            S = [grams[name] for name, *_ in ident.sos_terms]
            L = [cert.free[name][1] for name, *_ in ident.free_terms]
            checks.append(check_identity(ident, float(level), G, S, L))
        ok = all(ch.verified for ch in checks)
        return SOSCertificate(
            level=float(level), status="verified" if ok else "rejected", grams=cert.grams,
            free=cert.free, checks=tuple(checks), margin=min(ch.margin for ch in checks),
            residual=max(ch.residual for ch in checks), eps=cert.eps, radius=cert.radius,
            solver=cert.solver, solver_status="recheck", seconds=0.0,
            message=f"recheck of the level-{cert.level:.6g} certificate at level {level:.6g}")


def largest_level(V: Series, f: Series, *, c_max: float, rtol: float = 1e-3,
                  max_iter: int = 40, radius: float | None = None,
                  ball_matrix: ArrayLike | None = None, multiplier_degree: int | None = None,
                  eps_rel: float = 1e-3, delta_rel: float = 1e-7,
                  solver: str = "CLARABEL") -> LevelCertificate:
    """Largest level c in (0, c_max] with a verified certificate, by bisection.

    ``radius`` .. ``solver`` are those of :class:`LevelProblem`.  Each bisection step solves
    one SDP and checks it a posteriori; only verified certificates count.
    """
    hi = float(check_scalar("c_max", c_max, positive=True))
    tol = float(check_scalar("rtol", rtol, positive=True))
    prob = LevelProblem(V, f, radius=radius, ball_matrix=ball_matrix,
                        multiplier_degree=multiplier_degree, eps_rel=eps_rel,
                        delta_rel=delta_rel, solver=solver)
    t0 = time.perf_counter()
    top = prob.certify(hi)
    it = 1
    if top.status == "verified":
        return LevelCertificate(level=hi, certificate=top, upper=hi, iterations=it,
                                seconds=time.perf_counter() - t0, status="upper_verified",
                                message=f"c_max = {hi:.6g} itself is certified; raise c_max")
    lo, best = 0.0, None
    while hi - lo > tol * hi and it < max_iter:
        mid = 0.5 * (lo + hi) if lo > 0 else hi / 2
        cert = prob.certify(mid)
        it += 1
        if cert.status == "verified":
            lo, best = mid, cert
        else:
            hi = mid
    secs = time.perf_counter() - t0
    if best is None:
        return LevelCertificate(level=0.0, certificate=None, upper=hi, iterations=it,
                                seconds=secs, status="none_verified",
                                message=f"no level in ({hi:.3g}, c_max] certified and none "
                                        f"below after {it} SDPs")
    return LevelCertificate(level=lo, certificate=best, upper=hi, iterations=it,
                            seconds=secs, status="ok",
                            message=f"certified level {lo:.6g} (not certified: {hi:.6g}) "
                                    f"after {it} SDPs; margin {best.margin:.3g}")
