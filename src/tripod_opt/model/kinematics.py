"""Closed-form leg kinematics of the paper (eq. 1–3), in the world frame.

Angles follow docs/model.md "Frames and coordinates": the hip angle θ2 is measured from the radial
direction θ1ⁱ of the hip, the knee angle θ3 from the thigh. With trunk pose
(x_b, y_b, θ_b) and absolute link directions φ1 = θ_b + θ1 + θ2,
φ2 = φ1 + θ3,

    foot = (x_b, y_b) + r·u(θ_b + θ1) + L1·u(φ1) + L2·u(φ2),   u(φ) = (cos φ, sin φ)   (eq. 1)

The inverse (eq. 2–3) is the textbook two-link solution (Craig §4.4). The
paper's eq. (3) is garbled (its φ3 mixes θ1 into the link-angle offset); the
form used here is θ2 = atan2(p'_y, p'_x) − θ_b − θ1 − atan2(L2 sin θ3, L1 + L2 cos θ3),
with p' the hip-to-foot vector, which FK(IK(p)) = p confirms in the tests. `ik_core` evaluates it as one
atan2 in the hip's radial frame (no 2π jump) and, on CasADi scalars, guards cos θ3 off the annulus so that
the optimiser's iterates outside the reachable set stay finite.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tripod_opt.config.errors import fixed
from tripod_opt.model.robot import LegGeometry, Robot, joint_cols


class UnreachableError(ValueError):
    """A foot target outside a leg's reachable annulus or joint limits; `leg` is the 1-based leg number."""

    def __init__(self, message: str, leg: int = 0, time_s: float | None = None):
        super().__init__(message)
        self.leg = leg
        self.time_s = time_s  # when in the cycle, if known (the footholds are checked at every phase switch)


def unit(phi: float | np.ndarray) -> np.ndarray:
    return np.array([np.cos(phi), np.sin(phi)])


def hip_position(leg: LegGeometry, pose: np.ndarray) -> np.ndarray:
    """World (x, y) of the hip for trunk pose (x_b, y_b, θ_b), metres."""
    return pose[:2] + leg.hip_radius_m * unit(pose[2] + leg.hip_angle_rad)


def foot_position(leg: LegGeometry, pose: np.ndarray, q_leg: np.ndarray) -> np.ndarray:
    """Paper eq. (1): world (x, y) of the foot tip, metres."""
    return np.array(fk_core(leg, pose, q_leg[0], q_leg[1]), dtype=float)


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
            f"leg {leg_number}: foothold ({fixed(foot_xy[0], 4)}, {fixed(foot_xy[1], 4)}) m is"
            f" {fixed(dist * 1e3, 2)} mm from the hip, outside the reachable annulus [{inner * 1e3:.2f},"
            f" {outer * 1e3:.2f}] mm",
            leg=leg_number,
        )
    q2, q3 = ik_core(leg, pose, foot_xy, knee_sign)
    return np.array([np.arctan2(np.sin(q2), np.cos(q2)), q3], dtype=float)


def check_joint_limits(robot: Robot, leg_index: int, q_leg: np.ndarray) -> None:
    """Raise UnreachableError if (θ2, θ3) of leg `leg_index` (0-based) exceed the URDF limits."""
    lo = robot.q_lower[joint_cols(leg_index + 1)]
    hi = robot.q_upper[joint_cols(leg_index + 1)]
    for name, value, low, high in zip(("hip", "knee"), q_leg, lo, hi):
        if not low <= value <= high:
            raise UnreachableError(
                f"leg {leg_index + 1}: {name} angle {np.degrees(value):.1f} deg is outside the joint limits"
                f" [{np.degrees(low):.1f}, {np.degrees(high):.1f}] deg",
                leg=leg_index + 1,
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
    """Joint rates that give the foot the world velocity/acceleration `foot_d`, `foot_dd` (zero: stance)."""
    foot_d = (0.0, 0.0) if foot_d is None else tuple(foot_d)
    foot_dd = (0.0, 0.0) if foot_dd is None else tuple(foot_dd)
    qd2, qd3, qdd2, qdd3 = rates_core(leg, pose, pose_d, pose_dd, q_leg[0], q_leg[1], foot_d, foot_dd)
    return LegRates(qd=np.array([qd2, qd3], dtype=float), qdd=np.array([qdd2, qdd3], dtype=float))


def foot_rates(
    leg: LegGeometry, pose: np.ndarray, pose_d: np.ndarray, pose_dd: np.ndarray,
    q_leg: np.ndarray, q_leg_d: np.ndarray, q_leg_dd: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World velocity (m/s) and acceleration (m/s²) of the foot: the forward map of `leg_rates`."""
    vel, acc = foot_rates_core(leg, pose, pose_d, pose_dd, *q_leg, *q_leg_d, *q_leg_dd)
    return np.array(vel, dtype=float), np.array(acc, dtype=float)


# --- backend-generic core ---------------------------------------------------------------------
# The same closed forms serve NumPy (baseline, analysis) and CasADi (the optimiser's stance legs,
# whose joint angles are *defined* by this IK so that stance feet cannot slip). 2-vectors are
# (x, y) tuples of scalars so that either library's scalars pass through unchanged.


def _lib(*values):
    symbolic = any(isinstance(v, (ca.SX, ca.MX, ca.DM)) for v in values)
    return (ca.cos, ca.sin, ca.atan2, ca.sqrt) if symbolic else (np.cos, np.sin, np.arctan2, np.sqrt)


def fk_core(leg: LegGeometry, pose, q2, q3):
    """Paper eq. (1) on scalars: foot (x, y) for trunk pose (x_b, y_b, θ_b) and leg angles."""
    cos, sin, _, _ = _lib(pose[2], q2, q3)
    psi = pose[2] + leg.hip_angle_rad
    phi1 = psi + q2
    phi2 = phi1 + q3
    r, l1, l2 = leg.hip_radius_m, leg.thigh_m, leg.shank_m
    return (
        pose[0] + r * cos(psi) + l1 * cos(phi1) + l2 * cos(phi2),
        pose[1] + r * sin(psi) + l1 * sin(phi1) + l2 * sin(phi2),
    )


def hip_to_foot_core(leg: LegGeometry, pose, foot):
    """Hip-to-foot vector (x, y) in the world frame."""
    cos, sin, _, _ = _lib(pose[2])
    psi = pose[2] + leg.hip_angle_rad
    return (foot[0] - pose[0] - leg.hip_radius_m * cos(psi), foot[1] - pose[1] - leg.hip_radius_m * sin(psi))


KNEE_GUARD = 1e-5
"""The symbolic IK keeps cos θ3 within ±(1 − KNEE_GUARD) (`guarded_cosine`). The guard acts from 0.5 µm inside
the outer rim of the annulus and 2.4 µm inside the inner one, outside the band `reach.epsilon_m` (2 mm) keeps
the legs in, so the feasible set is unchanged while an iterate of the optimiser off it still gets finite
values and derivatives."""


HIP_AXIS_SHIFT = 1e-12  # relative to L1 L2, the scale of the vectors whose angle θ2 is (`ik_core`)


def guarded_cosine(c):
    """cos θ3 mapped into (−1 + ε, 1 − ε), ε = KNEE_GUARD: the identity on |c| ≤ 1 − 2ε, beyond it a saturation
    (1 − 2ε) + ε s/√(1 + s²), s = (|c| − 1 + 2ε)/ε, which meets the identity with the same value, slope and
    curvature (C²), so IPOPT's exact Hessian stays continuous. Strictly increasing: a reach row that reads the
    guarded leg is violated exactly where the unguarded one is. Numeric callers clip to [−1, 1] instead."""
    eps = KNEE_GUARD
    knee = 1.0 - 2.0 * eps
    s = (ca.fabs(c) - knee) / eps
    saturated = ca.sign(c) * (knee + eps * s / ca.sqrt(1.0 + s * s))
    return ca.if_else(ca.fabs(c) > knee, saturated, c)


def ik_core(leg: LegGeometry, pose, foot, knee_sign: int):
    """Paper eq. (2)–(3) on scalars, no reach check: (θ2, θ3) on the branch sign(θ3) = knee_sign.

    Both angles come from one atan2 each, of vectors in the hip's radial frame, so θ2 ∈ (−π, π] is continuous
    wherever the thigh does not point straight back into the trunk (far outside the ±90° hip limits): the
    textbook form atan2(p'_y, p'_x) − ψ − β jumps by 2π where the hip-to-foot direction crosses ±π in the
    world frame, which a stance leg can reach when the trunk yaws. Off the annulus, a symbolic cos θ3 is
    guarded (`guarded_cosine`) so that sin θ3 ≠ 0: the IK and its rates (÷ sin θ3) stay finite.
    """
    cos, sin, atan2, sqrt = _lib(pose[0], pose[1], pose[2], foot[0], foot[1])
    rx, ry = hip_to_foot_core(leg, pose, foot)
    psi = pose[2] + leg.hip_angle_rad
    ax, ay = cos(psi) * rx + sin(psi) * ry, cos(psi) * ry - sin(psi) * rx  # hip-to-foot, hip's radial frame
    l1, l2 = leg.thigh_m, leg.shank_m
    c3 = (ax * ax + ay * ay - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if sqrt is np.sqrt:  # numeric: rounding on the annulus boundary can give |c3| slightly > 1 (NaN)
        c3 = np.clip(c3, -1.0, 1.0)
    else:
        c3 = guarded_cosine(c3)
    s3 = knee_sign * sqrt(1.0 - c3 * c3)
    q3 = atan2(s3, c3)
    # θ2 = angle(a) − angle(w), w = (L1 + L2 cos θ3, L2 sin θ3) the hip-to-foot vector in the thigh's frame.
    # The shift keeps atan2's derivative (÷ |a|²|w|²) finite with the foot exactly on the hip (undefined
    # direction); on the annulus it moves θ2 by at most 6e-12 rad (1e-13 m at the foot).
    wx, wy = l1 + l2 * c3, l2 * s3
    q2 = atan2(ay * wx - ax * wy, ax * wx + ay * wy + HIP_AXIS_SHIFT * l1 * l2)
    return q2, q3


def rates_core(leg: LegGeometry, pose, pose_d, pose_dd, q2, q3, foot_d=(0.0, 0.0), foot_dd=(0.0, 0.0)):
    """Joint rates (θ̇2, θ̇3, θ̈2, θ̈3) giving the foot world velocity/acceleration foot_d, foot_dd.

    Differentiates eq. (1) in absolute link angles φ1 = θ_b + θ1 + θ2, φ2 = φ1 + θ3:
    ṗ = ḃ + θ̇_b r u⊥(ψ) + L1 u⊥(φ1) φ̇1 + L2 u⊥(φ2) φ̇2 (ψ = θ_b + θ1), and once more for p̈;
    the 2×2 system is solved by Cramer's rule (determinant L1 L2 sin θ3: singular only with the leg straight).
    """
    cos, sin, _, _ = _lib(pose[2], q2, q3, pose_d[2], pose_dd[2])
    r, l1, l2 = leg.hip_radius_m, leg.thigh_m, leg.shank_m
    psi = pose[2] + leg.hip_angle_rad
    phi1 = psi + q2
    phi2 = phi1 + q3
    # columns of the Jacobian d p / d(φ1, φ2)
    j11, j21 = -l1 * sin(phi1), l1 * cos(phi1)
    j12, j22 = -l2 * sin(phi2), l2 * cos(phi2)
    det = j11 * j22 - j12 * j21

    def solve(bx, by):
        return (j22 * bx - j12 * by) / det, (-j21 * bx + j11 * by) / det

    w1, w2 = solve(
        foot_d[0] - pose_d[0] + pose_d[2] * r * sin(psi),
        foot_d[1] - pose_d[1] - pose_d[2] * r * cos(psi),
    )
    hx = pose_dd[0] - pose_dd[2] * r * sin(psi) - pose_d[2] ** 2 * r * cos(psi)
    hy = pose_dd[1] + pose_dd[2] * r * cos(psi) - pose_d[2] ** 2 * r * sin(psi)
    cx = -l1 * w1**2 * cos(phi1) - l2 * w2**2 * cos(phi2)
    cy = -l1 * w1**2 * sin(phi1) - l2 * w2**2 * sin(phi2)
    e1, e2 = solve(foot_dd[0] - hx - cx, foot_dd[1] - hy - cy)
    return w1 - pose_d[2], w2 - w1, e1 - pose_dd[2], e2 - e1


def foot_rates_core(leg: LegGeometry, pose, pose_d, pose_dd, q2, q3, qd2, qd3, qdd2, qdd3):
    """Foot world velocity and acceleration ((ẋ, ẏ), (ẍ, ÿ)): the forward map of `rates_core`."""
    cos, sin, _, _ = _lib(pose[2], q2, q3, qd2, qd3, qdd2, qdd3)
    r, l1, l2 = leg.hip_radius_m, leg.thigh_m, leg.shank_m
    psi = pose[2] + leg.hip_angle_rad
    phi1 = psi + q2
    phi2 = phi1 + q3
    w0, a0 = pose_d[2], pose_dd[2]
    w1, a1 = w0 + qd2, a0 + qdd2
    w2, a2 = w1 + qd3, a1 + qdd3
    vel = (
        pose_d[0] - w0 * r * sin(psi) - l1 * w1 * sin(phi1) - l2 * w2 * sin(phi2),
        pose_d[1] + w0 * r * cos(psi) + l1 * w1 * cos(phi1) + l2 * w2 * cos(phi2),
    )
    acc = (
        pose_dd[0]
        - a0 * r * sin(psi) - w0**2 * r * cos(psi)
        - l1 * (a1 * sin(phi1) + w1**2 * cos(phi1))
        - l2 * (a2 * sin(phi2) + w2**2 * cos(phi2)),
        pose_dd[1]
        + a0 * r * cos(psi) - w0**2 * r * sin(psi)
        + l1 * (a1 * cos(phi1) - w1**2 * sin(phi1))
        + l2 * (a2 * cos(phi2) - w2**2 * sin(phi2)),
    )
    return vel, acc
