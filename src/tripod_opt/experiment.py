"""One experiment, end to end: config → robot → gait → baseline / optimum → analysis → files.

`prepare` does every check that can fail on bad input (robot file, footholds
reachable at every phase switch) before any solve; `run_experiment` then
computes the gaits and writes `results/<experiment>/` whole, through
`results.staged_folder`.

Exit statuses (`tripod-opt run`; README "Exit statuses"):

- 0 (`EXIT_OK`): every gait computed, every configured limit held on the
  fine and the output grid (`checks.verify.verify_limits`).
- 1 (`EXIT_UNSOLVED`): no optimum; a finished run whose summary.json says why.
  When IPOPT reports the problem infeasible (`problem.INFEASIBLE`), with a
  diagnosis from the elastic re-solve (which constraint family, phase, time
  and amount); when an iteration or time limit ended IPOPT (`problem.CAPPED`)
  or it failed numerically, with the status, the iterations, the objective
  and the constraint violation reached, and no diagnosis: a cap is not a
  conflict of constraints.
- 2 (`EXIT_BAD_INPUT`): bad input, one line naming the field, nothing written.
- 4 (`EXIT_LIMIT_BROKEN`): an optimum whose motion breaks a configured limit
  (ZMP margin, reach, joint, velocity or torque limits, trunk box, grip) by
  more than 1e-6 in SI units on the fine or the output grid, the points
  between the optimiser's constraint points. The results are written, the
  broken limits flagged in summary.json (`limits`), report.md and on stderr;
  a screened velocity or torque limit that is crossed is first put back into
  the NLP and re-solved (`unscreen`), and a limit crossed between the points is
  re-solved away (`tighten_limits`, at most `ocp.limit_resolves` times: the ZMP
  margin and the box limits); for the reach and the grip a finer
  `ocp.nodes_per_phase` or a larger point buffer is the user's choice.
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

from tripod_opt.analysis.grip import grip_entry
from tripod_opt.analysis.metrics import GaitAnalysis, analyse_gait, gait_summary
from tripod_opt.analysis.servo import servo_spec, servo_summary, size_joints
from tripod_opt.checks.diagnose import Diagnosis, diagnose
from tripod_opt.checks.simulate import SimulationResult, simulate_gaits, simulation_summary
from tripod_opt.checks.verify import (
    LIMIT_TOL,
    Verification,
    limits_summary,
    limits_text,
    verification_summary,
    verify_limits,
)
from tripod_opt.config import Config, ConfigError, GaitConfig, PhaseConfig, replace_section
from tripod_opt.execution.stage import ExecutionResult, check_execution_robot, execute_gaits
from tripod_opt.model.kinematics import UnreachableError
from tripod_opt.model.robot import DEFAULT_URDF, Robot, load_robot
from tripod_opt.motion.baseline import baseline_trajectory, check_footholds
from tripod_opt.motion.gait import Gait, build_gait
from tripod_opt.motion.trajectory import sample_times
from tripod_opt.ocp import continuation
from tripod_opt.ocp.cache import problem_for
from tripod_opt.ocp.coarse import CoarseSolve, solve_coarse
from tripod_opt.ocp.multistart import solve_best_of
from tripod_opt.ocp.problem import GaitOcp, Iteration, OcpResult
from tripod_opt.ocp.warmstart import Motion
from tripod_opt.outputs.execution_report import write_execution
from tripod_opt.outputs.report import report_markdown
from tripod_opt.outputs.results import staged_folder, write_json, write_trajectory

EXIT_OK, EXIT_UNSOLVED, EXIT_BAD_INPUT, EXIT_LIMIT_BROKEN = 0, 1, 2, 4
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


def baseline_gait_config(cfg: Config) -> GaitConfig:
    """The baseline's schedule: the paper's three swing phases of T/3 each, or the experiment's own."""
    if cfg.baseline.schedule == "experiment":
        return cfg.gait
    order = [p.swing_leg for p in cfg.gait.phases if p.swing_leg]
    third = cfg.gait.cycle_s / 3.0
    return dataclasses.replace(cfg.gait, phases=tuple(PhaseConfig(leg, third) for leg in order))


def prepare(cfg: Config) -> Prepared:
    """Load the robot and check every foothold is reachable; raises ConfigError naming the field."""
    robot = load_robot(cfg.urdf_path() or DEFAULT_URDF, cfg.robot.armature_kgm2)
    gait = build_gait(cfg.gait)
    base_gait = build_gait(baseline_gait_config(cfg))
    for g in (gait, base_gait):
        try:
            check_footholds(robot, g, cfg.robot.knee_branch)
        except UnreachableError as exc:
            # at t = 0 the footholds are as configured; later the stride has moved the trunk and the swung feet
            field = f"gait.footholds_m[{exc.leg - 1}]" if not exc.time_s else "gait.stride_m"
            raise ConfigError(field, str(exc)) from None
    if cfg.execution.mode != "off":
        check_execution_robot(cfg, robot, [gait, base_gait])
    return Prepared(robot, gait, base_gait)


def _solver_entry(result) -> dict:
    return {"status": result.status, "iterations": result.iterations, "solve_time_s": result.solve_time_s,
            "bridge_time_s": result.bridge_time_s, "start": result.start}


@dataclass(frozen=True)
class OptimalRun:
    """What `run_optimal` produced: the summary entry, and either the analysis or the diagnosis."""

    entry: dict  # the summary.json entry of the optimum
    analysis: GaitAnalysis | None  # None when the OCP was not solved
    simulations: tuple[SimulationResult, SimulationResult] | None  # open loop, restarted; None if switched off
    diagnosis: Diagnosis | None  # only when IPOPT reported the OCP infeasible
    result: OcpResult | None = None  # the solver's result: x and multipliers, a warm start for a neighbour
    limits_broken: bool = False  # the optimum breaks a configured limit on the fine or the output grid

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


def failure_entry(ocp: GaitOcp, result: OcpResult) -> dict:
    """What ended an unsolved, not infeasible, solve: status, iterations, objective and violation reached."""
    violated = sorted(((v, k) for k, v in result.worst_violation.items() if v > LIMIT_TOL), reverse=True)
    units = {f.name: f.unit for f in ocp.families}
    worst = ", ".join(f"{k} {v:.3g} {units.get(k, '')}".rstrip() for v, k in violated[:3]) or "none"
    row_violation = ocp.row_violation(result.x)
    if result.outcome == "capped":
        cap = {"Maximum_Iterations_Exceeded": f"its iteration limit (max_iter = {ocp.ipopt_options()['max_iter']})",
               "Maximum_CpuTime_Exceeded": "its CPU time limit (max_cpu_time)",
               "Maximum_WallTime_Exceeded": "its wall time limit (max_wall_time)"}[result.status]
        what = f"IPOPT stopped at {cap}"
        advice = "not a conflict of constraints: raise the limit under [ocp.ipopt], or start elsewhere"
    elif result.outcome == "stopped":
        what = "IPOPT was stopped on request (User_Requested_Stop)"
        advice = "no diagnosis"
    else:
        what = f"IPOPT ended with {result.status}"
        advice = "a numerical failure, not a report of infeasibility: no diagnosis"
    text = (f"no optimum: {what} after {result.iterations} iterations; objective {result.objective:.6g} "
            f"(1 = at the initial guess), largest row violation {row_violation:.2e} (scaled rows), worst at the "
            f"constraint points: {worst}; {advice}")
    return {"outcome": result.outcome, "status": result.status, "iterations": result.iterations,
            "objective": result.objective, "row_violation": row_violation, "text": text}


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
    infeasible: bool = False  # IPOPT found `ocp`, the problem with every row, infeasible: diagnose it


def unscreen(prep: Prepared, ocp: GaitOcp, cfg: Config, result: OcpResult, verification: Verification,
             log: Log) -> Unscreened:
    """When a screened family (`ocp.limit_rows = "screened"`: velocity, torque limits out of the NLP) is crossed
    by the optimum, rebuild the NLP with all its rows and solve it from the screened optimum's motion.

    Screening is a bet that these limits do not bind; this is where a lost bet is paid, with one more build and
    solve. When IPOPT finds the problem with every row infeasible, it is returned for the diagnosis (the limits
    cannot hold with the rest); a solve that fails otherwise keeps the screened optimum, whose crossed limits are
    then reported (exit 4)."""
    crossed = _shortfalls(verification, ocp.screened)
    if not crossed:
        return Unscreened(ocp, cfg, result, verification, None)
    log(f"screened limits crossed ({', '.join(f'{k} by {v:.3g}' for k, v in crossed.items())}, SI): rebuilding the "
        "NLP with their rows at every constraint point and solving it from the screened optimum")
    full_cfg = replace_section(cfg, "ocp", limit_rows="all")
    full = GaitOcp(prep.robot, prep.gait, full_cfg, start=("screened optimum", functools.partial(ocp.trajectory,
                                                                                               result.x)),
                   progress=log)
    full.build_solver(hooked=True)
    again = full.solve(progress=iteration_lines(log))
    record = {"crossed": crossed, "status": again.status, "iterations": again.iterations,
              "solve_time_s": again.solve_time_s}
    if again.outcome == "infeasible":
        log.error(f"the problem with all limit rows is infeasible ({again.status})")
        return Unscreened(full, full_cfg, again, verification, record, infeasible=True)
    if not again.success:
        log.error(f"the solve with all limit rows ended with {again.status}; keeping the screened optimum")
        return Unscreened(ocp, cfg, result, verification, record)
    return Unscreened(full, full_cfg, again, verify_limits(full, again.x, cfg.output.dt_s, refine=10), record)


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
        raised.build_solver(warm=True, hooked=True)
        again = raised.solve(warm=result, progress=iteration_lines(log))
        rounds.append({"shortfalls": short, "moved_in": dict(moved), "status": again.status,
                       "iterations": again.iterations, "solve_time_s": again.solve_time_s})
        if not again.success:
            log.error(f"re-solve {len(rounds)} ended with {again.status}; keeping the previous optimum")
            break
        result = again
        verification = verify_limits(ocp, result.x, cfg.output.dt_s, refine=10)  # the configured limits
    return result, verification, rounds


def _diagnosed(ocp: GaitOcp, result: OcpResult, entry: dict, log: Log) -> OptimalRun:
    """The run of an OCP that IPOPT found infeasible: the elastic diagnosis, logged and in the entry."""
    diagnosis = diagnose(ocp, progress=log)
    text = diagnosis.text()
    log.error(text)
    entry.update({"diagnosis": diagnosis.as_dict(), "diagnosis_text": text})
    return OptimalRun(entry, None, None, diagnosis, result)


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


def run_optimal(cfg: Config, prep: Prepared, log: Log, ipopt_log: Path | None = None,
                start: tuple[str, Motion] | None = None, warm: OcpResult | None = None) -> OptimalRun:
    """Solve the OCP; verify and forward-simulate the optimum, or diagnose why there is none.

    `start` replaces the baseline as the initial guess, `warm` is a result of the same NLP shape to start
    from (primal and dual values); the study runner passes a neighbour's solution through them.
    """
    coarse, near_optimum = None, False
    if start is None and warm is None and cfg.ocp.start == "coarse":
        coarse = _coarse_start(cfg, prep, log)
        if coarse.result.success:  # else the baseline, as without a coarse start
            start, near_optimum = (coarse.name, coarse.motion), True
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
        ocp = GaitOcp(prep.robot, prep.gait, cfg, start=start, progress=log, near_optimum=near_optimum)
    build_s = ocp.build_solver(warm=warm is not None, hooked=True)
    solver = "fatrop" if cfg.ocp.route == "fatrop" else "IPOPT"
    log(f"NLP: {ocp.x.numel()} variables, {ocp.g.numel()} constraints; {solver}'s solver "
        f"{'built' if build_s else 'reused'} ({build_s:.2f} s); solving (initial guess: {ocp.guess.source})")
    result, starts = best_of_k(ocp, ocp.solve(warm=warm, progress=iteration_lines(log)), cfg, log)
    continued = continuation.retry(prep.robot, prep.gait, cfg, result, log, iteration_lines(log)) if (
        start is None and warm is None) else None
    if continued is not None and continued.result is not None and continued.result.success:
        ocp, result = continued.ocp, continued.result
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
    if result.outcome == "infeasible":
        return _diagnosed(ocp, result, entry, log)
    if not result.success:
        entry["failure"] = failure_entry(ocp, result)
        log.error(entry["failure"]["text"])
        return OptimalRun(entry, None, None, None, result)
    log(f"verifying on a grid 10x finer than the collocation grid, and the limits on the output grid too "
        f"({cfg.output.dt_s:g} s)")
    verification = verify_limits(ocp, result.x, cfg.output.dt_s, refine=10)
    if ocp.screened:
        entry["solver"]["screened"] = list(ocp.screened)
        after = unscreen(prep, ocp, cfg, result, verification, log)
        if after.record is not None:
            entry["unscreened"] = after.record
        if after.infeasible:
            return _diagnosed(after.ocp, after.result, entry, log)
        ocp, cfg, result, verification = after.ocp, after.cfg, after.result, after.verification  # the inputs if kept
    result, verification, resolves = tighten_limits(ocp, cfg, result, verification, log)
    if resolves or "unscreened" in entry:  # the optimum is the last solve's
        entry.update(cost_terms=result.cost_terms, constraint_point_violation=result.worst_violation)
    if resolves:
        entry["limit_resolves"] = resolves
    traj = ocp.trajectory(result.x, sample_times(prep.gait, cfg.output.dt_s))
    analysis = analyse_gait(prep.robot, "optimal", traj)
    entry.update(gait_summary(prep.gait, analysis, entry["solver"]))
    entry["verification"] = verification_summary(verification.checks)
    entry["limits"] = limits_summary(verification)
    if verification.broken:
        log.error(limits_text(verification.broken))
    broken = bool(verification.broken)
    if not cfg.output.simulate:
        return OptimalRun(entry, analysis, None, None, result, broken)
    dt = cfg.output.simulation_dt_s
    log(f"forward simulation of the optimal torques (RK4, {dt * 1e3:g} ms): open loop, and restarted every 0.1 s")
    motion = functools.partial(ocp.trajectory, result.x)
    open_loop, restarted = simulate_gaits(prep.robot, prep.gait, motion, dt_s=dt, restarts=(None, 0.1))
    entry["forward_simulation"] = {"open_loop": simulation_summary(open_loop),
                                   "restart_every_0.1s": simulation_summary(restarted)}
    return OptimalRun(entry, analysis, (open_loop, restarted), None, result, broken)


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
        if "baseline" in cfg.experiment.gaits or "optimal" in cfg.experiment.gaits:
            log("baseline: LSPB swing, exact stance IK, straight trunk (the paper's scheme)")
            traj = baseline_trajectory(prep.robot, prep.baseline_gait, cfg.robot.knee_branch,
                                       cfg.baseline.blend_fraction, cfg.output.dt_s)
            analysis = analyse_gait(prep.robot, "baseline", traj)
            runs["baseline"] = (prep.baseline_gait, analysis)
            summary["gaits"]["baseline"] = gait_summary(prep.baseline_gait, analysis, None)
        optimal = None
        if "optimal" in cfg.experiment.gaits:
            optimal = run_optimal(cfg, prep, log, ipopt_log=out / "ipopt.log")
            summary["gaits"]["optimal"] = optimal.entry
            if optimal.analysis is not None:
                runs["optimal"] = (prep.gait, optimal.analysis)
            else:
                status = EXIT_UNSOLVED
            if optimal.limits_broken:
                status = EXIT_LIMIT_BROKEN
        log("grip on the wall: least adhesion of every sample, for the [grip] pad and for point feet")
        grips = {name: grip_entry(prep.robot, gait, analysis, cfg.grip) for name, (gait, analysis) in runs.items()}
        for name, (_, entry) in grips.items():
            summary["gaits"][name]["grip"] = entry
        for name, (_, analysis) in runs.items():
            write_trajectory(out / f"trajectory_{name}.npz", analysis)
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
