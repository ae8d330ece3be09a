"""motion/reachable.py and the input checks that fit a free trunk (`experiment.prepare`)."""

from __future__ import annotations

import numpy as np
import pytest

from problems import ROBOT
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import parse_config
from tripod_opt.experiment import REACH_START, prepare
from tripod_opt.model.kinematics import hip_position, reach_bounds_m
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.reachable import TrunkBox, reachable_poses, switch_times, trunk_path
from tripod_opt.testing import transfer_schedule

LONG_TRANSFERS = transfer_schedule(0.9, 1.1)  # the paper's line puts foot 3 out of reach at t = 4.9 s
BOX = TrunkBox((-0.03, 0.03), (-0.02, 0.02), (-0.6, 0.6))


def _cfg(phases, trunk="free", footholds=None, baseline="experiment"):
    gait = {"phases": phases} if footholds is None else {"phases": phases, "footholds_m": footholds}
    return parse_config({"experiment": {"gaits": ["baseline", "optimal"]}, "baseline": {"schedule": baseline},
                         "gait": gait, "ocp": {"nodes_per_phase": 3, "trunk": {"mode": trunk}}})


def test_the_poses_reach_every_foot_at_every_switch_and_the_path_is_periodic():
    gait = build_gait(_cfg(LONG_TRANSFERS).gait)
    poses = reachable_poses(ROBOT, gait, (-1, 1, 1), BOX)
    times = switch_times(gait)
    feet = [p.footholds_start_m for p in gait.phases] + [gait.phases[-1].footholds_end_m]
    for pose, on_wall in zip(poses, feet):
        for leg, foot in zip(ROBOT.legs, on_wall):
            inner, outer = reach_bounds_m(leg)
            assert inner <= np.linalg.norm(foot - hip_position(leg, pose)) <= outer
    path = trunk_path(gait, poses)
    pose, rate, acc = path(times)
    np.testing.assert_allclose(pose, poses, atol=1e-12)  # through the poses
    np.testing.assert_allclose(pose[-1] - pose[0], [0.0, gait.stride_m, 0.0], atol=1e-12)  # one stride up
    np.testing.assert_allclose(rate[-1], rate[0], atol=1e-12)
    np.testing.assert_allclose(acc[-1], acc[0], atol=1e-12)


def test_a_free_trunk_starts_off_the_paper_s_line_and_skips_a_baseline_that_cannot_be():
    prep = prepare(_cfg(LONG_TRANSFERS))
    assert prep.start[0] == REACH_START and "cannot hold this schedule" in prep.notes[0]
    assert "cannot exist" in prep.baseline_skipped and "leg 3" in prep.baseline_skipped
    start = prep.start[1](np.array([4.9]))
    assert np.all(np.isfinite(start.q))
    assert prepare(_cfg(LONG_TRANSFERS, baseline="paper")).baseline_skipped == ""  # the paper's 3 × 2 s can be


def test_on_the_paper_s_line_or_out_of_every_pose_s_reach_it_is_still_bad_input():
    with pytest.raises(ConfigError) as err:
        prepare(_cfg(LONG_TRANSFERS, trunk="paper"))
    assert err.value.field == "gait.stride_m" and "paper's line" in err.value.reason
    far = [[0.2, 0.05], [-0.09, 0.05], [0.01, -0.11]]
    with pytest.raises(ConfigError) as err:
        prepare(_cfg(transfer_schedule(), footholds=far))
    assert err.value.field == "gait.footholds_m[0]" and "every trunk pose the trunk bounds" in err.value.reason
