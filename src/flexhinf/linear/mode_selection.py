r"""Mode-selection procedure of Sec. 6.5.1 (Steps 1-8) for any number of modes.

For ``i = 1, 2, ...`` (first unmodeled mode) the plant (6.11) and unmodeled dynamics (6.12)
are built (Step 3), ``gamma_v`` is sized (Step 4) and (6.22) is checked for a positive-definite
solution at some ``gamma < 1/gamma_v`` (Step 5): this holds iff the optimal level of (6.22),
``gamma_opt(i)``, is below ``1/gamma_v(i)``.  The first such i is returned; Steps 6-8 (the
regulator) are :func:`flexhinf.linear.regulator.design_regulator` at that i.

Four readings of Steps 4-5 are evaluated side by side (docs/linear.md), keyed in
:attr:`ModeSelectionResult.i_min`:

* ``literal`` (what Step 4 prescribes): gamma_v from the formula (6.15) as printed,
  ``|alpha| / (xi_i omega_i^2)`` with ``alpha = beta phi_i'(L0) phi_i(L0)``, the static
  numerator ``n_0`` of the first unmodeled block's transfer function (for the block of (6.6)
  with position output, ``n_0 = beta phi_i' phi_i``); Step 5 with (6.22), ``K = A_xv``;
* ``exact``: Step 4 with the exact ``||(A_v, B_v, C_v)||_inf``; Step 5 with ``K = A_xv``;
* ``thesis`` (historical name; also ``general``): Step 4 with the general form of the bound
  of :mod:`flexhinf.linear.unmodeled` (first block), Step 5 with ``K = A_xv``;
* ``small_gain``: the exact ``||(A_v, B_v, C_v)||_inf`` and (6.22) with the disturbance
  ``y_v = C_v v`` entering the tip row (``K = e_1``) -- the loop whose gain Theorem 6.4 bounds.

:func:`select_modes` runs on a :class:`~flexhinf.models.modal.ModalModel`;
:func:`select_modes_state_space` on full modal matrices such as the printed Appendix D
system (re-partitioned at every i by :func:`split_state_space`).

Because ``A_xv A_xv' = |C_v|^2 e_1 e_1'`` for the modal model, ``gamma_opt`` of the thesis
reading is ``|C_v|`` times that of the small-gain reading; both come from one
gamma-iteration per i.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ArgumentError, InfeasibleGammaError
from ..models.modal import ModalModel, PlantSplit
from ..validation import check_matrix, check_scalar
from .riccati import optimal_gamma, solve_hinf_riccati
from .unmodeled import unmodeled_norms

__all__ = ["READINGS", "ModeSelectionResult", "ModeSelectionRow", "select_modes",
           "select_modes_state_space", "split_state_space"]

#: the readings of Steps 4-5 (module docstring); "literal" is what Step 4 prescribes
READINGS = ("literal", "exact", "general", "small_gain")


@dataclass(frozen=True)
class ModeSelectionRow:
    """One i of the procedure.

    ``gamma_v_bound`` (6.15), ``gamma_v_exact`` (H-infinity norm of (6.12)),
    ``gamma_opt_thesis`` (of (6.22) with K = A_xv), ``gamma_opt_small_gain`` (K = e_1),
    feasibility of Step 5 in both readings, and the smallest eigenvalue of P at
    ``(1 - 1e-6)/gamma_v`` (nan when (6.22) has no verified stabilising PSD solution there,
    which is the Step 5 test used; see ``_step5``).
    """

    i: int
    plant_modes: int
    gamma_v_bound: float
    gamma_v_exact: float
    norm_C_v: float
    gamma_opt_thesis: float
    gamma_opt_small_gain: float
    feasible_thesis: bool
    feasible_small_gain: bool
    min_eig_P_thesis: float
    min_eig_P_small_gain: float
    gamma_v_literal: float = math.nan
    feasible_literal: bool = False
    feasible_exact: bool = False

    def feasible(self, reading: str) -> bool:
        """Step 5 outcome under ``reading`` (one of :data:`READINGS`)."""
        return {"literal": self.feasible_literal, "exact": self.feasible_exact,
                "general": self.feasible_thesis, "small_gain": self.feasible_small_gain}[reading]

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready with cli._common.to_jsonable)."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class ModeSelectionResult:
    """Table of the procedure and the minimum first unmodeled mode in both readings."""

    rows: tuple[ModeSelectionRow, ...]
    i_min_thesis: int | None
    i_min_small_gain: int | None
    modes: int
    frequencies: tuple[float, ...]
    output_weight: float
    message: str
    i_min: dict[str, int | None] = field(default_factory=dict)

    def plant_modes(self, reading: str) -> int | None:
        """Deflection modes kept in the plant (``i_min - 1``) under ``reading``."""
        i = self.i_min[reading]
        return None if i is None else i - 1

    @property
    def plant_modes_thesis(self) -> int | None:
        """Deflection modes kept in the plant for the thesis reading (``i_min - 1``)."""
        return None if self.i_min_thesis is None else self.i_min_thesis - 1

    @property
    def plant_modes_small_gain(self) -> int | None:
        """Deflection modes kept in the plant for the small-gain reading."""
        return None if self.i_min_small_gain is None else self.i_min_small_gain - 1


def _step5(F, G, K, J, gamma_v: float) -> float:
    """Smallest eigenvalue of P at gamma just below 1/gamma_v (nan if (6.22) is infeasible).

    Step 5 asks for a positive-*definite* P; we accept the verified stabilising PSD solution
    (as (3.7) does): for large plants the weakly weighted high modes give eigenvalues of P at
    the 1e-16 level whose sign is round-off, so strict definiteness is not decidable.

    The feasible gammas of (6.22) form the interval (gamma_opt, inf), so "a positive-definite
    solution for some gamma < 1/gamma_v" (Step 5) is decided by one solve at
    ``gamma = (1 - 1e-6) / gamma_v``.
    """
    try:
        return solve_hinf_riccati(F, G, K, J, (1.0 - 1e-6) / gamma_v).min_eig_P
    except InfeasibleGammaError:
        return math.nan


def split_state_space(A: ArrayLike, B: ArrayLike, i: int) -> PlantSplit:
    """Plant / unmodeled split (6.8)-(6.12) of a full modal system at first unmodeled mode i.

    ``A`` (n x n, n = 2 (m + 1)) and ``B`` (n x 1) in the coordinates (6.7): the first two
    states are (y, theta'), then one 2 x 2 block per deflection mode; ``x`` is the first
    ``2 i`` states and ``C_v`` the first row of ``A_xv`` (6.12).

    Raises
    ------
    ArgumentError
        ``i`` outside 1..m+1, or ``A`` is not block upper triangular at that split.
    """
    Am = check_matrix("A", A, square=True)
    n = Am.shape[0]
    Bm = check_matrix("B", B, shape=(n, 1))
    if n % 2 or n < 2:
        raise ArgumentError(f"A: expected an even order 2 (m + 1), got {n}")
    m = n // 2 - 1
    if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 1 <= i <= m + 1:
        raise ArgumentError(f"i: first unmodeled mode must be an integer in 1..{m + 1}, "
                            f"got {i!r}")
    nx = 2 * int(i)
    if np.any(Am[nx:, :nx] != 0.0):
        raise ArgumentError(f"A: not block upper triangular at i = {i} (A_vx != 0)")
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    A_xv = Am[:nx, nx:].copy()
    return PlantSplit(i=int(i), A_x=Am[:nx, :nx].copy(), A_xv=A_xv, B_x=Bm[:nx].copy(),
                      C_x=C[:, :nx], A_v=Am[nx:, nx:].copy(), B_v=Bm[nx:].copy(),
                      C_v=A_xv[:1].copy())


def select_modes(model: ModalModel, *, frequencies: Sequence[float] = (0.0,),
                 output_weight: float = 1.0, rtol: float = 1e-3,
                 stop_at_first: bool = False) -> ModeSelectionResult:
    """Run Steps 1-5 of 6.5.1 for every ``i = 1..m+1`` and return the table.

    Parameters
    ----------
    model
        Linear modal model (6.7) (:func:`flexhinf.models.modal.modal_model`).
    frequencies
        Exosystem frequencies (Step 1; they do not affect Steps 3-5).
    output_weight
        Weight rho of the tip in ``z = [rho C_x x; u]`` (1 in (6.19)).
    rtol
        Relative accuracy of the reported gamma_opt (informative: the Step 5 decision is
        made by a direct solve at ``(1 - 1e-6) / gamma_v``, see ``_step5``).
    stop_at_first
        Stop after the first i that is feasible in every reading (faster).
    """
    if not isinstance(model, ModalModel):
        raise ArgumentError(f"model: expected a ModalModel, got {type(model).__name__}")
    return _select(model.split, model.m, frequencies=frequencies,
                   output_weight=output_weight, rtol=rtol, stop_at_first=stop_at_first,
                   block_tol=1e-6)


def select_modes_state_space(A: ArrayLike, B: ArrayLike, *, frequencies: Sequence[float] = (0.0,),
                             output_weight: float = 1.0, rtol: float = 1e-3,
                             block_tol: float = 1e-3) -> ModeSelectionResult:
    """:func:`select_modes` on full modal matrices (e.g. the printed App. D system, whose
    rounded entries need ``block_tol = 1e-3`` to be read as block diagonal)."""
    Am = check_matrix("A", A, square=True)
    Bm = check_matrix("B", B, shape=(Am.shape[0], 1))
    m = Am.shape[0] // 2 - 1
    return _select(lambda i: split_state_space(Am, Bm, i), m, frequencies=frequencies,
                   output_weight=output_weight, rtol=rtol, stop_at_first=False,
                   block_tol=check_scalar("block_tol", block_tol, positive=True))


def _select(split_of: Callable[[int], PlantSplit], m: int, *, frequencies: Sequence[float],
            output_weight: float, rtol: float, stop_at_first: bool,
            block_tol: float) -> ModeSelectionResult:
    rho = check_scalar("output_weight", output_weight, positive=True)
    rtol = check_scalar("rtol", rtol, positive=True, high=0.1)
    from .internal_model import internal_model

    im = internal_model(frequencies)
    rows: list[ModeSelectionRow] = []
    i_min: dict[str, int | None] = dict.fromkeys(READINGS)
    for i in range(1, m + 2):
        s = split_of(i)
        J = rho * s.C_x
        if s.n_v:
            un = unmodeled_norms(s.A_v, s.B_v, s.C_v, first_index=i, block_tol=block_tol)
            gvb, gve = un.bound_6_15, un.exact
            b0 = un.blocks[0]
            gvl = abs(b0.n0) / (b0.zeta * b0.omega**2)
            E = np.zeros((s.n_x, 1))
            E[0, 0] = 1.0
            go = optimal_gamma(s.A_x, s.B_x, E, J, rtol=rtol).gamma_opt
            cn = float(np.linalg.norm(s.C_v))
            go_th = cn * go
            me_th = _step5(s.A_x, s.B_x, s.A_xv, J, gvb)
            me_sg = _step5(s.A_x, s.B_x, E, J, gve)
            f_th = bool(np.isfinite(me_th))
            f_sg = bool(np.isfinite(me_sg))
            f_li = bool(gvl > 0 and np.isfinite(_step5(s.A_x, s.B_x, s.A_xv, J, gvl))) \
                if gvl > 0 else True
            f_ex = bool(np.isfinite(_step5(s.A_x, s.B_x, s.A_xv, J, gve)))
        else:  # i = m + 1: no unmodeled dynamics, (6.22) is the LQR equation
            gvb = gve = gvl = 0.0
            cn = 0.0
            go = go_th = 0.0
            me = solve_hinf_riccati(s.A_x, s.B_x, np.zeros((s.n_x, 0)), J, math.inf).min_eig_P
            me_th = me_sg = me
            f_th = f_sg = f_li = f_ex = True
        row = ModeSelectionRow(i=i, plant_modes=i - 1, gamma_v_bound=gvb, gamma_v_exact=gve,
                               norm_C_v=cn, gamma_opt_thesis=go_th, gamma_opt_small_gain=go,
                               feasible_thesis=f_th, feasible_small_gain=f_sg,
                               min_eig_P_thesis=me_th, min_eig_P_small_gain=me_sg,
                               gamma_v_literal=gvl, feasible_literal=f_li,
                               feasible_exact=f_ex)
        rows.append(row)
        for r in READINGS:
            if i_min[r] is None and row.feasible(r):
                i_min[r] = i
        if stop_at_first and all(v is not None for v in i_min.values()):
            break
    i_th, i_sg = i_min["general"], i_min["small_gain"]
    msg = (f"{m}-mode arm, z = [{rho:g} y; u]: i_min (plant modes) by reading: " + ", ".join(
        f"{r} {v} ({None if v is None else v - 1})" for r, v in i_min.items()))
    return ModeSelectionResult(rows=tuple(rows), i_min_thesis=i_th, i_min_small_gain=i_sg, modes=m,
                               frequencies=im.frequencies, output_weight=rho, message=msg,
                               i_min=i_min)
