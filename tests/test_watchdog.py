"""The watchdog's two rules (ocp/watchdog.py) on made-up iteration histories, and in a real solve."""

from __future__ import annotations

import dataclasses
import math

import pytest

from problems import build, transfer_schedule
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.watchdog import FREE_SCHEDULE_STALL_FACTOR, STALL_VIOLATION, WatchdogRule


def _run(rule: WatchdogRule, history: list[tuple[float, float]]) -> tuple[int | None, str]:
    """The iteration at which the watchdog trips on `history` (objective, violation), and why."""
    dog = rule.watch()
    for k, (objective, violation) in enumerate(history):
        if dog(objective, violation):
            return k, dog.reason
    return None, dog.reason


def test_a_solve_that_stays_far_from_feasibility_at_a_rising_objective_is_stalled_after_the_window():
    history = [(1.0 + k, 0.05) for k in range(200)]
    assert _run(WatchdogRule(window=50), history) == (50, "stalled")  # the window after the start


def test_one_iterate_near_feasibility_in_the_window_keeps_it_going():
    near = [(1.0, 0.05)] + [(2.0, 0.05)] * 40 + [(2.0, STALL_VIOLATION / 2)] + [(2.0, 0.05)] * 49
    assert _run(WatchdogRule(window=50), near) == (None, "")
    assert _run(WatchdogRule(window=50), near + [(2.0, 0.05)]) == (91, "stalled")


def test_a_solve_whose_objective_falls_below_the_start_is_not_stalled():
    """Far from feasibility but paying no objective for it (a free schedule's first iterations): going on."""
    falling = [(1.0, 0.5)] + [(0.5, 2.0)] * 120
    assert _run(WatchdogRule(window=50), falling) == (None, "")


def test_a_converging_solve_is_never_stopped():
    history = [(1.0 / (k + 1), 0.5 * 0.7**k) for k in range(300)]
    assert _run(WatchdogRule(), history) == (None, "")


@pytest.mark.parametrize("history,tripped_at", [
    ([(1.0, 0.5), (2e4, 0.1)], 1),  # objective past 1e4 × its start (floored at 1)
    ([(0.2, 0.5), (9e3, 0.1), (1.1e4, 0.1)], 2),  # the floor: 1e4 × max(0.2, 1)
    ([(1.0, 3.0), (1.0, 2.9e4), (1.0, 3.1e4)], 2),  # violation past 1e4 × 3
    ([(1.0, 0.5), (math.nan, 0.5)], 1),
    ([(1.0, 0.5), (1.0, math.inf)], 1),
])
def test_divergence_is_caught_at_once(history, tripped_at):
    assert _run(WatchdogRule(), history) == (tripped_at, "diverged")


def test_zero_switches_a_rule_off():
    assert _run(WatchdogRule(window=0), [(1.0, 0.05)] + [(2.0, 0.05)] * 300) == (None, "")
    assert _run(WatchdogRule(factor=0.0), [(1.0, 0.5), (1e9, 1e9)]) == (None, "")


def test_a_solve_the_watchdog_stops_says_so():
    """The paper's trunk line with a 5 mm ZMP margin is infeasible; IPOPT does not find the rows feasible, and
    the watchdog stops it at the end of its first window instead of running on to IPOPT's own verdict. Not IPOPT's
    path: no motion on the paper's trunk line satisfies the rows, and IPOPT's iterates stayed 0.20–0.26 (scaled)
    from feasibility, 20 times the stall threshold, with the default options, mu_init = 0.05, MUMPS unscaled and
    AMD-ordered, and the adaptive barrier, on 1 and 2 threads; none reached IPOPT's own verdict in the window."""
    ocp = build(nodes=3, margin=0.005, phases=transfer_schedule())
    result = ocp.solve()
    assert not result.success and result.outcome == "stalled"
    # the first window: iterations 0 … W − 1, or 1 … W when the start's own iterate (bound-pushed into the
    # interior) is at or below the start's objective
    assert result.iterations <= ocp.cfg.ocp.stall_iterations
    assert result.row_violation > STALL_VIOLATION


def test_free_schedules_get_a_longer_window():
    """With free durations (or footholds) the stall window is FREE_SCHEDULE_STALL_FACTOR times the configured one:
    their feasible solves look stalled for up to 32 iterations in a row on other barrier paths."""
    fixed = build(nodes=3, trunk="free", margin=0.005, phases=transfer_schedule())
    cfg = fixed.cfg
    free_cfg = dataclasses.replace(cfg, ocp=dataclasses.replace(
        cfg.ocp, timing=dataclasses.replace(cfg.ocp.timing, free=True)))
    free = GaitOcp(fixed.robot, fixed.gait, free_cfg)
    assert fixed.watchdog_rule().window == cfg.ocp.stall_iterations
    assert free.watchdog_rule().window == FREE_SCHEDULE_STALL_FACTOR * cfg.ocp.stall_iterations
