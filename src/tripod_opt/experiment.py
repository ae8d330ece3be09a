"""One experiment, end to end: config → robot → gait → baseline / optimum → analysis → files.

`prepare` does every check that can fail on bad input (robot file, footholds
reachable at every phase switch) before any solve; `run_experiment` then
computes the gaits and writes `results/<experiment>/` whole, through
`results.staged_folder`.

Exit statuses (`tripod-opt run`; README "Exit statuses"):

- 0 (`EXIT_OK`): every gait computed, every configured limit held on the
  fine and the output grid (`checks.verify.verify_limits`).
- 1 (`EXIT_UNSOLVED`): no optimum; a finished run whose summary.json says why.
  However the solve ended (IPOPT's infeasibility verdict, a failed restoration, a cap, the watchdog's stall
  or divergence stop, a numerical failure), the elastic problem decides (`checks.recovery.settle`): slack
  needed — infeasible, with the diagnosis (family, phase, time, amount); none — feasible, solved once more
  from the feasible point unless a cap the user set ended it, and when that fails too the feasible point is
  written as `start_optimal.npz` for the next run (`ocp.start = "file"`); no elastic optimum — undecided.
- 2 (`EXIT_BAD_INPUT`): bad input, one line naming the field, nothing written; a servo calibration that
  cannot command the baseline is bad input too (`prepare`: the baseline's motion follows from the config).
- 4 (`EXIT_LIMIT_BROKEN`): an optimum whose motion breaks a configured limit
  (ZMP margin, reach, joint, velocity or torque limits, trunk box, grip) by
  more than 1e-6 in SI units on the fine or the output grid, the points
  between the optimiser's constraint points. The results are written, the
  broken limits flagged in summary.json (`limits`), report.md and on stderr;
  a screened velocity or torque limit that is crossed is first put back into
  the NLP and re-solved (`unscreen`), and a limit crossed between the points is
  re-solved away (`tighten_limits`, at most `ocp.limit_resolves` times: the ZMP
  margin and the box limits); for the reach and the grip a finer
  `ocp.nodes_per_phase` or a larger point buffer is the user's choice. Also 4: an optimum whose joint angles
  need servo pulses outside `servo.pulse_range_us` (known only after its solve): the run is written without
  the optimum's command files, the joint and the time in summary.json (`commands`), report.md and on stderr.
- 130 (`EXIT_INTERRUPTED`): Ctrl-C. IPOPT stops at once, nothing is written
  and the previous results folder is left as it was.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tripod_opt.analysis.grip.summary import grip_entry
from tripod_opt.analysis.metrics import GaitAnalysis, analyse_gait, gait_summary
from tripod_opt.analysis.servo import servo_spec, servo_summary, size_joints
from tripod_opt.checks.diagnose import Diagnosis
from tripod_opt.checks.recovery import START_FILE, Settled, failure_text, settle
from tripod_opt.checks.simulate import SimulationResult, simulate_gaits, simulation_summary
from tripod_opt.checks.verify import (
    LIMIT_TOL,
    Verification,
    limits_summary,
    limits_text,
    verification_summary,
    verify_limits,
)
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import replace_section
from tripod_opt.config.sections import Config, GaitConfig, PhaseConfig
from tripod_opt.execution.stage import ExecutionResult, check_execution_robot, execute_gaits
from tripod_opt.model.kinematics import UnreachableError
from tripod_opt.model.robot import DEFAULT_URDF, Robot, load_robot
from tripod_opt.motion.baseline import baseline_trajectory, check_footholds
from tripod_opt.motion.gait import Gait, build_gait
from tripod_opt.motion.reachable import TrunkBox, reachable_poses, trunk_path
from tripod_opt.motion.trajectory import retimed, sample_times
from tripod_opt.ocp.cache import problem_for
from tripod_opt.ocp.chosen import fix_schedule
from tripod_opt.ocp.coarse import CoarseSolve, solve_coarse
from tripod_opt.ocp.multistart import solve_best_of
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import Iteration, OcpResult
from tripod_opt.ocp.sensitivity import sensitivities
from tripod_opt.ocp.sensitivity import summary as sensitivity_summary
from tripod_opt.ocp.warmstart import Motion
from tripod_opt.outputs.execution_report import write_execution
from tripod_opt.outputs.replay import write_replays
from tripod_opt.outputs.report import report_markdown
from tripod_opt.outputs.results import read_trajectory, staged_folder, write_json, write_trajectory
from tripod_opt.outputs.servo_commands import check_baseline, write_commands

EXIT_OK, EXIT_UNSOLVED, EXIT_BAD_INPUT, EXIT_LIMIT_BROKEN = 0, 1, 2, 4
REACH_START = "baseline scheme on a reachable trunk path"
EXIT_INFEASIBLE = EXIT_UNSOLVED  # the older name: every run without an optimum, diagnosed or not
EXIT_INTERRUPTED = 130  # the shell's status for a command ended by SIGINT


class Log:
    """Progress lines to the console and to the run log."""

    def __init__(self, echo=print):
        self.lines: list[str] = []
        self.echo = echo
        self.start = time.perf_counter()

    def __call__(self, message: str) -> None:
        line = f"[{time.perf_counter() - self.start:7.2f} s] {message}"
        self.lines.append(line)
        if self.echo is not None:
            self.echo(line)

    def error(self, message: str) -> None:
        """A result the user must see (an infeasibility diagnosis): logged, and on stderr even when quiet."""
        self.lines.append(message)
        print(message, file=sys.stderr)


@dataclass(frozen=True)
class Prepared:
    robot: Robot
    gait: Gait  # the experiment's schedule (the optimum's)
    baseline_gait: Gait  # the baseline's schedule
    start: tuple[str, Motion] | None = None  # the OCP's start when not the baseline: `ocp.start_file`, a reach path
    notes: tuple[str, ...] = ()  # what the checks changed, for the log and summary.json
    baseline_skipped: str = ""  # why there is no baseline (it cannot exist; the trunk is free), or ""


def baseline_gait_config(cfg: Config) -> GaitConfig:
    """The baseline's schedule: the paper's three swing phases of T/3 each, or the experiment's own."""
    if cfg.baseline.schedule == "experiment":
        return cfg.gait
    order = [p.swing_leg for p in cfg.gait.phases if p.swing_leg]
    third = cfg.gait.cycle_s / 3.0
    return dataclasses.replace(cfg.gait, phases=tuple(PhaseConfig(leg, third) for leg in order))


def _unreachable(exc: UnreachableError) -> ConfigError:
    # at t = 0 the footholds are as configured; later the stride has moved the trunk and the swung feet
    return ConfigError(f"gait.footholds_m[{exc.leg - 1}]" if not exc.time_s else "gait.stride_m", str(exc))


def prepare(cfg: Config) -> Prepared:
    """Load the robot and check every foothold is reachable; raises ConfigError naming the field.

    On the paper's trunk line, unless the trunk is free (and an optimum asked for): then a foothold the line
    cannot reach is bad input only when no trunk pose within `ocp.trunk`'s bounds reaches it at some switch
    (`motion.reachable`); the OCP then starts from the baseline's scheme along a trunk path through reachable
    poses, and a baseline that cannot exist is skipped, with the reason in the run's record."""
    robot = load_robot(cfg.urdf_path() or DEFAULT_URDF, cfg.robot.armature_kgm2)
    gait = build_gait(cfg.gait)
    base_gait = build_gait(baseline_gait_config(cfg))
    free = cfg.ocp.trunk.mode == "free" and "optimal" in cfg.experiment.gaits
    start, notes, skipped = None, [], ""
    try:
        check_footholds(robot, gait, cfg.robot.knee_branch)
    except UnreachableError as exc:
        if not free:
            raise _unreachable(exc) from None
        start = _reachable_start(cfg, robot, gait)
        notes.append(f"the paper's trunk line cannot hold this schedule ({exc}): the OCP starts from the baseline's "
                     "scheme along a trunk path through reachable poses")
    try:
        check_footholds(robot, base_gait, cfg.robot.knee_branch)
    except UnreachableError as exc:
        if not free:
            raise _unreachable(exc) from None
        skipped = f"the paper's gait cannot exist on its schedule: {exc}"
    if not skipped:
        check_baseline(cfg.servo, base_gait, baseline_motion(cfg, robot, base_gait))  # the calibration holds it
    if cfg.execution.mode != "off":
        check_execution_robot(cfg, robot, [gait] if skipped else [gait, base_gait])
    if cfg.ocp.start == "file":
        start = _start_file(cfg, gait)
    return Prepared(robot, gait, base_gait, start, tuple(notes), skipped)


def _reachable_start(cfg: Config, robot: Robot, gait: Gait) -> tuple[str, Motion]:
    """The start along a trunk path through poses of the trunk box that reach every foot at each switch."""
    tr = cfg.ocp.trunk
    box = TrunkBox(tuple(tr.x_bounds_m), tuple(tr.y_offset_bounds_m), tuple(tr.yaw_bounds_rad))
    try:
        poses = reachable_poses(robot, gait, cfg.robot.knee_branch, box, cfg.ocp.timing.free)
    except UnreachableError as exc:
        raise _unreachable(exc) from None
    path = trunk_path(gait, poses)
    return REACH_START, lambda t: baseline_trajectory(robot, gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                                                      t=t, trunk=path, check=False)


def _start_file(cfg: Config, gait: Gait) -> tuple[str, Motion]:
    """The motion of `ocp.start_file` on the experiment's schedule; ConfigError when it cannot be one."""
    path = cfg.relative_path(cfg.ocp.start_file)
    if not path.is_file():
        raise ConfigError("ocp.start_file", f"no such file: {path}")
    try:
        return f"file {path.name}", retimed(read_trajectory(path), gait)
    except ValueError as exc:
        raise ConfigError("ocp.start_file", str(exc)) from None


def baseline_motion(cfg: Config, robot: Robot, gait: Gait) -> Callable:
    """The paper's gait at any times, as its LSPB swing and stance IK define it."""
    return lambda t: baseline_trajectory(robot, gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction, t=t)


def _solver_entry(result) -> dict:
    return {"status": result.status, "iterations": result.iterations, "solve_time_s": result.solve_time_s,
            "bridge_time_s": result.bridge_time_s, "start": result.start}


@dataclass(frozen=True)
class OptimalRun:
    """What `run_optimal` produced: the summary entry, and either the analysis or the diagnosis."""

    entry: dict  # the summary.json entry of the optimum
    analysis: GaitAnalysis | None  # None when the OCP was not solved
    simulations: tuple[SimulationResult, SimulationResult] | None  # open loop, restarted; None if switched off
    diagnosis: Diagnosis | None  # only when the elastic problem found the OCP infeasible
    result: OcpResult | None = None  # the solver's result: x and multipliers, a warm start for a neighbour
    limits_broken: bool = False  # the optimum breaks a configured limit on the fine or the output grid
    feasible: Callable | None = None  # no optimum, but a feasible point: dt ↦ its Trajectory, written as a start
    motion: Callable | None = None  # t ↦ Trajectory as the transcription defines it (`GaitOcp.trajectory`)
    gait: Gait | None = None  # the optimum's schedule: the experiment's, or the one it chose (free timing, footholds)

    @property
    def solved(self) -> bool:
        return self.analysis is not None

    @property
    def message(self) -> str:
        """Why there is no optimum (the diagnosis, or what ended IPOPT); empty when solved."""
        return self.entry.get("diagnosis_text") or self.entry.get("failure", {}).get("text", "")


def best_of_k(ocp: GaitOcp, first: OcpResult, cfg: Config, log: Log) -> tuple[OcpResult, dict | None]:
    """`ocp.starts` = K: the best of `first` and K − 1 other starts (`ocp.multistart`), and their record.

    A first start that was not the baseline (a neighbour's solution in a sweep) and failed is always followed
    by the baseline, so a bad warm start alone never makes a point fail. K = 1 otherwise returns `first`.
    """
    count = cfg.ocp.starts
    if count == 1 and not first.success and first.start != "baseline":
        count = 2
    if count == 1:
        return first, None
    best = solve_best_of(ocp, first, count, log)
    summary = best.summary()
    log(f"best of {count} starts: {summary['best']} ({summary['reached_best']} reached it)")
    return best.best, summary


def iteration_lines(log: Log, every: int = 5) -> Callable[[Iteration], None]:
    """A solve's progress hook: one log line every `every` IPOPT iterations."""
    def report(it: Iteration) -> None:
        if it.number % every == 0:
            log(f"IPOPT iteration {it.number:3d}: objective {it.objective:.6g} (1 = at the initial guess), "
                f"largest row violation {it.violation:.1e}, {it.elapsed_s:.2f} s")
    return report


def _worst_at_points(ocp: GaitOcp, result: OcpResult) -> str:
    violated = sorted(((v, k) for k, v in result.worst_violation.items() if v > LIMIT_TOL), reverse=True)
    units = {f.name: f.unit for f in ocp.families}
    return ", ".join(f"{k} {v:.3g} {units.get(k, '')}".rstrip() for v, k in violated[:3]) or "none"


def unsolved_entry(settled: Settled, log: Log, start_file: str = "") -> dict:
    """summary.json's entries of a run without an optimum, and what the user is told (on stderr too): how IPOPT
    ended and what the elastic problem decided (`checks.recovery.failure_text`), with the diagnosis when the
    verdict is infeasible."""
    ocp, result, decision = settled.ocp, settled.result, settled.decision
    text = failure_text(ocp, result, decision, _worst_at_points(ocp, result), start_file)
    entry = {"verdict": decision.verdict, "recovery": settled.record,
             "failure": {"outcome": result.outcome, "status": result.status, "iterations": result.iterations,
                         "objective": result.objective, "row_violation": result.row_violation, "text": text}}
    log.error(text)
    if decision.verdict == "infeasible":
        diagnosis = decision.diagnosis.text()
        log.error(diagnosis)
        entry.update({"diagnosis": decision.diagnosis.as_dict(), "diagnosis_text": diagnosis})
    return entry


# Families whose rows bound the physical value itself, so that moving a row bound by an amount moves the
# motion's limit by that amount (the ZMP's rows are moved through its margin parameter instead).
MOVABLE_ROWS = ("joint_limits", "velocity_limits", "torque_limits", "trunk_bounds")


def _shortfalls(verification: Verification,
                limits: tuple[str, ...] = ("zmp_margin", *MOVABLE_ROWS)) -> dict[str, float]:
    """The largest amount each broken limit among `limits` is exceeded by, on either grid (SI units); by default
    the ones a re-solve can move: the ZMP margin and MOVABLE_ROWS."""
    out: dict[str, float] = {}
    for check in verification.broken:
        if check.limit in limits and check.excess > 0:
            out[check.limit] = max(out.get(check.limit, 0.0), check.excess)
    return out


@dataclass(frozen=True)
class Unscreened:
    """The optimum after `unscreen`: the problem it solves, its config, the result and its verification."""

    ocp: GaitOcp
    cfg: Config
    result: OcpResult
    verification: Verification
    record: dict | None  # for summary.json: None when nothing screened was crossed
    unsolved: Settled | None = None  # the problem with every row is infeasible: the elastic decision on it


def unscreen(prep: Prepared, ocp: GaitOcp, cfg: Config, result: OcpResult, verification: Verification,
             log: Log) -> Unscreened:
    """When a screened family (`ocp.limit_rows = "screened"`: velocity, torque limits out of the NLP) is crossed
    by the optimum, rebuild the NLP with all its rows and solve it from the screened optimum's motion.

    Screening is a bet that these limits do not bind; this is where a lost bet is paid, with one more build and
    solve. When IPOPT finds the problem with every row infeasible, it is returned for the diagnosis (the limits
    cannot hold with the rest); a solve that fails otherwise (after `checks.recovery.settle`) keeps the screened
    optimum, whose crossed limits are then reported (exit 4)."""
    crossed = _shortfalls(verification, ocp.screened)
    if not crossed:
        return Unscreened(ocp, cfg, result, verification, None)
    log(f"screened limits crossed ({', '.join(f'{k} by {v:.3g}' for k, v in crossed.items())}, SI): rebuilding the "
        "NLP with their rows at every constraint point and solving it from the screened optimum")
    full_cfg = replace_section(cfg, "ocp", limit_rows="all")
    full = GaitOcp(prep.robot, prep.gait, full_cfg, start=("screened optimum", functools.partial(ocp.trajectory,
                                                                                               result.x)),
                   progress=log)
    full.build_solver()
    again = settle(prep.robot, prep.gait, full_cfg, full, full.solve(progress=iteration_lines(log)), log,
                   iteration_lines(log))
    record = {"crossed": crossed, "status": again.result.status, "iterations": again.result.iterations,
              "solve_time_s": again.result.solve_time_s, "recovery": again.record}
    if again.decision is not None and again.decision.verdict == "infeasible":
        log.error("the problem with all limit rows is infeasible")
        return Unscreened(again.ocp, full_cfg, again.result, verification, record, unsolved=again)
    if not again.result.success:
        log.error(f"the solve with all limit rows ended with {again.result.status}; keeping the screened optimum")
        return Unscreened(ocp, cfg, result, verification, record)
    return Unscreened(again.ocp, full_cfg, again.result, verify_limits(again.ocp, again.result.x, cfg.output.dt_s,
                                                                       refine=10), record)


def tighten_limits(ocp: GaitOcp, cfg: Config, result: OcpResult, verification: Verification,
                   log: Log) -> tuple[OcpResult, Verification, list[dict]]:
    """Re-solve while a limit breaks between the constraint points (`ocp.limit_resolves` times at most).

    The point rows carry buffers (`ocp.zmp_buffer_m`, `ocp.limit_buffer_rad`); a motion that swings fast
    between the points (a coarse grid, the peak-τ objective) can still cross the limit there. Each round moves
    the broken limits' rows in by twice the shortfall found, accumulated over the rounds: the ZMP margin
    through its NLP parameter, the box families through their row bounds (`GaitOcp.with_rows_moved_in`); the
    same solver, warm-started from the last optimum. The configured limits are then checked again on both
    grids. A round that does not solve ends the loop with the last optimum, whose broken limits are reported.
    """
    rounds: list[dict] = []
    moved: dict[str, float] = {}
    while len(rounds) < cfg.ocp.limit_resolves and (short := _shortfalls(verification)):
        for limit, amount in short.items():
            moved[limit] = moved.get(limit, 0.0) + 2.0 * amount
        log(f"limits crossed between the points ({', '.join(f'{k} by {v:.3g}' for k, v in short.items())}, SI): "
            f"re-solving with their rows moved in ({', '.join(f'{k} {v:.3g}' for k, v in moved.items())}; round "
            f"{len(rounds) + 1} of at most {cfg.ocp.limit_resolves})")
        margin = cfg.stability.zmp_margin_m + moved.get("zmp_margin", 0.0)
        raised = ocp.with_config(replace_section(cfg, "stability", zmp_margin_m=margin)).with_rows_moved_in(moved)
        raised.build_solver(warm=True)
        again = raised.solve(warm=result, progress=iteration_lines(log))
        rounds.append({"shortfalls": short, "moved_in": dict(moved), "status": again.status,
                       "iterations": again.iterations, "solve_time_s": again.solve_time_s})
        if not again.success:
            log.error(f"re-solve {len(rounds)} ended with {again.status}; keeping the previous optimum")
            break
        result = again
        verification = verify_limits(ocp, result.x, cfg.output.dt_s, refine=10)  # the configured limits
    return result, verification, rounds


def _coarse_start(cfg: Config, prep: Prepared, log: Log) -> CoarseSolve:
    """`ocp.start = "coarse"`: the problem on `ocp.coarse_nodes_per_phase` nodes per phase, from the baseline."""
    nodes = cfg.ocp.coarse_nodes_per_phase
    log(f"coarse-to-fine start: the same problem on {nodes} nodes per phase first, from the baseline")
    coarse = solve_coarse(prep.robot, prep.gait, cfg, nodes, progress=iteration_lines(log),
                          build_progress=lambda stage: log(f"coarse {stage}"))
    outcome = "its optimum starts the fine grid" if coarse.result.success else "the fine grid starts from the baseline"
    log(f"coarse grid: {coarse.result.status} after {coarse.result.iterations} iterations, "
        f"{coarse.result.solve_time_s:.2f} s; {outcome}")
    return coarse


def _unsolved(settled: Settled, entry: dict, log: Log, folder: Path | None) -> OptimalRun:
    """The run of an OCP without an optimum: the elastic decision in the entry, the feasible point kept (written
    by `run_experiment` as `folder`/START_FILE)."""
    start_file = "" if settled.feasible_motion is None else str(folder / START_FILE if folder else START_FILE)
    entry.update(unsolved_entry(settled, log, start_file))
    diagnosis = settled.decision.diagnosis if settled.decision.verdict == "infeasible" else None
    return OptimalRun(entry, None, None, diagnosis, settled.result, feasible=settled.feasible_motion)


def run_optimal(cfg: Config, prep: Prepared, log: Log, ipopt_log: Path | None = None,
                start: tuple[str, Motion] | None = None, warm: OcpResult | None = None,
                folder: Path | None = None) -> OptimalRun:
    """Solve the OCP; verify and forward-simulate the optimum, or say why there is none (the elastic decision).

    `start` replaces the baseline as the initial guess, `warm` is a result of the same NLP shape to start
    from (primal and dual values); the study runner passes a neighbour's solution through them. `folder` is the
    results folder the run's files end up in (for the messages).
    """
    coarse, near_optimum, first_start, start_gait = None, False, start is None and warm is None, None
    if first_start and cfg.ocp.start == "coarse":
        coarse = _coarse_start(cfg, prep, log)
        if coarse.result.success:  # else the baseline, as without a coarse start
            start, near_optimum, start_gait = (coarse.name, coarse.motion), True, coarse.schedule
    elif first_start and prep.start is not None:  # `ocp.start = "file"`, or a start the baseline cannot give
        start = prep.start
    log(f"building the OCP: {cfg.ocp.nodes_per_phase} nodes per phase, scheme {cfg.ocp.scheme}, "
        f"trunk {cfg.ocp.trunk.mode}, Hessian {cfg.ocp.hessian}")
    if ipopt_log is not None:
        cfg = dataclasses.replace(cfg, ocp=dataclasses.replace(
            cfg.ocp, ipopt={"output_file": str(ipopt_log), "file_print_level": 5, **cfg.ocp.ipopt}))
    if start is None:  # the baseline start: a problem of the same shape built earlier in this process serves
        ocp, reused = problem_for(prep.robot, prep.gait, cfg, progress=log)
        if reused:
            log("the NLP of this shape is already built in this process: reusing it and its solvers")
    else:
        ocp = GaitOcp(prep.robot, prep.gait, cfg, start=start, progress=log, near_optimum=near_optimum,
                      start_gait=start_gait)
    build_s = ocp.build_solver(warm=warm is not None)
    solver = "fatrop" if cfg.ocp.route == "fatrop" else "IPOPT"
    log(f"NLP: {ocp.x.numel()} variables, {ocp.g.numel()} constraints; {solver}'s solver "
        f"{'built' if build_s else 'reused'} ({build_s:.2f} s); solving (initial guess: {ocp.guess.source})")
    first, starts = best_of_k(ocp, ocp.solve(warm=warm, progress=iteration_lines(log)), cfg, log)
    settled = settle(prep.robot, prep.gait, cfg, ocp, first, log, iteration_lines(log), retry=first_start)
    ocp, result, continued = settled.ocp, settled.result, settled.continued
    log(f"{solver}: {result.status} after {result.iterations} iterations, {result.solve_time_s:.2f} s "
        f"({result.bridge_time_s:.2f} s in the Pinocchio bridge)")
    entry = {"solver": _solver_entry(result), "cost_terms": result.cost_terms,
             "weights": dataclasses.asdict(cfg.ocp.weights), "constraint_point_violation": result.worst_violation}
    if coarse is not None:
        entry["coarse_start"] = coarse.record()
    if starts is not None:
        entry["starts"] = starts
    if continued is not None:
        entry["continuation"] = continued.record
    entry["solver"]["outcome"] = result.outcome
    if settled.record is not None:
        entry["recovery"] = settled.record
    if not result.success:
        return _unsolved(settled, entry, log, folder)
    if ocp.schedule.free:  # the rest of the run is about the motion on the schedule the optimum chose
        fixed = fix_schedule(prep.robot, cfg, ocp, result, log, iteration_lines(log))
        entry["schedule"] = fixed.record()
        again = settle(prep.robot, fixed.gait, fixed.cfg, fixed.ocp, fixed.result, log, iteration_lines(log))
        if not again.result.success:
            return _unsolved(again, entry, log, folder)
        prep, cfg, ocp, result = dataclasses.replace(prep, gait=fixed.gait), fixed.cfg, again.ocp, again.result
        entry.update(cost_terms=result.cost_terms, constraint_point_violation=result.worst_violation)
    log(f"verifying on a grid 10x finer than the collocation grid, and the limits on the output grid too "
        f"({cfg.output.dt_s:g} s)")
    verification = verify_limits(ocp, result.x, cfg.output.dt_s, refine=10)
    if ocp.screened:
        entry["solver"]["screened"] = list(ocp.screened)
        after = unscreen(prep, ocp, cfg, result, verification, log)
        if after.record is not None:
            entry["unscreened"] = after.record
        if after.unsolved is not None:
            return _unsolved(after.unsolved, entry, log, folder)
        ocp, cfg, result, verification = after.ocp, after.cfg, after.result, after.verification  # the inputs if kept
    result, verification, resolves = tighten_limits(ocp, cfg, result, verification, log)
    if resolves or "unscreened" in entry:  # the optimum is the last solve's
        entry.update(cost_terms=result.cost_terms, constraint_point_violation=result.worst_violation)
    if resolves:
        entry["limit_resolves"] = resolves
    costs = sensitivities(ocp, result, (fixed.free_ocp, fixed.free_result) if "schedule" in entry else None)
    entry["sensitivities"] = sensitivity_summary(costs)
    if costs and costs[0].gain_per_unit > 0:
        top = costs[0]
        log(f"costliest limit: {top.limit} ({top.value:g} {top.unit}): loosened by 1 {top.unit} it would lower the "
            f"objective by {top.gain_percent_per_unit:.3g} % of ∫Στ² (dJ*/d(limit), the multipliers)")
    traj = ocp.trajectory(result.x, sample_times(prep.gait, cfg.output.dt_s))
    analysis = analyse_gait(prep.robot, "optimal", traj)
    entry.update(gait_summary(prep.gait, analysis, entry["solver"]))
    entry["verification"] = verification_summary(verification.checks)
    entry["limits"] = limits_summary(verification)
    if verification.broken:
        log.error(limits_text(verification.broken))
    broken = bool(verification.broken)
    motion = functools.partial(ocp.trajectory, result.x)
    if not cfg.output.simulate:
        return OptimalRun(entry, analysis, None, None, result, broken, motion=motion, gait=prep.gait)
    dt = cfg.output.simulation_dt_s
    log(f"forward simulation of the optimal torques (RK4, {dt * 1e3:g} ms): open loop, and restarted every 0.1 s")
    open_loop, restarted = simulate_gaits(prep.robot, prep.gait, motion, dt_s=dt, restarts=(None, 0.1))
    entry["forward_simulation"] = {"open_loop": simulation_summary(open_loop),
                                   "restart_every_0.1s": simulation_summary(restarted)}
    return OptimalRun(entry, analysis, (open_loop, restarted), None, result, broken, motion=motion, gait=prep.gait)


def run_experiment(cfg: Config, results_root: Path, log: Log) -> int:
    """Run every gait of the experiment and write its results folder; returns the exit status."""
    prep = prepare(cfg)
    log(f"experiment {cfg.experiment.name}: robot {prep.robot.urdf_path.name}, "
        f"{len(prep.gait.phases)} phases, cycle {prep.gait.cycle_s:g} s")
    final = Path(results_root) / cfg.experiment.name
    with staged_folder(final) as out:
        runs: dict[str, tuple[Gait, GaitAnalysis]] = {}
        summary: dict = {"experiment": cfg.experiment.name, "config": cfg.source, "gaits": {}}
        status = EXIT_OK
        for note in prep.notes:
            log(note)
        if prep.notes:
            summary["notes"] = list(prep.notes)
        if prep.baseline_skipped:
            log(f"no baseline: {prep.baseline_skipped}")
            summary["gaits"]["baseline"] = {"skipped": prep.baseline_skipped}
        elif "baseline" in cfg.experiment.gaits or "optimal" in cfg.experiment.gaits:
            log("baseline: LSPB swing, exact stance IK, straight trunk (the paper's scheme)")
            traj = baseline_trajectory(prep.robot, prep.baseline_gait, cfg.robot.knee_branch,
                                       cfg.baseline.blend_fraction, cfg.output.dt_s)
            analysis = analyse_gait(prep.robot, "baseline", traj)
            runs["baseline"] = (prep.baseline_gait, analysis)
            summary["gaits"]["baseline"] = gait_summary(prep.baseline_gait, analysis, None)
        optimal = None
        if "optimal" in cfg.experiment.gaits:
            optimal = run_optimal(cfg, prep, log, ipopt_log=out / "ipopt.log", folder=final)
            summary["gaits"]["optimal"] = optimal.entry
            if optimal.analysis is not None:
                runs["optimal"] = (optimal.gait, optimal.analysis)
            else:
                status = EXIT_UNSOLVED
            if optimal.feasible is not None:  # the next run may start from it (`ocp.start = "file"`)
                feasible = optimal.feasible(cfg.output.dt_s)
                write_trajectory(out / START_FILE, analyse_gait(prep.robot, "feasible point", feasible))
            if optimal.limits_broken:
                status = EXIT_LIMIT_BROKEN
        log("grip on the wall: least adhesion of every sample, for the [grip] pad and for point feet")
        grips = {name: grip_entry(prep.robot, gait, analysis, cfg.grip) for name, (gait, analysis) in runs.items()}
        for name, (_, entry) in grips.items():
            summary["gaits"][name]["grip"] = entry
        for name, (_, analysis) in runs.items():
            write_trajectory(out / f"trajectory_{name}.npz", analysis)
        plans = {name: (gait, baseline_motion(cfg, prep.robot, gait) if name == "baseline" else optimal.motion)
                 for name, (gait, _) in runs.items()}
        for name, entry in write_commands(out, cfg.servo, plans, log).items():
            summary["gaits"][name]["commands"] = entry
            status = EXIT_LIMIT_BROKEN if not entry["written"] else status  # only an optimum's: see prepare
        if cfg.output.replay:
            log(f"3-D replays: {', '.join(f'replay_{name}.html' for name in runs)}")
            write_replays(out, prep.robot, runs)
        servo = servo_spec(cfg.servo, prep.robot)
        sizing = {name: (analysis, size_joints(servo, analysis)) for name, (_, analysis) in runs.items()}
        for name, (_, joints) in sizing.items():
            summary["gaits"][name]["servo"] = servo_summary(servo, joints)
        execution = execute_gaits(cfg, prep.robot, runs, log) if cfg.execution.mode != "off" else None
        if execution is not None:
            summary["execution"] = execution.summary
            write_execution(out, execution)
        if cfg.output.figures or cfg.output.animation:
            from tripod_opt.outputs.drawing import draw_all

            gifs, pngs = drawing_jobs(out, cfg, prep.robot, runs, optimal, grips, servo, sizing, execution)
            what = ([f"{len(pngs)} figures"] if pngs else []) + (["the animations"] if gifs else [])
            log("writing " + " and ".join(what))
            draw_all(gifs + pngs)  # the GIFs first: the slowest, and draw_all deals the jobs out round-robin
        else:
            log("no figures: output.figures and output.animation are false")
        summary["exit_status"] = status
        write_json(out / "summary.json", summary)
        (out / "report.md").write_text(report_markdown(summary))
        log(f"results in {final}/")
        (out / "run.log").write_text("\n".join(log.lines) + "\n")
    return status


def drawing_jobs(out: Path, cfg: Config, robot: Robot, runs: dict[str, tuple[Gait, GaitAnalysis]],
                 optimal: OptimalRun | None, grips: dict, servo, sizing: dict,
                 execution: ExecutionResult | None = None) -> tuple[list, list]:
    """The jobs that write a run's GIFs (`output.animation`) and its PNG figures (`output.figures`), as two lists
    for `draw_all`. The drawing modules are imported here only: they are a leaf."""
    from tripod_opt.outputs.animation import write_animation
    from tripod_opt.outputs.execution_figure import execution_figure_jobs
    from tripod_opt.outputs.grip_figure import write_grip_figures
    from tripod_opt.outputs.plots import figure_jobs
    from tripod_opt.outputs.servo_figure import plot_servo
    from tripod_opt.outputs.simulation_figure import plot_simulation

    gifs = [functools.partial(write_animation, out / f"gait_{name}.gif", robot, gait, analysis)
            for name, (gait, analysis) in runs.items()] if cfg.output.animation else []
    if not cfg.output.figures:
        return gifs, []
    jobs = []
    if optimal is not None and optimal.simulations is not None:
        jobs += [functools.partial(plot_simulation, out / f"forward_simulation_{kind}.png", simulation)
                 for kind, simulation in zip(("open_loop", "restarted"), optimal.simulations)]
    jobs += figure_jobs(out, robot, runs, cfg.stability.zmp_margin_m)
    jobs.append(functools.partial(write_grip_figures, out,
                                  {name: (runs[name][0], grip) for name, (grip, _) in grips.items()}))
    if sizing:
        jobs.append(functools.partial(plot_servo, out / "servo.png", servo, sizing))
    if execution is not None:
        jobs += execution_figure_jobs(out, execution)
    return gifs, jobs
