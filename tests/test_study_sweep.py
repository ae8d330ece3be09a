"""A sweep on a Dask LocalCluster: failing points are recorded, an interrupted sweep resumes, outputs are written."""

from __future__ import annotations

import csv
import io
import json

import pytest

from tripod_opt import cli
from tripod_opt.study.neighbours import plan_parents
from tripod_opt.study.report import write_study_outputs
from tripod_opt.study.runner import _renumbered, run_sweep
from tripod_opt.study.spec import Point, expand, load_study

STUDY = """
[study]
name = "tiny"
combine = "zip"
workers = 2
pareto = [["zmp_min_margin_m", "tau_sq_integral_N2m2s"]]
metrics = ["tau_sq_ratio", "max_peak_abs_tau_Nm"]

[axes]  # point 2 stops after 1 iteration (unsolved, diagnosed); point 3 has a margin the config rejects
"stability.zmp_margin_m" = [0.0, 0.005, 0.01, -1.0]
"ocp.ipopt.max_iter" = [1000, 1000, 1, 1000]

[base.experiment]
name = "ignored"

[base.gait]
phases = [
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 1, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 2, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 3, duration_s = 1.7 },
]

[base.output]
animation = false
simulate = false

[base.ocp]
nodes_per_phase = 3

[base.ocp.trunk]
mode = "free"
"""


class Interrupt(Exception):
    pass


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("study") / "tiny.toml"
    path.write_text(STUDY)
    return path


@pytest.mark.slow  # four points on a Dask cluster, run three times, and the study's figures (about 25 s)
def test_sweep_records_failures_resumes_and_writes(study_file, tmp_path):
    spec = load_study(study_file)
    results = tmp_path / "results"

    def stop_after_first(outcome):
        raise KeyboardInterrupt  # what Ctrl-C does in the client's loop

    first = run_sweep(spec, results, stream=io.StringIO(), live=False, on_finished=stop_after_first)
    assert first.interrupted and len(first.ran) == 1
    stored = sorted((results / "tiny" / "points").glob("*.json"))
    assert len(stored) == 1

    log = io.StringIO()
    second = run_sweep(spec, results, stream=log, live=False)
    assert not second.interrupted
    assert sorted(second.ran) == sorted(set(range(4)) - set(first.ran))  # the finished point is not run again
    status = {i: r["status"] for i, r in second.records.items()}
    assert status == {0: "solved", 1: "solved", 2: "unsolved", 3: "bad_input"}
    assert "✓" in log.getvalue() and "✗" in log.getvalue()
    unsolved = second.records[2]
    assert unsolved["gaits"]["optimal"]["solver"]["outcome"] == "capped"
    # an iteration cap is reported as such (issue 10): no elastic diagnosis, the cap in the point's message
    assert "diagnosis" not in unsolved["gaits"]["optimal"]
    assert unsolved["gaits"]["optimal"]["failure"]["outcome"] == "capped" and "iteration limit" in unsolved["message"]
    assert "stability.zmp_margin_m" in second.records[3]["message"]
    parents = plan_parents(expand(spec), spec.axes)
    for i, record in second.records.items():
        warm = record.get("warm_start")
        if warm and warm["from_point"] is not None:  # a point starts from its planned neighbour (or an ancestor)
            assert warm["from_point"] in {parents[i], parents.get(parents[i])}

    third = run_sweep(spec, results, stream=io.StringIO(), live=False)
    assert third.ran == () and set(third.records) == {0, 1, 2, 3}

    written = {p.name for p in write_study_outputs(third)}
    assert {"table.csv", "study.json", "study.md", "metrics_vs_stability_zmp_margin_m.png",
            "metrics_vs_ocp_ipopt_max_iter.png", "pareto_zmp_min_margin_m_tau_sq_integral_N2m2s.png"} <= written
    rows = list(csv.DictReader((results / "tiny" / "table.csv").open()))
    assert [r["status"] for r in rows] == ["solved", "solved", "unsolved", "bad_input"]
    assert float(rows[1]["zmp_min_margin_m"]) >= 0.005 - 2e-4  # the margin held (N = 3: up to the point buffer)
    assert 0 < float(rows[0]["tau_sq_ratio"]) < 1
    assert all(rows[0][f"peak_abs_tau_{j}_Nm"] for j in ("hip1", "knee1", "hip2", "knee2", "hip3", "knee3"))
    # the grip entry of each gait (the default pad: swing 3 needs about h W / (2R cos(π/16)) = 2.93 N)
    assert 2.5 < float(rows[0]["least_adhesion_N"]) < 3.5 and rows[0]["grip_feasible"] == "true"
    assert abs(float(rows[0]["baseline_least_adhesion_N"]) - 2.926) < 2e-3
    assert rows[0]["point_feet_feasible"] == "false" and rows[0]["point_feet_least_adhesion_N"] == "inf"
    assert float(rows[0]["free_shear_least_adhesion_N"]) <= float(rows[0]["least_adhesion_N"]) + 1e-6
    assert rows[2]["least_adhesion_N"] == "" and rows[2]["baseline_least_adhesion_N"]  # unsolved: the baseline's
    assert rows[3]["least_adhesion_N"] == rows[3]["baseline_least_adhesion_N"] == ""  # bad input: none
    summary = json.loads((results / "tiny" / "study.json").read_text())
    assert summary["status_counts"] == {"solved": 2, "unsolved": 1, "bad_input": 1}
    assert {f["point"] for f in summary["failed"]} == {2, 3}

    # the command line: nothing left to run, outputs rewritten, exit 0
    assert cli.main(["sweep", str(study_file), "--results-dir", str(results)]) == 0


def test_a_stored_record_takes_the_study_s_current_numbering():
    """Values added to an axis renumber the points: a stored record and its neighbour follow their hashes."""
    stored = {"point": 3, "label": "old", "values": {"gait.stride_m": 0.04}, "status": "solved",
              "warm_start": {"from_point": 2, "from_config_hash": "bbb", "mode": "primal-dual"}}
    now = Point(4, (("gait.stride_m", 0.04),), {})
    out = _renumbered(stored, now, {"aaa": 4, "bbb": 1})
    assert out["point"] == 4 and out["warm_start"]["from_point"] == 1 and out["label"] == "stride_m=0.04"
    gone = _renumbered(stored, now, {"aaa": 4})
    assert gone["warm_start"]["from_point"] is None  # its neighbour is no longer in the study
