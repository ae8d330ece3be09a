"""Infeasibility diagnosis on an artificially infeasible small problem: right family, phases and amount."""

from __future__ import annotations

import numpy as np
import pytest

from tripod_opt.checks.diagnose import decide, diagnose, elastic_config, solve_elastic
from tripod_opt.config.load import parse_config
from tripod_opt.experiment import prepare
from tripod_opt.model.kinematics import hip_position, reach_bounds_m
from tripod_opt.ocp.problem import SUCCESS, GaitOcp
from tripod_opt.testing import transfer_schedule

EPSILON_M = 0.03  # shrinks leg 3's annulus to 70 mm: its stance foothold, 76–93 mm from the hip, is out of reach


@pytest.fixture(scope="module")
def diagnosed():
    cfg = parse_config({"reach": {"epsilon_m": EPSILON_M},
                        "ocp": {"nodes_per_phase": 3, "constraints": {"zmp": False},
                                "ipopt": {"print_level": 0, "max_iter": 200}}})
    prep = prepare(cfg)
    ocp = GaitOcp(prep.robot, prep.gait, cfg)
    result = ocp.solve()
    return prep, ocp, result, diagnose(ocp, progress=lambda _m: None)


def test_the_solve_fails(diagnosed):
    _, _, result, _ = diagnosed
    assert not result.success


def test_diagnosis_names_reach_in_the_phases_where_leg_3_stands(diagnosed):
    _, _, _, diagnosis = diagnosed
    assert {s.family for s in diagnosis.shortfalls} == {"reach"}
    assert sorted(s.phase for s in diagnosis.shortfalls) == [0, 1, 2]  # stance in 0, 1; lift-off in 2
    assert all("leg 3" in s.label for s in diagnosis.shortfalls)
    assert "reach in phase 0" in diagnosis.text()


def test_diagnosis_amount_is_the_geometric_excess(diagnosed):
    """With the trunk on the paper's line, leg 3 is farthest from its foothold at the end of phase 0 (t = 2 s)."""
    prep, ocp, _, diagnosis = diagnosed
    leg = prep.robot.legs[2]
    phase0 = next(s for s in diagnosis.shortfalls if s.phase == 0)
    pose = prep.gait.paper_trunk(2.0)[0]
    d_sq = float(np.sum((prep.gait.footholds_m[2] - hip_position(leg, pose)) ** 2))
    # the relaxed rows are the OCP's: the annulus shrunk by ε and by the point buffer
    expected = d_sq - (reach_bounds_m(leg)[1] - EPSILON_M - ocp.cfg.ocp.reach_buffer_m) ** 2
    assert phase0.time_s == pytest.approx(2.0)
    assert phase0.max_slack == pytest.approx(expected, rel=1e-6)


def test_a_capped_elastic_solve_names_only_families_with_violated_rows(diagnosed):
    """Stopped after 3 iterations, the elastic iterate has slack on rows that already hold; those are no
    shortfall (a capped diagnosis named 37 families with 0 rows)."""
    _, ocp, _, _ = diagnosed
    capped = diagnose(ocp, progress=lambda _m: None, ipopt={"max_iter": 3})
    assert capped.status not in SUCCESS and capped.iterations == 3  # stopped at the cap this test sets
    assert "reach" in {s.family for s in capped.shortfalls}  # the real conflict is still named
    assert all(s.rows > 0 for s in capped.shortfalls)  # at the same cap the old rule named 9 with 0 rows
    assert f"(elastic re-solve, which itself ended with {capped.status})" in capped.text()


def test_the_elastic_solve_has_its_own_budget_not_the_run_s_caps():
    cfg = parse_config({"ocp": {"elastic_max_iter": 321, "ipopt": {"max_iter": 5, "tol": 1e-7, "max_cpu_time": 2.0}}})
    options = elastic_config(cfg).ocp.ipopt
    assert options["max_iter"] == 321 and options["tol"] == 1e-7 and "max_cpu_time" not in options


def test_the_elastic_solve_has_every_limit_row_and_the_adaptive_barrier_unless_configured(diagnosed):
    """A screened velocity or torque limit may be the conflict, so the elastic problem has all rows; the monotone
    barrier of the solves ran the elastic solve of a 60 mm margin into its iteration limit (docs/optimisation.md)."""
    _, ocp, _, _ = diagnosed
    solve = solve_elastic(ocp, progress=lambda _m: None, limit_rows="all")
    assert not solve.ocp.screened and solve.ocp.ipopt_options()["mu_strategy"] == "adaptive"
    chosen = elastic_config(parse_config({"ocp": {"ipopt": {"mu_strategy": "monotone"}}}))
    assert chosen.ocp.ipopt["mu_strategy"] == "monotone"


def test_every_relaxed_row_starts_satisfied_and_relaxes_only_finite_sides(diagnosed):
    """Each slack starts at the violation it relaxes at the initial guess, so every relaxed row holds there (the
    start violates the original rows: leg 3's foothold is out of reach); a one-sided row stays one row, a
    two-sided one becomes two, and each family has one slack per phase, held as one copy per constraint point
    (shared by the family's rows there) tied in a chain."""
    _, ocp, _, _ = diagnosed
    solve = solve_elastic(ocp, progress=lambda _m: None, limit_rows=ocp.cfg.ocp.limit_rows)
    elastic = solve.ocp
    assert ocp.row_violation(ocp.x0) > 1e-3
    relaxed = [r.block for r in solve.relaxation.slacks]
    sides = sum(int(np.isfinite(b.lower).sum() + np.isfinite(b.upper).sum()) for b in relaxed)
    kept = sum(b.size for b, rows in zip(elastic.blocks, elastic.block_rows) if rows is not None)
    continuity = ocp.g.numel() - sum(b.size for b in ocp.blocks)
    points = {(b.family, int(p), float(t)) for b in relaxed for p, t in zip(b.phase, b.time_s)}
    groups = {(family, phase) for family, phase, _ in points}
    chains = len(points) - len(groups)  # the copies of a (family, phase) tied one to the next
    assert elastic.g.numel() == continuity + kept + sides + chains
    starts: dict[tuple[str, int], set[float]] = {}
    for r in solve.relaxation.slacks:  # one slack per family and phase: all its copies start equal
        start = elastic.values(elastic.x0, r.slack)[0].ravel()
        for phase in np.unique(r.block.phase):
            starts.setdefault((r.block.family, int(phase)), set()).update(start[r.block.phase == phase])
    assert starts.keys() == groups and all(len(values) == 1 for values in starts.values())
    g = elastic.values(elastic.x0, elastic.g)[0].ravel()
    at = np.concatenate([np.arange(elastic.g.numel())[r.rows] for r in solve.relaxation.slacks])
    assert np.max(np.maximum(elastic.lbg[at] - g[at], g[at] - elastic.ubg[at])) <= 1e-12


def test_decide_calls_an_out_of_reach_foothold_infeasible_and_names_reach(diagnosed):
    """... and shows its progress: the elastic solve's iterations reach the hook, its end a log line."""
    _, ocp, result, _ = diagnosed
    lines, seen = [], []
    decision = decide(ocp, result, progress=lines.append, iterations=seen.append)
    assert decision.verdict == "infeasible" and decision.point is None
    assert {s.family for s in decision.diagnosis.shortfalls} == {"reach"}
    assert decision.text() == decision.diagnosis.text()
    assert [it.number for it in seen] == list(range(decision.diagnosis.iterations + 1))
    assert f"after {decision.diagnosis.iterations} iterations" in lines[-1]


def test_decide_calls_a_feasible_problem_feasible_with_a_point_that_satisfies_every_row():
    """IPOPT stopped after 3 iterations on a feasible problem: the elastic problem needs no slack, and its motion
    satisfies every row of the original problem (checked on the original problem started from that motion,
    whose channels are the elastic point's and whose forces are re-resolved, not on the elastic problem)."""
    cfg = parse_config({"gait": {"phases": transfer_schedule()}, "stability": {"zmp_margin_m": 0.005},
                        "ocp": {"nodes_per_phase": 3, "trunk": {"mode": "free"},
                                "ipopt": {"print_level": 0, "max_iter": 3}}})
    prep = prepare(cfg)
    ocp = GaitOcp(prep.robot, prep.gait, cfg)
    result = ocp.solve()
    assert not result.success and result.row_violation > 1e-3
    decision = decide(ocp, result, progress=lambda _m: None)
    assert decision.verdict == "feasible" and decision.source == "the elastic problem"
    assert "needs no slack" in decision.text()
    point_ocp, x = decision.point
    again = GaitOcp(prep.robot, prep.gait, cfg, start=("elastic", lambda t: point_ocp.trajectory(x, t)))
    assert again.row_violation(again.x0) < 1e-5
