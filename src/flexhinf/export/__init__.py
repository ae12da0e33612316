"""Controllers as data and as code: controller files and C / MATLAB / Python generators.

``export`` sits beside ``sim``: it reads controllers (HJI regulators, Theorem 6.3 results,
HJI solutions of specs) into one plain-data form, :class:`ControllerData`, and writes
controller files (:func:`save_controller` / :func:`load_controller`) and source code
(:func:`export_c`, :func:`export_matlab`, :func:`export_python`).  Output-feedback
controllers of the arm's sensors (:func:`from_measured`, :func:`from_observer`; file format
2) run as sampled systems (:class:`DiscreteController`, generated ``init`` / ``step``).

The names are imported from their submodules on first use (PEP 562).
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

#: public name -> submodule that defines it
_EXPORTS = {
    **dict.fromkeys(("export_c", "export_matlab", "export_python"), "codegen"),
    **dict.fromkeys(("FORMAT", "ControllerData", "from_hji_result", "from_measured",
                     "from_observer", "from_regulator", "from_thm63", "model_hash"), "data"),
    "DiscreteController": "discrete",
    **dict.fromkeys(("load_controller", "save_controller"), "files"),
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:  # the same names, for type checkers and IDEs
    from .codegen import export_c, export_matlab, export_python
    from .data import (
        FORMAT,
        ControllerData,
        from_hji_result,
        from_measured,
        from_observer,
        from_regulator,
        from_thm63,
        model_hash,
    )
    from .discrete import DiscreteController
    from .files import load_controller, save_controller

__all__ = ["FORMAT", "ControllerData", "DiscreteController", "export_c", "export_matlab",
           "export_python", "from_hji_result", "from_measured", "from_observer",
           "from_regulator", "from_thm63", "load_controller", "model_hash", "save_controller"]
