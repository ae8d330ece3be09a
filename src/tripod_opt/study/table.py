"""The study's tidy table: one row per point, flattened from the point's record, written as CSV.

The grip columns come from each gait's `grip` entry (`analysis.grip.summary.grip_summary`, as in summary.json) and
`grip_free_shear`: the optimum's unprefixed, the baseline's prefixed `baseline_`. A least adhesion that is
null in the record is infinite (no F_adh holds the gait), so it is `inf` in the table; a record without a
grip entry (stored before points had one) leaves every grip column empty (NaN).

Rows are derived on the client from the stored records (`store`), never on the workers, so a column added
here appears for old points too, without re-running them. Column names carry their SI unit; the figures
convert to display units through `METRICS`. Joints are hip1, knee1, hip2, knee2, hip3, knee3.

CSV only: the table has tens of rows and a few dozen columns, which CSV holds exactly (floats written with
`repr`); Parquet would add pyarrow (tens of MB) for no gain at this size.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tripod_opt.study.store import write_text_atomic

JOINTS = ("hip1", "knee1", "hip2", "knee2", "hip3", "knee3")
VERIFY_TOL = 1e-6  # a fine-grid check "holds" when its worst violation (physical units) is at most this


@dataclass(frozen=True)
class Metric:
    label: str
    unit: str  # display unit
    scale: float  # display value = SI value × scale


METRICS = {
    "tau_sq_integral_N2m2s": Metric("optimum ∫Στ² dt", "N²m²s", 1.0),
    "baseline_tau_sq_integral_N2m2s": Metric("baseline ∫Στ² dt", "N²m²s", 1.0),
    "tau_sq_ratio": Metric("∫Στ² dt, optimum / baseline", "–", 1.0),
    "tau_sq_mean_N2m2": Metric("optimum mean Στ² (∫Στ² dt / cycle)", "(mN·m)²", 1e6),
    "baseline_tau_sq_mean_N2m2": Metric("baseline mean Στ² (∫Στ² dt / cycle)", "(mN·m)²", 1e6),
    "max_peak_abs_tau_Nm": Metric("optimum max peak |τ|", "mN·m", 1e3),
    "baseline_max_peak_abs_tau_Nm": Metric("baseline max peak |τ|", "mN·m", 1e3),
    "max_rms_tau_Nm": Metric("optimum max RMS τ", "mN·m", 1e3),
    "energy_J": Metric("optimum energy ∫Σ|τq̇| dt", "mJ", 1e3),
    "zmp_min_margin_m": Metric("optimum min ZMP margin", "mm", 1e3),
    "servo_min_margin_Nm": Metric("optimum servo torque margin (worst joint)", "mN·m", 1e3),
    "servo_required_stall_Nm": Metric("optimum: stall torque needed (worst joint)", "mN·m", 1e3),
    "least_adhesion_N": Metric("optimum: least adhesion F_adh", "N", 1.0),
    "baseline_least_adhesion_N": Metric("baseline: least adhesion F_adh", "N", 1.0),
    "free_shear_least_adhesion_N": Metric("optimum: least F_adh, shear free", "N", 1.0),
    "baseline_free_shear_least_adhesion_N": Metric("baseline: least F_adh, shear free", "N", 1.0),
    "grip_utilisation": Metric("optimum: grip utilisation F* / F_adh", "–", 1.0),
    "baseline_grip_utilisation": Metric("baseline: grip utilisation F* / F_adh", "–", 1.0),
    "max_required_pull_N": Metric("optimum: required pull (worst foot)", "N", 1.0),
    "baseline_max_required_pull_N": Metric("baseline: required pull (worst foot)", "N", 1.0),
    "min_cop_margin_m": Metric("optimum: min CoP margin inside the pad", "mm", 1e3),
    "baseline_min_cop_margin_m": Metric("baseline: min CoP margin inside the pad", "mm", 1e3),
    "point_feet_least_adhesion_N": Metric("optimum: least F_adh, point feet", "N", 1.0),
    "baseline_point_feet_least_adhesion_N": Metric("baseline: least F_adh, point feet", "N", 1.0),
    "point_feet_infeasible_fraction": Metric("optimum: samples point feet cannot hold", "–", 1.0),
    "baseline_point_feet_infeasible_fraction": Metric("baseline: samples point feet cannot hold", "–", 1.0),
    **{f"required_pull_foot{k}_N": Metric(f"optimum: required pull, foot {k}", "N", 1.0) for k in (1, 2, 3)},
    **{f"least_adhesion_swing{k}_N": Metric(f"optimum: least F_adh in the swing of leg {k}", "N", 1.0)
       for k in (1, 2, 3)},
    "least_adhesion_transfer_N": Metric("optimum: least F_adh in the transfer phases", "N", 1.0),
    "execution_success_rate": Metric("optimum executed: samples that succeed", "–", 1.0),
    "execution_adhesion_95pct_N": Metric("optimum executed: F_adh for 95 % success", "N", 1.0),
    "execution_median_min_zmp_margin_m": Metric("optimum executed: median smallest ZMP margin", "mm", 1e3),
    "execution_median_grip_utilisation": Metric("optimum executed: median peak grip utilisation", "–", 1.0),
    "cycle_s": Metric("cycle time", "s", 1.0),
    "stride_m": Metric("stride", "mm", 1e3),
    "climb_speed_m_s": Metric("climbing speed", "mm/s", 1e3),
    "iterations": Metric("IPOPT iterations", "–", 1.0),
    "solve_time_s": Metric("IPOPT time", "s", 1.0),
}
DEFAULT_METRICS = ("tau_sq_ratio", "tau_sq_integral_N2m2s", "max_peak_abs_tau_Nm", "energy_J", "zmp_min_margin_m")


def metric_name(name: str) -> Metric | None:
    """The metric of a column name, with an optional "max:" prefix (maximise it in a Pareto front)."""
    return METRICS.get(name.removeprefix("max:"))


def _get(entry: dict | None, *keys: str) -> Any:
    for key in keys:
        if not isinstance(entry, dict) or key not in entry:
            return None
        entry = entry[key]
    return entry


def _nan(value: Any) -> float:
    return float("nan") if value is None else float(value)


def verification_held(entry: dict | None) -> bool | None:
    """Every enforced fine-grid check within VERIFY_TOL; None when there was no verification (no optimum)."""
    checks = _get(entry, "verification")
    if not checks:
        return None
    return all(c["violation"] <= VERIFY_TOL for c in checks.values() if c["enforced"])


def worst_check(entry: dict | None) -> str:
    """The enforced check with the largest violation, as "family = value unit"."""
    checks = {k: c for k, c in (_get(entry, "verification") or {}).items() if c["enforced"]}
    if not checks:
        return ""
    name, c = max(checks.items(), key=lambda kv: kv[1]["violation"])
    return f"{name} = {c['violation']:.3g} {c['unit']}"


def row_of(record: dict) -> dict[str, Any]:
    """The table row of one point's record (`point.PointOutcome.record`)."""
    base, opt = _get(record, "gaits", "baseline"), _get(record, "gaits", "optimal")
    row: dict[str, Any] = {"point": record["point"], "config_hash": record["config_hash"]}
    row.update(record["values"])
    starts = _get(opt, "starts")
    row.update({
        "status": record["status"],
        "solver_status": _get(opt, "solver", "status") or "",
        "start": _get(opt, "solver", "start") or "",
        "warm_from_point": _get(record, "warm_start", "from_point"),
        "warm_mode": _get(record, "warm_start", "mode") or "",
        "iterations": _get(opt, "solver", "iterations"),
        "solve_time_s": _get(opt, "solver", "solve_time_s"),
        "wall_time_s": record.get("wall_time_s"),
        "cycle_s": record.get("cycle_s"),
        "stride_m": record.get("stride_m"),
        "climb_speed_m_s": (record["stride_m"] / record["cycle_s"]) if record.get("cycle_s") else None,
    })
    for prefix, entry in (("", opt), ("baseline_", base)):
        tau_sq = _get(entry, "tau_sq_integral_N2m2s")
        peaks = _get(entry, "peak_abs_tau_Nm")
        row[f"{prefix}tau_sq_integral_N2m2s"] = tau_sq
        # per second: cycles of different length compare by their mean (the servos' thermal load), not their sum
        row[f"{prefix}tau_sq_mean_N2m2"] = tau_sq / record["cycle_s"] if tau_sq is not None else None
        row[f"{prefix}max_peak_abs_tau_Nm"] = max(peaks) if peaks else None
        row[f"{prefix}energy_J"] = _get(entry, "energy_J")
    b, o = row["baseline_tau_sq_integral_N2m2s"], row["tau_sq_integral_N2m2s"]
    row["tau_sq_ratio"] = o / b if o is not None and b else None
    peaks, rms = _get(opt, "peak_abs_tau_Nm") or [None] * 6, _get(opt, "rms_tau_Nm") or [None] * 6
    row["max_rms_tau_Nm"] = max(rms) if rms[0] is not None else None
    for j, name in enumerate(JOINTS):
        row[f"peak_abs_tau_{name}_Nm"] = peaks[j]
    for j, name in enumerate(JOINTS):
        row[f"rms_tau_{name}_Nm"] = rms[j]
    margins = _zmp_by_leg(record, opt)
    for leg in (1, 2, 3):
        row[f"zmp_min_margin_swing{leg}_m"] = margins.get(leg)
    known = [m for m in margins.values() if m is not None]
    row["zmp_min_margin_m"] = min(known) if known else None
    row["verification_held"] = verification_held(opt)
    row["verification_worst"] = worst_check(opt)
    row["servo_pass"] = _get(opt, "servo", "all_pass")
    row["servo_min_margin_Nm"] = _get(opt, "servo", "min_torque_margin_Nm")
    row["servo_required_stall_Nm"] = _get(opt, "servo", "required_stall_Nm")
    row["baseline_servo_pass"] = _get(base, "servo", "all_pass")
    for prefix, entry, legs in (("", opt, "swing_leg_of_phase"), ("baseline_", base, "baseline_swing_leg_of_phase")):
        row.update(grip_columns(entry, record.get(legs, {}), prefix))
    row.update(execution_columns(_get(record, "execution", "gaits", "optimal")))
    row["starts"] = (_get(starts, "count") or 1) if opt else None
    row["starts_reached_best"] = _get(starts, "reached_best")
    row["best_start"] = _get(starts, "best") or ""
    row["message"] = record.get("message", "")
    return row


def execution_columns(entry: dict | None) -> dict[str, Any]:
    """The optimum's execution Monte Carlo (`execution.stage.gait_summary`); all None without one."""
    common = _get(entry, "commonest_failure")
    adhesion = _get(entry, "adhesion_for_95pct_N")
    return {
        "execution_samples": _get(entry, "samples"),
        "execution_success_rate": _get(entry, "success_rate"),
        "execution_commonest_failure": (common or {}).get("kind", "none") if isinstance(entry, dict) else None,
        "execution_adhesion_95pct_N": (math.inf if adhesion is None else adhesion) if isinstance(entry, dict) else None,
        "execution_median_min_zmp_margin_m": _get(entry, "min_zmp_margin_m", "median"),
        "execution_median_grip_utilisation": _get(entry, "peak_grip_utilisation", "median"),
        "execution_nominal_success": _get(entry, "nominal", "success"),
    }


def _least(value: Any) -> float:
    """A least adhesion of a record: null is infinite (no F_adh suffices)."""
    return math.inf if value is None else float(value)


def grip_columns(entry: dict | None, swing_leg_of_phase: dict[str, int], prefix: str = "") -> dict[str, Any]:
    """The grip columns of one gait's entry (`grip`, `grip_free_shear`); all None without a grip entry."""
    grip, free = _get(entry, "grip"), _get(entry, "grip_free_shear")
    have = isinstance(grip, dict)
    feet = [_get(grip, "per_foot", str(k)) for k in (1, 2, 3)]
    pulls = [_get(f, "required_pull_N") for f in feet]
    cop = [m for m in (_get(f, "min_cop_margin_m") for f in feet) if m is not None]
    by_leg: dict[int, float] = {}
    for phase, least in (_get(grip, "least_adhesion_by_phase_N") or {}).items():
        leg = swing_leg_of_phase.get(phase)
        if leg is not None:
            by_leg[leg] = max(by_leg.get(leg, -math.inf), _least(least))
    point = _get(grip, "point_feet")
    out: dict[str, Any] = {
        "least_adhesion_N": _least(grip["least_adhesion_N"]) if have else None,
        "least_adhesion_t_s": _get(grip, "least_adhesion_at", "time_s"),
        "least_adhesion_swing_leg": _get(grip, "least_adhesion_at", "swing_leg"),  # 0: a transfer phase
        **{f"least_adhesion_swing{k}_N": by_leg.get(k) for k in (1, 2, 3)},
        "least_adhesion_transfer_N": by_leg.get(0),
        "free_shear_least_adhesion_N": _least(free["least_adhesion_N"]) if isinstance(free, dict) else None,
        "grip_feasible": _get(grip, "feasible"),
        "grip_utilisation": _get(grip, "grip_utilisation"),
        **{f"required_pull_foot{k}_N": pulls[k - 1] for k in (1, 2, 3)},
        "max_required_pull_N": max((p for p in pulls if p is not None), default=None),
        "min_cop_margin_m": min(cop, default=None),
        "point_feet_feasible": _get(point, "infeasible_fraction") == 0 if point else None,
        "point_feet_least_adhesion_N": _least(point["least_adhesion_N"]) if point else None,
        "point_feet_infeasible_fraction": _get(point, "infeasible_fraction"),
    }
    return {prefix + name: value for name, value in out.items()}


def _zmp_by_leg(record: dict, entry: dict | None) -> dict[int, float | None]:
    """Min ZMP margin per swing leg, from the per-phase entry and the point's phase → swing leg map."""
    by_phase = _get(entry, "zmp_min_margin_m") or {}
    legs = record.get("swing_leg_of_phase", {})
    out: dict[int, float | None] = {}
    for phase, margin in by_phase.items():
        leg = legs.get(phase)
        if leg is not None:
            value = -math.inf if margin is None else margin  # null in JSON: the ZMP was undefined (degenerate)
            out[leg] = value if leg not in out else min(out[leg], value)
    return out


def table_rows(records: list[dict]) -> list[dict[str, Any]]:
    return [row_of(r) for r in sorted(records, key=lambda r: r["point"])]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_cell(v) for v in value) + "]"
    return str(value)


def csv_text(rows: list[dict[str, Any]]) -> str:
    """The rows as CSV, columns in first-seen order (every row has the same keys)."""
    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    return buffer.getvalue()


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    write_text_atomic(path, csv_text(rows))


def read_csv(path: Path) -> list[dict[str, Any]]:
    """The rows of a study's table.csv, numbers as floats (another study's table, drawn beside one's own)."""
    def value(text: str) -> Any:
        if text in ("", "None"):
            return None
        try:
            return float(text)
        except ValueError:
            return {"True": True, "False": False}.get(text, text)

    with path.open(newline="") as handle:
        return [{k: value(v) for k, v in row.items()} for row in csv.DictReader(handle)]


def numeric(row: dict[str, Any], column: str) -> float:
    """A column's value as a float (NaN when missing), for figures and fronts; "max:" prefixes are ignored."""
    value = row.get(column.removeprefix("max:"))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return float("nan")
    return _nan(value)
