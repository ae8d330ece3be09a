"""The execution stage of a run: every computed gait executed on the execution robot, nominally and, with
`[robustness]`, on the same model-error samples; the summary entry, the files and the figures' data.

`execute_gaits` takes the run's gaits as it computed them (the `Gait` and its `GaitAnalysis`: the schedule is
the run's, never rebuilt from the config) and returns an `ExecutionResult`. Sample k is the same robot, delay
and noise for every gait, so the success rates of the baseline and the optimum compare like with like
(`paired`).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.metrics import GaitAnalysis
from tripod_opt.analysis.servo import servo_spec
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.sections import Config
from tripod_opt.execution.lqr import design_lqr, plan_state
from tripod_opt.execution.monte_carlo import NOMINAL, ChunkResult, ExecutionJob, chunks, execution_robot, run_jobs
from tripod_opt.execution.outcome import FAILURES
from tripod_opt.execution.plan import Grid, Plan, execution_grid
from tripod_opt.execution.rollout import Actuation, SampleRun
from tripod_opt.execution.servo_loop import servo_loop
from tripod_opt.model.kinematics import UnreachableError
from tripod_opt.model.robot import BASE_DOF, DEFAULT_URDF, Robot
from tripod_opt.motion.baseline import check_footholds
from tripod_opt.motion.gait import Gait

SUCCESS_TARGET = 0.95  # the design answer's rate (docs/execution.md "The design answer")


def robot_of(cfg: Config, plan_robot: Robot) -> Robot:
    """The execution robot: `execution.urdf` (else the plan's URDF) with `execution.armature_kgm2`."""
    path = cfg.urdf_path(cfg.execution.urdf) or plan_robot.urdf_path or DEFAULT_URDF
    return execution_robot(str(path), cfg.execution.armature_kgm2)


def check_execution_robot(cfg: Config, plan_robot: Robot, gaits: list[Gait]) -> None:
    """Every foothold of every gait reachable by the execution robot; raises ConfigError naming
    `execution.urdf` (before any solve)."""
    try:
        robot = robot_of(cfg, plan_robot)
        for gait in gaits:
            check_footholds(robot, gait, cfg.robot.knee_branch)
    except (UnreachableError, ValueError) as exc:
        raise ConfigError("execution.urdf", f"the execution robot cannot stand on the plan: {exc}") from None


def actuation_of(cfg: Config, robot: Robot, plan: Plan, grid: Grid) -> Actuation:
    """The servo loop on the `[servo]` line, and the commands: the planned angles, or the LQR's schedule."""
    loop = servo_loop(cfg.execution, servo_spec(cfg.servo, robot))
    if cfg.execution.mode == "position" and cfg.execution.command_period_s == 0:
        return Actuation("position", loop, stage_q=stage_angles(plan, grid))
    if cfg.execution.mode == "position":
        return Actuation("position", loop, command_q=plan_state(plan, grid)[0][:, BASE_DOF:9])
    return Actuation("torque", loop, lqr=design_lqr(robot, plan, grid, cfg.execution), feedback=cfg.execution.feedback)


def stage_angles(plan: Plan, grid: Grid) -> np.ndarray:
    """(G, 3, 6) the plan's joint angles at every step's RK4 stage times, each in the step's phase."""
    times = grid.stage_times()
    out = np.zeros((grid.steps, 3, 6))
    for phase in plan.gait.phases:
        rows = grid.phase_steps(phase.index)
        out[rows] = plan.at(times[rows].ravel(), phase.index)[0][:, BASE_DOF:].reshape(rows.size, 3, 6)
    return out


def sample_arrays(plan: Plan, run: SampleRun) -> dict[str, np.ndarray]:
    """An executed run in the trajectory contract (docs/model.md "Outputs"): τ applied, forces simulated,
    footholds where the stance feet are pinned (a swinging foot: where the plan sends it)."""
    swing = np.array([plan.gait.phases[p].swing_leg for p in run.phase])
    planned = np.stack([plan.gait.phases[p].footholds_end_m for p in run.phase])
    return {"t": run.t, "q": run.q, "v": run.v, "a": run.a, "tau": run.tau, "contact_forces": run.forces,
            "footholds": np.where(np.isfinite(run.feet), run.feet, planned), "phase": run.phase, "swing_leg": swing,
            "zmp_s": run.zmp_s}


@dataclass(frozen=True)
class GaitExecution:
    """One gait's execution: the nominal run, and the samples (sorted by index) with their series."""

    plan: Plan
    nominal: SampleRun
    nominal_record: dict
    records: list[dict]
    t: np.ndarray  # (K,) the records' times
    tracking_error_rad: np.ndarray  # (S, K)
    nominal_tracking_error_rad: np.ndarray  # (K,)
    worst: SampleRun | None
    worst_sample: int | None


@dataclass(frozen=True)
class ExecutionResult:
    gaits: dict[str, GaitExecution]
    summary: dict  # summary.json's "execution"

    def files(self) -> dict[str, dict[str, np.ndarray]]:
        """execution_<gait>.npz and, with samples, execution_<gait>_worst.npz."""
        out = {}
        for name, ex in self.gaits.items():
            out[f"execution_{name}.npz"] = sample_arrays(ex.plan, ex.nominal)
            if ex.worst is not None:
                out[f"execution_{name}_worst.npz"] = sample_arrays(ex.plan, ex.worst)
        return out

    def samples(self) -> dict[str, list[dict]]:
        """Every sample's record per gait (execution_samples.json)."""
        return {name: ex.records for name, ex in self.gaits.items() if ex.records}


def _quantiles(values: list[float]) -> dict:
    x = np.asarray(values, float)
    finite = x[np.isfinite(x)]
    if finite.size == 0:
        return {"p5": None, "median": None, "p95": None, "finite": 0}
    p5, p50, p95 = np.percentile(finite, [5, 50, 95])
    return {"p5": float(p5), "median": float(p50), "p95": float(p95), "finite": int(finite.size)}


def adhesion_for(records: list[dict], rate: float = SUCCESS_TARGET) -> float:
    """The least F_adh [N] at which at least `rate` of the samples would succeed (inf: not reachable with
    adhesion alone, other failures are too many): a quantile of `required_adhesion_N`."""
    need = np.sort(np.array([r["required_adhesion_N"] for r in records], float))
    k = int(np.ceil(rate * need.size)) - 1
    return float(need[k]) if need.size else float("nan")


def gait_summary(records: list[dict], nominal: dict, adhesion_N: float) -> dict:
    """The Monte Carlo figures of one gait."""
    entry: dict = {"nominal": nominal}
    if not records:
        return entry
    first = Counter(r["failure"]["kind"] for r in records if r["failure"])
    commonest = first.most_common(1)
    successes = sum(r["success"] for r in records)
    entry.update({
        "samples": len(records), "successes": successes, "success_rate": successes / len(records),
        "first_failures": dict(first.most_common()),
        "commonest_failure": None if not commonest else {"kind": commonest[0][0], "samples": commonest[0][1],
                                                         "what": FAILURES[commonest[0][0]]},
        "min_zmp_margin_m": _quantiles([r["min_zmp_margin_m"] for r in records]),
        "peak_grip_utilisation": _quantiles([r["peak_grip_utilisation"] for r in records]),
        "max_tracking_error_rad": _quantiles([r["max_tracking_error_rad"] for r in records]),
        "adhesion_for_95pct_N": adhesion_for(records),
        "adhesion_N": adhesion_N,
    })
    return entry


def _paired(a: list[dict], b: list[dict]) -> dict:
    pairs = [(x["success"], y["success"]) for x, y in zip(a, b)]
    return {"both": sum(x and y for x, y in pairs), "only_optimal": sum(y and not x for x, y in pairs),
            "only_baseline": sum(x and not y for x, y in pairs), "neither": sum(not x and not y for x, y in pairs)}


def _settings(cfg: Config, robot: Robot, grids: dict[str, Grid]) -> dict:
    e, r = cfg.execution, cfg.robustness
    loop = servo_loop(e, servo_spec(cfg.servo, robot))
    out = {"mode": e.mode, "robot": str(robot.urdf_path.name), "armature_kgm2": e.armature_kgm2, "dt_s": e.dt_s,
           "command_period_s": e.command_period_s, "max_saturation_s": e.max_saturation_s,
           "integrator": "RK4, fixed step; stance feet pinned (KKT, Baumgarte), plastic touchdown",
           "grip_checked_every_s": {name: g.step * max(1, int(round(cfg.output.dt_s / g.step)))
                                    for name, g in grids.items()}}
    if e.mode == "position":
        out["servo"] = {"loop": e.loop, "kp_Nm_rad": loop.kp_Nm_rad.tolist(), "kd_Nms_rad": loop.kd_Nms_rad.tolist(),
                        "stall_Nm": loop.stall_Nm.tolist(), "no_load_rad_s": loop.no_load_rad_s.tolist(),
                        "proportional_band_rad": e.proportional_band_rad, "dead_band_rad": e.dead_band_rad,
                        "backlash_rad": e.backlash_rad}
    else:
        out["lqr"] = {"feedback": e.feedback, "angle_tolerance_rad": e.lqr_angle_tolerance_rad,
                      "rate_tolerance_rad_s": e.lqr_rate_tolerance_rad_s,
                      "torque_tolerance_Nm": e.lqr_torque_tolerance_Nm}
    if r.samples:
        out["error_model"] = {k: getattr(r, k) for k in ("samples", "seed", "mass_pct", "com_offset_m", "link_length_m",
                                                         "foothold_m", "servo_gain_pct", "command_delay_s",
                                                         "angle_noise_rad")}
    return out


def execute_gaits(cfg: Config, plan_robot: Robot, runs: dict[str, tuple[Gait, GaitAnalysis]],
                  log: Callable[[str], None], workers: int | None = None) -> ExecutionResult:
    """Execute every gait of `runs` (module docstring); `workers` overrides `robustness.workers` (a study point
    runs its samples in its own process)."""
    robot = robot_of(cfg, plan_robot)
    e, r = cfg.execution, cfg.robustness
    plans = {name: Plan.of(name, gait, analysis) for name, (gait, analysis) in runs.items()}
    grids = {name: execution_grid(plan.gait, e.command_period_s, e.dt_s) for name, plan in plans.items()}
    log(f"execution ({e.mode}) on {robot.urdf_path.name}: RK4 {e.dt_s * 1e3:g} ms, commands every "
        f"{e.command_period_s * 1e3:g} ms" + (f"; designing the LQR along {', '.join(plans)}" if e.mode == "torque"
                                               else ""))
    jobs = []
    workers = 1 if not r.samples else r.workers if workers is None else workers  # a cluster only for samples
    for name, plan in plans.items():
        grid = grids[name]
        common = dict(plan=plan, grid=grid, actuation=actuation_of(cfg, robot, plan, grid),
                      urdf=str(robot.urdf_path), armature_kgm2=e.armature_kgm2, robustness=r, grip=cfg.grip,
                      record_every=max(1, int(round(cfg.output.dt_s / grid.step))), max_saturation_s=e.max_saturation_s)
        jobs += [ExecutionJob(samples=chunk, **common) for chunk in chunks(r.samples, workers)]
    if r.samples:
        log(f"execution: {r.samples} model-error samples × {len(plans)} gaits (seed {r.seed}) in {len(jobs)} chunks on "
            + (f"the Dask scheduler {r.scheduler}" if r.scheduler else f"{workers} worker(s)"))
    start = time.perf_counter()
    results = run_jobs(jobs, workers, r.scheduler if r.samples else "", log)
    wall = time.perf_counter() - start
    gaits = {name: _gather(plans[name], [c for c in results if c.gait == name]) for name in plans}
    summary = _settings(cfg, robot, grids)
    summary["gaits"] = {name: gait_summary(g.records, g.nominal_record, cfg.grip.adhesion_N)
                        for name, g in gaits.items()}
    if r.samples:
        count = (r.samples + 1) * len(plans)  # the nominal executions are one more sample each
        sample_time = sum(c.elapsed_s for c in results) / count
        summary.update(wall_time_s=wall, worker_time_per_sample_s=sample_time, workers=workers,
                       cpu_time_per_sample_s=sum(c.cpu_s for c in results) / count)
        if {"baseline", "optimal"} <= set(gaits):
            summary["paired"] = _paired(gaits["baseline"].records, gaits["optimal"].records)
        for name, entry in summary["gaits"].items():
            log(f"execution of the {name}: {entry['successes']} of {entry['samples']} samples succeed "
                f"({100 * entry['success_rate']:.1f} %), commonest first failure: "
                + (entry["commonest_failure"]["kind"] if entry["commonest_failure"] else "none"))
        log(f"execution: {wall:.1f} s wall, {sample_time:.3f} s of worker time per sample and gait "
            f"({summary['cpu_time_per_sample_s']:.3f} s of CPU)")
    for name, g in gaits.items():
        failure = g.nominal_record["failure"]
        log(f"execution of the {name}, nominal: " + ("succeeds" if failure is None else
            f"fails at {failure['time_s']:.3f} s (phase {failure['phase']}): {failure['kind']}"))
    return ExecutionResult(gaits, summary)


def _gather(plan: Plan, parts: list[ChunkResult]) -> GaitExecution:
    """One gait's chunks, in sample order (the nominal first, in the first chunk)."""
    parts = sorted(parts, key=lambda c: c.samples[0])
    first = parts[0]
    nominal = first.samples.index(NOMINAL)
    rows = [(c, i) for c in parts for i, k in enumerate(c.samples) if k != NOMINAL]
    records = [c.records[i] for c, i in rows]
    tracking = np.stack([c.tracking_error_rad[i] for c, i in rows]) if rows else np.zeros((0, first.t.size))
    worst = min((c for c in parts if c.worst is not None), key=lambda c: c.records[c.samples.index(c.worst_sample)]
                ["min_zmp_margin_m"], default=None)
    return GaitExecution(plan, first.nominal, first.records[nominal], records, first.t, tracking,
                         first.tracking_error_rad[nominal], None if worst is None else worst.worst,
                         None if worst is None else worst.worst_sample)
