"""What every figure of the package shares: the robot as a stick figure, the colours and line styles of
legs and gaits, the phase-schedule strip, atomic PNG writing.

Figures are `matplotlib.figure.Figure` objects on the Agg canvas directly:
nothing here imports pyplot or changes the global backend, so no figure is
registered anywhere. Files are written under a temporary name beside their
final one and moved into place, so a half-written file never appears.
"""

from __future__ import annotations

import os
import sys
import threading
import traceback
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from tripod_opt.model.kinematics import foot_position, hip_position, unit
from tripod_opt.model.robot import BASE_DOF, Robot, joint_rows
from tripod_opt.motion.gait import Gait, Phase

DPI = 110
LEG_COLOURS = ("tab:blue", "tab:orange", "tab:green")
GAIT_ORDER = ("baseline", "optimal")
GAIT_STYLES = {"baseline": "-", "optimal": "--"}
GAIT_COLOURS = {"baseline": "0.15", "optimal": "tab:red"}
OTHER_STYLES = (":", "-.")


@dataclass(frozen=True)
class StickFigure:
    """World (x, y) points [m] of the robot drawn as sticks at one configuration."""

    trunk_m: np.ndarray  # (3, 2) vertices of the trunk triangle
    hips_m: np.ndarray  # (3, 2), midpoints of the trunk's edges
    knees_m: np.ndarray  # (3, 2)
    feet_m: np.ndarray  # (3, 2)


def stick_figure(robot: Robot, q: np.ndarray) -> StickFigure:
    """Trunk triangle, hips, knees and feet for q = (x_b, y_b, θ_b, hip/knee of legs 1–3).

    hip = (x_b, y_b) + r·u(θ_b + θ1ⁱ), knee = hip + L1·u(θ_b + θ1ⁱ + θ2),
    foot = eq. (1) (`kinematics.foot_position`). The hips are the midpoints of
    the trunk's edges (docs/model.md "Reachability"), so the vertex shared by the
    edges through hips i and j is hip_i + hip_j − hip_k: for the paper's layout
    (hips at 30°, 150°, 270°, radius r = a/(2√3)) that is 2r at θ_b + 90°,
    210°, 330°, read from the model rather than assumed.
    """
    q = np.asarray(q, dtype=float)
    pose = q[:BASE_DOF]
    hips, knees, feet = [], [], []
    for i, leg in enumerate(robot.legs):
        q_leg = q[joint_rows(i + 1)]
        hip = hip_position(leg, pose)
        hips.append(hip)
        knees.append(hip + leg.thigh_m * unit(pose[2] + leg.hip_angle_rad + q_leg[0]))
        feet.append(foot_position(leg, pose, q_leg))
    hips_m = np.array(hips)
    trunk = np.array([hips_m[i] + hips_m[(i + 1) % 3] - hips_m[(i + 2) % 3] for i in range(3)])
    return StickFigure(trunk_m=trunk, hips_m=hips_m, knees_m=np.array(knees), feet_m=np.array(feet))


def draw_robot(
    ax: Axes, figure: StickFigure, stance: np.ndarray, offset_m: np.ndarray | None = None,
    alpha: float = 1.0, linewidth: float = 1.8,
) -> None:
    """Trunk triangle, legs (hip–knee–foot, coloured per leg), stance feet filled, swing foot hollow."""
    off = np.zeros(2) if offset_m is None else np.asarray(offset_m, dtype=float)
    ax.add_patch(Polygon(figure.trunk_m + off, closed=True, facecolor="0.85", edgecolor="0.2",
                         linewidth=linewidth * 0.7, alpha=alpha, zorder=3))
    for i in range(3):
        pts = np.array([figure.hips_m[i], figure.knees_m[i], figure.feet_m[i]]) + off
        ax.plot(pts[:, 0], pts[:, 1], "-", color=LEG_COLOURS[i], lw=linewidth, alpha=alpha, zorder=4,
                marker="o", markersize=2.5, markevery=[0, 1])
        ax.plot(*pts[2], "o", markersize=6, markeredgecolor=LEG_COLOURS[i], markeredgewidth=1.5,
                markerfacecolor=LEG_COLOURS[i] if stance[i] else "white", alpha=alpha, zorder=5)


def new_figure(width_in: float, height_in: float, **kwargs) -> Figure:
    """A figure on its own Agg canvas (constrained layout unless `layout` says otherwise)."""
    kwargs.setdefault("layout", "constrained")
    fig = Figure(figsize=(width_in, height_in), **kwargs)
    FigureCanvasAgg(fig)
    return fig


def atomic_write(path: Path, writer: Callable[[Path], None]) -> Path:
    """Call `writer(tmp)` on a temporary name beside `path` (same suffix), then move it into place.

    The temporary name is hidden (leading dot) and unique per process and call; it is removed if
    `writer` fails, so only complete files ever appear under `path`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp{path.suffix}")
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def draw_all(jobs: Sequence[Callable[[], object]], workers: int = 2) -> None:
    """Run figure-writing jobs, split over `workers` processes where that is safe; serially otherwise.

    Matplotlib draws in one thread, and a run writes a dozen figures: on a multi-core machine they are split
    round-robin over forked children (which inherit the data, so nothing is pickled) and this process. Forking
    is used only on POSIX with no other Python thread alive (a Dask worker, say, draws serially). A child that
    fails has its jobs re-run here, so the error surfaces as it would serially; files are written atomically
    either way, so a failure leaves no partial figure.
    """
    workers = max(1, min(workers, os.cpu_count() or 1, len(jobs)))
    if workers == 1 or not hasattr(os, "fork") or threading.active_count() > 1:
        for job in jobs:
            job()
        return
    groups = [list(jobs[k::workers]) for k in range(workers)]
    sys.stdout.flush()
    sys.stderr.flush()
    children = []
    for group in groups[1:]:
        pid = os.fork()
        if pid == 0:  # the child: draw its share and leave without running the parent's exit handlers
            status = 0
            try:
                for job in group:
                    job()
            except BaseException:  # noqa: BLE001 - reported, and re-run by the parent
                traceback.print_exc()
                status = 1
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(status)
        children.append((pid, group))
    try:
        for job in groups[0]:
            job()
    finally:
        failed = [group for pid, group in children if os.waitpid(pid, 0)[1] != 0]
    for group in failed:
        for job in group:
            job()


def save_figure(fig: Figure, path: Path) -> Path:
    """Write `fig` as a PNG atomically and clear it."""
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"))
    finally:
        fig.clear()


def footholds_of(gait: Gait) -> np.ndarray:
    """(n, 3, 2): every distinct set of footholds the schedule visits, in order."""
    sets = [gait.phases[0].footholds_start_m] + [p.footholds_end_m for p in gait.phases]
    return np.array(sets)


# --- gaits side by side: a run is (name, gait, analysis of any kind) --------------------------------


def ordered_runs(runs: dict) -> list[tuple]:
    """Runs with the baseline first, then the optimum, then anything else in insertion order."""
    names = [n for n in GAIT_ORDER if n in runs] + [n for n in runs if n not in GAIT_ORDER]
    return [(n, *runs[n]) for n in names]


def gait_style(name: str, k: int) -> str:
    return GAIT_STYLES.get(name, OTHER_STYLES[k % len(OTHER_STYLES)])


def gait_colour(name: str, k: int) -> str:
    return GAIT_COLOURS.get(name, f"C{k + 4}")


def gait_handles(ordered: list[tuple], colour: str | None = None) -> list[Line2D]:
    return [Line2D([], [], color=colour or gait_colour(n, k), ls=gait_style(n, k), lw=1.6, label=n)
            for k, (n, _g, _a) in enumerate(ordered)]


def leg_handles() -> list[Line2D]:
    return [Line2D([], [], color=LEG_COLOURS[i], lw=1.6, label=f"leg {i + 1}") for i in range(3)]


def phase_label(phase: Phase, short: bool = False) -> str:
    if phase.is_swing:
        return f"swing {phase.swing_leg}"
    return "tr." if short else "transfer"


def draw_schedule(ax: Axes, ordered: list[tuple]) -> None:
    """One bar row per gait: swing phases in the swing leg's colour, transfer phases grey, labelled."""
    for row, (_name, gait, _a) in enumerate(ordered):
        y = len(ordered) - 1 - row
        for phase in gait.phases:
            colour = LEG_COLOURS[phase.swing_leg - 1] if phase.is_swing else "0.75"
            ax.broken_barh([(phase.start_s, phase.duration_s)], (y - 0.4, 0.8), facecolors=colour, alpha=0.35,
                           edgecolor="0.3", linewidth=0.6)
            short = phase.duration_s < 0.12 * gait.cycle_s
            ax.text(phase.start_s + phase.duration_s / 2, y, phase_label(phase, short), ha="center", va="center",
                    fontsize=7.5)
    ax.set_yticks(range(len(ordered)), [n for n, _g, _a in reversed(ordered)], fontsize=8)
    ax.set_ylim(-0.5, len(ordered) - 0.5)
    ax.tick_params(axis="x", labelbottom=False)
    ax.set_title("phase schedule (swing leg labelled)", fontsize=9)


def mark_boundaries(ax: Axes, ordered: list[tuple]) -> None:
    """Vertical lines at every phase switch of every gait, in the gait's line style."""
    for k, (name, gait, _a) in enumerate(ordered):
        for phase in gait.phases[1:]:
            ax.axvline(phase.start_s, color="0.55", ls=gait_style(name, k), lw=0.7, zorder=0)


def finite(x: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(x), x, np.nan)
