"""Constraint families of the gait OCP: one class each, built with its own parameters.

A family is a frozen dataclass holding exactly the numbers it needs (limits,
margin, point buffer, …), its switch name under `[ocp.constraints]`, the
unit of its rows and whether it is physics that the elastic diagnosis must
never relax (`hard`). It states *what* must hold, in two forms:

- `blocks(points)`: symbolic rows with bounds (`ConstraintBlock`), each row
  labelled with its phase and time and divided by a physical scale before
  IPOPT sees it;
- `boxes()`: bounds on motion coordinates (`Box`). Where the transcription
  holds a coordinate as a decision variable (a node value of a channel) the
  OCP makes the bound a simple variable bound; everywhere else it becomes
  rows (`box_blocks`). The family does not know which is which.

The same objects serve the solve (`problem.GaitOcp`), the fine-grid
verification (`checks.verify`, through `exact()`: the configured limits,
without the point buffers) and the elastic infeasibility diagnosis
(`checks.diagnose`), so what a family claims is checked by one piece of code.
Adding a family: a subclass here (in `CATALOGUE`) plus its switch in
`config.ocp_sections.ConstraintsConfig` (docs/developing.md).

Families (docs/optimisation.md has the equations):

- ``dynamics``: unactuated base rows of rnea(q, v, a) − Σ J_footᵀ λ equal zero;
- ``stance``: stance feet on their footholds — holds by construction (stance
  legs are the closed-form IK of eq. 2–3), so it has no rows; the
  verification checks it with Pinocchio forward kinematics;
- ``swing``: swing foot on the old foothold at lift-off and on the new one at
  touch-down, with zero world velocity at both;
- ``zmp``: ZMP on the support line with the margin (docs/model.md), linear in λ;
- ``reach``: (|L1 − L2| + ε)² ≤ |foot − hip|² ≤ (L1 + L2 − ε)² for every leg;
- ``joint_limits``, ``velocity_limits``, ``torque_limits``: URDF limits;
- ``periodic``: the trunk ends where it started shifted by (0, Δy), with the
  same velocity (joint angles and rates then repeat through the IK);
- ``trunk_bounds``: trunk x, y − the paper's line, and yaw in their boxes;
- ``grip``: the feet stay on the wall with the `[grip]` pad, adhesion and μ (docs/grip.md): the grip
  analysis's contact rows and out-of-plane balance, with per-foot auxiliary variables (f_n, m).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from tripod_opt.analysis.grip.contact import OUT_OF_PLANE, contact_rows, wrench_balance_rows
from tripod_opt.analysis.grip.gait import least_adhesion_to_hold
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.config.sections import Config
from tripod_opt.model.kinematics import fk_core, foot_rates_core, hip_to_foot_core, reach_bounds_m
from tripod_opt.model.robot import BASE_DOF, GRAVITY_W, Robot, joint_rows
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.ocp.points import Points

POSITION_SCALE_M = 0.01
VELOCITY_SCALE_MPS = 0.01
YAW_SCALE_RAD = 0.1
LEVER_SCALE_M = 0.1  # moment arm that turns the weight into a base-moment scale


@dataclass(frozen=True)
class ConstraintBlock:
    """Rows lower ≤ expr ≤ upper of one family, in physical units, with where and when each row acts."""

    family: str
    label: str  # what the rows are, e.g. "base force x"
    expr: ca.MX | ca.DM  # (n, 1) physical value
    lower: np.ndarray  # (n,)
    upper: np.ndarray
    phase: np.ndarray  # (n,) int
    time_s: np.ndarray  # (n,)
    scale: np.ndarray  # (n,) physical unit of one scaled row
    per_point: int = 1  # rows per point, consecutive (row r of point k is row k·per_point + r)
    hard: bool = False  # physics inside a family that may be relaxed (an equilibrium): the diagnosis keeps it

    @property
    def size(self) -> int:
        return int(self.expr.shape[0])

    def excess(self, value: np.ndarray) -> np.ndarray:
        """max(lower − value, value − upper) per row: > 0 where violated, in the rows' unit."""
        with np.errstate(invalid="ignore"):
            return np.maximum(self.lower - value, value - self.upper)

    def row_label(self, k: int) -> str:
        if self.per_point <= 1:
            return self.label
        return f"{self.label} (row {k % self.per_point + 1} of {self.per_point})"


def make_block(family: str, label: str, pts: Points, cols: np.ndarray, expr_rows, lower, upper,
               scale, hard: bool = False) -> ConstraintBlock:
    """Rows `expr_rows` (r, len(cols)) flattened point by point; bounds and scales per row of a point or per row."""
    r = int(expr_rows.shape[0])
    n = r * len(cols)

    def per_row(value) -> np.ndarray:  # a scalar, one value per row of a point, or one per row
        value = np.asarray(value, dtype=float).ravel()
        return np.tile(value, len(cols)) if value.size == r and r > 1 else np.broadcast_to(value, n).copy()

    return ConstraintBlock(family, label, ca.vec(expr_rows), per_row(lower), per_row(upper),
                           np.repeat(pts.phase[cols], r), np.repeat(pts.t[cols], r), per_row(scale), r, hard)


@dataclass(frozen=True)
class Auxiliary:
    """Per-point decision variables a family needs besides the motion and the contact forces.

    `rows` variables at each point of `cols`; the OCP stores them scaled (physical = scale × stored)
    with bounds and start values in physical units, and hands them to the family's `blocks` as
    `pts.aux[name]`, a physical (rows, M) matrix with zero columns outside `cols`.
    """

    name: str  # unique over the enabled families
    rows: int
    cols: np.ndarray  # (n,) point indices
    scale: tuple[float, ...]  # per row
    lower: float = -np.inf
    upper: float = np.inf
    init: float | np.ndarray = 0.0  # or (rows, n) start values


@dataclass(frozen=True)
class Box:
    """Bounds lower ≤ x − reference(t) ≤ upper on motion coordinates x = q[c] (or v[c]), c in `coords`.

    `buffer` tightens the bounds where they are rows (between the nodes), so
    that they hold between the constraint points too; a node variable gets
    the bound itself.
    """

    label: str
    quantity: str  # "q" or "v"
    coords: tuple[int, ...]  # rows of the 9-vector
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    scale: tuple[float, ...]
    buffer: tuple[float, ...]
    # per coordinate, a function of (t [s], the cycle T [s]), numbers or expressions (free timing)
    reference: tuple[Callable[[object, object], object] | None, ...]
    cycle_s: float = 0.0  # the gait's own cycle, for `bounds_at`

    def bounds_at(self, t: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Unbuffered (lower, upper) of coordinate k of the box at times t of the gait's own schedule."""
        ref = self.reference[k]
        if ref is None:
            return np.full(t.size, self.lower[k]), np.full(t.size, self.upper[k])
        offset = np.asarray(ref(t, self.cycle_s), dtype=float)
        return offset + self.lower[k], offset + self.upper[k]


def box_blocks(family: str, box: Box, pts: Points, skip: np.ndarray | None = None) -> list[ConstraintBlock]:
    """The rows of a box at the points where `skip` (M, 9) is False for its coordinates (all points if None)."""
    if skip is None:
        cols = np.arange(pts.size)
    else:
        masks = [skip[:, c] for c in box.coords]
        if any(not np.array_equal(m, masks[0]) for m in masks):
            raise ValueError(f"box {box.label!r}: its coordinates are node variables at different points")
        cols = np.flatnonzero(~masks[0])
    values = getattr(pts, box.quantity)
    rows = []
    for k, c in enumerate(box.coords):
        row = values[c, cols]
        if box.reference[k] is not None:
            if pts.free_timing:
                row = row - box.reference[k](pts.time_at(cols), pts.cycle_time(cols))
            else:
                row = row - ca.DM(box.reference[k](pts.t[cols], pts.cycle_s)).T
        rows.append(row)
    lower = np.array(box.lower) + np.array(box.buffer)
    upper = np.array(box.upper) - np.array(box.buffer)
    return [make_block(family, box.label, pts, cols, ca.vertcat(*rows), lower, upper, box.scale)]


class ConstraintFamily:
    """One family of constraints: `blocks` and/or `boxes`; subclasses are frozen dataclasses of their parameters."""

    name: ClassVar[str] = ""  # its switch under [ocp.constraints]
    unit: ClassVar[str] = ""  # unit of its rows' values (and of the verification's violations)
    hard: ClassVar[bool] = False  # physics, not a requirement: the elastic diagnosis never relaxes it
    # a limit that does not bind in practice: `ocp.limit_rows = "screened"` leaves it out of the NLP (point rows
    # and node bounds) and the verification after the solve decides whether it was needed
    screenable: ClassVar[bool] = False
    # fields that may hold a CasADi symbol instead of a number: the OCP makes them NLP parameters, so a
    # study can change them without rebuilding the solver (the family's code must be symbol-safe there)
    PARAMETERS: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> ConstraintFamily:
        raise NotImplementedError

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        return []

    def boxes(self) -> list[Box]:
        return []

    def auxiliaries(self, pts: Points) -> list[Auxiliary]:
        """Per-point variables this family's rows need (none by default); on numeric points they are absent."""
        return []

    def exact(self) -> ConstraintFamily:
        """The family at its configured limits, without point buffers (what the verification checks)."""
        return self

    def all_blocks(self, pts: Points, skip: np.ndarray | None = None) -> list[ConstraintBlock]:
        """Every row at the points: `blocks`, then the boxes' rows where `skip` is False."""
        return [*self.blocks(pts), *(b for box in self.boxes() for b in box_blocks(self.name, box, pts, skip))]


@dataclass(frozen=True)
class Dynamics(ConstraintFamily):
    weight_N: float

    name: ClassVar[str] = "dynamics"
    unit: ClassVar[str] = "N, N·m"
    hard: ClassVar[bool] = True

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> Dynamics:
        return cls(robot.weight_N)

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        w = self.weight_N
        cols = np.arange(pts.size)
        return [make_block(self.name, "base rows of rnea − Jᵀλ", pts, cols, pts.tau_full[:BASE_DOF, :], 0.0, 0.0,
                           np.array([w, w, w * LEVER_SCALE_M]))]


@dataclass(frozen=True)
class Stance(ConstraintFamily):
    name: ClassVar[str] = "stance"
    unit: ClassVar[str] = "m"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> Stance:
        return cls()


@dataclass(frozen=True)
class Swing(ConstraintFamily):
    robot: Robot
    gait: Gait

    name: ClassVar[str] = "swing"
    unit: ClassVar[str] = "m, m/s"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> Swing:
        return cls(robot, gait)

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        blocks = []
        stride = ca.DM([0.0, self.gait.stride_m])
        for phase in self.gait.swing_phases:
            cols_phase = pts.cols(phase.index)
            i = phase.swing_leg - 1
            leg = self.robot.legs[i]
            j = joint_rows(phase.swing_leg).start
            landing = pts.foot(i, cols_phase[:1])  # where the swinging foot is going (free footholds: a variable)
            for col, target, when in ((cols_phase[0], landing - stride, "lift-off"),
                                      (cols_phase[-1], landing, "touch-down")):
                q, v, a = pts.q[:, col], pts.v[:, col], pts.a[:, col]
                foot = ca.vertcat(*fk_core(leg, (q[0], q[1], q[2]), q[j], q[j + 1]))
                vel, _ = foot_rates_core(leg, (q[0], q[1], q[2]), (v[0], v[1], v[2]), (a[0], a[1], a[2]),
                                         q[j], q[j + 1], v[j], v[j + 1], a[j], a[j + 1])
                cols = np.array([col])
                blocks.append(make_block(self.name, f"leg {phase.swing_leg} foot at {when}", pts, cols,
                                         foot - target, 0.0, 0.0, POSITION_SCALE_M))
                blocks.append(make_block(self.name, f"leg {phase.swing_leg} foot velocity at {when}", pts, cols,
                                         ca.vertcat(*vel), 0.0, 0.0, VELOCITY_SCALE_MPS))
        return blocks


def _cross(d: np.ndarray, f: ca.MX) -> ca.MX:
    """d × f for numeric d (n, 2) and symbolic f (2, n): a (1, n) row."""
    return ca.DM(d[:, 0]).T * f[1, :] - ca.DM(d[:, 1]).T * f[0, :]


def _cross_sym(d, f):
    """d × f for symbolic d and f, both (2, n): a (1, n) row."""
    return d[0, :] * f[1, :] - d[1, :] * f[0, :]


@dataclass(frozen=True)
class Zmp(ConstraintFamily):
    """ZMP on the support line: m/|d| ≤ s ≤ 1 − m/|d| with s = (d × λ_b)/(d × F), docs/model.md.

    With σ = sign(d × (−g)) — the sign d × F has when the feet carry the
    weight — the two bounds become linear in λ:
    σ(d × λ_b) − (m/|d|) σ(d × F) ≥ 0 and σ(1 − m/|d|)(d × F) − σ(d × λ_b) ≥ 0.
    A third row σ(d × F) ≥ 1 % of its static value excludes a resultant along
    the line (s undefined), which counts as a violation. m is the margin plus
    the point buffer.
    """

    gait: Gait
    weight_N: float
    margin_m: float
    buffer_m: float = 0.0

    name: ClassVar[str] = "zmp"
    unit: ClassVar[str] = "N·m"
    PARAMETERS: ClassVar[tuple[str, ...]] = ("margin_m",)

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> Zmp:
        return cls(gait, robot.weight_N, cfg.stability.zmp_margin_m, cfg.ocp.zmp_buffer_m)

    def exact(self) -> Zmp:
        return dataclasses.replace(self, buffer_m=0.0)

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        blocks = []
        weight = self.weight_N
        margin = self.margin_m + self.buffer_m
        for phase in self.gait.swing_phases:
            cols = pts.cols(phase.index)
            ia, ib = [leg - 1 for leg in phase.stance_legs]
            d = pts.footholds[cols, ib] - pts.footholds[cols, ia]  # the gait's own feet: orientation and scale
            length = np.linalg.norm(d, axis=1)
            sigma = np.sign(d[:, 0] * -GRAVITY_W[1] - d[:, 1] * -GRAVITY_W[0])
            fa = pts.forces[2 * ia : 2 * ia + 2, cols]
            fb = pts.forces[2 * ib : 2 * ib + 2, cols]
            if pts.feet is None:
                cross_b = ca.DM(sigma).T * _cross(d, fb)
                cross_total = ca.DM(sigma).T * _cross(d, fa + fb)
                ratio = margin * ca.DM(1.0 / length).T  # margin may be an NLP parameter
            else:  # free footholds: the support line of the feet where they are placed (σ cannot flip: config)
                line = pts.foot(ib, cols) - pts.foot(ia, cols)
                cross_b = ca.DM(sigma).T * _cross_sym(line, fb)
                cross_total = ca.DM(sigma).T * _cross_sym(line, fa + fb)
                ratio = margin / ca.sqrt(ca.sum1(line**2))
            rows = ca.vertcat(cross_b - ratio * cross_total, (1 - ratio) * cross_total - cross_b, cross_total)
            static = length * weight * np.abs(np.cos(np.arctan2(d[:, 1], d[:, 0])))
            lower = np.column_stack([np.zeros(cols.size), np.zeros(cols.size), 0.01 * static]).ravel()
            scale = np.repeat(length * weight, 3)
            blocks.append(make_block(self.name, f"ZMP in support line of legs {phase.stance_legs}", pts, cols, rows,
                                     lower, np.inf, scale))
        return blocks


@dataclass(frozen=True)
class Reach(ConstraintFamily):
    robot: Robot
    epsilon_m: float
    buffer_m: float = 0.0  # the annulus shrunk further at the points, so that it holds between them

    name: ClassVar[str] = "reach"
    unit: ClassVar[str] = "m²"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> Reach:
        return cls(robot, cfg.reach.epsilon_m, cfg.ocp.reach_buffer_m)

    def exact(self) -> Reach:
        return dataclasses.replace(self, buffer_m=0.0)

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        blocks = []
        cols = np.arange(pts.size)
        pose = tuple(pts.q[i, cols] for i in range(3))
        for i, leg in enumerate(self.robot.legs):
            j = joint_rows(i + 1).start
            dx, dy = hip_to_foot_core(leg, pose, fk_core(leg, pose, pts.q[j, cols], pts.q[j + 1, cols]))
            inner, outer = reach_bounds_m(leg)
            eps = self.epsilon_m + self.buffer_m
            blocks.append(make_block(self.name, f"leg {i + 1} hip-to-foot distance²", pts, cols, dx * dx + dy * dy,
                                     (inner + eps) ** 2, (outer - eps) ** 2, outer**2))
        return blocks


def _joint_boxes(quantity: str, lower: np.ndarray, upper: np.ndarray, buffer: float) -> list[Box]:
    """One box per joint (hip1, knee1, …, knee3) on the joint's coordinate in q or v."""
    return [Box(f"leg {j // 2 + 1} {('hip', 'knee')[j % 2]}", quantity, (BASE_DOF + j,), (float(lower[j]),),
                (float(upper[j]),), (1.0,), (buffer,), (None,)) for j in range(6)]


@dataclass(frozen=True)
class JointLimits(ConstraintFamily):
    q_lower: tuple[float, ...]
    q_upper: tuple[float, ...]
    buffer_rad: float = 0.0

    name: ClassVar[str] = "joint_limits"
    unit: ClassVar[str] = "rad"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> JointLimits:
        return cls(tuple(robot.q_lower), tuple(robot.q_upper), cfg.ocp.limit_buffer_rad)

    def exact(self) -> JointLimits:
        return dataclasses.replace(self, buffer_rad=0.0)

    def boxes(self) -> list[Box]:
        return _joint_boxes("q", np.array(self.q_lower), np.array(self.q_upper), self.buffer_rad)


@dataclass(frozen=True)
class VelocityLimits(ConstraintFamily):
    v_max: tuple[float, ...]

    name: ClassVar[str] = "velocity_limits"
    screenable: ClassVar[bool] = True
    unit: ClassVar[str] = "rad/s"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> VelocityLimits:
        return cls(tuple(robot.v_max))

    def boxes(self) -> list[Box]:
        v_max = np.array(self.v_max)
        return _joint_boxes("v", -v_max, v_max, 0.0)


@dataclass(frozen=True)
class TorqueLimits(ConstraintFamily):
    tau_max: tuple[float, ...]

    name: ClassVar[str] = "torque_limits"
    screenable: ClassVar[bool] = True
    unit: ClassVar[str] = "N·m"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> TorqueLimits:
        return cls(tuple(robot.tau_max))

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        tmax = np.array(self.tau_max)
        return [make_block(self.name, "joint torques", pts, np.arange(pts.size), pts.tau, -tmax, tmax, tmax)]


@dataclass(frozen=True)
class Periodic(ConstraintFamily):
    stride_m: float
    free_trunk: bool  # the paper's trunk line is periodic by construction: no rows

    name: ClassVar[str] = "periodic"
    unit: ClassVar[str] = "m, rad, m/s, rad/s"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> Periodic:
        return cls(gait.stride_m, cfg.ocp.trunk.mode == "free")

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        if not self.free_trunk:
            return []
        e = pts.ends
        shift = np.array([0.0, self.stride_m, 0.0])
        end = np.array([pts.size - 1])
        scale = np.array([POSITION_SCALE_M, POSITION_SCALE_M, YAW_SCALE_RAD, VELOCITY_SCALE_MPS, VELOCITY_SCALE_MPS,
                          YAW_SCALE_RAD])
        return [make_block(self.name, "trunk pose and rate, end − start − (0, Δy, 0)", pts, end,
                           ca.vertcat(e.pose_end - e.pose_start - shift, e.rate_end - e.rate_start), 0.0, 0.0, scale)]


@dataclass(frozen=True)
class TrunkBounds(ConstraintFamily):
    """Trunk x, y − the paper's line y0 + Δy t / T, and yaw within their configured bounds."""

    gait: Gait
    free_trunk: bool  # the paper's trunk line is not a variable: no bounds
    lower: tuple[float, float, float]  # x [m], y offset [m], yaw [rad]
    upper: tuple[float, float, float]
    buffer: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, m, rad

    name: ClassVar[str] = "trunk_bounds"
    unit: ClassVar[str] = "m, rad"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> TrunkBounds:
        tr, o = cfg.ocp.trunk, cfg.ocp
        return cls(gait, tr.mode == "free", (tr.x_bounds_m[0], tr.y_offset_bounds_m[0], tr.yaw_bounds_rad[0]),
                   (tr.x_bounds_m[1], tr.y_offset_bounds_m[1], tr.yaw_bounds_rad[1]),
                   # position bounds between the nodes tightened like the ZMP margin, yaw like the joint limits
                   (o.zmp_buffer_m, o.zmp_buffer_m, o.limit_buffer_rad))

    def exact(self) -> TrunkBounds:
        return dataclasses.replace(self, buffer=(0.0, 0.0, 0.0))

    def _paper_y(self, t, cycle_s):
        """The paper's line y0 + Δy t / T at times t of a cycle T (numbers, or expressions with free timing)."""
        return self.gait.trunk_start_m[1] + self.gait.stride_m * t / cycle_s

    def boxes(self) -> list[Box]:
        if not self.free_trunk:
            return []
        scale = (POSITION_SCALE_M, POSITION_SCALE_M, YAW_SCALE_RAD)
        return [Box("trunk x, y offset, yaw", "q", (0, 1, 2), self.lower, self.upper, scale, self.buffer,
                    (None, self._paper_y, None), self.gait.cycle_s)]


@dataclass(frozen=True)
class Grip(ConstraintFamily):
    """The feet stay on the wall with the `[grip]` pad, adhesion and μ (docs/grip.md).

    Per stance foot and point, the out-of-plane part of its wall wrench (f_n, m_x, m_y) is an auxiliary
    variable; its shear is the OCP's contact force λ. The rows are exactly those of the grip analysis:

    - `contact_rows` of every stance foot, u·x ≤ a (f_n + F_adh), each divided by its a > 0 so that it
      reads u·x / a − f_n ≤ F_adh in N (its value is the adhesion that row needs: the elastic
      diagnosis's slack is the adhesion missing). Rows with a = 0 (a pad of size zero: m = 0) stay
      in N·m.
    - the out-of-plane balance, rows F_z, M_x, M_y of `wrench_balance_rows` plus the gravito-inertial
      wrench, which for this robot is (0, −h F_y, h F_x) with F_xy = −Σλ (every body at the height h,
      z a principal axis: analysis/grip/wrench.py, checked against Pinocchio there; the dynamics rows give
      F_xy = −Σλ). Linear in the contact variables. An equilibrium, not a requirement: `hard` rows,
      never relaxed by the diagnosis.

    At the constraint points the adhesion asked is F_adh − `buffer_N`, so that the grip holds between
    them (`exact()` has no buffer). On numeric points (the fine-grid verification) there are no auxiliary
    variables: one row per point, the least adhesion that holds it (`analysis.grip.gait.least_adhesion_to_hold`:
    shear free, through the LP) ≤ F_adh, in N.
    """

    robot: Robot
    grip: GripConfig
    buffer_N: float = 0.0  # F_adh − buffer at the constraint points, so that the grip holds between them

    name: ClassVar[str] = "grip"
    unit: ClassVar[str] = "N"

    @classmethod
    def from_config(cls, cfg: Config, robot: Robot, gait: Gait) -> Grip:
        return cls(robot, cfg.grip, cfg.grip.ocp_buffer_N)

    def exact(self) -> Grip:
        return dataclasses.replace(self, buffer_N=0.0)

    @staticmethod
    def _aux_name(leg: int) -> str:
        return f"grip_foot{leg}"

    def auxiliaries(self, pts: Points) -> list[Auxiliary]:
        """(f_n, m_x, m_y) of each foot where it stands, starting from the robot at rest: no normal force and
        the moment h W about x (docs/grip.md) shared by the pads, Σ m_x = −h W."""
        weight, h = self.robot.weight_N, self.robot.body_height_m
        moment_scale = weight * (self.grip.pad_size_m or h)
        out = []
        for leg in (1, 2, 3):
            cols = np.flatnonzero(pts.swing_leg != leg)
            feet_on_wall = np.where(pts.swing_leg[cols] > 0, 2.0, 3.0)
            init = np.zeros((3, cols.size))
            init[1] = -h * weight / feet_on_wall if self.grip.pad_size_m > 0 else 0.0
            out.append(Auxiliary(self._aux_name(leg), 3, cols, (weight, moment_scale, moment_scale), init=init))
        return out

    def blocks(self, pts: Points) -> list[ConstraintBlock]:
        if self._aux_name(1) not in pts.aux:
            return [self._numeric_block(pts)]
        rows = contact_rows(self.grip)
        held = rows.adhesion > 0
        weight, h = self.robot.weight_N, self.robot.body_height_m
        blocks = []
        for phase in np.unique(pts.phase):
            cols = pts.cols(int(phase))
            legs = [leg for leg in (1, 2, 3) if leg != pts.swing_leg[cols[0]]]
            wrenches = [ca.vertcat(pts.aux[self._aux_name(leg)][0, cols], pts.forces[2 * leg - 2 : 2 * leg, cols],
                                   pts.aux[self._aux_name(leg)][1:, cols]) for leg in legs]
            need = ca.vertcat(*[ca.DM(rows.wrench[held] / rows.adhesion[held][:, None]) @ w for w in wrenches])
            where = f"feet {', '.join(map(str, legs))}"
            blocks.append(make_block(self.name, f"{where}: adhesion each contact row needs ≤ F_adh", pts, cols, need,
                                     -np.inf, self.grip.adhesion_N - self.buffer_N, weight))
            if not held.all():
                pinned = ca.vertcat(*[ca.DM(rows.wrench[~held]) @ w for w in wrenches])
                blocks.append(make_block(self.name, f"{where}: pad moment of a pad of size zero (N·m) ≤ 0", pts, cols,
                                         pinned, -np.inf, 0.0, weight * h))
            feet = pts.footholds[cols[0], [leg - 1 for leg in legs]]
            balance = ca.DM(wrench_balance_rows(feet)[list(OUT_OF_PLANE)]) @ ca.vertcat(*wrenches)
            shear = sum(pts.forces[2 * leg - 2 : 2 * leg, cols] for leg in legs)  # Σλ = −F_xy
            balance = balance + ca.vertcat(ca.DM.zeros(1, cols.size), h * shear[1, :], -h * shear[0, :])
            blocks.append(make_block(self.name, f"{where}: out-of-plane balance F_z, M_x, M_y", pts, cols, balance,
                                     0.0, 0.0, np.array([weight, weight * h, weight * h]), hard=True))
        return blocks

    def _numeric_block(self, pts: Points) -> ConstraintBlock:
        traj = Trajectory(t=pts.t, q=np.array(pts.q).T, v=np.array(pts.v).T, a=np.array(pts.a).T, phase=pts.phase,
                          swing_leg=pts.swing_leg, footholds=pts.footholds)
        forces = np.array(pts.forces).T.reshape(pts.size, 3, 2)
        least = least_adhesion_to_hold(self.robot, traj, forces, self.grip)
        cols = np.arange(pts.size)
        return make_block(self.name, "least adhesion that holds the point (LP over the foot wrenches) ≤ F_adh", pts,
                          cols, ca.DM(least[None, :]), -np.inf, self.grip.adhesion_N, self.robot.weight_N)


CATALOGUE: tuple[type[ConstraintFamily], ...] = (
    Dynamics, Stance, Swing, Zmp, Reach, JointLimits, VelocityLimits, TorqueLimits, Periodic, TrunkBounds, Grip,
)


def build_families(cfg: Config, robot: Robot, gait: Gait,
                   catalogue: tuple[type[ConstraintFamily], ...] = CATALOGUE) -> tuple[ConstraintFamily, ...]:
    """Every family of the catalogue, built from the config (switched-off ones too: the verification checks them)."""
    return tuple(family.from_config(cfg, robot, gait) for family in catalogue)


def is_enabled(cfg: Config, family: ConstraintFamily) -> bool:
    """The family's switch in `[ocp.constraints]` (a family without a switch there is off)."""
    return bool(getattr(cfg.ocp.constraints, family.name, False))
