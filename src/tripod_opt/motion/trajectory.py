"""The sampled motion of one gait cycle: one type for the baseline and the optimum.

Analysis and plots read only this type (plus what `dynamics` and `stability`
compute from it), so they never care where a trajectory came from.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tripod_opt.motion.gait import Gait


@dataclass(frozen=True)
class Trajectory:
    """Samples k = 0 … K−1 of one cycle. q, v, a are (K, 9) in the order of docs/model.md."""

    t: np.ndarray  # (K,) s
    q: np.ndarray  # (K, 9): x_b, y_b [m], θ_b [rad], then hip/knee of legs 1–3 [rad]
    v: np.ndarray  # (K, 9)
    a: np.ndarray  # (K, 9)
    phase: np.ndarray  # (K,) int, index into the schedule
    swing_leg: np.ndarray  # (K,) int, 0 for none, else 1–3
    footholds: np.ndarray  # (K, 3, 2) m: where each foot is, or (swinging) is going

    def __post_init__(self) -> None:
        k = self.t.shape[0]
        for name in ("q", "v", "a"):
            if getattr(self, name).shape != (k, 9):
                raise ValueError(f"trajectory.{name}: expected shape ({k}, 9), got {getattr(self, name).shape}")

    @property
    def stance(self) -> np.ndarray:
        """(K, 3) bool: foot i on the wall."""
        return self.swing_leg[:, None] != np.arange(1, 4)[None, :]


def sample_times(gait: Gait, dt_s: float) -> np.ndarray:
    """Uniform samples from 0 to the cycle time inclusive (the last step may be shorter)."""
    n = int(np.floor(gait.cycle_s / dt_s + 1e-9))
    t = np.arange(n + 1) * dt_s
    if gait.cycle_s - t[-1] > 1e-9:
        t = np.append(t, gait.cycle_s)
    return t


def phase_labels(gait: Gait, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phase index, swing leg and footholds (where each foot is or is going) for each time."""
    phase = gait.phase_index_at(t)
    swing = np.array([gait.phases[p].swing_leg for p in phase], dtype=int)
    footholds = np.stack([gait.phases[p].footholds_end_m for p in phase])
    return phase, swing, footholds


def retimed(source: Trajectory, gait: Gait) -> Callable[[np.ndarray], Trajectory]:
    """A motion t ↦ Trajectory on `gait`'s schedule made of the samples of another cycle with the same phases
    (an earlier run's trajectory file): phase k of `gait` at the fraction σ of its duration is the source's phase
    k at the same σ, q, v and a linear between the source's samples, v scaled by T_source / T and a by its square
    (d/dt = (1/T) d/dσ). Raises ValueError when the phases or their swing legs differ."""
    phases = np.unique(source.phase)
    legs = [int(source.swing_leg[np.flatnonzero(source.phase == k)[0]]) for k in phases]
    if phases.tolist() != list(range(len(gait.phases))) or legs != [p.swing_leg for p in gait.phases]:
        raise ValueError(f"its phases swing legs {legs} (0: transfer), the experiment's "
                         f"{[p.swing_leg for p in gait.phases]}")
    spans = []
    for k in phases:
        rows = np.flatnonzero(source.phase == k)
        end = min(rows[-1] + 1, source.t.size - 1)  # the next phase's first sample closes this one
        spans.append(np.arange(rows[0], end + 1))

    def motion(t: np.ndarray) -> Trajectory:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        phase, swing, footholds = phase_labels(gait, t)
        out = {name: np.zeros((t.size, 9)) for name in ("q", "v", "a")}
        for k, rows in enumerate(spans):
            here = np.flatnonzero(phase == k)
            if here.size == 0:
                continue
            p = gait.phases[k]
            t0, t1 = source.t[rows[0]], source.t[rows[-1]]
            sigma = np.clip((t[here] - p.start_s) / p.duration_s, 0.0, 1.0)
            ratio = (t1 - t0) / p.duration_s
            for name, power in (("q", 0), ("v", 1), ("a", 2)):
                values = getattr(source, name)[rows]
                src_sigma = (source.t[rows] - t0) / (t1 - t0)
                out[name][here] = np.stack([np.interp(sigma, src_sigma, values[:, j]) for j in range(9)],
                                           axis=1) * ratio**power
        return Trajectory(t=t, q=out["q"], v=out["v"], a=out["a"], phase=phase, swing_leg=swing, footholds=footholds)

    return motion
