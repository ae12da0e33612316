"""``flexhinf design``: from an arm configuration to a controller file (and source code)."""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from typing import Any

from ..exceptions import (
    ArgumentError,
    InfeasibleGammaError,
    NotDetectableError,
    SeriesValidityWarning,
    SynthesisAssumptionError,
)
from ._common import add_config_args, dump_json, resolve_params


def _gamma(text: str) -> float:
    return math.inf if text.lower() in ("inf", "infinity") else float(text)


def _plant_modes(text: str) -> int | str:
    if text == "auto":
        return "auto"
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer or 'auto', got {text!r}"
                                         ) from None


def register(sub: argparse._SubParsersAction) -> None:
    """Register the ``design`` command."""
    from ..export.defaults import (
        DEFAULT_GAMMA_CH5,
        DEFAULT_ORDER,
        DEFAULT_PLANT_MODES,
        DEFAULT_WEIGHT,
    )

    p = sub.add_parser(
        "design", help="design a controller for an arm configuration and write it to a file",
        description="Design a set-point regulator for the arm of --config / --preset and write "
                    "everything needed to run it (gains or polynomial coefficients, state "
                    "ordering, units, gamma, residuals, model hash) to --out (.json, .npz or "
                    ".mat).  Defaults are the reproduction's vetted settings: design model "
                    "WITHOUT the Coulomb sigmoid; --modes 1: Ch. 5 formulation (design "
                    f"coordinates, parametric uncertainty, gamma {DEFAULT_GAMMA_CH5:g}); "
                    "--modes >= 2: Ch. 7 formulation (modal coordinates, plant = first "
                    f"{DEFAULT_PLANT_MODES} modes, gamma = geometric mean of gamma_opt and "
                    f"1/gamma_v); z = [{DEFAULT_WEIGHT:g} e; {DEFAULT_WEIGHT:g} xi; u].  "
                    "--feedback output designs from the [[sensor]] tables of --config only "
                    "(linear: two-Riccati H-infinity output feedback; hji: observer-based, "
                    "Isidori & Astolfi 1992; both with a tip-error integrator, gamma = "
                    "--gamma-factor x the output-feedback optimum unless --gamma) and writes a "
                    "dynamic controller (file format 2; the code has init / step(y, r, dt)).")
    add_config_args(p)
    p.add_argument("--kind", choices=("linear", "thm63", "hji"), required=True,
                   help="linear: order-1 H-infinity regulator; thm63: Theorem 6.3 (6.23); "
                        "hji: nonlinear power-series regulator")
    p.add_argument("--order", type=int, default=None, metavar="K",
                   help=f"degree of the HJI control law (default {DEFAULT_ORDER}; 1 for "
                        "linear / thm63)")
    p.add_argument("--gamma", type=_gamma, default=None, metavar="G",
                   help="attenuation level (default: see above)")
    p.add_argument("--plant-modes", type=_plant_modes, default=None, metavar="P|auto",
                   help=f"Ch. 7 / thm63: modes in the plant (default {DEFAULT_PLANT_MODES}); "
                        "auto = mode selection of 6.5.1")
    p.add_argument("--weight", type=float, default=DEFAULT_WEIGHT, metavar="RHO",
                   help=f"rho in z = [rho e; rho xi; u] (default {DEFAULT_WEIGHT:g})")
    p.add_argument("--design-friction", action="store_true",
                   help="include the Coulomb sigmoid in the design model (its Taylor series "
                        "converges only for |theta'| < pi/kappa; needs --force)")
    p.add_argument("--force", action="store_true",
                   help="accept a design model with the Coulomb sigmoid")
    p.add_argument("--feedback", choices=("state", "output"), default="state",
                   help="state: the modal / design state is measured (default); output: only "
                        "the sensors of the configuration's [[sensor]] tables")
    p.add_argument("--gamma-factor", type=float, default=2.0, metavar="F",
                   help="--feedback output without --gamma: design at F x the output-feedback "
                        "optimum (default 2)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="controller file: .json, .npz or .mat")
    p.add_argument("--export-c", metavar="DIR", default=None, help="also write C99 code")
    p.add_argument("--export-m", metavar="DIR", default=None,
                   help="also write MATLAB function files")
    p.add_argument("--export-py", metavar="DIR", default=None, help="also write plain Python")
    p.add_argument("--prefix", default="flexhinf",
                   help="name prefix of the generated functions (default flexhinf)")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(func=run)


def export_all(ctrl: Any, args: argparse.Namespace) -> dict[str, list[str]]:
    """Write the code requested by --export-c / --export-m / --export-py."""
    from ..export import export_c, export_matlab, export_python

    out: dict[str, list[str]] = {}
    for opt, fn in (("export_c", export_c), ("export_m", export_matlab),
                    ("export_py", export_python)):
        d = getattr(args, opt, None)
        if d:
            out[opt] = [str(v) for v in fn(ctrl, d, prefix=args.prefix).values()]
    return out


#: the code-export options -> language of the generator (its identifier rules)
EXPORT_LANGUAGES = {"export_c": "c", "export_m": "matlab", "export_py": "python"}


def check_exports(args: argparse.Namespace) -> None:
    """--export-* folders and --prefix, checked before the design (nothing is written when
    one is wrong).

    Raises
    ------
    ExportError
        An export folder exists as a file, or --prefix is not a valid name in a requested
        language (C identifier; MATLAB: letter first; Python: not a keyword).
    """
    from ..export.codegen import check_export_dir, check_prefix

    for opt, lang in EXPORT_LANGUAGES.items():
        d = getattr(args, opt, None)
        if d:
            check_export_dir(d, "--" + opt.replace("_", "-"))
            check_prefix(args.prefix, lang)


def run(args: argparse.Namespace) -> int:
    """Execute ``flexhinf design``."""
    from ..export import save_controller
    from ..export.files import SUFFIXES

    if not args.out.lower().endswith(SUFFIXES):
        raise ArgumentError(f"--out: the controller file must end in one of {SUFFIXES}, got "
                            f"{args.out!r}")
    check_exports(args)
    params = resolve_params(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SeriesValidityWarning)
        try:
            res = _design(params, args)
        except (InfeasibleGammaError, NotDetectableError, SynthesisAssumptionError) as exc:
            # the user's gamma / sensor set / weights: an input error (exit 2), same message
            raise ArgumentError(f"{type(exc).__name__}: {exc}") from exc
    for w in caught:
        if issubclass(w.category, SeriesValidityWarning):
            print(f"flexhinf design: WARNING: {w.message}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    c = res.controller
    path = save_controller(c, args.out)
    code = export_all(c, args)
    if args.format == "json":
        doc: dict[str, Any] = {
            "out": str(path), "kind": c.kind, "design_model": res.design_model,
            "formulation": res.formulation, "gamma": c.gamma, "order": c.order,
            "input_names": list(c.input_names), "model_hash": c.model_hash,
            "terms": int(c.u_exponents.shape[0]), "residuals": c.residuals,
            "warnings": list(res.warnings), "exported": code, "feedback": args.feedback}
        if c.is_output_feedback:
            from ..export.discrete import max_substep

            doc.update(sensors=list(c.sensors), reference_gain=c.reference_gain.tolist(),
                       n_states=c.n_states, rk4_max_substep=max_substep(c))
        print(dump_json(doc))
        return 0
    g = "inf" if math.isinf(c.gamma) else f"{c.gamma:.6g}"
    print(f"flexhinf design: {c.kind} controller, order {c.order}, gamma = {g}")
    print(f"  design model: {res.design_model}")
    print(f"  state ordering z = [s, eta]: {list(c.input_names)}")
    print(f"  control law: {c.u_exponents.shape[0]} monomial(s); model hash {c.model_hash}")
    for k in ("max_re_closed_loop_eig", "max_re_design_pole", "gamma_opt",
              "closed_loop_norm", "coupling_ratio", "sylvester_residual"):
        if k in c.residuals:
            print(f"  {k}: {c.residuals[k]:.4g}")
    hr = c.residuals.get("hji_residual")
    if hr:
        print(f"  HJI residual: lowest non-zero degree {hr['lowest_degree']} (expected "
              f"{hr['expected_lowest_degree']})")
    if c.is_output_feedback:
        from ..export.discrete import max_substep

        print(f"  sensors (s = y - r * reference_gain): "
              f"{', '.join(str(t['name']) for t in c.sensors)}; reference_gain "
              f"{[float(g) for g in c.reference_gain]}")
        print(f"  controller states: {c.n_states}; sampled form: RK4 substeps <= "
              f"{max_substep(c):.3g} s")
    print(f"  written: {path}")
    for files in code.values():
        print(f"  code: {', '.join(files)}")
    return 0


def _design(params: Any, args: argparse.Namespace) -> Any:
    """The design of --feedback state (design_controller) or output (the config's sensors)."""
    from ..export.design import design_controller

    if args.feedback == "state":
        return design_controller(params, kind=args.kind, order=args.order, gamma=args.gamma,
                                 plant_modes=args.plant_modes, weight=args.weight,
                                 design_friction=args.design_friction, force=args.force)
    from ..export.design_output import design_output_controller
    from ..models.sensors import load_sensors

    for opt, bad in (("--plant-modes", args.plant_modes is not None),
                     ("--design-friction", args.design_friction)):
        if bad:
            raise ArgumentError(f"{opt}: not an option of --feedback output (the design model "
                                f"is the whole --modes arm, without the Coulomb sigmoid)")
    if args.kind == "thm63":
        raise ArgumentError("--kind thm63 is a state-feedback regulator; with --feedback "
                            "output use --kind linear or --kind hji")
    if not args.config:
        raise ArgumentError("--feedback output: give the arm with --config FILE; its "
                            "[[sensor]] tables say what is measured")
    sensors = load_sensors(args.config)
    if sensors is None:
        raise ArgumentError(f"--feedback output: {args.config} declares no [[sensor]] tables; "
                            f"add one per sensor, e.g. [[sensor]] name = \"tip_position\" "
                            f"noise = 1e-3 (names: hub_angle, hub_velocity, tip_position, "
                            f"tip_velocity, root_strain)")
    return design_output_controller(params, sensors, kind=args.kind, order=args.order,
                                    gamma=args.gamma, gamma_factor=args.gamma_factor,
                                    weight=args.weight)
