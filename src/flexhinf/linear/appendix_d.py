r"""Appendix D as data: the printed system and controllers, evaluated as printed.

The printed plant (3 deflection modes, x in R^8) and unmodeled dynamics (modes 4-6, v in R^6),
the perturbation ``Delta_A = diag(Delta_A_x, Delta_A_v)`` and the two printed controllers
(6.23) ("proposed": designed with the unmodeled dynamics; "standard": 3-mode model without
them) are shipped in ``flexhinf/data/appendix_d.json`` (4 printed decimals; the OCR "C" in the
first column of A_x is read as 0).  :func:`evaluate_printed` closes the loop of the *full*
14-state system with each controller and reports nominal stability, the critical scale k* of
``A + k Delta_A``, stability at ``1.17 Delta_A`` and the tracking of sines; nothing is tuned.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources

import control
import numpy as np
from numpy.typing import NDArray

from ..models.modal import PlantSplit
from .norms import hinf_norm
from .perturbation import CriticalScale, critical_scale
from .regulator import closed_loop, controller_from_matrices
from .unmodeled import unmodeled_norms

__all__ = ["AppendixD", "ControllerEvaluation", "evaluate_printed", "load_appendix_d"]


@dataclass(frozen=True)
class AppendixD:
    """The printed Appendix D data."""

    split: PlantSplit
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    Delta_A: NDArray[np.float64]
    controllers: dict[str, control.StateSpace]
    source: str

    @property
    def n_x(self) -> int:
        """Plant order (8)."""
        return self.split.n_x


def load_appendix_d() -> AppendixD:
    """Load ``data/appendix_d.json`` (the matrices exactly as printed)."""
    text = resources.files("flexhinf").joinpath("data/appendix_d.json").read_text()
    d = json.loads(text)
    A_x = np.array(d["A_x"], dtype=float)
    A_xv = np.array(d["A_xv"], dtype=float)
    B_x = np.array(d["B_x"], dtype=float).reshape(-1, 1)
    A_v = np.array(d["A_v"], dtype=float)
    B_v = np.array(d["B_v"], dtype=float).reshape(-1, 1)
    C_v = np.array(d["C_v"], dtype=float).reshape(1, -1)
    nx, nv = A_x.shape[0], A_v.shape[0]
    C_x = np.zeros((1, nx))
    C_x[0, 0] = 1.0
    split = PlantSplit(i=4, A_x=A_x, A_xv=A_xv, B_x=B_x, C_x=C_x, A_v=A_v, B_v=B_v, C_v=C_v)
    A = np.block([[A_x, A_xv], [np.zeros((nv, nx)), A_v]])
    B = np.vstack([B_x, B_v])
    dA = np.diag(np.concatenate([d["Delta_A_x_diag"], d["Delta_A_v_diag"]]))
    ctrls = {}
    for key, name in (("controller_proposed", "proposed"), ("controller_standard", "standard")):
        c = d[key]
        ctrls[name] = controller_from_matrices(c["A_c"], c["B_c"], c["C_c"], c["D_c"])
    return AppendixD(split=split, A=A, B=B, Delta_A=dA, controllers=ctrls, source=d["source"])


@dataclass(frozen=True)
class ControllerEvaluation:
    """One printed controller on the full printed system."""

    name: str
    nominal_abscissa: float
    nominal_stable: bool
    kstar: CriticalScale
    stable_at_1_17: bool
    abscissa_at_1_17: float
    step_dc_gain: float
    sine_error_ratio: dict[float, float]

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {"name": self.name, "nominal_abscissa": self.nominal_abscissa,
                "nominal_stable": self.nominal_stable, "kstar": self.kstar.k_star,
                "kstar_crossing_eigenvalue": self.kstar.crossing_eigenvalue,
                "kstar_message": self.kstar.message, "stable_at_1.17": self.stable_at_1_17,
                "abscissa_at_1.17": self.abscissa_at_1_17, "step_dc_gain": self.step_dc_gain,
                "sine_error_ratio": {str(k): v for k, v in self.sine_error_ratio.items()}}


def _abscissa(A: NDArray[np.float64]) -> float:
    return float(np.max(np.linalg.eigvals(A).real))


def evaluate_controller(name: str, A: NDArray[np.float64], B: NDArray[np.float64],
                        dA: NDArray[np.float64],
                        ctrl: control.StateSpace, n_x: int, *,
                        sine_frequencies: tuple[float, ...] = (1.0, 4.0),
                        k_max: float = 10.0) -> ControllerEvaluation:
    """Nominal stability, k*, stability at 1.17 Delta_A and sine tracking of one controller.

    ``sine_error_ratio[w] = |1 - T(j w)|`` with T the reference-to-tip transfer: the
    steady-state tracking-error amplitude per unit reference amplitude (0 = exact tracking;
    only meaningful for a stable loop, ``nan`` otherwise).
    """
    cl0 = closed_loop(A, B, ctrl, n_x)
    A0 = np.asarray(cl0.A)
    q = A0.shape[0] - A.shape[0]
    D = np.zeros_like(A0)
    D[:A.shape[0], :A.shape[0]] = dA
    a0 = _abscissa(A0)
    ks = critical_scale((A0, D), k_max=k_max, grid=400)
    a117 = _abscissa(A0 + 1.17 * D)
    stable = a0 < 0
    if stable:
        T = cl0[0, 0]
        dc = float(np.real(T(0.0))) if True else math.nan
        ratios = {float(w): float(abs(1.0 - T(1j * w))) for w in sine_frequencies}
    else:
        dc = math.nan
        ratios = {float(w): math.nan for w in sine_frequencies}
    del q
    return ControllerEvaluation(name=name, nominal_abscissa=a0, nominal_stable=bool(stable),
                                kstar=ks, stable_at_1_17=bool(a117 < 0), abscissa_at_1_17=a117,
                                step_dc_gain=dc, sine_error_ratio=ratios)


def evaluate_printed(data: AppendixD | None = None, *, k_max: float = 10.0) -> dict:
    """Everything ``flexhinf appendix-d`` prints, as plain data.

    Keys: ``controllers`` (per controller :meth:`ControllerEvaluation.to_dict`),
    ``unmodeled`` (H-infinity norm of (A_v, B_v, C_v) with its frequency, the first-block norm,
    the bound (6.15) of the printed first block, 2 sigma_1), ``open_loop_abscissa``.
    """
    d = data if data is not None else load_appendix_d()
    s = d.split
    un = unmodeled_norms(s.A_v, s.B_v, s.C_v, block_tol=1e-3, first_index=4)
    nr = hinf_norm(s.A_v, s.B_v, s.C_v)
    controllers: dict[str, object] = {}
    for name, ctrl in d.controllers.items():
        ev = evaluate_controller(name, d.A, d.B, d.Delta_A, ctrl, d.n_x, k_max=k_max)
        controllers[name] = ev.to_dict()
    out = {
        "source": d.source,
        "open_loop_abscissa": _abscissa(d.A),
        "unmodeled": {
            "hinf_norm": nr.norm, "peak_frequency": nr.peak_frequency,
            "first_block_norm": un.first_block, "bound_6_15_first_block": un.bound_6_15,
            "bound_all_blocks": un.bound_all_blocks, "two_sigma1": un.two_sigma1,
            "two_sigma1_squared": un.two_sigma1_squared,
            "blocks": [b.__dict__ for b in un.blocks],
        },
        "controllers": controllers,
    }
    return out
