"""The paper's baseline gait (docs/model.md "Gait"), checked with Pinocchio forward kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tripod_opt.analysis.dynamics import foot_positions
from tripod_opt.config.sections import GaitConfig, PhaseConfig
from tripod_opt.model.kinematics import UnreachableError, inverse_kinematics
from tripod_opt.model.robot import joint_rows, load_robot
from tripod_opt.motion.baseline import baseline_trajectory, check_footholds, stance_ik
from tripod_opt.motion.gait import build_gait

ROBOT = load_robot()
BRANCH = (-1, 1, 1)
DY, T_CYCLE = 0.03, 6.0
GAIT = build_gait(GaitConfig())


@pytest.fixture(scope="module")
def traj():
    return baseline_trajectory(ROBOT, GAIT, BRANCH, dt_s=0.01)


def _feet(q):
    return foot_positions(ROBOT, ROBOT.model.createData(), q)


def test_sampling_and_labels(traj):
    assert traj.t.size == 601
    np.testing.assert_allclose(traj.t, np.arange(601) * 0.01, atol=1e-12)
    np.testing.assert_array_equal(traj.phase, GAIT.phase_index_at(traj.t))
    np.testing.assert_array_equal(traj.swing_leg, np.array([1, 2, 3])[traj.phase])
    assert traj.swing_leg[200] == 2 and traj.swing_leg[199] == 1  # right-continuous at the switch


def test_trunk_on_x0_at_constant_speed(traj):
    np.testing.assert_array_equal(traj.q[:, 0], 0.0)
    np.testing.assert_allclose(traj.q[:, 1], DY * traj.t / T_CYCLE, atol=1e-15)
    np.testing.assert_array_equal(traj.q[:, 2], 0.0)
    np.testing.assert_allclose(traj.v[:, :3], np.tile([0.0, DY / T_CYCLE, 0.0], (traj.t.size, 1)), atol=1e-15)
    np.testing.assert_array_equal(traj.a[:, :3], 0.0)


def test_stance_feet_do_not_slip(traj):
    model, data = ROBOT.model, ROBOT.model.createData()
    worst = 0.0
    for k in range(traj.t.size):
        feet = foot_positions(ROBOT, data, traj.q[k])
        for i in range(3):
            if traj.stance[k, i]:
                worst = max(worst, float(np.linalg.norm(feet[i] - traj.footholds[k, i])))
        # velocity and acceleration of the stance feet are zero too (Pinocchio frame kinematics)
        if k % 20 == 0:
            pin.forwardKinematics(model, data, traj.q[k], traj.v[k], traj.a[k])
            pin.updateFramePlacements(model, data)
            for i in np.flatnonzero(traj.stance[k]):
                fid = ROBOT.foot_frame_ids[i]
                vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
                acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
                np.testing.assert_allclose(vel, 0.0, atol=1e-12)
                np.testing.assert_allclose(acc, 0.0, atol=1e-10)
    assert worst <= 1e-9


def test_stance_footholds_are_the_paper_ones(traj):
    # leg 3 stands on its t = 0 foothold through phases 1 and 2
    np.testing.assert_allclose(traj.footholds[traj.phase == 0, 2], np.tile([0.01, -0.11], (200, 1)))
    np.testing.assert_allclose(traj.footholds[traj.phase == 2, 0], np.tile([0.09, 0.08], (201, 1)))


@pytest.mark.parametrize("phase", GAIT.phases, ids=lambda p: f"phase{p.index}")
def test_swing_foot_starts_and_ends_on_the_footholds(phase):
    i = phase.swing_leg - 1
    t = np.array([phase.start_s, phase.end_s - 1e-10])
    tr = baseline_trajectory(ROBOT, GAIT, BRANCH, t=t)
    assert np.all(tr.swing_leg == phase.swing_leg)
    np.testing.assert_allclose(_feet(tr.q[0])[i], phase.footholds_start_m[i], atol=1e-9)
    np.testing.assert_allclose(_feet(tr.q[1])[i], phase.footholds_end_m[i], atol=1e-9)
    # joint-space LSPB from rest to rest: the swing joints are at rest at both ends, so the swing
    # foot leaves and lands with the trunk's velocity (docs/model.md: kept on purpose)
    np.testing.assert_allclose(tr.v[:, joint_rows(i + 1)], 0.0, atol=1e-9)
    model, data = ROBOT.model, ROBOT.model.createData()
    for k in range(2):
        pin.forwardKinematics(model, data, tr.q[k], tr.v[k])
        pin.updateFramePlacements(model, data)
        vel = pin.getFrameVelocity(model, data, ROBOT.foot_frame_ids[i], pin.LOCAL_WORLD_ALIGNED).linear
        np.testing.assert_allclose(vel[:2], [0.0, DY / T_CYCLE], atol=1e-9)


@pytest.mark.parametrize("phase", GAIT.phases, ids=lambda p: f"phase{p.index}")
def test_observation_i_swing_accelerations(traj, phase):
    """Paper observation (i): swing-joint accelerations constant in the first and last quarter, zero between."""
    i = phase.swing_leg - 1
    cols = joint_rows(i + 1)
    T, tb = phase.duration_s, phase.duration_s / 4
    q0 = inverse_kinematics(ROBOT.legs[i], GAIT.paper_trunk(phase.start_s)[0], phase.footholds_start_m[i],
                            BRANCH[i], i + 1)
    qf = inverse_kinematics(ROBOT.legs[i], GAIT.paper_trunk(phase.end_s)[0], phase.footholds_end_m[i],
                            BRANCH[i], i + 1)
    blend = (qf - q0) / (tb * (T - tb))
    assert np.all(np.abs(blend) > 1e-3)  # a real motion
    tau = traj.t - phase.start_s
    rows = traj.phase == phase.index
    eps = 1e-9
    first = rows & (tau > eps) & (tau < tb - eps)
    middle = rows & (tau > tb + eps) & (tau < T - tb - eps)
    last = rows & (tau > T - tb + eps) & (tau < T - eps)
    assert first.sum() >= 45 and middle.sum() >= 95 and last.sum() >= 45
    np.testing.assert_allclose(traj.a[first][:, cols], np.tile(blend, (first.sum(), 1)), rtol=1e-12)
    np.testing.assert_array_equal(traj.a[middle][:, cols], 0.0)
    np.testing.assert_allclose(traj.a[last][:, cols], np.tile(-blend, (last.sum(), 1)), rtol=1e-12)
    # the phase starts at the lift-off solution
    np.testing.assert_allclose(traj.q[np.flatnonzero(rows)[0], cols], q0, atol=1e-15)


def _switches():
    out = []
    for p in GAIT.phases:
        out += [p.start_s, p.start_s + p.duration_s / 4, p.end_s - p.duration_s / 4, p.end_s]
    return np.array(out)


def test_rates_are_derivatives_away_from_switches(traj):
    h = 1e-5
    keep = np.min(np.abs(traj.t[:, None] - _switches()[None, :]), axis=1) > 3 * h
    t = traj.t[keep]
    plus = baseline_trajectory(ROBOT, GAIT, BRANCH, t=t + h)
    minus = baseline_trajectory(ROBOT, GAIT, BRANCH, t=t - h)
    v_fd = (plus.q - minus.q) / (2 * h)
    a_fd = (plus.v - minus.v) / (2 * h)
    np.testing.assert_allclose(traj.v[keep], v_fd, rtol=0, atol=1e-8)
    np.testing.assert_allclose(traj.a[keep], a_fd, rtol=0, atol=1e-6)
    assert np.max(np.abs(traj.v[keep, 3:])) > 0.05  # the legs really move


def test_joint_limits_and_branches(traj):
    assert np.all(traj.q[:, 3:] >= ROBOT.q_lower) and np.all(traj.q[:, 3:] <= ROBOT.q_upper)
    knees = traj.q[:, [4, 6, 8]]
    np.testing.assert_array_equal(np.sign(knees), np.tile(BRANCH, (traj.t.size, 1)))
    check_footholds(ROBOT, GAIT, BRANCH)  # the paper's footholds are reachable: no error


def test_cycle_is_periodic(traj):
    """End state = start state shifted by Δy in y (stance angles repeat, the last swing leg lands
    where its lift-off configuration is, relative to the trunk)."""
    np.testing.assert_allclose(traj.q[-1, 3:], traj.q[0, 3:], atol=1e-12)
    assert traj.q[-1, 1] - traj.q[0, 1] == pytest.approx(DY, abs=1e-15)


def test_stance_ik_matches_pinocchio_and_rejects_unreachable():
    pose = np.array([0.0, 0.0, 0.0])
    feet = np.array([[0.09, 0.05], [-0.09, 0.05], [0.01, -0.11]])
    q = np.concatenate([pose, stance_ik(ROBOT, pose, feet, BRANCH)])
    np.testing.assert_allclose(_feet(q), feet, atol=1e-12)
    bad = feet.copy()
    bad[1] = (-0.2, 0.05)
    with pytest.raises(UnreachableError, match="^leg 2:"):
        stance_ik(ROBOT, pose, bad, BRANCH)
    far = build_gait(GaitConfig(stride_m=0.2, phases=(PhaseConfig(1, 2.0), PhaseConfig(2, 2.0), PhaseConfig(3, 2.0))))
    with pytest.raises(UnreachableError, match="leg 1: foothold.*phase 0") as err:
        check_footholds(ROBOT, far, BRANCH)
    assert err.value.leg == 1  # `experiment.prepare` names the config entry of this leg
