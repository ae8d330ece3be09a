"""The paper's gait (DESIGN.md "Baseline"): straight trunk, exact stance IK, LSPB swing.

- trunk on x = x0 at constant speed Δy / T, no yaw;
- stance legs by the closed-form IK (paper eq. 1–3) at every sample, with
  rates from differentiating eq. (1), so stance feet never slip;
- swing leg by LSPB in joint space (Craig §7.3) between the IK solutions at
  lift-off and touch-down, blend = `blend_fraction` of the phase.

Kept on purpose, because it is the paper's scheme: with the trunk moving,
the swing foot leaves and lands with the trunk's velocity, and a leg's joint
velocities jump when it switches between swing and stance. At a switch the
samples take the new phase's (right-sided) values.
"""

from __future__ import annotations

import numpy as np

from tripod_opt.config import ConfigError
from tripod_opt.gait import Gait, Phase
from tripod_opt.kinematics import UnreachableError, check_joint_limits, inverse_kinematics, leg_rates
from tripod_opt.lspb import lspb
from tripod_opt.model import Robot
from tripod_opt.trajectory import Trajectory, phase_labels, sample_times


def stance_ik(robot: Robot, pose: np.ndarray, feet_m: np.ndarray, knee_branch: tuple[int, ...]) -> np.ndarray:
    """Joint angles (6,) putting all three feet on `feet_m` (3, 2) for trunk `pose`, within the URDF limits."""
    q = np.empty(6)
    for i, leg in enumerate(robot.legs):
        q_leg = inverse_kinematics(leg, pose, feet_m[i], knee_branch[i], leg_number=i + 1)
        check_joint_limits(robot, i, q_leg)
        q[2 * i : 2 * i + 2] = q_leg
    return q


def check_footholds(robot: Robot, gait: Gait, knee_branch: tuple[int, ...]) -> None:
    """Every foothold reachable at the start and end of every phase on the paper's trunk line.

    Raises ConfigError naming the `gait.footholds_m` entry of the leg that cannot reach.
    """
    for phase in gait.phases:
        for t, feet in ((phase.start_s, phase.footholds_start_m), (phase.end_s, phase.footholds_end_m)):
            try:
                stance_ik(robot, gait.paper_trunk(t)[0], feet, knee_branch)
            except UnreachableError as exc:
                raise ConfigError(f"gait.footholds_m[{exc.leg - 1}]",
                                  f"{exc}, with the trunk on the paper's line at t = {t:g} s (phase {phase.index})"
                                  ) from None


def _swing_sample(robot: Robot, gait: Gait, phase: Phase, t: float, knee_branch, blend_fraction: float):
    i = phase.swing_leg - 1
    leg = robot.legs[i]
    q0 = inverse_kinematics(leg, gait.paper_trunk(phase.start_s)[0], phase.footholds_start_m[i], knee_branch[i], i + 1)
    qf = inverse_kinematics(leg, gait.paper_trunk(phase.end_s)[0], phase.footholds_end_m[i], knee_branch[i], i + 1)
    return lspb(q0, qf, phase.duration_s, blend_fraction * phase.duration_s, t - phase.start_s)


def baseline_trajectory(
    robot: Robot, gait: Gait, knee_branch: tuple[int, ...], blend_fraction: float = 0.25, dt_s: float = 0.01,
    t: np.ndarray | None = None,
) -> Trajectory:
    """Sample the paper's gait at `t` (default: every `dt_s` over one cycle)."""
    t = sample_times(gait, dt_s) if t is None else np.asarray(t, dtype=float)
    phase_idx, swing, footholds = phase_labels(gait, t)
    q = np.zeros((t.size, 9))
    v = np.zeros_like(q)
    a = np.zeros_like(q)
    for k, tk in enumerate(t):
        phase = gait.phases[phase_idx[k]]
        pose, pose_d, pose_dd = gait.paper_trunk(tk)
        q[k, :3], v[k, :3], a[k, :3] = pose, pose_d, pose_dd
        for i, leg in enumerate(robot.legs):
            cols = slice(3 + 2 * i, 5 + 2 * i)
            if phase.swing_leg == i + 1:
                q[k, cols], v[k, cols], a[k, cols] = _swing_sample(robot, gait, phase, tk, knee_branch, blend_fraction)
            else:
                q[k, cols] = inverse_kinematics(leg, pose, phase.footholds_start_m[i], knee_branch[i], i + 1)
                rates = leg_rates(leg, pose, pose_d, pose_dd, q[k, cols])
                v[k, cols], a[k, cols] = rates.qd, rates.qdd
    return Trajectory(t=t, q=q, v=v, a=a, phase=phase_idx, swing_leg=swing, footholds=footholds)
