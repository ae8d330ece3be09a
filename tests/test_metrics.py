"""summary.json's figures of merit: the ZMP margins keyed by swing leg agree across schedules."""

from __future__ import annotations

import numpy as np
import pytest

from tripod_opt.analysis.metrics import analyse_gait, gait_summary
from tripod_opt.config.load import parse_config
from tripod_opt.model.robot import DEFAULT_URDF, load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.testing import transfer_schedule

ROBOT = load_robot(DEFAULT_URDF)


def _summary(phases: list[dict] | None) -> tuple[dict, np.ndarray, np.ndarray]:
    cfg = parse_config({"gait": {"phases": phases}} if phases else {})
    gait = build_gait(cfg.gait)
    analysis = analyse_gait(ROBOT, "baseline", baseline_trajectory(ROBOT, gait, cfg.robot.knee_branch, dt_s=0.01))
    return gait_summary(gait, analysis), analysis.traj.swing_leg, analysis.zmp.margin_m


REORDERED = [{"swing_leg": 3, "duration_s": 2.0}, {"swing_leg": 1, "duration_s": 2.0},
             {"swing_leg": 2, "duration_s": 2.0}]


@pytest.mark.parametrize("phases", [None, transfer_schedule(), REORDERED])
def test_margins_by_leg_are_the_minima_over_each_legs_swing(phases):
    summary, swing_leg, margin = _summary(phases)
    by_leg = summary["zmp_min_margin_by_leg_m"]
    assert sorted(by_leg) == ["leg_1", "leg_2", "leg_3"]
    for leg in (1, 2, 3):  # straight from the samples' swing leg, not through the phase table
        assert by_leg[f"leg_{leg}"] == pytest.approx(margin[swing_leg == leg].min(), abs=1e-12)
    assert sorted(by_leg.values()) == sorted(summary["zmp_min_margin_m"].values())


def test_the_same_leg_has_the_same_key_in_different_schedules():
    paper, _, _ = _summary(None)
    transfers, _, _ = _summary(transfer_schedule())
    assert sorted(paper["zmp_min_margin_m"]) != sorted(transfers["zmp_min_margin_m"])  # phase indices differ
    assert sorted(paper["zmp_min_margin_by_leg_m"]) == sorted(transfers["zmp_min_margin_by_leg_m"])
    # the paper's leg 2 swing has the ZMP outside the support line (docs/paper_reproduction.md)
    assert paper["zmp_min_margin_by_leg_m"]["leg_2"] < 0 < paper["zmp_min_margin_by_leg_m"]["leg_1"]
