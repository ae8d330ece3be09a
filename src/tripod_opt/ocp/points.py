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
    # the schedule where it is free (`schedule.py`); None: the gait's own numbers, `t`, `footholds`, `weights_s`
    time: Matrix | None = None  # (1, M) physical time [s]
    cycle: Matrix | None = None  # (1, M) the cycle Σ T_k [s], at every point (rows of a point read its own column)
    duration: Matrix | None = None  # (1, M) the duration T_k of each point's phase [s]
    feet: Matrix | None = None  # (6, M) where each foot is, or (swinging) is going [m]
    weights_s: np.ndarray | None = None  # (M,) quadrature weights of ∫ over the cycle at the gait's own timing [s]
    nominal_duration_s: np.ndarray | None = None  # (M,) the gait's own duration of each point's phase [s]
    cycle_s: float = 0.0  # the gait's own cycle [s]

    @property
    def size(self) -> int:
        return self.t.size

    @property
    def free_timing(self) -> bool:
        return self.duration is not None

    def time_at(self, cols: np.ndarray) -> Matrix:
        """(1, n) physical time at the points `cols`."""
        return self.time[:, cols.tolist()] if self.time is not None else ca.DM(self.t[cols]).T

    def cycle_time(self, cols: np.ndarray | None = None) -> Matrix | float:
        """The cycle [s]: the gait's own, or with free timing (1, n) at the points `cols` (all: None), so that a
        row of a point reads the cycle from that point's own vector (the lifted route keeps points apart)."""
        if self.cycle is None:
            return self.cycle_s
        return self.cycle if cols is None else self.cycle[:, cols.tolist()]

    def quadrature(self) -> Matrix:
        """(1, M) quadrature weights of ∫ dt over the cycle [s]: T_k w̄_m with free timing."""
        if self.duration is None:
            return ca.DM(self.weights_s).T
        return self.duration * ca.DM(self.unit_weights()).T

    def unit_weights(self) -> np.ndarray:
        """(M,) the quadrature weights over each phase's normalised time, w̄_m = w_m / T_k (so ∫ dt = Σ T_k w̄_m)."""
        return self.weights_s / self.nominal_duration_s

    def foot(self, i: int, cols: np.ndarray) -> Matrix:
        """(2, n) where foot i (0-based) is, or is going, at the points `cols` [m]."""
        if self.feet is not None:
            return self.feet[2 * i:2 * i + 2, cols.tolist()]
        return ca.DM(self.footholds[cols, i].T)

    @property
    def tau(self) -> Matrix:
        return self.tau_full[BASE_DOF:, :]

    def cols(self, phase: int) -> np.ndarray:
        """Columns of the points of one phase."""
        return np.flatnonzero(self.phase == phase)
