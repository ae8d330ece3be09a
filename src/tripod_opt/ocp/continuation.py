"""Continuation from the ∫Στ² optimum: a second chance for an objective that IPOPT did not solve from the baseline.

The τ² problem is the best-behaved objective: smooth, well scaled, 26 iterations from the baseline on the
default problem. Its optimum is a start from which the other objectives (peak |τ|, the energy, any weighted
sum) are close to their own. It is the last resort of `checks.recovery.settle`: when a run's objective is not
τ² alone, IPOPT gave up on it by itself (not a cap the user set, not a stop on request), the elastic problem
found it feasible and the solve from the elastic problem's feasible point failed too, `retry` solves the same
problem with the τ² objective alone (same `acc_reg`), from the baseline, and then the configured objective
from that optimum resampled (`GaitOcp(start=...)`, `warmstart.from_motion`). The τ² problem comes from
`cache.problem_for`, shared with other runs of the process.

It is a fallback, not the first attempt: with the energy as an epigraph (`costs.Energy`) every objective of
`[ocp.weights]` solves the default problem directly, and neither start wins every time, in iterations or in
the optimum reached (docs/optimisation.md "Robustness").
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass

from tripod_opt.config.sections import Config
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.ocp.cache import problem_for
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import Iteration, OcpResult

START_NAME = "tau_sq optimum (continuation)"
# how a solve may end that another start should not change: a cap the user set, a stop the user asked for
FINAL_OUTCOMES = ("capped", "stopped")


def tau_sq_only(cfg: Config) -> bool:
    w = cfg.ocp.weights
    return w.peak_tau == 0 and w.energy == 0


def applies(cfg: Config, first: OcpResult) -> bool:
    """Whether a failed solve of a feasible problem is retried from the τ² optimum (the elastic problem decides
    feasibility before: `checks.recovery.settle`)."""
    return not first.success and first.outcome not in FINAL_OUTCOMES and not tau_sq_only(cfg)


def tau_sq_config(cfg: Config) -> Config:
    """`cfg` with the objective ∫Στ² alone (weight 1) and the same acceleration regularisation."""
    weights = dataclasses.replace(cfg.ocp.weights, tau_sq=1.0, peak_tau=0.0, energy=0.0)
    return dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, weights=weights))


@dataclass(frozen=True)
class Continued:
    """A retry: the τ² stage's result, and the configured objective's problem and result from its optimum."""

    first_status: str  # the direct solve's status that caused the retry
    tau_sq: OcpResult
    ocp: GaitOcp | None  # None when the τ² stage itself failed (nothing better to start from)
    result: OcpResult | None
    seconds: float

    @property
    def record(self) -> dict:
        """summary.json's `continuation` entry of the optimum."""
        return {"used": self.result is not None and self.result.success, "from": "tau_sq", "reason": self.first_status,
                "tau_sq_stage": {"status": self.tau_sq.status, "iterations": self.tau_sq.iterations,
                                 "solve_time_s": self.tau_sq.solve_time_s},
                "seconds": self.seconds}


def retry(robot: Robot, gait: Gait, cfg: Config, first: OcpResult, log: Callable[[str], None] = print,
          progress: Callable[[Iteration], None] | None = None) -> Continued | None:
    """The configured objective solved from the τ² optimum, when `applies(cfg, first)`; else None."""
    if not applies(cfg, first):
        return None
    started = time.perf_counter()
    log(f"continuation: {first.status} from the baseline; solving the ∫Στ² problem, then the objective from it")
    stage, _ = problem_for(robot, gait, tau_sq_config(cfg), progress=log)
    tau_sq = stage.solve(progress=progress)
    log(f"continuation: ∫Στ² problem {tau_sq.status} after {tau_sq.iterations} iterations")
    if not tau_sq.success:
        return Continued(first.status, tau_sq, None, None, time.perf_counter() - started)
    ocp = GaitOcp(robot, gait, cfg, start=(START_NAME, functools.partial(stage.trajectory, tau_sq.x)), progress=log)
    result = ocp.solve(progress=progress)
    log(f"continuation: the configured objective {result.status} after {result.iterations} iterations")
    return Continued(first.status, tau_sq, ocp, result, time.perf_counter() - started)
