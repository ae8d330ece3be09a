"""Best of K starts: the gait OCP has local optima (docs/model.md "Numerical notes"), so solve it from several.

`ocp.starts = K` solves the problem from its own start (the baseline, or a neighbour's solution in a sweep)
and from K − 1 others, in this order:

0. the *baseline*, when the problem's own start was something else (a neighbour's solution);
1. *coarse-to-fine*: the same problem on a grid of half the nodes per phase (at least `COARSE_MIN_NODES`),
   solved from the baseline, its solution resampled onto the full grid (`GaitOcp(start=...)`). A coarse grid
   smooths the landscape differently, so it often lands in another basin;
2. *perturbed*: the baseline with smooth random bumps on every swing leg's joints (and on the trunk pose
   when the trunk is free), seeded 1, 2, … so a run is reproducible. A bump is A·sin²(π s) over the phase
   (trunk: over the cycle), zero in value and slope at both ends, so the start keeps the baseline's
   footholds, rest at touch-down and periodicity.

Starts are compared on the physical objective Σ wᵢ·termᵢ (the NLP's own objective is divided by its value at
each start, so its numbers differ between starts). The best successful result is the optimum; a start
"reaches the best" when its objective is within `REACHED_BEST_REL` of it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from tripod_opt.config.sections import Config
from tripod_opt.model.robot import Robot, joint_rows
from tripod_opt.motion.assembly import assemble_phase, stack_rows
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.ocp.coarse import solve_coarse, start_name
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import OcpResult
from tripod_opt.ocp.warmstart import Motion

COARSE_MIN_NODES = 3
SWING_BUMP_RAD = 0.25  # amplitude bound of a swing joint's bump: a sizeable change of the leg's path
TRUNK_BUMP = np.array([0.005, 0.005, 0.1])  # x [m], y [m], yaw [rad]: well inside the default trunk bounds
REACHED_BEST_REL = 1e-3


def physical_objective(cfg: Config, result: OcpResult) -> float:
    """Σ wᵢ·termᵢ in SI units, comparable between starts (unlike `result.objective`, scaled per start)."""
    return float(sum(getattr(cfg.ocp.weights, name) * value for name, value in result.cost_terms.items()))


def _bump(s: np.ndarray, duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sin²(π s) and its first two time derivatives, s = (t − t0) / duration."""
    w = np.pi / duration_s
    return np.sin(np.pi * s) ** 2, w * np.sin(2 * np.pi * s), 2 * w**2 * np.cos(2 * np.pi * s)


def perturbed_baseline(robot: Robot, gait: Gait, knee_branch: Sequence[int], blend_fraction: float, seed: int,
                       free_trunk: bool) -> Motion:
    """The baseline with seeded smooth bumps on the swing joints (and the trunk if free); stance legs by IK."""
    rng = np.random.default_rng(seed)
    swing_amp = rng.uniform(-1.0, 1.0, (len(gait.phases), 2)) * SWING_BUMP_RAD
    trunk_amp = rng.uniform(-1.0, 1.0, 3) * TRUNK_BUMP * float(free_trunk)

    def motion(t: np.ndarray) -> Trajectory:
        base = baseline_trajectory(robot, gait, knee_branch, blend_fraction, t=t)
        trunk = [base.q[:, :3].copy(), base.v[:, :3].copy(), base.a[:, :3].copy()]
        for part, d in zip(trunk, _bump(base.t / gait.cycle_s, gait.cycle_s)):
            part += d[:, None] * trunk_amp
        q, v, a = base.q.copy(), base.v.copy(), base.a.copy()
        for phase in gait.phases:
            rows = np.flatnonzero(base.phase == phase.index)
            if rows.size == 0:
                continue
            swing = None
            if phase.is_swing:
                cols = joint_rows(phase.swing_leg)
                bump = _bump((base.t[rows] - phase.start_s) / phase.duration_s, phase.duration_s)
                swing = tuple(tuple((x[rows, cols] + d[:, None] * swing_amp[phase.index]).T)
                              for x, d in zip((base.q, base.v, base.a), bump))
            parts = assemble_phase(robot, phase, knee_branch, tuple(tuple(x[rows].T) for x in trunk), swing)
            for out, part in zip((q, v, a), parts):
                out[rows] = stack_rows(part, rows.size)
        return dataclasses.replace(base, q=q, v=v, a=a)

    return motion


StartMotion = tuple[Motion, Gait | None]  # a start's motion and the schedule it runs on (None: the gait's own)


def other_starts(ocp: GaitOcp, count: int, baseline: bool) -> list[tuple[str, Callable[[], StartMotion | None]]]:
    """The `count` starts after the problem's own: (name, thunk building the motion and its schedule; None is the
    baseline), each built only when used. `baseline`: the problem's own start was not the baseline, so it comes
    first."""
    cfg, robot, gait = ocp.cfg, ocp.robot, ocp.gait
    out: list[tuple[str, Callable[[], StartMotion | None]]] = [("baseline", lambda: None)] if baseline else []
    coarse_nodes = max(COARSE_MIN_NODES, cfg.ocp.nodes_per_phase // 2)
    if coarse_nodes < cfg.ocp.nodes_per_phase:
        def coarse() -> StartMotion:  # on the schedule the coarse optimum chose, when it is free
            solve = solve_coarse(robot, gait, cfg, coarse_nodes)
            return solve.motion, solve.schedule

        out.append((start_name(coarse_nodes), coarse))
    seed = 1
    while len(out) < count:
        def perturbed(seed: int = seed) -> StartMotion:
            return perturbed_baseline(robot, gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction, seed,
                                      ocp.free_trunk), None

        out.append((f"perturbed baseline (seed {seed})", perturbed))
        seed += 1
    return out[:count]


@dataclass(frozen=True)
class StartRecord:
    """One start's outcome, for summary.json."""

    start: str
    status: str
    success: bool
    objective: float  # physical, Σ wᵢ·termᵢ
    tau_sq_N2m2s: float | None
    iterations: int
    solve_time_s: float


@dataclass(frozen=True)
class BestOfStarts:
    best: OcpResult  # the best successful result; the first start's when none succeeded
    records: tuple[StartRecord, ...]
    best_index: int

    def summary(self) -> dict:
        """The `starts` entry of the optimum: every start, the best, the spread, how many reached the best."""
        solved = [r.objective for r in self.records if r.success]
        best = self.records[self.best_index]
        reached = sum(1 for v in solved if v <= best.objective * (1 + REACHED_BEST_REL))
        spread = {"min": min(solved), "max": max(solved), "max_over_min": max(solved) / min(solved)} if solved else None
        return {"count": len(self.records), "runs": [dataclasses.asdict(r) for r in self.records],
                "best": best.start if best.success else None,
                "best_objective": best.objective if best.success else None,
                "objective_spread": spread, "reached_best": reached, "reached_best_rel_tol": REACHED_BEST_REL,
                "first_start_is_best": self.best_index == 0 and best.success}


def record(cfg: Config, result: OcpResult) -> StartRecord:
    return StartRecord(result.start, result.status, result.success, physical_objective(cfg, result),
                       result.cost_terms.get("tau_sq"), result.iterations, result.solve_time_s)


def solve_best_of(ocp: GaitOcp, first: OcpResult, count: int, log: Callable[[str], None] | None = None
                  ) -> BestOfStarts:
    """`first` (the problem solved from its own start) and count − 1 other starts; the best is kept."""
    results = [first]
    for name, build in other_starts(ocp, count - 1, baseline=first.start != "baseline"):
        if log is not None:
            log(f"start {len(results) + 1} of {count}: {name}")
        built = build()
        start_ocp = GaitOcp(ocp.robot, ocp.gait, ocp.cfg, bridge=ocp.bridge,
                            start=None if built is None else (name, built[0]),
                            start_gait=None if built is None else built[1])
        result = start_ocp.solve()
        if log is not None:
            log(f"  {result.status} after {result.iterations} iterations, objective "
                f"{physical_objective(ocp.cfg, result):.6g}")
        results.append(result)
    records = tuple(record(ocp.cfg, r) for r in results)
    solved = [k for k, r in enumerate(records) if r.success]
    best = min(solved, key=lambda k: records[k].objective) if solved else 0
    return BestOfStarts(results[best], records, best)
