"""The motion at a set of points in time: what every constraint family and cost term reads.

The optimiser fills it with CasADi MX expressions of its decision variables
at the transcription's constraint points; the fine-grid verification with
numbers (casadi.DM) from a resampled trajectory and Pinocchio. Families
never know which: they build rows from these fields with CasADi operations.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tripod_opt.model.robot import BASE_DOF

Matrix = ca.MX | ca.DM


@dataclass(frozen=True)
class TrunkEnds:
    """Trunk pose and rate (3-vectors) at the start (t = 0) and the end (t = T) of the cycle."""

    pose_start: Matrix
    rate_start: Matrix
    pose_end: Matrix
    rate_end: Matrix


@dataclass(frozen=True)
class Points:
    """Motion, torques and contact forces at M points, all phases in time order; one column per point.

    A switch time can appear twice: as the last point of the phase that ends
    (left-sided values) and as the first of the next (right-sided).
    """

    t: np.ndarray  # (M,) s
    phase: np.ndarray  # (M,) int, index into the gait's phases
    swing_leg: np.ndarray  # (M,) int, 0 in transfer phases
    footholds: np.ndarray  # (M, 3, 2) m: where each foot is, or (swinging) is going
    q: Matrix  # (9, M)
    v: Matrix  # (9, M)
    a: Matrix  # (9, M)
    tau_full: Matrix  # (9, M): rnea − Σ Jᵀλ; rows 3… are the joint torques [N·m]
    forces: Matrix  # (6, M): (x, y) force of the wall on feet 1–3 [N], zero rows for a swinging foot
    ends: TrunkEnds
    # per-point decision variables that families declared (`ConstraintFamily.auxiliaries`), by name, physical
    # (rows, M) with zero columns where a variable is not defined; empty on numeric points (verification)
    aux: Mapping[str, Matrix] = field(default_factory=dict)

    @property
    def size(self) -> int:
        return self.t.size

    @property
    def tau(self) -> Matrix:
        return self.tau_full[BASE_DOF:, :]

    def cols(self, phase: int) -> np.ndarray:
        """Columns of the points of one phase."""
        return np.flatnonzero(self.phase == phase)
