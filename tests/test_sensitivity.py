"""What each limit costs (ocp/sensitivity.py): the multipliers' prediction against warm re-solves, the signs."""

from __future__ import annotations

import numpy as np
import pytest

from problems import ROBOT, config, transfer_schedule
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.sensitivity import moved, sensitivities


@pytest.fixture(scope="module")
def solved():
    cfg = config(nodes=4, trunk="free", margin=0.005, phases=transfer_schedule(), limit_rows="screened")
    ocp = GaitOcp(ROBOT, build_gait(cfg.gait), cfg)
    result = ocp.solve()
    assert result.success
    return ocp, result, sensitivities(ocp, result)


def test_the_three_costliest_agree_with_warm_re_solves_within_ten_percent(solved):
    """Each limit tightened by 0.05 of its unit (mm, mrad, …): the re-solved optimum moves as dJ*/d(limit) × step
    predicts, to 10 % (measured within 0.2 % on the headline problem: benchmarks/sensitivity.py)."""
    ocp, result, entries = solved
    ocp.build_solver(warm=True)
    before = result.objective / ocp.objective_scale
    assert len(entries) >= 3 and all(e.gain_per_unit > 0 for e in entries[:3])
    for e in entries[:3]:
        step = -e.loosen * 0.05
        other, _ = moved(ocp, e, step)
        again = other.solve(warm=result)
        assert again.success
        change = again.objective / other.objective_scale - before
        assert change == pytest.approx(e.d_objective_per_unit * step, rel=0.1), e.limit


def test_tightening_a_binding_limit_costs_and_the_zmp_margin_costs_per_mm(solved):
    _, _, entries = solved
    assert all(a.gain_per_unit >= b.gain_per_unit for a, b in zip(entries, entries[1:]))  # sorted by cost
    zmp = next(e for e in entries if e.limit == "ZMP margin")
    assert zmp.unit == "mm" and zmp.value == pytest.approx(5.0) and zmp.d_objective_per_unit > 0  # a wider one costs
    assert np.isclose(zmp.percent_per_unit, 100 * zmp.d_objective_per_unit / solved[1].cost_terms["tau_sq"])
