"""Best of K starts: the perturbed starts keep the gait's ends, and the record counts and compares starts right."""

from __future__ import annotations

import numpy as np

from tripod_opt.config.sections import Config, GaitConfig, PhaseConfig
from tripod_opt.model.robot import joint_rows, load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.multistart import BestOfStarts, StartRecord, perturbed_baseline, physical_objective
from tripod_opt.ocp.result import OcpResult

ROBOT = load_robot()
GAIT = build_gait(GaitConfig(phases=tuple(PhaseConfig(leg, d) for leg, d in
                                          ((0, 0.3), (1, 1.7), (0, 0.3), (2, 1.7), (0, 0.3), (3, 1.7)))))
BRANCH = (-1, 1, 1)


def test_perturbed_start_keeps_the_ends_and_moves_the_middle():
    motion = perturbed_baseline(ROBOT, GAIT, BRANCH, 0.25, seed=1, free_trunk=True)
    again = perturbed_baseline(ROBOT, GAIT, BRANCH, 0.25, seed=1, free_trunk=True)
    other = perturbed_baseline(ROBOT, GAIT, BRANCH, 0.25, seed=2, free_trunk=True)
    for phase in GAIT.swing_phases:
        ends = np.array([phase.start_s + 1e-9, phase.end_s - 1e-9])
        middle = np.array([phase.start_s + phase.duration_s / 2])
        rows = joint_rows(phase.swing_leg)
        base_ends = baseline_trajectory(ROBOT, GAIT, BRANCH, 0.25, t=ends)
        bumped = motion(ends)
        np.testing.assert_allclose(bumped.q[:, rows], base_ends.q[:, rows], atol=1e-6)  # lift-off, touch-down
        np.testing.assert_allclose(bumped.v[:, rows], base_ends.v[:, rows], atol=1e-6)  # at rest as the baseline
        base_mid = baseline_trajectory(ROBOT, GAIT, BRANCH, 0.25, t=middle)
        assert np.abs(motion(middle).q[0, rows] - base_mid.q[0, rows]).max() > 1e-3
        np.testing.assert_array_equal(motion(middle).q, again(middle).q)  # seeded: reproducible
        assert np.abs(other(middle).q - motion(middle).q).max() > 1e-4
    t0, t1 = motion(np.array([0.0])), motion(np.array([GAIT.cycle_s]))
    np.testing.assert_allclose(t0.q[0, :3] + [0.0, GAIT.stride_m, 0.0], t1.q[0, :3], atol=1e-12)  # periodic trunk
    np.testing.assert_allclose(t0.v[0, :3], t1.v[0, :3], atol=1e-12)


def _record(name, objective, success=True):
    return StartRecord(name, "Solve_Succeeded" if success else "Infeasible_Problem_Detected", success, objective,
                       objective, 10, 1.0)


def test_best_of_starts_summary_by_hand():
    dummy = OcpResult("Solve_Succeeded", True, 1, 0.0, 0.0, {}, 0.0, np.zeros(1), {}, "x")
    records = (_record("baseline", 2.0), _record("coarse", 1.0001), _record("perturbed 1", 1.0),
               _record("perturbed 2", 0.5, success=False))
    summary = BestOfStarts(dummy, records, best_index=2).summary()
    assert summary["best"] == "perturbed 1" and summary["best_objective"] == 1.0
    assert summary["reached_best"] == 2  # coarse is within 0.1 %; the failed start does not count
    assert summary["objective_spread"] == {"min": 1.0, "max": 2.0, "max_over_min": 2.0}
    assert summary["first_start_is_best"] is False and summary["count"] == 4


def test_physical_objective_weights_the_terms():
    cfg = Config()
    result = OcpResult("Solve_Succeeded", True, 1, 0.0, 0.0, {"tau_sq": 2.0, "acc_reg": 100.0}, 0.0, np.zeros(1),
                       {}, "x")
    assert physical_objective(cfg, result) == 2.0 * cfg.ocp.weights.tau_sq + 100.0 * cfg.ocp.weights.acc_reg
