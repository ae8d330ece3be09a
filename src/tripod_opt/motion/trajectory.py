"""The sampled motion of one gait cycle: one type for the baseline and the optimum.

Analysis and plots read only this type (plus what `dynamics` and `stability`
compute from it), so they never care where a trajectory came from.
"""

from __future__ import annotations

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
