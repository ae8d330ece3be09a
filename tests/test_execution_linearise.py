"""The constrained dynamics' Jacobians from Pinocchio's derivatives against central finite differences."""

import numpy as np
import pinocchio as pin
import pytest

from tripod_opt.checks.simulate import ContactDynamics
from tripod_opt.execution.linearise import ConstrainedDynamicsJacobian
from tripod_opt.model.robot import load_robot

ROBOT = load_robot(armature_kgm2=8e-5)


def finite_differences(dynamics, q, v, tau, step=1e-6):
    x0 = np.concatenate([q, v])
    A = np.zeros((18, 18))
    A[:9, 9:] = np.eye(9)
    for k in range(18):
        plus, minus = x0.copy(), x0.copy()
        plus[k] += step
        minus[k] -= step
        A[9:, k] = (dynamics(plus[:9], plus[9:], tau)[0] - dynamics(minus[:9], minus[9:], tau)[0]) / (2 * step)
    B = np.zeros((18, 6))
    for k in range(6):
        plus, minus = tau.copy(), tau.copy()
        plus[k] += step
        minus[k] -= step
        B[9:, k] = (dynamics(q, v, plus)[0] - dynamics(q, v, minus)[0]) / (2 * step)
    return A, B


@pytest.mark.parametrize("legs", [(2, 3), (1, 3), (1, 2, 3)])
def test_jacobians_equal_finite_differences_of_the_forward_dynamics(legs):
    """At a random state off the plan (moving, the feet off their targets, so every Baumgarte term acts); the
    composite root of the loaded model is where Pinocchio 4.1's own derivatives go wrong."""
    rng = np.random.default_rng(sum(legs))
    q = np.r_[0.0, 0.0, 0.1, 0.3, -1.0, 0.2, 1.0, 0.1, 1.0] + rng.normal(0, 0.05, 9)
    v, tau = rng.normal(0, 0.3, 9), rng.normal(0, 0.05, 6)
    data = ROBOT.model.createData()
    pin.framesForwardKinematics(ROBOT.model, data, q)
    feet = np.stack([data.oMf[f].translation[:2] for f in ROBOT.foot_frame_ids]) + rng.normal(0, 0.002, (3, 2))
    lin = ConstrainedDynamicsJacobian(ROBOT)(q, v, tau, legs, feet)
    A, B = finite_differences(ContactDynamics(ROBOT, legs, feet), q, v, tau)
    assert np.abs(lin.A - A).max() <= 1e-7 * np.abs(A).max()
    assert np.abs(lin.B - B).max() <= 1e-7 * np.abs(B).max()
    assert lin.a == pytest.approx(ContactDynamics(ROBOT, legs, feet)(q, v, tau)[0], abs=1e-12)
