"""The phase schedule: the paper's Table 2 (3 × 2 s) and schedules with transfer phases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tripod_opt.config.sections import GaitConfig, PhaseConfig
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import phase_labels, sample_times

PAPER_FEET = np.array([[0.09, 0.05], [-0.09, 0.05], [0.01, -0.11]])
DY = 0.03


def test_paper_schedule():
    gait = build_gait(GaitConfig())
    assert len(gait.phases) == 3
    assert [p.swing_leg for p in gait.phases] == [1, 2, 3]
    assert [p.index for p in gait.phases] == [0, 1, 2]
    assert [p.start_s for p in gait.phases] == [0.0, 2.0, 4.0]
    assert [p.end_s for p in gait.phases] == [2.0, 4.0, 6.0]
    assert all(p.duration_s == 2.0 and p.is_swing for p in gait.phases)
    assert gait.cycle_s == 6.0
    assert gait.stride_m == DY
    assert [p.stance_legs for p in gait.phases] == [(2, 3), (1, 3), (1, 2)]
    np.testing.assert_array_equal(gait.footholds_m, PAPER_FEET)
    np.testing.assert_array_equal(gait.trunk_start_m, [0.0, 0.0])
    assert gait.swing_phases == gait.phases


def test_footholds_advance_by_the_stride():
    gait = build_gait(GaitConfig())
    feet = PAPER_FEET.copy()
    for phase in gait.phases:
        np.testing.assert_allclose(phase.footholds_start_m, feet, atol=1e-15)
        feet = feet.copy()
        feet[phase.swing_leg - 1, 1] += DY
        np.testing.assert_allclose(phase.footholds_end_m, feet, atol=1e-15)
        moved = np.linalg.norm(phase.footholds_end_m - phase.footholds_start_m, axis=1)
        np.testing.assert_allclose(moved, [DY if leg == phase.swing_leg else 0.0 for leg in (1, 2, 3)], atol=1e-15)
    np.testing.assert_allclose(gait.phases[-1].footholds_end_m, PAPER_FEET + [0.0, DY], atol=1e-15)


def test_phase_index_is_right_continuous():
    gait = build_gait(GaitConfig())
    t = np.array([0.0, 1.999999, 2.0, 2.000001, 3.9, 4.0, 5.5, 6.0, 7.0, -1.0])
    np.testing.assert_array_equal(gait.phase_index_at(t), [0, 0, 1, 1, 1, 2, 2, 2, 2, 0])


def test_paper_trunk_moves_at_constant_speed():
    gait = build_gait(GaitConfig())
    for t in (0.0, 1.3, 2.0, 6.0):
        pose, rate, acc = gait.paper_trunk(t)
        np.testing.assert_allclose(pose, [0.0, DY * t / 6.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(rate, [0.0, DY / 6.0, 0.0], atol=1e-15)
        np.testing.assert_array_equal(acc, 0.0)


def test_transfer_phases():
    cfg = GaitConfig(phases=(PhaseConfig(0, 0.5), PhaseConfig(1, 2.0), PhaseConfig(0, 0.0), PhaseConfig(2, 1.5),
                             PhaseConfig(0, 0.25), PhaseConfig(3, 2.0)))
    gait = build_gait(cfg)
    # the zero-length transfer phase is dropped
    assert [p.swing_leg for p in gait.phases] == [0, 1, 2, 0, 3]
    assert [p.index for p in gait.phases] == [0, 1, 2, 3, 4]
    np.testing.assert_allclose([p.start_s for p in gait.phases], [0.0, 0.5, 2.5, 4.0, 4.25])
    assert gait.cycle_s == pytest.approx(6.25)
    transfer = gait.phases[0]
    assert not transfer.is_swing and transfer.stance_legs == (1, 2, 3)
    np.testing.assert_array_equal(transfer.footholds_start_m, transfer.footholds_end_m)
    np.testing.assert_array_equal(gait.phases[3].footholds_start_m, gait.phases[3].footholds_end_m)
    np.testing.assert_allclose(gait.phases[3].footholds_start_m, PAPER_FEET + [[0, DY], [0, DY], [0, 0]])
    assert [p.index for p in gait.swing_phases] == [1, 2, 4]
    np.testing.assert_array_equal(gait.phase_index_at(np.array([0.5, 4.0, 4.1, 4.25, 6.25])), [1, 3, 3, 4, 4])


@settings(max_examples=30, deadline=None)
@given(order=st.permutations([1, 2, 3]), durations=st.lists(st.floats(0.1, 3.0), min_size=3, max_size=3),
       transfers=st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3))
def test_any_schedule_advances_every_foot_once(order, durations, transfers):
    phases = []
    for leg, dur, tr in zip(order, durations, transfers):
        phases += [PhaseConfig(0, tr), PhaseConfig(leg, dur)]
    gait = build_gait(GaitConfig(phases=tuple(phases)))
    assert gait.cycle_s == pytest.approx(sum(durations) + sum(transfers))
    np.testing.assert_allclose(gait.phases[-1].footholds_end_m, PAPER_FEET + [0.0, DY], atol=1e-15)
    for prev, nxt in zip(gait.phases, gait.phases[1:]):
        assert nxt.start_s == pytest.approx(prev.end_s)
        np.testing.assert_array_equal(nxt.footholds_start_m, prev.footholds_end_m)
    assert [p.swing_leg for p in gait.swing_phases] == list(order)


def test_sample_times_and_labels():
    gait = build_gait(GaitConfig())
    t = sample_times(gait, 0.01)
    assert t.size == 601 and t[0] == 0.0 and t[-1] == pytest.approx(6.0)
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-12)
    t = sample_times(gait, 0.7)  # the last step is shorter
    assert t[-1] == 6.0 and t[-2] == pytest.approx(5.6)
    phase, swing, feet = phase_labels(gait, np.array([0.0, 2.0, 5.0]))
    np.testing.assert_array_equal(phase, [0, 1, 2])
    np.testing.assert_array_equal(swing, [1, 2, 3])
    # footholds: where each foot is or (swinging) is going
    np.testing.assert_allclose(feet[0], PAPER_FEET + [[0, DY], [0, 0], [0, 0]])
    np.testing.assert_allclose(feet[2], PAPER_FEET + [0, DY])
