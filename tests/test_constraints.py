"""Constraint families of the gait OCP, each alone on a small grid (constraints.py, GaitOcp.violations).

Two reference decision vectors on the paper's schedule (nodes_per_phase 3):

- ``x0``, the OCP's warm start from the baseline (LSPB swing legs);
- ``xc``, the same trunk with every swing leg on the joint-space cubic that
  leaves and lands at rest in the world (`problems.cubic_swing_x`): it is
  represented exactly by the transcription and its contact forces are
  resolved for its motion, so it satisfies dynamics and swing exactly.

Expected values come from independent numpy routes (Pinocchio FK and RNEA
in `dynamics.analyse_torques`, `stability.zmp_on_support_line`, the URDF
limits), never from the block expressions themselves.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import casadi as ca
import numpy as np
import pytest

from problems import (
    ROBOT,
    TRUNK,
    block_values,
    build,
    channel_indices,
    config,
    cubic_swing_x,
    excess,
    family_named,
    point_forces,
    point_trajectory,
    set_forces,
    transfer_schedule,
    zmp_row_margin_m,
)
from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.metrics import analyse_gait, zmp_min_margin_by_phase
from tripod_opt.analysis.stability import zmp_on_support_line
from tripod_opt.checks.diagnose import diagnose
from tripod_opt.checks.verify import verify_solution
from tripod_opt.config.ocp_sections import ConstraintsConfig
from tripod_opt.model.robot import BASE_DOF, joint_rows
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.channels import ChannelId
from tripod_opt.ocp.constraints import CATALOGUE, ConstraintFamily, make_block
from tripod_opt.ocp.problem import GaitOcp

STRIDE_SPEED = 0.03 / 6.0  # Δy / T: the baseline swing foot's velocity at lift-off
TOL = 1e-9
FAMILY_NAMES = {cls.name for cls in CATALOGUE if getattr(ConstraintsConfig(), cls.name)}  # switched on by default


@pytest.fixture(scope="module")
def paper():
    return build(nodes=3)


@pytest.fixture(scope="module")
def xc(paper):
    return cubic_swing_x(paper, paper.x0)


def _block(ocp, x, family, label_part):
    matches = [(b, v) for b, v in block_values(ocp, x, family) if label_part in b.label]
    assert len(matches) == 1, [b.label for b, _ in block_values(ocp, x, family)]
    return matches[0]


def test_blocks_are_well_formed(paper):
    fixed_trunk = {"periodic", "trunk_bounds"}
    assert {b.family for b in paper.blocks} == FAMILY_NAMES - {"stance"} - fixed_trunk
    for b in paper.blocks:
        for arr in (b.lower, b.upper, b.phase, b.time_s, b.scale):
            assert arr.shape == (b.size,), (b.family, b.label)
        assert np.all(b.lower <= b.upper) and np.all(b.scale > 0)
        for p, t in zip(b.phase, b.time_s):
            ph = paper.gait.phases[p]
            assert ph.start_s - 1e-12 <= t <= ph.end_s + 1e-12


# --- dynamics -----------------------------------------------------------------------------------


def test_dynamics_satisfied_by_balanced_forces_and_violated_by_a_force_error(paper, xc):
    assert paper.violations(xc)["dynamics"] <= TOL
    traj = point_trajectory(paper, xc)
    np.testing.assert_allclose(analyse_torques(ROBOT, traj, point_forces(paper, xc)).base_residual, 0.0,
                               atol=1e-12)
    m = int(np.flatnonzero(paper.grid.phase == 1)[5])  # a point in the swing of leg 2: feet 1 and 3 on the wall
    forces = point_forces(paper, xc)
    delta = 0.02  # N, 2 % of the weight
    forces[m, 0, 0] += delta
    x = set_forces(paper, xc, forces)
    assert paper.violations(x)["dynamics"] == pytest.approx(delta, rel=1e-9)
    (block, values), = block_values(paper, x, "dynamics")
    worst = int(np.argmax(excess(block, values)))
    assert block.phase[worst] == 1 and block.time_s[worst] == pytest.approx(paper.grid.t[m])
    assert values[worst] == pytest.approx(-delta, rel=1e-9)  # base force x: rnea − Jᵀλ


def test_warm_start_forces_balance_the_baseline_only_approximately(paper):
    """x0 carries the baseline's forces, but its swing motion is the transcription's fit of the LSPB."""
    assert paper.violations(paper.x0)["dynamics"] < 1e-3 * ROBOT.weight_N


# --- stance -------------------------------------------------------------------------------------


def test_stance_feet_cannot_slip(paper, xc):
    """No rows: stance legs are the IK of their footholds; checked on a 1 ms grid with Pinocchio FK."""
    assert not [b for b in paper.blocks if b.family == "stance"]
    t = np.linspace(0.0, paper.gait.cycle_s, 6001)
    for x in (paper.x0, xc):
        slip = analyse_gait(ROBOT, "x", paper.trajectory(x, t)).slip_m
        assert slip.max() <= 1e-12


# --- swing --------------------------------------------------------------------------------------


def test_swing_lift_off_of_the_warm_start(paper):
    """The baseline's swing foot leaves its foothold exactly, with the trunk's velocity (0, Δy/T)."""
    feet = analyse_torques(ROBOT, point_trajectory(paper, paper.x0)).foot_positions_m
    for phase in paper.gait.swing_phases:
        leg = phase.swing_leg
        m = int(np.flatnonzero(paper.grid.phase == phase.index)[0])
        np.testing.assert_allclose(feet[m, leg - 1], phase.footholds_start_m[leg - 1], atol=1e-12)
        _, pos = _block(paper, paper.x0, "swing", f"leg {leg} foot at lift-off")
        np.testing.assert_allclose(pos, 0.0, atol=1e-12)
        _, vel = _block(paper, paper.x0, "swing", f"leg {leg} foot velocity at lift-off")
        np.testing.assert_allclose(vel, [0.0, STRIDE_SPEED], atol=1e-12)
    assert paper.violations(paper.x0)["swing"] == pytest.approx(STRIDE_SPEED, rel=1e-9)


def test_swing_satisfied_by_the_cubic(paper, xc):
    assert paper.violations(xc)["swing"] <= 1e-12
    traj = point_trajectory(paper, xc)
    feet = analyse_torques(ROBOT, traj).foot_positions_m
    for phase in paper.gait.swing_phases:
        i = phase.swing_leg - 1
        cols = np.flatnonzero(paper.grid.phase == phase.index)
        np.testing.assert_allclose(feet[cols[0], i], phase.footholds_start_m[i], atol=1e-12)
        np.testing.assert_allclose(feet[cols[-1], i], phase.footholds_end_m[i], atol=1e-11)


def test_swing_violated_by_a_rotated_leg(paper, xc):
    """Every hip node of the swing of leg 1 + 0.05 rad: the feet miss by what Pinocchio FK says."""
    idx = channel_indices(paper, ChannelId(0))
    x = xc.copy()
    grid = paper.channels[ChannelId(0)].grid
    x[idx[0, [grid.col_q(k) for k in range(grid.n_intervals + 1)]]] += 0.05  # scale of joints: 1 rad
    feet = analyse_torques(ROBOT, point_trajectory(paper, x)).foot_positions_m
    phase = paper.gait.phases[0]
    cols = np.flatnonzero(paper.grid.phase == 0)
    for m, target, when in ((cols[0], phase.footholds_start_m[0], "lift-off"),
                            (cols[-1], phase.footholds_end_m[0], "touch-down")):
        expected = feet[m, 0] - target
        assert np.abs(expected).max() > 1e-3  # a real miss (~ 0.05 rad × 0.1 m)
        block, values = _block(paper, x, "swing", f"leg 1 foot at {when}")
        np.testing.assert_allclose(values, expected, rtol=1e-9, atol=1e-14)
        assert excess(block, values).max() == pytest.approx(np.abs(expected).max(), rel=1e-9)
    for b, _ in block_values(paper, x, "swing"):
        assert set(b.phase) == {int(b.label.split()[1]) - 1}  # the paper's phase k swings leg k + 1


# --- ZMP ----------------------------------------------------------------------------------------


def _zmp_margins_m(ocp, x):
    """Per swing phase: (points, margin in metres from the block rows, margin from stability.py, σ(d × F))."""
    forces = point_forces(ocp, x)
    out = {}
    for block, values in block_values(ocp, x, "zmp"):
        rows = values.reshape(-1, 3)  # per point: lower end, upper end, normal load
        phase = ocp.gait.phases[int(block.phase[0])]
        cols = np.flatnonzero(ocp.grid.phase == phase.index)
        assert np.all(block.phase == phase.index) and rows.shape[0] == cols.size
        ia, ib = (leg - 1 for leg in phase.stance_legs)
        pa, pb = phase.footholds_start_m[ia], phase.footholds_start_m[ib]
        length = np.linalg.norm(pb - pa)
        from_rows = np.minimum(rows[:, 0], rows[:, 1]) / rows[:, 2] * length + zmp_row_margin_m(ocp)
        ref = zmp_on_support_line(pa, pb, forces[cols, ia], forces[cols, ib]).margin_m
        out[phase.index] = (cols, from_rows, ref, rows[:, 2])
    return out


@pytest.mark.parametrize("which", ["x0", "xc"])
def test_zmp_violated_in_the_swing_of_leg_2_only(paper, xc, which):
    x = paper.x0 if which == "x0" else xc
    blocks = block_values(paper, x, "zmp")
    assert sorted(int(b.phase[0]) for b, _ in blocks) == [0, 1, 2]
    for block, values in blocks:
        worst = excess(block, values).max()
        if block.phase[0] == 1:
            assert "(1, 3)" in block.label and worst > 0.005  # N·m
        else:
            assert worst <= 0.0
    margins = _zmp_margins_m(paper, x)
    for phase, (_, from_rows, ref, normal) in margins.items():
        np.testing.assert_allclose(from_rows, ref, rtol=1e-9, atol=1e-12)  # the rows are the ZMP of docs/model.md
        assert np.all(normal > 0)
        assert (ref.min() < 0) == (phase == 1)
    # the family's worst violation, in N·m, is the margin in metres times σ(d × F) / |d|
    cols, _, ref, normal = margins[1]
    phase = paper.gait.phases[1]
    length = np.linalg.norm(np.subtract(*phase.footholds_start_m[[2, 0]]))
    required = zmp_row_margin_m(paper)  # the configured margin (0 here) plus the OCP's point buffer
    assert paper.violations(x)["zmp"] == pytest.approx(np.max((required - ref) * normal / length), rel=1e-9)


def test_zmp_of_the_warm_start_matches_the_baseline(paper):
    """Baseline on a 1 ms grid: ZMP 26–28 mm outside the support line in phase 1; the points see the same."""
    base = analyse_gait(ROBOT, "baseline", baseline_trajectory(ROBOT, paper.gait, (-1, 1, 1), dt_s=0.001))
    dense = zmp_min_margin_by_phase(paper.gait, base)
    assert -0.028 <= dense["1"] <= -0.026
    assert dense["0"] > 0 and dense["2"] > 0
    _, from_rows, _, _ = _zmp_margins_m(paper, paper.x0)[1]
    assert -0.028 <= from_rows.min() <= -0.026
    assert from_rows.min() == pytest.approx(dense["1"], abs=1e-3)


def test_zmp_margin_shifts_the_rows_by_the_margin(paper):
    """With a 5 mm margin the rows measure (distance from the nearer end) − 5 mm, on the same forces."""
    with_margin = build(nodes=3, margin=0.005)
    a = _zmp_margins_m(paper, paper.x0)
    b = _zmp_margins_m(with_margin, with_margin.x0)
    for phase in (0, 1, 2):
        np.testing.assert_allclose(b[phase][2], a[phase][2], atol=1e-15)  # same ZMP from stability.py
        np.testing.assert_allclose(b[phase][1], a[phase][2], rtol=1e-9, atol=1e-12)  # rows + margin = ZMP
    worst_a, worst_b = paper.violations(paper.x0)["zmp"], with_margin.violations(with_margin.x0)["zmp"]
    cols, _, ref, normal = b[1]
    length = np.linalg.norm(np.subtract(*paper.gait.phases[1].footholds_start_m[[2, 0]]))
    assert zmp_row_margin_m(with_margin) - zmp_row_margin_m(paper) == pytest.approx(0.005, abs=1e-15)
    assert worst_b == pytest.approx(np.max((zmp_row_margin_m(with_margin) - ref) * normal / length), rel=1e-9)
    assert worst_b > worst_a


# --- reach --------------------------------------------------------------------------------------


def test_reach_satisfied_and_violated_by_a_straight_knee(paper, xc):
    assert paper.violations(xc)["reach"] == 0.0
    for block, values in block_values(paper, xc, "reach"):
        leg = ROBOT.legs[int(block.label.split()[1]) - 1]
        traj = point_trajectory(paper, xc)
        hips = traj.q[:, :2] + leg.hip_radius_m * np.stack(
            [np.cos(traj.q[:, 2] + leg.hip_angle_rad), np.sin(traj.q[:, 2] + leg.hip_angle_rad)], axis=1)
        feet = analyse_torques(ROBOT, traj).foot_positions_m[:, int(block.label.split()[1]) - 1]
        np.testing.assert_allclose(values, ((feet - hips) ** 2).sum(axis=1), rtol=1e-12)
    # straighten the knee of leg 1 at the interior node k = 1 of its swing: |foot − hip| = L1 + L2
    grid = paper.channels[ChannelId(0)].grid
    x = xc.copy()
    x[channel_indices(paper, ChannelId(0))[1, grid.col_q(1)]] = 0.0
    leg = ROBOT.legs[0]
    outer, eps = leg.thigh_m + leg.shank_m, paper.cfg.reach.epsilon_m + paper.cfg.ocp.reach_buffer_m  # the rows' own
    assert paper.violations(x)["reach"] == pytest.approx(outer**2 - (outer - eps) ** 2, rel=1e-9)
    block, values = _block(paper, x, "reach", "leg 1")
    worst = int(np.argmax(excess(block, values)))
    assert block.phase[worst] == 0 and block.time_s[worst] == pytest.approx(grid.node_times[1])


# --- joint position and velocity limits -----------------------------------------------------------


def _expected_joint_violation(ocp, x, values_name, lower, upper):
    traj = point_trajectory(ocp, x)
    values = getattr(traj, values_name)[:, BASE_DOF:]
    worst = np.maximum(lower - values, values - upper)
    worst[ocp.node_variable_mask()[:, BASE_DOF:]] = -np.inf  # node values are bounded as variables, not as rows
    return max(float(worst.max()), 0.0)


@pytest.mark.parametrize(("family", "name", "col", "shift"), [
    ("joint_limits", "q", "col_q", 2.0),  # rad, on the hip node
    ("velocity_limits", "v", "col_v", 30.0),  # rad/s
])
def test_joint_rows_against_urdf_limits(paper, xc, family, name, col, shift):
    buffer = family_named(paper, "joint_limits").buffer_rad if name == "q" else 0.0  # rows tightened by the buffer
    lower, upper = (ROBOT.q_lower + buffer, ROBOT.q_upper - buffer) if name == "q" else (-ROBOT.v_max, ROBOT.v_max)
    assert paper.violations(xc)[family] == 0.0
    assert _expected_joint_violation(paper, xc, name, lower, upper) == 0.0
    grid = paper.channels[ChannelId(0)].grid
    x = xc.copy()
    x[channel_indices(paper, ChannelId(0))[0, getattr(grid, col)(1)]] += shift
    expected = _expected_joint_violation(paper, x, name, lower, upper)
    assert expected > 0.1
    assert paper.violations(x)[family] == pytest.approx(expected, rel=1e-9)


def test_swing_node_values_carry_the_urdf_limits_as_simple_bounds(paper):
    idx = channel_indices(paper, ChannelId(2))  # leg 3
    grid = paper.channels[ChannelId(2)].grid
    j = joint_rows(3)
    for k in range(grid.n_intervals + 1):
        np.testing.assert_array_equal(paper.lbx[idx[:, grid.col_q(k)]], ROBOT.q_lower[j.start - BASE_DOF:][:2])
        np.testing.assert_array_equal(paper.ubx[idx[:, grid.col_q(k)]], ROBOT.q_upper[j.start - BASE_DOF:][:2])
        np.testing.assert_array_equal(paper.ubx[idx[:, grid.col_v(k)]], ROBOT.v_max[j.start - BASE_DOF:][:2])
    assert np.all(np.isinf(paper.ubx[idx[:, grid.col_a(0)]]))


# --- torque limits ------------------------------------------------------------------------------


def test_torque_rows_are_pinocchio_torques(paper, xc):
    traj = point_trajectory(paper, xc)
    (block, values), = block_values(paper, xc, "torque_limits")
    tau = analyse_torques(ROBOT, traj, point_forces(paper, xc)).tau  # (M, 6)
    np.testing.assert_allclose(values, tau.ravel(), rtol=1e-9, atol=1e-12)  # point-major, joint rows
    np.testing.assert_allclose(block.upper, np.tile(ROBOT.tau_max, traj.t.size))
    assert paper.violations(xc)["torque_limits"] == 0.0
    # forces ×30: torques beyond the URDF effort limits by exactly what Pinocchio gives
    x = set_forces(paper, xc, 30.0 * point_forces(paper, xc))
    tau = analyse_torques(ROBOT, traj, 30.0 * point_forces(paper, xc)).tau
    expected = float(np.max(np.abs(tau) - ROBOT.tau_max))
    assert expected > 0.1
    assert paper.violations(x)["torque_limits"] == pytest.approx(expected, rel=1e-9)


# --- periodicity --------------------------------------------------------------------------------


def test_periodic_satisfied_by_the_warm_start_and_violated_by_a_shift():
    ocp = build(nodes=3, trunk="free")
    assert ocp.violations(ocp.x0)["periodic"] <= 1e-15
    (block, values), = block_values(ocp, ocp.x0, "periodic")
    assert block.size == 6
    grid = ocp.channels[TRUNK].grid
    n = grid.n_intervals
    idx = channel_indices(ocp, TRUNK)
    # the end of the cycle is the end of the last interval, integrated from its start node
    for row, delta, scale in ((0, 0.004, 0.01), (1, -0.003, 0.01), (2, 0.05, 0.1)):
        x = ocp.x0.copy()
        x[idx[row, grid.col_q(n - 1)]] += delta / scale
        _, values = block_values(ocp, x, "periodic")[0]
        expected = np.zeros(6)
        expected[row] = delta
        np.testing.assert_allclose(values, expected, atol=1e-15)
        assert ocp.violations(x)["periodic"] == pytest.approx(abs(delta), rel=1e-9)
    # a rate error at the last interval's start: the end rate by δ and the end pose by h δ
    x = ocp.x0.copy()
    x[idx[1, grid.col_v(n - 1)]] += 0.002 / 0.01
    _, values = block_values(ocp, x, "periodic")[0]
    h = grid.node_times[-1] - grid.node_times[-2]
    np.testing.assert_allclose(values, [0, 0.002 * h, 0, 0, 0.002, 0], atol=1e-15)


# --- switching families off -------------------------------------------------------------------------


@pytest.mark.parametrize("family", sorted(FAMILY_NAMES - {"stance"}))
def test_each_family_can_be_switched_off(family):
    ocp = build(nodes=3, trunk="free", constraints={family: False})
    families = {b.family for b in ocp.blocks}
    assert family not in families
    assert families == FAMILY_NAMES - {"stance", family}
    assert family not in ocp.violations(ocp.x0)


# --- a new family: one class and one config entry ---------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TrunkWindow(ConstraintFamily):
    """Test-only: during the swing of `leg` the trunk centre stays at lower_m ≤ x_b ≤ upper_m."""

    gait: object
    leg: int
    lower_m: float
    upper_m: float

    name: ClassVar[str] = "trunk_window"
    unit: ClassVar[str] = "m"

    @classmethod
    def from_config(cls, cfg, robot, gait):
        return cls(gait, 3, 0.0, 0.03)

    def blocks(self, pts):
        phase = next(p for p in self.gait.swing_phases if p.swing_leg == self.leg)
        cols = pts.cols(phase.index)
        x = pts.q[0:1, cols]  # two one-sided rows, so that an empty window is still a well-posed NLP
        return [make_block(self.name, f"trunk x in the swing of leg {self.leg}", pts, cols, ca.vertcat(x, x),
                           [self.lower_m, -np.inf], [np.inf, self.upper_m], 0.01)]


class EmptyTrunkWindow(TrunkWindow):
    """The same family with lower > upper: infeasible whatever the rest of the problem does."""

    @classmethod
    def from_config(cls, cfg, robot, gait):
        return cls(gait, 3, 0.02, 0.01)


@dataclasses.dataclass(frozen=True)
class ConstraintsWithWindow(ConstraintsConfig):
    trunk_window: bool = True  # the family's one config entry


def _with_window(cfg, on: bool = True):
    return dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, constraints=ConstraintsWithWindow(
        **dataclasses.asdict(cfg.ocp.constraints), trunk_window=on)))


@pytest.mark.slow  # three solves and an elastic diagnosis (about 10 s)
def test_a_new_family_is_enforced_verified_and_diagnosed():
    """The headline's free-trunk schedule (4 nodes) moves the trunk to x ≈ −21 mm in the swing of leg 3;
    a family asking x ≥ 0 there is imposed by the OCP, checked by the verification and named by the
    diagnosis when it cannot hold — with no code outside its class."""
    base = config(nodes=4, trunk="free", margin=0.005, phases=transfer_schedule())
    gait = build_gait(base.gait)
    catalogue = (*CATALOGUE, TrunkWindow)
    free = GaitOcp(ROBOT, gait, _with_window(base, on=False), catalogue=catalogue)
    free_x = free.solve().x
    off = verify_solution(free, free_x)["trunk_window"]
    assert not off.enforced and off.violation > 0.015  # checked even when switched off: x ≈ −21 mm
    ocp = GaitOcp(ROBOT, gait, _with_window(base), catalogue=catalogue)
    result = ocp.solve()
    assert result.success
    assert result.worst_violation["trunk_window"] <= 1e-9
    on = verify_solution(ocp, result.x)["trunk_window"]
    assert on.enforced and on.violation <= 1e-5 and on.unit == "m"  # between the points too (no buffer)
    assert ocp.gait.phases[on.phase].swing_leg == 3

    infeasible = GaitOcp(ROBOT, gait, _with_window(base), catalogue=(*CATALOGUE, EmptyTrunkWindow))
    assert not infeasible.solve().success
    diagnosis = diagnose(infeasible, progress=lambda _m: None)
    (short,) = diagnosis.shortfalls
    assert short.family == "trunk_window" and gait.phases[short.phase].swing_leg == 3
    assert short.max_slack == pytest.approx(0.005, rel=1e-3)  # half the empty window's width, in metres
