"""Infeasibility diagnosis on an artificially infeasible small problem: right family, phases and amount."""

from __future__ import annotations

import numpy as np
import pytest

from tripod_opt.checks.diagnose import diagnose, elastic_config
from tripod_opt.config import parse_config
from tripod_opt.experiment import prepare
from tripod_opt.model.kinematics import hip_position, reach_bounds_m
from tripod_opt.ocp.problem import GaitOcp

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
    assert capped.status == "Maximum_Iterations_Exceeded"
    assert "reach" in {s.family for s in capped.shortfalls}  # the real conflict is still named
    assert all(s.rows > 0 for s in capped.shortfalls)  # at the same cap the old rule named 9 with 0 rows
    assert "(elastic re-solve, which itself ended with Maximum_Iterations_Exceeded)" in capped.text()


def test_the_elastic_solve_is_not_capped_by_the_run_s_iteration_limit():
    cfg = parse_config({"ocp": {"ipopt": {"max_iter": 5, "tol": 1e-7}}})
    options = elastic_config(cfg).ocp.ipopt
    assert options["max_iter"] >= 1000 and options["tol"] == 1e-7


def test_the_elastic_solve_has_every_limit_row_and_the_adaptive_barrier_unless_configured():
    """A screened velocity or torque limit may be the conflict, so the elastic problem has all rows; the monotone
    barrier of the solves ran the elastic solve of a 60 mm margin into its iteration limit (docs/optimisation.md)."""
    elastic = elastic_config(parse_config({}))
    assert elastic.ocp.limit_rows == "all" and elastic.ocp.ipopt["mu_strategy"] == "adaptive"
    chosen = elastic_config(parse_config({"ocp": {"ipopt": {"mu_strategy": "monotone"}}}))
    assert chosen.ocp.ipopt["mu_strategy"] == "monotone"
