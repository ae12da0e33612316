r"""Mode-selection procedure 6.5.1 generalised to n links: plant modes per link (issue 16).

The thesis chooses one number, the first unmodeled mode i of the single link (Steps 3-5,
:mod:`flexhinf.linear.mode_selection`).  For an n-link arm the unmodeled dynamics are the
high modes of *each* link (Ch. 8); the generalisation (docs/multilink.md):

* **Step 3** (plant / unmodeled split): in the modal form (6.7) of the linearised arm
  (:func:`flexhinf.models.multilink_modal.modal_form`: tip angle y_i of every link, rigid
  velocities, one companion block per coupled mode, attributed to a link) a vector
  ``k = (k_1..k_n)`` keeps the k_j lowest coupled modes of link j in the plant; the others
  are link j's unmodeled dynamics ``Delta_j = (A_vj, B_vj, C_vj)``, ``C_vj`` the rows of
  ``A_xv`` (the tip rows, as (6.12)) in link j's columns.
* **Step 4** per link: ``gamma_vj`` sizes ``Delta_j``: ``general`` reading (the default,
  like the single-link ``general`` reading): the bound (6.15) of link j's first unmodeled
  block in its general form ``||n_0|| / (zeta omega^2) + ||n_1|| / (zeta omega)`` with the
  matrix numerator coefficients (spectral norms; n inputs, n outputs); ``exact``:
  ``||Delta_j||_inf``.
* **Step 5** jointly: the unmodeled dynamics act together, as a block-diagonal
  ``Delta = diag(Delta_j)``.  Normalising each block by its own size, (6.22) is solved with
  ``K = [gamma_v1 A_xv,1, ..., gamma_vn A_xv,n]`` at ``gamma = 1 - 1e-6`` (a stabilising
  PSD solution decides, as in the single-link procedure).  For n = 1 this is exactly the
  single-link Step 5 (scaling K by gamma_v is the same as testing gamma < 1/gamma_v).
  Departure from the thesis: a single Delta becomes a structured one; the test with fixed
  unit scalings is sufficient, not necessary (D-scalings would be less conservative).
* **Choice**: every k with ``0 <= k_j <= m_j`` is tested; the result is the passing k with
  the smallest total number of plant modes (ties: smallest largest entry, then
  lexicographic), and the set of minimal passing vectors (no other passing vector is
  entrywise smaller or equal).  ``k = m`` (no unmodeled dynamics) always passes (LQR).

For n = 1 the procedure returns the single-link result (tests: 3 plant modes for the
6- and 10-mode thesis arm in the ``general`` reading, thesis 6.5.1).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, InfeasibleGammaError
from ..models.multilink import MultiLinkModel
from ..models.multilink_modal import MultiLinkModalForm, modal_form
from ..validation import check_scalar
from .norms import hinf_norm
from .riccati import solve_hinf_riccati

__all__ = ["MULTILINK_READINGS", "MultiLinkModeRow", "MultiLinkModeSelection",
           "select_modes_per_link"]

MultiLinkReading = Literal["general", "exact"]
#: readings of Step 4 (module docstring)
MULTILINK_READINGS: tuple[MultiLinkReading, ...] = ("general", "exact")
SelectionStatus = Literal["ok"]


@dataclass(frozen=True)
class MultiLinkModeRow:
    """One tested vector of plant modes per link.

    ``gamma_v[j]`` sizes link j's unmodeled dynamics (nan when it has none); ``min_eig_P``
    is the smallest eigenvalue of the (6.22) solution of Step 5 (nan when infeasible);
    ``riccati_residual`` its relative residual (nan when infeasible).
    """

    plant_modes: tuple[int, ...]
    gamma_v: tuple[float, ...]
    feasible: bool
    min_eig_P: float
    riccati_residual: float

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready)."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class MultiLinkModeSelection:
    """Result of :func:`select_modes_per_link`.

    Attributes
    ----------
    plant_modes : tuple of int
        The chosen plant modes per link (module docstring).
    minimal : tuple of tuple of int
        All minimal passing vectors.
    rows : tuple of MultiLinkModeRow
        Every tested vector, in the order tested.
    reading, theta, output_weight, status, message
    """

    plant_modes: tuple[int, ...]
    minimal: tuple[tuple[int, ...], ...]
    rows: tuple[MultiLinkModeRow, ...]
    reading: MultiLinkReading
    theta: tuple[float, ...]
    output_weight: float
    status: SelectionStatus
    message: str

    def row(self, plant_modes: tuple[int, ...] | list[int]) -> MultiLinkModeRow:
        """The row of a given vector."""
        key = tuple(int(k) for k in plant_modes)
        for r in self.rows:
            if r.plant_modes == key:
                return r
        raise ArgumentError(f"plant_modes: {list(key)} was not tested; tested vectors have "
                            f"entries 0..modes per link")


def _partition(mf: MultiLinkModalForm, k: tuple[int, ...]) -> tuple[NDArray[np.float64], list]:
    """Plant indices into X and, per link, the unmodeled block list (mode indices)."""
    nl = mf.n_links
    xi = list(range(2 * nl))
    unm: list[list[int]] = []
    for j in range(nl):
        own = mf.modes_of_link(j)
        unm.append([int(b) for b in own[k[j]:]])
    keep = sorted(int(b) for j in range(nl) for b in mf.modes_of_link(j)[:k[j]])
    for b in keep:
        s = mf.block(b)
        xi += [s.start, s.start + 1]
    return np.array(xi), unm


def _gamma_v(mf: MultiLinkModalForm, blocks: list[int], reading: MultiLinkReading
             ) -> float:
    A, B = mf.A, mf.B
    nl = mf.n_links
    if reading == "general":
        s = mf.block(blocks[0])  # first (lowest) unmodeled block of the link
        Ak, Bk, Ck = A[s, s], B[s], A[:nl, s]
        w = math.sqrt(float(np.linalg.det(Ak)))
        z = -float(np.trace(Ak)) / (2 * w)
        adj = np.array([[Ak[1, 1], -Ak[0, 1]], [-Ak[1, 0], Ak[0, 0]]])
        n1 = np.linalg.norm(Ck @ Bk, 2)
        n0 = np.linalg.norm(Ck @ adj @ Bk, 2)
        return float(n0 / (z * w * w) + n1 / (z * w))
    idx = np.concatenate([np.arange(mf.block(b).start, mf.block(b).stop) for b in blocks])
    return float(hinf_norm(A[np.ix_(idx, idx)], B[idx], A[:nl, idx]).norm)


def select_modes_per_link(model: MultiLinkModel, theta: ArrayLike | None = None, *,
                          reading: MultiLinkReading = "general",
                          output_weight: float = 1.0) -> MultiLinkModeSelection:
    """Choose the number of plant modes of each link (6.5.1 generalised, module docstring).

    Parameters
    ----------
    model
        The n-link arm (damped: every coupled mode must be a stable complex pair).
    theta
        Configuration of the linearisation (default: all joints 0).
    reading
        ``"general"`` (bound (6.15), general form) or ``"exact"`` (H-infinity norm).
    output_weight
        rho in ``z = [rho y; u]`` (y the tip angles; 1 as (6.19)).

    Raises
    ------
    ArgumentError
        Unknown reading, non-positive weight, not a MultiLinkModel.
    ModelError
        The modal form (6.7) does not exist (over-damped or undamped modes).
    """
    if not isinstance(model, MultiLinkModel):
        raise ArgumentError(f"model: expected a MultiLinkModel, got {type(model).__name__}")
    if reading not in MULTILINK_READINGS:
        raise ArgumentError(f"reading: must be one of {list(MULTILINK_READINGS)}, got "
                            f"{reading!r}")
    rho = check_scalar("output_weight", output_weight, positive=True)
    th = np.zeros(model.n_links) if theta is None else theta
    mf = modal_form(model, th)
    if np.any(mf.zeta <= 0):
        from ..exceptions import ModelError
        raise ModelError("select_modes_per_link: the arm has undamped modes (zeta = 0); "
                         "gamma_v is infinite. Add joint friction or structural damping")
    nl = mf.n_links
    counts = [int(mf.modes_of_link(j).size) for j in range(nl)]
    cands = sorted(itertools.product(*[range(c + 1) for c in counts]),
                   key=lambda k: (sum(k), max(k), k))
    rows: list[MultiLinkModeRow] = []
    for k in cands:
        xi, unm = _partition(mf, k)
        vi = np.setdiff1d(np.arange(mf.A.shape[0]), xi)
        A_x, B_x = mf.A[np.ix_(xi, xi)], mf.B[xi]
        J = np.zeros((nl, xi.size))
        J[:, :nl] = rho * np.eye(nl)
        gv = []
        cols = []
        for j in range(nl):
            if not unm[j]:
                gv.append(math.nan)
                continue
            g = _gamma_v(mf, unm[j], reading)
            gv.append(g)
            idx = np.concatenate([np.arange(mf.block(b).start, mf.block(b).stop)
                                  for b in unm[j]])
            cols.append(g * mf.A[np.ix_(xi, idx)])
        K = np.hstack(cols) if cols else np.zeros((xi.size, 0))
        gamma = (1.0 - 1e-6) if vi.size else math.inf
        try:
            ric = solve_hinf_riccati(A_x, B_x, K, J, gamma)
            me, rr, ok = float(ric.min_eig_P), float(ric.residual), True
        except InfeasibleGammaError:
            me, rr, ok = math.nan, math.nan, False
        rows.append(MultiLinkModeRow(plant_modes=tuple(int(v) for v in k), gamma_v=tuple(gv),
                                     feasible=ok, min_eig_P=me, riccati_residual=rr))
    passing = [r.plant_modes for r in rows if r.feasible]
    minimal = tuple(p for p in passing
                    if not any(q != p and all(a <= b for a, b in zip(q, p, strict=True))
                               for q in passing))
    best = passing[0]  # candidates are sorted by (total, largest, lexicographic)
    msg = (f"{nl}-link arm at theta = {[round(float(t), 6) for t in mf.theta]}, modes per link "
           f"{counts}, {reading} reading: plant modes per link {list(best)} (minimal "
           f"passing: {[list(p) for p in minimal]}; {len(rows)} vectors tested)")
    return MultiLinkModeSelection(plant_modes=best, minimal=minimal, rows=tuple(rows),
                                  reading=reading, theta=tuple(float(t) for t in mf.theta),
                                  output_weight=rho, status="ok", message=msg)
