"""Fine-grid verification of a gait: every constraint family re-checked off the optimiser's points.

`verify_motion` checks any motion — a function t ↦ Trajectory — against
constraint-family objects, on any grid; `verify_solution(ocp, x)` does it for
a solved OCP on a grid `refine`× finer than its collocation grid (refine ×
nodes_per_phase intervals per phase, both ends of every phase included),
resampling the solution exactly as the transcription defines the motion
between nodes. Each phase's points carry that phase's label; at a switch
time the ending phase is evaluated just before it (t_end − 1e-12) and the
next phase at t_start, so one-sided values at a switch are both checked.

The checks run the *same* family objects as the optimiser (`ocp.families`),
through `exact()`: the configured limits, without the optimiser's point
buffers, and on numeric `Points` (casadi.DM instead of MX):

- q, v, a from the resampled motion;
- the contact forces λ and τ_full = rnea(q, v, a) − Σ J_footᵀ λ from Pinocchio
  (`analysis.dynamics.analyse_torques`, λ resolved by least Σ τ² balancing the
  base rows). Between the optimiser's constraint points λ is not defined, so
  the verification picks the least-Σ τ² forces: the ``dynamics`` rows then
  test that the stance feet *can* balance the motion, ``torque_limits`` tests
  the smallest torques that realise it, and ``zmp`` does not depend on the
  choice (s is independent of the free internal force, docs/model.md);
- box families (joint, velocity, trunk bounds) are checked at every point:
  in the NLP their node values are simple bounds;
- trunk pose and rate at t = 0 and t = T from the motion.

Extra checks, not families of the NLP:

- ``stance_slip``: max distance (m) of a stance foot from its foothold by
  Pinocchio forward kinematics (the ``stance`` family has no rows: stance legs
  are the closed-form IK of their footholds, so this is the check of the claim);
- ``zmp_margin``: configured margin minus the signed ZMP margin (m) of
  `analysis.stability.trajectory_zmp`, over the swing phases;
- ``continuity`` (solutions only): jumps of the channels (trunk pose and
  rate, swing joints and rates) across their interior nodes — the collocation
  continuity rows, which are no family; 1e-12 s either side of each node.

Violations are physical: a family's worst violation is max(lower − value,
value − upper) over its rows in the family's own unit, 0 when satisfied.

Configured limits (`verify_limits`): every enforced inequality limit — the ZMP
margin, the reach annulus, joint, velocity and torque limits, the trunk box
and the grip — on two grids: the fine grid above and the output grid (the
`output.dt_s` samples that trajectory_<gait>.npz, the figures and
`zmp_min_margin_m` are made of). Each is reported in its own unit: the ZMP
margin as the smallest margin in mm beside the required one, the reach as the
hip-to-foot distance in mm beyond the annulus (not its square). A limit is
broken when it is exceeded by more than `LIMIT_TOL` = 1e-6 in SI units
(1 µm, 1 µrad, 1 µrad/s, 1 µN·m, 1 µN); the run then exits with status 4
(`experiment.EXIT_LIMIT_BROKEN`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.stability import trajectory_zmp
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory, phase_labels, sample_times
from tripod_opt.ocp.constraints import ConstraintBlock, ConstraintFamily, Reach, Zmp, is_enabled
from tripod_opt.ocp.points import Points, TrunkEnds
from tripod_opt.ocp.problem import GaitOcp

SWITCH_EPS_S = 1e-12  # the ending phase is evaluated this much before its end
EXTRA_UNITS = {"stance_slip": "m", "zmp_margin": "m", "continuity": "m, rad, m/s, rad/s"}
LIMIT_TOL = 1e-6  # SI units of each limit: beyond this a configured limit counts as broken
LIMIT_FAMILIES = ("zmp", "reach", "joint_limits", "velocity_limits", "torque_limits", "trunk_bounds", "grip")
DISPLAY = {"zmp_margin": ("mm", 1e3), "reach": ("mm", 1e3)}  # limit → (unit shown, factor from SI)

Motion = Callable[[np.ndarray], Trajectory]


@dataclass(frozen=True)
class FamilyCheck:
    """Worst violation of one family on the fine grid."""

    family: str
    violation: float  # worst violation in physical units (`unit`), 0 when satisfied
    phase: int  # where the worst row is (the tightest one when satisfied); −1 when no rows
    time_s: float
    points: int  # grid points the family was evaluated at
    label: str = ""  # which rows the worst one belongs to
    worst_excess: float = float("nan")  # max(lower − value, value − upper): negative = slack left
    enforced: bool = True  # the family is switched on in the NLP (extra checks: the family they verify)
    unit: str = ""


@dataclass(frozen=True)
class FineGrid:
    """The fine grid's motion and the numeric points built from it."""

    traj: Trajectory
    points: Points
    contact_forces: np.ndarray  # (K, 3, 2)
    tau_full: np.ndarray  # (K, 9)
    foot_positions_m: np.ndarray  # (K, 3, 2)


def grid_times(gait: Gait, intervals_per_phase: int) -> tuple[np.ndarray, np.ndarray]:
    """Times and phase labels: `intervals_per_phase` uniform intervals per phase, both ends, ends one-sided."""
    times, labels = [], []
    n = intervals_per_phase
    for phase in gait.phases:
        t = phase.start_s + phase.duration_s * np.arange(n + 1) / n
        t[-1] = phase.end_s - SWITCH_EPS_S
        times.append(t)
        labels.append(np.full(t.size, phase.index))
    return np.concatenate(times), np.concatenate(labels)


def fine_grid_times(ocp: GaitOcp, refine: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """`grid_times` with refine × nodes_per_phase intervals per phase."""
    return grid_times(ocp.gait, refine * ocp.transcription.nodes_per_phase)


def sample_points(robot: Robot, gait: Gait, motion: Motion, t: np.ndarray, labels: np.ndarray) -> FineGrid:
    """The motion at times t as numeric Points, with least-Στ² contact forces (module docstring)."""
    traj = motion(t)
    if not np.array_equal(traj.phase, labels):  # a switch time fell on the wrong side of a phase boundary
        raise RuntimeError("verify: grid phase labels disagree with the schedule")
    torques = analyse_torques(robot, traj)
    tau_full = np.hstack([torques.base_residual, torques.tau])  # rnea − Σ Jᵀλ, base rows then joints
    forces = torques.contact_forces.reshape(t.size, 6)  # (x, y) of feet 1–3
    ends = motion(np.array([0.0, gait.cycle_s]))
    points = Points(
        t=t, phase=labels, swing_leg=traj.swing_leg, footholds=traj.footholds, cycle_s=gait.cycle_s,
        q=ca.DM(traj.q.T), v=ca.DM(traj.v.T), a=ca.DM(traj.a.T), tau_full=ca.DM(tau_full.T), forces=ca.DM(forces.T),
        ends=TrunkEnds(ca.DM(ends.q[0, :3]), ca.DM(ends.v[0, :3]), ca.DM(ends.q[1, :3]), ca.DM(ends.v[1, :3])),
    )
    return FineGrid(traj=traj, points=points, contact_forces=torques.contact_forces, tau_full=tau_full,
                    foot_positions_m=torques.foot_positions_m)


def fine_grid(ocp: GaitOcp, x: np.ndarray, refine: int = 10) -> FineGrid:
    """Resample the solution `x` on the fine grid as numeric Points."""
    return sample_points(ocp.robot, ocp.gait, functools.partial(ocp.trajectory, x), *fine_grid_times(ocp, refine))


def _check(family: str, excess: np.ndarray, phase: np.ndarray, time: np.ndarray, labels: list[str],
           enforced: bool, unit: str) -> FamilyCheck:
    """Reduce per-row excesses (lower − value or value − upper, the larger) to a FamilyCheck."""
    excess = np.asarray(excess, float)
    if excess.size == 0:
        return FamilyCheck(family, 0.0, -1, float("nan"), 0, "no rows", float("nan"), enforced, unit)
    ranked = np.where(np.isnan(excess), np.inf, excess)  # NaN (undefined) counts as violated
    k = int(np.argmax(ranked))
    worst = float(ranked[k])
    points = len({(int(p), float(s)) for p, s in zip(phase, time)})
    return FamilyCheck(family, max(worst, 0.0), int(phase[k]), float(time[k]), points, labels[k], worst, enforced,
                       unit)


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def check_blocks(family: str, blocks: Iterable[ConstraintBlock], enforced: bool, unit: str) -> FamilyCheck:
    """Worst row of numeric blocks."""
    excess, phase, time, labels = [], [], [], []
    for block in blocks:
        excess.append(block.excess(np.array(block.expr, dtype=float).ravel()))
        phase.append(block.phase)
        time.append(block.time_s)
        labels.extend(block.row_label(k) for k in range(block.size))
    return _check(family, _cat(excess), _cat(phase), _cat(time), labels, enforced, unit)


def verify_motion(robot: Robot, gait: Gait, families: Iterable[ConstraintFamily], enabled: set[str], motion: Motion,
                  t: np.ndarray, labels: np.ndarray) -> tuple[dict[str, FamilyCheck], FineGrid]:
    """Every family (at its exact limits) and the extra checks on the motion at times t; and the points used."""
    families = tuple(families)
    grid = sample_points(robot, gait, motion, t, labels)
    pts, traj = grid.points, grid.traj
    out = {f.name: check_blocks(f.name, f.exact().all_blocks(pts), f.name in enabled, f.unit) for f in families}

    slip = np.linalg.norm(grid.foot_positions_m - traj.footholds, axis=-1)
    rows, legs = np.nonzero(traj.stance)
    out["stance_slip"] = _check("stance_slip", slip[rows, legs], traj.phase[rows], traj.t[rows],
                                [f"leg {leg + 1} foot from its foothold" for leg in legs], "stance" in enabled,
                                EXTRA_UNITS["stance_slip"])
    zmp_family = next((f for f in families if isinstance(f, Zmp)), None)
    if zmp_family is not None:
        zmp = trajectory_zmp(traj.swing_leg, traj.footholds, grid.contact_forces)
        rows = np.flatnonzero(traj.swing_leg > 0)
        margin = zmp_family.margin_m
        out["zmp_margin"] = _check("zmp_margin", margin - zmp.margin_m[rows], traj.phase[rows], traj.t[rows],
                                   [f"ZMP margin below {margin:g} m (swing leg {traj.swing_leg[k]})" for k in rows],
                                   zmp_family.name in enabled, EXTRA_UNITS["zmp_margin"])
    return out, grid


def verify_solution(ocp: GaitOcp, x: np.ndarray, refine: int = 10) -> dict[str, FamilyCheck]:
    """Worst violation of every family of `ocp` (switched-off ones flagged), the extra checks and continuity."""
    enabled = {f.name for f in ocp.families if is_enabled(ocp.cfg, f)}
    checks, _ = verify_motion(ocp.robot, ocp.gait, ocp.families, enabled, functools.partial(ocp.trajectory, x),
                              *fine_grid_times(ocp, refine))
    checks["continuity"] = _continuity(ocp, x)
    return checks


def _continuity(ocp: GaitOcp, x: np.ndarray) -> FamilyCheck:
    """Jumps |q(t⁺) − q(t⁻)|, |v(t⁺) − v(t⁻)| of the channels at their interior nodes (the NLP's defect rows).

    Trunk coordinates at every interior trunk node; swing joints at the nodes inside their phase (at a
    phase switch a leg changes from swing to stance definition and is covered by the ``swing`` family).
    """
    excess, phase, time, labels = [], [], [], []
    for cid, ch in ocp.channels.items():
        nodes = ch.grid.node_times[1:-1]
        if nodes.size == 0:
            continue
        right = ocp.trajectory(x, nodes)
        left = ocp.trajectory(x, nodes - SWITCH_EPS_S)
        cols = ch.rows
        jump = np.maximum(np.abs(right.q[:, cols] - left.q[:, cols]).max(axis=1),
                          np.abs(right.v[:, cols] - left.v[:, cols]).max(axis=1))
        excess.append(jump)
        phase.append(right.phase)
        time.append(nodes)
        labels.extend([f"{cid} channel at a node"] * nodes.size)
    return _check("continuity", _cat(excess), _cat(phase), _cat(time), labels, True, EXTRA_UNITS["continuity"])


def verification_table(checks: dict[str, FamilyCheck]) -> str:
    """Markdown table: one row per family, worst violation with its unit and where it is."""
    lines = [
        "| check | enforced | points | worst violation | unit | phase | t (s) | rows |",
        "| --- | --- | ---: | ---: | --- | ---: | ---: | --- |",
    ]
    for name, c in checks.items():
        where = ("—", "—") if c.phase < 0 else (str(c.phase), f"{c.time_s:.4f}")
        lines.append(f"| {name} | {'yes' if c.enforced else 'no'} | {c.points} | {c.violation:.3g} | {c.unit} |"
                     f" {where[0]} | {where[1]} | {c.label} |")
    return "\n".join(lines) + "\n"


def verification_summary(checks: dict[str, FamilyCheck]) -> dict:
    """JSON-ready form of the checks for summary.json."""
    return {
        name: {"violation": c.violation, "unit": c.unit, "phase": c.phase,
               "time_s": None if c.phase < 0 else c.time_s, "points": c.points, "rows": c.label,
               "enforced": c.enforced}
        for name, c in checks.items()
    }


@dataclass(frozen=True)
class LimitCheck:
    """One configured limit on one grid: how far beyond it the motion goes (SI units; ≤ 0 when held)."""

    limit: str  # "zmp_margin", or the family name
    grid: str  # "fine" (refine × the collocation grid) or "output" (the output.dt_s samples)
    excess: float  # worst amount beyond the limit, SI (`unit`); negative: held with that much to spare
    unit: str
    phase: int
    swing_leg: int
    time_s: float
    label: str
    required_m: float | None = None  # ZMP: the configured margin
    reached_m: float | None = None  # ZMP: the smallest margin on the grid

    @property
    def broken(self) -> bool:
        return not self.excess <= LIMIT_TOL  # NaN (an undefined ZMP) is broken

    def as_dict(self) -> dict:
        unit, factor = DISPLAY.get(self.limit, (self.unit, 1.0))
        out = {"limit": self.limit, "grid": self.grid, "broken": self.broken, "excess": self.excess * factor,
               "unit": unit, "phase": self.phase, "swing_leg": self.swing_leg, "time_s": self.time_s,
               "rows": self.label}
        if self.required_m is not None:
            out.update(required=self.required_m * factor, reached=self.reached_m * factor)
        return out

    def text(self) -> str:
        unit, factor = DISPLAY.get(self.limit, (self.unit, 1.0))
        where = f"in phase {self.phase} (swing leg {self.swing_leg or 'none'}) at t = {self.time_s:.3f} s"
        grid = "the output grid (output.dt_s)" if self.grid == "output" else "the fine grid"
        if self.required_m is not None:
            what = (f"smallest ZMP margin {self.reached_m * factor:.3f} {unit} against {self.required_m * factor:g} "
                    f"{unit} required")
        else:
            what = f"{self.label} beyond its limit by {self.excess * factor:.3g} {unit}"
        return f"{self.limit} on {grid}: {what}, {where}"


def _from_family_check(limit: str, check: FamilyCheck, gait: Gait, grid: str, **extra) -> LimitCheck:
    return LimitCheck(limit, grid, check.worst_excess, check.unit, check.phase, gait.phases[check.phase].swing_leg,
                      check.time_s, check.label, **extra)


def _reach_distance(family: Reach, points: Points, gait: Gait, grid: str) -> LimitCheck:
    """The reach rows (distance²) as a distance: √value beyond [√lower, √upper], in m."""
    excess, phase, time, labels = [], [], [], []
    for block in family.exact().all_blocks(points):
        value = np.sqrt(np.maximum(np.array(block.expr, dtype=float).ravel(), 0.0))
        excess.append(np.maximum(np.sqrt(block.lower) - value, value - np.sqrt(block.upper)))
        phase.append(block.phase)
        time.append(block.time_s)
        labels.extend([block.label.replace("distance²", "distance")] * block.size)
    check = _check(family.name, _cat(excess), _cat(phase), _cat(time), labels, True, "m")
    return _from_family_check(family.name, check, gait, grid)


def limit_checks(families: Iterable[ConstraintFamily], enabled: set[str], checks: dict[str, FamilyCheck],
                 grid: FineGrid, gait: Gait, grid_name: str) -> tuple[LimitCheck, ...]:
    """The enforced limits among `families` from the checks `verify_motion` made on `grid`."""
    out = []
    for family in families:
        if family.name not in enabled or family.name not in LIMIT_FAMILIES:
            continue
        if isinstance(family, Zmp):
            check = checks.get("zmp_margin")
            if check is not None and check.points:
                out.append(_from_family_check("zmp_margin", check, gait, grid_name, required_m=family.margin_m,
                                              reached_m=family.margin_m - check.worst_excess))
        elif isinstance(family, Reach):
            out.append(_reach_distance(family, grid.points, gait, grid_name))
        elif checks[family.name].points:
            out.append(_from_family_check(family.name, checks[family.name], gait, grid_name))
    return tuple(out)


@dataclass(frozen=True)
class Verification:
    """A solution's fine-grid checks (`verify_solution`) and its configured limits on both grids."""

    checks: dict[str, FamilyCheck]
    limits: tuple[LimitCheck, ...]

    @property
    def broken(self) -> tuple[LimitCheck, ...]:
        return tuple(limit for limit in self.limits if limit.broken)


def verify_limits(ocp: GaitOcp, x: np.ndarray, output_dt_s: float, refine: int = 10) -> Verification:
    """`verify_solution`, and every enforced limit on the fine grid and on the output grid."""
    enabled = {f.name for f in ocp.families if is_enabled(ocp.cfg, f)}
    motion = functools.partial(ocp.trajectory, x)
    checks, fine = verify_motion(ocp.robot, ocp.gait, ocp.families, enabled, motion, *fine_grid_times(ocp, refine))
    checks["continuity"] = _continuity(ocp, x)
    limits = limit_checks(ocp.families, enabled, checks, fine, ocp.gait, "fine")
    t = sample_times(ocp.gait, output_dt_s)
    limited = [f for f in ocp.families if f.name in enabled and f.name in LIMIT_FAMILIES]
    out_checks, output = verify_motion(ocp.robot, ocp.gait, limited, enabled, motion, t, phase_labels(ocp.gait, t)[0])
    return Verification(checks, limits + limit_checks(limited, enabled, out_checks, output, ocp.gait, "output"))


def limits_summary(verification: Verification) -> dict:
    """JSON-ready: whether every configured limit held on both grids, which broke, and every check."""
    return {"held": not verification.broken, "tolerance_si": LIMIT_TOL,
            "broken": [f"{c.limit} ({c.grid} grid)" for c in verification.broken],
            "checks": [c.as_dict() for c in verification.limits]}


def limits_text(broken: Iterable[LimitCheck]) -> str:
    """The lines a run prints on stderr when configured limits are broken."""
    lines = [f"configured limits broken (by more than {LIMIT_TOL:g} in SI units):"]
    lines += [f"  {c.text()}" for c in broken]
    return "\n".join(lines)
