"""Coarse-to-fine start: the problem on fewer nodes per phase, solved first; its optimum starts the fine grid.

IPOPT's iteration count from the baseline grows with the grid (29 iterations at N = 10 nodes per phase, 46 at
N = 80 on `optimal_gait`), while the optimum barely moves with N (∫Στ² within 0.01 % from N = 40 on). The
coarse optimum, resampled exactly as its transcription defines the motion (`GaitOcp.trajectory`,
`warmstart.from_motion`), is then a start close to the fine one; the fine solve begins with a small barrier
parameter (`ipopt.NEAR_OPTIMUM_IPOPT`; fatrop: `stagewise.NEAR_OPTIMUM_FATROP`) so that the solver does not
push it back into the middle of its bounds.
N = 80 then takes 22 iterations: 7.6–7.8 s with the coarse solve, against 13.9–14.9 s from the baseline
(docs/optimisation.md "Coarse-to-fine start").

`ocp.start = "coarse"` uses it for a run (`experiment.run_optimal`); `multistart` uses the same coarse solve
(on half the nodes, from IPOPT's default barrier) as one of its other starts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from tripod_opt.config.sections import Config
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.ocp.cache import problem_for
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import Iteration, OcpResult
from tripod_opt.ocp.warmstart import Motion


def start_name(nodes_per_phase: int) -> str:
    """How a start from the optimum on `nodes_per_phase` nodes per phase is named (`OcpResult.start`)."""
    return f"coarse-to-fine (from N = {nodes_per_phase})"


@dataclass(frozen=True)
class CoarseSolve:
    """The coarse problem's solve and its last iterate as a motion on the schedule (the optimum when `result`
    succeeded)."""

    nodes_per_phase: int
    ocp: GaitOcp
    result: OcpResult

    @property
    def name(self) -> str:
        return start_name(self.nodes_per_phase)

    @property
    def motion(self) -> Motion:
        """The coarse motion, t on its own schedule (`schedule`)."""
        ocp, x = self.ocp, self.result.x
        return lambda t: ocp.trajectory(x, t)

    @property
    def schedule(self) -> Gait:
        """The schedule the coarse motion runs on: with free durations or footholds, the one it chose (the fine
        problem starts there: `GaitOcp(start_gait=...)`), else the gait's."""
        return self.ocp.chosen_gait(self.result.x)

    def record(self) -> dict:
        """The `coarse_start` entry of summary.json."""
        r = self.result
        return {"nodes_per_phase": self.nodes_per_phase, "status": r.status, "success": r.success,
                "iterations": r.iterations, "solve_time_s": r.solve_time_s,
                "tau_sq_N2m2s": r.cost_terms.get("tau_sq")}


def coarse_config(cfg: Config, nodes_per_phase: int) -> Config:
    """`cfg` on `nodes_per_phase` nodes per phase, solved once from the baseline."""
    ocp = dataclasses.replace(cfg.ocp, nodes_per_phase=nodes_per_phase, start="baseline", starts=1)
    return dataclasses.replace(cfg, ocp=ocp)


def solve_coarse(robot: Robot, gait: Gait, cfg: Config, nodes_per_phase: int,
                 progress: Callable[[Iteration], None] | None = None,
                 build_progress: Callable[[str], None] | None = None) -> CoarseSolve:
    """Solve `cfg`'s problem on `nodes_per_phase` nodes per phase from the baseline (a problem of that shape built
    earlier in the process is reused, `cache.problem_for`); `progress` gets IPOPT's iterations, `build_progress`
    the build's stages."""
    ocp, _ = problem_for(robot, gait, coarse_config(cfg, nodes_per_phase), progress=build_progress)
    return CoarseSolve(nodes_per_phase, ocp, ocp.solve(progress=progress))


__all__ = ["CoarseSolve", "coarse_config", "solve_coarse", "start_name"]
