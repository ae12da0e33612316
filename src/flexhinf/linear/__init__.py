"""Linear H-infinity tools (Ch. 3.5, 5.4, 6): Riccati (3.7) and gamma-iteration, H-infinity
norms, balancing, the bound (6.15), internal models, the robust regulator of Theorem 6.3,
mode selection (6.5.1), parametric perturbation, the Appendix D data, and H-infinity
output feedback (two Riccati equations, Ch. 8).

The names are imported from their submodules on first use (PEP 562)."""

from typing import TYPE_CHECKING

from .._lazy import guard_shadowed, lazy_exports

#: public name -> submodule that defines it
_EXPORTS = {
    "balanced_realization": "balance", "hankel_singular_values": "balance",
    "select_modes": "mode_selection", "hinf_norm": "norms",
    "hinf_output_feedback": "output_feedback",
    "internal_model": "internal_model",
    "closed_loop": "regulator", "design_regulator": "regulator",
    "robust_regulator": "regulator",
    "optimal_gamma": "riccati", "solve_hinf_riccati": "riccati",
    "unmodeled_norms": "unmodeled",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
# ``internal_model`` is both a submodule and the function it defines: the function stays
# the package attribute even when the submodule is imported first (it is no longer
# imported with the package: ``flexhinf hji`` does not need it)
guard_shadowed(__name__, ("internal_model",))

if TYPE_CHECKING:  # the same names, for type checkers and IDEs
    from .balance import balanced_realization, hankel_singular_values
    from .internal_model import internal_model
    from .mode_selection import select_modes
    from .norms import hinf_norm
    from .output_feedback import hinf_output_feedback
    from .regulator import closed_loop, design_regulator, robust_regulator
    from .riccati import optimal_gamma, solve_hinf_riccati
    from .unmodeled import unmodeled_norms

__all__ = ["balanced_realization", "closed_loop", "design_regulator", "hankel_singular_values",
           "hinf_norm", "hinf_output_feedback", "internal_model", "optimal_gamma",
           "robust_regulator", "select_modes", "solve_hinf_riccati", "unmodeled_norms"]
