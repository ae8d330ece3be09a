"""Grip analysis of one gait: the per-sample LPs against the fast routes (analysis/grip/).

Run: `.venv/bin/python benchmarks/grip.py`.

Prints seconds per gait for `analyse_grip` on the paper's gait (601 samples, two stance feet
throughout: closed form) and on the headline schedule with transfer phases (three feet on the
wall: the stacked LP), against `least_adhesion` sample by sample, and the largest difference
of the least adhesion between the routes.
"""

from __future__ import annotations

import time

import numpy as np

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.grip.contact import contact_rows
from tripod_opt.analysis.grip.gait import analyse_grip
from tripod_opt.analysis.grip.lp import GripSample, least_adhesion
from tripod_opt.config.sections import Config, GaitConfig, PhaseConfig
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.testing import transfer_schedule


def main() -> None:
    cfg, robot = Config(), load_robot()
    headline = tuple(PhaseConfig(p["swing_leg"], p["duration_s"]) for p in transfer_schedule())
    for name, phases in (("paper's gait", cfg.gait.phases), ("transfer phases", headline)):
        gait = build_gait(GaitConfig(phases=phases))
        traj = baseline_trajectory(robot, gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction, cfg.output.dt_s)
        lam = analyse_torques(robot, traj).contact_forces
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            grip = analyse_grip(robot, traj, lam, cfg.grip)
            best = min(best, time.perf_counter() - start)
        rows = contact_rows(cfg.grip)
        start = time.perf_counter()
        reference = []
        for k in range(traj.t.size):
            legs = np.flatnonzero(traj.stance[k])
            sample_k = grip_sample(grip, traj, lam, k, legs)
            reference.append(least_adhesion(sample_k, rows).adhesion_N)
        per_sample = time.perf_counter() - start
        diff = np.max(np.abs(grip.least_adhesion_N - np.array(reference)))
        three = int(traj.stance.all(axis=1).sum())
        print(f"{name}: {traj.t.size} samples ({three} on three feet): analyse_grip {best:.3f} s "
              f"(pad and point feet); per-sample LPs, pad only {per_sample:.2f} s; max |ΔF*| {diff:.1e} N")


def grip_sample(grip, traj, lam, k, legs):
    return GripSample(grip.wrench.feet_m[k, legs, :2], lam[k, legs], grip.wrench.force_N[k], grip.wrench.moment_Nm[k])


if __name__ == "__main__":
    main()
