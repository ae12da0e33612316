"""``flexhinf hinf synthesize PLANT``: H-infinity output feedback for a generalised plant file.

The plant file is data (read with the size-checked readers of :mod:`flexhinf.hji.spec_files`):
``.npz`` / ``.mat`` with arrays ``A, B, C[, D]``, or ``.toml`` with a ``[plant]`` table of
the same keys (nested lists).  Inputs are ordered ``[w; u]`` and outputs ``[z; y]`` (the
python-control ``hinfsyn`` convention); ``--ncon`` / ``--nmeas`` are the last inputs / outputs.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..exceptions import ConfigError
from ._common import dump_json

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

PLANT_KEYS = ("A", "B", "C", "D")


def add_parser(hs: argparse._SubParsersAction) -> None:
    """Register ``synthesize`` under ``flexhinf hinf``."""
    q = hs.add_parser(
        "synthesize", help="H-infinity output-feedback controller of a generalised plant file",
        description="Two-Riccati (Glover-Doyle) central controller with gamma iteration for a "
                    "plant x' = Ax + B[w; u], [z; y] = Cx + D[w; u] given as .npz/.mat (A, B, C"
                    "[, D]) or .toml ([plant] table); the closed-loop norm is checked "
                    "independently.")
    q.add_argument("plant", metavar="PLANT", help="plant file (.npz, .mat or .toml)")
    q.add_argument("--nmeas", type=int, required=True, metavar="NY",
                   help="number of measurements (the last NY outputs)")
    q.add_argument("--ncon", type=int, required=True, metavar="NU",
                   help="number of controls (the last NU inputs)")
    q.add_argument("--gamma", type=float, default=None,
                   help="design level (default: --gamma-rel x the optimum)")
    q.add_argument("--gamma-rel", type=float, default=1.01, metavar="R",
                   help="factor above gamma_opt when --gamma is not given (default 1.01)")
    q.add_argument("--format", choices=("text", "json"), default="text")
    q.set_defaults(func=run)


def _read_plant(path: str) -> dict[str, NDArray[np.float64]]:
    import numpy as np

    from ..hji.spec_files import read_mat, read_npz, read_toml

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".npz":
        data = read_npz(p)
    elif suffix == ".mat":
        data = read_mat(p)
    elif suffix == ".toml":
        doc = read_toml(p)
        table = doc.get("plant")
        if not isinstance(table, dict):
            raise ConfigError(f"{p}: needs a [plant] table with keys A, B, C[, D]")
        unknown = sorted(set(table) - set(PLANT_KEYS))
        if unknown:
            raise ConfigError(f"{p}: [plant] has unknown key(s) {unknown}; allowed: "
                              f"{', '.join(PLANT_KEYS)}")
        data = {}
        for k, v in table.items():
            try:
                data[k] = np.array(v, dtype=float)
            except (TypeError, ValueError):
                raise ConfigError(f"{p}: [plant] {k} must be a matrix of numbers "
                                  f"(a list of equal-length lists)") from None
    else:
        raise ConfigError(f"{p}: the plant file must end in .npz, .mat or .toml, got "
                          f"{suffix or 'no suffix'!r}")
    missing = [k for k in ("A", "B", "C") if k not in data]
    if missing:
        raise ConfigError(f"{p}: missing variable(s) {missing}; a plant needs A, B, C[, D]")
    return {k: data[k] for k in PLANT_KEYS if k in data}


def run(args: argparse.Namespace) -> int:
    """Execute ``flexhinf hinf synthesize``."""
    import numpy as np

    from ..linear.output_feedback import hinf_output_feedback

    m = _read_plant(args.plant)
    r = hinf_output_feedback((m["A"], m["B"], m["C"], m.get("D")), args.nmeas, args.ncon,
                             gamma=args.gamma, gamma_rel=args.gamma_rel)
    data = {"gamma_opt": r.gamma_opt, "gamma_bracket": list(r.gamma_bracket),
            "gamma": r.gamma, "closed_loop_norm": r.closed_loop_norm,
            "closed_loop_stable": bool(np.all(r.closed_loop_eigs.real < 0)),
            "spectral_radius": r.spectral_radius, "residual_X": r.residual_X,
            "residual_Y": r.residual_Y, "iterations": r.iterations,
            "controller": {"A": r.A, "B": r.B, "C": r.C, "D": r.D},
            "convention": "inputs [w; u], outputs [z; y]; controller u = K y with "
                          "xk' = A xk + B y, u = C xk + D y (lower LFT)",
            "status": r.status, "message": r.message}
    if args.format == "json":
        print(dump_json(data))
    else:
        print(f"gamma_opt = {r.gamma_opt:.8g} (bracket {r.gamma_bracket[0]:.8g} .. "
              f"{r.gamma_bracket[1]:.8g})")
        print(f"controller of order {r.A.shape[0]} at gamma = {r.gamma:.8g}: closed-loop "
              f"||T_zw||_inf = {r.closed_loop_norm:.8g} (independent check)")
        print(f"rho(XY)/gamma^2 = {r.spectral_radius:.3g}; Riccati residuals "
              f"{r.residual_X:.2e} / {r.residual_Y:.2e}")
    return 0
