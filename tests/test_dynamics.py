"""Pinocchio dynamics against the paper's two-link equations, torque decomposition, contact forces.

Paper eq. (6)–(7) (protraction = swing leg, no reaction force) are the textbook equations of a
two-link arm of uniform rods on a fixed base. Notation map and corrections:

- the paper's θ1, θ2 in eq. (6)–(7) are *our* hip θ2 and knee θ3 of leg i (the paper's θ1ⁱ is the
  fixed hip direction 30°/150°/270°); its c1, c12 are cosines of the *absolute* link angles
  φ1 = θ_b + θ1ⁱ + θ2 and φ2 = φ1 + θ3 measured from the horizontal x axis, with gravity along −y;
- eq. (6) prints the thigh's gravity lever as ½(m1 + m2) L1 c1 g. The textbook (and Pinocchio)
  value is (½ m1 + m2) L1 c1 g: the whole shank mass acts at the knee, a lever L1, not L1/2.
  `test_paper_printed_gravity_term_is_a_typo` shows the printed form is off by ½ m2 L1 c1 g;
- the velocity terms are printed correctly: −½ m2 L1 L2 s2 θ̇2 (2θ̇1 + θ̇2) in τ1 and
  +½ m2 L1 L2 s2 θ̇1² in τ2;
- g_a = g + a_y (the paper's moving-CG frame) reduces to g on a fixed base.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tripod_opt.analysis.dynamics import analyse_torques, foot_jacobians, foot_positions, resolve_contact_forces
from tripod_opt.config.sections import GaitConfig
from tripod_opt.model.robot import joint_rows, load_robot
from tripod_opt.motion.baseline import baseline_trajectory, stance_ik
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import Trajectory

ROBOT = load_robot()
G = 9.81
BRANCH = (-1, 1, 1)
PAPER_FEET = np.array([[0.09, 0.05], [-0.09, 0.05], [0.01, -0.11]])
SETTINGS = settings(max_examples=40, deadline=None)


def two_link_textbook(m1, m2, l1, l2, phi1, q3, qd2, qd3, qdd2, qdd3, g=G, printed_gravity=False):
    """Paper eq. (6)–(7), corrected (see the module docstring), fixed base."""
    c2, s2 = math.cos(q3), math.sin(q3)
    c1, c12 = math.cos(phi1), math.cos(phi1 + q3)
    thigh_gravity = 0.5 * (m1 + m2) if printed_gravity else 0.5 * m1 + m2
    tau1 = (
        (m1 * l1**2 / 3 + m2 * l1**2 + m2 * l2**2 / 3 + m2 * l1 * l2 * c2) * qdd2
        + (m2 * l2**2 / 3 + 0.5 * m2 * l1 * l2 * c2) * qdd3
        - 0.5 * m2 * l1 * l2 * s2 * qd3 * (2 * qd2 + qd3)
        + (0.5 * m2 * l2 * c12 + thigh_gravity * l1 * c1) * g
    )
    tau2 = (
        (m2 * l2**2 / 3 + 0.5 * m2 * l1 * l2 * c2) * qdd2
        + (m2 * l2**2 / 3) * qdd3
        + 0.5 * m2 * l1 * l2 * s2 * qd2**2
        + 0.5 * m2 * l2 * g * c12
    )
    return np.array([tau1, tau2])


angles = st.floats(-math.pi, math.pi)
q_legs = st.lists(st.floats(-2.9, 2.9), min_size=6, max_size=6).map(np.array)
v_legs = st.lists(st.floats(-10.0, 10.0), min_size=6, max_size=6).map(np.array)
a_legs = st.lists(st.floats(-100.0, 100.0), min_size=6, max_size=6).map(np.array)


def _fixed_base_rnea(pose, q_leg, v_leg, a_leg):
    q = np.concatenate([pose, q_leg])
    v = np.concatenate([np.zeros(3), v_leg])
    a = np.concatenate([np.zeros(3), a_leg])
    return pin.rnea(ROBOT.model, ROBOT.model.createData(), q, v, a)


@SETTINGS
@given(pose=st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), angles).map(np.array), q=q_legs, v=v_legs, a=a_legs)
def test_rnea_of_one_leg_on_a_fixed_base_equals_paper_eq_6_7(pose, q, v, a):
    """Base fixed (v_b = a_b = 0): a leg's two RNEA rows depend only on that leg's subtree,
    so the other legs may move arbitrarily; each leg's rows equal the two-link equations."""
    tau = _fixed_base_rnea(pose, q, v, a)
    for i, leg in enumerate(ROBOT.legs):
        k = slice(2 * i, 2 * i + 2)
        phi1 = pose[2] + leg.hip_angle_rad + q[2 * i]
        expected = two_link_textbook(0.002, 0.012, 0.04, 0.06, phi1, q[2 * i + 1], *v[k], *a[k])
        np.testing.assert_allclose(tau[joint_rows(i + 1)], expected, rtol=0, atol=1e-12)


@SETTINGS
@given(q=q_legs, v=v_legs, a=a_legs, v_other=v_legs, a_other=a_legs)
def test_leg_rows_do_not_depend_on_the_other_legs(q, v, a, v_other, a_other):
    pose = np.array([0.0, 0.0, 0.2])
    tau = _fixed_base_rnea(pose, q, v, a)
    for i in range(3):
        v2, a2 = v_other.copy(), a_other.copy()
        v2[2 * i : 2 * i + 2], a2[2 * i : 2 * i + 2] = v[2 * i : 2 * i + 2], a[2 * i : 2 * i + 2]
        tau2 = _fixed_base_rnea(pose, q, v2, a2)
        np.testing.assert_allclose(tau2[joint_rows(i + 1)], tau[joint_rows(i + 1)], rtol=0, atol=1e-13)


def test_paper_printed_gravity_term_is_a_typo():
    """At rest with the thigh horizontal, the printed ½(m1+m2)L1 g misses ½ m2 L1 g = 2.35 mN·m."""
    pose = np.zeros(3)
    q = np.zeros(6)
    q[0] = -ROBOT.legs[0].hip_angle_rad  # thigh of leg 1 along +x, shank straight
    tau = _fixed_base_rnea(pose, q, np.zeros(6), np.zeros(6))[3:5]
    printed = two_link_textbook(0.002, 0.012, 0.04, 0.06, 0.0, 0.0, 0, 0, 0, 0, printed_gravity=True)
    corrected = two_link_textbook(0.002, 0.012, 0.04, 0.06, 0.0, 0.0, 0, 0, 0, 0)
    # by hand: τ1 = g[m1 L1/2 + m2 (L1 + L2/2)], τ2 = g m2 L2/2
    np.testing.assert_allclose(tau, [G * (0.002 * 0.02 + 0.012 * 0.07), G * 0.012 * 0.03], atol=1e-15)
    np.testing.assert_allclose(corrected, tau, atol=1e-15)
    assert tau[0] - printed[0] == pytest.approx(0.5 * 0.012 * 0.04 * G, abs=1e-15)


# --- the baseline trajectory -----------------------------------------------------------------


@pytest.fixture(scope="module")
def baseline():
    gait = build_gait(GaitConfig())
    traj = baseline_trajectory(ROBOT, gait, BRANCH, dt_s=0.01)
    return traj, analyse_torques(ROBOT, traj)


def test_decomposition_sums_to_the_total(baseline):
    traj, res = baseline
    parts = res.tau_M + res.tau_H + res.tau_G + res.tau_R
    np.testing.assert_allclose(parts, res.tau, rtol=0, atol=1e-12)
    assert np.max(np.abs(res.tau)) > 1e-3  # not trivially zero


def test_decomposition_parts_are_what_they_claim(baseline):
    """Independent Pinocchio evaluations: M a = rnea(q,0,a) − rnea(q,0,0), g = rnea(q,0,0),
    C v = rnea(q,v,0) − rnea(q,0,0), τ = joint rows of rnea(q,v,a) − Σ Jᵀλ."""
    traj, res = baseline
    model = ROBOT.model
    data = model.createData()
    zero = np.zeros(9)
    for k in range(0, traj.t.size, 37):
        q, v, a = traj.q[k], traj.v[k], traj.a[k]
        g = pin.rnea(model, data, q, zero, zero).copy()
        np.testing.assert_allclose(res.tau_G[k], g[3:], atol=1e-14)
        np.testing.assert_allclose(res.tau_M[k], (pin.rnea(model, data, q, zero, a) - g)[3:], atol=1e-13)
        np.testing.assert_allclose(res.tau_H[k], (pin.rnea(model, data, q, v, zero) - g)[3:], atol=1e-13)
        jac = foot_jacobians(ROBOT, data, q)
        full = pin.rnea(model, data, q, v, a)
        contact = sum(jac[i].T @ res.contact_forces[k, i] for i in range(3))
        np.testing.assert_allclose(res.tau[k], (full - contact)[3:], atol=1e-13)


def test_base_rows_balanced(baseline):
    traj, res = baseline
    assert np.max(np.abs(res.base_residual)) <= 1e-10
    # the swing foot carries no force; the stance feet carry the weight on average
    swing = traj.swing_leg
    for leg in (1, 2, 3):
        np.testing.assert_array_equal(res.contact_forces[swing == leg, leg - 1], 0.0)
    assert np.mean(res.contact_forces[:, :, 1].sum(axis=1)) == pytest.approx(ROBOT.weight_N, rel=1e-3)


def test_baseline_stance_feet_from_pinocchio(baseline):
    traj, res = baseline
    slip = np.linalg.norm(res.foot_positions_m - traj.footholds, axis=-1)[traj.stance]
    assert np.max(slip) <= 1e-9


# --- contact forces at rest --------------------------------------------------------------------

poses = st.tuples(st.floats(-0.005, 0.005), st.floats(-0.005, 0.005), st.floats(-0.1, 0.1)).map(np.array)
foot_shifts = st.lists(st.floats(-0.005, 0.005), min_size=6, max_size=6).map(lambda x: np.array(x).reshape(3, 2))


def _rest(pose, feet):
    q = np.zeros(9)
    q[:3] = pose
    q[3:] = stance_ik(ROBOT, pose, feet, BRANCH)
    return q


@SETTINGS
@given(pose=poses, shift=foot_shifts, swing=st.sampled_from([0, 1, 2, 3]))
def test_at_rest_the_stance_forces_carry_the_weight(pose, shift, swing):
    feet = PAPER_FEET + shift
    q = _rest(pose, feet)
    stance = np.array([leg != swing for leg in (1, 2, 3)])
    traj = Trajectory(t=np.zeros(1), q=q[None], v=np.zeros((1, 9)), a=np.zeros((1, 9)), phase=np.zeros(1, int),
                      swing_leg=np.array([swing]), footholds=feet[None])
    res = analyse_torques(ROBOT, traj)
    lam = res.contact_forces[0]
    np.testing.assert_allclose(lam.sum(axis=0), [0.0, ROBOT.weight_N], atol=1e-12)
    np.testing.assert_array_equal(lam[~stance], 0.0)
    # moment balance about the centre of mass: at rest the reactions pass through it
    data = ROBOT.model.createData()
    com = pin.centerOfMass(ROBOT.model, data, q)[:2]
    p = foot_positions(ROBOT, data, q)
    moment = sum((p[i, 0] - com[0]) * lam[i, 1] - (p[i, 1] - com[1]) * lam[i, 0] for i in range(3))
    assert moment == pytest.approx(0.0, abs=1e-13)
    np.testing.assert_allclose(p[stance], feet[stance], atol=1e-12)
    # at rest the torques are gravity and reaction only
    np.testing.assert_allclose(res.tau_M, 0.0, atol=1e-15)
    np.testing.assert_allclose(res.tau_H, 0.0, atol=1e-15)


def _brute_force_forces(tau_full, jac, stance):
    """min ‖τ_j‖² over the affine set of λ balancing the base rows, by SVD null space + least squares."""
    legs = np.flatnonzero(stance)
    jt = np.concatenate([jac[i].T for i in legs], axis=1)
    a_mat, b_mat = jt[:3], jt[3:]
    lam_p = np.linalg.lstsq(a_mat, tau_full[:3], rcond=None)[0]
    _, sing, vt = np.linalg.svd(a_mat)
    null = vt[int(np.sum(sing > 1e-12 * sing[0])):].T
    mu = np.linalg.lstsq(b_mat @ null, tau_full[3:] - b_mat @ lam_p, rcond=None)[0]
    out = np.zeros((3, 2))
    out[legs] = (lam_p + null @ mu).reshape(-1, 2)
    return out


@SETTINGS
@given(pose=poses, shift=foot_shifts, swing=st.sampled_from([0, 1, 2, 3]),
       v=st.lists(st.floats(-1, 1), min_size=9, max_size=9).map(np.array),
       a=st.lists(st.floats(-5, 5), min_size=9, max_size=9).map(np.array))
def test_resolution_equals_brute_force_least_squares(pose, shift, swing, v, a):
    q = _rest(pose, PAPER_FEET + shift)
    v[:2] *= 0.01
    a[:2] *= 0.01
    data = ROBOT.model.createData()
    tau_full = pin.rnea(ROBOT.model, data, q, v, a).copy()
    jac = foot_jacobians(ROBOT, data, q)
    stance = np.array([leg != swing for leg in (1, 2, 3)])
    lam = resolve_contact_forces(tau_full, jac, stance)
    np.testing.assert_allclose(lam, _brute_force_forces(tau_full, jac, stance), atol=1e-10)
    balance = tau_full[:3] - sum(jac[i].T @ lam[i] for i in range(3))[:3]
    np.testing.assert_allclose(balance, 0.0, atol=1e-12)


@SETTINGS
@given(pose=poses, shift=foot_shifts, swing=st.sampled_from([1, 2, 3]), mu=st.floats(0.01, 2.0),
       sign=st.sampled_from([-1.0, 1.0]))
def test_internal_force_perturbation_increases_sum_tau_sq(pose, shift, swing, mu, sign):
    """An internal force along the support line keeps the base balanced and costs μ²‖B n‖² in Στ²."""
    feet = PAPER_FEET + shift
    q = _rest(pose, feet)
    data = ROBOT.model.createData()
    tau_full = pin.rnea(ROBOT.model, data, q, np.zeros(9), np.zeros(9)).copy()
    jac = foot_jacobians(ROBOT, data, q)
    stance = np.array([leg != swing for leg in (1, 2, 3)])
    lam = resolve_contact_forces(tau_full, jac, stance)
    a_leg, b_leg = np.flatnonzero(stance)
    p = foot_positions(ROBOT, data, q)
    d = (p[b_leg] - p[a_leg]) / np.linalg.norm(p[b_leg] - p[a_leg])
    internal = np.zeros((3, 2))
    internal[a_leg], internal[b_leg] = -d, d

    def joint_torque(forces):
        return tau_full - sum(jac[i].T @ forces[i] for i in range(3))

    perturbed = lam + sign * mu * internal
    np.testing.assert_allclose(joint_torque(perturbed)[:3], 0.0, atol=1e-12)  # still balanced
    cost0 = np.sum(joint_torque(lam)[3:] ** 2)
    cost1 = np.sum(joint_torque(perturbed)[3:] ** 2)
    bn = sum(jac[i].T @ internal[i] for i in range(3))[3:]
    assert cost1 > cost0
    assert cost1 - cost0 == pytest.approx(mu**2 * float(bn @ bn), rel=1e-8, abs=1e-18)
