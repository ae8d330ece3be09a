"""A whole optimal run: the same config gives the same summary.json, except for timings."""

from __future__ import annotations

import json

from tripod_opt import cli

SMALL = """
[experiment]
name = "small"
gaits = ["baseline", "optimal"]

[gait]
phases = [
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 1, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 2, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 3, duration_s = 1.7 },
]

[stability]
zmp_margin_m = 0.005

[output]
animation = false
simulation_dt_s = 0.005

[ocp]
nodes_per_phase = 3

[ocp.trunk]
mode = "free"

[ocp.ipopt]
print_level = 0
"""


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items()
                if not (k.endswith("time_s") or k == "seconds" or k == "config")}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


def test_same_config_same_summary(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    summaries = []
    for run in ("a", "b"):
        results = tmp_path / run
        assert cli.main(["run", str(path), "--results-dir", str(results), "--quiet"]) == 0
        summaries.append(json.loads((results / "small" / "summary.json").read_text()))
    first, second = (_without_timings(s) for s in summaries)
    assert first["gaits"]["optimal"]["solver"]["status"] == "Solve_Succeeded"
    assert "forward_simulation" in first["gaits"]["optimal"] and "verification" in first["gaits"]["optimal"]
    assert first == second
    # open loop, the phases on one upper and one lower foot diverge (measured rates ~47 /s); reported, not raised
    open_loop = first["gaits"]["optimal"]["forward_simulation"]["open_loop"]["phases"]
    assert any(p["diverged_at_s"] is not None for p in open_loop.values())
    restarted = first["gaits"]["optimal"]["forward_simulation"]["restart_every_0.1s"]["phases"]
    assert all(p["diverged_at_s"] is None for p in restarted.values())
