"""The schedule an optimum chose, fixed: its durations and footholds as a config and a gait, and the fixed problem.

With free timing or footholds (`schedule.py`) the optimiser picks the schedule; everything after the solve —
the fine-grid verification, the limit re-solves, the forward simulation, the grip, the servo sizing and
commands, the figures — is about the motion on that schedule. So the chosen durations and footholds become a
config of their own (`chosen_config`), the problem on it is built with the schedule fixed, and it is solved
from the free optimum (`fix_schedule`): a warm start at an optimum of the same problem restricted to that
schedule, so IPOPT starts with a small barrier and needs a few iterations. From then on a run carries that
fixed problem, and its summary records both (`record`).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tripod_opt.config.sections import Config, PhaseConfig
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait, build_gait
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import Iteration, OcpResult

FREE_START = "free-schedule optimum"


def chosen_config(cfg: Config, gait: Gait) -> Config:
    """`cfg` on the schedule `gait` (chosen durations and footholds), with timing and footholds fixed."""
    phases = tuple(PhaseConfig(p.swing_leg, float(p.duration_s)) for p in gait.phases)
    footholds = tuple(tuple(float(c) for c in foot) for foot in gait.footholds_m)
    ocp = dataclasses.replace(cfg.ocp, timing=dataclasses.replace(cfg.ocp.timing, free=False),
                              footholds=dataclasses.replace(cfg.ocp.footholds, free=False))
    return dataclasses.replace(cfg, gait=dataclasses.replace(cfg.gait, phases=phases, footholds_m=footholds), ocp=ocp)


@dataclass(frozen=True)
class Fixed:
    """The free problem's optimum and the fixed problem on its schedule, solved from it."""

    free_ocp: GaitOcp
    free_result: OcpResult
    cfg: Config  # the chosen schedule's config (timing and footholds fixed)
    gait: Gait
    ocp: GaitOcp
    result: OcpResult

    def record(self) -> dict:
        """summary.json's `gaits.optimal.schedule`: nominal and chosen durations and footholds, the bounds they sit
        on, and the two solves."""
        nominal, chosen = self.free_ocp.gait, self.gait
        return {
            "free_timing": self.free_ocp.schedule.free_timing, "free_footholds": self.free_ocp.schedule.free_feet,
            "nominal_durations_s": [p.duration_s for p in nominal.phases],
            "chosen_durations_s": [p.duration_s for p in chosen.phases],
            "swing_legs": [p.swing_leg for p in chosen.phases],
            "nominal_cycle_s": nominal.cycle_s, "chosen_cycle_s": chosen.cycle_s,
            "nominal_footholds_m": nominal.footholds_m.tolist(), "chosen_footholds_m": chosen.footholds_m.tolist(),
            "active_bounds": self.free_ocp.schedule.active_bounds(chosen),
            "free_solve": {"status": self.free_result.status, "iterations": self.free_result.iterations,
                           "solve_time_s": self.free_result.solve_time_s, "cost_terms": self.free_result.cost_terms},
            "fixed_solve": {"status": self.result.status, "iterations": self.result.iterations,
                            "solve_time_s": self.result.solve_time_s, "cost_terms": self.result.cost_terms},
        }


def fix_schedule(robot: Robot, cfg: Config, ocp: GaitOcp, result: OcpResult, log: Callable[[str], None],
                 progress: Callable[[Iteration], None] | None = None) -> Fixed:
    """The fixed problem on the schedule `result` chose, solved from `result`'s motion."""
    chosen = ocp.chosen_gait(result.x)
    fixed_cfg = chosen_config(cfg, chosen)
    gait = build_gait(fixed_cfg.gait)
    log("chosen schedule: durations " + " / ".join(f"{p.duration_s:.3f}" for p in gait.phases)
        + f" s (cycle {gait.cycle_s:.3f} s), footholds "
        + ", ".join(f"({x:.4f}, {y:.4f})" for x, y in gait.footholds_m) + " m; solving it with the schedule fixed")
    fixed = GaitOcp(robot, gait, fixed_cfg, start=(FREE_START, functools.partial(ocp.trajectory, result.x)),
                    progress=log, near_optimum=True)
    again = fixed.solve(progress=progress)
    log(f"the fixed schedule: {again.status} after {again.iterations} iterations; ∫Στ² "
        f"{again.cost_terms.get('tau_sq', np.nan):.6g} (free problem: {result.cost_terms.get('tau_sq', np.nan):.6g})")
    return Fixed(ocp, result, fixed_cfg, gait, fixed, again)
