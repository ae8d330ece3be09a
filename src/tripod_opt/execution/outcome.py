"""Each sample's verdict: its grip checked at every record of its execution, its first failure, its figures.

The rollout's step checks (ZMP margin below zero, a joint limit crossed, a servo held on its line longer than
`execution.max_saturation_s`, divergence, a foothold out of reach) are joined by the grip: at every record
(about every `output.dt_s`) the grip analysis of the executed state (`analysis.grip.analyse_grip`: the
simulated in-plane forces as the shear, the out-of-plane wrench distributed over the stance feet with the least
adhesion) must find a distribution within the `[grip]` pad's admissible set. Where it needs more than F_adh
the foot with the largest own need fails, by its largest utilisation at F_adh (pull beyond F_adh, friction,
or the centre of pressure outside the pad). The first failure in time is the sample's; it succeeds with none.

Because the executed motion does not depend on F_adh (the feet are pinned; the grip is checked, not
simulated), a sample's `required_adhesion_N` — its largest grip need, when nothing else failed — says at once
for every adhesion whether it would succeed: what the adhesion axis of a design study reads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.grip.gait import analyse_grip
from tripod_opt.analysis.servo import JOINT_LABELS
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.execution.errors import SampleErrors
from tripod_opt.execution.plan import Plan
from tripod_opt.execution.rollout import Event, SampleRun
from tripod_opt.model.robot import BASE_DOF, Robot
from tripod_opt.motion.trajectory import Trajectory

FAILURES = {
    "unreachable": "a foothold out of the leg's reach at t = 0",
    "diverged": "the simulation left the model's domain",
    "grip": "a stance foot's wrench outside the pad's admissible set",
    "zmp": "the ZMP outside the support line (margin below zero)",
    "joint_limit": "a joint limit crossed",
    "saturation": "a servo on its torque line for longer than execution.max_saturation_s",
}
GRIP_LIMITS = ("pull beyond F_adh", "friction", "centre of pressure outside the pad")


@dataclass(frozen=True)
class Outcome:
    """One sample's record (JSON-ready) and its series over the records (K,)."""

    record: dict
    tracking_error_rad: np.ndarray  # max over the joints of |q − q_plan|
    grip_need_N: np.ndarray  # the least adhesion each record needs (NaN where not executed)


def planned_angles(plan: Plan, t: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """The plan's q (K, 9) at the records' times, each in its phase."""
    out = np.full((t.size, 9), np.nan)
    for p in np.unique(phase):
        rows = np.flatnonzero(phase == p)
        out[rows] = plan.at(t[rows], int(p))[0]
    return out


def _grip(robot: Robot, plan: Plan, run: SampleRun, cfg: GripConfig) -> tuple[np.ndarray, Event | None]:
    """The least adhesion of every executed record, and the first grip failure."""
    need = np.full(run.t.size, np.nan)
    rows = np.flatnonzero(np.all(np.isfinite(run.a), axis=1))
    if rows.size == 0:
        return need, None
    swing = np.array([plan.gait.phases[p].swing_leg for p in run.phase[rows]])
    planned = np.stack([plan.gait.phases[p].footholds_end_m for p in run.phase[rows]])
    footholds = np.where(np.isfinite(run.feet[rows]), run.feet[rows], planned)
    traj = Trajectory(run.t[rows], run.q[rows], run.v[rows], run.a[rows], run.phase[rows], swing, footholds)
    grip = analyse_grip(robot, traj, np.nan_to_num(run.forces[rows]), cfg)
    need[rows] = grip.least_adhesion_N
    over = np.flatnonzero(grip.least_adhesion_N > cfg.adhesion_N)
    if over.size == 0:
        return need, None
    k = int(over[0])
    foot = int(np.nanargmax(grip.foot_adhesion_N[k]))
    use = [grip.adhesion_utilisation[k, foot], grip.friction_utilisation[k, foot], grip.cop_utilisation[k, foot]]
    limit = int(np.argmax(np.nan_to_num(use, nan=-np.inf, posinf=np.finfo(float).max)))
    return need, Event("grip", float(traj.t[k]), int(traj.phase[k]), foot, float(grip.least_adhesion_N[k]),
                       GRIP_LIMITS[limit])


def failure_entry(plan: Plan, event: Event) -> dict:
    """A failure as summary.json and the per-sample records show it."""
    entry = {"kind": event.kind, "time_s": event.time_s, "phase": event.phase,
             "swing_leg": plan.gait.phases[event.phase].swing_leg, "what": FAILURES[event.kind]}
    if event.kind in ("grip", "unreachable") and event.where is not None:
        entry["foot"] = event.where + 1
    if event.kind in ("joint_limit", "saturation") and event.where is not None:
        entry["joint"] = JOINT_LABELS[event.where]
    if event.kind == "grip":
        entry["limit"] = event.detail
        entry["least_adhesion_N"] = event.value
    elif event.value is not None:
        entry["value"] = event.value
    return entry


def assess(plan: Plan, robot: Robot, run: SampleRun, errors: SampleErrors, cfg: GripConfig) -> Outcome:
    """The verdict and figures of one executed sample (module docstring)."""
    need, grip_event = _grip(robot, plan, run, cfg)
    events = sorted(run.events + ([grip_event] if grip_event else []), key=lambda e: e.time_s)
    planned = planned_angles(plan, run.t, run.phase)
    error = run.q[:, BASE_DOF:] - planned[:, BASE_DOF:]
    finite = np.all(np.isfinite(error), axis=1)
    worst_need = float(np.nanmax(need)) if np.isfinite(need).any() else np.inf
    others = [e for e in events if e.kind != "grip"]
    record = {
        "sample": errors.index,
        "success": not events,
        "failure": failure_entry(plan, events[0]) if events else None,
        "failures": [failure_entry(plan, e) for e in events],  # the first of each kind, in time order
        "min_zmp_margin_m": run.min_zmp_margin_m,
        "grip_need_N": worst_need,
        "peak_grip_utilisation": worst_need / cfg.adhesion_N if cfg.adhesion_N > 0 else np.inf,
        "required_adhesion_N": worst_need if not others else np.inf,
        "tracking_rms_rad": np.sqrt(np.mean(error[finite] ** 2, axis=0)).tolist() if finite.any() else [np.nan] * 6,
        "max_tracking_error_rad": float(np.abs(error[finite]).max()) if finite.any() else np.inf,
        "saturated_s": run.saturated_s.tolist(),
        "longest_saturation_s": run.longest_saturation_s.tolist(),
        "delay_s": errors.delay_s,
    }
    return Outcome(record, np.abs(error).max(axis=1), need)
