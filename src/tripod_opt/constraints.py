"""Constraint families of the gait OCP, one function each, one signature.

Every family takes the `PointSet` — the motion, torques and contact forces at
the constraint points of the transcription, plus the node values of the
channels — and returns `ConstraintBlock`s: symbolic rows with bounds, and
for each row its phase, time and the physical scale the row is divided by
before IPOPT sees it. The same rows serve the solve, the elastic
infeasibility diagnosis and the fine-grid verification, so what a family
claims is checked by one piece of code.

Families (switched on and off by name in `[ocp.constraints]`):

- ``dynamics``: unactuated base rows of rnea(q, v, a) − Σ J_footᵀ λ equal zero;
- ``stance``: stance feet on their footholds — holds by construction (stance
  legs are defined by the closed-form IK of eq. 2–3), so it adds no rows; it
  is verified on the fine grid;
- ``swing``: swing foot on the old foothold at lift-off and on the new one at
  touch-down, with zero world velocity at both;
- ``zmp``: ZMP on the support line with the margin (DESIGN.md), linear in λ;
- ``reach``: (|L1 − L2| + ε)² ≤ |foot − hip|² ≤ (L1 + L2 − ε)² for every leg;
- ``joint_limits``, ``velocity_limits``, ``torque_limits``: URDF limits;
- ``periodic``: the trunk ends where it started shifted by (0, Δy), with the
  same velocity (joint angles and rates then repeat through the IK).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tripod_opt.gait import Gait
from tripod_opt.kinematics import fk_core, foot_rates_core, hip_to_foot_core, reach_bounds_m
from tripod_opt.model import BASE_DOF, GRAVITY_W, Robot

POSITION_SCALE_M = 0.01
VELOCITY_SCALE_MPS = 0.01
LEVER_SCALE_M = 0.1  # moment arm that turns the weight into a base-moment scale


@dataclass(frozen=True)
class ConstraintBlock:
    family: str
    label: str  # what the rows are, e.g. "base force x"
    expr: ca.MX  # (n, 1) physical value
    lower: np.ndarray  # (n,)
    upper: np.ndarray
    phase: np.ndarray  # (n,) int
    time_s: np.ndarray  # (n,)
    scale: np.ndarray  # (n,) physical unit of one scaled row

    @property
    def size(self) -> int:
        return int(self.expr.shape[0])


@dataclass(frozen=True)
class PointSet:
    """Symbolic motion at the M constraint points (all phases, in time order) and the channel end values."""

    robot: Robot
    gait: Gait
    q: ca.MX  # (9, M)
    v: ca.MX
    a: ca.MX
    tau_full: ca.MX  # (9, M): rnea − Σ Jᵀ λ; rows 3… are the joint torques
    forces: ca.MX  # (6, M): (x, y) force of the wall on feet 1–3
    t: np.ndarray  # (M,)
    phase: np.ndarray  # (M,) int
    swing_leg: np.ndarray  # (M,) int, 0 in transfer phases
    on_swing_node: np.ndarray  # (M,) bool: the swing joints here are node variables with simple bounds
    footholds: np.ndarray  # (M, 3, 2)
    trunk_start: tuple[ca.MX, ca.MX] | None  # trunk (pose, rate) at t = 0, None if the trunk is fixed
    trunk_end: tuple[ca.MX, ca.MX] | None  # trunk (pose, rate) at t = T
    zmp_margin_m: float
    reach_epsilon_m: float
    limit_buffer_rad: float = 0.0  # joint limits tightened by this at the points (they must hold between)
    trunk_bounds: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (lower 3, upper 3, paper y (M,))
    on_trunk_node: np.ndarray | None = None  # (M,) bool: trunk here is a node variable with simple bounds

    @property
    def size(self) -> int:
        return self.t.size

    @property
    def tau(self) -> ca.MX:
        return self.tau_full[BASE_DOF:, :]


def _rows(ps: PointSet, cols: np.ndarray, per_point: int) -> tuple[np.ndarray, np.ndarray]:
    """Phase and time labels for `per_point` rows at each point of `cols` (row-major: point, then row)."""
    return np.repeat(ps.phase[cols], per_point), np.repeat(ps.t[cols], per_point)


def _block(family, label, ps, cols, expr_rows: ca.MX, lower, upper, scale) -> ConstraintBlock:
    """Rows `expr_rows` (r, len(cols)) flattened point by point."""
    r = int(expr_rows.shape[0])
    phase, time = _rows(ps, cols, r)
    n = r * len(cols)

    def per_row(value) -> np.ndarray:  # a scalar, one value per row of a point, or one per row
        value = np.asarray(value, dtype=float).ravel()
        return np.tile(value, len(cols)) if value.size == r and r > 1 else np.broadcast_to(value, n).copy()

    return ConstraintBlock(family, label, ca.vec(expr_rows), per_row(lower), per_row(upper), phase, time,
                           per_row(scale))


def dynamics(ps: PointSet) -> list[ConstraintBlock]:
    weight = ps.robot.weight_N
    cols = np.arange(ps.size)
    scale = np.array([weight, weight, weight * LEVER_SCALE_M])
    return [_block("dynamics", "base rows of rnea − Jᵀλ", ps, cols, ps.tau_full[:BASE_DOF, :], 0.0, 0.0, scale)]


def stance(ps: PointSet) -> list[ConstraintBlock]:
    return []  # exact by construction: stance legs follow the closed-form IK of their footholds


def _leg_q(ps: PointSet, leg: int, cols) -> tuple:
    j = BASE_DOF + 2 * (leg - 1)
    pose = tuple(ps.q[i, cols] for i in range(3))
    return pose, ps.q[j, cols], ps.q[j + 1, cols]


def swing(ps: PointSet) -> list[ConstraintBlock]:
    blocks = []
    for phase in ps.gait.swing_phases:
        cols_phase = np.flatnonzero(ps.phase == phase.index)
        i = phase.swing_leg - 1
        leg = ps.robot.legs[i]
        j = BASE_DOF + 2 * i
        for col, target, when in ((cols_phase[0], phase.footholds_start_m[i], "lift-off"),
                                  (cols_phase[-1], phase.footholds_end_m[i], "touch-down")):
            q, v, a = ps.q[:, col], ps.v[:, col], ps.a[:, col]
            foot = ca.vertcat(*fk_core(leg, (q[0], q[1], q[2]), q[j], q[j + 1]))
            vel, _ = foot_rates_core(leg, (q[0], q[1], q[2]), (v[0], v[1], v[2]), (a[0], a[1], a[2]),
                                     q[j], q[j + 1], v[j], v[j + 1], a[j], a[j + 1])
            cols = np.array([col])
            blocks.append(_block("swing", f"leg {phase.swing_leg} foot at {when}", ps, cols,
                                 foot - target, 0.0, 0.0, POSITION_SCALE_M))
            blocks.append(_block("swing", f"leg {phase.swing_leg} foot velocity at {when}", ps, cols,
                                 ca.vertcat(*vel), 0.0, 0.0, VELOCITY_SCALE_MPS))
    return blocks


def _cross(d: np.ndarray, f: ca.MX) -> ca.MX:
    """d × f for numeric d (n, 2) and symbolic f (2, n): a (1, n) row."""
    return ca.DM(d[:, 0]).T * f[1, :] - ca.DM(d[:, 1]).T * f[0, :]


def zmp(ps: PointSet) -> list[ConstraintBlock]:
    """ZMP on the support line: m/|d| ≤ s ≤ 1 − m/|d| with s = (d × λ_b)/(d × F), DESIGN.md.

    With σ = sign(d × (−g)) — the sign d × F has when the feet carry the
    weight — the two bounds become linear in λ:
    σ(d × λ_b) − (m/|d|) σ(d × F) ≥ 0 and σ(1 − m/|d|)(d × F) − σ(d × λ_b) ≥ 0.
    A third row σ(d × F) ≥ 1 % of its static value excludes a resultant along
    the line (s undefined), which DESIGN.md counts as a violation.
    """
    blocks = []
    weight = ps.robot.weight_N
    for phase in ps.gait.swing_phases:
        cols = np.flatnonzero(ps.phase == phase.index)
        ia, ib = [leg - 1 for leg in phase.stance_legs]
        d = ps.footholds[cols, ib] - ps.footholds[cols, ia]
        length = np.linalg.norm(d, axis=1)
        sigma = np.sign(d[:, 0] * -GRAVITY_W[1] - d[:, 1] * -GRAVITY_W[0])
        fa = ps.forces[2 * ia : 2 * ia + 2, cols]
        fb = ps.forces[2 * ib : 2 * ib + 2, cols]
        cross_b = ca.DM(sigma).T * _cross(d, fb)
        cross_total = ca.DM(sigma).T * _cross(d, fa + fb)
        ratio = ca.DM(ps.zmp_margin_m / length).T
        rows = ca.vertcat(cross_b - ratio * cross_total, (1 - ratio) * cross_total - cross_b, cross_total)
        static = length * weight * np.abs(np.cos(np.arctan2(d[:, 1], d[:, 0])))
        lower = np.column_stack([np.zeros(cols.size), np.zeros(cols.size), 0.01 * static]).ravel()
        scale = np.repeat(length * weight, 3)
        blocks.append(_block("zmp", f"ZMP in support line of legs {phase.stance_legs}", ps, cols, rows,
                             lower, np.inf, scale))
    return blocks


def reach(ps: PointSet) -> list[ConstraintBlock]:
    blocks = []
    cols = np.arange(ps.size)
    for i, leg in enumerate(ps.robot.legs):
        pose, q2, q3 = _leg_q(ps, i + 1, cols)
        dx, dy = hip_to_foot_core(leg, pose, fk_core(leg, pose, q2, q3))
        inner, outer = reach_bounds_m(leg)
        eps = ps.reach_epsilon_m
        blocks.append(_block("reach", f"leg {i + 1} hip-to-foot distance²", ps, cols, dx * dx + dy * dy,
                             (inner + eps) ** 2, (outer - eps) ** 2, outer**2))
    return blocks


def _joint_rows(ps: PointSet, values: ca.MX, lower: np.ndarray, upper: np.ndarray, family: str, unit: float):
    """Per-joint rows at every point except where the joint is a node variable with simple bounds."""
    blocks = []
    for j in range(6):
        leg = j // 2 + 1
        cols = np.flatnonzero(~(ps.on_swing_node & (ps.swing_leg == leg)))
        name = ("hip", "knee")[j % 2]
        blocks.append(_block(family, f"leg {leg} {name}", ps, cols, values[BASE_DOF + j, cols],
                             lower[j], upper[j], unit))
    return blocks


def joint_limits(ps: PointSet) -> list[ConstraintBlock]:
    buffer = ps.limit_buffer_rad
    return _joint_rows(ps, ps.q, ps.robot.q_lower + buffer, ps.robot.q_upper - buffer, "joint_limits", 1.0)


def velocity_limits(ps: PointSet) -> list[ConstraintBlock]:
    return _joint_rows(ps, ps.v, -ps.robot.v_max, ps.robot.v_max, "velocity_limits", 1.0)


def torque_limits(ps: PointSet) -> list[ConstraintBlock]:
    cols = np.arange(ps.size)
    tmax = ps.robot.tau_max
    return [_block("torque_limits", "joint torques", ps, cols, ps.tau, -tmax, tmax, tmax)]


def periodic(ps: PointSet) -> list[ConstraintBlock]:
    if ps.trunk_start is None:
        return []  # the paper's trunk line is periodic by construction
    (p0, v0), (p1, v1) = ps.trunk_start, ps.trunk_end
    shift = np.array([0.0, ps.gait.stride_m, 0.0])
    end = np.array([ps.size - 1])
    scale = np.array([POSITION_SCALE_M, POSITION_SCALE_M, 0.1, VELOCITY_SCALE_MPS, VELOCITY_SCALE_MPS, 0.1])
    return [_block("periodic", "trunk pose and rate, end − start − (0, Δy, 0)", ps, end,
                   ca.vertcat(p1 - p0 - shift, v1 - v0), 0.0, 0.0, scale)]


def trunk_bounds(ps: PointSet) -> list[ConstraintBlock]:
    """Trunk x, y − paper line, yaw within the configured bounds between the nodes too (nodes: simple bounds)."""
    if ps.trunk_bounds is None:
        return []
    cols = np.flatnonzero(~ps.on_trunk_node)
    lo, hi, y_line = ps.trunk_bounds
    rows = ca.vertcat(ps.q[0, cols], ps.q[1, cols] - ca.DM(y_line[cols]).T, ps.q[2, cols])
    scale = np.array([POSITION_SCALE_M, POSITION_SCALE_M, 0.1])
    return [_block("trunk_bounds", "trunk x, y offset, yaw", ps, cols, rows, lo, hi, scale)]


FAMILIES = {
    "dynamics": dynamics,
    "stance": stance,
    "swing": swing,
    "zmp": zmp,
    "reach": reach,
    "joint_limits": joint_limits,
    "velocity_limits": velocity_limits,
    "torque_limits": torque_limits,
    "periodic": periodic,
    "trunk_bounds": trunk_bounds,
}
