"""Forward simulation under the planned torques reproduces the plan — and where open loop cannot.

The baseline's motion is known in closed form (LSPB swing, IK stance), so simulating it tests the
constrained forward dynamics (KKT of Pinocchio's crba / rnea / frame Jacobians) against the inverse
dynamics that produced the torques (`analyse_torques`). Measured at 1 ms, paper schedule:

- phase 2 (swing leg 3, robot hanging from the two upper feet; linearised dynamics marginally
  stable, largest real eigenvalue ≈ 0.1 /s): open loop through the whole 2 s phase, joint error
  2e-11 rad, trunk 1e-12 m, contact forces 3e-12 N, stance drift 1e-13 m; at 2 ms the error is 16×
  larger (RK4, fourth order);
- phases 0 and 1 (swing leg 1, resp. 2: one upper and one lower stance foot): the linearised
  constrained dynamics have real eigenvalues up to 24.5 /s (22.1 /s), e-folding in ~41 ms, so any
  error — RK4's 1e-11 rad to start with — grows as e^{24 t}: 3e-7 rad after 0.5 s, O(1) rad after
  ~1.2 s. That is the robot, not the integrator: feed-forward torques cannot hold it on the plan;
- restarted from the plan every 0.1 s (multiple shooting) every phase reproduces the plan to
  ≤ 3e-11 rad, ≤ 3e-11 N: torques and motion are consistent to integrator accuracy.

For a small free-trunk optimum (4 nodes per phase) the same holds: ≤ 6e-9 rad with 0.1 s restarts.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tripod_opt.checks.simulate import simulate_gait, simulate_gaits, simulate_phase, simulation_summary
from tripod_opt.config.load import parse_config
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.problem import GaitOcp

ROBOT = load_robot()
CFG = parse_config({})
GAIT = build_gait(CFG.gait)


def baseline_fn(t: np.ndarray):
    return baseline_trajectory(ROBOT, GAIT, CFG.robot.knee_branch, t=t)


def joint_error(run: dict) -> np.ndarray:
    return np.abs(run["q"][:, 3:] - run["planned_q"][:, 3:]).max(axis=1)


def test_stable_phase_open_loop_reproduces_baseline():
    phase = GAIT.phases[2]  # swing leg 3: hanging from the two upper feet
    run = simulate_phase(ROBOT, phase, baseline_fn, dt_s=1e-3)
    assert run["t"][0] == phase.start_s and run["t"][-1] == phase.end_s and run["t"].size == 2001
    assert joint_error(run).max() <= 1e-9  # measured 2.1e-11 rad
    assert np.linalg.norm(run["q"][:, :2] - run["planned_q"][:, :2], axis=1).max() <= 1e-10
    assert np.linalg.norm(run["forces"] - run["planned_forces"], axis=-1).max() <= 1e-9  # measured 2.6e-12 N
    assert run["drift"].max() <= 1e-12
    assert np.all(run["forces"][:, 2] == 0.0)  # the swinging foot carries nothing
    assert run["unstable_rate"] < 1.0
    coarse = simulate_phase(ROBOT, phase, baseline_fn, dt_s=2e-3)
    assert joint_error(coarse).max() / joint_error(run).max() > 8.0  # RK4: 16× for half the step


def test_unstable_phase_diverges_open_loop_at_the_linearised_rate():
    run = simulate_phase(ROBOT, GAIT.phases[0], baseline_fn, dt_s=1e-3)
    rate = run["unstable_rate"]
    assert 20.0 < rate < 30.0  # measured 24.5 /s at mid-phase
    err = joint_error(run)
    t = run["t"]
    assert err[t <= 0.25].max() <= 1e-8  # tiny while the seed error (RK4) is amplified
    assert err.max() > 0.1  # ... and O(1) at the end: open-loop divergence
    window = (t >= 0.2) & (t <= 0.9)
    slope = np.polyfit(t[window], np.log(err[window]), 1)[0]
    assert slope == pytest.approx(rate, rel=0.3)  # measured growth ≈ 24 /s


@pytest.fixture(scope="module")
def restarted():
    return simulate_gait(ROBOT, GAIT, baseline_fn, dt_s=1e-3, restart_s=0.1)


def test_baseline_with_restarts_reproduces_every_phase(restarted):
    assert len(restarted.phases) == 3
    for dev in restarted.phases:
        assert dev.steps == 2000
        assert dev.max_joint_error_rad <= 1e-9  # measured ≤ 2.1e-11 rad
        assert dev.max_trunk_position_error_m <= 1e-10
        assert dev.max_trunk_yaw_error_rad <= 1e-9
        assert dev.max_stance_drift_m <= 1e-11
        assert dev.max_force_error_N <= 1e-9  # measured ≤ 2e-11 N against forces of ~1 N
        assert 0.5 < dev.max_planned_force_N < 2.0
    rates = [d.unstable_rate_1_s for d in restarted.phases]
    assert rates[0] > 15 and rates[1] > 15 and rates[2] < 1


def test_summary(restarted):
    summary = json.loads(json.dumps(simulation_summary(restarted)))
    assert summary["dt_s"] == 1e-3 and summary["restart_s"] == 0.1
    assert set(summary["phases"]) == {"0", "1", "2"}
    assert summary["max_joint_error_rad"] == max(d.max_joint_error_rad for d in restarted.phases)
    assert restarted.q.shape == (3 * 2001, 9) and restarted.contact_forces.shape == (3 * 2001, 3, 2)


def test_small_optimum_with_restarts():
    cfg = parse_config({
        "gait": {"phases": [{"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 1, "duration_s": 1.7},
                            {"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 2, "duration_s": 1.7},
                            {"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 3, "duration_s": 1.7}]},
        "stability": {"zmp_margin_m": 0.005},
        "ocp": {"nodes_per_phase": 4, "trunk": {"mode": "free"}, "ipopt": {"print_level": 0}}})
    gait = build_gait(cfg.gait)
    ocp = GaitOcp(ROBOT, gait, cfg)
    res = ocp.solve()
    assert res.success
    phase = gait.phases[1]  # swing leg 1, the most unstable phase of the optimum (~47 /s)
    run = simulate_phase(ROBOT, phase, lambda t: ocp.trajectory(res.x, t), dt_s=1e-3, restart_s=0.1)
    assert joint_error(run).max() <= 5e-8  # measured 5.5e-9 rad
    assert np.linalg.norm(run["forces"] - run["planned_forces"], axis=-1).max() <= 1e-7  # measured 9e-9 N
    assert run["drift"].max() <= 1e-10
    assert run["unstable_rate"] > 20


def test_python_route_equals_the_library_route(monkeypatch):
    """Without the C++ library the simulation runs state by state in Python: the same numbers."""
    import tripod_opt.checks.simulate as simulate

    phase = GAIT.phases[0]
    fast = simulate_phase(ROBOT, phase, baseline_fn, dt_s=5e-3, restart_s=0.1)
    monkeypatch.setattr(simulate, "batch_dynamics", lambda robot: None)
    slow = simulate_phase(ROBOT, phase, baseline_fn, dt_s=5e-3, restart_s=0.1)
    for key in ("q", "v", "forces", "tau", "planned_forces"):
        np.testing.assert_allclose(fast[key], slow[key], rtol=0, atol=1e-10, err_msg=key)
    assert fast["unstable_rate"] == pytest.approx(slow["unstable_rate"], rel=1e-6)


def test_simulating_several_restart_settings_at_once_gives_each_one_exactly():
    """`simulate_gaits` shares the sampled plan and one lockstep batch between its entries: every array and
    figure must be bit for bit what a separate `simulate_gait` call gives (a row's arithmetic does not depend
    on which other rows share its batch)."""
    together = simulate_gaits(ROBOT, GAIT, baseline_fn, dt_s=5e-3, restarts=(None, 0.1, 0.25))
    for restart_s, joint in zip((None, 0.1, 0.25), together):
        alone = simulate_gait(ROBOT, GAIT, baseline_fn, dt_s=5e-3, restart_s=restart_s)
        assert joint.restart_s == restart_s
        for field in ("t", "phase", "q", "v", "contact_forces", "tau", "planned_q", "planned_forces",
                      "stance_drift_m"):
            np.testing.assert_array_equal(getattr(joint, field), getattr(alone, field), err_msg=field)
        np.testing.assert_equal([vars(d) for d in joint.phases], [vars(d) for d in alone.phases])  # NaN == NaN
    # the three settings differ (the open loop diverges in the unstable phases), so the check has teeth
    assert together[0].phases[0].max_joint_error_rad > 1e3 * together[1].phases[0].max_joint_error_rad
