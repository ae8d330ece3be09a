"""Shared cases of the execution tests: a short baseline cycle (three 0.5 s swings) on the execution robot."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from tripod_opt.analysis.metrics import analyse_gait
from tripod_opt.config.load import parse_config, replace_section
from tripod_opt.config.sections import GaitConfig, PhaseConfig
from tripod_opt.execution.errors import no_errors
from tripod_opt.execution.plan import Plan, execution_grid
from tripod_opt.execution.rollout import Actuation, execute
from tripod_opt.execution.servo_loop import ServoLoop
from tripod_opt.execution.stage import robot_of, stage_angles
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait

SWING_S = 0.5


@functools.cache
def short_case(swing_s: float = SWING_S):
    """(cfg, plan robot, execution robot, Gait, GaitAnalysis, Plan) of the paper's gait with shorter swings."""
    cfg = parse_config({"execution": {"mode": "position"}})
    gait_cfg = dataclasses.replace(GaitConfig(), phases=tuple(PhaseConfig(leg, swing_s) for leg in (1, 2, 3)))
    cfg = dataclasses.replace(cfg, gait=gait_cfg)
    plan_robot = load_robot()
    gait = build_gait(cfg.gait)
    traj = baseline_trajectory(plan_robot, gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction, cfg.output.dt_s)
    analysis = analyse_gait(plan_robot, "baseline", traj)
    return cfg, plan_robot, robot_of(cfg, plan_robot), gait, analysis, Plan.of("baseline", gait, analysis)


def with_execution(cfg, **changes):
    return replace_section(cfg, "execution", **changes)


def grid_of(cfg, plan):
    return execution_grid(plan.gait, cfg.execution.command_period_s, cfg.execution.dt_s)


IDEAL_KP_NM_RAD = 1800.0  # 1e-4 rad of error per 0.18 N m


@functools.cache
def ideal_run():
    """The short case executed by ideal position servos (no dead band, no torque limit, K_p = 1800 N m/rad, the
    SG90's back-EMF as K_d) with the ideal commander (the plan at every RK4 stage, no delay), no model error:
    (cfg, execution robot, plan, run)."""
    cfg, _, robot, _, _, plan = short_case()
    cfg = with_execution(cfg, command_period_s=0.0, dt_s=5e-4)
    grid = grid_of(cfg, plan)
    ideal = ServoLoop(np.full(6, IDEAL_KP_NM_RAD), np.full(6, 0.0172), np.full(6, 1e3), np.full(6, 1e6), 0.0, 0.0)
    run = execute(plan, grid, Actuation("position", ideal, stage_q=stage_angles(plan, grid)), [robot],
                  [no_errors(grid.command_t.size)], record_every=5, max_saturation_s=cfg.execution.max_saturation_s)
    return cfg, robot, plan, run[0]
