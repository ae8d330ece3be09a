"""A solved point's solution as a start for its neighbours, wherever they run.

Dask workers are separate processes (on a cluster, separate machines), so what travels from a point to its
neighbours is plain arrays: the decision vector and multipliers with the NLP's shape, for a primal–dual warm
start of a problem of the same shape and timing (`GaitOcp.solve(warm=...)`), and the motion on its output
grid, for any other neighbour (`GaitOcp(start=(name, motion))`): another grid, objective, posture or cycle
time. The motion is mapped phase by phase onto the neighbour's schedule (same phase order, any durations):
time inside a phase is stretched, so rates scale by the duration ratio and accelerations by its square.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory, phase_labels
from tripod_opt.ocp.result import OcpResult
from tripod_opt.ocp.warmstart import Motion


@dataclass(frozen=True)
class WarmStart:
    """What a neighbour needs of a solved point (arrays only: pickled to workers, saved as .npz)."""

    point: np.ndarray  # () int: the point it came from
    x: np.ndarray  # scaled decision vector
    lam_x: np.ndarray
    lam_g: np.ndarray
    durations_s: np.ndarray  # its schedule: phase durations …
    swing_legs: np.ndarray  # … and swing legs (0: transfer)
    t: np.ndarray  # its motion on its output grid (K,), (K, 9) × 3
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    key: np.ndarray = field(default_factory=lambda: np.asarray(""))  # () str: its config hash

    @property
    def from_point(self) -> int:
        return int(self.point)

    def arrays(self) -> dict[str, np.ndarray]:
        return {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}

    @property
    def from_key(self) -> str:
        return str(self.key)

    @classmethod
    def from_arrays(cls, arrays) -> WarmStart:
        return cls(**{f.name: np.asarray(arrays[f.name]) for f in fields(cls) if f.name in arrays})


def warm_start_of(point: int, key: str, result: OcpResult, traj: Trajectory, gait: Gait) -> WarmStart:
    """The solved point's warm start: its result's x and multipliers, and its sampled motion."""
    return WarmStart(np.asarray(point), result.x, result.lam_x, result.lam_g,
                     np.array([p.duration_s for p in gait.phases]), np.array([p.swing_leg for p in gait.phases]),
                     traj.t, traj.q, traj.v, traj.a, np.asarray(key))


def same_schedule(warm: WarmStart, gait: Gait) -> bool:
    """Same phases in the same order (durations may differ): the motion can be mapped onto `gait`."""
    legs = np.array([p.swing_leg for p in gait.phases])
    return legs.shape == warm.swing_legs.shape and bool(np.all(legs == warm.swing_legs))


def same_timing(warm: WarmStart, gait: Gait) -> bool:
    """Same schedule and durations: the decision vector means the same thing, a primal–dual start is possible."""
    durations = np.array([p.duration_s for p in gait.phases])
    return same_schedule(warm, gait) and bool(np.allclose(durations, warm.durations_s, rtol=0, atol=1e-12))


def as_result(warm: WarmStart) -> OcpResult:
    """The warm start in the form `GaitOcp.solve(warm=...)` takes (it reads x and the multipliers only)."""
    return OcpResult(status="neighbour", success=True, iterations=0, solve_time_s=0.0, bridge_time_s=0.0,
                     cost_terms={}, objective=float("nan"), x=warm.x, worst_violation={},
                     start=f"point {warm.from_point}", lam_x=warm.lam_x, lam_g=warm.lam_g)


def mapped_motion(warm: WarmStart, gait: Gait) -> Motion:
    """The warm start's motion on `gait`'s schedule (same phases): t ↦ Trajectory, linear between samples."""
    if not same_schedule(warm, gait):
        raise ValueError("mapped_motion: the schedules differ in their phases")
    starts_src = np.concatenate([[0.0], np.cumsum(warm.durations_s)[:-1]])

    def motion(t: np.ndarray) -> Trajectory:
        t = np.asarray(t, dtype=float)
        phase, swing, footholds = phase_labels(gait, t)
        start = np.array([gait.phases[k].start_s for k in phase])
        duration = np.array([gait.phases[k].duration_s for k in phase])
        ratio = warm.durations_s[phase] / duration  # source seconds per target second
        t_src = starts_src[phase] + (t - start) * ratio
        q, v, a = (np.stack([np.interp(t_src, warm.t, x[:, j]) for j in range(x.shape[1])], axis=1)
                   for x in (warm.q, warm.v, warm.a))
        return Trajectory(t=t, q=q, v=v * ratio[:, None], a=a * ratio[:, None] ** 2, phase=phase, swing_leg=swing,
                          footholds=footholds)

    return motion
