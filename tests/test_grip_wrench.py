"""The gravito-inertial wrench (analysis/grip/wrench.py): Pinocchio's centroidal momentum rate against a
hand sum over the bodies, the static case, and its in-plane part against the in-plane solution.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import grip_cases as cases
from grip_cases import ROBOT, H, W, static_traj
from tripod_opt.analysis.grip.wrench import gravito_inertial_wrench
from tripod_opt.analysis.stability import cross2, zmp_on_support_line
from tripod_opt.motion.trajectory import Trajectory


def wrench_by_bodies(robot, q, v, a):
    """Hand sum over the bodies: F = Σ mᵢ (g − a_cᵢ), M_O = Σ cᵢ × mᵢ (g − a_cᵢ) − Σ L̇_cᵢ.

    Per body, from its local spatial velocity (v, ω) and acceleration (a, α) (Featherstone, Rigid
    Body Dynamics Algorithms, 2008, ch. 2): the classical acceleration of the centre of mass at
    lever ℓ is a + α × ℓ + ω × (v + ω × ℓ) and L̇_c = R (I_c α + ω × I_c ω), rotated to the world by R.
    """
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, a)
    force, moment = np.zeros(3), np.zeros(3)
    for j in range(1, model.njoints):
        body = model.inertias[j]
        rot, origin = data.oMi[j].rotation, data.oMi[j].translation
        vel, acc = data.v[j], data.a[j]
        omega, lever = vel.angular, body.lever
        a_com = acc.linear + np.cross(acc.angular, lever) + np.cross(omega, vel.linear + np.cross(omega, lever))
        f = body.mass * (model.gravity.linear - rot @ a_com)
        l_rate = rot @ (body.inertia @ acc.angular + np.cross(omega, body.inertia @ omega))
        force += f
        moment += np.cross(origin + rot @ lever, f) - l_rate
    return force, moment


# the shared cases of tests/grip_cases.py (built once per process), as this module's fixtures
baseline = pytest.fixture(scope="module")(cases.baseline)
baseline_grip = pytest.fixture(scope="module")(cases.baseline_grip)


def test_pinocchio_wrench_equals_a_hand_sum_over_bodies(baseline):
    """Centroidal momentum rate (Pinocchio) = per-body Newton–Euler sum, on random states and baseline samples."""
    _gait, traj, _torques = baseline
    rng = np.random.default_rng(7)
    k_random = 6
    q = np.vstack([traj.q[::7], rng.uniform(-1.0, 1.0, (k_random, 9)) * [0.05, 0.05, 0.5, 1, 2, 1, 2, 1, 2]])
    v = np.vstack([traj.v[::7], rng.uniform(-5.0, 5.0, (k_random, 9))])
    a = np.vstack([traj.a[::7], rng.uniform(-50.0, 50.0, (k_random, 9))])
    zeros = np.zeros(len(q), int)
    random_traj = Trajectory(t=np.arange(len(q), dtype=float), q=q, v=v, a=a, phase=zeros, swing_leg=zeros,
                             footholds=np.zeros((len(q), 3, 2)))
    wrench = gravito_inertial_wrench(ROBOT, random_traj)
    for k in range(len(q)):
        force, moment = wrench_by_bodies(ROBOT, q[k], v[k], a[k])
        np.testing.assert_allclose(wrench.force_N[k], force, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wrench.moment_Nm[k], moment, rtol=0, atol=1e-12)
    # every body at height h, z principal: the in-plane moment is h ẑ × F (M_x = −h F_y, M_y = h F_x)
    np.testing.assert_allclose(wrench.moment_Nm[:, 0], -H * wrench.force_N[:, 1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(wrench.moment_Nm[:, 1], H * wrench.force_N[:, 0], rtol=0, atol=1e-14)
    assert np.all(wrench.force_N[:, 2] == 0.0)


def test_static_wrench_and_feet_on_the_wall():
    """At rest: F = (0, −W, 0), M_O = (h W, 0, −x_c W); the URDF's foot pins put every foot on z = 0."""
    traj = static_traj([[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]], swing_leg=0)
    wrench = gravito_inertial_wrench(ROBOT, traj)
    x_c = pin.centerOfMass(ROBOT.model, ROBOT.model.createData(), traj.q[0])[0]
    np.testing.assert_allclose(wrench.force_N[0], [0.0, -W, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(wrench.moment_Nm[0], [H * W, 0.0, -x_c * W], rtol=0, atol=1e-15)
    assert H == 0.05 and W == pytest.approx(0.117 * 9.81, abs=1e-12)
    np.testing.assert_array_equal(wrench.feet_m[0, :, 2], 0.0)
    # x, y: the stance IK meets the footholds to 1e-12 (the URDF prints its hip angles to 12 digits)
    np.testing.assert_allclose(wrench.feet_m[0, :, :2], [[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]], rtol=0, atol=1e-12)


def test_in_plane_part_is_the_in_plane_solution(baseline, baseline_grip):
    """F_xy = −Σ λ and M_z = −Σ p × λ: the base rows that the in-plane forces balance; the ZMP of
    stability.py is the point of the support line where M_z of the gravito-inertial wrench vanishes:
    (p_a + s d) × F = M_z,O gives s = (M_z,O − p_a × F) / (d × F)."""
    _gait, traj, torques = baseline
    wrench = baseline_grip.wrench
    assert np.abs(baseline_grip.in_plane_residual).max() < 1e-14
    for k in range(traj.t.size):
        a, b = np.flatnonzero(traj.stance[k])
        p_a, p_b = wrench.feet_m[k, a, :2], wrench.feet_m[k, b, :2]
        d, force = p_b - p_a, wrench.force_N[k, :2]
        s = (wrench.moment_Nm[k, 2] - cross2(p_a, force)) / cross2(d, force)
        lam = torques.contact_forces[k]
        assert s == pytest.approx(float(zmp_on_support_line(p_a, p_b, lam[a], lam[b]).s), abs=1e-10)
