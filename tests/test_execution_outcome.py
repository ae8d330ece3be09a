"""A sample's verdict: a foot that must peel is a grip failure at that foot and phase."""

import dataclasses

import numpy as np

from execution_cases import ideal_run, short_case
from tripod_opt.analysis.grip.gait import analyse_grip
from tripod_opt.execution.errors import no_errors
from tripod_opt.execution.outcome import assess


def test_a_foot_that_must_peel_fails_the_grip_at_that_foot_and_phase():
    """F_adh between the plan's two largest per-phase least adhesions: only the phase of the largest needs
    more, and there a foot that needs the most (the plan's own grip analysis) must be the one reported."""
    cfg, plan_robot, _, _, analysis, _ = short_case()
    plan_grip = analyse_grip(plan_robot, analysis.traj, analysis.torques.contact_forces, cfg.grip)
    by_phase = [plan_grip.least_adhesion_N[analysis.traj.phase == p].max() for p in range(3)]
    largest, second = sorted(by_phase)[-1], sorted(by_phase)[-2]
    assert largest > 1.2 * second  # the case separates the phases
    adhesion = 0.5 * (largest + second)
    k = int(np.flatnonzero(plan_grip.least_adhesion_N > adhesion)[0])
    phase = int(analysis.traj.phase[k])
    # the feet that need the most there; with leg 3 swinging, feet 1 and 2 of the paper's mirror-symmetric stance
    # need the same to round-off, and which of a tie comes first is the machine's rounding, not the physics
    need = plan_grip.foot_adhesion_N[k]
    neediest = {int(i) + 1 for i in np.flatnonzero(need >= np.nanmax(need) * (1 - 1e-9))}
    _, robot, plan, run = ideal_run()
    grip = dataclasses.replace(cfg.grip, adhesion_N=adhesion)
    record = assess(plan, robot, run, no_errors(1), grip).record
    assert not record["success"]
    grip_failure = next(f for f in record["failures"] if f["kind"] == "grip")
    assert grip_failure["phase"] == phase
    assert grip_failure["foot"] in neediest
    assert grip_failure["least_adhesion_N"] > adhesion
    assert abs(grip_failure["time_s"] - analysis.traj.t[k]) < 0.05
    assert record["required_adhesion_N"] == np.inf  # the baseline's ZMP leaves the line too (margin 0 at t = 0)
    assert record["grip_need_N"] > adhesion
