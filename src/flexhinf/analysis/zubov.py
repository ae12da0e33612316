r"""Zubov's equation by power series: estimates of the domain of attraction (thesis Ch. 8).

For a closed loop ``x' = f(x)`` with ``f(0) = 0`` and ``A = f'(0)`` Hurwitz, Zubov's PDE

    grad W(x) . f(x) = -phi(x) (1 - W(x)),     W(0) = 0,                          (Z)

with ``phi`` positive definite (here ``phi = x'Qx``) has a solution with ``0 <= W < 1``
exactly on the domain of attraction and ``W -> 1`` on its boundary.  Two transformations of
the unknown give equations that are *linear* in it and whose truncations behave differently:

* exponential, ``V = -ln(1 - W)``:   ``grad V . f = -phi``            (V -> inf at the boundary)
* rational,    ``V = W / (1 - W)``:  ``grad V . f = -phi (1 + V)``    (Vannelli-Vidyasagar)
* direct,      ``V = W``:            ``grad W . f = -phi (1 - W)``    (Zubov's form (Z))

All three are ``grad V . f = -phi (1 + kappa V)`` with ``kappa = 0, +1, -1``.  With
``V = V_2 + V_3 + ...`` (``V_d`` homogeneous of degree d) and ``f = A x + f_2 + f_3 + ...``:

* degree 2: ``V_2 = x'Px`` with ``A'P + PA = -Q`` (Lyapunov equation; SciPy);
* degree d >= 3: ``grad V_d . A x = -kappa [phi V]_d - sum_{j=2}^{d-1} [grad V_j . f]_d``,
  the same homogeneous Lie-derivative equation as the HJI recursion (3.13), solved by the
  triangular sweep of :class:`flexhinf.hji.lie.LieSolver` (its eigenvalues
  ``sum beta_i lambda_i(A)`` have negative real part, so it is never resonant).

The estimate of order N is the connected component of ``{V_N < c}`` around 0 for the largest
c such that ``dV_N/dt = grad V_N . f < 0`` on it, found by the *sampled* method of
:func:`sampled_level` (rays from the origin; not a certificate -- see
:mod:`flexhinf.analysis.sos` and :mod:`flexhinf.analysis.certified` for certified levels).
On the W scale the level is ``1 - exp(-c)``, ``c / (1 + c)`` or ``c``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import scipy.linalg as sla
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    NotHurwitzError,
    NotPolynomialError,
    ProblemTooLargeError,
)
from ..hji.lie import LieSolver
from ..hji.problem import quadratic_block
from ..series import PolyMap, Series, count
from ..series.sympy_bridge import taylor_from_sympy
from ..validation import check_scalar

Transform = Literal["exponential", "rational", "direct"]
TRANSFORMS: tuple[str, ...] = get_args(Transform)
#: what bounded a sampled level (:class:`LevelEstimate`)
LevelLimit = Literal["dV/dt >= 0", "sampling radius"]
_KAPPA = {"exponential": 0.0, "rational": 1.0, "direct": -1.0}
#: largest series order accepted by :func:`zubov_series`
MAX_ORDER = 40
#: largest number of unknown coefficients accepted by :func:`zubov_series`
MAX_UNKNOWNS = 2_000_000


# ------------------------------------------------------------------ the closed loop
@dataclass(frozen=True, eq=False)
class PolynomialLoop:
    """A closed loop ``x' = f(x)`` in polynomial (or Taylor-truncated) form.

    Attributes
    ----------
    field : Series
        ``f`` (shape ``(n,)``), degrees 1..``degree``; no constant term.
    A : ndarray (n, n)
        Linear part ``f'(0)`` (Hurwitz).
    source : {"polynomial", "taylor"}
        ``"polynomial"``: ``field`` is f exactly; ``"taylor"``: its Taylor polynomial of
        degree ``taylor_order``.
    taylor_order : int | None
    names : tuple of str
    numeric : callable or None
        The exact f on batches ``(P, n) -> (P, n)`` when ``field`` is a Taylor truncation
        (used by the estimates, so they refer to the true loop); ``None``: ``field`` itself.
    """

    field: Series
    A: NDArray[np.float64]
    source: Literal["polynomial", "taylor"]
    taylor_order: int | None
    names: tuple[str, ...] = ()
    numeric: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = dataclasses.field(
        default=None, repr=False)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.field.nvars

    @property
    def degree(self) -> int:
        """Degree of the polynomial field."""
        return self.field.maxdeg

    def rhs(self, X: ArrayLike) -> NDArray[np.float64]:
        """f at points X (P, n) -> (P, n) (the exact f for a Taylor-truncated loop)."""
        Xa = np.atleast_2d(np.asarray(X, dtype=float))
        if self.numeric is not None:
            return np.asarray(self.numeric(Xa), dtype=float).reshape(Xa.shape)
        return PolyMap(*self.field.to_monomials()).batch(Xa)


def _check_equilibrium(field: Series) -> None:
    c0 = field.constant_term() if field.order >= 0 else np.zeros(field.shape)
    if np.any(np.abs(c0) > 0):
        raise ArgumentError(f"f(0) must vanish (the origin must be an equilibrium), got "
                            f"f(0) = {np.array2string(np.asarray(c0), precision=4)}")


def _linear_part(field: Series) -> NDArray[np.float64]:
    n = field.nvars
    return field.block(1).T.copy() if field.order >= 1 else np.zeros((n, n))


def _check_hurwitz(A: NDArray[np.float64]) -> None:
    eigs = np.linalg.eigvals(A)
    if not np.all(eigs.real < 0):
        k = int(np.argmax(eigs.real))
        raise NotHurwitzError(
            f"the equilibrium x = 0 is not exponentially stable: f'(0) has the eigenvalue "
            f"{eigs[k]:.4g} (real part >= 0); Zubov's equation and Lyapunov sublevel sets "
            f"need all eigenvalues in the open left half-plane (eigenvalues: "
            f"{np.array2string(eigs, precision=4)})")


def polynomial_loop(f: Series | PolyMap | Sequence[sp.Expr] | Callable[[Series], Series], *,
                    symbols: Sequence[sp.Symbol] | None = None, nvars: int | None = None,
                    taylor_order: int | None = None,
                    names: Sequence[str] = ()) -> PolynomialLoop:
    """Validate a closed loop ``x' = f(x)`` and bring it to polynomial form.

    Parameters
    ----------
    f
        One of: a :class:`~flexhinf.series.Series` of shape (n,) or a
        :class:`~flexhinf.series.PolyMap` (taken as the exact polynomial field); a sequence of
        SymPy expressions in ``symbols`` (polynomial: exact; otherwise Taylor-expanded to
        ``taylor_order``, and the exact expressions are kept for the estimates); a callable
        mapping a vector :class:`~flexhinf.series.Series` to a Series (needs ``nvars`` and
        ``taylor_order``; treated as non-polynomial).
    taylor_order
        Degree of the Taylor polynomial of a non-polynomial f (required for it); for a
        polynomial f given as Series/PolyMap/SymPy it truncates f when smaller than its degree.

    Raises
    ------
    NotPolynomialError
        f is not polynomial and no ``taylor_order`` is given.
    ArgumentError
        f(0) != 0, bad ``taylor_order``.
    NotHurwitzError
        f'(0) is not Hurwitz (the origin is not an exponentially stable equilibrium).
    ArgumentTypeError
        f of an unsupported type.
    """
    if taylor_order is not None:
        taylor_order = int(check_scalar("taylor_order", taylor_order, integer=True, low=1,
                                        high=MAX_ORDER))
    numeric = None
    source: Literal["polynomial", "taylor"] = "polynomial"
    if isinstance(f, PolyMap):
        if f.n_out != f.n_in:
            raise ArgumentError(f"f: a PolyMap with {f.n_in} inputs must have {f.n_in} "
                                f"outputs, got {f.n_out}")
        field = Series.from_monomials(f.exponents, f.coefficients, max(f.degree, 1))
        names = names or f.names
    elif isinstance(f, Series):
        if f.shape != (f.nvars,):
            raise ArgumentError(f"f: expected a Series of shape ({f.nvars},), got {f.shape}")
        field = f.truncate(max(f.maxdeg, 1))
    elif isinstance(f, (list, tuple, sp.MatrixBase)):
        if symbols is None:
            raise ArgumentError("symbols: required with SymPy expressions")
        syms = list(symbols)
        exprs = [_expression(e, syms, k) for k, e in enumerate(f)]
        if len(exprs) != len(syms):
            raise ArgumentError(f"f: {len(exprs)} expressions for {len(syms)} symbols")
        poly = all(e.is_polynomial(*syms) for e in exprs)
        if poly:
            deg = max([sp.Poly(e, *syms).total_degree() for e in exprs] + [1])
            field = taylor_from_sympy(exprs, syms, deg)
        else:
            if taylor_order is None:
                bad = next(e for e in exprs if not e.is_polynomial(*syms))
                raise NotPolynomialError(
                    f"f: {bad} is not polynomial in {syms}; give taylor_order to use its "
                    f"Taylor polynomial")
            field = taylor_from_sympy(exprs, syms, taylor_order)
            lam = sp.lambdify(syms, exprs, "numpy")

            def numeric(X: NDArray[np.float64]) -> NDArray[np.float64]:
                cols = lam(*X.T)
                return np.column_stack([np.broadcast_to(np.asarray(c, float), X.shape[:1])
                                        for c in cols])
            source = "taylor"
        names = names or tuple(str(s) for s in syms)
    elif callable(f):
        if nvars is None or taylor_order is None:
            raise NotPolynomialError(
                "f: a callable closed loop is treated as non-polynomial and needs nvars and "
                f"taylor_order (got nvars={nvars!r}, taylor_order={taylor_order!r})")
        n = int(check_scalar("nvars", nvars, integer=True, low=1))
        field = f(Series.variables(n, taylor_order))
        if not isinstance(field, Series) or field.shape != (n,):
            raise ArgumentTypeError(f"f: the callable must return a Series of shape ({n},)")
        source = "taylor"
    else:
        raise ArgumentTypeError(f"f: expected a Series, PolyMap, SymPy expressions or a "
                                f"callable on Series, got {type(f).__name__}")
    if taylor_order is not None and field.maxdeg > taylor_order:
        field = field.truncate(taylor_order)
        if source == "polynomial":
            source = "taylor"
    field = Series(field.nvars, max(field.order, 1), field.blocks, shape=field.shape)
    _check_equilibrium(field)
    A = _linear_part(field)
    _check_hurwitz(A)
    return PolynomialLoop(field=field, A=A, source=source,
                          taylor_order=taylor_order if source == "taylor" else None,
                          names=tuple(names), numeric=numeric)


# ------------------------------------------------------------------ the series solve
@dataclass(frozen=True, eq=False)
class ZubovSeries:
    """Power-series solution of the (transformed) Zubov equation to degree ``order``.

    Attributes
    ----------
    value : Series
        V_N (degrees 2..order) in the ``transform`` variable.
    transform : {"exponential", "rational", "direct"}
    order : int
    P : ndarray
        V_2 = x'Px, A'P + PA = -Q.
    Q : ndarray
        phi = x'Qx.
    lyapunov_residual : float
        max |A'P + PA + Q|.
    residual : ndarray
        max |coefficient| of ``grad V_N . f + phi (1 + kappa V_N)`` at degrees 2..order + 1
        (degrees <= order vanish to round-off; degree order + 1 is the first neglected one).
    relative_residual : float
        max over degrees <= order of ``residual`` over the largest coefficient of V_N.
    resonance_margin : float
        min |sum beta_i lambda_i(A)| over the degrees solved.
    status : {"ok", "inaccurate"}
    message : str
    """

    value: Series
    transform: Transform
    order: int
    P: NDArray[np.float64]
    Q: NDArray[np.float64]
    lyapunov_residual: float
    residual: NDArray[np.float64]
    relative_residual: float
    resonance_margin: float
    status: Literal["ok", "inaccurate"]
    message: str

    def value_map(self) -> PolyMap:
        """V_N as a :class:`~flexhinf.series.PolyMap` (compiled batch evaluation)."""
        return PolyMap(*self.value.to_monomials())

    def gradient_map(self) -> PolyMap:
        """grad V_N as a PolyMap (n outputs)."""
        return PolyMap(*self.value.gradient().to_monomials())

    def V(self, X: ArrayLike) -> NDArray[np.float64]:
        """V_N at points (P, n) -> (P,)."""
        return self.value_map().batch(np.atleast_2d(np.asarray(X, float)))[:, 0]

    def gradient(self, X: ArrayLike) -> NDArray[np.float64]:
        """grad V_N at points (P, n) -> (P, n)."""
        return self.gradient_map().batch(np.atleast_2d(np.asarray(X, float)))

    def w_level(self, c: float) -> float:
        """The level c of V_N on Zubov's W scale (0 <= W < 1 on the domain of attraction)."""
        if self.transform == "exponential":
            return float(-np.expm1(-c))
        if self.transform == "rational":
            return float(c / (1.0 + c))
        return float(c)


def _check_Q(Q: ArrayLike | None, n: int) -> NDArray[np.float64]:
    if Q is None:
        return np.eye(n)
    Qa = np.asarray(Q, dtype=float)
    if Qa.shape != (n, n) or not np.all(np.isfinite(Qa)):
        raise ArgumentError(f"Q: expected a finite ({n}, {n}) matrix, got shape {Qa.shape}")
    Qs = 0.5 * (Qa + Qa.T)
    lmin = float(np.linalg.eigvalsh(Qs).min())
    if not lmin > 0:
        raise ArgumentError(f"Q: must be positive definite (phi = x'Qx), smallest eigenvalue "
                            f"{lmin:.4g}")
    return Qs


def zubov_series(loop: PolynomialLoop, order: int, *, transform: Transform = "exponential",
                 Q: ArrayLike | None = None, rtol: float = 1e-8) -> ZubovSeries:
    """Solve ``grad V . f = -x'Qx (1 + kappa V)`` to degree ``order`` (module doc).

    Parameters
    ----------
    loop
        From :func:`polynomial_loop`.
    order
        Degree N of V_N (>= 2; 2 gives the quadratic Lyapunov function of the linearisation).
    transform
        ``"exponential"`` (kappa = 0), ``"rational"`` (kappa = 1) or ``"direct"``
        (kappa = -1, Zubov's W itself).
    Q
        phi = x'Qx (default: identity).

    Raises
    ------
    ArgumentError
        Bad order / transform / Q.
    ProblemTooLargeError
        Too many unknown coefficients (or order above :data:`MAX_ORDER`).
    """
    if not isinstance(loop, PolynomialLoop):
        raise ArgumentTypeError(f"loop: expected a PolynomialLoop (see polynomial_loop), got "
                                f"{type(loop).__name__}")
    if transform not in TRANSFORMS:
        raise ArgumentError(f"transform: must be one of {TRANSFORMS}, got {transform!r}")
    N = int(check_scalar("order", order, integer=True, low=2))
    n = loop.n
    unknowns = sum(count(n, d) for d in range(2, N + 1))
    if N > MAX_ORDER or unknowns > MAX_UNKNOWNS:
        raise ProblemTooLargeError(
            f"order {N} in {n} states: {unknowns:,} unknown coefficients (limits: order <= "
            f"{MAX_ORDER}, {MAX_UNKNOWNS:,} unknowns); lower the order")
    Qs = _check_Q(Q, n)
    kappa = _KAPPA[transform]
    A = loop.A
    P = sla.solve_continuous_lyapunov(A.T, -Qs)
    P = 0.5 * (P + P.T)
    lyap_res = float(np.max(np.abs(A.T @ P + P @ A + Qs)))
    f = loop.field.with_order(N)
    phi = Series(n, N, [None, None, quadratic_block(Qs)], shape=())
    blocks: list = [None, None, quadratic_block(P)]
    solver = LieSolver(A)
    margin = np.inf
    for d in range(3, N + 1):
        V = Series(n, d, blocks, shape=())
        known = V.gradient().dot(f.with_order(d))
        if kappa:
            known = known + (phi.with_order(d) * V).scale(kappa)
        Vd, _imag = solver.solve(-known.block(d), d)
        margin = min(margin, solver.margin(d))
        blocks.append(Vd)
    value = Series(n, N, blocks, shape=())
    # residual to degree N + 1
    V1 = value.with_order(N + 1)
    R = V1.gradient().dot(loop.field.with_order(N + 1)) + phi.with_order(N + 1)
    if kappa:
        R = R + (phi.with_order(N + 1) * V1).scale(kappa)
    res = np.array([float(np.max(np.abs(R.block(d)), initial=0.0)) for d in range(2, N + 2)])
    scale = max(float(np.max(np.abs(b), initial=0.0)) for b in blocks if b is not None)
    rel = float(np.max(res[:-1], initial=0.0)) / max(scale, 1e-300)
    ok = rel <= rtol and lyap_res <= rtol * max(1.0, float(np.max(np.abs(P))))
    msg = (f"{transform} Zubov series to degree {N}: relative residual {rel:.2e} at degrees "
           f"<= {N}, first neglected degree {N + 1}: {res[-1]:.3g}; Lyapunov residual "
           f"{lyap_res:.2e}")
    return ZubovSeries(value=value, transform=transform, order=N, P=P, Q=Qs,
                       lyapunov_residual=lyap_res, residual=res, relative_residual=rel,
                       resonance_margin=float(margin), status="ok" if ok else "inaccurate",
                       message=msg)


# ------------------------------------------------------------------ the sampled level
@dataclass(frozen=True)
class LevelEstimate:
    """Largest sampled level c with dV/dt < 0 on the sampled component of {V < c}.

    Attributes
    ----------
    level : float
        c (on the scale of the function examined).
    w_level : float
        c on Zubov's W scale (equal to ``level`` for a plain Lyapunov function).
    extents : ndarray (n_dirs,)
        Along each sampled direction u_k, the distance |x| to the boundary of the estimate
        (first point of the ray with V >= level).
    directions : ndarray (n_dirs, n)
        Unit directions u_k (Euclidean).
    limited_by : {"dV/dt >= 0", "sampling radius"}
    method : str
    """

    level: float
    w_level: float
    extents: NDArray[np.float64]
    directions: NDArray[np.float64]
    limited_by: LevelLimit
    method: str

    def contains(self, X: ArrayLike) -> NDArray[np.bool_]:
        """Whether points (P, n) lie inside the star-shaped estimate (by their direction)."""
        Xa = np.atleast_2d(np.asarray(X, float))
        r = np.linalg.norm(Xa, axis=1)
        u = Xa / np.where(r > 0, r, 1.0)[:, None]
        k = np.argmax(u @ self.directions.T, axis=1)
        return r < self.extents[k]


def directions(n: int, n_dirs: int, *, seed: int = 0) -> NDArray[np.float64]:
    """Unit directions: ±1 (n = 1), equally spaced angles (n = 2), otherwise the 2n
    coordinate directions plus Gaussian-random ones (explicit ``seed``)."""
    if n == 1:
        return np.array([[1.0], [-1.0]])
    if n == 2:
        t = np.linspace(0, 2 * np.pi, n_dirs, endpoint=False)
        return np.column_stack([np.cos(t), np.sin(t)])
    rng = np.random.default_rng(seed)
    U = rng.standard_normal((max(n_dirs - 2 * n, 0), n))
    U = np.vstack([np.eye(n), -np.eye(n), U])
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def sampled_level(V: Callable[[NDArray[np.float64]], NDArray[np.float64]],
                  Vdot: Callable[[NDArray[np.float64]], NDArray[np.float64]], *, n: int,
                  radius: float,
                  metric: ArrayLike | None = None, n_dirs: int = 64, n_radial: int = 400,
                  seed: int = 0, w_scale: Callable[[float], float] | None = None
                  ) -> LevelEstimate:
    """Largest level c such that, along every sampled ray, dV/dt < 0 up to where V reaches c.

    Rays ``x = t M u`` (``M = metric`` or identity, ``u`` from :func:`directions`,
    ``0 < t <= radius`` on ``n_radial`` points).  On each ray let ``t_ok`` be the last
    sample before the first one with dV/dt >= 0 (or the last sample) and ``c_u`` the running
    maximum of V up to ``t_ok``; the level is ``c = min_u c_u``.  So on every sampled ray V
    reaches c before dV/dt stops being negative and before the sampling radius.  This is an
    *estimate* (sampling): certificates are in :mod:`flexhinf.analysis.sos`.
    """
    R = check_scalar("radius", radius, positive=True)
    nr = int(check_scalar("n_radial", n_radial, integer=True, low=10))
    U = directions(n, int(check_scalar("n_dirs", n_dirs, integer=True, low=2)), seed=seed)
    M = np.eye(n) if metric is None else np.asarray(metric, float)
    D = U @ M.T  # ray direction vectors (not unit)
    t = np.linspace(R / nr, R, nr)
    X = (t[None, :, None] * D[:, None, :]).reshape(-1, n)
    v = np.asarray(V(X), float).reshape(len(U), nr)
    vd = np.asarray(Vdot(X), float).reshape(len(U), nr)
    bad: NDArray[np.bool_] = ~(vd < 0)  # NaN counts as bad
    has_bad: NDArray[np.bool_] = np.any(bad, axis=1)
    last = np.where(has_bad, np.argmax(bad, axis=1) - 1, nr - 1)  # last good sample
    runmax = np.maximum.accumulate(np.where(np.isfinite(v), v, -np.inf), axis=1)
    c_u = np.where(last >= 0, runmax[np.arange(len(U)), np.maximum(last, 0)], 0.0)
    k = int(np.argmin(c_u))
    c = float(c_u[k])
    limited: LevelLimit = "dV/dt >= 0" if has_bad[k] else "sampling radius"
    # extents: first t with V >= c (the boundary of the estimate along each ray)
    reach = runmax >= c
    idx = np.where(reach.any(axis=1), np.argmax(reach, axis=1), nr - 1)
    ext = t[idx] * np.linalg.norm(D, axis=1)
    Uu = D / np.linalg.norm(D, axis=1, keepdims=True)
    ws = w_scale(c) if w_scale is not None else c
    return LevelEstimate(level=c, w_level=float(ws), extents=ext, directions=Uu,
                         limited_by=limited,
                         method=(f"sampled on {len(U)} rays x {nr} points up to t = {R:g} "
                                 "(x = t M u); c = min over rays of max V before the first "
                                 "dV/dt >= 0"))


def zubov_estimate(loop: PolynomialLoop, zs: ZubovSeries, *, radius: float,
                   n_dirs: int = 64, n_radial: int = 400, seed: int = 0) -> LevelEstimate:
    """The estimate {V_N < c} of :func:`zubov_series` by :func:`sampled_level`.

    dV_N/dt uses :meth:`PolynomialLoop.rhs` (the exact f of a Taylor-truncated loop); rays
    are scaled by ``P^{-1/2}`` (``t`` = sqrt(x'Px) on the ray), ``radius`` in that metric.
    """
    grad = zs.gradient_map()
    vmap = zs.value_map()

    def vdot(X: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.einsum("pi,pi->p", grad.batch(X), loop.rhs(X))

    def value(X: NDArray[np.float64]) -> NDArray[np.float64]:
        return vmap.batch(X)[:, 0]

    w, Uv = np.linalg.eigh(zs.P)
    M = Uv @ np.diag(1 / np.sqrt(w)) @ Uv.T
    return sampled_level(value, vdot, n=loop.n, radius=radius, metric=M, n_dirs=n_dirs,
                         n_radial=n_radial, seed=seed, w_scale=zs.w_level)


@dataclass(frozen=True)
class GrowthRow:
    """One order of :func:`zubov_growth`."""

    order: int
    level: float
    w_level: float
    mean_extent: float
    min_extent: float
    relative_residual: float
    limited_by: LevelLimit


def zubov_growth(loop: PolynomialLoop, orders: Sequence[int], *,
                 transform: Transform = "exponential", radius: float, n_dirs: int = 64,
                 n_radial: int = 400, seed: int = 0) -> tuple[GrowthRow, ...]:
    """How the estimate {V_N < c_N} grows with N: level, W-level and the mean / smallest
    extent over the sampled directions, for each order (same rays for all orders)."""
    rows = []
    for N in orders:
        zs = zubov_series(loop, N, transform=transform)
        est = zubov_estimate(loop, zs, radius=radius, n_dirs=n_dirs, n_radial=n_radial,
                             seed=seed)
        rows.append(GrowthRow(order=int(N), level=est.level, w_level=est.w_level,
                              mean_extent=float(np.mean(est.extents)),
                              min_extent=float(np.min(est.extents)),
                              relative_residual=zs.relative_residual,
                              limited_by=est.limited_by))
    return tuple(rows)


def _expression(e: object, syms: list, k: int) -> sp.Expr:
    """A SymPy expression from a SymPy object, a number, or a string through the project's
    safe parser (never ``sympify`` on a string, which evaluates Python)."""
    if isinstance(e, str):
        from ..hji.spec import parse_expression

        return parse_expression(e, {str(s): s for s in syms}, where=f"f[{k}]")
    if isinstance(e, sp.Basic):
        return e
    if isinstance(e, int | float) and not isinstance(e, bool):
        return sp.Float(e) if isinstance(e, float) else sp.Integer(e)
    raise ArgumentError(f"f[{k}]: expected a SymPy expression, a number or a string, got "
                        f"{type(e).__name__}")
