"""``flexhinf hji SPEC --measure [MEAS.toml]``: the observer-based measurement-feedback
controller (Isidori & Astolfi 1992; docs/nonlinear-output-feedback.md)."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ArgumentError
from ._common import dump_json

if TYPE_CHECKING:
    from ..hji.spec import LoadedSpec


def run_measured(args: argparse.Namespace, spec: LoadedSpec, X: NDArray[np.float64] | None
                 ) -> int:
    """Design, print (text / json) and optionally write (``--output``) the controller."""
    from ..hji.output_feedback import design_observer_controller
    from ..hji.output_feedback_files import write_observer_controller
    from ..hji.spec import read_measurement
    from ..series import PolyMap
    from .hji import EXPORT_OPTIONS, _poly_text

    problem = spec.problem
    exports = [k for k in EXPORT_OPTIONS if getattr(args, k, None)]
    if not math.isfinite(args.gamma):
        raise ArgumentError("--measure needs a finite --gamma (the measurement-feedback "
                            "design is an H-infinity design)")
    path = args.measure or args.spec
    meas = read_measurement(path, states=problem.state_names,
                            disturbances=problem.disturbance_names)
    oc = design_observer_controller(problem, meas, gamma=args.gamma, order=args.order,
                                    allow_coupling_failure=args.allow_coupling_failure,
                                    force=args.force)
    desc = problem.description or args.spec
    if exports and oc.status != "ok":
        opts = ", ".join("--" + k.replace("_", "-") for k in exports)
        raise ArgumentError(f"{opts}: the coupling condition fails (status {oc.status!r}: "
                            f"{oc.message}); no code is written for a controller that is not "
                            f"one -- raise --gamma, or drop {opts} to study the series")
    if args.output:
        write_observer_controller(args.output, oc, description=desc,
                                  convention=args.convention or "monomial",
                                  value_scale=spec.value_scale)
    code: dict[str, list[str]] = {}
    if exports:
        from ..export import from_observer
        from .design import export_all

        code = export_all(from_observer(oc, description=desc), args)
    sf = oc.state_feedback
    cm = sf.control_map()
    if args.format == "json":
        out = oc.to_dict()
        out["states"] = list(oc.state_names)
        out["controls"] = list(oc.control_names)
        out["disturbances"] = list(sf.disturbance_names)
        out["convention"] = sf.convention
        Fe, Fc, He, Hc = oc.polynomials()
        out["terms"] = {"F": int(np.count_nonzero(Fc)), "H": int(np.count_nonzero(Hc)),
                        "gain": int(np.count_nonzero(oc.gain.to_monomials()[1]))}
        out["timings"] = sf.timings
        out["notes"] = spec.notes
        out["output"] = None if not args.output else {
            "file": str(args.output), "convention": args.convention or "monomial"}
        out["exported"] = code
        if X is not None:
            out["eval"] = {"points": X, "value": sf.value_map().batch(X)[:, 0],
                           "control": cm.batch(X)}
        print(dump_json(out))
        return 0
    d = oc.to_dict()
    c = oc.coupling
    print(f"flexhinf hji --measure: {desc}")
    print(f"  states {list(oc.state_names)}, controls {list(oc.control_names)}, "
          f"disturbances {list(sf.disturbance_names)}, measured {list(oc.measurement_names)}")
    print(f"  gamma = {oc.gamma:g}, order {oc.order} (u*, G(xi) (y - y_hat) to degree "
          f"{oc.order}; V, Q to degree {oc.order + 1})")
    print(f"  coupling: rho(XY) / gamma^2 = {c.ratio:.4g}, min eig P_Q = {c.min_eig_PQ:.4g}, "
          f"linear closed loop max Re = {np.max(c.closed_loop_eigs.real):.4g}")
    for label, key in (("HJI (state feedback)", "state_feedback_residual"),
                       ("filter HJ (H2)", "filter_residual")):
        rr = d[key]
        rel = ", ".join(f"{dg}: {v:.1e}" for dg, v in zip(rr["degrees"], rr["relative"]))
        print(f"  {label} residual by degree (relative): {rel}; lowest non-zero degree "
              f"{rr['lowest_degree']} (expected {rr['expected_lowest_degree']})")
    print(f"  output-injection identity Q_x G = 2 gamma^2 h2' residual: "
          f"{oc.filter.identity_residual:.1e}")
    print(f"  status: {oc.status} ({oc.message})")
    for files in code.values():
        print(f"  code: {', '.join(files)}")
    Fm, Hm = oc.controller_maps()
    xi = tuple(f"xi_{s}" for s in oc.state_names)
    for line in _poly_text(Hm, xi, [f"{u}" for u in oc.control_names], args.max_terms):
        print("  " + line)
    for line in _poly_text(PolyMap(Fm.exponents, Fm.coefficients), xi + oc.measurement_names,
                           [f"d{s}/dt" for s in xi], args.max_terms):
        print("  " + line)
    return 0
