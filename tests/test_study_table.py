"""The study table's grip columns, from hand-made records (no solve): a record with a grip entry gives them,
one stored before points had a grip entry gives NaN / empty cells, and the outputs are written from both."""

from __future__ import annotations

import csv
import math

import pytest

from tripod_opt.analysis.grip.summary import grip_entry
from tripod_opt.analysis.metrics import analyse_gait
from tripod_opt.config.sections import Config
from tripod_opt.experiment import prepare
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.study.pareto import pareto_front
from tripod_opt.study.report import write_study_outputs
from tripod_opt.study.runner import SweepResult
from tripod_opt.study.spec import expand, parse_study
from tripod_opt.study.table import METRICS, csv_text, grip_columns, numeric, row_of, table_rows

GRIP_COLUMNS = ("least_adhesion_N", "free_shear_least_adhesion_N", "grip_utilisation", "max_required_pull_N",
                "min_cop_margin_m", "point_feet_least_adhesion_N", "point_feet_infeasible_fraction",
                "required_pull_foot1_N", "least_adhesion_swing3_N", "least_adhesion_transfer_N")


def _foot(pull, margin):
    return {"required_pull_N": pull, "peak_pull_at": None, "required_adhesion_N": 2.0, "adhesion_utilisation": 0.1,
            "friction_utilisation": 0.4, "cop_utilisation": 0.5, "min_cop_margin_m": margin}


def _grip(least, by_phase, pulls, point_least, fraction, swing_leg=3):
    """A `grip` entry as `analysis.grip.summary.grip_summary` writes it (null: infinite)."""
    return {"pad": {"shape": "circle", "radius_m": 0.01, "description": "circular pad R = 10 mm"},
            "adhesion_N": 5.0, "friction_mu": 0.5, "polygon_facets": 16, "shear": "planned",
            "feasible": least is not None and least <= 5.0, "least_adhesion_N": least,
            "least_adhesion_at": {"time_s": 5.94, "phase": 5, "swing_leg": swing_leg},
            "least_adhesion_by_phase_N": by_phase,
            "grip_utilisation": None if least is None else least / 5.0,
            "per_foot": {str(k + 1): _foot(p, m) for k, (p, m) in enumerate(zip(pulls, (0.004, 0.0041, 0.0058)))},
            "point_feet": {"least_adhesion_N": point_least, "least_adhesion_at": {"time_s": 0.0, "phase": 0,
                                                                                 "swing_leg": 0},
                           "infeasible_fraction": fraction, "infeasible_phases": [1, 3, 5] if fraction else [],
                           "statement": "infeasible for point feet" if fraction else "feasible for point feet"},
            "max_abs_out_of_plane_moment_Nm": 0.059, "max_in_plane_residual": 1e-16}


HEADLINE_PHASES = {"0": 0, "1": 1, "2": 0, "3": 2, "4": 0, "5": 3}
BASELINE_PHASES = {"0": 1, "1": 2, "2": 3}


def _record(point, margin, grip=True, status="solved"):
    opt = {"solver": {"status": "Solve_Succeeded", "iterations": 26, "solve_time_s": 3.0, "start": "baseline"},
           "tau_sq_integral_N2m2s": 1.761e-3 + point * 1e-5, "peak_abs_tau_Nm": [0.02] * 6, "rms_tau_Nm": [0.01] * 6,
           "energy_J": 0.109, "zmp_min_margin_m": {"1": margin + 6e-5, "3": 0.02, "5": 0.074}}
    base = {"tau_sq_integral_N2m2s": 7.43e-3, "peak_abs_tau_Nm": [0.037] * 6, "energy_J": 0.2,
            "zmp_min_margin_m": {"0": 0.01, "1": 0.01, "2": 0.05}}
    if grip:
        opt["grip"] = _grip(3.027 - 0.01 * point, {"0": 1.28, "1": 1.87, "2": 1.47, "3": 1.89, "4": 1.38,
                                                   "5": 3.027 - 0.01 * point}, (0.40, 0.36, 0.0), None, 0.85)
        opt["grip_free_shear"] = {"least_adhesion_N": 3.027 - 0.01 * point,
                                  "least_adhesion_by_phase_N": {"5": 3.027 - 0.01 * point}}
        base["grip"] = _grip(2.926, {"0": 1.93, "1": 1.64, "2": 2.926}, (0.37, 0.38, 0.0), 1.9, 0.0)
        base["grip_free_shear"] = {"least_adhesion_N": 2.926, "least_adhesion_by_phase_N": {"2": 2.926}}
    return {"point": point, "config_hash": f"h{point}", "label": f"zmp_margin_m={margin:g}",
            "values": {"stability.zmp_margin_m": margin}, "status": status, "cycle_s": 6.0, "stride_m": 0.03,
            "swing_leg_of_phase": HEADLINE_PHASES, "baseline_swing_leg_of_phase": BASELINE_PHASES,
            "warm_start": {"from_point": None, "from_config_hash": None, "mode": "none"},
            "gaits": {"baseline": base, "optimal": opt}, "wall_time_s": 60.0}


def test_a_record_with_a_grip_entry_gives_the_grip_columns():
    row = row_of(_record(0, 0.005))
    assert row["least_adhesion_N"] == pytest.approx(3.027) and row["baseline_least_adhesion_N"] == 2.926
    assert row["least_adhesion_t_s"] == 5.94 and row["least_adhesion_swing_leg"] == 3
    # per swing leg through the phase → swing leg maps (the baseline has its own schedule: 3 swings)
    assert [row[f"least_adhesion_swing{k}_N"] for k in (1, 2, 3)] == [1.87, 1.89, pytest.approx(3.027)]
    assert row["least_adhesion_transfer_N"] == 1.47  # the largest of the three transfer phases
    assert [row[f"baseline_least_adhesion_swing{k}_N"] for k in (1, 2, 3)] == [1.93, 1.64, 2.926]
    assert row["baseline_least_adhesion_transfer_N"] is None  # no transfer phase
    assert row["free_shear_least_adhesion_N"] == pytest.approx(3.027)
    assert row["grip_feasible"] is True and row["grip_utilisation"] == pytest.approx(3.027 / 5)
    assert [row[f"required_pull_foot{k}_N"] for k in (1, 2, 3)] == [0.40, 0.36, 0.0]
    assert row["max_required_pull_N"] == 0.40 and row["baseline_max_required_pull_N"] == 0.38
    assert row["min_cop_margin_m"] == 0.004
    # point feet: null in the record is infinite, and not feasible
    assert row["point_feet_least_adhesion_N"] == math.inf and row["point_feet_feasible"] is False
    assert row["point_feet_infeasible_fraction"] == 0.85
    assert row["baseline_point_feet_least_adhesion_N"] == 1.9 and row["baseline_point_feet_feasible"] is True
    for column in GRIP_COLUMNS:  # figures and Pareto fronts can use them
        assert column in METRICS
        assert math.isfinite(numeric(row, column)) or column == "point_feet_least_adhesion_N"
    assert all(f"baseline_{c}" in METRICS for c in GRIP_COLUMNS[:7])
    text = csv_text([row])
    cells = next(csv.DictReader(text.splitlines()))
    assert cells["point_feet_least_adhesion_N"] == "inf" and cells["grip_feasible"] == "true"
    assert float(cells["least_adhesion_N"]) == row["least_adhesion_N"]


def test_an_infinite_least_adhesion_stays_infinite():
    entry = {"grip": _grip(None, {"0": None, "1": 2.0}, (0.4, None, 0.0), None, 1.0, swing_leg=1)}
    cols = grip_columns(entry, {"0": 1, "1": 2})
    assert cols["least_adhesion_N"] == math.inf and cols["grip_feasible"] is False
    assert cols["least_adhesion_swing1_N"] == math.inf and cols["least_adhesion_swing2_N"] == 2.0
    assert cols["grip_utilisation"] is None and cols["max_required_pull_N"] == 0.4
    assert cols["free_shear_least_adhesion_N"] is None  # not in this entry


def test_an_old_record_without_grip_loads_with_empty_grip_columns():
    old = _record(1, 0.01, grip=False)
    old.pop("baseline_swing_leg_of_phase")  # not in records stored before grip either
    row = row_of(old)
    assert row["tau_sq_ratio"] == pytest.approx((1.761e-3 + 1e-5) / 7.43e-3)  # the rest of the row is as before
    grip = [c for c in row if c in grip_columns(None, {}) or c.removeprefix("baseline_") in grip_columns(None, {})]
    assert len(grip) == 2 * len(grip_columns(None, {}))
    assert all(row[c] is None for c in grip)
    for column in GRIP_COLUMNS:
        assert math.isnan(numeric(row, column)) and math.isnan(numeric(row, f"baseline_{column}"))
    new = row_of(_record(0, 0.005))
    assert list(new) == list(row)  # the same columns in the same order: old and new rows share one table
    cells = list(csv.DictReader(csv_text([new, row]).splitlines()))
    assert cells[1]["least_adhesion_N"] == "" and cells[1]["point_feet_feasible"] == ""
    assert cells[0]["least_adhesion_N"] != ""


def test_outputs_from_old_and_new_records(tmp_path):
    spec = parse_study({"study": {"name": "g", "pareto": [["max:zmp_min_margin_m", "least_adhesion_N"]],
                                  "metrics": ["least_adhesion_N", "baseline_least_adhesion_N",
                                              "max_required_pull_N"]},
                        "axes": {"stability.zmp_margin_m": [0.0, 0.005, 0.01]},
                        "base": {"output": {"simulate": False}}}, tmp_path / "g.toml")
    records = {0: _record(0, 0.0), 1: _record(1, 0.005, grip=False), 2: _record(2, 0.01)}
    rows = table_rows(list(records.values()))
    front = pareto_front(rows, "max:zmp_min_margin_m", "least_adhesion_N")
    assert front.points == (2,)  # point 2 has the larger margin and the lower F_adh; point 1 has no F_adh
    result = SweepResult(spec, expand(spec), records, (), False, tmp_path / "g")
    written = {p.name for p in write_study_outputs(result)}
    assert {"table.csv", "study.md", "metrics_vs_stability_zmp_margin_m.png",
            "pareto_zmp_min_margin_m_least_adhesion_N.png"} <= written
    study_md = (tmp_path / "g" / "study.md").read_text()
    assert "least F_adh (N)" in study_md and "3.027" in study_md


def test_the_columns_read_the_entry_a_run_writes():
    """The keys the table reads are the ones `grip_entry` writes (the baseline: no solve)."""
    cfg = Config()
    prep = prepare(cfg)
    traj = baseline_trajectory(prep.robot, prep.baseline_gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                               0.05)
    _, entry = grip_entry(prep.robot, prep.baseline_gait, analyse_gait(prep.robot, "baseline", traj), cfg.grip)
    cols = grip_columns({"grip": entry}, {str(p.index): p.swing_leg for p in prep.baseline_gait.phases})
    assert cols["least_adhesion_N"] == pytest.approx(2.926, abs=2e-3)  # h W / (2R cos(π/16)), swing 3
    assert cols["least_adhesion_swing_leg"] == 3 and cols["least_adhesion_swing3_N"] == cols["least_adhesion_N"]
    assert cols["grip_feasible"] is True and cols["point_feet_feasible"] is False
    assert cols["point_feet_least_adhesion_N"] == math.inf
    assert 0.3 < cols["max_required_pull_N"] < 0.45 and cols["required_pull_foot3_N"] == 0.0
    assert 0 < cols["min_cop_margin_m"] < cfg.grip.radius_m


def test_the_execution_columns_read_the_optimum_s_monte_carlo():
    """A point executed with samples: its success rate, commonest failure and the adhesion for 95 % (null in the
    record: no adhesion suffices, infinite in the table); a point without an execution leaves them empty."""
    record = _record(0, 0.01)
    record["execution"] = {"gaits": {"optimal": {
        "nominal": {"success": True}, "samples": 100, "successes": 97, "success_rate": 0.97,
        "commonest_failure": {"kind": "zmp", "samples": 3, "what": "…"}, "adhesion_for_95pct_N": None,
        "min_zmp_margin_m": {"p5": 0.001, "median": 0.006, "p95": 0.011, "finite": 100},
        "peak_grip_utilisation": {"p5": 0.6, "median": 0.7, "p95": 0.9, "finite": 100}}}}
    row = row_of(record)
    assert row["execution_success_rate"] == 0.97 and row["execution_commonest_failure"] == "zmp"
    assert row["execution_adhesion_95pct_N"] == math.inf and row["execution_median_min_zmp_margin_m"] == 0.006
    assert row["execution_nominal_success"] is True
    empty = row_of(_record(1, 0.01))
    assert empty["execution_success_rate"] is None and empty["execution_commonest_failure"] is None
