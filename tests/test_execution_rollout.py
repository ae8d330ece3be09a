"""The closed-loop execution: feedback holds the open-loop-unstable swing, an ideal servo reproduces the plan."""

import numpy as np
import pytest

from execution_cases import grid_of, ideal_run, short_case, with_execution
from tripod_opt.checks.simulate import Evaluator, unstable_rate
from tripod_opt.execution.errors import no_errors
from tripod_opt.execution.outcome import planned_angles
from tripod_opt.execution.rollout import execute
from tripod_opt.execution.stage import actuation_of


def joint_error(plan, run) -> np.ndarray:
    """(K,) max over the joints of |q − q_plan| at the records (NaN after a divergence)."""
    return np.abs(run.q[:, 3:] - planned_angles(plan, run.t, run.phase)[:, 3:]).max(axis=1)


def run_nominal(cfg, robot, plan, actuation, grid):
    return execute(plan, grid, actuation, [robot], [no_errors(grid.command_t.size)], record_every=5,
                   max_saturation_s=cfg.execution.max_saturation_s)[0]


def test_the_lqr_holds_the_unstable_swing_over_the_cycle_the_same_plan_open_loop_diverges():
    cfg, _, robot, gait, _, plan = short_case()
    cfg = with_execution(cfg, mode="torque")
    grid = grid_of(cfg, plan)
    k = np.flatnonzero(plan.phase == 0)[len(np.flatnonzero(plan.phase == 0)) // 2]  # mid-swing of leg 1
    stance = np.array([0.0, 1.0, 1.0])
    rate = unstable_rate(Evaluator(robot, 50.0, 1.0), plan.q[k], plan.v[k], plan.tau[k], stance,
                         np.asarray(gait.phases[0].footholds_start_m))
    assert rate > 10.0  # the swing of leg 1 is open-loop unstable (e-folding in under 0.1 s)
    closed = run_nominal(cfg, robot, plan, actuation_of(cfg, robot, plan, grid), grid)
    open_loop = run_nominal(cfg, robot, plan, actuation_of(with_execution(cfg, feedback=False), robot, plan, grid),
                            grid)
    assert "diverged" not in {e.kind for e in closed.events}
    assert np.nanmax(joint_error(plan, closed)) < 0.1  # rad, over the whole cycle (torques held 20 ms)
    open_error = joint_error(plan, open_loop)
    first_swing = open_loop.phase == 0
    assert np.nanmax(open_error[first_swing]) > 1.0  # lost within the first swing


def test_an_ideal_servo_without_model_errors_reproduces_the_plan():
    """Position servos with high gains, no dead band, no torque limit, and the ideal commander (the plan at every
    RK4 stage, no delay), no model error (`execution_cases.ideal_run`): joint errors ≤ 1e-4 rad all cycle."""
    _, _, plan, run = ideal_run()
    assert np.nanmax(joint_error(plan, run)) <= 1e-4
    assert run.t[-1] == pytest.approx(plan.gait.cycle_s)
