r"""H-infinity measurement (output) feedback: the two-Riccati central controller (thesis Ch. 8).

The generalised plant, inputs ordered ``[w; u]`` and outputs ``[z; y]`` (the convention of
python-control's ``hinfsyn`` and of SLICOT ``SB10AD``)::

    x' = A x + B1 w + B2 u
    z  = C1 x + D11 w + D12 u          (p1 outputs, m1 disturbances)
    y  = C2 x + D21 w + D22 u          (p2 = nmeas measurements, m2 = ncon controls)

A controller ``u = K(s) y`` is sought that stabilises the loop and makes the closed-loop
H-infinity norm ``||T_zw||_inf < gamma``.

Method (Glover & Doyle 1988, with the loop transformations that make the assumptions hold)
------------------------------------------------------------------------------------------
1. ``D22`` is removed: the controller ``K0`` is designed for ``D22 = 0`` and
   ``K = K0 (I + D22 K0)^{-1}`` is returned (the closed loops are identical).
2. Scaling: orthogonal ``U12`` (on z) and ``V21`` (on w) and invertible ``R12`` (on u) and
   ``L21`` (on y), from singular value decompositions, make ``D12 = [0; I]`` and
   ``D21 = [0, I]``; the orthogonal factors do not change ``||T_zw||``.
3. With ``D1. = [D11, D12]``, ``D.1 = [D11; D21]``,
   ``R = D1.' D1. - diag(gamma^2 I, 0)`` and ``Rt = D.1 D.1' - diag(gamma^2 I, 0)``, the
   X and Y Riccati equations (Glover & Doyle (7)-(10))::

       A'X + XA + C1'C1 - (X B + C1' D1.) R^-1 (B'X + D1.' C1) = 0,      B = [B1, B2]
       AY + YA' + B1B1' - (Y C' + B1 D.1') Rt^-1 (C Y + D.1 B1') = 0,    C = [C1; C2]

   are solved (SciPy's balanced extended-pencil solver, indefinite weights allowed) and each
   solution is *verified*: finite, symmetric, small relative residual, stabilising
   (``A + B F`` and ``A + H C`` Hurwitz with ``F = -R^-1 (D1.'C1 + B'X)``,
   ``H = -(B1 D.1' + Y C') Rt^-1``), positive semidefinite.  ``gamma`` is feasible iff also
   ``gamma > max(sigma_max[D1111, D1112], sigma_max[D1111; D1121])`` and
   ``rho(X Y) < gamma^2`` (the coupling condition).
4. ``gamma_opt`` is bracketed and bisected (geometrically) to the relative tolerance
   ``gamma_rtol``; the central controller (Glover & Doyle (19)-(27), free parameter Q = 0) is
   built at ``gamma = gamma_rel * gamma_opt`` (or at the ``gamma`` the caller gives).
5. The closed loop is formed independently (lower LFT of the *original* plant and the
   returned controller) and its H-infinity norm computed by :func:`~flexhinf.linear.hinf_norm`;
   the result carries it, so a wrong controller cannot pass unnoticed.

Assumptions checked before any Riccati equation, each with its own error
------------------------------------------------------------------------
(A1) ``(A, B2)`` stabilizable, ``(C2, A)`` detectable; (A2) ``D12`` full column rank,
``D21`` full row rank; (A3) ``[A - jwI, B2; C1, D12]`` full column rank for every real w
(no invariant zero of ``(A, B2, C1, D12)`` on the imaginary axis); (A4) the dual for
``(A, B1, C2, D21)``.  ``D11 != 0`` is allowed: it enters R, Rt, condition (a) and the
controller's feedthrough.  (SLICOT's ``SB10AD`` bisects on closed-loop stability rather than
on these conditions; with ``D11 != 0`` it has been seen to return a gamma far below the norm
its own controller achieves, see ``docs/output-feedback.md``.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, TypeAlias, Union

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    ArgumentError,
    InfeasibleGammaError,
    NotDetectableError,
    NotStabilizableError,
    ShapeError,
    SynthesisAssumptionError,
)
from ..validation import check_matrix, check_scalar
from .checks import check_no_imaginary_unobservable, check_stabilizable
from .norms import hinf_norm

if TYPE_CHECKING:
    import control

__all__ = ["GeneralizedPlant", "OutputFeedbackResult", "hinf_output_feedback",
           "lower_lft", "output_feedback_gamma"]

Status = Literal["ok"]

#: what the synthesis functions take as the generalized plant (see :func:`_as_plant`): a
#: :class:`GeneralizedPlant`, ``(A, B, C[, D])``, a mapping with keys A, B, C[, D], or a
#: ``control.StateSpace`` (untyped: ``Any`` to the checker)
PlantLike: TypeAlias = Union[  # noqa: UP007 (string members: a runtime | would fail)
    "GeneralizedPlant", Mapping[str, ArrayLike], Sequence[ArrayLike], "control.StateSpace"]


@dataclass(frozen=True)
class GeneralizedPlant:
    """A generalised plant partitioned as ``[w; u] -> [z; y]``.

    Build with :meth:`from_matrices` (or :func:`hinf_output_feedback` does it for you from
    ``(A, B, C, D)``, a ``control.StateSpace`` or a mapping with keys A, B, C, D).
    """

    A: NDArray[np.float64]
    B1: NDArray[np.float64]
    B2: NDArray[np.float64]
    C1: NDArray[np.float64]
    C2: NDArray[np.float64]
    D11: NDArray[np.float64]
    D12: NDArray[np.float64]
    D21: NDArray[np.float64]
    D22: NDArray[np.float64]

    @classmethod
    def from_matrices(cls, A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike | None, *,
                      nmeas: int, ncon: int) -> GeneralizedPlant:
        """Partition ``(A, B, C, D)`` with the last ``ncon`` inputs and ``nmeas`` outputs."""
        A_ = check_matrix("A", A, square=True)
        n = A_.shape[0]
        B_ = check_matrix("B", B, ndim=2)
        C_ = check_matrix("C", C, ndim=2)
        if B_.shape[0] != n:
            raise ShapeError(f"B: expected {n} rows to match A ({n} x {n}), got {B_.shape}")
        if C_.shape[1] != n:
            raise ShapeError(f"C: expected {n} columns to match A ({n} x {n}), got {C_.shape}")
        m, p = B_.shape[1], C_.shape[0]
        D_ = np.zeros((p, m)) if D is None else check_matrix("D", D, shape=(p, m))
        ncon_ = int(check_scalar("ncon", ncon, integer=True, low=1))
        nmeas_ = int(check_scalar("nmeas", nmeas, integer=True, low=1))
        if ncon_ >= m:
            raise ArgumentError(f"ncon: the plant has {m} input(s) [w; u]; ncon must leave at "
                                f"least one disturbance input (1 <= ncon < {m}), got {ncon_}")
        if nmeas_ >= p:
            raise ArgumentError(f"nmeas: the plant has {p} output(s) [z; y]; nmeas must leave "
                                f"at least one controlled output (1 <= nmeas < {p}), got "
                                f"{nmeas_}")
        m1, p1 = m - ncon_, p - nmeas_
        return cls(A_, B_[:, :m1], B_[:, m1:], C_[:p1], C_[p1:], D_[:p1, :m1], D_[:p1, m1:],
                   D_[p1:, :m1], D_[p1:, m1:])

    @property
    def sizes(self) -> tuple[int, int, int, int, int]:
        """``(n, m1, m2, p1, p2)``."""
        return (self.A.shape[0], self.B1.shape[1], self.B2.shape[1], self.C1.shape[0],
                self.C2.shape[0])

    def with_(self, **kw: np.ndarray) -> GeneralizedPlant:
        """A copy with some matrices replaced."""
        d = {k: getattr(self, k) for k in ("A", "B1", "B2", "C1", "C2", "D11", "D12", "D21",
                                           "D22")}
        d.update(kw)
        return GeneralizedPlant(**d)


@dataclass(frozen=True)
class OutputFeedbackResult:
    """The central H-infinity output-feedback controller and its diagnostics.

    Attributes
    ----------
    A, B, C, D : ndarray
        Controller ``xk' = A xk + B y``, ``u = C xk + D y`` (positive feedback convention of
        the lower LFT: the plant's ``u`` is this output).
    gamma : float
        The attenuation level the controller was built for.
    gamma_opt : float
        Smallest feasible gamma found (upper end of the final bisection bracket).
    gamma_bracket : tuple of float
        ``(infeasible, feasible)`` ends of the bisection (``gamma_opt`` is the second).
    closed_loop_norm : float
        ``||F_l(P, K)||_inf`` computed independently (lower LFT of the original plant with the
        returned controller, :func:`~flexhinf.linear.hinf_norm`).
    closed_loop_eigs : ndarray
        Eigenvalues of the closed loop (all with negative real part).
    spectral_radius : float
        ``rho(X Y) / gamma^2`` at ``gamma`` (< 1 is the coupling condition).
    residual_X, residual_Y : float
        Relative residuals of the two Riccati equations at ``gamma``.
    min_eig_X, min_eig_Y : float
        Smallest eigenvalues of X and Y (scaled coordinates).
    iterations : int
        Feasibility tests made during the gamma search.
    status, message : str
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    gamma: float
    gamma_opt: float
    gamma_bracket: tuple[float, float]
    closed_loop_norm: float
    closed_loop_eigs: NDArray[np.complex128]
    spectral_radius: float
    residual_X: float
    residual_Y: float
    min_eig_X: float
    min_eig_Y: float
    iterations: int
    status: Status = "ok"
    message: str = ""

    def to_statespace(self):  # noqa: ANN201 - control is an optional import here
        """The controller as a ``control.StateSpace``."""
        import control

        return control.ss(self.A, self.B, self.C, self.D)


# ----------------------------------------------------------------------------- plumbing
def _as_plant(plant: object, nmeas: int, ncon: int) -> GeneralizedPlant:
    if isinstance(plant, GeneralizedPlant):
        return plant
    if isinstance(plant, dict):
        missing = [k for k in ("A", "B", "C") if k not in plant]
        if missing:
            raise ArgumentError(f"plant: mapping lacks {missing}; expected keys A, B, C[, D]")
        return GeneralizedPlant.from_matrices(plant["A"], plant["B"], plant["C"],
                                              plant.get("D"), nmeas=nmeas, ncon=ncon)
    if isinstance(plant, tuple | list) and len(plant) in (3, 4):
        D = plant[3] if len(plant) == 4 else None
        return GeneralizedPlant.from_matrices(plant[0], plant[1], plant[2], D,
                                              nmeas=nmeas, ncon=ncon)
    if all(hasattr(plant, k) for k in ("A", "B", "C", "D")):  # control.StateSpace
        if getattr(plant, "dt", 0) not in (0, None):
            raise ArgumentError("plant: a discrete-time system was given; only continuous-time "
                                "plants are supported")
        A, B, C, D = (getattr(plant, k) for k in "ABCD")
        return GeneralizedPlant.from_matrices(A, B, C, D, nmeas=nmeas, ncon=ncon)
    raise ArgumentError(f"plant: expected (A, B, C, D), a mapping with keys A, B, C, D, or a "
                        f"control.StateSpace, got {type(plant).__name__}")


def _rank(M: NDArray[np.float64], rtol: float = 1e-10) -> int:
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.count_nonzero(s > rtol * max(s[0], 1e-300)))


def check_assumptions(P: GeneralizedPlant) -> None:
    """Raise a specific error for the first failed assumption (A1)-(A4) (see module note)."""
    n, m1, m2, p1, p2 = P.sizes
    check_stabilizable(P.A, P.B2, names=("A", "B2"))
    try:
        check_stabilizable(P.A.T, P.C2.T, names=("A'", "C2'"))
    except NotStabilizableError as exc:
        raise NotDetectableError(f"(C2, A) is not detectable (assumption A1): {exc}") from None
    r12, r21 = _rank(P.D12), _rank(P.D21)
    if r12 < m2:
        raise SynthesisAssumptionError(
            f"assumption A2: D12 ({p1} x {m2}) has rank {r12} < ncon = {m2}: every control "
            f"input must be penalised in z at infinite frequency (add a control weight)")
    if r21 < p2:
        raise SynthesisAssumptionError(
            f"assumption A2: D21 ({p2} x {m1}) has rank {r21} < nmeas = {p2}: every "
            f"measurement must be corrupted by noise at infinite frequency (add sensor noise)")
    # (A3): zeros of (A, B2, C1, D12) on the imaginary axis = unobservable imaginary-axis
    # modes of (A - B2 D12^+ C1, (I - D12 D12^+) C1)
    D12p = np.linalg.pinv(P.D12)
    A3 = P.A - P.B2 @ D12p @ P.C1
    C3 = P.C1 - P.D12 @ (D12p @ P.C1)
    _imag_check(A3, C3, "A3", "[A - jwI, B2; C1, D12] loses column rank")
    D21p = np.linalg.pinv(P.D21)
    A4 = P.A - P.B1 @ D21p @ P.C2
    B4 = P.B1 - (P.B1 @ D21p) @ P.D21
    _imag_check(A4.T, B4.T, "A4", "[A - jwI, B1; C2, D21] loses row rank")


def _imag_check(A: NDArray[np.float64], C: NDArray[np.float64], name: str, what: str) -> None:
    if C.shape[0] == 0 or not np.any(C):
        C = np.zeros((1, A.shape[0]))
    try:
        check_no_imaginary_unobservable(A, C)
    except NotDetectableError:
        lam = np.linalg.eigvals(A)
        tol = 1e-9 * max(1.0, float(np.max(np.abs(lam)))) if lam.size else 0.0
        w = [abs(lm.imag) for lm in lam if abs(lm.real) <= tol]
        raise SynthesisAssumptionError(
            f"assumption {name}: {what} at omega = {min(w) if w else float('nan'):.6g} rad/s "
            f"(an invariant zero on the imaginary axis); move it off the axis, e.g. by a "
            f"small shift of a weight") from None


def _scalings(P: GeneralizedPlant):
    """SVD-based scalings: U12 D12 R12 = [0; I] (U12 orthogonal), L21 D21 V21 = [0, I]."""
    _, _, m2, p1, p2 = P.sizes
    U, s, Vt = np.linalg.svd(P.D12)                  # D12 = U[:, :m2] diag(s) Vt
    U12 = np.vstack([U[:, m2:].T, U[:, :m2].T])      # orthogonal p1 x p1
    R12 = Vt.T / s                                    # m2 x m2
    U2, s2, Vt2 = np.linalg.svd(P.D21)                # D21 = U2 diag(s2) Vt2[:p2]
    L21 = (U2 / s2).T                                 # p2 x p2 : diag(1/s) U'
    V = Vt2.T
    V21 = np.hstack([V[:, p2:], V[:, :p2]])           # orthogonal m1 x m1
    return U12, R12, L21, V21


def _scaled(P: GeneralizedPlant) -> tuple[GeneralizedPlant, NDArray[np.float64],
                                          NDArray[np.float64]]:
    U12, R12, L21, V21 = _scalings(P)
    S = GeneralizedPlant(
        A=P.A, B1=P.B1 @ V21, B2=P.B2 @ R12, C1=U12 @ P.C1, C2=L21 @ P.C2,
        D11=U12 @ P.D11 @ V21, D12=U12 @ P.D12 @ R12, D21=L21 @ P.D21 @ V21,
        D22=np.zeros_like(P.D22))
    # clean the rounding of the exact [0; I] / [0, I] structure
    _, m1, m2, p1, p2 = S.sizes
    D12 = np.zeros((p1, m2))
    D12[p1 - m2:] = np.eye(m2)
    D21 = np.zeros((p2, m1))
    D21[:, m1 - p2:] = np.eye(p2)
    return S.with_(D12=D12, D21=D21), R12, L21


@dataclass
class _Solution:
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    F: NDArray[np.float64]
    H: NDArray[np.float64]
    rho: float
    res_x: float
    res_y: float
    min_x: float
    min_y: float


def _gamma_floor(S: GeneralizedPlant) -> float:
    """max(sigma_max[D1111, D1112], sigma_max[D1111; D1121]) (condition (a))."""
    _, m1, m2, p1, p2 = S.sizes
    top = S.D11[:p1 - m2, :]            # [D1111, D1112]
    left = S.D11[:, :m1 - p2]           # [D1111; D1121]
    vals = [np.linalg.norm(M, 2) for M in (top, left) if M.size]
    return float(max(vals)) if vals else 0.0


def _care(A, B, Q, R, S_) -> tuple[NDArray[np.float64], float] | None:
    """Verified stabilising solution of A'X + XA - (XB + S) R^-1 (B'X + S') + Q = 0."""
    try:
        with np.errstate(all="ignore"):
            X = sla.solve_continuous_are(A, B, Q, R, s=S_, balanced=True)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(X)):
        return None
    X = 0.5 * (X + X.T)
    G = X @ B + S_
    K = np.linalg.solve(R, G.T)
    res = A.T @ X + X @ A - G @ K + Q
    scale = (np.linalg.norm(Q) + 2 * np.linalg.norm(A) * np.linalg.norm(X)
             + np.linalg.norm(G) * np.linalg.norm(K) + 1e-300)
    rel = float(np.linalg.norm(res) / scale)
    if rel > 1e-8:
        return None
    Acl = A - B @ K
    if np.max(np.linalg.eigvals(Acl).real) >= -1e-12 * max(1.0, float(np.linalg.norm(A))):
        return None
    return X, rel


def _solve(S: GeneralizedPlant, gamma: float) -> tuple[_Solution | None, str]:
    """Feasibility test at gamma (scaled plant); returns (solution, reason if infeasible)."""
    n, m1, m2, p1, p2 = S.sizes
    floor = _gamma_floor(S)
    if gamma <= floor * (1 + 1e-12):
        return None, f"gamma <= {floor:.6g}, the bound set by D11 (condition (a))"
    g2 = gamma * gamma
    D1 = np.hstack([S.D11, S.D12])
    Dd = np.vstack([S.D11, S.D21])
    R = D1.T @ D1
    R[:m1, :m1] -= g2 * np.eye(m1)
    Rt = Dd @ Dd.T
    Rt[:p1, :p1] -= g2 * np.eye(p1)
    B = np.hstack([S.B1, S.B2])
    C = np.vstack([S.C1, S.C2])
    sx = _care(S.A, B, S.C1.T @ S.C1, R, S.C1.T @ D1)
    if sx is None:
        return None, "the X Riccati equation has no verified stabilising solution"
    sy = _care(S.A.T, C.T, S.B1 @ S.B1.T, Rt, S.B1 @ Dd.T)
    if sy is None:
        return None, "the Y Riccati equation has no verified stabilising solution"
    X, rx = sx
    Y, ry = sy
    ex, ey = np.linalg.eigvalsh(X), np.linalg.eigvalsh(Y)
    tx = 1e-9 * max(1.0, float(np.max(np.abs(ex))))
    ty = 1e-9 * max(1.0, float(np.max(np.abs(ey))))
    if ex[0] < -tx:
        return None, f"X is not positive semidefinite (smallest eigenvalue {ex[0]:.3g})"
    if ey[0] < -ty:
        return None, f"Y is not positive semidefinite (smallest eigenvalue {ey[0]:.3g})"
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y)))) / g2
    if rho >= 1.0:
        return None, f"coupling condition fails: rho(XY) / gamma^2 = {rho:.6g} >= 1"
    F = np.asarray(-np.linalg.solve(R, D1.T @ S.C1 + B.T @ X), dtype=np.float64)
    H = np.asarray(-np.linalg.solve(Rt.T, (S.B1 @ Dd.T + Y @ C.T).T).T, dtype=np.float64)
    return _Solution(X=X, Y=Y, F=F, H=H, rho=rho, res_x=rx, res_y=ry, min_x=float(ex[0]),
                     min_y=float(ey[0])), ""


def _psd_factor(M: NDArray[np.float64], what: str, gamma: float) -> NDArray[np.float64]:
    M = 0.5 * (M + M.T)
    w = np.linalg.eigvalsh(M)
    if w[0] <= 0:
        raise InfeasibleGammaError(f"{what} is not positive definite at gamma = {gamma:.6g}",
                                   gamma=gamma)
    return np.asarray(np.linalg.cholesky(M), dtype=np.float64)


def _central_controller(S: GeneralizedPlant, sol: _Solution, gamma: float):
    """Glover & Doyle (1988) (19)-(27), central controller (Q = 0), scaled coordinates."""
    n, m1, m2, p1, p2 = S.sizes
    g2 = gamma * gamma
    D11 = S.D11
    q1, r1 = p1 - m2, m1 - p2
    D1111, D1112 = D11[:q1, :r1], D11[:q1, r1:]
    D1121, D1122 = D11[q1:, :r1], D11[q1:, r1:]
    J1 = g2 * np.eye(q1) - D1111 @ D1111.T
    D11h = -D1121 @ D1111.T @ np.linalg.solve(J1, D1112) - D1122
    J2 = g2 * np.eye(r1) - D1111.T @ D1111
    D12h = _psd_factor(np.eye(m2) - D1121 @ np.linalg.solve(J2, D1121.T), "(20)", gamma)
    D21h = _psd_factor(np.eye(p2) - D1112.T @ np.linalg.solve(J1, D1112), "(21)", gamma).T
    F12 = sol.F[r1:m1]
    F2 = sol.F[m1:]
    H12 = sol.H[:, q1:p1]
    H2 = sol.H[:, p1:]
    Zinv = np.eye(n) - sol.Y @ sol.X / g2
    C = np.vstack([S.C1, S.C2])
    B2h = (S.B2 + H12) @ D12h
    C2h = -D21h @ np.linalg.solve(Zinv.T, (S.C2 + F12).T).T
    B2h_D12hinv = np.linalg.solve(D12h.T, B2h.T).T           # B2h D12h^-1 = B2 + H12
    B1h = -H2 + B2h_D12hinv @ D11h
    C1h = np.linalg.solve(Zinv.T, F2.T).T + D11h @ np.linalg.solve(D21h, C2h)
    Ah = S.A + sol.H @ C + B2h_D12hinv @ C1h
    return Ah, B1h, C1h, D11h


def lower_lft(P: GeneralizedPlant, Ak: NDArray[np.float64], Bk: NDArray[np.float64],
              Ck: NDArray[np.float64],
              Dk: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                NDArray[np.float64], NDArray[np.float64]]:
    """State-space matrices of ``F_l(P, K)`` (w -> z), plant states first.

    Raises
    ------
    ArgumentError
        If ``I - D22 Dk`` is singular (the loop is not well posed).
    """
    n, m1, m2, p1, p2 = P.sizes
    M = np.eye(p2) - P.D22 @ Dk
    if np.linalg.cond(M) > 1e12:
        raise ArgumentError("the loop is not well posed: I - D22 Dk is singular")
    Mi = np.linalg.inv(M)            # y = Mi (C2 x + D22 Ck xk + D21 w)
    Ni = np.eye(m2) + Dk @ Mi @ P.D22  # u = Ck xk + Dk y = Ni Ck xk + Dk Mi (C2 x + D21 w)
    u_x, u_k, u_w = Dk @ Mi @ P.C2, Ni @ Ck, Dk @ Mi @ P.D21
    y_x, y_k, y_w = Mi @ P.C2, Mi @ P.D22 @ Ck, Mi @ P.D21
    A = np.block([[P.A + P.B2 @ u_x, P.B2 @ u_k],
                  [Bk @ y_x, Ak + Bk @ y_k]])
    B = np.vstack([P.B1 + P.B2 @ u_w, Bk @ y_w])
    C = np.hstack([P.C1 + P.D12 @ u_x, P.D12 @ u_k])
    D = P.D11 + P.D12 @ u_w
    return A, B, C, D


def _search(S: GeneralizedPlant, rtol: float, gamma_max: float) -> tuple[float, float, int]:
    """Bracket and bisect gamma_opt; returns (infeasible lo, feasible hi, tests)."""
    floor = _gamma_floor(S)
    its = 0
    hi = max(2.0 * floor, 1.0)
    while True:
        its += 1
        sol, _ = _solve(S, hi)
        if sol is not None:
            break
        if hi >= gamma_max:
            raise InfeasibleGammaError(
                f"no feasible gamma up to gamma_max = {gamma_max:.6g}: the assumptions hold, "
                f"but the Riccati equations or the coupling condition fail there (raise "
                f"gamma_max, or rescale the plant)", gamma=hi)
        hi = min(2.0 * hi, gamma_max)
    lo = floor
    if lo <= 0.0:  # find an infeasible lower end
        lo = hi
        while True:
            lo *= 0.5
            its += 1
            if _solve(S, lo)[0] is None:
                break
            hi = lo
            if lo < 1e-12 * max(1.0, float(np.linalg.norm(S.D11))):
                return 0.0, hi, its
    while hi / lo - 1.0 > rtol if lo > 0 else hi > rtol:
        mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
        its += 1
        if _solve(S, mid)[0] is not None:
            hi = mid
        else:
            lo = mid
    return lo, hi, its


def output_feedback_gamma(plant: PlantLike, nmeas: int, ncon: int, *, rtol: float = 1e-9,
                          gamma_max: float = 1e8) -> tuple[float, float]:
    """The optimal output-feedback attenuation as a bracket ``(infeasible, feasible)``.

    See :func:`hinf_output_feedback` for the plant conventions and the checks made.
    """
    P = _as_plant(plant, nmeas, ncon)
    check_assumptions(P)
    S, _, _ = _scaled(P.with_(D22=np.zeros_like(P.D22)))
    lo, hi, _ = _search(S, check_scalar("rtol", rtol, positive=True),
                        check_scalar("gamma_max", gamma_max, positive=True))
    return lo, hi


def hinf_output_feedback(plant: PlantLike, nmeas: int, ncon: int, *, gamma: float | None = None,
                         gamma_rel: float = 1.01, rtol: float = 1e-9,
                         gamma_max: float = 1e8) -> OutputFeedbackResult:
    """Central H-infinity output-feedback controller (Glover & Doyle 1988; thesis Ch. 8).

    Parameters
    ----------
    plant
        ``(A, B, C, D)``, a mapping with keys ``A, B, C[, D]``, a ``control.StateSpace`` or a
        :class:`GeneralizedPlant`; inputs ``[w; u]``, outputs ``[z; y]``.
    nmeas, ncon
        Numbers of measurements (last outputs) and controls (last inputs).
    gamma
        Design level; ``None`` designs at ``gamma_rel * gamma_opt``.  A given gamma below the
        optimum raises :class:`InfeasibleGammaError` naming the optimum.
    gamma_rel
        Factor above the optimum (>= 1; the optimal controller itself is singular).
    rtol
        Relative accuracy of ``gamma_opt`` (geometric bisection).
    gamma_max
        Largest gamma tried when bracketing.

    Returns
    -------
    OutputFeedbackResult
        Controller, gamma, gamma_opt and the independently computed closed-loop norm.

    Raises
    ------
    NotStabilizableError, NotDetectableError, SynthesisAssumptionError
        A failed assumption (A1)-(A4), named.
    InfeasibleGammaError
        ``gamma`` below the optimum, or no feasible gamma up to ``gamma_max``.
    """
    P = _as_plant(plant, nmeas, ncon)
    gr = check_scalar("gamma_rel", gamma_rel, low=1.0)
    rt = check_scalar("rtol", rtol, positive=True, high=0.1)
    gmax = check_scalar("gamma_max", gamma_max, positive=True)
    check_assumptions(P)
    P0 = P.with_(D22=np.zeros_like(P.D22))
    S, R12, L21 = _scaled(P0)
    lo, hi, its = _search(S, rt, gmax)
    if gamma is None:
        g = hi * gr
    else:
        g = check_scalar("gamma", gamma, positive=True)
        if g < hi and _solve(S, g)[0] is None:
            raise InfeasibleGammaError(
                f"gamma = {g:.6g} is below the optimal output-feedback level gamma_opt = "
                f"{hi:.6g} (feasible) / {lo:.6g} (infeasible) for this plant",
                gamma=g, gamma_opt=hi)
    sol, why = _solve(S, g)
    its += 1
    if sol is None:  # g just above the bracket can fail by rounding: nudge upward
        g2 = g * (1 + 10 * rt)
        sol, why = _solve(S, g2)
        if sol is None:
            raise InfeasibleGammaError(f"gamma = {g:.6g}: {why}", gamma=g, gamma_opt=hi)
        g = g2
    Ah, Bh, Ch, Dh = _central_controller(S, sol, g)
    # undo the scalings: u = R12 u_bar, y_bar = L21 y
    Ak, Bk, Ck, Dk = Ah, Bh @ L21, R12 @ Ch, R12 @ Dh @ L21
    # undo the D22 removal: K = K0 (I + D22 K0)^-1
    if np.any(P.D22):
        M = np.eye(P.sizes[2]) + Dk @ P.D22
        if np.linalg.cond(M) > 1e12:
            raise ArgumentError("the loop is not well posed: I + Dk D22 is singular")
        Mi = np.linalg.inv(M)
        Ak, Bk, Ck, Dk = (Ak - Bk @ P.D22 @ Mi @ Ck, Bk - Bk @ P.D22 @ Mi @ Dk, Mi @ Ck,
                          Mi @ Dk)
    Acl, Bcl, Ccl, Dcl = lower_lft(P, Ak, Bk, Ck, Dk)
    eigs = np.linalg.eigvals(Acl).astype(np.complex128)  # complex even if all are real
    nr = hinf_norm(Acl, Bcl, Ccl, Dcl, rtol=1e-10)
    msg = (f"central controller of order {Ak.shape[0]} at gamma = {g:.6g} (gamma_opt = "
           f"{hi:.6g}); closed-loop ||T_zw||_inf = {nr.norm:.6g} (independent check), "
           f"rho(XY)/gamma^2 = {sol.rho:.3g}")
    return OutputFeedbackResult(
        A=Ak, B=Bk, C=Ck, D=Dk, gamma=float(g), gamma_opt=float(hi),
        gamma_bracket=(float(lo), float(hi)), closed_loop_norm=float(nr.norm),
        closed_loop_eigs=eigs, spectral_radius=sol.rho, residual_X=sol.res_x,
        residual_Y=sol.res_y, min_eig_X=sol.min_x, min_eig_Y=sol.min_y, iterations=its,
        status="ok", message=msg)
