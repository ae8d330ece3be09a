"""Fine-grid verification of a solved gait: every family re-checked by the same code as the optimiser.

The small problem is the free-trunk gait with a 0.3 s transfer phase before each swing, 4 nodes per
phase and a 5 mm ZMP margin (solved in ~3 s). Measured on it (refine = 10, 41 points per phase):
dynamics 2e-16, stance slip 5e-13 m, swing 4e-13, periodic 1e-16, velocity and torque limits 0; ZMP
margin held (the optimiser's 0.1 mm buffer at the constraint points covers the dips between them —
without it the margin dipped by 0.19 mm). Between the nodes the swing joints' limits and the trunk box
(simple bounds at the nodes only) are exceeded slightly: 2e-4 rad (a swing hip), 2e-5 m (trunk y),
reach 1.5e-6 m²; the tests bound those dips loosely.
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from problems import TRUNK
from tripod_opt.analysis.metrics import analyse_gait, zmp_min_margin_by_phase
from tripod_opt.checks.verify import (
    LIMIT_TOL,
    fine_grid_times,
    limits_summary,
    limits_text,
    verification_summary,
    verification_table,
    verify_limits,
    verify_solution,
)
from tripod_opt.config.load import parse_config
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import sample_times
from tripod_opt.ocp.problem import GaitOcp

MARGIN = 0.005
PHASES = [{"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 1, "duration_s": 1.7},
          {"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 2, "duration_s": 1.7},
          {"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 3, "duration_s": 1.7}]


def small_config(margin: float = MARGIN):
    return parse_config({"gait": {"phases": PHASES}, "stability": {"zmp_margin_m": margin},
                         "ocp": {"nodes_per_phase": 4, "trunk": {"mode": "free"}, "ipopt": {"print_level": 0}}})


@pytest.fixture(scope="module")
def solved():
    robot = load_robot()
    cfg = small_config()
    gait = build_gait(cfg.gait)
    ocp = GaitOcp(robot, gait, cfg)
    res = ocp.solve()
    assert res.success, res.status
    return robot, gait, ocp, res.x


EXACT = {"continuity": 1e-8, "dynamics": 1e-8, "swing": 1e-8, "periodic": 1e-8, "stance_slip": 1e-6,
         "velocity_limits": 1e-6,
         "torque_limits": 1e-6}


def test_grid_is_refined_collocation_grid(solved):
    _, gait, ocp, _ = solved
    t, labels = fine_grid_times(ocp, refine=10)
    for phase in gait.phases:
        tp = t[labels == phase.index]
        assert tp.size == 10 * 4 + 1
        assert tp[0] == phase.start_s and phase.end_s - tp[-1] == pytest.approx(1e-12, abs=1e-14)
    # refine = points_per_interval reproduces the optimiser's own constraint points
    t_pts, labels_pts = fine_grid_times(ocp, refine=ocp.transcription.points_per_interval)
    np.testing.assert_allclose(t_pts, ocp.grid.t, atol=1e-11)
    np.testing.assert_array_equal(labels_pts, ocp.grid.phase)


def test_solution_satisfies_every_family_at_the_constraint_points(solved):
    _, _, ocp, x = solved
    checks = verify_solution(ocp, x, refine=ocp.transcription.points_per_interval)
    enabled = [f for f in ("dynamics", "swing", "zmp", "reach", "joint_limits", "velocity_limits", "torque_limits",
                           "periodic")]
    assert set(enabled) <= set(checks) and {"stance_slip", "zmp_margin", "trunk_bounds"} <= set(checks)
    for name, check in checks.items():
        assert check.violation <= EXACT.get(name, 1e-6), (name, check)
    assert checks["zmp_margin"].points == 3 * 16 + 3  # the swing phases' points
    assert checks["stance"].points == 0 and checks["stance"].label == "no rows"
    assert all(c.enforced for name, c in checks.items() if name != "grip")  # grip: switched off by default
    assert not checks["grip"].enforced


def test_fine_grid_exact_families_and_measured_dips(solved):
    _, _, ocp, x = solved
    checks = verify_solution(ocp, x, refine=10)
    for name, tol in EXACT.items():
        assert checks[name].violation <= tol, (name, checks[name])
        assert checks[name].points > 0
    assert checks["dynamics"].points == 6 * 41
    # between constraint points: measured dips of 0.1–0.2 mm (ZMP), 2.6 mrad (a swing hip), 5 mm (trunk y)
    assert checks["zmp_margin"].violation <= 5e-4
    assert checks["joint_limits"].violation <= 0.02
    assert checks["trunk_bounds"].violation <= 0.01
    assert checks["reach"].violation <= 1e-4


def test_raised_margin_is_reported_in_the_right_phase_by_the_right_amount(solved):
    robot, gait, ocp, x = solved
    base = verify_solution(ocp, x, refine=10)["zmp_margin"]
    strict = GaitOcp(robot, gait, small_config(margin=0.008))  # same decision layout, stricter requirement
    checks = verify_solution(strict, x, refine=10)
    zm = checks["zmp_margin"]
    assert zm.violation == pytest.approx(0.003 + base.worst_excess, abs=1e-12)
    assert 0.003 - ocp.cfg.ocp.zmp_buffer_m - 1e-6 <= zm.violation <= 0.0035
    assert zm.phase == base.phase and gait.phases[zm.phase].is_swing
    assert checks["zmp"].violation > 0 and gait.phases[checks["zmp"].phase].is_swing
    assert checks["dynamics"].violation <= 1e-8  # the motion did not change


def test_trunk_yaw_pushed_past_its_bound(solved):
    _, gait, ocp, x = solved
    trunk = ocp.channels[TRUNK]
    where = np.array(ca.Function("index", [ocp.x], [trunk.sym])(np.arange(x.size, dtype=float))).astype(int)
    phase = gait.phases[3]
    k = int(np.argmin(np.abs(trunk.grid.node_times - (phase.start_s + 0.5 * phase.duration_s))))
    t_node = trunk.grid.node_times[k]
    x_bad = x.copy()
    # the yaw at the start of interval k (the next interval's start is a separate column, tied to it
    # by a continuity row): 0.75 rad against the bound 0.6 rad, a jump of ~0.84 rad at the node
    col = trunk.grid.col_q(k)
    before = x[where[2, col]] * trunk.scale[2]
    x_bad[where[2, col]] = 0.75 / trunk.scale[2]
    checks = verify_solution(ocp, x_bad, refine=10)
    tb = checks["trunk_bounds"]
    assert tb.phase == 3 and tb.label.endswith("(row 3 of 3)")  # the yaw row
    assert t_node <= tb.time_s <= trunk.grid.node_times[k + 1]
    assert 0.15 <= tb.violation <= 0.25
    jump = checks["continuity"]
    assert jump.phase == 3 and jump.time_s == pytest.approx(t_node)
    assert jump.violation == pytest.approx(0.75 - before, rel=1e-6)
    # so far from the plan leg 3 cannot reach its foothold: the clipped IK shows as slip, as it should
    assert checks["reach"].phase == 3 and checks["stance_slip"].phase == 3


def test_table_and_summary(solved):
    _, _, ocp, x = solved
    checks = verify_solution(ocp, x, refine=2)
    table = verification_table(checks)
    lines = table.strip().splitlines()
    assert lines[0].startswith("| check |") and len(lines) == 2 + len(checks)
    assert any(line.startswith("| dynamics | yes |") for line in lines)
    summary = json.loads(json.dumps(verification_summary(checks)))
    assert summary["zmp_margin"]["unit"] == "m" and summary["stance"]["time_s"] is None


LIMITS = ("zmp_margin", "reach", "joint_limits", "velocity_limits", "torque_limits", "trunk_bounds")


def _limit(verification, name: str, grid: str):
    return next(c for c in verification.limits if c.limit == name and c.grid == grid)


def test_limits_on_both_grids_in_their_own_units(solved):
    """Every enforced limit on the fine and the output grid; the output grid's ZMP margin is the one the
    analysis of the same samples reports (summary.json's zmp_min_margin_m), shown in mm beside the required."""
    robot, gait, ocp, x = solved
    verification = verify_limits(ocp, x, output_dt_s=0.01)
    assert {(c.limit, c.grid) for c in verification.limits} == {(n, g) for n in LIMITS for g in ("fine", "output")}
    analysis = analyse_gait(robot, "optimal", ocp.trajectory(x, sample_times(gait, 0.01)))
    smallest = min(m for m in zmp_min_margin_by_phase(gait, analysis).values() if m is not None)
    zmp = _limit(verification, "zmp_margin", "output")
    assert zmp.reached_m == pytest.approx(smallest, abs=1e-12) and zmp.required_m == MARGIN
    shown = zmp.as_dict()
    assert shown["unit"] == "mm" and shown["required"] == pytest.approx(5.0)
    assert shown["reached"] == pytest.approx(smallest * 1e3, abs=1e-9)
    assert zmp.broken == (MARGIN - smallest > LIMIT_TOL)
    checks = verify_solution(ocp, x, refine=10)
    assert _limit(verification, "joint_limits", "fine").excess == checks["joint_limits"].worst_excess
    # the reach as a distance beyond the annulus: crossed exactly where its distance² row is
    assert (_limit(verification, "reach", "fine").excess > 0) == (checks["reach"].worst_excess > 0)
    assert _limit(verification, "reach", "fine").as_dict()["unit"] == "mm"


def test_a_raised_margin_breaks_the_zmp_limit_by_the_shortfall_in_mm(solved):
    _, _, ocp, x = solved
    held = verify_limits(ocp, x, output_dt_s=0.01)
    broken = verify_limits(ocp.with_config(small_config(margin=0.008)), x, output_dt_s=0.01)
    for grid in ("fine", "output"):
        before, after = _limit(held, "zmp_margin", grid), _limit(broken, "zmp_margin", grid)
        assert after.broken and after.reached_m == pytest.approx(before.reached_m, abs=1e-12)
        assert after.excess == pytest.approx(0.008 - before.reached_m, abs=1e-12)
        assert after.as_dict()["excess"] == pytest.approx((0.008 - before.reached_m) * 1e3, abs=1e-9)
    summary = json.loads(json.dumps(limits_summary(broken)))
    assert not summary["held"] and {"zmp_margin (fine grid)", "zmp_margin (output grid)"} <= set(summary["broken"])
    text = limits_text(broken.broken)
    assert "against 8 mm required" in text and "output grid" in text
