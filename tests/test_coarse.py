"""Coarse-to-fine start (ocp/coarse.py): the coarse optimum starts the fine grid, closer than the baseline."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from problems import ROBOT, config, transfer_schedule
from tripod_opt.config.load import parse_config
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.coarse import coarse_config, solve_coarse
from tripod_opt.ocp.ipopt import NEAR_OPTIMUM_IPOPT, WARM_START_IPOPT
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.stagewise import NEAR_OPTIMUM_FATROP, fatrop_options


def test_the_coarse_config_changes_the_grid_and_the_start_only():
    fine = config(nodes=8, trunk="free")
    fine = dataclasses.replace(fine, ocp=dataclasses.replace(fine.ocp, start="coarse", starts=3))
    coarse = coarse_config(fine, 3)
    assert (coarse.ocp.nodes_per_phase, coarse.ocp.start, coarse.ocp.starts) == (3, "baseline", 1)
    assert coarse.ocp.weights == fine.ocp.weights and coarse.stability == fine.stability
    assert coarse.ocp.limit_rows == fine.ocp.limit_rows and coarse.gait == fine.gait


def test_only_a_start_near_an_optimum_gets_the_small_barrier():
    cfg = config(nodes=3, trunk="free")
    gait = build_gait(cfg.gait)
    baseline = GaitOcp(ROBOT, gait, cfg)
    coarse = solve_coarse(ROBOT, gait, cfg, 2)
    near = GaitOcp(ROBOT, gait, cfg, start=(coarse.name, coarse.motion), near_optimum=True)
    assert baseline.ipopt_options().get("mu_init") != NEAR_OPTIMUM_IPOPT["mu_init"]
    assert near.ipopt_options()["mu_init"] == NEAR_OPTIMUM_IPOPT["mu_init"]
    # a warm start brings its own barrier: the primal-dual one wins over the primal start's
    assert near.ipopt_options(warm=True)["mu_init"] == WARM_START_IPOPT["mu_init"]
    # near_optimum without a start means nothing: the baseline is no optimum
    assert GaitOcp(ROBOT, gait, cfg, near_optimum=True).ipopt_options().get("mu_init") != NEAR_OPTIMUM_IPOPT["mu_init"]
    # the coarse optimum, resampled, is the fine problem's initial guess
    assert near.guess.source == "coarse-to-fine (from N = 2)"
    assert not np.allclose(near.x0, baseline.x0)


def test_the_fine_grid_from_the_coarse_optimum_starts_closer_and_solves_in_fewer_iterations():
    """Free trunk, 5 mm margin, N = 8, from the baseline and from the N = 3 optimum (resampled).

    What does not hang on IPOPT's path: the coarse start is far closer to the fine problem's rows (largest row
    violation 0.018 against the baseline's 0.5 with the default barrier, 0.034 when the coarse solve took the
    adaptive barrier to the other family of optima), and both solves end in an optimum whose ∫Στ² is within 5 %
    of the other's: this NLP has two families of optima 3.1–3.4 % apart (the cold solve lands in the upper one
    with mu_init = 0.05, the coarse-started one with the adaptive barrier), the baseline is at 3.9 times the
    optimum. Iterations, measured with the default options on 1 and 2 threads, repeated, and with MUMPS unscaled
    and AMD-ordered: 18 against 36; with mu_init = 0.05, 28 against 64; with the adaptive barrier 32 against 36:
    strictly fewer every time, not by a fixed ratio."""
    cfg = config(nodes=8, trunk="free", margin=0.005, limit_rows="screened")
    gait = build_gait(cfg.gait)
    baseline = GaitOcp(ROBOT, gait, cfg)
    cold = baseline.solve()
    coarse = solve_coarse(ROBOT, gait, cfg, 3)
    assert coarse.result.success and coarse.record()["nodes_per_phase"] == 3
    started = GaitOcp(ROBOT, gait, cfg, start=(coarse.name, coarse.motion), near_optimum=True)
    assert started.row_violation(started.x0) < 0.1 * baseline.row_violation(baseline.x0)
    fine = started.solve()
    assert cold.success and fine.success
    assert max(fine.worst_violation.values()) <= 1e-7
    assert fine.cost_terms["tau_sq"] == pytest.approx(cold.cost_terms["tau_sq"], rel=0.05)
    assert fine.iterations < cold.iterations


def test_with_free_durations_the_fine_grid_starts_on_the_schedule_the_coarse_optimum_chose():
    """Durations free (6 s cycle), N = 4 from the N = 2 optimum: the fine problem's durations start where the coarse
    optimum put them and its channels at the coarse motion on that schedule, far closer to its rows than the
    baseline, and the small barrier is the monotone one (from that start the adaptive one of free schedules
    stalled far from feasibility at 10 nodes per phase, whatever its mu_init)."""
    table = {"gait": {"phases": transfer_schedule()}, "stability": {"zmp_margin_m": 0.005},
             "ocp": {"nodes_per_phase": 4, "trunk": {"mode": "free"}, "timing": {"free": True},
                     "ipopt": {"print_level": 0}}}
    cfg = parse_config(table)
    gait = build_gait(cfg.gait)
    coarse = solve_coarse(ROBOT, gait, cfg, 2)
    assert coarse.result.success
    chosen = [p.duration_s for p in coarse.schedule.phases]
    assert max(abs(a - p.duration_s) for a, p in zip(chosen, gait.phases)) > 0.1  # it moved the schedule
    baseline = GaitOcp(ROBOT, gait, cfg)
    started = GaitOcp(ROBOT, gait, cfg, start=(coarse.name, coarse.motion), near_optimum=True,
                      start_gait=coarse.schedule)
    np.testing.assert_allclose([p.duration_s for p in started.chosen_gait(started.x0).phases], chosen, atol=1e-7)
    assert started.row_violation(started.x0) < 0.1 * baseline.row_violation(baseline.x0)
    assert started.ipopt_options()["mu_strategy"] == "monotone"
    assert started.solve().success


def test_fatrop_solves_the_fine_grid_from_the_coarse_optimum():
    """The fatrop route from the N = 3 optimum at N = 6 (free trunk, 5 mm, the headline's transfer phases):
    with fatrop's default barrier start (1e-3) it stopped unsolved (status 1, 55 iterations); near an optimum it
    starts at 1e-4 and solves. That the result is an optimum of the fine NLP, IPOPT checks: warm-started there on
    the same NLP, it ends where it started (to 1e-6 in ∫Στ², as in tests/test_stagewise.py; not against a cold
    solve, whose family of optima is its barrier path's)."""
    cfg = config(nodes=6, trunk="free", margin=0.005, limit_rows="screened", phases=transfer_schedule())
    cfg = dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, route="fatrop"))
    gait = build_gait(cfg.gait)
    coarse = solve_coarse(ROBOT, gait, cfg, 3)
    assert coarse.result.success
    fine = GaitOcp(ROBOT, gait, cfg, start=(coarse.name, coarse.motion), near_optimum=True)
    assert fatrop_options(cfg.ocp.ipopt, fine.near_optimum)["mu_init"] == NEAR_OPTIMUM_FATROP["mu_init"]
    result = fine.solve()
    assert result.success, result.status
    assert max(result.worst_violation.values()) <= 1e-7
    ipopt = GaitOcp(ROBOT, gait, dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, route="lifted")))
    check = ipopt.solve(warm=result)
    assert check.success
    assert check.cost_terms["tau_sq"] == pytest.approx(result.cost_terms["tau_sq"], rel=1e-6)
