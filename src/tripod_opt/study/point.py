"""One point of a study: a full run (baseline, optimum, verification, servo sizing) from a picklable task.

`run_point` is what a Dask worker executes. It takes the point's experiment table (plain data: a worker may
be another process or another machine) and the warm start its neighbour produced, and returns a picklable
`PointOutcome`: the record the table is made of and the warm start for the point's own neighbours. It never
raises for the point's own sake: bad input (an axis value the config rejects, an unreachable foothold) and
any error become a record with that status and message, so one point never stops a sweep.

Each gait's record has the entries a run writes to summary.json (`gait_summary`, `servo`, `grip` from the
point's `[grip]`) and `grip_free_shear`: the least adhesion with the shear free (any split that balances the
in-plane wrench), which a run does not report. With `[execution]` on, `execution` is the optimum's execution
and Monte Carlo, run in the point's own process.

`solve_point` is the one place that solves a point's OCP given an optional warm start; a faster solver
(one built once per NLP shape and re-used with new parameter values) slots in there.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from dataclasses import dataclass
from typing import Any

from tripod_opt.analysis.grip.gait import least_adhesion_to_hold
from tripod_opt.analysis.grip.summary import grip_entry, least_adhesion_by_phase
from tripod_opt.analysis.metrics import GaitAnalysis, analyse_gait, gait_summary
from tripod_opt.analysis.servo import servo_spec, servo_summary, size_joints
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.sections import Config
from tripod_opt.execution.stage import execute_gaits
from tripod_opt.experiment import Log, OptimalRun, Prepared, prepare, run_optimal
from tripod_opt.model.kinematics import UnreachableError
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import Gait
from tripod_opt.study.spec import point_config
from tripod_opt.study.warm import WarmStart, as_result, mapped_motion, same_schedule, same_timing, warm_start_of

PROGRESS_TOPIC = "tripod-opt-study"  # Dask event topic: a worker announces the point it starts


@dataclass(frozen=True)
class PointTask:
    index: int
    key: str  # config hash
    label: str
    values: dict[str, Any]  # axis field → value
    table: dict  # the full experiment table
    source: str  # the study file (named in error messages)


@dataclass(frozen=True)
class PointOutcome:
    index: int
    key: str
    status: str  # "solved", "unsolved" (IPOPT did not converge: diagnosed), "bad_input", "error"
    record: dict  # JSON-ready: what the table and figures read
    warm: WarmStart | None  # the solution, or the warm start this point inherited when it has none


def _announce(index: int) -> None:
    """Tell the client (progress bar) that the point started; nothing when not on a Dask worker."""
    try:
        from distributed import get_worker

        get_worker().log_event(PROGRESS_TOPIC, {"point": index, "state": "running"})
    except (ImportError, ValueError):
        pass


def solve_point(cfg: Config, prep: Prepared, warm: WarmStart | None, log: Log) -> tuple[OptimalRun, str]:
    """The point's optimum from `warm` and its mode: "primal-dual" (same NLP shape and timing), "motion" (the
    neighbour's motion mapped onto this schedule), or "none" (the baseline; no usable neighbour)."""
    if warm is not None and same_timing(warm, prep.gait):
        try:
            return run_optimal(cfg, prep, log, warm=as_result(warm)), "primal-dual"
        except ValueError as exc:  # another NLP shape (grid, objective terms): fall through to the motion
            log(f"warm start: {exc}; starting from the neighbour's motion instead")
    if warm is not None and same_schedule(warm, prep.gait):
        start = (f"point {warm.from_point}", mapped_motion(warm, prep.gait))
        return run_optimal(cfg, prep, log, start=start), "motion"
    return run_optimal(cfg, prep, log), "none"


def _quiet(cfg: Config) -> Config:
    """IPOPT silent on the workers unless the experiment asks for its output (it is not part of the result)."""
    return dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, ipopt={"print_level": 0, **cfg.ocp.ipopt}))


def _free_shear(cfg: Config, prep: Prepared, gait: Gait, analysis: GaitAnalysis) -> dict:
    """The least adhesion with any split of the shear: with F_adh = 0 every sample takes the free-shear LP."""
    least = least_adhesion_to_hold(prep.robot, analysis.traj, analysis.torques.contact_forces,
                                   dataclasses.replace(cfg.grip, adhesion_N=0.0))
    return {"least_adhesion_N": float(least.max()),
            "least_adhesion_by_phase_N": least_adhesion_by_phase(gait, analysis.traj, least)}


def _execution(cfg: Config, prep: Prepared, optimal: OptimalRun, log: Log) -> dict | None:
    """With `[execution]` on, the optimum's execution (and its samples, in this worker's process): the
    `execution` entry a run writes to summary.json, for the optimum alone (the baseline does not change along a
    study's axes)."""
    if cfg.execution.mode == "off" or optimal.analysis is None:
        return None
    return execute_gaits(cfg, prep.robot, {"optimal": (prep.gait, optimal.analysis)}, log, workers=1).summary


def _gait_entries(cfg: Config, prep: Prepared, optimal: OptimalRun) -> dict:
    traj = baseline_trajectory(prep.robot, prep.baseline_gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                               cfg.output.dt_s)
    baseline = analyse_gait(prep.robot, "baseline", traj)
    spec = servo_spec(cfg.servo, prep.robot)
    entries = {"baseline": gait_summary(prep.baseline_gait, baseline, None), "optimal": optimal.entry}
    runs = {"baseline": (prep.baseline_gait, baseline)}
    if optimal.analysis is not None:
        runs["optimal"] = (optimal.gait or prep.gait, optimal.analysis)  # the schedule it chose, when free
    for name, (gait, analysis) in runs.items():
        entries[name]["servo"] = servo_summary(spec, size_joints(spec, analysis))
        entries[name]["grip"] = grip_entry(prep.robot, gait, analysis, cfg.grip)[1]  # as summary.json's
        entries[name]["grip_free_shear"] = _free_shear(cfg, prep, gait, analysis)
    return entries


def run_point(task: PointTask, parent: PointOutcome | WarmStart | None = None) -> PointOutcome:
    """Run one point from its neighbour's outcome (or a stored warm start); never raises for the point's sake."""
    _announce(task.index)
    clock = time.perf_counter()
    warm = parent.warm if isinstance(parent, PointOutcome) else parent
    log = Log(echo=None)
    record: dict[str, Any] = {"point": task.index, "config_hash": task.key, "label": task.label,
                              "values": task.values, "config": task.table}
    status, own = "error", None
    try:
        cfg = _quiet(point_config(task.table, task.source))
        prep = prepare(cfg)
        record.update(cycle_s=prep.gait.cycle_s, stride_m=cfg.gait.stride_m,
                      swing_leg_of_phase={str(p.index): p.swing_leg for p in prep.gait.phases},
                      baseline_swing_leg_of_phase={str(p.index): p.swing_leg for p in prep.baseline_gait.phases})
        optimal, mode = solve_point(cfg, prep, warm, log)
        record["warm_start"] = {"from_point": None if mode == "none" else warm.from_point,
                                "from_config_hash": None if mode == "none" else warm.from_key, "mode": mode}
        record["gaits"] = _gait_entries(cfg, prep, optimal)
        execution = _execution(cfg, prep, optimal, log)
        if execution is not None:
            record["execution"] = execution
        if optimal.solved:
            status = "solved"
            chosen = optimal.gait or prep.gait
            record["cycle_s"] = chosen.cycle_s  # free timing may choose another cycle
            own = warm_start_of(task.index, task.key, optimal.result, optimal.analysis.traj, chosen)
        else:
            status = "unsolved"
            record["message"] = optimal.message
    except (ConfigError, UnreachableError, FileNotFoundError) as exc:
        status, record["message"] = "bad_input", str(exc)
    except Exception as exc:  # noqa: BLE001 — a point's own failure is recorded, never raised into the sweep
        record["message"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc()
    record["status"] = status
    record["wall_time_s"] = time.perf_counter() - clock
    record["log"] = log.lines
    return PointOutcome(task.index, task.key, status, record, own if own is not None else warm)
