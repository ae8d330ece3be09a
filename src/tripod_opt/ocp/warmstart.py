"""Initial guesses of the gait OCP, in physical units (the problem scales them).

`from_motion`: any motion t ↦ Trajectory on the OCP's own schedule — the
paper's gait (`from_baseline`: LSPB swing, straight trunk), or a solution
resampled from another grid, objective or config — read at the channels'
knots, with the contact forces that balance it (least Σ τ²,
`analysis.dynamics`) at the constraint points. The last point of a phase
ends at a switch: there the swing leg's own (left-sided) values are taken, so
the guess is continuous within each channel.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.model.robot import Robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.ocp.transcription import ChannelGrid, PointGrid

LEFT_S = 1e-9  # a left-sided sample is taken this much before the switch


@dataclass(frozen=True)
class ChannelSpec:
    """What the guess needs to know of a channel: its grid, which coordinates it holds, its last phase, and, for
    a grid in a phase's normalised time s (free timing), the phase's start and duration: t = start + s T, and
    the channel holds Q' = T v and Q'' = T² a."""

    grid: ChannelGrid
    rows: slice  # rows of the 9-vector
    ends_at_touch_down: bool  # a swing channel: its last node is the swing leg's own touch-down
    start_s: float = 0.0
    duration_s: float | None = None  # None: the grid is in physical time

    def times(self, knots: np.ndarray) -> np.ndarray:
        return knots if self.duration_s is None else self.start_s + knots * self.duration_s

    def scales(self) -> tuple[float, float]:
        """The factors from physical (v, a) to the channel's own: 1 in physical time, (T, T²) in normalised."""
        return (1.0, 1.0) if self.duration_s is None else (self.duration_s, self.duration_s**2)


@dataclass(frozen=True)
class InitialGuess:
    channels: dict  # channel id → (nz, n_cols) physical values
    forces: np.ndarray  # (M, 3, 2) N at the constraint points
    source: str  # what the guess is, for the run's record


Motion = Callable[[np.ndarray], Trajectory]


def from_baseline(robot: Robot, gait: Gait, knee_branch: Sequence[int], blend_fraction: float,
                  channels: Mapping[object, ChannelSpec], points: PointGrid) -> InitialGuess:
    """The baseline of `gait`'s own schedule at the channels' knots and at the constraint points."""

    def baseline(t: np.ndarray) -> Trajectory:
        return baseline_trajectory(robot, gait, knee_branch, blend_fraction, t=t)

    return from_motion(robot, gait, baseline, channels, points, "baseline")


def from_motion(robot: Robot, gait: Gait, sample: Motion, channels: Mapping[object, ChannelSpec],
                points: PointGrid, source: str) -> InitialGuess:
    """`sample` (t ↦ Trajectory on `gait`'s schedule) at the channels' knots and at the constraint points."""

    def motion(times: np.ndarray, left: bool = False) -> Trajectory:
        return sample(np.clip(times - (LEFT_S if left else 0.0), 0.0, gait.cycle_s))

    values = {}
    for cid, spec in channels.items():
        nodes, inner = (spec.times(k) for k in spec.grid.knot_times())
        at_nodes = motion(nodes)
        if spec.ends_at_touch_down:
            end = motion(nodes[-1:], left=True)
            for name in ("q", "v", "a"):
                getattr(at_nodes, name)[-1] = getattr(end, name)[0]
        a_inner = motion(inner).a[:, spec.rows].T if inner.size else np.zeros((spec.rows.stop - spec.rows.start, 0))
        sv, sa = spec.scales()
        values[cid] = spec.grid.from_knots(at_nodes.q[:, spec.rows].T, sv * at_nodes.v[:, spec.rows].T,
                                           sa * at_nodes.a[:, spec.rows].T, sa * a_inner)
    forces = np.zeros((points.size, 3, 2))
    for phase in gait.phases:
        cols = points.cols(phase.index)
        phase_forces = analyse_torques(robot, motion(points.t[cols])).contact_forces
        phase_forces[-1] = analyse_torques(robot, motion(points.t[cols][-1:], left=True)).contact_forces[0]
        forces[cols] = phase_forces
    return InitialGuess(values, forces, source)
