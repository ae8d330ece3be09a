"""The loaded robot equals the table of docs/model.md, and a second URDF parser agrees with Pinocchio."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from tripod_opt.model.robot import load_robot

# docs/model.md "The paper's robot", typed in independently of the URDF.
A_SIDE = 0.12
M_TRUNK = 0.075
L1, M1 = 0.04, 0.002
L2, M2 = 0.06, 0.012
H = 0.05
HIP_RADIUS = A_SIDE / (2.0 * math.sqrt(3.0))
HIP_ANGLES_DEG = (30.0, 150.0, 270.0)
JOINT_ORDER = ("hip_1", "knee_1", "hip_2", "knee_2", "hip_3", "knee_3")
TOL = 1e-11  # the URDF stores the hip placements with 12–13 significant digits


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def urdf(robot):
    return yourdfpy.URDF.load(str(robot.urdf_path), build_scene_graph=False, load_meshes=False,
                              build_collision_scene_graph=False)


def test_dimensions_and_joint_order(robot):
    model = robot.model
    assert model.nq == 9 and model.nv == 9
    assert tuple(model.names[2:]) == JOINT_ORDER
    assert [model.joints[model.getJointId(n)].idx_q for n in JOINT_ORDER] == [3, 4, 5, 6, 7, 8]
    assert [model.joints[model.getJointId(n)].idx_v for n in JOINT_ORDER] == [3, 4, 5, 6, 7, 8]
    np.testing.assert_array_equal(model.gravity.linear, [0.0, -9.81, 0.0])
    np.testing.assert_array_equal(model.gravity.angular, [0.0, 0.0, 0.0])


def test_planar_base_moves_the_trunk_in_the_plane_z_h(robot):
    """q = (x_b, y_b, θ_b, …): the base joint is PX·PY·RZ at height h."""
    model, data = robot.model, robot.model.createData()
    q = np.zeros(9)
    q[:3] = (0.013, -0.027, 0.7)
    pin.forwardKinematics(model, data, q)
    trunk = data.oMi[1]
    np.testing.assert_allclose(trunk.translation, [0.013, -0.027, H], atol=1e-15)
    c, s = math.cos(0.7), math.sin(0.7)
    np.testing.assert_allclose(trunk.rotation, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)
    assert robot.body_height_m == pytest.approx(H, abs=1e-15)


def test_masses(robot):
    model = robot.model
    assert model.inertias[1].mass == pytest.approx(M_TRUNK, abs=1e-15)
    assert robot.trunk_mass_kg == pytest.approx(M_TRUNK, abs=1e-15)
    for i in (1, 2, 3):
        assert model.inertias[model.getJointId(f"hip_{i}")].mass == pytest.approx(M1, abs=1e-15)
        assert model.inertias[model.getJointId(f"knee_{i}")].mass == pytest.approx(M2, abs=1e-15)
    assert robot.total_mass_kg == pytest.approx(M_TRUNK + 3 * (M1 + M2), abs=1e-14)
    assert robot.weight_N == pytest.approx((M_TRUNK + 3 * (M1 + M2)) * 9.81, abs=1e-13)


def test_coms_and_inertias(robot):
    model = robot.model
    trunk = model.inertias[1]
    np.testing.assert_allclose(trunk.lever, np.zeros(3), atol=1e-15)
    assert trunk.inertia[2, 2] == pytest.approx(M_TRUNK * A_SIDE**2 / 12.0, rel=1e-12)
    for i in (1, 2, 3):
        for joint, mass, length in ((f"hip_{i}", M1, L1), (f"knee_{i}", M2, L2)):
            inertia = model.inertias[model.getJointId(joint)]
            np.testing.assert_allclose(inertia.lever, [length / 2.0, 0.0, 0.0], atol=1e-15)
            # about the COM: uniform slender rod along its x axis
            assert inertia.inertia[2, 2] == pytest.approx(mass * length**2 / 12.0, rel=1e-10)
            assert inertia.inertia[1, 1] == pytest.approx(mass * length**2 / 12.0, rel=1e-10)
            assert inertia.inertia[0, 0] == pytest.approx(0.0, abs=1e-15)
            off_diagonal = inertia.inertia - np.diag(np.diag(inertia.inertia))
            np.testing.assert_array_equal(off_diagonal, np.zeros((3, 3)))
    np.testing.assert_array_equal(model.armature, np.zeros(9))


def test_leg_geometry(robot):
    model = robot.model
    for i, (leg, angle_deg) in enumerate(zip(robot.legs, HIP_ANGLES_DEG), start=1):
        angle = math.radians(angle_deg)
        hip = model.jointPlacements[model.getJointId(f"hip_{i}")]
        np.testing.assert_allclose(hip.translation, [HIP_RADIUS * math.cos(angle), HIP_RADIUS * math.sin(angle), 0.0],
                                   atol=TOL)
        # the hip frame's x axis is the radial direction θ1ⁱ (hip angle zero = radial, docs/model.md)
        np.testing.assert_allclose(hip.rotation, pin.utils.rotate("z", angle), atol=TOL)
        knee = model.jointPlacements[model.getJointId(f"knee_{i}")]
        np.testing.assert_allclose(knee.translation, [L1, 0.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(knee.rotation, np.eye(3), atol=1e-15)
        foot = model.frames[robot.foot_frame_ids[i - 1]]
        assert foot.name == f"foot_{i}"
        assert foot.parentJoint == model.getJointId(f"knee_{i}")
        np.testing.assert_allclose(foot.placement.translation, [L2, 0.0, -H], atol=1e-15)
        assert leg.hip_radius_m == pytest.approx(HIP_RADIUS, abs=TOL)
        assert math.remainder(leg.hip_angle_rad - angle, 2 * math.pi) == pytest.approx(0.0, abs=TOL)
        assert (leg.thigh_m, leg.shank_m) == (pytest.approx(L1, abs=1e-15), pytest.approx(L2, abs=1e-15))
        assert (leg.thigh_mass_kg, leg.shank_mass_kg) == (pytest.approx(M1, abs=1e-15), pytest.approx(M2, abs=1e-15))
        assert leg.q_index == 3 + 2 * (i - 1)
    # r is the inradius of the trunk triangle: the hips sit at the edge midpoints,
    # so neighbouring hips are a/2 apart
    hips = [robot.legs[k].hip_xy_m for k in range(3)]
    for k in range(3):
        assert np.linalg.norm(hips[k] - hips[(k + 1) % 3]) == pytest.approx(A_SIDE / 2.0, abs=TOL)


def test_limits_present_on_every_revolute_joint(robot, urdf):
    revolute = [j for j in urdf.robot.joints if j.type == "revolute"]
    assert sorted(j.name for j in revolute) == sorted(JOINT_ORDER)
    for j in revolute:
        assert j.limit is not None, j.name
        assert j.limit.lower is not None and j.limit.upper is not None, j.name
        assert j.limit.lower < 0.0 < j.limit.upper, j.name
        assert j.limit.velocity is not None and j.limit.velocity > 0, j.name
        assert j.limit.effort is not None and j.limit.effort > 0, j.name
        np.testing.assert_array_equal(np.asarray(j.axis, float), [0.0, 0.0, 1.0])
    # the hip limit keeps the thigh outside the trunk (docs/model.md, Reachability)
    for k in range(3):
        assert robot.q_lower[2 * k] == pytest.approx(-math.pi / 2)
        assert robot.q_upper[2 * k] == pytest.approx(math.pi / 2)
    assert np.all(np.isfinite(robot.q_lower)) and np.all(np.isfinite(robot.q_upper))


def test_second_parser_agrees(robot, urdf):
    """yourdfpy reads the same masses, COMs, inertias, joint origins and limits as Pinocchio."""
    model = robot.model
    links = {link.name: link for link in urdf.robot.links}
    joints = {j.name: j for j in urdf.robot.joints}
    assert links["trunk"].inertial.mass == pytest.approx(model.inertias[1].mass, abs=1e-15)
    np.testing.assert_allclose(links["trunk"].inertial.inertia, model.inertias[1].inertia, atol=1e-15)
    for i in (1, 2, 3):
        for link_name, joint_name in ((f"thigh_{i}", f"hip_{i}"), (f"shank_{i}", f"knee_{i}")):
            jid = model.getJointId(joint_name)
            inertial = links[link_name].inertial
            assert inertial.mass == pytest.approx(model.inertias[jid].mass, abs=1e-15)
            np.testing.assert_allclose(inertial.origin[:3, 3], model.inertias[jid].lever, atol=1e-15)
            np.testing.assert_allclose(inertial.inertia, model.inertias[jid].inertia, atol=1e-15)
            joint = joints[joint_name]
            np.testing.assert_allclose(joint.origin, model.jointPlacements[jid].homogeneous, atol=1e-15)
            k = model.joints[jid].idx_q
            assert joint.limit.lower == pytest.approx(model.lowerPositionLimit[k], abs=1e-15)
            assert joint.limit.upper == pytest.approx(model.upperPositionLimit[k], abs=1e-15)
            assert joint.limit.velocity == pytest.approx(model.velocityLimit[k], abs=1e-15)
            assert joint.limit.effort == pytest.approx(model.effortLimit[k], abs=1e-15)
        pin_joint = joints[f"foot_{i}_pin"]
        assert pin_joint.type == "fixed"
        np.testing.assert_allclose(pin_joint.origin, model.frames[robot.foot_frame_ids[i - 1]].placement.homogeneous,
                                   atol=1e-15)
        # lengths from the second parser: knee offset L1, tip pin L2 along x and −h along z
        np.testing.assert_allclose(joints[f"knee_{i}"].origin[:3, 3], [L1, 0.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(pin_joint.origin[:3, 3], [L2, 0.0, -H], atol=1e-15)
    total = sum(link.inertial.mass for link in urdf.robot.links if link.inertial is not None)
    assert total == pytest.approx(robot.total_mass_kg, abs=1e-15)
