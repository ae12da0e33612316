r"""The closed set of run outcomes, used by simulation results, batches, domains, sweeps,
figures and claims.

====================== ====================================================================
status                 meaning
====================== ====================================================================
``settled``            reached ``t_final`` and |y - r| <= abs_tol + rel_tol |r| at every
                       output sample of the last ``window`` seconds (:class:`SettleSpec`)
``not_settled``        reached ``t_final`` without settling (reaching the end time says
                       nothing about stability)
``diverged``           non-finite state, or |z|_inf beyond the divergence bound
``outside_validity``   the simulated model left its domain of validity: its mass matrix
                       M(delta) lost definiteness (Sherman-Morrison denominator
                       1 + (delta' N delta) [M0^-1]_00 <= :data:`MASS_MARGIN`), or the tip
                       deflection |Phi_e' delta| / L0 passed the stated bound (default 10 %);
                       this is never an instability verdict
``integration_failed`` the integrator gave up with a finite state: step-size underflow or
                       ``max_steps`` accepted steps
``limit``              a stop requested by the caller: torque limit with ``torque_mode="stop"``
                       or the plant ``state_bound``
====================== ====================================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, TypeGuard, get_args

from ..exceptions import ArgumentError
from ..validation import check_scalar

RunStatus = Literal["settled", "not_settled", "diverged", "outside_validity",
                    "integration_failed", "limit"]
#: every run status, in the order of the table above
RUN_STATUSES: tuple[str, ...] = get_args(RunStatus)
#: statuses of runs that reached the end time (the response can be judged)
REACHED_END: tuple[str, ...] = ("settled", "not_settled")


def is_run_status(value: object) -> TypeGuard[RunStatus]:
    """Whether ``value`` is one of :data:`RUN_STATUSES`."""
    return isinstance(value, str) and value in RUN_STATUSES


def run_status(value: str, name: str = "status") -> RunStatus:
    """``value`` checked against the closed set :data:`RUN_STATUSES`.

    Raises
    ------
    ArgumentError
        If ``value`` is not a run status (the message names the allowed ones).
    """
    if not is_run_status(value):
        raise ArgumentError(f"{name}: must be one of {', '.join(RUN_STATUSES)}, got {value!r}")
    return value


#: default bound on the tip deflection |Phi_e' delta| / L0 (fraction of the link length)
DEFLECTION_BOUND = 0.1
#: the mass matrix counts as lost when 1 + (delta' N delta) [M0^-1]_00 falls to this value
#: ([M(delta)^-1]_00 is then 1000 x its value at delta = 0)
MASS_MARGIN = 1e-3


@dataclass(frozen=True)
class SettleSpec:
    """"Settled" = |y - r| <= ``abs_tol + rel_tol |r|`` over the last ``window`` seconds.

    Checked at the output samples (``dt_out``) of the last window; y is the tip position in
    rad (2.9) for the arm, the first output C x for a linear plant.
    """

    abs_tol: float = 0.01
    rel_tol: float = 0.02
    window: float = 1.0

    def __post_init__(self) -> None:
        check_scalar("abs_tol", self.abs_tol, nonnegative=True)
        check_scalar("rel_tol", self.rel_tol, nonnegative=True)
        check_scalar("window", self.window, nonnegative=True)

    def describe(self) -> str:
        """One phrase for a claim's ``how``."""
        return (f"settled = |y - r| <= {self.abs_tol:g} + {self.rel_tol:g}|r| over the last "
                f"{self.window:g} s")

