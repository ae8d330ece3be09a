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
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.ocp.constraints import ConstraintBlock, ConstraintFamily, Zmp, is_enabled
from tripod_opt.ocp.points import Points, TrunkEnds
from tripod_opt.ocp.problem import GaitOcp

SWITCH_EPS_S = 1e-12  # the ending phase is evaluated this much before its end
EXTRA_UNITS = {"stance_slip": "m", "zmp_margin": "m", "continuity": "m, rad, m/s, rad/s"}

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
        t=t, phase=labels, swing_leg=traj.swing_leg, footholds=traj.footholds,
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
