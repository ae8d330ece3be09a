"""Where the trunk can stand so that every foot on the wall is reachable: a start off the paper's line.

The paper's trunk line (x = x0, y = y0 + Δy t / T, no yaw) decides whether the baseline can exist; with the
trunk free (and the timing free) it no longer decides whether the optimum can. At every phase switch all three
feet are on the wall (a swing lifts off from, or lands on, its foothold), so a schedule is possible only if, at
each switch, one trunk pose inside the trunk box (`ocp.trunk`: x, y − the paper's line, yaw) reaches all three
within their annuli and joint limits (`baseline.stance_ik`). `reachable_poses` searches the box on a grid for
the pose nearest the paper's line; no pose is bad input (the foothold is out of reach "from anywhere the trunk
bounds allow"). Through those poses, `trunk_path` lays a smooth trunk path — a periodic cubic spline of the
pose minus the stride's climb — along which the baseline's scheme (stance IK, LSPB swings,
`baseline.baseline_trajectory(trunk=...)`) gives the optimiser a start whose switches are reachable.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from tripod_opt.model.kinematics import UnreachableError
from tripod_opt.model.robot import Robot
from tripod_opt.motion.baseline import stance_ik
from tripod_opt.motion.gait import Gait

GRID = (9, 9, 13)  # poses per axis of the trunk box searched at a switch (x, y offset, yaw)
TrunkPath = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]  # t ↦ (K, 3) pose, rate, acc


@dataclass(frozen=True)
class TrunkBox:
    """Where the trunk may be: x [m] absolute, y [m] relative to the paper's line, yaw [rad]."""

    x_m: tuple[float, float]
    y_offset_m: tuple[float, float]
    yaw_rad: tuple[float, float]

    def grid(self, paper: np.ndarray, spread_y_m: float = 0.0) -> np.ndarray:
        """(n, 3) poses on a grid of the box around the paper's pose `paper` (3,), its y range widened by
        `spread_y_m` (free timing: the switch may come at any time of the cycle)."""
        axes = [np.linspace(*self.x_m, GRID[0]),
                paper[1] + np.linspace(self.y_offset_m[0], self.y_offset_m[1] + spread_y_m, GRID[1]),
                np.linspace(*self.yaw_rad, GRID[2])]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def switch_times(gait: Gait) -> np.ndarray:
    """Every phase's start, and the cycle's end."""
    return np.array([p.start_s for p in gait.phases] + [gait.cycle_s])


def _reachable(robot: Robot, pose: np.ndarray, feet: np.ndarray, knee_branch: Sequence[int]) -> bool:
    try:
        stance_ik(robot, pose, feet, knee_branch)
    except UnreachableError:
        return False
    return True


def reachable_poses(robot: Robot, gait: Gait, knee_branch: Sequence[int], box: TrunkBox,
                    free_timing: bool = False) -> np.ndarray:
    """(S, 3) a trunk pose at each switch (`switch_times`) reaching all three feet, the one of the box's grid
    nearest the paper's line (yaw weighted as 0.1 m per rad). Raises UnreachableError (naming the first leg the
    nearest pose misses, and the time) when no pose of the box reaches them."""
    times = switch_times(gait)
    feet_at = [p.footholds_start_m for p in gait.phases] + [gait.phases[-1].footholds_end_m]
    spread = gait.stride_m if free_timing else 0.0
    out = []
    for t, feet in zip(times, feet_at):
        paper = gait.paper_trunk(t)[0]
        candidates = box.grid(paper, spread)
        order = np.argsort(np.hypot(np.hypot(*(candidates[:, :2] - paper[:2]).T), 0.1 * candidates[:, 2]))
        found = next((candidates[k] for k in order if _reachable(robot, candidates[k], feet, knee_branch)), None)
        if found is None:
            try:  # the reason, at the box's pose nearest the line
                stance_ik(robot, candidates[order[0]], feet, knee_branch)
            except UnreachableError as exc:
                raise UnreachableError(f"{exc}, and from every trunk pose the trunk bounds (ocp.trunk) allow at "
                                       f"t = {t:g} s", leg=exc.leg, time_s=t) from None
        out.append(found)
    return np.array(out)


def trunk_path(gait: Gait, poses: np.ndarray) -> TrunkPath:
    """A smooth periodic trunk path through `poses` at the switch times: a cubic spline of the pose minus the
    climb Δy t / T, periodic (so the path's end is its start shifted by the stride, with the same rates)."""
    times = switch_times(gait)
    climb = np.array([0.0, gait.stride_m / gait.cycle_s, 0.0])
    relative = poses - climb[None, :] * times[:, None]
    relative[-1] = relative[0]  # periodic: the cycle ends where it started, one stride up
    spline = CubicSpline(times, relative, bc_type="periodic", axis=0)

    def path(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        return spline(t) + climb[None, :] * t[:, None], spline(t, 1) + climb[None, :], spline(t, 2)

    return path
