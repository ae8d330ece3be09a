"""Channels: the free parts of the motion, as decision variables of the OCP.

A channel is one piecewise polynomial of the transcription (`ChannelGrid`)
for a few coordinates of the 9-vector q:

- the trunk pose (x_b, y_b, θ_b) over the whole cycle, when the trunk is free;
- the hip and knee of the swing leg over its swing phase, one channel per swing phase.

Its variables are one scaled matrix (nz, n_cols); `at(times)` gives q, v, a
at any times as constant linear maps of it, so the same matrices serve the
constraint points and the resampling of a solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tripod_opt.model.robot import BASE_DOF, joint_rows
from tripod_opt.motion.gait import Gait
from tripod_opt.ocp.transcription import ChannelGrid

TRUNK_SCALE = np.array([0.01, 0.01, 0.1])  # m, m, rad
SWING_SCALE = np.array([1.0, 1.0])  # rad


@dataclass(frozen=True)
class ChannelId:
    """Which channel: the trunk over the cycle (phase None), the trunk over phase `phase` (`trunk`: free timing,
    each phase on its own normalised time), or the swing leg's joints in swing phase `phase`."""

    phase: int | None = None
    trunk: bool = False

    @property
    def is_trunk(self) -> bool:
        return self.phase is None or self.trunk

    def rows(self, gait: Gait) -> slice:
        """Rows of q this channel holds."""
        return slice(0, BASE_DOF) if self.is_trunk else joint_rows(gait.phases[self.phase].swing_leg)

    def __str__(self) -> str:
        if self.phase is None:
            return "trunk"
        return f"trunk_phase{self.phase}" if self.trunk else f"swing_phase{self.phase}"


def sparse_dm(matrix: np.ndarray) -> ca.DM:
    """A CasADi DM holding only the structural non-zeros of `matrix` (keeps the NLP sparse)."""
    rows, cols = np.nonzero(matrix)
    return ca.DM.triplet(rows.tolist(), cols.tolist(), matrix[rows, cols].tolist(), *matrix.shape)


@dataclass(frozen=True)
class Channel:
    cid: ChannelId
    grid: ChannelGrid
    rows: slice  # rows of the 9-vector it holds
    scale: np.ndarray  # (nz,) physical unit of one scaled entry (per s and s² for v and a)
    sym: ca.MX  # (nz, n_cols) scaled

    @property
    def phys(self) -> ca.MX:
        return ca.DM(self.scale) * self.sym

    def at(self, times: np.ndarray) -> tuple[ca.MX, ca.MX, ca.MX]:
        x = self.phys
        return tuple(x @ sparse_dm(c) for c in self.grid.coefficients(times))

    def holds(self, coord: int) -> bool:
        return self.rows.start <= coord < self.rows.stop
