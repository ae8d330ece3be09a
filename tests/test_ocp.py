"""End to end: small solves of the gait OCP, verified on a 10× finer grid with numpy and Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from problems import ROBOT, TRUNK, build, point_forces, point_trajectory, transfer_schedule
from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.metrics import analyse_gait, gait_summary, zmp_min_margin_by_phase
from tripod_opt.checks.diagnose import decide
from tripod_opt.checks.verify import verify_limits
from tripod_opt.model.kinematics import foot_rates_core
from tripod_opt.model.robot import BASE_DOF, joint_rows
from tripod_opt.motion.baseline import baseline_trajectory

NODES = 4
MARGIN_M = 0.005
LIMIT_TOL = 1e-7
# Path constraints are imposed at the constraint points only (4 per interval). Without the point buffers
# (ocp.zmp_buffer_m, ocp.limit_buffer_rad) this small problem (N = 4) was measured to cross them in
# between: ZMP margin 4.915 mm in phase 1, a hip 2.6 mrad past its limit, trunk y offset 25.1 mm against
# 20 mm. With the buffers the fine grid must meet the configured limits themselves, to these tolerances.
BETWEEN_POINTS_ZMP_M = 1e-6
BETWEEN_POINTS_Q_RAD = 1e-7
BETWEEN_NODES_TRUNK_M = 1e-6


@pytest.fixture(scope="session")
def solved():
    ocp = build(nodes=NODES, trunk="free", margin=MARGIN_M, phases=transfer_schedule())
    return ocp, ocp.solve()


@pytest.fixture(scope="session")
def fine(solved):
    """The solution on 10× the collocation grid of every phase, least-Στ² forces (as the experiment)."""
    ocp, result = solved
    t = np.unique(np.concatenate([
        np.linspace(p.start_s, p.end_s, 10 * NODES + 1) for p in ocp.gait.phases
    ]))
    return analyse_gait(ROBOT, "optimal", ocp.trajectory(result.x, t))


def test_solve_succeeds(solved):
    """Solved, with every family's rows held at the constraint points (the promise; which of IPOPT's two success
    statuses, and after how many iterations, is IPOPT's path)."""
    ocp, result = solved
    assert result.success and result.outcome == "solved"
    assert set(result.cost_terms) == {"tau_sq", "acc_reg"}
    assert set(result.worst_violation) == {b.family for b in ocp.blocks}
    assert max(result.worst_violation.values()) <= LIMIT_TOL
    assert result.cost_terms == ocp.cost_terms(result.x)


def test_resampling_reproduces_the_constraint_points(solved):
    """ocp.trajectory (numpy) and the NLP's symbolic points agree: the motion is the one that was optimised."""
    ocp, result = solved
    traj = point_trajectory(ocp, result.x)
    for name, value in zip("qva", ocp.values(result.x, [ocp.points.q, ocp.points.v, ocp.points.a])):
        np.testing.assert_allclose(getattr(traj, name), np.array(value).T, rtol=1e-9, atol=1e-9)
    tau = analyse_torques(ROBOT, traj, point_forces(ocp, result.x))
    assert np.abs(tau.base_residual).max() <= 1e-9  # dynamics with the optimiser's own forces
    assert np.all(np.abs(tau.tau) <= ROBOT.tau_max + LIMIT_TOL)


def test_fine_grid_stance_feet_do_not_slip(fine):
    assert fine.slip_m.max() <= 1e-6
    assert np.abs(fine.torques.base_residual).max() <= 1e-9


def test_fine_grid_zmp_margin_in_every_swing_phase(solved, fine):
    ocp, _ = solved
    margins = zmp_min_margin_by_phase(ocp.gait, fine)
    assert sorted(margins) == ["1", "3", "5"]
    for phase, margin in margins.items():
        assert margin >= MARGIN_M - BETWEEN_POINTS_ZMP_M, (phase, margin)


def test_fine_grid_limits(fine):
    q, v, tau = fine.traj.q[:, BASE_DOF:], fine.traj.v[:, BASE_DOF:], fine.torques.tau
    assert np.all(q >= ROBOT.q_lower - BETWEEN_POINTS_Q_RAD) and np.all(q <= ROBOT.q_upper + BETWEEN_POINTS_Q_RAD)
    assert np.all(np.abs(v) <= ROBOT.v_max + LIMIT_TOL)
    assert np.all(np.abs(tau) <= ROBOT.tau_max + LIMIT_TOL)


def test_trunk_bounds_hold_at_the_nodes(solved):
    ocp, result = solved
    grid = ocp.channels[TRUNK].grid
    traj = ocp.trajectory(result.x, grid.node_times)
    tr = ocp.cfg.ocp.trunk
    line = ocp.gait.trunk_start_m[1] + ocp.gait.stride_m * grid.node_times / ocp.gait.cycle_s
    assert np.all(np.abs(traj.q[:, 0]) <= tr.x_bounds_m[1] + LIMIT_TOL)
    assert np.all(np.abs(traj.q[:, 1] - line) <= tr.y_offset_bounds_m[1] + LIMIT_TOL)
    assert np.all(np.abs(traj.q[:, 2]) <= tr.yaw_bounds_rad[1] + LIMIT_TOL)


def test_fine_grid_trunk_bounds(solved, fine):
    ocp, _ = solved
    tr = ocp.cfg.ocp.trunk
    q = fine.traj.q
    line = ocp.gait.trunk_start_m[1] + ocp.gait.stride_m * fine.traj.t / ocp.gait.cycle_s
    # bounds are simple bounds on the nodes; between nodes allow what the polynomial may overshoot
    tol = BETWEEN_NODES_TRUNK_M
    assert np.all(q[:, 0] >= tr.x_bounds_m[0] - tol) and np.all(q[:, 0] <= tr.x_bounds_m[1] + tol)
    assert np.all(np.abs(q[:, 1] - line) <= max(np.abs(tr.y_offset_bounds_m)) + tol)
    assert np.all(np.abs(q[:, 2]) <= max(np.abs(tr.yaw_bounds_rad)) + tol)


def test_swing_feet_land_at_rest_on_the_new_footholds(solved):
    ocp, result = solved
    for phase in ocp.gait.swing_phases:
        i = phase.swing_leg - 1
        traj = ocp.trajectory(result.x, np.array([phase.start_s, phase.end_s - 1e-12]))
        feet = analyse_torques(ROBOT, traj).foot_positions_m[:, i]
        np.testing.assert_allclose(feet[0], phase.footholds_start_m[i], atol=1e-6)
        np.testing.assert_allclose(feet[1], phase.footholds_end_m[i], atol=1e-6)
        j = joint_rows(i + 1).start
        for k in range(2):
            q, v, a = traj.q[k], traj.v[k], traj.a[k]
            vel, _ = foot_rates_core(ROBOT.legs[i], q[:3], v[:3], a[:3], q[j], q[j + 1], v[j], v[j + 1], a[j],
                                     a[j + 1])
            np.testing.assert_allclose(vel, 0.0, atol=1e-6)


def test_the_cycle_is_periodic(solved):
    ocp, result = solved
    traj = ocp.trajectory(result.x, np.array([0.0, ocp.gait.cycle_s]))
    shift = np.zeros(9)
    shift[1] = ocp.gait.stride_m
    np.testing.assert_allclose(traj.q[1], traj.q[0] + shift, atol=1e-6)
    np.testing.assert_allclose(traj.v[1], traj.v[0], atol=1e-6)


def test_optimum_beats_the_baseline(solved, fine):
    ocp, result = solved
    t = fine.traj.t
    base = analyse_gait(ROBOT, "baseline", baseline_trajectory(ROBOT, ocp.gait, ocp.cfg.robot.knee_branch, t=t))
    optimal, baseline = gait_summary(ocp.gait, fine), gait_summary(ocp.gait, base)
    assert optimal["tau_sq_integral_N2m2s"] < baseline["tau_sq_integral_N2m2s"]
    # the NLP's quadrature of the same motion agrees with the fine-grid trapezoid (forces may differ
    # by the free internal force, which least-Στ² resolution can only lower)
    assert optimal["tau_sq_integral_N2m2s"] <= result.cost_terms["tau_sq"] * (1 + 1e-2)
    assert optimal["tau_sq_integral_N2m2s"] == pytest.approx(result.cost_terms["tau_sq"], rel=5e-2)


def test_paper_trunk_with_zmp_is_infeasible():
    """The paper's trunk line and footholds put the ZMP outside the support line in the swing of leg 2: no
    optimum, and the elastic problem's decision is "infeasible", naming the ZMP in that swing (phase 1) only.
    (How IPOPT ends, and how far each family is off at its last iterate, is IPOPT's path.)"""
    ocp = build(nodes=3, ipopt={"max_iter": 200})
    result = ocp.solve()
    assert not result.success and result.outcome != "solved"
    decision = decide(ocp, result, progress=lambda _m: None)
    assert decision.verdict == "infeasible"
    assert {(s.family, s.phase) for s in decision.diagnosis.shortfalls} == {("zmp", 1)}


def test_paper_trunk_without_zmp_solves():
    ocp = build(nodes=3, constraints={"zmp": False}, ipopt={"max_iter": 300})
    result = ocp.solve()
    assert result.success
    assert max(result.worst_violation.values()) <= LIMIT_TOL
    assert result.cost_terms["tau_sq"] < ocp.cost_terms(ocp.x0)["tau_sq"]


def test_peak_torque_epigraph_bounds_every_point_and_is_tight():
    """With only the peak-|τ| term, its epigraph variable equals max |τ| over the constraint points."""
    ocp = build(nodes=3, constraints={"zmp": False}, weights={"tau_sq": 0.0, "peak_tau": 1.0, "acc_reg": 1e-6},
                ipopt={"max_iter": 300})
    result = ocp.solve()
    assert result.success and max(result.worst_violation.values()) <= LIMIT_TOL
    (tau,) = ocp.values(result.x, ocp.points.tau)
    peak = result.cost_terms["peak_tau"]
    assert np.abs(tau).max() <= peak + 1e-9
    assert np.abs(tau).max() == pytest.approx(peak, rel=1e-5)  # tight at the optimum
    baseline_peak = np.abs(ocp.values(ocp.x0, ocp.points.tau)[0]).max()
    assert peak < baseline_peak


# --- solving again: warm starts, progress, stop requests, the solver built once ---------------------------


def test_a_warm_start_after_a_margin_change_follows_the_optimum_in_fewer_iterations(solved):
    """Fewer iterations by a wide margin: 7 warm against 30 cold, the same on 1 and 2 threads and with MUMPS
    unscaled and AMD-ordered; 8 against 43 with mu_init = 0.05 and 8 against 36 with the adaptive barrier (where
    the first solve lands in the other family of optima, 1.685e-3: the warm one follows it there too)."""
    ocp, result = solved
    moved = ocp.with_config(build(nodes=NODES, trunk="free", margin=MARGIN_M + 0.001, phases=transfer_schedule()).cfg)
    warm = moved.solve(warm=result)
    cold = moved.solve()
    assert warm.success and cold.success
    assert warm.iterations < cold.iterations
    assert warm.start == "previous solution"
    assert max(warm.worst_violation.values()) <= 1e-7  # the rows at the new margin hold
    # the margin is a parameter: the rows moved, and the warm solve follows the optimum it started from (a cold
    # solve may land in another local optimum: measured 1.690e-3 against the warm 1.772e-3 here)
    moved_by = warm.cost_terms["tau_sq"] / result.cost_terms["tau_sq"] - 1.0
    assert 1e-6 < moved_by < 0.05


def test_a_warm_start_of_another_shape_is_refused(solved):
    ocp, result = solved
    other = build(nodes=NODES - 1, trunk="free", margin=MARGIN_M, phases=transfer_schedule())
    with pytest.raises(ValueError, match="another NLP shape"):
        other.solve(warm=result)


def test_progress_sees_every_iteration_and_the_violation_falls_to_the_tolerance(solved):
    ocp, result = solved
    seen = []
    again = ocp.solve(progress=seen.append)
    assert [it.number for it in seen] == list(range(again.iterations + 1))
    assert again.iterations == result.iterations  # the hook does not change the solve
    assert seen[0].violation > 1e-4 and seen[-1].violation <= 1e-7
    assert all(b.elapsed_s >= a.elapsed_s for a, b in zip(seen, seen[1:]))
    assert np.isclose(seen[-1].objective, again.objective, rtol=1e-12)


def test_a_stop_request_ends_the_solve_with_its_status(solved):
    ocp, _ = solved
    seen = []
    stopped = ocp.solve(progress=seen.append, should_stop=lambda: len(seen) >= 3)
    assert stopped.stopped and not stopped.success and stopped.outcome == "stopped"
    assert len(seen) == 3


def test_the_solver_is_built_once_per_option_set(solved):
    ocp, _ = solved
    copy = ocp.with_config(ocp.cfg)
    assert copy.build_solver() == 0.0  # the session fixture has solved with these options
    assert copy._solvers is ocp._solvers


def test_rows_moved_in_tighten_only_the_named_family_and_the_warm_solve_keeps_the_new_limit(solved):
    """`with_rows_moved_in`: the joint-limit rows' bounds move in by the amount (rad, through each row's
    scale), every other row stays, the node variables the same limits bound move in too, and a warm re-solve
    holds the tightened rows: the hips and knees then keep that far inside their limits at every constraint
    point between the nodes."""
    ocp, result = solved
    amount = 2e-3
    moved = ocp.with_rows_moved_in({"joint_limits": amount})
    assert moved.g is ocp.g  # the same NLP: only bounds changed
    changed = np.zeros(ocp.lbg.size, dtype=bool)
    for block, rows in zip(ocp.blocks, ocp.block_rows):
        if block.family != "joint_limits":
            continue
        changed[rows] = True
        finite = np.isfinite(ocp.ubg[rows])
        np.testing.assert_allclose((ocp.ubg[rows] - moved.ubg[rows])[finite], (amount / block.scale)[finite])
    assert changed.any()
    np.testing.assert_array_equal(moved.lbg[~changed], ocp.lbg[~changed])
    np.testing.assert_array_equal(moved.ubg[~changed], ocp.ubg[~changed])
    same = ocp.with_rows_moved_in({})  # the node bounds recomputed from unmoved boxes are the built ones
    np.testing.assert_array_equal(same.lbx, ocp.lbx)
    np.testing.assert_array_equal(same.ubx, ocp.ubx)
    nodes = np.isfinite(ocp.ubx) & (moved.ubx != ocp.ubx)  # the node variables the joint limits bound, moved too
    assert nodes.any() and np.all(moved.ubx[nodes] < ocp.ubx[nodes]) and np.all(moved.lbx <= moved.ubx)
    again = moved.solve(warm=result)
    assert again.success
    for block, value in zip(ocp.blocks, ocp.block_values(again.x)):
        if block.family == "joint_limits":
            assert np.all(block.excess(value) <= -amount + 1e-7)  # inside by the amount, to IPOPT's tolerance


SCREENABLE = {"velocity_limits", "torque_limits"}


def test_screened_limit_rows_leave_exactly_those_families_out_and_are_still_verified():
    """`ocp.limit_rows = "screened"`: the same variables; the velocity and torque families' rows and node bounds
    absent and nothing else; their limits still checked on both grids after the solve, and held here."""
    kwargs = {"nodes": 3, "trunk": "free", "margin": MARGIN_M, "phases": transfer_schedule()}
    full, screened = build(**kwargs, limit_rows="all"), build(**kwargs, limit_rows="screened")
    assert full.screened == () and set(screened.screened) == SCREENABLE
    assert screened.x.numel() == full.x.numel()
    assert not SCREENABLE & {b.family for b in screened.blocks}
    left_out = sum(b.size for b in full.blocks if b.family in SCREENABLE)
    assert left_out > 0 and screened.g.numel() == full.g.numel() - left_out
    assert ([b.label for b in screened.blocks]
            == [b.label for b in full.blocks if b.family not in SCREENABLE])
    # the velocity boxes bounded the swing legs' node rates: those bounds are gone, no other bound moved
    moved = (screened.lbx != full.lbx) | (screened.ubx != full.ubx)
    assert moved.any() and np.all(np.isinf(screened.lbx[moved])) and np.all(np.isinf(screened.ubx[moved]))
    result = screened.solve()
    assert result.success
    verification = verify_limits(screened, result.x, output_dt_s=0.01)
    checked = {(c.limit, c.grid) for c in verification.limits}
    assert {(f, g) for f in SCREENABLE for g in ("fine", "output")} <= checked
    assert not [c for c in verification.broken if c.limit in SCREENABLE]
