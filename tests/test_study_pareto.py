"""Pareto extraction on hand-made cases."""

from __future__ import annotations

import numpy as np

from tripod_opt.study.pareto import non_dominated, pareto_front


def test_hand_made_front_minimising_both():
    # (cycle time, torque): c is beaten by b in both; e equals d (neither dominates); f has no value
    values = np.array([[3.0, 9.0], [6.0, 4.0], [7.0, 5.0], [12.0, 2.0], [12.0, 2.0], [np.nan, 0.1], [2.0, 9.0]])
    mask = non_dominated(values, [False, False])
    # a (3, 9) is dominated by g (2, 9): equal torque, shorter cycle
    assert mask.tolist() == [False, True, False, True, True, False, True]


def test_maximising_a_metric_turns_it_round():
    values = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 1.5]])
    assert non_dominated(values, [False, False]).tolist() == [True, False, False]
    # larger x now better: (3, 1.5) beats (2, 2) in both, (1, 1) keeps the lowest y
    assert non_dominated(values, [True, False]).tolist() == [True, False, True]
    assert non_dominated(values, [True, True]).tolist() == [False, True, True]


def test_front_of_table_rows_skips_unsolved_points():
    rows = [{"point": k, "status": s, "cycle_s": c, "tau_sq_integral_N2m2s": t}
            for k, (s, c, t) in enumerate([("solved", 3.0, 5.0), ("solved", 6.0, 2.0), ("unsolved", 9.0, 0.1),
                                            ("solved", 12.0, 3.0), ("solved", 9.0, 1.0)])]
    front = pareto_front(rows, "cycle_s", "tau_sq_integral_N2m2s")
    assert front.points == (0, 1, 4)  # in increasing cycle time; point 2 does not count, point 3 is dominated by 4
    speed = pareto_front([{**r, "climb_speed_m_s": 0.03 / r["cycle_s"]} for r in rows], "max:climb_speed_m_s",
                         "tau_sq_integral_N2m2s")
    assert set(speed.points) == {0, 1, 4}
    assert front.as_dict(rows)["points"][0] == {"point": 0, "x": 3.0, "y": 5.0}
