"""The grip of a sampled gait (analysis/grip/gait.py): the URDF robot at rest against hand cases, the
baseline's distributions (admissible, balanced, the max over samples, the swing of leg 3, the fast route
against the per-sample LPs), h = 0, transfer phases and the figure.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.optimize import linprog

import grip_cases as cases
from grip_cases import BRANCH, C16, REL, ROBOT, STAGE_REL, H, W, gauge, static_traj
from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.grip.contact import (
    F_N,
    M_PAD,
    N_WRENCH,
    OUT_OF_PLANE,
    contact_rows,
    foot_adhesion_need,
    wrench_balance_rows,
)
from tripod_opt.analysis.grip.gait import analyse_grip
from tripod_opt.analysis.grip.lp import least_adhesion
from tripod_opt.analysis.grip.summary import grip_summary
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.config.sections import GaitConfig, PhaseConfig
from tripod_opt.model.robot import DEFAULT_URDF, load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.outputs.grip_figure import write_grip_figures

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# the shared cases of tests/grip_cases.py (built once per process), as this module's fixtures
baseline = pytest.fixture(scope="module")(cases.baseline)
baseline_grip = pytest.fixture(scope="module")(cases.baseline_grip)
two_feet = pytest.fixture(scope="module")(cases.two_feet)


def test_robot_at_rest_on_three_symmetric_feet():
    """The URDF robot at rest on (±0.09, 0.05), (0, −0.11): M_O = (h W, 0, −x_c W) from Pinocchio, so the
    normal forces are those of the hand case (they do not depend on x_c); each foot's need is its
    friction gauge over μ minus its f_n (the shear is the least-Στ² in-plane solution), and
    F* = max over the feet."""
    feet = np.array([[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]])
    traj = static_traj(feet, swing_leg=0)
    lam = analyse_torques(ROBOT, traj).contact_forces
    cfg = GripConfig(friction_mu=0.8).point_feet()
    grip = analyse_grip(ROBOT, traj, lam, cfg)
    pull = H * W / (2 * 0.16)
    # three point feet are determinate: the three out-of-plane balance rows at the feet Pinocchio places
    at = grip.wrench.feet_m[0, :, :2]
    balance = np.array([np.ones(3), at[:, 1], -at[:, 0]])
    exact = np.linalg.solve(balance, -np.concatenate([grip.wrench.force_N[0], grip.wrench.moment_Nm[0]])[[2, 3, 4]])
    np.testing.assert_allclose(grip.foot_wrench[0, :, F_N], exact, rtol=1e-12)
    # the stance IK puts the feet within 1e-12 m of the footholds (test_static_wrench_and_feet_on_the_wall):
    # over levers of 0.16 m that moves the hand case's forces by up to ~1e-11 of themselves
    np.testing.assert_allclose(grip.foot_wrench[0, :, F_N], [-pull, -pull, 2 * pull], rtol=1e-11)
    need = np.maximum(0.0, gauge(lam[0]) / cfg.friction_mu - grip.foot_wrench[0, :, F_N])
    np.testing.assert_allclose(grip.foot_adhesion_N[0], need, rtol=REL)
    assert grip.least_adhesion_N[0] == pytest.approx(need.max(), rel=1e-12)
    assert grip.point_feet_adhesion_N[0] == grip.least_adhesion_N[0]


def test_robot_at_rest_on_two_feet_aligned_vertically():
    """Feet 1 and 3 of the URDF robot at (0.07, ±0.07), leg 2 lifted: the upper foot pulls h W / d
    (d = 0.14 m), the lower one pushes as much (determinate for point feet). Pad loads F − h W / d and
    F + h W / d must carry the planned shears: F* = max(h W / d + g_1 / μ, g_3 / μ − h W / d), with
    gᵢ = gauge(λᵢ) the shear measured by the friction polygon."""
    traj = static_traj([[0.07, 0.07], [-0.09, 0.05], [0.07, -0.07]], swing_leg=2)
    lam = analyse_torques(ROBOT, traj).contact_forces
    cfg = GripConfig(friction_mu=0.8)
    grip = analyse_grip(ROBOT, traj, lam, cfg.point_feet())
    feet = grip.wrench.feet_m[0]
    assert feet[0, 0] == pytest.approx(feet[2, 0], abs=1e-12)  # aligned vertically (stance IK to 1e-12)
    couple = H * W / (feet[0, 1] - feet[2, 1])
    np.testing.assert_allclose(grip.pull_N[0, [0, 2]], [couple, -couple], rtol=1e-12)
    assert np.all(np.isnan(grip.foot_wrench[0, 1]))
    expected = max(couple + gauge(lam[0, 0]) / cfg.friction_mu, gauge(lam[0, 2]) / cfg.friction_mu - couple)
    assert grip.least_adhesion_N[0] == pytest.approx(expected, rel=1e-12)


def test_robot_at_rest_on_two_feet_aligned_horizontally():
    """Feet 1 and 2 at (±0.09, 0.05), leg 3 lifted: point feet cannot hold it (the h W ≈ 0.057 N·m
    of the issue); rectangular pads need F* = h W / (2 Y) when friction is slack."""
    traj = static_traj([[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]], swing_leg=3)
    lam = analyse_torques(ROBOT, traj).contact_forces
    cfg = GripConfig(pad_shape="rectangle", half_sizes_m=(0.01, 0.01), friction_mu=0.8)
    grip = analyse_grip(ROBOT, traj, lam, cfg)
    assert H * W == pytest.approx(0.0574, abs=1e-4)
    assert grip.point_feet_adhesion_N[0] == math.inf
    assert grip.least_adhesion_N[0] == pytest.approx(H * W / 0.02, rel=1e-12)


def test_least_adhesion_of_the_gait_is_the_max_over_samples(baseline, baseline_grip):
    """One LP with one F for every sample (the rows stacked) gives max_k F*_k: the samples share only F,
    and every row set grows with F."""
    _gait, traj, torques = baseline
    picks = np.arange(0, traj.t.size, 6)
    rows = contact_rows(baseline_grip.config)
    blocks_ub, blocks_eq, rhs_eq, bounds = [], [], [], []
    for k in picks:
        legs = np.flatnonzero(traj.stance[k])
        feet = baseline_grip.wrench.feet_m[k, legs, :2]
        blocks_ub.append(np.kron(np.eye(len(legs)), rows.wrench))
        blocks_eq.append(wrench_balance_rows(feet)[list(OUT_OF_PLANE)])
        rhs_eq.append(-np.concatenate([baseline_grip.wrench.force_N[k], baseline_grip.wrench.moment_Nm[k]])[
            list(OUT_OF_PLANE)])
        for lam in torques.contact_forces[k, legs]:
            bounds += [(None, None), (lam[0], lam[0]), (lam[1], lam[1]), (None, None), (None, None)]
    n_w = sum(b.shape[1] for b in blocks_ub)
    a_ub = np.zeros((sum(b.shape[0] for b in blocks_ub), n_w + 1))
    a_eq = np.zeros((3 * len(picks), n_w + 1))
    r = c = 0
    for k, (ub, eq) in enumerate(zip(blocks_ub, blocks_eq)):
        a_ub[r : r + ub.shape[0], c : c + ub.shape[1]] = ub
        a_ub[r : r + ub.shape[0], -1] = -np.tile(rows.adhesion, ub.shape[1] // N_WRENCH)
        a_eq[3 * k : 3 * k + 3, c : c + ub.shape[1]] = eq
        r, c = r + ub.shape[0], c + ub.shape[1]
    cost = np.zeros(n_w + 1)
    cost[-1] = 1.0
    result = linprog(cost, A_ub=a_ub, b_ub=np.zeros(len(a_ub)), A_eq=a_eq, b_eq=np.concatenate(rhs_eq),
                     bounds=[*bounds, (0.0, None)], method="highs")
    assert result.status == 0
    assert result.x[-1] == pytest.approx(baseline_grip.least_adhesion_N[picks].max(), rel=1e-12)


def test_baseline_swing_of_leg_3_needs_h_fy_over_two_pad_radii(baseline, baseline_grip):
    """Swing of leg 3: the support line 1–2 is horizontal, so the pads hold M_x = −h F_y, each up to
    R c N; Σ N = 2 F, so F*_k = h |F_y,k| / (2 R c) while friction is slack. The peak of the cycle."""
    gait, traj, _torques = baseline
    rows = traj.swing_leg == 3
    expected = H * np.abs(baseline_grip.wrench.force_N[rows, 1]) / (2 * 0.01 * C16)
    np.testing.assert_allclose(baseline_grip.least_adhesion_N[rows], expected, rtol=1e-12)
    summary = grip_summary(gait, baseline_grip)
    assert summary["least_adhesion_at"]["swing_leg"] == 3
    assert summary["least_adhesion_N"] == pytest.approx(baseline_grip.least_adhesion_N.max(), rel=0)


def test_every_distribution_is_admissible_and_balanced(baseline_grip):
    """At its own F*_k every foot wrench satisfies its rows, and with the planned shear the wall's
    wrench balances the gravito-inertial one in all six components."""
    grip = baseline_grip
    rows = contact_rows(grip.config)
    for k in range(grip.traj.t.size):
        legs = np.flatnonzero(grip.traj.stance[k])
        w = grip.foot_wrench[k, legs]
        scale = 1 + REL
        assert rows.slack(w, grip.least_adhesion_N[k] * scale).min() >= 0
        assert foot_adhesion_need(rows, w).max() <= grip.least_adhesion_N[k] * scale
        total = wrench_balance_rows(grip.wrench.feet_m[k, legs, :2]) @ w.ravel()
        total += np.concatenate([grip.wrench.force_N[k], grip.wrench.moment_Nm[k]])
        assert np.abs(total).max() < 1e-14


def test_height_zero_reduces_to_the_in_plane_analysis(tmp_path, baseline):
    """h = 0 (foot pins of length 0): the in-plane dynamics are those of h = 0.05 (the plane's height
    does not enter them), M_x = M_y = 0, so no foot pulls, no pad moment is needed, point feet hold in
    every sample and F*_k is the planned forces' friction need alone: max over the feet of gauge(λ)/μ."""
    gait, traj, torques = baseline
    urdf = tmp_path / "flat.urdf"
    urdf.write_text(Path(DEFAULT_URDF).read_text().replace('xyz="0.06 0 -0.05"', 'xyz="0.06 0 0"'))
    flat = load_robot(urdf)
    assert flat.body_height_m == 0.0
    flat_torques = analyse_torques(flat, traj)
    np.testing.assert_allclose(flat_torques.contact_forces, torques.contact_forces, rtol=0, atol=1e-14)
    np.testing.assert_allclose(flat_torques.tau, torques.tau, rtol=0, atol=1e-14)
    cfg = GripConfig(friction_mu=0.5).point_feet()
    grip = analyse_grip(flat, traj, flat_torques.contact_forces, cfg)
    assert np.all(grip.wrench.moment_Nm[:, :2] == 0.0)
    np.testing.assert_allclose(grip.pull_N[traj.stance], 0.0, atol=1e-15)
    np.testing.assert_array_equal(grip.foot_wrench[traj.stance][:, M_PAD], 0.0)
    lam = flat_torques.contact_forces
    need = np.where(traj.stance, gauge(lam) / cfg.friction_mu, 0.0).max(axis=1)
    np.testing.assert_allclose(grip.least_adhesion_N, need, rtol=1e-12)
    summary = grip_summary(gait, grip)
    assert summary["point_feet"]["statement"] == "feasible for point feet"
    assert summary["max_abs_out_of_plane_moment_Nm"] == 0.0


def test_analyse_grip_equals_the_per_sample_route(two_feet):
    """analyse_grip (fast) on the baseline against least_adhesion sample by sample, point feet included."""
    cfg = GripConfig()
    gait = build_gait(GaitConfig())
    traj = baseline_trajectory(ROBOT, gait, BRANCH, 0.25, dt_s=0.05)
    grip = analyse_grip(ROBOT, traj, analyse_torques(ROBOT, traj).contact_forces, cfg)
    rows, point = contact_rows(cfg), contact_rows(cfg.point_feet())
    reference = np.array([least_adhesion(s, rows).adhesion_N for s in two_feet])
    np.testing.assert_allclose(grip.least_adhesion_N, reference, rtol=STAGE_REL)
    np.testing.assert_array_equal(grip.point_feet_adhesion_N, [least_adhesion(s, point).adhesion_N for s in two_feet])
    pulls = np.array([-least_adhesion(s, rows).wrench[:, F_N] for s in two_feet])
    np.testing.assert_allclose(grip.pull_N[traj.stance].reshape(-1, 2), pulls, rtol=1e-9, atol=1e-12)


def test_transfer_phases_hold_on_point_feet_and_the_figure_is_written(tmp_path, baseline, baseline_grip):
    """Three feet on the wall (transfer phases) hold on point feet; swing phases do not."""
    gait, _traj, _torques = baseline
    other = build_gait(GaitConfig(phases=(PhaseConfig(1, 1.8), PhaseConfig(0, 0.4), PhaseConfig(2, 1.8),
                                          PhaseConfig(0, 0.4), PhaseConfig(3, 1.6))))
    traj = baseline_trajectory(ROBOT, other, BRANCH, blend_fraction=0.4, dt_s=0.1)
    grip = analyse_grip(ROBOT, traj, analyse_torques(ROBOT, traj).contact_forces, GripConfig())
    three = traj.stance.all(axis=1)
    assert three.any() and np.all(np.isfinite(grip.point_feet_adhesion_N[three]))
    assert np.all(grip.point_feet_adhesion_N[~three] == math.inf)
    written = write_grip_figures(tmp_path, {"baseline": (gait, baseline_grip), "optimal": (other, grip)})
    assert [p.name for p in written] == ["grip_cycle.png"]
    assert written[0].read_bytes()[:8] == PNG_MAGIC and written[0].stat().st_size > 20_000
    with Image.open(written[0]) as image:
        assert min(image.size) > 300
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grip_cycle.png"]
