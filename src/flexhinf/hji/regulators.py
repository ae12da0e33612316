r"""Nonlinear H-infinity set-point regulators of thesis Ch. 5 and Ch. 7.

Both are state feedbacks ``u = alpha(s)`` on an augmented state ``s`` = (plant coordinates
in error form, integrator state), returned as :class:`Regulator` objects the simulator can
use directly: ``reg.state(x_phys, xi, y_ref)`` builds ``s`` from the physical arm state
``x = [theta, delta, theta', delta']`` and the integrator state, ``reg.u(s)`` /
``reg.u_batch(S)`` evaluate the polynomial control law, ``reg.error(x, y_ref)`` is the
integrator input ``xi' = e = y - y_ref`` (tip position, rad).

**Ch. 5** (5.9)-(5.14): one-mode arm (any number of modes works) in the design coordinates
(5.3) ``[y, delta, p_theta, p_delta]`` with ``e = y - y_ref`` as first state, integrator
``xi' = e``, uncertainty either *parametric* (5.1)-(5.2): ``w = (w1..w4)``, relative
deviations of payload mass, hub damping, structural damping and Coulomb amplitude -- f is
not affine in w -- or *additive* (5.5)/(5.9): ``v`` on all four design states
(``G1 = [I; 0]`` of (5.13)), or both.

*Well-posedness as printed.*  With ``z = [e, u]`` (5.11) the integrator mode (eigenvalue 0,
eigenvector ``e_xi``) is unobservable through z, so the Hamiltonian matrix of (3.7) has an
eigenvalue at 0 for every gamma and no stabilising solution exists.  Two well-posed
formulations are provided:

* ``method="augmented"``: the direct HJI on the augmented system with
  ``z = [rho e; eps xi; u]`` (``xi_weight = eps > 0``, default 1);
* ``method="constrained"``: the construction of 5.5.1, ``W = V(x) + k |xi - lambda(x)|^2``
  with V the HJI solution of the plant alone (``z = [rho e; u]``) and lambda the power-series
  solution of ``lambda_x F_cl(x) = e`` along the worst-case closed loop
  ``F_cl = f(x, u*(x), w*(x))``; the control is ``u = -1/2 G' W_x' =
  u*(x) + k (xi - lambda(x)) G' lambda_x'``.  It satisfies the HJI inequality near 0 iff
  ``c' (K K'/gamma^2 - G G') c < 0`` for ``lambda = c'x + ...`` (checked and reported).

**Ch. 7** (7.26)-(7.29): the full nonlinear m-mode arm in the modal coordinates (6.7)
``X = T x_phys`` of :func:`flexhinf.models.modal.modal_model`; plant ``x = X[:2i]`` (modes
below the first unmodeled mode i), unmodeled dynamics ``v = X[2i:]`` entering the plant
(nonlinearly) as the disturbance; integrator ``eta' = e``; ``z = [rho e; eps eta; u]``
(the same detectability issue as in Ch. 5 forces ``eps > 0``).  Small gain: ``gamma <
1/gamma_v`` with ``gamma_v = ||(A_v, B_v, C_v)||_inf`` (6.12), checked.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    ArgumentError,
    InfeasibleGammaError,
    ModelError,
    NotDetectableError,
    SeriesValidityWarning,
)
from ..linear.gamma_choice import default_gamma
from ..linear.norms import hinf_norm
from ..models.arm import ArmModel, default_arm
from ..series import PolyMap, Series
from ..series.monomials import count, exponents
from ..series.series import block_contract
from ..validation import as_float_array, check_scalar
from . import _riccati
from .arm_taylor import concat, design_vector_field, physical_vector_field
from .lie import LieSolver
from .problem import HJIProblem, from_function
from .solver import HJIResult, compose_dynamics, solve_hji

#: how the disturbance enters the Ch. 5 / Ch. 7 design (``disturbance=``)
DisturbanceModel = Literal["parametric", "additive", "both"]
#: the Ch. 5 constructions (``method=``)
Method = Literal["augmented", "constrained"]
#: which chapter's regulator a :class:`Regulator` is
Chapter = Literal["ch5", "ch7"]
DISTURBANCES: tuple[DisturbanceModel, ...] = get_args(DisturbanceModel)
METHODS: tuple[Method, ...] = get_args(Method)
PARAMETRIC_NAMES = ("w_payload", "w_hub", "w_struct", "w_coulomb")


@dataclass(frozen=True, eq=False)
class Regulator:
    """A polynomial set-point regulator ``u = alpha(s)`` for the simulator.

    Attributes
    ----------
    chapter : str
        ``"ch5"`` or ``"ch7"``.
    method : str
        ``"augmented"`` (direct HJI on plant + integrator) or ``"constrained"`` (5.5.1).
    order : int
        Degree of the control law.
    gamma : float
    coordinates : tuple of str
        Names of the components of s, in order (the last one is the integrator state).
    control : PolyMap
        ``u(s)`` in N m.
    linear_gain : ndarray (len(s),)
        Degree-1 part of u.
    closed_loop_eigs : ndarray
        Eigenvalues of the nominal (w = 0) linearised closed loop in s.
    gamma_opt : float
        Optimal linear attenuation level of the formulation solved.
    hji : HJIResult
        The power-series solution behind the law.
    arm : ArmModel
        Model whose coordinates s refers to.
    notes : str
        Well-posedness findings and settings.
    extras : dict
        Method-specific data (lambda series, c'Pi c, gamma_v, modal model, ...).
    """

    chapter: Chapter
    method: Method
    order: int
    gamma: float
    coordinates: tuple[str, ...]
    control: PolyMap
    linear_gain: NDArray[np.float64]
    closed_loop_eigs: NDArray[np.complex128]
    gamma_opt: float
    hji: HJIResult
    arm: ArmModel
    notes: str
    extras: dict = field(default_factory=dict)

    @property
    def integrator_index(self) -> int:
        """Index of the integrator state in s (the last one)."""
        return len(self.coordinates) - 1

    @property
    def internal_model(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(F, G)`` of the controller state: ``xi' = F xi + G e`` (an integrator: 0, 1)."""
        return np.zeros((1, 1)), np.ones((1, 1))

    @property
    def error_rows(self) -> tuple[int, ...]:
        """Rows of the measurement vector that drive the internal model (e = s[0])."""
        return (0,)

    @property
    def measurement_kind(self) -> str:
        """``"design"`` (coordinates (5.3) of :attr:`arm`) or ``"modal"`` (6.7)."""
        return "design" if self.chapter == "ch5" else "modal"

    @property
    def measurement_rows(self) -> tuple[int, ...]:
        """Rows of the full design / modal coordinate vector that form the measurement."""
        return tuple(range(len(self.coordinates) - 1))

    def u(self, s: ArrayLike) -> float:
        """Control torque [N m] at one augmented state s."""
        return float(self.control(s)[0])

    __call__ = u

    def u_batch(self, S: ArrayLike) -> NDArray[np.float64]:
        """Control torques (N,) at augmented states S (N, len(s))."""
        return self.control.batch(S)[:, 0]

    def error(self, x_phys: ArrayLike, y_ref: float = 0.0) -> NDArray[np.float64] | float:
        """Integrator input e = y - y_ref (tip position [rad], single state or batch)."""
        return self.arm.tip(x_phys, unit="rad") - y_ref

    def state(self, x_phys: ArrayLike, xi: float, y_ref: float = 0.0) -> NDArray[np.float64]:
        """Augmented state s from the physical arm state (2.10) and the integrator."""
        return self.states(as_float_array("x_phys", x_phys)[None, :], np.array([xi]),
                           y_ref)[0]

    def states(self, X: ArrayLike, Xi: ArrayLike,
               y_ref: float | NDArray[np.float64] = 0.0) -> NDArray[np.float64]:
        """Batched :meth:`state`: X (N, n_phys), Xi (N,)."""
        X = np.atleast_2d(as_float_array("X", X))
        Xi = as_float_array("Xi", Xi).reshape(-1)
        if self.chapter == "ch5":
            P = self.arm.to_design(X)
        else:
            T = self.extras["modal"].T  # X_modal = T x_phys
            P = (X @ T.T)[:, :self.extras["n_plant"]]
        P = np.array(P)
        P[:, 0] -= y_ref
        return np.column_stack([P, Xi])


# ------------------------------------------------------------------------ helpers
def _arm_with_friction(arm: ArmModel | None, modes: int, friction: bool | None) -> ArmModel:
    arm = default_arm(modes) if arm is None else arm
    if not isinstance(arm, ArmModel):
        raise ArgumentError(f"arm: expected an ArmModel, got {type(arm).__name__}")
    if friction is not None and bool(friction) != arm.friction:
        arm = ArmModel.from_params(arm.params, friction=bool(friction),
                                   link_centrifugal=arm.link_centrifugal)
    return arm


def _warn_sigmoid(arm: ArmModel, friction: bool | None, who: str) -> None:
    """Warn when the design model has the Coulomb sigmoid only by default (friction=None).

    ``tanh(kappa w / 2)`` has poles at ``w = +- i pi / kappa``: its Taylor series, which the
    power-series solution uses, converges only for ``|theta'| < pi / kappa``.
    """
    if friction is None and arm.friction:
        k = float(arm.params.coulomb_slope)
        r = math.pi / k if k > 0 else math.inf
        warnings.warn(
            f"{who}: the design model contains the Coulomb sigmoid (the arm was built with "
            f"friction=True), whose Taylor series converges only for |theta'| < pi/kappa = "
            f"{r:.3g} rad/s; on large steps such a design can diverge.  Pass friction=False "
            f"(as the reproduction and `flexhinf design` do) or friction=True to design with "
            f"it deliberately.", SeriesValidityWarning, stacklevel=3)


def _weights(weight: float, xi_weight: float) -> tuple[float, float]:
    rho = check_scalar("weight", weight, positive=True)
    eps = check_scalar("xi_weight", xi_weight, nonnegative=True)
    return rho, eps


def _linear_closed_loop(problem: HJIProblem,
                        gain: NDArray[np.float64]) -> NDArray[np.complex128]:
    F, G, _, _ = problem.linearization()
    Gu = G @ np.linalg.inv(problem.control_map) if problem.m else G
    # complex even if all are real (the field Regulator.closed_loop_eigs is complex)
    return np.linalg.eigvals(F + Gu @ gain.reshape(problem.m, -1)).astype(np.complex128)


def _gamma_opt(problem: HJIProblem) -> float:
    F, G, K, Q = problem.linearization()
    w, V = np.linalg.eigh(Q)
    J = (V * np.sqrt(np.clip(w, 0, None))).T
    return _riccati.optimal_gamma(F, G, K, J).gamma_opt


# ---------------------------------------------------------------------- Chapter 5
def ch5_problem(arm: ArmModel | None = None, *, weight: float = 1.0, xi_weight: float = 1.0,
                disturbance: DisturbanceModel = "parametric", friction: bool | None = None,
                integrator: bool = True) -> HJIProblem:
    """The Ch. 5 design problem (5.1)-(5.14) in design coordinates (5.3).

    States ``[e, delta_1..m, p_theta, p_delta_1..m(, xi)]``, control u [N m], disturbances
    per ``disturbance``; cost ``rho^2 e^2 + eps^2 xi^2 + u^2 - gamma^2 |w|^2``.
    ``integrator=False`` gives the plant alone (for the 5.5.1 construction).
    """
    if disturbance not in DISTURBANCES:
        raise ArgumentError(f"disturbance: must be one of {DISTURBANCES}, got {disturbance!r}")
    arm = _arm_with_friction(arm, 1, friction)
    rho, eps = _weights(weight, xi_weight)
    m, nx = arm.m, arm.n
    ni = 1 if integrator else 0
    n = nx + ni
    par = disturbance in ("parametric", "both")
    add = disturbance in ("additive", "both")
    r = (4 if par else 0) + (nx if add else 0)
    names = (["e"] + [f"delta_{j + 1}" for j in range(m)] + ["p_theta"]
             + [f"p_delta_{j + 1}" for j in range(m)])
    dnames = list(PARAMETRIC_NAMES if par else ()) + ([f"v_{s}" for s in names] if add else [])

    def fun(z: Series) -> Series:
        xd = z[:nx]
        u = z[n]
        w = z[n + 1:]
        kw: dict = {}
        if par:
            kw = dict(w_payload=w[0], w_hub=w[1], w_struct=w[2], w_coulomb=w[3])
        if add:
            off = 4 if par else 0
            kw["v_add"] = w[off:off + nx]
        f = design_vector_field(arm, xd, u, **kw)
        if integrator:
            f = concat([f, z[0]])
        return f

    Q = np.zeros((n, n))
    Q[0, 0] = rho**2
    if integrator:
        Q[nx, nx] = eps**2
    return from_function(
        fun, n, 1, r, cost=Q, state_names=names + (["xi"] if integrator else []),
        control_names=("u",), disturbance_names=dnames,
        description=(f"Ch. 5 arm ({m} mode(s), friction {'on' if arm.friction else 'off'}) in "
                     f"design coordinates (5.3), {disturbance} uncertainty, z = [{rho:g} e"
                     + (f"; {eps:g} xi" if integrator else "") + "; u]"))


def constrained_law(problem: HJIProblem, res: HJIResult, *, k: float = 1.0,
                    output_index: int = 0) -> tuple[Series, Series, float, NDArray[np.float64]]:
    """The 5.5.1 construction: ``W = V + k |xi - lambda(x)|^2``.

    Returns ``(u_W, lambda, c'Pi c, G)``: ``u_W`` a series in ``(x, xi)`` (degree
    ``res.order``), ``lambda`` the solution of ``lambda_x F_cl(x) = x[output_index]``.

    Raises
    ------
    ModelError
        If f is not affine in u with a constant input vector field (needed for the exact
        form of ``u = -1/2 G' W_x'``).
    """
    n, m = problem.n, problem.m
    K = res.order
    C = problem.split(K)
    # constant input field: u-columns of C_1 only at degree 0, no u in C_b (b >= 2)
    for b in range(1, len(C)):
        Eb = exponents(problem.nc, b)
        uses_u = np.nonzero(Eb[:, :m].sum(axis=1) > 0)[0]
        for d in range(0 if b > 1 else 1, C[b].order + 1):
            blk = C[b].blocks[d]
            if blk is not None and np.any(np.abs(blk[:, :, uses_u]) > 1e-12):
                raise ModelError("the W = V + k|xi - lambda|^2 construction needs f affine in "
                                 "u with a constant input vector field")
    Fcl = compose_dynamics(problem, res.control, res.disturbance, K)
    lie = LieSolver(res.closed_loop)
    lam_blocks: list[NDArray[np.float64] | None] = [None] * (K + 1)
    lam = Series(n, K, lam_blocks, shape=())
    for d in range(1, K + 1):
        rhs = np.zeros(count(n, d))
        if d == 1:
            rhs[output_index] = 1.0
        gl = lam.gradient()
        for j in range(1, d):
            gb = gl.blocks[j - 1]
            fb_deg = d - j + 1
            fb = Fcl.blocks[fb_deg]
            if gb is None or fb is None:
                continue
            rhs = rhs - block_contract(n, gb, j - 1, fb, fb_deg, "k,k->")
        blk, _ = lie.solve(rhs, d)
        lam_blocks[d] = blk
        lam = Series(n, K, lam_blocks, shape=())
    F, G, Kd, _ = problem.linearization()  # G in weighted units u~
    c = lam.block(1).copy()
    g2 = 0.0 if math.isinf(res.gamma) else 1.0 / res.gamma**2
    Pi = g2 * Kd @ Kd.T - G @ G.T
    cPc = float(c @ Pi @ c)
    # u~_W = u~* + k (xi - lambda) G' grad(lambda)'  ->  u = Tu u~
    Tu = problem.control_map
    Gl = lam.gradient().map_components(G.T)  # (m~,) series: G' grad(lambda)'
    Gl = Gl.map_components(Tu)
    nv = n + 1
    pos = list(range(n))
    xi = Series.variable(nv, n, K)
    ustar = res.control.embed(nv, pos)
    e_xi = (xi - lam.embed(nv, pos))
    uW = ustar + (Gl.embed(nv, pos) * e_xi).scale(k)
    return uW.truncate(K), lam, cPc, G


def ch5_regulator(arm: ArmModel | None = None, *, order: int, gamma: float,
                  weight: float = 1.0, xi_weight: float = 1.0, method: Method = "augmented",
                  disturbance: DisturbanceModel = "parametric", friction: bool | None = None,
                  k: float = 1.0) -> Regulator:
    """Ch. 5 nonlinear H-infinity set-point regulator (orders 1..5 as in the thesis).

    Parameters
    ----------
    arm
        Design model (default: the 1-mode default arm).
    order
        Degree of the control law.
    gamma
        Attenuation level (Figs. 5.4-5.5 use 3 and 10).
    weight
        rho in z = [rho e; ...; u] (Fig. 5.5: 1, 5, 10).
    xi_weight
        eps, the integrator penalty of the augmented formulation; 0 is the formulation
        as printed (5.11), which is not well posed (raises NotDetectableError).
    method
        ``"augmented"`` or ``"constrained"`` (the 5.5.1 construction, k = ``k``).
    disturbance
        ``"parametric"`` (5.1)-(5.2), ``"additive"`` (5.9), or ``"both"``.
    friction
        Coulomb friction in the design model (default: ``arm.friction``, with a
        :class:`~flexhinf.exceptions.SeriesValidityWarning` when that includes the sigmoid:
        its Taylor series converges only for ``|theta'| < pi / kappa``).

    Raises
    ------
    NotDetectableError
        ``method="augmented"`` with ``xi_weight = 0`` (the printed setting).
    InfeasibleGammaError
        gamma at or below the optimal linear level (reported).
    """
    if method not in METHODS:
        raise ArgumentError(f"method: must be one of {METHODS}, got {method!r}")
    arm = _arm_with_friction(arm, 1, friction)
    _warn_sigmoid(arm, friction, "ch5_regulator")
    if method == "augmented":
        prob = ch5_problem(arm, weight=weight, xi_weight=xi_weight, disturbance=disturbance)
        try:
            res = solve_hji(prob, gamma=gamma, order=order)
        except NotDetectableError as exc:
            raise NotDetectableError(
                f"Ch. 5 as printed ((5.9)-(5.11), z = [e, u]) is not well posed: {exc} "
                f"Use xi_weight > 0 (z = [rho e; eps xi; u]) or method='constrained' "
                f"(5.5.1).") from None
        cm = res.control_map()
        lin = res.control.block(1)[:, 0].copy()
        eigs = _linear_closed_loop(prob, lin)
        gopt = _gamma_opt(prob)
        notes = (f"direct HJI on plant + integrator, z = [{weight:g} e; {xi_weight:g} xi; u] "
                 f"(the printed z = [e, u] leaves xi undetectable); {res.message}")
        return Regulator(chapter="ch5", method=method, order=order, gamma=res.gamma,
                         coordinates=prob.state_names, control=cm, linear_gain=lin,
                         closed_loop_eigs=eigs, gamma_opt=gopt, hji=res, arm=arm,
                         notes=notes, extras={"problem": prob, "disturbance": disturbance})
    prob = ch5_problem(arm, weight=weight, disturbance=disturbance, integrator=False)
    res = solve_hji(prob, gamma=gamma, order=order)
    uW, lam, cPc, G = constrained_law(prob, res, k=k)
    e, c = uW.to_monomials()
    names = prob.state_names + ("xi",)
    cm = PolyMap(exponents=e, coefficients=c, names=names)
    lin = uW.block(1)[:, 0].copy()
    F, Gm, _, _ = prob.linearization()
    n = prob.n
    Fa = np.zeros((n + 1, n + 1))
    Fa[:n, :n] = F
    Fa[n, 0] = 1.0
    Ga = np.vstack([Gm @ np.linalg.inv(prob.control_map), np.zeros((1, 1))])
    eigs = np.linalg.eigvals(Fa + Ga @ lin[None, :]).astype(np.complex128)
    gopt = _gamma_opt(prob)
    ok = cPc < 0
    notes = (f"5.5.1 construction W = V + {k:g}|xi - lambda(x)|^2 on the plant HJI with "
             f"z = [{weight:g} e; u]; c'(KK'/gamma^2 - GG')c = {cPc:.4g} "
             f"({'< 0: HJI inequality holds near 0' if ok else '>= 0: NOT guaranteed'}); "
             f"max Re eig of the linear closed loop {np.max(eigs.real):.4g}; {res.message}")
    return Regulator(chapter="ch5", method=method, order=order, gamma=res.gamma,
                     coordinates=names, control=cm, linear_gain=lin, closed_loop_eigs=eigs,
                     gamma_opt=gopt, hji=res, arm=arm, notes=notes,
                     extras={"problem": prob, "lambda": lam, "cPic": cPc, "k": k,
                             "law": uW, "disturbance": disturbance})


def ch5_gamma_opt(arm: ArmModel | None = None, *, weight: float = 1.0,
                  xi_weight: float | None = None, disturbance: DisturbanceModel = "additive",
                  friction: bool | None = None) -> float:
    """Optimal linear attenuation level gamma_opt of the Ch. 5 augmented design.

    The infimum of the gamma for which the linearised HJI (the H-infinity Riccati equation
    of (5.9)-(5.14) with z = [rho e; eps xi; u]) has a stabilising positive semidefinite
    solution; a regulator of level gamma exists (at the linear level) iff gamma > gamma_opt.

    Parameters
    ----------
    weight
        rho (Fig. 5.5: 1, 5, 10).
    xi_weight
        eps, the integrator penalty (default: ``weight``, as the reproduction uses).
    disturbance
        ``"additive"`` (G_1 = [I_4; 0] of (5.13)), ``"parametric"`` ((5.1)-(5.2): it vanishes
        at x = 0, so gamma_opt = 0) or ``"both"``.
    """
    eps = weight if xi_weight is None else xi_weight
    prob = ch5_problem(arm, weight=weight, xi_weight=eps, disturbance=disturbance,
                       friction=friction)
    return float(_gamma_opt(prob))


@dataclass(frozen=True)
class WellPosedness:
    """One row of :func:`ch5_well_posedness`."""

    formulation: str
    weight: float
    gamma: float
    feasible: bool
    gamma_opt: float | None
    reason: str


def ch5_well_posedness(arm: ArmModel | None = None, *, weights: tuple[float, ...] = (1, 5, 10),
                       gammas: tuple[float, ...] = (3, 10),
                       disturbance: DisturbanceModel = "parametric",
                       friction: bool | None = None, xi_weight: float = 1.0
                       ) -> list[WellPosedness]:
    """Check the Ch. 5 settings of Figs. 5.4-5.5 at the linear level, for the printed
    formulation, the augmented one (``xi_weight``) and the 5.5.1 construction."""
    arm = _arm_with_friction(arm, 1, friction)
    rows: list[WellPosedness] = []
    for rho in weights:
        printed = ch5_problem(arm, weight=rho, xi_weight=0.0, disturbance=disturbance)
        aug = ch5_problem(arm, weight=rho, xi_weight=xi_weight, disturbance=disturbance)
        plant = ch5_problem(arm, weight=rho, disturbance=disturbance, integrator=False)
        F, G, K, Q = printed.linearization()
        J = np.sqrt(np.clip(Q, 0, None))
        try:
            _riccati.solve_hinf_riccati(F, G, K, J, max(gammas))
            pr = ""
        except NotDetectableError as exc:
            pr = f"not detectable: {exc}"
        ga = _gamma_opt(aug)
        gp = _gamma_opt(plant)
        for g in gammas:
            rows.append(WellPosedness(formulation="printed (5.11) z = [e, u]", weight=rho, gamma=g,
                                      feasible=False, gamma_opt=None,
                                      reason=pr or "detectable"))
            rows.append(WellPosedness(
                formulation=f"augmented z = [e; {xi_weight:g} xi; u]", weight=rho, gamma=g,
                feasible=g > ga, gamma_opt=ga,
                reason="gamma above the optimum" if g > ga else
                f"gamma <= gamma_opt = {ga:.4g}"))
            if g > gp:
                r1 = solve_hji(plant, gamma=g, order=1, residual=False)
                _, _, cPc, _ = constrained_law(plant, r1)
                rows.append(WellPosedness(
                    formulation="constrained 5.5.1 (W = V + |xi - lambda|^2)", weight=rho,
                    gamma=g, feasible=cPc < 0, gamma_opt=gp,
                    reason=f"c'(KK'/gamma^2 - GG')c = {cPc:.4g}"))
            else:
                rows.append(WellPosedness(
                    formulation="constrained 5.5.1 (W = V + |xi - lambda|^2)", weight=rho,
                    gamma=g, feasible=False, gamma_opt=gp,
                    reason=f"gamma <= gamma_opt = {gp:.4g} of the plant"))
    return rows


# ---------------------------------------------------------------------- Chapter 7
def ch7_problem(arm: ArmModel | None = None, *, i: int = 3, weight: float = 1.0,
                eta_weight: float = 1.0, friction: bool | None = None):
    """The Ch. 7 problem (7.26)-(7.29): returns ``(problem, modal_model, split)``.

    States ``[e, theta_r', delta_1, delta_1', ..., delta_{i-1}, delta_{i-1}', eta]`` (modal
    coordinates (6.7), rad), control u, disturbance ``v = X[2i:]`` (unmodeled modes).
    """
    from ..models.modal import modal_model
    arm = _arm_with_friction(arm, 6, friction)
    rho, eps = _weights(weight, eta_weight)
    mm = modal_model(arm)
    sp = mm.split(i)
    T = mm.T
    Tinv = np.linalg.inv(T)
    nx, nv = sp.n_x, sp.n_v
    n = nx + 1
    if nv == 0:
        raise ArgumentError(f"i: i = {i} leaves no unmodeled dynamics (m = {mm.m}); use i <= m")

    def fun(z: Series) -> Series:
        X = concat([z[:nx], z[n + 1:]])
        xp = X.map_components(Tinv)
        fp = physical_vector_field(arm, xp, z[n])
        fX = fp.map_components(T[:nx])
        return concat([fX, z[0]])

    names = ["e", "theta_r_dot"]
    for j in range(1, i):
        names += [f"delta_{j}", f"delta_{j}_dot"]
    vnames = []
    for j in range(i, mm.m + 1):
        vnames += [f"delta_{j}", f"delta_{j}_dot"]
    Q = np.zeros((n, n))
    Q[0, 0] = rho**2
    Q[nx, nx] = eps**2
    prob = from_function(
        fun, n, 1, nv, cost=Q, state_names=names + ["eta"], control_names=("u",),
        disturbance_names=vnames,
        description=(f"Ch. 7 arm ({mm.m} modes, friction {'on' if arm.friction else 'off'}) "
                     f"in modal coordinates (6.7); plant = modes < {i}, v = modes {i}..{mm.m}, "
                     f"z = [{rho:g} e; {eps:g} eta; u]"))
    return prob, mm, sp, arm


def ch7_regulator(arm: ArmModel | None = None, *, order: int, gamma: float | None = None,
                  i: int = 3, weight: float = 1.0, eta_weight: float = 1.0,
                  friction: bool | None = None) -> Regulator:
    """Ch. 7 nonlinear robust regulator (orders 1..3 as in the thesis).

    ``gamma`` must satisfy ``gamma_opt < gamma < 1/gamma_v``; ``None`` picks the geometric
    mean of the two bounds.  ``friction``: Coulomb friction in the design model (default
    ``arm.friction``; a :class:`~flexhinf.exceptions.SeriesValidityWarning` is issued when
    the default includes the sigmoid, whose Taylor series converges only for
    ``|theta'| < pi / kappa``; ``default_arm(6)`` has it, designing with it diverged on a
    pi step).

    Raises
    ------
    InfeasibleGammaError
        If gamma violates either bound, or no gamma satisfies both (choose a larger i).
    """
    _warn_sigmoid(_arm_with_friction(arm, 6, friction), friction, "ch7_regulator")
    prob, mm, sp, arm = ch7_problem(arm, i=i, weight=weight, eta_weight=eta_weight,
                                    friction=friction)
    nr = hinf_norm(sp.A_v, sp.B_v, sp.C_v)
    gv, wpk = nr.norm, nr.peak_frequency
    gv_state = hinf_norm(sp.A_v, sp.B_v, np.eye(sp.n_v)).norm
    gopt = _gamma_opt(prob)
    gmax = 1.0 / gv
    if gopt >= gmax:
        raise InfeasibleGammaError(
            f"i = {i}: no gamma satisfies gamma_opt = {gopt:.4g} < gamma < 1/gamma_v = "
            f"{gmax:.4g} (gamma_v = ||(A_v, B_v, C_v)||_inf = {gv:.4g}); treat fewer modes as "
            f"unmodeled (larger i)", gamma=gamma, gamma_opt=gopt)
    if gamma is None:
        gamma = default_gamma(gopt, gv)
    g = check_scalar("gamma", gamma, positive=True)
    if g >= gmax:
        raise InfeasibleGammaError(
            f"gamma = {g:.6g} violates the small-gain bound gamma < 1/gamma_v = {gmax:.6g} "
            f"(gamma_v = {gv:.4g}, peak at {wpk:.4g} rad/s)", gamma=g, gamma_opt=gopt)
    res = solve_hji(prob, gamma=g, order=order)
    cm = res.control_map()
    lin = res.control.block(1)[:, 0].copy()
    eigs = _linear_closed_loop(prob, lin)
    notes = (f"plant = modes < {i} ({sp.n_x} states) + integrator, unmodeled modes {i}..{mm.m} "
             f"as disturbance v; gamma_v = {gv:.4g} (||u -> C_v v||; ||u -> v|| = "
             f"{gv_state:.4g}), gamma_opt = {gopt:.4g} < gamma = {g:.4g} < 1/gamma_v = "
             f"{gmax:.4g}; {res.message}")
    return Regulator(chapter="ch7", method="augmented", order=order, gamma=g,
                     coordinates=prob.state_names, control=cm, linear_gain=lin,
                     closed_loop_eigs=eigs, gamma_opt=gopt, hji=res, arm=arm, notes=notes,
                     extras={"problem": prob, "modal": mm, "split": sp, "gamma_v": gv,
                             "gamma_v_state": gv_state, "n_plant": sp.n_x, "i": i})
