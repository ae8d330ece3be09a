"""Closed-form leg kinematics of the paper (eq. 1–3), in the world frame.

Angles follow DESIGN.md: the hip angle θ2 is measured from the radial
direction θ1ⁱ of the hip, the knee angle θ3 from the thigh. With trunk pose
(x_b, y_b, θ_b) and absolute link directions φ1 = θ_b + θ1 + θ2,
φ2 = φ1 + θ3,

    foot = (x_b, y_b) + r·u(θ_b + θ1) + L1·u(φ1) + L2·u(φ2),   u(φ) = (cos φ, sin φ)   (eq. 1)

The inverse (eq. 2–3) is the textbook two-link solution (Craig §4.4). The
paper's eq. (3) is garbled (its φ3 mixes θ1 into the link-angle offset); the
form used here is θ2 = atan2(p'_y, p'_x) − θ_b − θ1 − atan2(L2 sin θ3, L1 + L2 cos θ3),
with p' the hip-to-foot vector, which FK(IK(p)) = p confirms in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tripod_opt.model import LegGeometry, Robot


class UnreachableError(ValueError):
    """A foot target outside a leg's reachable annulus or joint limits."""


def unit(phi: float | np.ndarray) -> np.ndarray:
    return np.array([np.cos(phi), np.sin(phi)])


def unit_perp(phi: float | np.ndarray) -> np.ndarray:
    """d u(φ) / dφ."""
    return np.array([-np.sin(phi), np.cos(phi)])


def hip_position(leg: LegGeometry, pose: np.ndarray) -> np.ndarray:
    """World (x, y) of the hip for trunk pose (x_b, y_b, θ_b), metres."""
    return pose[:2] + leg.hip_radius_m * unit(pose[2] + leg.hip_angle_rad)


def foot_position(leg: LegGeometry, pose: np.ndarray, q_leg: np.ndarray) -> np.ndarray:
    """Paper eq. (1): world (x, y) of the foot tip, metres."""
    phi1 = pose[2] + leg.hip_angle_rad + q_leg[0]
    phi2 = phi1 + q_leg[1]
    return hip_position(leg, pose) + leg.thigh_m * unit(phi1) + leg.shank_m * unit(phi2)


def reach_bounds_m(leg: LegGeometry) -> tuple[float, float]:
    """Inner and outer radius of the leg's workspace annulus about the hip."""
    return abs(leg.thigh_m - leg.shank_m), leg.thigh_m + leg.shank_m


def inverse_kinematics(
    leg: LegGeometry, pose: np.ndarray, foot_xy: np.ndarray, knee_sign: int, leg_number: int = 0
) -> np.ndarray:
    """Paper eq. (2)–(3): (θ2, θ3) placing the foot at `foot_xy` (m) for trunk `pose`.

    `knee_sign` (+1 or −1) picks the branch sign(θ3). Raises UnreachableError
    naming the leg and the hip-to-foot distance when the point is outside the
    annulus |L1 − L2| ≤ d ≤ L1 + L2.
    """
    rel = np.asarray(foot_xy, dtype=float) - hip_position(leg, pose)
    dist = float(np.hypot(rel[0], rel[1]))
    inner, outer = reach_bounds_m(leg)
    if not inner <= dist <= outer:
        raise UnreachableError(
            f"leg {leg_number}: foothold ({foot_xy[0]:.4f}, {foot_xy[1]:.4f}) m is {dist * 1e3:.2f} mm from the hip,"
            f" outside the reachable annulus [{inner * 1e3:.2f}, {outer * 1e3:.2f}] mm"
        )
    c3 = (dist**2 - leg.thigh_m**2 - leg.shank_m**2) / (2.0 * leg.thigh_m * leg.shank_m)
    c3 = float(np.clip(c3, -1.0, 1.0))
    s3 = knee_sign * np.sqrt(1.0 - c3**2)
    q3 = float(np.arctan2(s3, c3))
    q2 = np.arctan2(rel[1], rel[0]) - pose[2] - leg.hip_angle_rad - np.arctan2(
        leg.shank_m * s3, leg.thigh_m + leg.shank_m * c3
    )
    q2 = float(np.arctan2(np.sin(q2), np.cos(q2)))
    return np.array([q2, q3])


def check_joint_limits(robot: Robot, leg_index: int, q_leg: np.ndarray) -> None:
    """Raise UnreachableError if (θ2, θ3) of leg `leg_index` (0-based) exceed the URDF limits."""
    lo = robot.q_lower[2 * leg_index : 2 * leg_index + 2]
    hi = robot.q_upper[2 * leg_index : 2 * leg_index + 2]
    for name, value, low, high in zip(("hip", "knee"), q_leg, lo, hi):
        if not low <= value <= high:
            raise UnreachableError(
                f"leg {leg_index + 1}: {name} angle {np.degrees(value):.1f} deg is outside the joint limits"
                f" [{np.degrees(low):.1f}, {np.degrees(high):.1f}] deg"
            )


@dataclass(frozen=True)
class LegRates:
    """Joint velocity (rad/s) and acceleration (rad/s²) of one leg."""

    qd: np.ndarray
    qdd: np.ndarray


def leg_rates(
    leg: LegGeometry,
    pose: np.ndarray,
    pose_d: np.ndarray,
    pose_dd: np.ndarray,
    q_leg: np.ndarray,
    foot_d: np.ndarray | None = None,
    foot_dd: np.ndarray | None = None,
) -> LegRates:
    """Joint rates that give the foot the world velocity/acceleration `foot_d`, `foot_dd` (zero: stance).

    Differentiates eq. (1) in absolute link angles φ1, φ2:
    ṗ = ḃ + θ̇_b r u⊥(θ_b+θ1) + L1 u⊥(φ1) φ̇1 + L2 u⊥(φ2) φ̇2, and once more for p̈.
    """
    foot_d = np.zeros(2) if foot_d is None else np.asarray(foot_d, dtype=float)
    foot_dd = np.zeros(2) if foot_dd is None else np.asarray(foot_dd, dtype=float)
    psi = pose[2] + leg.hip_angle_rad
    phi1 = psi + q_leg[0]
    phi2 = phi1 + q_leg[1]
    jac = np.column_stack((leg.thigh_m * unit_perp(phi1), leg.shank_m * unit_perp(phi2)))
    hip_d = pose_d[:2] + pose_d[2] * leg.hip_radius_m * unit_perp(psi)
    phi_d = np.linalg.solve(jac, foot_d - hip_d)
    hip_dd = (
        pose_dd[:2]
        + pose_dd[2] * leg.hip_radius_m * unit_perp(psi)
        - pose_d[2] ** 2 * leg.hip_radius_m * unit(psi)
    )
    centripetal = -leg.thigh_m * phi_d[0] ** 2 * unit(phi1) - leg.shank_m * phi_d[1] ** 2 * unit(phi2)
    phi_dd = np.linalg.solve(jac, foot_dd - hip_dd - centripetal)
    qd = np.array([phi_d[0] - pose_d[2], phi_d[1] - phi_d[0]])
    qdd = np.array([phi_dd[0] - pose_dd[2], phi_dd[1] - phi_dd[0]])
    return LegRates(qd=qd, qdd=qdd)


def foot_rates(
    leg: LegGeometry, pose: np.ndarray, pose_d: np.ndarray, pose_dd: np.ndarray,
    q_leg: np.ndarray, q_leg_d: np.ndarray, q_leg_dd: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World velocity (m/s) and acceleration (m/s²) of the foot: the forward map of `leg_rates`."""
    psi = pose[2] + leg.hip_angle_rad
    phi1 = psi + q_leg[0]
    phi2 = phi1 + q_leg[1]
    w1 = pose_d[2] + q_leg_d[0]
    w2 = w1 + q_leg_d[1]
    a1 = pose_dd[2] + q_leg_dd[0]
    a2 = a1 + q_leg_dd[1]
    r = leg.hip_radius_m
    vel = pose_d[:2] + pose_d[2] * r * unit_perp(psi) + leg.thigh_m * w1 * unit_perp(phi1) + leg.shank_m * w2 * unit_perp(phi2)
    acc = (
        pose_dd[:2]
        + pose_dd[2] * r * unit_perp(psi) - pose_d[2] ** 2 * r * unit(psi)
        + leg.thigh_m * (a1 * unit_perp(phi1) - w1**2 * unit(phi1))
        + leg.shank_m * (a2 * unit_perp(phi2) - w2**2 * unit(phi2))
    )
    return vel, acc
