"""Closed-form kinematics (paper eq. 1–3) against itself, finite differences and Pinocchio."""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tripod_opt.model.kinematics import (
    KNEE_GUARD,
    UnreachableError,
    check_joint_limits,
    foot_position,
    foot_rates,
    guarded_cosine,
    hip_position,
    ik_core,
    inverse_kinematics,
    leg_rates,
    rates_core,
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
@example(pose=np.array([0.0, 0.0, 3.0]), pose_d=np.array([1.0, -2.5, 1.0]), pose_dd=np.array([3.0, 3.0, 0.0]), leg=0,
         frac=0.0, direction=0.0, branch=1)  # where second-order differences missed (below)
def test_stance_leg_rates_match_finite_differences_of_ik(pose, pose_d, pose_dd, leg, frac, direction, branch):
    """Foot fixed, trunk moving: d/dt and d²/dt² of IK(pose(t), foot) equal leg_rates."""
    pose_d = pose_d * np.array([0.05, 0.05, 1.0])
    geometry, q_leg = _reachable_leg_state(pose, leg, frac, direction, branch)
    target = foot_position(geometry, pose, q_leg)

    def ik(t):
        return inverse_kinematics(geometry, pose + pose_d * t + 0.5 * pose_dd * t**2, target, branch, leg + 1)

    # fourth-order central differences, as for the foot above: the second-order ones missed θ̇ by h² θ‴/6 =
    # 1.5e-5 rad/s (against the 1e-5 tolerance) near the inner reach boundary at a 1 rad/s yaw rate (the
    # @example, drawn once by hypothesis); there these miss by 2e-10 rad/s and 1.3e-7 rad/s²
    h = 1e-4
    q0, (qm, qp), (q2m, q2p) = ik(0.0), (ik(-h), ik(h)), (ik(-2 * h), ik(2 * h))
    unwrap = lambda x: np.arctan2(np.sin(x), np.cos(x))  # noqa: E731
    qd_fd = (8 * unwrap(qp - qm) - unwrap(q2p - q2m)) / (12 * h)
    qdd_fd = (16 * (unwrap(qp - q0) - unwrap(q0 - qm)) - (unwrap(q2p - q0) - unwrap(q0 - q2m))) / (12 * h**2)
    rates = leg_rates(geometry, pose, pose_d, pose_dd, q_leg)
    np.testing.assert_allclose(rates.qd, qd_fd, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(rates.qdd, qdd_fd, rtol=1e-3, atol=2e-3)


# --- the symbolic IK the optimiser evaluates (CasADi), on and off the reachable set ---------------------------

def _symbolic_ik(leg: int, branch: int) -> ca.Function:
    """(pose, foot) ↦ (θ2, θ3, θ̇2, θ̇3, θ̈2, θ̈3) of a stance leg as the OCP builds it, with its Jacobian and the
    Hessian of the sum of its outputs (what the lifted route's A_z and curvature differentiate)."""
    geometry = ROBOT.legs[leg]
    x = ca.SX.sym("x", 11)  # pose, pose rate, pose acceleration, foot
    pose, pose_d, pose_dd = (tuple(ca.vertsplit(x[k:k + 3])) for k in (0, 3, 6))
    q2, q3 = ik_core(geometry, pose, (x[9], x[10]), branch)
    out = ca.vertcat(q2, q3, *rates_core(geometry, pose, pose_d, pose_dd, q2, q3))
    return ca.Function("ik", [x], [out, ca.jacobian(out, x), ca.hessian(ca.sum1(out), x)[0]])


@SETTINGS
@given(pose=poses, leg=legs, frac=st.floats(1e-3, 1.0 - 1e-3), direction=angle, branch=st.sampled_from([-1, 1]))
def test_symbolic_ik_equals_the_numeric_one_inside_the_annulus(pose, leg, frac, direction, branch):
    """θ2 wrapped to (−π, π] by both: the old symbolic form returned θ2 − 2π where the hip-to-foot direction
    had crossed ±π in the world frame, a jump of a stance leg's joint angle under a small trunk yaw."""
    geometry = ROBOT.legs[leg]
    inner, outer = reach_bounds_m(geometry)
    target = hip_position(geometry, pose) + (inner + frac * (outer - inner)) * np.array(
        [math.cos(direction), math.sin(direction)])
    x = np.concatenate([pose, np.zeros(6), target])
    symbolic = np.array(_symbolic_ik(leg, branch)(x)[0]).ravel()
    np.testing.assert_allclose(symbolic[:2], inverse_kinematics(geometry, pose, target, branch, leg + 1),
                               rtol=0, atol=1e-12)


def test_a_stance_hip_angle_is_continuous_when_the_foot_direction_crosses_pi():
    """Leg 2's foot due west of its hip, the trunk yawing through that direction: θ2 moves smoothly."""
    geometry = ROBOT.legs[1]
    fn = _symbolic_ik(1, 1)
    target = hip_position(geometry, np.zeros(3)) + np.array([-0.07, 0.0])
    yaws = np.linspace(-0.02, 0.02, 9)
    directions, angles = [], []
    for yaw in yaws:
        pose = np.array([0.0, 0.0, yaw])
        rel = target - hip_position(geometry, pose)
        directions.append(math.atan2(rel[1], rel[0]))
        angles.append(float(fn(np.concatenate([pose, np.zeros(6), target]))[0][0]))
    assert min(directions) < -3.0 and max(directions) > 3.0  # the world direction does wrap
    assert np.max(np.abs(np.diff(angles))) < 0.05  # yaw steps of 0.005 rad; a wrap would be 2π


@pytest.mark.parametrize("leg", [0, 1, 2])
@pytest.mark.parametrize("radius", [0.0, 0.005, 0.0199, 0.1001, 0.13, 1.0])
@pytest.mark.parametrize("branch", [-1, 1])
def test_symbolic_ik_is_finite_with_finite_derivatives_off_the_annulus(leg, radius, branch):
    """What an IPOPT iterate off the feasible set reaches (the old code: NaN from √(1 − cos²θ3) and ÷ sin θ3).
    Radius 0 is the foot on the hip itself (its direction is then undefined, but nothing may be NaN)."""
    geometry = ROBOT.legs[leg]
    pose = np.array([0.01, -0.02, 0.3])
    target = hip_position(geometry, pose) + radius * np.array([0.6, -0.8])
    x = np.concatenate([pose, [0.01, -0.02, 0.3], [0.1, 0.2, -1.0], target])
    for part in _symbolic_ik(leg, branch)(x):
        assert np.all(np.isfinite(np.array(part))), part


def test_guarded_cosine_is_the_identity_inside_and_a_c2_saturation_outside():
    c = ca.SX.sym("c")
    g = guarded_cosine(c)
    fn = ca.Function("g", [c], [g, ca.jacobian(g, c), ca.hessian(g, c)[0]])
    knee = 1.0 - 2.0 * KNEE_GUARD
    inside = np.linspace(-knee, knee, 101)
    np.testing.assert_array_equal(np.array(fn(inside.reshape(1, -1))[0]).ravel(), inside)
    for sign in (-1.0, 1.0):
        below, above = (np.array([float(v) for v in fn(sign * (knee + d))]) for d in (-1e-12, 1e-12))
        np.testing.assert_allclose(above[:2], below[:2], atol=1e-9)  # value and slope continuous
        assert abs(above[2] - below[2]) < 1.0  # curvature continuous (a C¹ blend would jump by ~1/ε = 1e5)
    outside = np.linspace(knee, 50.0, 2001)
    values, slopes = (np.array(v).ravel() for v in fn(outside.reshape(1, -1))[:2])
    assert np.all(np.diff(values) >= 0) and np.all(slopes > 0) and values[-1] < 1.0 - KNEE_GUARD
    np.testing.assert_allclose(-np.array(fn(-outside.reshape(1, -1))[0]).ravel(), values, rtol=0, atol=1e-15)
