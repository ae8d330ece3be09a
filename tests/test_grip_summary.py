"""The grip's summary.json entry and report.md section (analysis/grip/summary.py).
"""

from __future__ import annotations

import json

import pytest

import grip_cases as cases
from tripod_opt.analysis.grip.summary import POINT_FEET_STATEMENT, grip_markdown, grip_summary

# the shared cases of tests/grip_cases.py (built once per process), as this module's fixtures
baseline = pytest.fixture(scope="module")(cases.baseline)
baseline_grip = pytest.fixture(scope="module")(cases.baseline_grip)


def test_summary_is_json_and_says_infeasible_for_point_feet(baseline, baseline_grip):
    gait, _traj, _torques = baseline
    summary = grip_summary(gait, baseline_grip)
    text = json.dumps(summary, allow_nan=False)
    assert json.loads(text) == summary
    point = summary["point_feet"]
    assert point["least_adhesion_N"] is None and point["statement"] == POINT_FEET_STATEMENT
    assert point["infeasible_fraction"] == 1.0 and point["infeasible_phases"] == [0, 1, 2]
    assert summary["feasible"] and 0 < summary["grip_utilisation"] < 1
    assert summary["per_foot"]["3"]["required_pull_N"] == 0.0  # the bottom foot only ever pushes
    for foot in ("1", "2"):
        entry = summary["per_foot"][foot]
        assert entry["required_pull_N"] > 0 and entry["peak_pull_at"]["swing_leg"] != int(foot)
        assert entry["adhesion_utilisation"] == pytest.approx(entry["required_pull_N"] / 5.0, rel=1e-12)
    markdown = grip_markdown({"baseline": summary})
    assert "## Grip on the wall" in markdown and POINT_FEET_STATEMENT in markdown
    assert f"{summary['least_adhesion_N']:.3g}" in markdown
