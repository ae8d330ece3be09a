"""Continuation from the ∫Στ² optimum (ocp/continuation.py): when it applies, and what a retry gives."""

from __future__ import annotations

import dataclasses

import pytest

from problems import ROBOT, transfer_schedule
from tripod_opt import experiment
from tripod_opt.checks import recovery
from tripod_opt.config.load import parse_config
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp import continuation
from tripod_opt.ocp.result import OcpResult


def _config(**weights):
    return parse_config({
        "experiment": {"gaits": ["optimal"]},
        "gait": {"phases": transfer_schedule()},
        "stability": {"zmp_margin_m": 0.005},
        "output": {"simulate": False, "animation": False},
        "ocp": {"nodes_per_phase": 3, "trunk": {"mode": "free"}, "ipopt": {"print_level": 0},
                "weights": {"tau_sq": 0.0, "peak_tau": 0.0, "energy": 0.0, **weights}},
    })


def _result(status: str, success: bool, watchdog: str = "") -> OcpResult:
    return OcpResult(status, success, 1000, 1.0, 0.0, {}, 1.0, None, {}, "baseline", watchdog=watchdog)


@pytest.mark.parametrize("weights,status,watchdog,success,expected", [
    ({"energy": 1.0}, "Restoration_Failed", "", False, True),
    ({"tau_sq": 1.0, "peak_tau": 1.0}, "User_Requested_Stop", "stalled", False, True),  # the watchdog's stop
    ({"energy": 1.0}, "Infeasible_Problem_Detected", "", False, True),  # the elastic problem found it feasible
    ({"tau_sq": 1.0}, "Restoration_Failed", "", False, False),  # τ² alone: nothing better to start from
    ({"energy": 1.0}, "Maximum_Iterations_Exceeded", "", False, False),  # a cap the user set: reported as such
    ({"energy": 1.0}, "User_Requested_Stop", "", False, False),  # a stop the user asked for
    ({"energy": 1.0}, "Solve_Succeeded", "", True, False),
])
def test_it_applies_to_failed_solves_of_other_objectives_only(weights, status, watchdog, success, expected):
    assert continuation.applies(_config(**weights), _result(status, success, watchdog)) is expected


def test_the_first_stage_is_tau_sq_alone_with_the_same_regularisation():
    cfg = _config(energy=2.0, peak_tau=0.5, acc_reg=3e-6)
    w = continuation.tau_sq_config(cfg).ocp.weights
    assert (w.tau_sq, w.peak_tau, w.energy, w.acc_reg) == (1.0, 0.0, 0.0, 3e-6)


def test_a_retry_solves_the_objective_from_the_tau_sq_optimum():
    cfg = _config(peak_tau=1.0)
    gait = build_gait(cfg.gait)
    retried = continuation.retry(ROBOT, gait, cfg, _result("Restoration_Failed", False), log=lambda _: None)
    assert retried.tau_sq.success and retried.result.success
    assert retried.ocp.guess.source == continuation.START_NAME
    assert set(retried.result.cost_terms) == {"peak_tau", "acc_reg"}
    assert retried.record["used"] and retried.record["reason"] == "Restoration_Failed"


def _run_as_if_the_first_solve_ended(monkeypatch, status: str):
    """run_optimal on a feasible problem whose first solve is made to end with `status` (its x is the optimum)."""
    cfg = _config(tau_sq=1.0, peak_tau=1.0)
    prep = experiment.prepare(cfg)

    def ended(ocp, first, cfg, log):
        return dataclasses.replace(first, status=status, success=False), None

    monkeypatch.setattr(experiment, "best_of_k", ended)
    return experiment.run_optimal(cfg, prep, experiment.Log(echo=None))


def test_run_optimal_solves_a_feasible_problem_again_from_the_feasible_point(monkeypatch):
    """The first solve made to fail by itself (a failed restoration) on a feasible problem: the elastic decision
    (here the last iterate, which satisfies every row) calls it feasible, and the run's optimum is the solve from
    that point, recorded with the first solve and the decision."""
    run = _run_as_if_the_first_solve_ended(monkeypatch, "Restoration_Failed")
    assert run.solved
    assert run.entry["solver"]["start"] == recovery.FEASIBLE_START
    recorded = run.entry["recovery"]
    assert recorded["first_solve"]["status"] == "Restoration_Failed"
    assert recorded["decision"] == {"verdict": "feasible", "source": "the last iterate", "seconds": 0.0}
    assert recorded["retry"]["outcome"] == "solved"


def test_a_cap_is_not_solved_again(monkeypatch):
    """The same failure as an iteration cap: reported as the cap, with the elastic verdict, and not retried."""
    run = _run_as_if_the_first_solve_ended(monkeypatch, "Maximum_Iterations_Exceeded")
    assert not run.solved and "retry" not in run.entry["recovery"]
    assert run.entry["verdict"] == "feasible" and run.feasible is not None
    assert "iteration limit (max_iter = 1000)" in run.message and "the problem is feasible" in run.message
