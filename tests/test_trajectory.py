"""motion/trajectory.py: sampling times, phase labels, and a trajectory retimed onto another schedule."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from problems import ROBOT
from tripod_opt.config.sections import GaitConfig, PhaseConfig
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import retimed, sample_times

BRANCH = (-1, 1, 1)
GAIT = build_gait(GaitConfig(phases=(PhaseConfig(0, 0.3), PhaseConfig(1, 1.7), PhaseConfig(0, 0.3),
                                     PhaseConfig(2, 1.7), PhaseConfig(0, 0.3), PhaseConfig(3, 1.7))))
SOURCE = baseline_trajectory(ROBOT, GAIT, BRANCH, 0.25, 0.01)


def test_on_its_own_schedule_it_gives_back_the_samples():
    motion = retimed(SOURCE, GAIT)
    inside = np.isin(SOURCE.t, [p.start_s for p in GAIT.phases], invert=True)  # a switch's sample is one-sided
    again = motion(SOURCE.t[inside])
    for name in ("q", "v", "a"):
        np.testing.assert_allclose(getattr(again, name), getattr(SOURCE, name)[inside], atol=1e-12)
    np.testing.assert_array_equal(again.phase, SOURCE.phase[inside])


def test_a_phase_twice_as_long_runs_through_the_same_poses_at_half_the_rates():
    slow = dataclasses.replace(GAIT, phases=tuple(
        dataclasses.replace(p, start_s=2 * p.start_s, duration_s=2 * p.duration_s) for p in GAIT.phases))
    fast, long = retimed(SOURCE, GAIT), retimed(SOURCE, slow)
    sigma = np.linspace(0.05, 0.95, 7)
    for fine, coarse in zip(GAIT.phases, slow.phases):
        a = fast(fine.start_s + sigma * fine.duration_s)
        b = long(coarse.start_s + sigma * coarse.duration_s)
        np.testing.assert_allclose(b.q, a.q, atol=1e-12)
        np.testing.assert_allclose(b.v, a.v / 2, atol=1e-12)
        np.testing.assert_allclose(b.a, a.a / 4, atol=1e-12)


def test_another_leg_order_is_refused():
    other = build_gait(GaitConfig(phases=(PhaseConfig(0, 0.3), PhaseConfig(2, 1.7), PhaseConfig(0, 0.3),
                                          PhaseConfig(1, 1.7), PhaseConfig(0, 0.3), PhaseConfig(3, 1.7))))
    with pytest.raises(ValueError, match=r"swing legs \[0, 1, 0, 2, 0, 3\].*\[0, 2, 0, 1, 0, 3\]"):
        retimed(SOURCE, other)


def test_samples_end_at_the_cycle_time():
    t = sample_times(GAIT, 0.07)
    assert t[0] == 0.0 and t[-1] == pytest.approx(GAIT.cycle_s) and np.all(np.diff(t) > 0)
