"""Animation of the flexible arm from a simulation result (GIF via matplotlib's PillowWriter).

The link is drawn from the assumed modes (Ch. 2): at normalised position xi = x / L0 the
deflection is ``w(xi, t) = sum_i phi_i(xi) delta_i(t)`` [m] (``phi_i(1) = Phi_e``, so the
tip deflection is ``Phi_e' delta`` and the tip angle (2.9) is ``theta + Phi_e' delta / L0``).
A point of the link is at ``R(theta) [L0 xi, s w(xi)]`` in the plane of rotation, with
``R(theta)`` the hub rotation and ``s`` a drawing exaggeration of the deflection (1: true
scale; the default makes the largest deflection of the run 8 % of L0 when it is smaller,
and the factor is printed on the frame).  The hub is drawn as a disc, the payload as a dot,
the reference direction as a dashed ray.  No ffmpeg is needed (Pillow ships with
matplotlib).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ArgumentError, OutputPathError
from ..models.arm import ArmModel
from ..validation import check_scalar
from .closed_loop import SimResult
from .status import RunStatus

__all__ = ["ArmFrames", "AnimationResult", "animate", "arm_frames", "beam_points",
           "write_gif"]

#: largest drawn deflection as a fraction of L0 when the scale is chosen automatically
AUTO_DEFLECTION = 0.08


def beam_points(arm: ArmModel, x: ArrayLike, *, points: int = 41,
                scale: float = 1.0) -> NDArray[np.float64]:
    """Plane coordinates [m] of ``points`` points of the link for physical states ``x``.

    Parameters
    ----------
    arm
        The simulated arm (its mode shapes and length).
    x
        Physical state(s) ``[theta, delta, theta', delta']``, shape (n,) or (N, n).
    points
        Points along the link (xi = 0 .. 1).
    scale
        Exaggeration of the deflection (1 = true scale).

    Returns
    -------
    ndarray, shape (N, points, 2) (or (points, 2) for one state)
    """
    X = np.atleast_2d(np.asarray(x, dtype=float))
    if X.shape[1] != arm.n:
        raise ArgumentError(f"x: a state of the {arm.m}-mode arm has {arm.n} entries, got "
                            f"{X.shape[1]}")
    L0 = arm.params.length
    xi = np.linspace(0.0, 1.0, int(points))
    phi = arm.modes.shape(xi)  # (m, points)
    th = X[:, 0]
    w = scale * (X[:, 1:arm.m + 1] @ phi)  # (N, points) deflection [m]
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    px, py = L0 * xi[None, :], w
    out = np.stack([c * px - s * py, s * px + c * py], axis=-1)
    return out[0] if np.ndim(x) == 1 else out


@dataclass(frozen=True)
class ArmFrames:
    """What each frame draws.

    Attributes
    ----------
    t : ndarray (F,)
        Times of the frames [s].
    beam : ndarray (F, P, 2)
        Link points [m] (with the exaggeration ``scale``).
    tip : ndarray (F, 2)
        Payload position [m]: the last point of ``beam``.
    reference : ndarray (F,)
        Reference angle r(t) [rad].
    tip_angle : ndarray (F,)
        Tip position (2.9) [rad] from the simulation.
    scale : float
        Deflection exaggeration used.
    status : RunStatus
        The run's status (:mod:`flexhinf.sim.status`).
    """

    t: NDArray[np.float64]
    beam: NDArray[np.float64]
    tip: NDArray[np.float64]
    reference: NDArray[np.float64]
    tip_angle: NDArray[np.float64]
    scale: float
    status: RunStatus


def arm_frames(result: SimResult, arm: ArmModel, *, frames: int = 60, points: int = 41,
               scale: float | None = None) -> ArmFrames:
    """Sample a simulation result at ``frames`` times (first and last output included).

    ``scale=None`` chooses the exaggeration: ``AUTO_DEFLECTION L0 / max |w|`` when the
    largest deflection of the run is below ``AUTO_DEFLECTION L0``, else 1.

    Raises
    ------
    ArgumentError
        ``frames`` < 2, ``points`` < 2, a non-positive ``scale``, a result whose state does
        not belong to ``arm``, or an empty result.
    """
    frames = int(check_scalar("frames", frames, integer=True, low=2, high=5000))
    points = int(check_scalar("points", points, integer=True, low=2, high=2000))
    x = np.asarray(result.x, dtype=float)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ArgumentError("result: has no output samples")
    if x.shape[1] != arm.n:
        raise ArgumentError(f"result: its state has {x.shape[1]} entries but the "
                            f"{arm.m}-mode arm has {arm.n}; pass the simulated arm")
    idx = np.unique(np.round(np.linspace(0, x.shape[0] - 1, frames)).astype(int))
    L0 = arm.params.length
    if scale is None:
        phi = arm.modes.shape(np.linspace(0.0, 1.0, points))
        wmax = float(np.max(np.abs(x[idx, 1:arm.m + 1] @ phi)))
        scale = 1.0 if wmax <= 0 or wmax >= AUTO_DEFLECTION * L0 else AUTO_DEFLECTION * L0 / wmax
    scale = check_scalar("scale", scale, positive=True)
    beam = beam_points(arm, x[idx], points=points, scale=scale)
    return ArmFrames(t=np.asarray(result.t, float)[idx], beam=beam, tip=beam[:, -1, :],
                     reference=np.asarray(result.reference, float)[idx],
                     tip_angle=np.asarray(result.tip_rad, float)[idx], scale=float(scale),
                     status=result.status)


@dataclass(frozen=True)
class AnimationResult:
    """A written animation: where, how many frames, its size, the deflection scale."""

    path: Path
    frames: int
    bytes: int
    scale: float
    status: RunStatus


def animate(fr: ArmFrames, *, title: str = "", size: float = 4.5, dpi: int = 80) -> Any:
    """A matplotlib ``FuncAnimation`` of the frames (``anim._flexhinf_update(k)`` draws
    frame ``k`` and returns the link line, for tests)."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    L = float(np.max(np.hypot(fr.beam[..., 0], fr.beam[..., 1]))) * 1.1
    fig, ax = plt.subplots(figsize=(size, size), dpi=dpi)
    ax.set(xlim=(-L, L), ylim=(-L, L), aspect="equal", xticks=[], yticks=[])
    ax.set_title(title, fontsize=9)
    ref, = ax.plot([], [], "k--", lw=0.8, label="reference")
    link, = ax.plot([], [], "-", color="C0", lw=2.5, label="link")
    path, = ax.plot([], [], "-", color="C1", lw=0.6, alpha=0.6)
    tip, = ax.plot([], [], "o", color="C3", ms=6, label="payload")
    ax.add_patch(plt.Circle((0, 0), 0.06 * L, color="0.3"))
    txt = ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=8, va="bottom")
    ax.legend(loc="upper right", fontsize=7)
    sc = "true scale" if fr.scale == 1.0 else f"deflection x {fr.scale:.3g}"

    def update(k: int) -> Any:
        b = fr.beam[k]
        link.set_data(b[:, 0], b[:, 1])
        tip.set_data([b[-1, 0]], [b[-1, 1]])
        path.set_data(fr.tip[:k + 1, 0], fr.tip[:k + 1, 1])
        r = fr.reference[k]
        ref.set_data([0, L * np.cos(r)], [0, L * np.sin(r)])
        txt.set_text(f"t = {fr.t[k]:5.2f} s  y = {fr.tip_angle[k]:+.3f} rad\n"
                     f"r = {r:.3f} rad, {sc}, run: {fr.status}")
        return link

    anim = FuncAnimation(fig, update, frames=len(fr.t), blit=False, repeat=False)
    # a test hook on matplotlib's FuncAnimation (the stubs declare no such attribute)
    anim._flexhinf_update = update  # type: ignore[attr-defined]
    return anim


def write_gif(fr: ArmFrames, path: str | os.PathLike[str], *, fps: int = 12,
              title: str = "", size: float = 4.5, dpi: int = 80) -> AnimationResult:
    """Write the animation as a GIF (atomically: :func:`flexhinf.atomic.atomic_path`).

    Raises
    ------
    OutputPathError
        The target folder does not exist or the path is a folder.
    """
    import matplotlib.pyplot as plt
    from matplotlib.animation import PillowWriter

    from ..atomic import atomic_path

    p = Path(path)
    if p.is_dir():
        raise OutputPathError(f"animation: {p} is a folder; give a file name ending in .gif")
    if not p.parent.is_dir():
        raise OutputPathError(f"animation: the folder {p.parent} does not exist")
    fps = int(check_scalar("fps", fps, integer=True, low=1, high=60))
    anim = animate(fr, title=title, size=size, dpi=dpi)
    try:
        with atomic_path(p, mkdir=False, suffix=".gif") as tmp:
            anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
    finally:
        plt.close(anim._fig)
    return AnimationResult(path=p, frames=len(fr.t), bytes=p.stat().st_size, scale=fr.scale,
                           status=fr.status)
