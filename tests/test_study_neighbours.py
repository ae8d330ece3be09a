"""The warm-start tree over a study's points, and a neighbour's motion mapped onto another schedule."""

from __future__ import annotations

import numpy as np

from tripod_opt.config.sections import GaitConfig, PhaseConfig
from tripod_opt.motion.gait import build_gait
from tripod_opt.study.neighbours import plan_parents, run_order
from tripod_opt.study.spec import Axis, Point
from tripod_opt.study.warm import WarmStart, mapped_motion, same_schedule, same_timing


def _points(axes: list[Axis], combos: list[tuple]) -> list[Point]:
    return [Point(k, tuple(zip([a.field for a in axes], c)), {}) for k, c in enumerate(combos)]


def test_one_axis_grows_two_branches_from_the_middle():
    axis = Axis("gait.cycle_s", (3.0, 4.5, 6.0, 9.0, 12.0))
    parents = plan_parents(_points([axis], [(v,) for v in axis.values]), [axis])
    # normalised positions 0, 1/6, 1/3, 2/3, 1: the middle point (6 s) is the root
    assert parents == {2: None, 1: 2, 0: 1, 3: 2, 4: 3}
    order = run_order(parents)
    assert all(order.index(parents[k]) < order.index(k) for k in parents if parents[k] is not None)


def test_a_non_numeric_axis_separates_the_groups():
    posture = Axis("robot.knee_branch", ([-1, 1, 1], [1, -1, -1]))
    margin = Axis("stability.zmp_margin_m", (0.0, 0.005, 0.01))
    combos = [(p, m) for p in posture.values for m in margin.values]
    parents = plan_parents(_points([posture, margin], combos), [posture, margin])
    roots = [k for k, p in parents.items() if p is None]
    assert sorted(roots) == [1, 4]  # one root per posture, at the middle margin
    for k, parent in parents.items():
        if parent is not None:
            assert combos[k][0] == combos[parent][0]  # never across postures


def _gait(durations):
    legs = [0, 1, 0, 2, 0, 3]
    return build_gait(GaitConfig(phases=tuple(PhaseConfig(leg, d) for leg, d in zip(legs, durations))))


def test_mapped_motion_stretches_time_phase_by_phase():
    src = _gait([0.3, 1.7, 0.3, 1.7, 0.3, 1.7])
    dst = _gait([0.6, 3.4, 0.6, 3.4, 0.6, 3.4])  # twice as slow
    t = np.linspace(0.0, src.cycle_s, 6001)
    q = np.stack([np.sin(t * (j + 1)) for j in range(9)], axis=1)
    v = np.stack([(j + 1) * np.cos(t * (j + 1)) for j in range(9)], axis=1)
    a = np.stack([-((j + 1) ** 2) * np.sin(t * (j + 1)) for j in range(9)], axis=1)
    warm = WarmStart(np.asarray(4), np.zeros(1), np.zeros(1), np.zeros(1), np.array([p.duration_s for p in src.phases]),
                     np.array([p.swing_leg for p in src.phases]), t, q, v, a)
    assert same_schedule(warm, dst) and not same_timing(warm, dst) and same_timing(warm, src)
    times = np.array([0.1, 2.5, 7.9, 11.0])
    traj = mapped_motion(warm, dst)(times)
    back = times / 2.0
    np.testing.assert_allclose(traj.q, np.stack([np.sin(back * (j + 1)) for j in range(9)], axis=1), atol=1e-5)
    np.testing.assert_allclose(traj.v, v_at(back) / 2.0, atol=1e-5)
    np.testing.assert_allclose(traj.a, a_at(back) / 4.0, atol=1e-4)
    np.testing.assert_array_equal(traj.phase, dst.phase_index_at(times))
    other = build_gait(GaitConfig(phases=tuple(PhaseConfig(leg, 2.0) for leg in (1, 2, 3))))
    assert not same_schedule(warm, other)


def v_at(t):
    return np.stack([(j + 1) * np.cos(t * (j + 1)) for j in range(9)], axis=1)


def a_at(t):
    return np.stack([-((j + 1) ** 2) * np.sin(t * (j + 1)) for j in range(9)], axis=1)
