"""The robot's gravito-inertial wrench about the wall origin, from Pinocchio (wall frame W, see the package face).

Newton–Euler of the whole robot (Featherstone, Rigid Body Dynamics Algorithms, 2008, ch. 2):
F = Σ mᵢ (g − a_cᵢ),  M_O = Σ cᵢ × mᵢ (g − a_cᵢ) − Σ dL_cᵢ/dt, with cᵢ, a_cᵢ the position and
acceleration of body i's centre of mass and L_cᵢ its angular momentum about it. The robot is in
equilibrium when the wall's wrench on the feet (`contact.wrench_balance_rows`) plus (F, M_O) is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tripod_opt.model.robot import N_LEGS, Robot
from tripod_opt.motion.trajectory import Trajectory

FEET_ON_WALL_TOL_M = 1e-9  # the URDF's foot pins must put the feet on z = 0


@dataclass(frozen=True)
class GravitoInertialWrench:
    """Per sample k: the robot's gravito-inertial wrench about the wall origin O, wall frame."""

    force_N: np.ndarray  # (K, 3) F = m g − ṗ
    moment_Nm: np.ndarray  # (K, 3) M_O = c × F − L̇_c
    feet_m: np.ndarray  # (K, 3, 3) foot positions from Pinocchio (z = 0 on the wall)


def gravito_inertial_wrench(robot: Robot, traj: Trajectory) -> GravitoInertialWrench:
    """(F, M_O) of every sample from Pinocchio's centroidal momentum rate on the URDF.

    `pin.computeCentroidalMomentumTimeVariation` gives ḣ_c = (ṗ, L̇_c), the rate of the robot's
    linear momentum and of its angular momentum about the centre of mass c, in world axes
    (Orin, Goswami & Lee 2013); then F = m g − ṗ and M_O = c × F − L̇_c. With every body at
    height h and z a principal axis of every body, M_O's in-plane part is h ẑ × F: the tests
    check both against a hand sum over the bodies.
    """
    model = robot.model
    data = model.createData()
    k_count = traj.t.size
    force = np.zeros((k_count, 3))
    moment = np.zeros((k_count, 3))
    feet = np.zeros((k_count, N_LEGS, 3))
    for k in range(k_count):
        rate = pin.computeCentroidalMomentumTimeVariation(model, data, traj.q[k], traj.v[k], traj.a[k])
        force[k] = data.mass[0] * model.gravity.linear - rate.linear
        moment[k] = _cross3(data.com[0], force[k]) - rate.angular
        pin.updateFramePlacements(model, data)  # the call above ran the forward kinematics
        feet[k] = [data.oMf[fid].translation for fid in robot.foot_frame_ids]
    off_wall = float(np.abs(feet[..., 2]).max()) if feet.size else 0.0
    if off_wall > FEET_ON_WALL_TOL_M:
        raise ValueError(f"grip: the feet are {off_wall:.3g} m off the wall z = 0; the analysis needs them on it")
    return GravitoInertialWrench(force_N=force, moment_Nm=moment, feet_m=feet)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors (np.cross costs ~20 µs a call, most of the loop above)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
