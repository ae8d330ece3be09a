"""The paper's gait (docs/model.md "Gait"): straight trunk, exact stance IK, LSPB swing.

- trunk on x = x0 at constant speed Δy / T, no yaw;
- stance legs by the closed-form IK (paper eq. 1–3) at every sample, with
  rates from differentiating eq. (1) (`assembly.assemble_phase`), so stance
  feet never slip;
- swing leg by LSPB in joint space (Craig §7.3) between the IK solutions at
  lift-off and touch-down, blend = `blend_fraction` of the phase.

Kept on purpose, because it is the paper's scheme: with the trunk moving,
the swing foot leaves and lands with the trunk's velocity, and a leg's joint
velocities jump when it switches between swing and stance. At a switch the
samples take the new phase's (right-sided) values.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tripod_opt.config.errors import fixed
from tripod_opt.model.kinematics import (
    UnreachableError,
    check_joint_limits,
    hip_to_foot_core,
    inverse_kinematics,
    reach_bounds_m,
)
from tripod_opt.model.robot import Robot, joint_cols
from tripod_opt.motion.assembly import assemble_phase, stack_rows
from tripod_opt.motion.gait import Gait, Phase
from tripod_opt.motion.lspb import lspb
from tripod_opt.motion.trajectory import Trajectory, phase_labels, sample_times


def stance_ik(robot: Robot, pose: np.ndarray, feet_m: np.ndarray, knee_branch: Sequence[int]) -> np.ndarray:
    """Joint angles (6,) putting all three feet on `feet_m` (3, 2) for trunk `pose`, within the URDF limits."""
    q = np.empty(6)
    for i, leg in enumerate(robot.legs):
        q_leg = inverse_kinematics(leg, pose, feet_m[i], knee_branch[i], leg_number=i + 1)
        check_joint_limits(robot, i, q_leg)
        q[joint_cols(i + 1)] = q_leg
    return q


def check_footholds(robot: Robot, gait: Gait, knee_branch: Sequence[int]) -> None:
    """Every foothold reachable at the start and end of every phase on the paper's trunk line.

    Raises UnreachableError (its `leg` names the leg) with the time and phase in the message.
    """
    for phase in gait.phases:
        for t, feet in ((phase.start_s, phase.footholds_start_m), (phase.end_s, phase.footholds_end_m)):
            try:
                stance_ik(robot, gait.paper_trunk(t)[0], feet, knee_branch)
            except UnreachableError as exc:
                where = f"with the trunk on the paper's line at t = {t:g} s (phase {phase.index})"
                raise UnreachableError(f"{exc}, {where}", leg=exc.leg, time_s=t) from None


def _swing(robot: Robot, trunk, phase: Phase, t: np.ndarray, knee_branch: Sequence[int],
           blend_fraction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LSPB of the swing leg's (hip, knee) between its IK at lift-off and at touch-down: three (K, 2) arrays."""
    i = phase.swing_leg - 1
    leg = robot.legs[i]
    ends = trunk(np.array([phase.start_s, phase.end_s]))[0]
    q0 = inverse_kinematics(leg, ends[0], phase.footholds_start_m[i], knee_branch[i], i + 1)
    qf = inverse_kinematics(leg, ends[1], phase.footholds_end_m[i], knee_branch[i], i + 1)
    return lspb(q0, qf, phase.duration_s, blend_fraction * phase.duration_s, t - phase.start_s)


def baseline_trajectory(
    robot: Robot, gait: Gait, knee_branch: Sequence[int], blend_fraction: float = 0.25, dt_s: float = 0.01,
    t: np.ndarray | None = None, trunk=None, check: bool = True,
) -> Trajectory:
    """Sample the paper's gait at `t` (default: every `dt_s` over one cycle). `trunk` (t ↦ (K, 3) pose, rate and
    acceleration) replaces the paper's line: the same scheme along another trunk path (`reachable.trunk_path`);
    `check` = False returns it even where a stance foot leaves its annulus (a start, not a gait)."""
    t = sample_times(gait, dt_s) if t is None else np.asarray(t, dtype=float)
    trunk = trunk or gait.paper_trunk_path
    phase_idx, swing_leg, footholds = phase_labels(gait, t)
    pose, rate, acc = trunk(t)
    q, v, a = (np.zeros((t.size, 9)) for _ in range(3))
    for phase in gait.phases:
        rows = np.flatnonzero(phase_idx == phase.index)
        if rows.size == 0:
            continue
        swing = None
        if phase.is_swing:
            swing = tuple(tuple(part.T) for part in _swing(robot, trunk, phase, t[rows], knee_branch, blend_fraction))
        parts = assemble_phase(robot, phase, knee_branch, (pose[rows].T, rate[rows].T, acc[rows].T), swing)
        for out, part in zip((q, v, a), parts):
            out[rows] = stack_rows(part, rows.size)
    traj = Trajectory(t=t, q=q, v=v, a=a, phase=phase_idx, swing_leg=swing_leg, footholds=footholds)
    if check:
        _check_reach(robot, traj)
    return traj


def _check_reach(robot: Robot, traj: Trajectory) -> None:
    """Raise UnreachableError if a stance foot is outside its leg's annulus at some sample (the IK clamps there)."""
    for i, leg in enumerate(robot.legs):
        rows = np.flatnonzero(traj.stance[:, i])
        pose = tuple(traj.q[rows, :3].T)
        dx, dy = hip_to_foot_core(leg, pose, tuple(traj.footholds[rows, i].T))
        dist = np.hypot(dx, dy)
        inner, outer = reach_bounds_m(leg)
        bad = np.flatnonzero((dist < inner) | (dist > outer))
        if bad.size:
            k = rows[bad[0]]
            foot = traj.footholds[k, i]
            raise UnreachableError(
                f"leg {i + 1}: foothold ({fixed(foot[0], 4)}, {fixed(foot[1], 4)}) m is {fixed(dist[bad[0]] * 1e3, 2)}"
                f" mm from the hip at t = {traj.t[k]:g} s, outside the reachable annulus [{inner * 1e3:.2f},"
                f" {outer * 1e3:.2f}] mm",
                leg=i + 1)
