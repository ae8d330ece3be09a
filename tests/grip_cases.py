"""Shared cases of the grip tests (`tests/test_grip_*.py`): hand samples, the baseline gait, sampled schedules.

Conventions (those of `tripod_opt.analysis.grip`): wall z = 0, z out of the wall, gravity −y, bodies at
z = h, feet at z = 0. Per stance foot the wall's wrench is w = (f_n, f_tx, f_ty, m_x, m_y),
f_n > 0 pushing into the wall, pull = −f_n, pad load N = f_n + F_adh. Equilibrium:
Σ_feet (wall wrench about O) + (F, M_O) = 0, with (F, M_O) the gravito-inertial wrench.

The cases are built once per test process (`functools.cache`) and shared by the modules that use
them; no test changes them.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.grip.contact import (
    F_N,
    F_T,
    IN_PLANE,
    M_PAD,
    OUT_OF_PLANE,
    polygon_normals,
    wrench_balance_rows,
)
from tripod_opt.analysis.grip.gait import analyse_grip, in_plane_residual
from tripod_opt.analysis.grip.lp import LEXICOGRAPHIC_TOL, GripSample
from tripod_opt.analysis.grip.wrench import gravito_inertial_wrench
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.config.sections import Config, GaitConfig, PhaseConfig
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.baseline import baseline_trajectory, stance_ik
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import Trajectory

ROBOT = load_robot()
H = ROBOT.body_height_m
W = ROBOT.weight_N
BRANCH = (-1, 1, 1)
FACETS = 16
C16 = math.cos(math.pi / FACETS)
REL = 1e-11  # later LP stages may move by the earlier stages' slack, lp.LEXICOGRAPHIC_TOL = 1e-12 (relative)
# Each stage keeps the earlier optima only to LEXICOGRAPHIC_TOL (relative), and a stage's optimum moves with
# them by up to the number of feet (Σ tᵢ ≤ n F): two routes may differ by a few times n · LEXICOGRAPHIC_TOL.
STAGE_REL = 100 * LEXICOGRAPHIC_TOL
MODELS = {
    "default pad": GripConfig(),
    "small pad": GripConfig(radius_m=0.005),
    "large pad": GripConfig(radius_m=0.02),
    "rectangle": GripConfig(pad_shape="rectangle", half_sizes_m=(0.012, 0.006)),
    "high friction": GripConfig(friction_mu=3.0),
    "point feet": GripConfig().point_feet(),
}


# --- hand cases --------------------------------------------------------------------------------------------


def static_sample(feet, shear, com=(0.0, 0.0), weight=W, h=H) -> GripSample:
    """Hand sample of a robot at rest: F = (0, −W, 0), M_O = c × F, with shear that balances in the plane."""
    force = np.array([0.0, -weight, 0.0])
    moment = np.cross([com[0], com[1], h], force)
    sample = GripSample(np.array(feet, float), np.array(shear, float), force, moment)
    assert np.abs(in_plane_residual(sample)).max() < 1e-15, "hand case: the shear must balance the in-plane wrench"
    return sample


def balancing_com_x(feet, shear, weight=W) -> float:
    """x_c that balances the in-plane moment of a hand-made shear: Σ (x f_ty − y f_tx) = x_c W."""
    feet, shear = np.asarray(feet, float), np.asarray(shear, float)
    return float(np.sum(feet[:, 0] * shear[:, 1] - feet[:, 1] * shear[:, 0]) / weight)


def gauge(shear: np.ndarray, facets: int = FACETS) -> np.ndarray:
    """Polygon gauge of a shear: the least ρ with the shear inside the inscribed n-gon of radius ρ."""
    return np.max(np.asarray(shear) @ polygon_normals(facets).T, axis=-1) / math.cos(math.pi / facets)


def static_traj(feet, swing_leg: int, pose=(0.0, 0.0, 0.0)) -> Trajectory:
    """One sample of the URDF robot at rest with its feet on `feet` (stance IK of all three legs)."""
    pose = np.array(pose, float)
    q = np.concatenate([pose, stance_ik(ROBOT, pose, np.array(feet, float), BRANCH)])[None, :]
    zero = np.zeros_like(q)
    return Trajectory(t=np.zeros(1), q=q, v=zero, a=zero, phase=np.zeros(1, int), swing_leg=np.array([swing_leg]),
                      footholds=np.array(feet, float)[None])


# --- sampled gaits --------------------------------------------------------------------------------------------


@cache
def baseline():
    """The paper's baseline every 0.1 s: gait, trajectory and its in-plane torques and forces."""
    cfg = Config()
    gait = build_gait(cfg.gait)
    traj = baseline_trajectory(ROBOT, gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction, dt_s=0.1)
    return gait, traj, analyse_torques(ROBOT, traj)


@cache
def baseline_grip():
    """The grip of `baseline` with the default pad."""
    _gait, traj, torques = baseline()
    return analyse_grip(ROBOT, traj, torques.contact_forces, GripConfig())


def samples(traj) -> list[GripSample]:
    """The grip sample of every instant of a trajectory, with its planned in-plane forces as shear."""
    wrench = gravito_inertial_wrench(ROBOT, traj)
    lam = analyse_torques(ROBOT, traj).contact_forces
    out = []
    for k in range(traj.t.size):
        legs = np.flatnonzero(traj.stance[k])
        out.append(GripSample(wrench.feet_m[k, legs, :2], lam[k, legs], wrench.force_N[k], wrench.moment_Nm[k]))
    return out


@cache
def two_feet() -> list[GripSample]:
    """The paper's gait every 0.05 s: two stance feet throughout, all three support lines."""
    gait = build_gait(GaitConfig())
    return samples(baseline_trajectory(ROBOT, gait, BRANCH, 0.25, dt_s=0.05))


@cache
def with_transfers() -> list[GripSample]:
    """A schedule with transfer phases (three feet on the wall), every 0.1 s."""
    gait = build_gait(GaitConfig(phases=(PhaseConfig(0, 0.5), PhaseConfig(1, 1.5), PhaseConfig(0, 0.5),
                                         PhaseConfig(2, 1.5), PhaseConfig(0, 0.5), PhaseConfig(3, 1.5))))
    return samples(baseline_trajectory(ROBOT, gait, BRANCH, 0.25, dt_s=0.1))


# --- comparing routes -----------------------------------------------------------------------------------------


def stage_values(dist) -> np.ndarray:
    """The four objectives of `least_adhesion` at a distribution: F*, Σ needs, Σ pulls, Σ |m|."""
    w = dist.wrench
    return np.array([dist.adhesion_N, dist.foot_adhesion_N.sum(), np.maximum(0.0, -w[:, F_N]).sum(),
                     np.abs(w[:, M_PAD]).sum()])


def assert_same_optima(fast, reference, stages: int = 4) -> None:
    for k, (got, ref) in enumerate(zip(fast, reference)):
        if math.isinf(ref.adhesion_N):
            assert math.isinf(got.adhesion_N), k
            assert np.all(np.isnan(got.wrench)), k
            continue
        np.testing.assert_allclose(stage_values(got)[:stages], stage_values(ref)[:stages], rtol=STAGE_REL,
                                   atol=1e-13, err_msg=f"sample {k}")


def assert_admissible(samples, dists, rows, free_shear: bool = False) -> None:
    """At its own F* every foot wrench satisfies the rows, the balance holds and the shear is the planned one."""
    for k, (sample, dist) in enumerate(zip(samples, dists)):
        if math.isinf(dist.adhesion_N):
            continue
        assert rows.slack(dist.wrench, dist.adhesion_N * (1 + STAGE_REL) + 1e-13).min() >= 0, k
        balanced = list(OUT_OF_PLANE + IN_PLANE) if free_shear else list(OUT_OF_PLANE)
        total = wrench_balance_rows(sample.feet_m) @ dist.wrench.ravel()
        total += np.concatenate([sample.force_N, sample.moment_Nm])
        assert np.abs(total[balanced]).max() < 1e-13, k
        if not free_shear:
            np.testing.assert_array_equal(dist.wrench[:, F_T], sample.shear_N)
