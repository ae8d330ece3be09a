"""A solve without an optimum: what the elastic problem decides, and the one more solve a feasible problem gets.

`settle` is called on every solve that ended without an optimum, however it ended (README "Exit statuses"):

1. the elastic problem decides (`diagnose.decide`): infeasible (with the diagnosis), feasible (with a feasible
   point), or undecided (its own budget ran out);
2. a feasible problem that IPOPT gave up on by itself — it stalled or diverged (the watchdog), declared the
   problem infeasible, failed its restoration or numerically — is solved once more from that feasible point,
   and, if that fails too and the objective is not ∫Στ² alone, from the ∫Στ² optimum (`ocp.continuation`);
3. a solve ended by a cap the user set (`max_iter`, `max_cpu_time`, `max_wall_time`) or stopped on request is
   not solved again: it is reported as what it was, with the elastic problem's verdict beside it.

`failure_text` is the one paragraph the user reads about a run without an optimum. The feasible point, when
there is one, is written as `start_optimal.npz`, and the text says how to start the next run from it.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass

from tripod_opt.checks.diagnose import Decision, decide
from tripod_opt.config.sections import Config
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory, sample_times
from tripod_opt.ocp import continuation
from tripod_opt.ocp.continuation import Continued
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import Iteration, OcpResult

FEASIBLE_START = "feasible point of the elastic problem"
START_FILE = "start_optimal.npz"  # the feasible point of an unsolved run, in the results folder

CAPS = {"Maximum_Iterations_Exceeded": "its iteration limit (max_iter = {max_iter})",
        "Maximum_CpuTime_Exceeded": "its CPU time limit (max_cpu_time)",
        "Maximum_WallTime_Exceeded": "its wall time limit (max_wall_time)"}


@dataclass(frozen=True)
class Settled:
    """A solve after `settle`: the problem and result of the optimum (or of the failed first solve), the
    elastic problem's decision (None when the first solve succeeded) and the summary.json record."""

    ocp: GaitOcp
    result: OcpResult
    decision: Decision | None = None
    record: dict | None = None  # summary.json `gaits.optimal.recovery`
    continued: Continued | None = None

    @property
    def feasible_motion(self) -> Callable[[float], Trajectory] | None:
        """The feasible point the decision found, when there is no optimum: dt ↦ its motion sampled every dt on its
        own schedule (with free timing, the one it chose)."""
        if self.result.success or self.decision is None or self.decision.point is None:
            return None
        point_ocp, x = self.decision.point
        return lambda dt: point_ocp.trajectory(x, sample_times(point_ocp.chosen_gait(x), dt))


def _first(result: OcpResult) -> dict:
    return {"status": result.status, "outcome": result.outcome, "iterations": result.iterations,
            "solve_time_s": result.solve_time_s, "row_violation": result.row_violation}


def settle(robot: Robot, gait: Gait, cfg: Config, ocp: GaitOcp, result: OcpResult, log: Callable[[str], None],
           progress: Callable[[Iteration], None] | None = None, retry: bool = True) -> Settled:
    """`result` as it stands when it is an optimum; otherwise the elastic decision and, for a feasible problem
    IPOPT gave up on by itself (and `retry`), one more solve from the feasible point (module docstring)."""
    if result.success:
        return Settled(ocp, result)
    log(f"no optimum: IPOPT ended with {result.status} ({result.outcome}) after {result.iterations} iterations, "
        f"largest row violation {result.row_violation:.2e}; the elastic problem decides whether the rows can hold")
    decision = decide(ocp, result, progress=log, iterations=progress)
    log(decision.text().splitlines()[0])
    record = {"first_solve": _first(result), "decision": decision.as_dict()}
    if decision.verdict != "feasible" or result.outcome in ("capped", "stopped") or not retry:
        return Settled(ocp, result, decision, record)
    point_ocp, x = decision.point
    log(f"the problem is feasible: solving it once more, from the {decision.source}")
    started = time.perf_counter()
    # the point runs on the schedule it chose (with free durations or footholds): the solve starts there
    again_ocp = GaitOcp(robot, gait, cfg, start=(FEASIBLE_START, functools.partial(point_ocp.trajectory, x)),
                        progress=log, start_gait=point_ocp.chosen_gait(x))
    again = again_ocp.solve(progress=progress)
    record["retry"] = {"from": decision.source, **_first(again), "seconds": time.perf_counter() - started}
    log(f"from the feasible point: {again.status} after {again.iterations} iterations")
    if again.success:
        return Settled(again_ocp, again, decision, record)
    continued = continuation.retry(robot, gait, cfg, result, log, progress)
    if continued is not None and continued.result is not None and continued.result.success:
        return Settled(continued.ocp, continued.result, decision, record, continued)
    return Settled(ocp, result, decision, record, continued)


def failure_text(ocp: GaitOcp, result: OcpResult, decision: Decision, worst: str, start_file: str = "") -> str:
    """Why a run has no optimum, in one paragraph: how IPOPT ended, where it stopped, and what the elastic problem
    decided (the diagnosis itself is printed beside it when the verdict is infeasible); `worst` lists the worst
    violations at the constraint points, `start_file` is where the feasible point was written."""
    if result.outcome == "capped":
        what = "IPOPT stopped at " + CAPS[result.status].format(max_iter=ocp.ipopt_options()["max_iter"])
    elif result.outcome == "stopped":
        what = "IPOPT was stopped on request (User_Requested_Stop)"
    elif result.outcome in ("stalled", "diverged"):
        rule = ocp.watchdog_rule()
        what = (f"IPOPT was stopped: it had stalled (no iterate within 1e-2 of feasibility in {rule.window} "
                "iterations)" if result.outcome == "stalled" else
                f"IPOPT was stopped: it diverged (objective or violation past {rule.factor:g} times the start's)")
    else:
        what = f"IPOPT ended with {result.status}"
    text = (f"no optimum: {what} after {result.iterations} iterations; objective {result.objective:.6g} "
            f"(1 = at the initial guess), largest row violation {result.row_violation:.2e} (scaled rows), worst at "
            f"the constraint points: {worst}; ")
    if decision.verdict == "infeasible":
        return text + "the elastic problem needs slack: the constraints cannot all hold (diagnosis below)"
    if decision.verdict == "undecided":
        return text + decision.text()
    how = (f'; start the next run from it with [ocp] start = "file", start_file = "{start_file}"'
           if start_file else "")
    retried = "" if result.outcome in ("capped", "stopped") else ", nor from the feasible point"
    return (text + f"the problem is feasible ({decision.text()}) but IPOPT did not converge{retried}; the "
            f"feasible point ({decision.source}) is kept{how}")
