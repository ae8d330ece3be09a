"""Closed-form kinematics (paper eq. 1–3) against itself, finite differences and Pinocchio."""

from __future__ import annotations

import math
import re

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tripod_opt.model.kinematics import (
    UnreachableError,
    check_joint_limits,
    foot_position,
    foot_rates,
    hip_position,
    inverse_kinematics,
    leg_rates,
    reach_bounds_m,
)
from tripod_opt.model.robot import load_robot

ROBOT = load_robot()
SETTINGS = settings(max_examples=60, deadline=None)

coord = st.floats(-0.2, 0.2, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
rate = st.floats(-3.0, 3.0, allow_nan=False)
poses = st.tuples(coord, coord, angle).map(np.array)
rates3 = st.tuples(rate, rate, rate).map(np.array)
legs = st.integers(0, 2)


def _state(pose, q_legs):
    q = np.zeros(9)
    q[:3] = pose
    q[3:] = q_legs
    return q


@SETTINGS
@given(pose=poses, leg=legs, frac=st.floats(1e-6, 1.0 - 1e-6), direction=angle, branch=st.sampled_from([-1, 1]))
def test_fk_of_ik_is_identity_over_the_workspace(pose, leg, frac, direction, branch):
    geometry = ROBOT.legs[leg]
    inner, outer = reach_bounds_m(geometry)
    assert (inner, outer) == (pytest.approx(0.02, abs=1e-15), pytest.approx(0.10, abs=1e-15))
    radius = inner + frac * (outer - inner)
    target = hip_position(geometry, pose) + radius * np.array([math.cos(direction), math.sin(direction)])
    q_leg = inverse_kinematics(geometry, pose, target, branch, leg_number=leg + 1)
    np.testing.assert_allclose(foot_position(geometry, pose, q_leg), target, atol=1e-12)
    assert np.sign(q_leg[1]) == branch
    assert -math.pi <= q_leg[0] <= math.pi


@SETTINGS
@given(pose=poses, q_legs=st.lists(st.floats(-2.8, 2.8), min_size=6, max_size=6).map(np.array))
def test_closed_form_fk_equals_pinocchio_foot_frames(pose, q_legs):
    model = ROBOT.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, _state(pose, q_legs))
    for i, leg in enumerate(ROBOT.legs):
        placement = data.oMf[ROBOT.foot_frame_ids[i]]
        np.testing.assert_allclose(placement.translation[:2], foot_position(leg, pose, q_legs[2 * i : 2 * i + 2]),
                                   atol=1e-12)
        assert placement.translation[2] == pytest.approx(0.0, abs=1e-15)  # the foot touches the wall z = 0


def test_fk_by_hand_at_a_known_pose():
    """Leg 1 straight out along its radial direction, trunk at the origin: foot at (r + L1 + L2)·u(30°)."""
    leg = ROBOT.legs[0]
    foot = foot_position(leg, np.zeros(3), np.zeros(2))
    reach = 0.12 / (2 * math.sqrt(3)) + 0.10
    np.testing.assert_allclose(foot, reach * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)]), atol=1e-12)
    # knee at +90°: the shank turns counter-clockwise
    foot = foot_position(leg, np.zeros(3), np.array([0.0, math.pi / 2]))
    knee = (0.12 / (2 * math.sqrt(3)) + 0.04) * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    np.testing.assert_allclose(foot, knee + 0.06 * np.array([-math.sin(math.pi / 6), math.cos(math.pi / 6)]),
                               atol=1e-12)


@pytest.mark.parametrize("leg", [0, 1, 2])
@pytest.mark.parametrize("radius", [0.105, 0.015])
def test_unreachable_point_names_leg_and_distance(leg, radius):
    pose = np.array([0.01, -0.02, 0.3])
    geometry = ROBOT.legs[leg]
    target = hip_position(geometry, pose) + radius * np.array([0.6, 0.8])
    with pytest.raises(UnreachableError) as err:
        inverse_kinematics(geometry, pose, target, 1, leg_number=leg + 1)
    message = str(err.value)
    assert message.startswith(f"leg {leg + 1}:")
    distances = [float(x) for x in re.findall(r"([0-9]+\.[0-9]+) mm", message)]
    assert distances[0] == pytest.approx(radius * 1e3, abs=0.01)
    assert "100.00" in message and "20.00" in message  # the annulus bounds, mm


def test_annulus_boundary_is_reachable():
    pose = np.zeros(3)
    leg = ROBOT.legs[2]
    for radius in (0.10, 0.02):
        target = hip_position(leg, pose) + radius * np.array([0.0, -1.0])
        q_leg = inverse_kinematics(leg, pose, target, 1, 3)
        np.testing.assert_allclose(foot_position(leg, pose, q_leg), target, atol=1e-12)


@pytest.mark.parametrize("leg,joint,value,name", [(0, 0, 1.7, "hip"), (1, 1, -3.0, "knee"), (2, 0, -1.6, "hip"),
                                                  (2, 1, 2.95, "knee")])
def test_check_joint_limits_names_the_joint(leg, joint, value, name):
    q_leg = np.array([0.1, 0.5])
    check_joint_limits(ROBOT, leg, q_leg)  # inside: no error
    q_leg[joint] = value
    with pytest.raises(UnreachableError, match=rf"^leg {leg + 1}: {name} angle {math.degrees(value):.1f} deg"):
        check_joint_limits(ROBOT, leg, q_leg)


def _reachable_leg_state(pose, leg, frac, direction, branch):
    geometry = ROBOT.legs[leg]
    inner, outer = reach_bounds_m(geometry)
    radius = inner + (0.05 + 0.9 * frac) * (outer - inner)  # away from the singular boundary
    target = hip_position(geometry, pose) + radius * np.array([math.cos(direction), math.sin(direction)])
    return geometry, inverse_kinematics(geometry, pose, target, branch, leg + 1)


@SETTINGS
@given(pose=poses, pose_d=rates3, pose_dd=rates3, leg=legs, frac=st.floats(0, 1), direction=angle,
       branch=st.sampled_from([-1, 1]), foot_d=st.tuples(rate, rate).map(lambda x: 0.05 * np.array(x)),
       foot_dd=st.tuples(rate, rate).map(lambda x: 0.2 * np.array(x)), stance=st.booleans())
def test_leg_rates_invert_foot_rates_and_match_pinocchio(pose, pose_d, pose_dd, leg, frac, direction, branch,
                                                          foot_d, foot_dd, stance):
    pose_d = pose_d * np.array([0.05, 0.05, 1.0])
    pose_dd = pose_dd * np.array([0.2, 0.2, 1.0])
    geometry, q_leg = _reachable_leg_state(pose, leg, frac, direction, branch)
    if stance:
        rates = leg_rates(geometry, pose, pose_d, pose_dd, q_leg)
        foot_d = foot_dd = np.zeros(2)
    else:
        rates = leg_rates(geometry, pose, pose_d, pose_dd, q_leg, foot_d, foot_dd)
    vel, acc = foot_rates(geometry, pose, pose_d, pose_dd, q_leg, rates.qd, rates.qdd)
    np.testing.assert_allclose(vel, foot_d, atol=1e-10)
    np.testing.assert_allclose(acc, foot_dd, atol=1e-9)

    # Pinocchio: the foot frame's world-aligned velocity and classical acceleration
    model = ROBOT.model
    data = model.createData()
    q, v, a = np.zeros(9), np.zeros(9), np.zeros(9)
    q[:3], v[:3], a[:3] = pose, pose_d, pose_dd
    cols = slice(3 + 2 * leg, 5 + 2 * leg)
    q[cols], v[cols], a[cols] = q_leg, rates.qd, rates.qdd
    pin.forwardKinematics(model, data, q, v, a)
    pin.updateFramePlacements(model, data)
    fid = ROBOT.foot_frame_ids[leg]
    frame_v = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    frame_a = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(frame_v.linear, [*foot_d, 0.0], atol=1e-10)
    np.testing.assert_allclose(frame_a.linear, [*foot_dd, 0.0], atol=1e-9)


@SETTINGS
@given(pose=poses, pose_d=rates3, pose_dd=rates3, q_leg=st.tuples(angle, angle).map(np.array),
       q_d=st.tuples(rate, rate).map(np.array), q_dd=st.tuples(rate, rate).map(np.array), leg=legs)
def test_foot_rates_match_finite_differences(pose, pose_d, pose_dd, q_leg, q_d, q_dd, leg):
    """Along pose(t) = p + ṗ t + ½ p̈ t², q(t) likewise, the foot's 1st/2nd central differences."""
    geometry = ROBOT.legs[leg]

    def foot(t):
        return foot_position(geometry, pose + pose_d * t + 0.5 * pose_dd * t**2, q_leg + q_d * t + 0.5 * q_dd * t**2)

    # fourth-order central differences: the second-order ones miss by h² x‴/6 ≈ 2e-8 m/s at the fastest rates drawn
    h = 1e-4
    vel_fd = (8 * (foot(h) - foot(-h)) - (foot(2 * h) - foot(-2 * h))) / (12 * h)
    acc_fd = (16 * (foot(h) + foot(-h)) - (foot(2 * h) + foot(-2 * h)) - 30 * foot(0.0)) / (12 * h**2)
    vel, acc = foot_rates(geometry, pose, pose_d, pose_dd, q_leg, q_d, q_dd)
    np.testing.assert_allclose(vel, vel_fd, atol=1e-8)
    np.testing.assert_allclose(acc, acc_fd, atol=2e-5)


@SETTINGS
@given(pose=poses, pose_d=rates3, pose_dd=rates3, leg=legs, frac=st.floats(0, 1), direction=angle,
       branch=st.sampled_from([-1, 1]))
def test_stance_leg_rates_match_finite_differences_of_ik(pose, pose_d, pose_dd, leg, frac, direction, branch):
    """Foot fixed, trunk moving: d/dt and d²/dt² of IK(pose(t), foot) equal leg_rates."""
    pose_d = pose_d * np.array([0.05, 0.05, 1.0])
    geometry, q_leg = _reachable_leg_state(pose, leg, frac, direction, branch)
    target = foot_position(geometry, pose, q_leg)

    def ik(t):
        return inverse_kinematics(geometry, pose + pose_d * t + 0.5 * pose_dd * t**2, target, branch, leg + 1)

    h = 1e-4
    qm, q0, qp = ik(-h), ik(0.0), ik(h)
    unwrap = lambda x: np.arctan2(np.sin(x), np.cos(x))  # noqa: E731
    qd_fd = unwrap(qp - qm) / (2 * h)
    qdd_fd = (unwrap(qp - q0) - unwrap(q0 - qm)) / h**2
    rates = leg_rates(geometry, pose, pose_d, pose_dd, q_leg)
    np.testing.assert_allclose(rates.qd, qd_fd, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(rates.qdd, qdd_fd, rtol=1e-3, atol=2e-3)
