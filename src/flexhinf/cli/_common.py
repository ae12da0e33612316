"""Helpers shared by the command modules (config loading, JSON output)."""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import argparse

    from ..params import ArmParameters


def add_config_args(p: argparse.ArgumentParser) -> None:
    """Add ``--config FILE``, ``--preset NAME`` and ``--modes M``."""
    p.add_argument("--config", metavar="FILE", help="TOML arm configuration (see --print-config)")
    p.add_argument("--preset", metavar="NAME", default=None,
                   help="named parameter set (default, table-a1-printed, clamped-free)")
    p.add_argument("--modes", type=int, default=None, metavar="M",
                   help="number of deflection modes (overrides the config)")


def resolve_params(args: argparse.Namespace) -> ArmParameters:
    """Parameters from --preset / --config / --modes (config values override the preset)."""
    from ..params import ArmParameters, load_config, preset

    base = preset(args.preset) if getattr(args, "preset", None) else ArmParameters()
    params = load_config(args.config, base=base) if getattr(args, "config", None) else base
    if getattr(args, "config", None):
        from ..models.sensors import load_sensors

        load_sensors(args.config)  # the [[sensor]] tables: a bad one is an input error here
    if getattr(args, "modes", None) is not None:
        params = params.with_(modes=args.modes)
    return params


#: set by :func:`flexhinf.cli.main` when it paused the garbage collector for a command's
#: imports (a command-line process only)
gc_paused = False


def imports_done() -> None:
    """Called by a command of :data:`flexhinf.cli.GC_AFTER_IMPORTS` once its imports are
    done: if :func:`flexhinf.cli.main` paused the cyclic garbage collector for them, move
    every object alive now (modules, classes, functions: they live as long as the
    process) to the collector's permanent generation (:func:`gc.freeze`) and resume it, so
    that later collections do not traverse them again.  Does nothing otherwise."""
    global gc_paused
    if gc_paused:
        import gc

        gc_paused = False
        gc.freeze()
        gc.enable()


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays (and complex numbers) to JSON-compatible values."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, complex | np.complexfloating):
        return {"re": to_jsonable(float(obj.real)), "im": to_jsonable(float(obj.imag))}
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        f = float(obj)
        if math.isnan(f):
            return None
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return f
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def dump_json(obj: Any) -> str:
    """Pretty JSON text of ``obj`` after :func:`to_jsonable`."""
    return json.dumps(to_jsonable(obj), indent=2)
