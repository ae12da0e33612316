"""The version record written with every result: reports (``flexhinf reproduce``) and
stored sweep runs (:mod:`flexhinf.sim.store`) record the same dict.

:func:`versions` reads the installed distributions (:mod:`importlib.metadata`), so a
package that is not installed is recorded as ``"not installed"`` instead of failing.
"""

from __future__ import annotations

import functools
import platform
from importlib import metadata

from ._version import __version__

__all__ = ["NUMERIC_PACKAGES", "versions"]

#: the numeric dependencies whose versions every record holds
NUMERIC_PACKAGES = ("numpy", "scipy", "sympy", "control", "numba", "cvxpy", "matplotlib",
                    "dask", "slycot", "clarabel")


@functools.lru_cache(maxsize=1)
def _record() -> tuple[tuple[str, str], ...]:
    out = {"flexhinf": __version__, "python": platform.python_version()}
    for name in NUMERIC_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return tuple(out.items())


def versions() -> dict[str, str]:
    """``{"flexhinf": ..., "python": ..., <package>: <version> | "not installed"}`` for
    every package of :data:`NUMERIC_PACKAGES` (read once per process; a fresh dict)."""
    return dict(_record())
