"""The plan an execution follows, and the time grid it is executed on.

The plan is one gait of a run as the run computed it: its schedule (`Gait`, whatever chose the phase durations
and footholds) and its sampled motion and torques (`GaitAnalysis`, at `output.dt_s`). Between the samples it is
interpolated within its phase: q linearly up to the next phase's first sample (q is continuous at a switch), v
and τ linearly between the phase's own samples (the baseline's velocities jump at a switch: the new phase's
values belong to it).

The grid: each phase is cut into whole command periods (`execution.command_period_s`, shortened so that they
fill the phase: T / round(T / period)), and each command period into whole RK4 steps of at most
`execution.dt_s`. So commands and steps start at every phase switch, where the stance feet change. A period of
0 is the ideal commander: a command per step, and the position servos read the plan at every RK4 stage
(`stage_times`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.metrics import GaitAnalysis
from tripod_opt.motion.gait import Gait


@dataclass(frozen=True)
class Plan:
    """One gait's schedule and its sampled motion: K samples, coordinates in the order of docs/model.md."""

    name: str
    gait: Gait
    t: np.ndarray  # (K,) s
    phase: np.ndarray  # (K,) int
    q: np.ndarray  # (K, 9)
    v: np.ndarray  # (K, 9)
    tau: np.ndarray  # (K, 6) N m

    @classmethod
    def of(cls, name: str, gait: Gait, analysis: GaitAnalysis) -> Plan:
        traj = analysis.traj
        return cls(name, gait, traj.t, traj.phase, traj.q, traj.v, analysis.torques.tau)

    def at(self, t: np.ndarray, phase: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, τ) at times `t` inside phase `phase`: (n, 9), (n, 9), (n, 6)."""
        t = np.atleast_1d(np.asarray(t, float))
        own = np.flatnonzero(self.phase == phase)
        with_next = np.append(own, own[-1] + 1) if own[-1] + 1 < self.t.size else own

        def interp(rows, values):
            return np.stack([np.interp(t, self.t[rows], values[rows, j]) for j in range(values.shape[1])], axis=1)

        return interp(with_next, self.q), interp(own, self.v), interp(own, self.tau)


@dataclass(frozen=True)
class Grid:
    """The execution's steps and commands over one cycle. Step g runs from `step_t[g]` for `step_h[g]`; command
    j starts at step `command_step[j]` and holds until the next one."""

    step_t: np.ndarray  # (G,) s
    step_h: np.ndarray  # (G,) s
    step_phase: np.ndarray  # (G,) int
    step_command: np.ndarray  # (G,) the command period each step lies in
    command_t: np.ndarray  # (N,) s
    command_phase: np.ndarray  # (N,) int
    command_period: np.ndarray  # (N,) s
    command_step: np.ndarray  # (N,) first step of each command
    end_s: float  # the cycle's end

    def stage_times(self) -> np.ndarray:
        """(G, 3): each step's start, midpoint and end (the RK4 stages' times: stages 1 and 2 share the middle)."""
        return self.step_t[:, None] + self.step_h[:, None] * np.array([0.0, 0.5, 1.0])

    @property
    def steps(self) -> int:
        return self.step_t.size

    @property
    def step(self) -> float:
        """The typical (median) step [s], the unit of a command delay."""
        return float(np.median(self.step_h))

    def phase_steps(self, phase: int) -> np.ndarray:
        return np.flatnonzero(self.step_phase == phase)


def execution_grid(gait: Gait, command_period_s: float, dt_s: float) -> Grid:
    """Whole command periods per phase, whole RK4 steps of at most `dt_s` per command period (module docstring)."""
    step_t, step_h, step_phase, step_command = [], [], [], []
    command_t, command_phase, command_period, command_step = [], [], [], []
    for phase in gait.phases:
        if command_period_s == 0:  # the ideal commander: a command per step
            commands = max(1, int(np.ceil(phase.duration_s / dt_s - 1e-9)))
        else:
            commands = max(1, int(round(phase.duration_s / command_period_s)))
        period = phase.duration_s / commands
        per_command = max(1, int(np.ceil(period / dt_s - 1e-9)))
        h = period / per_command
        for j in range(commands):
            start = phase.start_s + j * period
            command_t.append(start)
            command_phase.append(phase.index)
            command_period.append(period)
            command_step.append(len(step_t))
            step_t.extend(start + h * np.arange(per_command))
            step_h.extend([h] * per_command)
            step_phase.extend([phase.index] * per_command)
            step_command.extend([len(command_t) - 1] * per_command)
    return Grid(np.array(step_t), np.array(step_h), np.array(step_phase, dtype=int), np.array(step_command, dtype=int),
                np.array(command_t), np.array(command_phase, dtype=int), np.array(command_period),
                np.array(command_step, dtype=int), gait.cycle_s)
