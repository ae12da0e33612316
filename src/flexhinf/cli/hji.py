"""``flexhinf hji``: power-series solution of the HJI / HJB equation of a spec file."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from ..exceptions import ArgumentError, OutputPathError, ShapeError
from ._common import dump_json, imports_done

if TYPE_CHECKING:
    import argparse

    import numpy as np

    from ..series import PolyMap, Series


def register(sub: argparse._SubParsersAction) -> None:
    """Register the ``hji`` command."""
    p = sub.add_parser(
        "hji", help="power-series HJI/HJB solution (nonlinear H-infinity state feedback)",
        description="Solve the Hamilton-Jacobi-Isaacs equation of thesis 3.5 as a power "
                    "series: u*, w* to degree ORDER, V to degree ORDER + 1.  SPEC is a TOML "
                    "spec (states, controls, disturbances, f, h) or a .mat / .npz file with "
                    "A, F2, F3, ..., B, Q, R (optionally K) in Kronecker form; other "
                    "variables of the file are ignored and listed in a note.  --format json "
                    "prints a summary and the --eval values; the coefficients go to a file "
                    "only with --output (see docs/hji.md).")
    p.add_argument("spec", metavar="SPEC", help="spec file (.toml, .mat or .npz)")
    p.add_argument("--gamma", type=float, default=math.inf,
                   help="attenuation level (default inf: HJB; ignored without disturbances)")
    p.add_argument("--order", type=int, required=True, metavar="K",
                   help="order k: u*, w* to degree k, V to degree k + 1")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--eval", metavar="POINTS.json", default=None,
                   help="JSON list of state vectors at which to evaluate V and u*")
    p.add_argument("--force", action="store_true",
                   help="run even above the size caps (unknowns / memory estimate)")
    p.add_argument("--max-terms", type=int, default=40, metavar="N",
                   help="text format: print at most N terms per polynomial (default 40)")
    p.add_argument("--var", action="append", default=[], metavar="NAME=OTHER",
                   help=".mat / .npz spec: read NAME (A, B, F2, ..., Q, R, K) from the file's "
                        "variable OTHER (repeatable), e.g. --var A=Amat")
    p.add_argument("--spec-convention", choices=("flexhinf", "ppr"), default="flexhinf",
                   help=".mat / .npz spec: 'flexhinf' (cost x'Qx + u'Ru - gamma^2|w|^2) or "
                        "'ppr' (PPR / NLbalancing: cost 1/2 (x'Qx + u'Ru), V halved; Q may be "
                        "Q(:), R a scalar, N2, N3, ... for F2, F3, ...); QQR files (no 1/2) "
                        "are 'flexhinf' with --var F2=N2 ...")
    p.add_argument("--output", metavar="FILE", default=None,
                   help="write the coefficients of V, u*, w* to FILE (.npz, .mat or .json)")
    p.add_argument("--convention", choices=("monomial", "kronecker"), default=None,
                   help="--output: 'monomial' (exponents + coefficients) or 'kronecker' "
                        "(v2, v3, ... rows over x^(kron k); u1, u2, ... (m, n^k)), as PPR-style "
                        "MATLAB code uses; with --measure also drift1.., gain0.. (over "
                        "kron(y, xi^(k))) and q2..; default monomial); needs --output")
    p.add_argument("--export-c", metavar="DIR", default=None,
                   help="also write C99 code (flexhinf_u, flexhinf_V; x in the spec's state "
                        "order, u in the order of its controls) into DIR; with --measure the "
                        "observer-based controller, with init / step(y, r, dt)")
    p.add_argument("--export-m", metavar="DIR", default=None,
                   help="also write MATLAB / Octave function files (with --measure: "
                        "PREFIX_init.m, PREFIX_step.m) into DIR")
    p.add_argument("--export-py", metavar="DIR", default=None,
                   help="also write plain Python (with --measure: Controller().step) into DIR")
    p.add_argument("--prefix", default=None, metavar="NAME",
                   help="name prefix of the generated functions (default flexhinf); needs an "
                        "--export-* option")
    p.add_argument("--measure", nargs="?", const="", default=None, metavar="MEAS.toml",
                   help="design the observer-based measurement-feedback controller (Isidori "
                        "& Astolfi 1992) for the measured outputs y = h2(x) + k21 w of the "
                        "[measurement] table of SPEC (no value) or of MEAS.toml; see "
                        "docs/nonlinear-output-feedback.md")
    p.add_argument("--allow-coupling-failure", action="store_true",
                   help="--measure: report status 'coupling_failed' instead of failing when "
                        "rho(XY) >= gamma^2")
    p.set_defaults(func=run)


def _parse_vars(items: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        name, sep, other = item.partition("=")
        name, other = name.strip(), other.strip()
        if not sep or not name or not other:
            raise ArgumentError(f"--var {item!r}: expected NAME=OTHER, e.g. --var A=Amat")
        if name in out:
            raise ArgumentError(f"--var {item!r}: {name} is mapped twice ({name}={out[name]} "
                                f"and {name}={other})")
        out[name] = other
    return out


#: largest --eval file read [bytes]
MAX_EVAL_BYTES = 64 * 2**20


def _load_points(path: str, n: int) -> np.ndarray:
    import numpy as np

    p = Path(path)
    try:
        if p.is_dir():
            raise ArgumentError(f"--eval: {path!r} is a directory, not a JSON file")
        if p.stat().st_size > MAX_EVAL_BYTES:
            raise ArgumentError(f"--eval: {path!r} is larger than {MAX_EVAL_BYTES} bytes")
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ArgumentError(f"--eval: cannot read {path!r}: {exc}") from None
    except RecursionError:
        raise ArgumentError(f"--eval: {path!r} nests JSON lists too deeply; expected a list "
                            f"of state vectors (lists of {n} numbers)") from None
    try:
        X = np.asarray(data, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(f"--eval: {path!r} must hold a JSON list of state vectors (lists "
                            f"of {n} numbers)") from None
    if X.ndim == 1 and X.size == n:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != n:
        raise ShapeError(f"--eval: expected a list of state vectors with {n} entries each, got "
                         f"an array of shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ArgumentError("--eval: the points must be finite numbers")
    return X


def _poly_text(pm: PolyMap, names: Sequence[str], label: Sequence[str],
               max_terms: int) -> list[str]:
    import numpy as np

    lines = []
    E, C = pm.exponents, pm.coefficients
    for j in range(C.shape[1]):
        nz = np.nonzero(C[:, j])[0]
        parts = []
        for k in nz[:max_terms]:
            mono = "*".join(f"{names[i]}^{int(E[k, i])}" if E[k, i] > 1 else names[i]
                            for i in range(E.shape[1]) if E[k, i]) or "1"
            parts.append(f"{C[k, j]:+.10g}*{mono}")
        more = f"  ... (+{nz.size - max_terms} terms)" if nz.size > max_terms else ""
        lines.append(f"{label[j]} = " + (" ".join(parts) if parts else "0") + more)
    return lines


#: the code-export options (those of ``flexhinf design``) -> language of the generator
EXPORT_OPTIONS = {"export_c": "c", "export_m": "matlab", "export_py": "python"}


def _check_exports(args: argparse.Namespace) -> None:
    """The --export-* folders and --prefix, checked before anything is solved.

    Raises
    ------
    OutputPathError
        An export folder exists as a file.
    ArgumentError, ExportError
        --prefix without an --export-* option, or a prefix that is not a valid name in a
        requested language (C identifier; MATLAB: letter first; Python: not a keyword).
    """
    wanted = [k for k in EXPORT_OPTIONS if getattr(args, k, None)]
    if args.prefix is not None and not wanted:
        raise ArgumentError(f"--prefix {args.prefix}: names the generated functions of "
                            f"--export-c / --export-m / --export-py; without one of them "
                            f"nothing is generated")
    for k in wanted:
        d = Path(getattr(args, k))
        if d.exists() and not d.is_dir():
            raise OutputPathError(f"--{k.replace('_', '-')} {d}: exists and is not a folder")
    if wanted:
        from ..export.codegen import check_prefix

        args.prefix = args.prefix if args.prefix is not None else "flexhinf"
        for k in wanted:
            check_prefix(args.prefix, EXPORT_OPTIONS[k])


def _nonzero_terms(series: Series) -> int:
    """Number of non-zero coefficients (monomial x component) of a solution series: what
    ``count_nonzero`` of its :meth:`~flexhinf.series.Series.to_monomials` coefficients
    gives, counted on the blocks (no plain-data copy: 0.1 s for n = 18, V of degree 6)."""
    import numpy as np

    return sum(int(np.count_nonzero(np.real(b))) for b in series.blocks if b is not None)


def run(args: argparse.Namespace) -> int:
    """Execute ``flexhinf hji``."""
    import numpy as np

    from ..hji.solver import solve_hji

    if args.max_terms < 0:
        raise ArgumentError(f"--max-terms: must be >= 0 (terms printed per polynomial), got "
                            f"{args.max_terms}")
    from ..hji.spec import read_spec

    imports_done()  # (resumes the garbage collector of a command-line process)
    if args.convention is not None and not args.output:
        raise ArgumentError(f"--convention {args.convention}: chooses the layout of the "
                            f"coefficients written by --output FILE; without --output nothing "
                            f"is written (the JSON / text summary has no coefficient layout) "
                            f"-- add --output FILE or drop --convention")
    convention: Literal["monomial", "kronecker"] = args.convention or "monomial"
    if args.output:  # (solution_files only when asked: it imports the atomic writer)
        from ..hji.solution_files import check_output_path

        check_output_path(args.output)  # before the solve, not after it
    _check_exports(args)  # before the solve, not after it
    spec = read_spec(args.spec, variables=_parse_vars(args.var),
                     convention=args.spec_convention)
    problem = spec.problem
    for note in spec.notes:
        print(f"note: {note}", file=sys.stderr)
    X = _load_points(args.eval, problem.n) if args.eval else None
    if args.measure is not None:
        from .hji_measure import run_measured

        return run_measured(args, spec, X)
    res = solve_hji(problem, gamma=args.gamma, order=args.order, force=args.force)
    scale = spec.value_scale
    if any(getattr(args, k, None) for k in EXPORT_OPTIONS):
        from ..export import from_hji_result
        from .design import export_all

        export_all(from_hji_result(res, description=problem.description or args.spec), args)
    if args.output:
        from ..hji.solution_files import write_solution

        write_solution(args.output, res, convention=convention, value_scale=scale,
                       description=problem.description or args.spec)
    if args.format == "json":
        rc = res.riccati
        out = {
            "gamma": res.gamma,
            "order": res.order,
            "status": res.status,
            "message": res.message,
            "convention": (res.convention + f"; states {list(res.state_names)}, controls "
                           f"{list(res.control_names)}, disturbances "
                           f"{list(res.disturbance_names)}"),
            "spec_convention": spec.convention,
            "value_scale": scale,
            "residual": res.residual.to_dict() if res.residual else None,
            "timings": res.timings,
            "riccati": {"residual": rc.residual, "hamiltonian_margin": rc.hamiltonian_margin,
                        "min_eig_P": rc.min_eig_P, "message": rc.message},
            "closed_loop_eigs": res.closed_loop_eigs,
            "resonance_margin": res.resonance_margin,
            "terms": {"value": _nonzero_terms(res.value),
                      "control": _nonzero_terms(res.control),
                      "disturbance": _nonzero_terms(res.disturbance)},
            "notes": spec.notes,
            "output": (None if not args.output else
                       {"file": str(args.output), "convention": convention}),
        }
        if X is not None:
            out["eval"] = {"points": X, "value": scale * res.value_map().batch(X)[:, 0],
                           "control": res.control_map().batch(X)}
        print(dump_json(out))
        return 0
    cm, dm, vm = res.control_map(), res.disturbance_map(), res.value_map()
    names = res.state_names
    print(f"flexhinf hji: {problem.description or args.spec}")
    print(f"  states {list(names)}, controls {list(res.control_names)}, disturbances "
          f"{list(res.disturbance_names)}")
    print(f"  gamma = {res.gamma:g}, order {res.order} (u*, w* to degree {res.order}, V to "
          f"degree {res.order + 1})")
    print(f"  Riccati (3.7): {res.riccati.message}")
    print(f"  eig(F_*) = {np.array2string(res.closed_loop_eigs, precision=4)}")
    print(f"  resonance margin min|sum beta_i lambda_i| = {res.resonance_margin:.4g}")
    if res.residual is not None:
        rr = res.residual
        rel = ", ".join(f"{d}: {v:.1e}" for d, v in zip(rr.degrees, rr.relative))
        print(f"  HJI residual by degree (relative): {rel}")
        if rr.lowest_degree is None:
            print(f"  residual vanishes through degree {res.order + 2} (exact to a higher "
                  f"order, e.g. by symmetry)")
        else:
            print(f"  lowest non-zero residual degree: {rr.lowest_degree} (expected "
                  f"{res.order + 2})")
    print(f"  status: {res.status}")
    if scale != 1.0:
        print(f"  V below is flexhinf's (cost x'Qx + u'Ru - gamma^2|w|^2); the spec's "
              f"({spec.convention}) value is {scale:g} V")
    for line in _poly_text(vm, names, ["V"], args.max_terms):
        print("  " + line)
    for line in _poly_text(cm, names, [f"{c}*" for c in res.control_names], args.max_terms):
        print("  " + line)
    for line in _poly_text(dm, names, [f"{c}*" for c in res.disturbance_names],
                           args.max_terms):
        print("  " + line)
    tim = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in res.timings.items())
    print(f"  timings: {tim}")
    if X is not None:
        V = scale * vm.batch(X)[:, 0]
        U = cm.batch(X)
        for x, v, u in zip(X, V, U):
            print(f"  x = {x.tolist()}: V = {v:.10g}{' (spec convention)' if scale != 1 else ''}"
                  f", u* = {u.tolist()}")
    return 0
