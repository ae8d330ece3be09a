"""Animated GIF of one gait cycle: the robot, its footholds, the support line and the ZMP.

`write_animation(path, robot, gait, analysis, fps)` subsamples the trajectory
(10 ms by default) to at most `max_frames` frames evenly spaced over the
cycle (≈ `fps` frames per second of motion; when the cap bites, the GIF plays
faster than real time and the time label shows the true time) and writes
them with matplotlib's `FuncAnimation` + `PillowWriter`.

Each frame shows the stick figure of `drawing.stick_figure` (stance feet
filled, swing foot hollow), every foothold of the cycle (faint) and the ones
in use (×), the trunk path so far, the support line of the current swing
phase (the triangle of the three feet in a transfer phase) and the ZMP point
`analysis.zmp.point_m`: green inside the segment (0 ≤ s ≤ 1), red outside.
A ZMP point that leaves the drawing is reported in the label instead.

Like `plots`, the figure is a bare `matplotlib.figure.Figure` on the Agg
canvas (no pyplot, no global backend change), and the file is written under
a temporary name and moved into place.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from matplotlib.ticker import MaxNLocator

from tripod_opt.analysis.metrics import GaitAnalysis
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.outputs.drawing import LEG_COLOURS, atomic_write, footholds_of, stick_figure

ZMP_INSIDE = "tab:green"
ZMP_OUTSIDE = "tab:red"


def frame_indices(t: np.ndarray, fps: int, max_frames: int) -> np.ndarray:
    """Sample indices of the frames: ≈ fps per second over [t0, t_end], at most `max_frames`, ends included."""
    count = int(np.clip(round((t[-1] - t[0]) * fps) + 1, 2, max_frames))
    times = np.linspace(t[0], t[-1], count)
    return np.unique(np.clip(np.searchsorted(t, times - 1e-12), 0, t.size - 1))


class _SavingCanvas(FigureCanvasAgg):
    """Agg canvas whose idle redraw is a no-op: `Animation.save` renders every frame in `savefig`
    anyway, and Agg's default `draw_idle` would draw each frame a second time."""

    def draw_idle(self, *args, **kwargs) -> None:
        pass


class _RobotArtists:
    """The artists of one robot drawing, updated in place frame by frame."""

    def __init__(self, ax) -> None:
        self.trunk = ax.add_patch(Polygon(np.zeros((3, 2)), closed=True, facecolor="0.85", edgecolor="0.2",
                                          linewidth=1.2, zorder=3))
        self.legs = [ax.plot([], [], "-", color=c, lw=2.0, marker="o", markersize=3, markevery=[0, 1],
                             zorder=4)[0] for c in LEG_COLOURS]
        self.feet = [ax.plot([], [], "o", markersize=8, markeredgewidth=1.8, markeredgecolor=c, zorder=5)[0]
                     for c in LEG_COLOURS]

    def update(self, figure, stance: np.ndarray) -> list:
        self.trunk.set_xy(figure.trunk_m)
        for i in range(3):
            pts = np.array([figure.hips_m[i], figure.knees_m[i], figure.feet_m[i]])
            self.legs[i].set_data(pts[:, 0], pts[:, 1])
            self.feet[i].set_data([figure.feet_m[i, 0]], [figure.feet_m[i, 1]])
            self.feet[i].set_markerfacecolor(LEG_COLOURS[i] if stance[i] else "white")
        return [self.trunk, *self.legs, *self.feet]


def write_animation(
    path: Path, robot: Robot, gait: Gait, analysis: GaitAnalysis, fps: int = 20, max_frames: int = 120,
    dpi: int = 80,
) -> Path:
    """Write an animated GIF of one cycle of `analysis` to `path`; return `path`.

    `fps` frames per second of motion (default 20), capped at `max_frames`
    frames (default 120, under 1 MB at the default 400×432 px); tests pass
    a small `fps` to keep the run short.
    """
    if fps < 1:
        raise ValueError(f"write_animation: fps must be >= 1, got {fps}")
    path = Path(path)
    traj, zmp = analysis.traj, analysis.zmp
    frames = frame_indices(traj.t, fps, max_frames)
    figures = {int(k): stick_figure(robot, traj.q[k]) for k in frames}

    points = np.concatenate([np.concatenate([f.trunk_m, f.knees_m, f.feet_m]) for f in figures.values()]
                            + [footholds_of(gait).reshape(-1, 2)])
    lo, hi = points.min(axis=0) - 0.02, points.max(axis=0) + 0.02
    near = zmp.point_m[frames]  # ZMP points not too far out stay on the drawing
    keep = np.all(np.isfinite(near), axis=1) & np.all(near >= lo - 0.05, axis=1) & np.all(near <= hi + 0.05, axis=1)
    near = near[keep]
    if near.size:
        lo, hi = np.minimum(lo, near.min(axis=0) - 0.01), np.maximum(hi, near.max(axis=0) + 0.01)

    fig = Figure(figsize=(5.0, 5.4), dpi=dpi)
    _SavingCanvas(fig)
    ax = fig.add_axes((0.15, 0.16, 0.82, 0.77))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.yaxis.set_major_locator(MaxNLocator(6))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{analysis.name} gait, one cycle", fontsize=10)
    holds = footholds_of(gait)
    ax.plot(holds[:, :, 0].ravel(), holds[:, :, 1].ravel(), "o", color="0.75", ms=4, zorder=1)
    in_use = ax.plot([], [], "x", color="0.2", ms=7, mew=1.5, zorder=6)[0]
    support = ax.plot([], [], "-", color="0.35", lw=3.0, alpha=0.5, zorder=2, solid_capstyle="round")[0]
    trail = ax.plot([], [], "-", color="k", lw=1.0, zorder=6)[0]
    zmp_dot = ax.plot([], [], "o", ms=9, mec="k", mew=0.8, zorder=7)[0]
    label = ax.text(0.02, 0.98, "", transform=ax.transAxes, ha="left", va="top", fontsize=8.5, family="monospace",
                    bbox=dict(facecolor="white", alpha=0.8, edgecolor="0.7"))
    robot_artists = _RobotArtists(ax)
    fig.legend(handles=[
        Line2D([], [], color="0.35", lw=3.0, alpha=0.5, label="support line / polygon"),
        Line2D([], [], ls="", marker="o", color=ZMP_INSIDE, mec="k", label="ZMP inside"),
        Line2D([], [], ls="", marker="o", color=ZMP_OUTSIDE, mec="k", label="ZMP outside"),
    ], loc="lower center", ncol=3, fontsize=7.5, frameon=False)

    def draw(n: int) -> list:
        k = int(frames[n])
        phase = gait.phases[traj.phase[k]]
        artists = robot_artists.update(figures[k], traj.stance[k])
        feet = traj.footholds[k]
        in_use.set_data(feet[:, 0], feet[:, 1])
        trail.set_data(traj.q[: k + 1, 0], traj.q[: k + 1, 1])
        if phase.is_swing:
            ends = feet[[leg - 1 for leg in phase.stance_legs]]
            support.set_data(ends[:, 0], ends[:, 1])
        else:
            loop = feet[[0, 1, 2, 0]]
            support.set_data(loop[:, 0], loop[:, 1])
        text = f"t = {traj.t[k]:5.2f} s   phase {phase.index}: "
        text += f"swing leg {phase.swing_leg}" if phase.is_swing else "transfer"
        s = zmp.s[k]
        if phase.is_swing and np.isfinite(s):
            point = zmp.point_m[k]
            inside = 0.0 <= s <= 1.0
            zmp_dot.set_data([point[0]], [point[1]])
            zmp_dot.set_markerfacecolor(ZMP_INSIDE if inside else ZMP_OUTSIDE)
            visible = bool(np.all(point >= lo) and np.all(point <= hi))
            text += f"\nZMP s = {s:5.2f}, margin {zmp.margin_m[k] * 1e3:6.1f} mm"
            text += "" if visible else "  (off the drawing)"
        else:
            zmp_dot.set_data([], [])
            text += "\nZMP: 3 feet on the wall" if not phase.is_swing else "\nZMP: undefined"
        label.set_text(text)
        return [*artists, in_use, support, trail, zmp_dot, label]

    anim = FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 / fps, blit=False)
    try:
        atomic_write(path, lambda tmp: anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi))
    finally:
        fig.clear()
    return path
