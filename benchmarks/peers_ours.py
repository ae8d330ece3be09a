"""The adapter of `benchmarks/peers.py` to tripod_opt: every call into the package, and nothing else.

The other peers modules (`peers_model`, `peers_csqp`, `peers_table`) and the script do not import tripod_opt;
re-point these functions when the package moves. Our OCP, the baseline, our analysis and our verification
of any sampled motion, and the robot's model with the planar base split for Crocoddyl.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness import quiet_stdout
from tripod_opt.analysis.dynamics import analyse_torques as _analyse_torques
from tripod_opt.analysis.metrics import analyse_gait as _analyse_gait
from tripod_opt.analysis.metrics import gait_summary as _gait_summary
from tripod_opt.checks.verify import grid_times as _grid_times
from tripod_opt.checks.verify import verify_motion as _verify_motion
from tripod_opt.checks.verify import verify_solution as _verify_solution
from tripod_opt.config.load import load_config as _load_config
from tripod_opt.model.kinematics import reach_bounds_m as _reach_bounds_m
from tripod_opt.model.point_dynamics import split_planar_base as _split_planar_base
from tripod_opt.model.robot import load_robot as _load_robot
from tripod_opt.motion.baseline import baseline_trajectory as _baseline_trajectory
from tripod_opt.motion.gait import build_gait as _build_gait
from tripod_opt.motion.trajectory import Trajectory as _Trajectory
from tripod_opt.motion.trajectory import sample_times as _sample_times
from tripod_opt.ocp.constraints import build_families as _build_families
from tripod_opt.ocp.constraints import is_enabled as _is_enabled
from tripod_opt.ocp.problem import GaitOcp as _GaitOcp


@dataclass(frozen=True)
class Problem:
    """The experiment as both solvers read it: config, robot and phase schedule."""

    cfg: object
    robot: object
    gait: object


@dataclass(frozen=True)
class OursResult:
    status: str
    iterations: int
    solve_time_s: float
    cost_terms: dict  # our objective's terms at the optimum (SI), e.g. {"tau_sq": ..., "acc_reg": ...}
    objective: float  # Σ weight · term (SI, not normalised)
    motion: object  # t → Trajectory, as the collocation scheme defines the motion
    checks: dict  # tripod_opt.checks.verify.verify_solution on its 10× grid: family → (violation, worst excess)


def load_problem(path: Path) -> Problem:
    cfg = _load_config(path)
    return Problem(cfg, _load_robot(cfg.urdf_path()) if cfg.urdf_path() else _load_robot(), _build_gait(cfg.gait))


def solve_ours(problem: Problem, refine: int) -> OursResult:
    """Build and solve our OCP (IPOPT silent); the motion as a function of time and our own fine-grid checks."""
    cfg = problem.cfg
    cfg = dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, ipopt={**cfg.ocp.ipopt, "print_level": 0}))
    ocp = _GaitOcp(problem.robot, problem.gait, cfg)
    with quiet_stdout():
        result = ocp.solve()
    checks = {name: (c.violation, c.worst_excess) for name, c in _verify_solution(ocp, result.x, refine).items()}
    weights = cfg.ocp.weights
    objective = sum(getattr(weights, name) * value for name, value in result.cost_terms.items())
    return OursResult(result.status, result.iterations, result.solve_time_s, dict(result.cost_terms), objective,
                      lambda t: ocp.trajectory(result.x, np.asarray(t, float)), checks)


def baseline_motion(problem: Problem, t: np.ndarray):
    """The paper's gait on the experiment's schedule at times t: the warm start of our OCP."""
    cfg = problem.cfg
    return _baseline_trajectory(problem.robot, problem.gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                                t=np.asarray(t, float))


def make_trajectory(t, q, v, a, phase, problem: Problem):
    """A Trajectory from samples; `phase` labels each sample (one-sided at a switch, as the fine grid needs)."""
    phases = problem.gait.phases
    swing = np.array([phases[p].swing_leg for p in phase], dtype=int)
    footholds = np.stack([phases[p].footholds_end_m for p in phase])
    return _Trajectory(t=np.asarray(t, float), q=q, v=v, a=a, phase=np.asarray(phase, int), swing_leg=swing,
                       footholds=footholds)


def output_times(problem: Problem) -> np.ndarray:
    return _sample_times(problem.gait, problem.cfg.output.dt_s)


def analyse(problem: Problem, name: str, traj) -> dict:
    """Our analysis of a sampled motion: its summary.json entry."""
    return _gait_summary(problem.gait, _analyse_gait(problem.robot, name, traj))


def torques_of(problem: Problem, traj) -> np.ndarray:
    """(K, 6) joint torques of a motion with the least-Στ² stance forces (our analysis)."""
    return _analyse_torques(problem.robot, traj).tau


def check_trajectory(problem: Problem, sample, t: np.ndarray, labels: np.ndarray) -> dict:
    """Our verification (`tripod_opt.checks.verify.verify_motion`) of any motion `sample(t, phase)` at times t.

    Every constraint family of the config at its exact limits (no point buffers), on the motion's points with
    least-Στ² forces and τ, plus verify's stance-slip and ZMP-margin checks. Returns family → (violation ≥ 0,
    worst excess = max(lower − value, value − upper), signed; undefined rows count as violated, as in verify).
    """
    cfg, robot, gait = problem.cfg, problem.robot, problem.gait
    families = _build_families(cfg, robot, gait)
    enabled = {f.name for f in families if _is_enabled(cfg, f)}
    checks, _ = _verify_motion(robot, gait, families, enabled, lambda times: sample(times, gait.phase_index_at(times)),
                               t, labels)
    return {name: (c.violation, c.worst_excess) for name, c in checks.items()}


def crocoddyl_model(problem: Problem):
    """The robot's Pinocchio model with the planar base split into PX, PY, RZ (same q, derivative-safe)."""
    return _split_planar_base(problem.robot.model)


def reach_knee_bounds(problem: Problem, leg: int) -> tuple[float, float]:
    """|θ_knee| range equivalent to the reach annulus (|L1 − L2| + ε ≤ |foot − hip| ≤ L1 + L2 − ε) of a leg."""
    geo = problem.robot.legs[leg]
    inner, outer = _reach_bounds_m(geo)
    eps = problem.cfg.reach.epsilon_m
    l1, l2 = geo.thigh_m, geo.shank_m
    cos_of = lambda r: float(np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0))  # noqa: E731
    return float(np.arccos(cos_of(outer - eps))), float(np.arccos(cos_of(inner + eps)))



def fine_grid(problem: Problem, refine: int) -> tuple[np.ndarray, np.ndarray]:
    """refine × nodes_per_phase intervals per phase, both ends, a phase's end one-sided (verify's own grid)."""
    return _grid_times(problem.gait, refine * problem.cfg.ocp.nodes_per_phase)
