"""Fine-grid verification of a solved gait (issue 5): every constraint family re-checked off the nodes.

`verify_solution(ocp, x)` resamples the solution with `ocp.trajectory` — exactly
as the transcription defines the motion between nodes — on a grid `refine`×
finer than the collocation grid (refine × nodes_per_phase intervals per phase,
both ends of every phase included). Each phase's points carry that phase's
label; at a switch time the ending phase is evaluated just before it
(t_end − 1e-12) and the next phase at t_start, so one-sided values at a switch
are both checked.

The checks run the *same* family functions of `constraints.py` as the
optimiser, on a numeric `PointSet` (casadi.DM instead of MX):

- q, v, a from the resampled trajectory;
- the contact forces λ and τ_full = rnea(q, v, a) − Σ J_footᵀ λ from Pinocchio
  (`dynamics.analyse_torques`, λ resolved by least Σ τ² balancing the base rows).
  Between the optimiser's constraint points λ is not defined, so the
  verification picks the least-Σ τ² forces: the ``dynamics`` rows then test
  that the stance feet *can* balance the motion, ``torque_limits`` tests the
  smallest torques that realise it, and ``zmp`` does not depend on the choice
  (s is independent of the free internal force, DESIGN.md);
- ``on_swing_node`` and ``on_trunk_node`` all False: every joint and the trunk
  box are checked at every point (in the NLP their node values are simple bounds);
  ``limit_buffer_rad`` 0: the URDF limits themselves;
- trunk (pose, rate) at t = 0 and t = T from the trajectory when the trunk is free.

Extra checks, not families of the NLP:

- ``stance_slip``: max distance (m) of a stance foot from its foothold by
  Pinocchio forward kinematics (the ``stance`` family has no rows: stance legs
  are the closed-form IK of their footholds, so this is the check of the claim);
- ``zmp_margin``: configured margin minus the signed ZMP margin (m) of
  `stability.trajectory_zmp`, over the swing phases;
- ``continuity``: jumps of the channels (trunk pose and rate, swing joints and
  rates) across their interior nodes — the collocation continuity rows, which
  are no family; 1e-12 s either side of each node.

The ZMP family and margin are checked against the *configured* margin
(`stability.zmp_margin_m`), not the optimiser's buffered one
(margin + `ocp.zmp_buffer_m` at the constraint points).

Violations are physical: a family's worst violation is max(lower − value,
value − upper) over its rows in the rows' own unit (see `UNITS`), 0 when satisfied.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tripod_opt import constraints as cons
from tripod_opt.dynamics import analyse_torques
from tripod_opt.model import BASE_DOF
from tripod_opt.stability import trajectory_zmp
from tripod_opt.trajectory import Trajectory

SWITCH_EPS_S = 1e-12  # the ending phase is evaluated this much before its end

UNITS = {
    "dynamics": "N, N·m",
    "stance": "m",
    "swing": "m, m/s",
    "zmp": "N·m",
    "reach": "m²",
    "joint_limits": "rad",
    "velocity_limits": "rad/s",
    "torque_limits": "N·m",
    "periodic": "m, rad, m/s, rad/s",
    "stance_slip": "m",
    "zmp_margin": "m",
    "trunk_bounds": "m, rad",
    "continuity": "m, rad, m/s, rad/s",
}


@dataclass(frozen=True)
class FamilyCheck:
    """Worst violation of one family on the fine grid."""

    family: str
    violation: float  # worst violation in physical units (see UNITS), 0 when satisfied
    phase: int  # where the worst row is (the tightest one when satisfied); −1 when no rows
    time_s: float
    points: int  # grid points the family was evaluated at
    label: str = ""  # which rows the worst one belongs to
    worst_excess: float = float("nan")  # max(lower − value, value − upper): negative = slack left
    enforced: bool = True  # the family is switched on in the NLP (extra checks: the family they verify)

    @property
    def unit(self) -> str:
        return UNITS.get(self.family, "")


@dataclass(frozen=True)
class FineGrid:
    """The fine grid's motion and the numeric point set built from it."""

    traj: Trajectory
    points: cons.PointSet
    contact_forces: np.ndarray  # (K, 3, 2)
    tau_full: np.ndarray  # (K, 9)
    foot_positions_m: np.ndarray  # (K, 3, 2)


def fine_grid_times(ocp, refine: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Times and phase labels: refine × nodes_per_phase intervals per phase, both ends, ends one-sided."""
    times, labels = [], []
    n = refine * ocp.ocp.nodes_per_phase
    for phase in ocp.gait.phases:
        t = phase.start_s + phase.duration_s * np.arange(n + 1) / n
        t[-1] = phase.end_s - SWITCH_EPS_S
        times.append(t)
        labels.append(np.full(t.size, phase.index))
    return np.concatenate(times), np.concatenate(labels)


def fine_grid(ocp, x: np.ndarray, refine: int = 10) -> FineGrid:
    """Resample the solution `x` on the fine grid and build the numeric PointSet of constraints.py."""
    t, labels = fine_grid_times(ocp, refine)
    traj = ocp.trajectory(x, t)
    if not np.array_equal(traj.phase, labels):  # a switch time fell on the wrong side of a phase boundary
        raise RuntimeError("verify: fine-grid phase labels disagree with the schedule")
    robot, gait = ocp.robot, ocp.gait
    torques = analyse_torques(robot, traj)
    tau_full = np.hstack([torques.base_residual, torques.tau])  # rnea − Σ Jᵀλ, base rows then joints
    forces = torques.contact_forces.reshape(t.size, 6)  # (x, y) of feet 1–3
    trunk_start = trunk_end = None
    if ocp.free_trunk:
        ends = ocp.trajectory(x, np.array([0.0, gait.cycle_s]))
        trunk_start = (ca.DM(ends.q[0, :3]), ca.DM(ends.v[0, :3]))
        trunk_end = (ca.DM(ends.q[1, :3]), ca.DM(ends.v[1, :3]))
    points = cons.PointSet(
        robot=robot, gait=gait, q=ca.DM(traj.q.T), v=ca.DM(traj.v.T), a=ca.DM(traj.a.T),
        tau_full=ca.DM(tau_full.T), forces=ca.DM(forces.T), t=t, phase=labels, swing_leg=traj.swing_leg,
        on_swing_node=np.zeros(t.size, dtype=bool), footholds=traj.footholds,
        trunk_start=trunk_start, trunk_end=trunk_end,
        zmp_margin_m=ocp.cfg.stability.zmp_margin_m, reach_epsilon_m=ocp.cfg.reach.epsilon_m,
        trunk_bounds=_trunk_box(ocp, t) if ocp.free_trunk else None,
        on_trunk_node=np.zeros(t.size, dtype=bool),  # check the trunk box everywhere, nodes included
    )
    return FineGrid(traj=traj, points=points, contact_forces=torques.contact_forces, tau_full=tau_full,
                    foot_positions_m=torques.foot_positions_m)


def _trunk_box(ocp, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tr = ocp.ocp.trunk
    lower = np.array([tr.x_bounds_m[0], tr.y_offset_bounds_m[0], tr.yaw_bounds_rad[0]])
    upper = np.array([tr.x_bounds_m[1], tr.y_offset_bounds_m[1], tr.yaw_bounds_rad[1]])
    return lower, upper, np.array([ocp.gait.paper_trunk(tk)[0][1] for tk in t])


def _row_labels(block: cons.ConstraintBlock) -> list[str]:
    """The block's label per row, with the row's place within its point when a point has several rows."""
    per_point = block.size // max(1, len(set(zip(block.phase.tolist(), block.time_s.tolist()))))
    if per_point <= 1:
        return [block.label] * block.size
    return [f"{block.label} (row {i % per_point + 1} of {per_point})" for i in range(block.size)]


def _check(family: str, excess: np.ndarray, phase: np.ndarray, time: np.ndarray, labels: list[str],
           enforced: bool = True) -> FamilyCheck:
    """Reduce per-row excesses (lower − value or value − upper, the larger) to a FamilyCheck."""
    excess = np.asarray(excess, float)
    if excess.size == 0:
        return FamilyCheck(family, 0.0, -1, float("nan"), 0, "no rows", float("nan"), enforced)
    ranked = np.where(np.isnan(excess), np.inf, excess)  # NaN (undefined) counts as violated
    k = int(np.argmax(ranked))
    worst = float(ranked[k])
    points = len({(int(p), float(s)) for p, s in zip(phase, time)})
    return FamilyCheck(family, max(worst, 0.0), int(phase[k]), float(time[k]), points, labels[k], worst, enforced)


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def verify_solution(ocp, x: np.ndarray, refine: int = 10) -> dict[str, FamilyCheck]:
    """Worst violation of every constraint family, plus the extra checks, on the fine grid.

    Families switched off in the config are checked too, flagged ``enforced=False``.

    `ocp` is the `GaitOcp` that produced `x` (its config decides the families, bounds and margin).
    """
    grid = fine_grid(ocp, x, refine)
    ps, traj = grid.points, grid.traj
    enabled = ocp.ocp.constraints
    out: dict[str, FamilyCheck] = {}
    for family, builder in cons.FAMILIES.items():
        excess, phase, time, labels = [], [], [], []
        for block in builder(ps):
            value = np.array(block.expr, dtype=float).ravel()
            with np.errstate(invalid="ignore"):
                excess.append(np.maximum(block.lower - value, value - block.upper))
            phase.append(block.phase)
            time.append(block.time_s)
            labels.extend(_row_labels(block))
        out[family] = _check(family, _cat(excess), _cat(phase), _cat(time), labels,
                             bool(getattr(enabled, family, False)))

    stance = traj.stance
    slip = np.linalg.norm(grid.foot_positions_m - traj.footholds, axis=-1)
    rows, legs = np.nonzero(stance)
    out["stance_slip"] = _check("stance_slip", slip[rows, legs], traj.phase[rows], traj.t[rows],
                                [f"leg {leg + 1} foot from its foothold" for leg in legs], enabled.stance)

    zmp = trajectory_zmp(traj.swing_leg, traj.footholds, grid.contact_forces)
    rows = np.flatnonzero(traj.swing_leg > 0)
    margin = ocp.cfg.stability.zmp_margin_m
    out["zmp_margin"] = _check("zmp_margin", margin - zmp.margin_m[rows], traj.phase[rows], traj.t[rows],
                               [f"ZMP margin below {margin:g} m (swing leg {traj.swing_leg[k]})" for k in rows],
                               enabled.zmp)

    out["continuity"] = _continuity(ocp, x)
    return out


def _continuity(ocp, x: np.ndarray) -> FamilyCheck:
    """Jumps |q(t⁺) − q(t⁻)|, |v(t⁺) − v(t⁻)| of the channels at their interior nodes (the NLP's defect rows).

    Trunk coordinates at every interior trunk node; swing joints at the nodes inside their phase (at a
    phase switch a leg changes from swing to stance definition and is covered by the ``swing`` family).
    """
    excess, phase, time, labels = [], [], [], []
    for name, ch in ocp.channels.items():
        nodes = ch.grid.node_times[1:-1]
        if nodes.size == 0:
            continue
        if name == "trunk":
            cols = slice(0, 3)
        else:
            leg = ocp.gait.phases[int(name.removeprefix("swing"))].swing_leg
            cols = slice(BASE_DOF + 2 * (leg - 1), BASE_DOF + 2 * leg)
        right = ocp.trajectory(x, nodes)
        left = ocp.trajectory(x, nodes - SWITCH_EPS_S)
        jump = np.maximum(np.abs(right.q[:, cols] - left.q[:, cols]).max(axis=1),
                          np.abs(right.v[:, cols] - left.v[:, cols]).max(axis=1))
        excess.append(jump)
        phase.append(right.phase)
        time.append(nodes)
        labels.extend([f"{name} channel at a node"] * nodes.size)
    return _check("continuity", _cat(excess), _cat(phase), _cat(time), labels)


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


__all__ = ["FamilyCheck", "FineGrid", "fine_grid", "fine_grid_times", "verification_summary", "verification_table",
           "verify_solution"]
