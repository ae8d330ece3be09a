"""The phase schedule of one gait cycle (paper Table 2, docs/model.md "Gait").

A cycle is a sequence of phases. In a swing phase one foot moves from its
old foothold to old + (0, Δy) while the other two stay put; in a transfer
phase all three feet stay put. After the cycle every foot, and the trunk,
has advanced by Δy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tripod_opt.config.sections import GaitConfig


@dataclass(frozen=True)
class Phase:
    index: int
    swing_leg: int  # 1–3, or 0 for a transfer phase
    start_s: float
    duration_s: float
    footholds_start_m: np.ndarray  # (3, 2): where the feet are when the phase starts
    footholds_end_m: np.ndarray  # (3, 2): where they are when it ends

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    @property
    def is_swing(self) -> bool:
        return self.swing_leg != 0

    @property
    def stance_legs(self) -> tuple[int, ...]:
        """1-based numbers of the legs on the wall, ascending (ZMP s runs from the first to the last)."""
        return tuple(leg for leg in (1, 2, 3) if leg != self.swing_leg)


@dataclass(frozen=True)
class Gait:
    phases: tuple[Phase, ...]
    stride_m: float
    trunk_start_m: np.ndarray  # (2,)
    footholds_m: np.ndarray  # (3, 2) at t = 0

    @property
    def cycle_s(self) -> float:
        return self.phases[-1].end_s

    @property
    def swing_phases(self) -> tuple[Phase, ...]:
        return tuple(p for p in self.phases if p.is_swing)

    def phase_index_at(self, t: np.ndarray) -> np.ndarray:
        """Phase of each time: right-continuous at a switch (the new phase), the last phase at t = T."""
        starts = np.array([p.start_s for p in self.phases])
        idx = np.searchsorted(starts, np.asarray(t, dtype=float), side="right") - 1
        return np.clip(idx, 0, len(self.phases) - 1)

    def paper_trunk(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The paper's trunk motion: x = x0, y = y0 + Δy t / T, no yaw. Pose, rate, acceleration."""
        pose, rate, acc = self.paper_trunk_path(np.array([t]))
        return pose[0], rate[0], acc[0]

    def paper_trunk_path(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`paper_trunk` at K times: (K, 3) pose, rate and acceleration."""
        t = np.asarray(t, dtype=float)
        speed = self.stride_m / self.cycle_s
        pose = np.zeros((t.size, 3))
        pose[:, 0] = self.trunk_start_m[0]
        pose[:, 1] = self.trunk_start_m[1] + speed * t
        rate = np.zeros((t.size, 3))
        rate[:, 1] = speed
        return pose, rate, np.zeros((t.size, 3))


def build_gait(cfg: GaitConfig) -> Gait:
    """The schedule of `cfg.phases`; zero-length transfer phases are dropped (they hold no motion)."""
    feet = np.array(cfg.footholds_m, dtype=float)
    step = np.array([0.0, cfg.stride_m])
    phases = []
    t = 0.0
    for spec in cfg.phases:
        if spec.duration_s == 0.0:
            continue
        end = feet.copy()
        if spec.swing_leg:
            end[spec.swing_leg - 1] += step
        phases.append(Phase(len(phases), spec.swing_leg, t, spec.duration_s, feet.copy(), end.copy()))
        feet = end
        t += spec.duration_s
    return Gait(tuple(phases), cfg.stride_m, np.array(cfg.trunk_start_m, dtype=float),
                np.array(cfg.footholds_m, dtype=float))
