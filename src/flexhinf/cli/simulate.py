"""``flexhinf simulate``: run a controller file on the nonlinear arm (step response)."""

from __future__ import annotations

import argparse
import io
import math

from ._common import add_config_args, dump_json, resolve_params


def register(sub: argparse._SubParsersAction) -> None:
    """Register the ``simulate`` command."""
    p = sub.add_parser(
        "simulate", help="step response of a controller file on the nonlinear arm",
        description="Close the loop of a controller file (from `flexhinf design`) on the full "
                    "nonlinear arm of --config / --preset (Coulomb friction on unless "
                    "--no-friction) and report step metrics.  A controller designed for "
                    "another model (different model hash) is refused unless --other-model.")
    add_config_args(p)
    p.add_argument("--controller", required=True, metavar="FILE",
                   help="controller file (.json, .npz, .mat)")
    p.add_argument("--step", type=float, required=True, metavar="RAD",
                   help="step amplitude of the tip reference [rad]")
    p.add_argument("--t-final", type=float, default=30.0, metavar="S",
                   help="simulated time [s] (default 30)")
    p.add_argument("--no-friction", action="store_true",
                   help="simulate without Coulomb friction")
    p.add_argument("--torque-limit", type=float, default=None, metavar="NM",
                   help="saturate the hub torque at +-NM [N m] (default: none)")
    p.add_argument("--other-model", action="store_true",
                   help="run even if the arm is not the controller's design model")
    p.add_argument("--noise-seed", type=int, default=None, metavar="SEED",
                   help="output-feedback controllers: add the stored sensors' noise (seeded "
                        "Gaussian samples with their [[sensor]] noise levels, joined linearly)")
    p.add_argument("--noise-dt", type=float, default=None, metavar="S",
                   help="sample period of the noise [s] (default 0.005)")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--figure", metavar="PNG", default=None,
                   help="write the tip angle and torque to a figure")
    p.add_argument("--animate", metavar="GIF", default=None,
                   help="write an animation of the arm (link drawn from its mode shapes, "
                        "deflection exaggerated and the factor shown) to a GIF file")
    p.add_argument("--frames", type=int, default=60, metavar="N",
                   help="frames of the animation (default 60, 12 per second)")
    p.set_defaults(func=run)


def _figure(run, amplitude: float, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..export.files import write_atomic

    r = run.result
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1.plot(r.t, r.tip_rad, label=f"tip angle ({r.status})")
    a1.axhline(amplitude, color="k", ls="--", lw=0.8, label="reference")
    a1.set_ylabel("tip [rad]")
    a1.legend(loc="best")
    a2.plot(r.t, r.u)
    a2.set_ylabel("u [N m]")
    a2.set_xlabel("t [s]")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    write_atomic(path, buf.getvalue())


def run(args: argparse.Namespace) -> int:
    """Execute ``flexhinf simulate``."""
    from ..export import load_controller
    from ..export.run import step_response

    params = resolve_params(args)
    if args.animate:
        _check_gif(args.animate)
    ctrl = load_controller(args.controller)
    res = step_response(ctrl, params, amplitude=args.step, t_final=args.t_final,
                        friction=not args.no_friction, torque_limit=args.torque_limit,
                        allow_other_model=args.other_model, noise_seed=args.noise_seed,
                        noise_dt=args.noise_dt)
    if args.figure:
        _figure(res, args.step, args.figure)
    anim = None
    if args.animate:
        anim = _animate(res, params, not args.no_friction, args)
    d = res.to_dict()
    if anim is not None:
        d["animation"] = {"path": str(anim.path), "frames": anim.frames, "bytes": anim.bytes,
                          "deflection_scale": anim.scale}
    d.update(controller=args.controller, kind=ctrl.kind, order=ctrl.order,
             step=args.step, simulated_modes=params.modes, friction=not args.no_friction,
             noise_seed=args.noise_seed)
    if args.format == "json":
        print(dump_json(d))
        return 0
    m = res.metrics
    print(f"flexhinf simulate: {ctrl.kind} order-{ctrl.order} controller on the "
          f"{params.modes}-mode arm ({'with' if not args.no_friction else 'without'} "
          f"friction), step {args.step:g} rad, {args.t_final:g} s"
          + ("" if args.noise_seed is None else f", sensor noise seed {args.noise_seed}"))
    if ctrl.is_output_feedback:
        print("  reads the sensors " + ", ".join(
            f"{t['name']} (noise {float(t.get('noise', 0.0)):g})" for t in ctrl.sensors)
            + f"; {ctrl.n_states} controller states")
    print(f"  status: {res.result.status} ({res.result.message})")
    ts = "not settled" if math.isnan(m.settling_time) else f"{m.settling_time:.3f} s"
    print(f"  final tip {d['final_tip_rad']:.5g} rad, settling time {ts}, overshoot "
          f"{m.overshoot_percent:.3g} %, peak torque {m.peak_torque:.4g} N m, peak "
          f"deflection {res.peak_deflection:.3g} m")
    for line in res.model_differences:
        print(f"  other model: {line}")
    if anim is not None:
        print(f"  animation: {anim.path} ({anim.frames} frames, {anim.bytes / 1e3:.0f} kB, "
              f"deflection x {anim.scale:.3g})")
    return 0


def _check_gif(path: str) -> None:
    """Refuse a bad --animate target before simulating."""
    from pathlib import Path

    from ..exceptions import OutputPathError

    p = Path(path)
    if p.suffix.lower() != ".gif":
        raise OutputPathError(f"--animate: the file must end in .gif, got {path!r}")
    if p.is_dir():
        raise OutputPathError(f"--animate: {path} is a folder; give a file name ending in .gif")
    if not p.parent.is_dir():
        raise OutputPathError(f"--animate: the folder {p.parent} does not exist")


def _animate(res, params, friction: bool, args: argparse.Namespace):
    import matplotlib

    matplotlib.use("Agg")
    from ..models.arm import ArmModel
    from ..sim.animation import arm_frames, write_gif

    arm = ArmModel.from_params(params, friction=friction)
    fr = arm_frames(res.result, arm, frames=args.frames)
    return write_gif(fr, args.animate, title=f"step {args.step:g} rad")
