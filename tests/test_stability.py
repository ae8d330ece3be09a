"""ZMP on the support line (docs/model.md) against hand cases, symmetry and the classical ZMP formula.

Classical ZMP on a horizontal support line y = y0, derived from the moment balance about the
point P = (x, y0): the rate of angular momentum about the fixed point P equals the moment of the
external forces (contacts and gravity), so with g_vec = (0, −g), z out of the wall and
u × w = u_x w_y − u_y w_x,

    Σ_c (p_c − P) × λ_c = Σ_i m_i (c_i − P) × (c̈_i − g_vec) + Σ_i I_i θ̈_i.

The ZMP is the P at which the contact moment vanishes; (c_i − P) × (ẍ_i, ÿ_i + g) =
(x_i − x)(ÿ_i + g) − (y_i − y0) ẍ_i, hence

    x_ZMP = { Σ m_i [(ÿ_i + g) x_i − ẍ_i (y_i − y0)] + Σ I_i θ̈_i } / Σ m_i (ÿ_i + g).

The rotational term enters with a *plus* sign in this right-handed (x right, y up, z out of the
wall) frame. Vukobratović's sagittal-plane form has −Σ I θ̈_y only because there the plane is
x–z and the rotation axis y gives (r × F)_y = z F_x − x F_z, the opposite orientation.
`test_rotational_term_sign` shows the minus sign is measurably wrong here.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tripod_opt.analysis.dynamics import analyse_torques, foot_jacobians, foot_positions, resolve_contact_forces
from tripod_opt.analysis.stability import trajectory_zmp, zmp_on_support_line
from tripod_opt.config.sections import GaitConfig
from tripod_opt.model.kinematics import UnreachableError, inverse_kinematics, leg_rates
from tripod_opt.model.robot import joint_rows, load_robot
from tripod_opt.motion.baseline import baseline_trajectory, stance_ik
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import Trajectory

ROBOT = load_robot()
G = 9.81
BRANCH = (-1, 1, 1)
SETTINGS = settings(max_examples=40, deadline=None)


def _com_model():
    """A copy of the model with one frame at each body's centre of mass."""
    model = pin.Model(ROBOT.model)
    ids = []
    for j in range(1, model.njoints):
        placement = pin.SE3(np.eye(3), model.inertias[j].lever.copy())
        ids.append(model.addFrame(pin.Frame(f"com_{j}", j, 0, placement, pin.FrameType.OP_FRAME), False))
    return model, ids


COM_MODEL, COM_FRAMES = _com_model()


def classical_x_zmp(q, v, a, y0, rotational_sign=1.0):
    model, data = COM_MODEL, COM_MODEL.createData()
    pin.forwardKinematics(model, data, q, v, a)
    pin.updateFramePlacements(model, data)
    num = den = 0.0
    for j, fid in zip(range(1, model.njoints), COM_FRAMES):
        m = model.inertias[j].mass
        x, y = data.oMf[fid].translation[:2]
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        xdd, ydd = acc.linear[:2]
        theta_dd = acc.angular[2]
        izz = model.inertias[j].inertia[2, 2]
        num += m * ((ydd + G) * x - xdd * (y - y0)) + rotational_sign * izz * theta_dd
        den += m * (ydd + G)
    return num / den


def test_com_model_is_a_copy():
    assert len(ROBOT.model.frames) + len(COM_FRAMES) == len(COM_MODEL.frames)


# --- hand cases ----------------------------------------------------------------------------------


def test_margin_sign_inside_and_outside():
    pa, pb = np.array([0.0, 0.0]), np.array([0.2, 0.0])
    z = zmp_on_support_line(pa, pb, np.array([0.0, 1.0]), np.array([0.0, 3.0]))
    assert float(z.s) == pytest.approx(0.75)
    assert float(z.margin_m) == pytest.approx(0.05)
    np.testing.assert_allclose(z.point_m, [0.15, 0.0])
    assert float(z.length_m) == pytest.approx(0.2)
    z = zmp_on_support_line(pa, pb, np.array([0.0, 1.5]), np.array([0.0, -0.5]))  # foot b pulled off
    assert float(z.s) == pytest.approx(-0.5)
    assert float(z.margin_m) == pytest.approx(-0.1)
    z = zmp_on_support_line(pa, pb, np.array([0.0, -1.0]), np.array([0.0, 2.0]))
    assert float(z.s) == pytest.approx(2.0)
    assert float(z.margin_m) == pytest.approx(-0.2)
    np.testing.assert_allclose(z.point_m, [0.4, 0.0])


def test_slanted_line_hand_case():
    """Line from (0, 0) to (0.1, 0.1), vertical load split 1 : 1 in moment: the ZMP at the point
    below/above the resultant's line of action x = Σ x λ_y / Σ λ_y (forces vertical)."""
    pa, pb = np.array([0.0, 0.0]), np.array([0.1, 0.1])
    z = zmp_on_support_line(pa, pb, np.array([0.0, 2.0]), np.array([0.0, 1.0]))
    x_action = (0.0 * 2.0 + 0.1 * 1.0) / 3.0
    np.testing.assert_allclose(z.point_m, [x_action, x_action], atol=1e-15)
    assert float(z.s) == pytest.approx(1 / 3)


@pytest.mark.parametrize("fa,fb,d", [((1.0, 0.0), (2.0, 0.0), (0.2, 0.0)),  # along a horizontal line
                                     ((0.3, 0.3), (0.1, 0.1), (0.1, 0.1)),  # along a slanted line
                                     ((0.0, 1.0), (0.0, -1.0), (0.2, 0.0))])  # no resultant at all
def test_resultant_parallel_to_the_line_is_a_violation(fa, fb, d):
    z = zmp_on_support_line(np.zeros(2), np.array(d), np.array(fa), np.array(fb))
    assert np.isnan(z.s)
    assert z.margin_m == -np.inf
    assert np.all(np.isnan(z.point_m))


st_vec = st.tuples(st.floats(-1, 1), st.floats(-1, 1)).map(np.array)


@SETTINGS
@given(pa=st_vec, pb=st_vec, fa=st_vec, fb=st_vec, mu=st.floats(-10, 10))
def test_s_is_invariant_to_the_internal_force(pa, pb, fa, fb, mu):
    d = pb - pa
    total = fa + fb
    if np.linalg.norm(d) < 1e-3 or abs(d[0] * total[1] - d[1] * total[0]) < 1e-3 * np.linalg.norm(d):
        return  # no ZMP: covered by the parallel-resultant test
    z0 = zmp_on_support_line(pa, pb, fa, fb)
    z1 = zmp_on_support_line(pa, pb, fa - mu * d, fb + mu * d)
    assert float(z1.s) == pytest.approx(float(z0.s), rel=1e-9, abs=1e-9)
    # and the ZMP point is where the reactions have zero moment
    p = z0.point_m
    moment = sum((pc - p)[0] * f[1] - (pc - p)[1] * f[0] for pc, f in ((pa, fa), (pb, fb)))
    assert moment == pytest.approx(0.0, abs=1e-9)


def test_trajectory_zmp_orders_feet_and_masks_non_swing():
    footholds = np.array([[[0.1, 0.0], [-0.1, 0.0], [0.0, -0.1]]] * 4)
    forces = np.array([[[0.0, 1.0], [0.0, 3.0], [0.0, 2.0]]] * 4)
    swing = np.array([0, 1, 2, 3])
    z = trajectory_zmp(swing, footholds, forces)
    assert np.isnan(z.s[0]) and np.isnan(z.margin_m[0])
    # swing 1: from foot 2 (s = 0) to foot 3 (s = 1); s = λ3 share of the moment = 2/5 for vertical forces
    assert z.s[1] == pytest.approx(2 / 5)
    assert z.s[2] == pytest.approx(2 / 3)  # feet 1 → 3
    assert z.s[3] == pytest.approx(3 / 4)  # feet 1 → 2
    np.testing.assert_allclose(z.point_m[3], [0.1 - 0.75 * 0.2, 0.0])


# --- symmetric static case -----------------------------------------------------------------------


@SETTINGS
@given(x_foot=st.floats(0.07, 0.10), y_foot=st.floats(0.03, 0.07), y_trunk=st.floats(-0.01, 0.01))
def test_symmetric_static_case_gives_half(x_foot, y_foot, y_trunk):
    """Mirror-symmetric pose at rest: legs 1 and 2 on mirrored footholds (mirrored IK branches),
    leg 3 swinging and hanging straight down the symmetry axis: s = 1/2 exactly."""
    pose = np.array([0.0, y_trunk, 0.0])
    feet = np.array([[x_foot, y_foot], [-x_foot, y_foot], [0.0, -0.1]])
    q = np.zeros(9)
    q[:3] = pose
    for i in (0, 1):
        q[joint_rows(i + 1)] = inverse_kinematics(ROBOT.legs[i], pose, feet[i], BRANCH[i], i + 1)
    np.testing.assert_allclose(q[3:5], -q[5:7], atol=1e-12)  # the two stance legs are mirror images
    q[7:9] = (0.0, 0.0)
    traj = Trajectory(t=np.zeros(1), q=q[None], v=np.zeros((1, 9)), a=np.zeros((1, 9)), phase=np.zeros(1, int),
                      swing_leg=np.array([3]), footholds=feet[None])
    res = analyse_torques(ROBOT, traj)
    z = trajectory_zmp(traj.swing_leg, traj.footholds, res.contact_forces)
    assert z.s[0] == pytest.approx(0.5, abs=1e-12)
    assert z.margin_m[0] == pytest.approx(x_foot, abs=1e-12)
    np.testing.assert_allclose(z.point_m[0], [0.0, y_foot], atol=1e-12)
    # the minimum-Στ² forces are mirror images too
    lam = res.contact_forces[0]
    np.testing.assert_allclose(lam[0], [-lam[1, 0], lam[1, 1]], atol=1e-12)


@SETTINGS
@given(pose=st.tuples(st.floats(-0.005, 0.005), st.floats(-0.005, 0.005), st.floats(-0.1, 0.1)).map(np.array),
       swing=st.sampled_from([1, 2, 3]))
def test_at_rest_the_zmp_is_below_or_above_the_com(pose, swing):
    """Static: the resultant is the weight through the COM, so on any support line the ZMP has x = x_COM."""
    feet = np.array([[0.09, 0.05], [-0.09, 0.05], [0.01, -0.11]])
    q = np.zeros(9)
    q[:3] = pose
    q[3:] = stance_ik(ROBOT, pose, feet, BRANCH)
    data = ROBOT.model.createData()
    jac = foot_jacobians(ROBOT, data, q)
    stance = np.array([leg != swing for leg in (1, 2, 3)])
    lam = resolve_contact_forces(pin.rnea(ROBOT.model, data, q, np.zeros(9), np.zeros(9)), jac, stance)
    z = trajectory_zmp(np.array([swing]), feet[None], lam[None])
    com = pin.centerOfMass(ROBOT.model, data, q)
    assert z.point_m[0, 0] == pytest.approx(com[0], abs=1e-12)


# --- classical formula on a horizontal support line, moving robot --------------------------------


def _moving_state(pose, pose_d, pose_dd, x_feet, y0, q3, v3, a3):
    feet = np.array([[x_feet[0], y0], [x_feet[1], y0]])
    q, v, a = np.zeros(9), np.zeros(9), np.zeros(9)
    q[:3], v[:3], a[:3] = pose, pose_d, pose_dd
    for i in (0, 1):
        cols = joint_rows(i + 1)
        q[cols] = inverse_kinematics(ROBOT.legs[i], pose, feet[i], BRANCH[i], i + 1)
        rates = leg_rates(ROBOT.legs[i], pose, pose_d, pose_dd, q[cols])
        v[cols], a[cols] = rates.qd, rates.qdd
    q[7:9], v[7:9], a[7:9] = q3, v3, a3
    return q, v, a, feet


def _zmp_x_from_forces(q, v, a):
    data = ROBOT.model.createData()
    full = pin.rnea(ROBOT.model, data, q, v, a)
    jac = foot_jacobians(ROBOT, data, q)
    lam = resolve_contact_forces(full, jac, np.array([True, True, False]))
    p = foot_positions(ROBOT, data, q)
    z = zmp_on_support_line(p[0], p[1], lam[0], lam[1])
    return float(z.point_m[0]), p


small = st.floats(-1.0, 1.0)
moving = dict(
    pose=st.tuples(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-0.2, 0.2)).map(np.array),
    pose_d=st.tuples(small, small, small).map(lambda x: np.array(x) * [0.02, 0.02, 0.5]),
    pose_dd=st.tuples(small, small, small).map(lambda x: np.array(x) * [0.2, 0.2, 3.0]),
    x_feet=st.tuples(st.floats(0.07, 0.11), st.floats(-0.11, -0.07)),
    y0=st.floats(0.03, 0.07),
    q3=st.tuples(st.floats(-1.5, 1.5), st.floats(0.2, 2.8)).map(np.array),
    v3=st.tuples(st.floats(-5, 5), st.floats(-5, 5)).map(np.array),
    a3=st.tuples(st.floats(-50, 50), st.floats(-50, 50)).map(np.array),
)


@SETTINGS
@given(**moving)
def test_classical_zmp_formula_on_a_horizontal_line(pose, pose_d, pose_dd, x_feet, y0, q3, v3, a3):
    try:
        q, v, a, feet = _moving_state(pose, pose_d, pose_dd, x_feet, y0, q3, v3, a3)
    except UnreachableError:
        assume(False)  # the drawn stance footholds are out of the legs' reach: not a state of the robot
    x_zmp, p = _zmp_x_from_forces(q, v, a)
    np.testing.assert_allclose(p[:2], feet, atol=1e-12)
    np.testing.assert_allclose(x_zmp, classical_x_zmp(q, v, a, y0), rtol=0, atol=1e-10)


def test_rotational_term_sign():
    """Leg 3 whipped round (θ̈ large, at rest otherwise): +Σ I θ̈ matches, −Σ I θ̈ is off by 2 Σ I θ̈ / Σ m(ÿ+g)."""
    q, v, a, _ = _moving_state(np.zeros(3), np.zeros(3), np.zeros(3), (0.09, -0.09), 0.05,
                               np.array([0.3, 1.0]), np.zeros(2), np.array([40.0, -25.0]))
    x_zmp, _ = _zmp_x_from_forces(q, v, a)
    plus = classical_x_zmp(q, v, a, 0.05, +1.0)
    minus = classical_x_zmp(q, v, a, 0.05, -1.0)
    assert x_zmp == pytest.approx(plus, abs=1e-12)
    assert abs(x_zmp - minus) > 1e-5


def test_classical_formula_on_the_baseline_phase_3():
    """Phase 3 of the paper's gait swings leg 3 with feet 1 and 2 both at y = 0.08 m (horizontal line)."""
    gait = build_gait(GaitConfig())
    t = np.linspace(4.0, 6.0, 41)
    traj = baseline_trajectory(ROBOT, gait, BRANCH, t=t)
    res = analyse_torques(ROBOT, traj)
    z = trajectory_zmp(traj.swing_leg, traj.footholds, res.contact_forces)
    assert np.all(traj.swing_leg == 3)
    y0 = traj.footholds[0, 0, 1]
    assert y0 == pytest.approx(0.08) and traj.footholds[0, 1, 1] == pytest.approx(0.08)
    for k in range(t.size):
        expected = classical_x_zmp(traj.q[k], traj.v[k], traj.a[k], y0)
        assert z.point_m[k, 0] == pytest.approx(expected, abs=1e-10)
    # foot 1 at x = 0.09 (s = 0), foot 2 at x = −0.09 (s = 1)
    np.testing.assert_allclose(z.s, (0.09 - z.point_m[:, 0]) / 0.18, atol=1e-12)
    assert math.isfinite(float(np.min(z.margin_m)))
