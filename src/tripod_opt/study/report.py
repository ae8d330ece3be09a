"""What a sweep writes into `results/<study>/`, from the finished records alone.

- ``table.csv``: the tidy table (`table.py`), one row per finished point, in point order;
- ``study.json``: the axes, the count per status, the Pareto fronts (point, x, y), the best solved point
  by ∫Στ², and the failed points with their status and message;
- ``study.md``: the same for a reader: a table of the main columns, the fronts, the failures;
- the figures of `figures.py`.

Everything is rewritten after every sweep (also an interrupted one, for the points that finished), each
file atomically; the point records in ``points/`` are the source of truth.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from tripod_opt.study.figures import POSTURE_FIELD, metrics_vs_axis, pareto_figure, posture_figure
from tripod_opt.study.pareto import Front, pareto_front
from tripod_opt.study.runner import SweepResult
from tripod_opt.study.spec import StudySpec, format_value
from tripod_opt.study.store import json_ready, write_text_atomic
from tripod_opt.study.table import read_csv, table_rows, write_csv


def _safe(name: str) -> str:
    return name.removeprefix("max:").replace(".", "_").replace("[", "").replace("]", "")


def _fmt(value: Any, scale: float = 1.0, digits: str = ".4g") -> str:
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return "—" if value is None else str(value)
    return format(value * scale, digits)


def study_markdown(spec: StudySpec, rows: list[dict[str, Any]], fronts: list[Front], summary: dict) -> str:
    axes = [a.field for a in spec.axes]
    lines = [f"# Study {spec.name}", "", f"Study file `{spec.source}`; {len(rows)} finished points: "
             + ", ".join(f"{n} {s}" for s, n in summary["status_counts"].items()) + ".", "",
             "| point | " + " | ".join(axes) + " | status | ∫Στ² (N²m²s) | ratio | max peak \\|τ\\| (mN·m) | "
             "energy (mJ) | min ZMP (mm) | least F_adh (N) | verified | start | it | time (s) |",
             "|---:|" + "---|" * len(axes) + "---|---:|---:|---:|---:|---:|---:|---|---|---:|---:|"]
    for r in rows:
        warm = r["warm_mode"] not in ("", "none")
        start = f"point {r['warm_from_point']} ({r['warm_mode']})" if warm else r["start"]
        lines.append(f"| {r['point']} | " + " | ".join(format_value(r[a]) for a in axes)
                     + f" | {r['status']} | {_fmt(r['tau_sq_integral_N2m2s'])} | {_fmt(r['tau_sq_ratio'], 1, '.3f')}"
                     f" | {_fmt(r['max_peak_abs_tau_Nm'], 1e3, '.2f')} | {_fmt(r['energy_J'], 1e3, '.3g')}"
                     f" | {_fmt(r['zmp_min_margin_m'], 1e3, '.2f')} | {_fmt(r['least_adhesion_N'], 1, '.4g')}"
                     f" | {_fmt(r['verification_held'])}"
                     f" | {start} | {_fmt(r['iterations'])} | {_fmt(r['solve_time_s'], 1, '.1f')} |")
    executed = [r for r in rows if r.get("execution_samples")]
    if executed:
        lines += ["", "The optimum executed (docs/execution.md), on the same samples at every point:", "",
                  "| point | " + " | ".join(axes) + " | samples | success | commonest first failure | "
                  "F_adh for 95 % (N) | median peak grip utilisation | nominal |",
                  "|---:|" + "---|" * len(axes) + "---:|---:|---|---:|---:|---|"]
        for r in executed:
            need = r["execution_adhesion_95pct_N"]
            lines.append(f"| {r['point']} | " + " | ".join(format_value(r[a]) for a in axes)
                         + f" | {r['execution_samples']} | {_fmt(r['execution_success_rate'], 100, '.0f')} %"
                         f" | {r['execution_commonest_failure']} | "
                         + ("not reachable" if need == float("inf") else _fmt(need, 1, ".3g"))
                         + f" | {_fmt(r['execution_median_grip_utilisation'], 1, '.2f')}"
                         f" | {'succeeds' if r['execution_nominal_success'] else 'fails'} |")
    for front in fronts:
        lines += ["", f"Pareto front of {front.x} and {front.y}: points "
                  + ", ".join(str(k) for k in front.points) + "."]
    if summary["best_tau_sq"] is not None:
        best = summary["best_tau_sq"]
        lines += ["", f"Lowest ∫Στ²: point {best['point']} ({best['label']}), "
                  f"{best['tau_sq_integral_N2m2s']:.4g} N²m²s."]
    if summary["failed"]:
        lines += ["", "Points without an optimum:", ""]
        lines += [f"- point {f['point']} ({f['label']}): {f['status']}: {f['message']}" for f in summary["failed"]]
    return "\n".join(lines) + "\n"


def write_study_outputs(result: SweepResult) -> list[Path]:
    """The table, the summary, the report and the figures of every finished point; the paths written."""
    spec, folder = result.spec, result.folder
    records = [result.records[i] for i in sorted(result.records)]
    rows = table_rows(records)
    written: list[Path] = []
    if not rows:
        return written
    write_csv(folder / "table.csv", rows)
    written.append(folder / "table.csv")
    fronts = [pareto_front(rows, x, y) for x, y in spec.pareto]
    solved = [r for r in rows if r["status"] == "solved" and r["tau_sq_integral_N2m2s"] is not None]
    best = min(solved, key=lambda r: r["tau_sq_integral_N2m2s"], default=None)
    labels = {r["point"]: rec["label"] for r, rec in zip(rows, records)}
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    summary = {
        "study": spec.name, "source": spec.source, "points": len(result.points), "finished": len(rows),
        "interrupted": result.interrupted, "combine": spec.combine,
        "axes": {a.field: list(a.values) for a in spec.axes},
        "status_counts": counts,
        "pareto": [f.as_dict(rows) for f in fronts],
        "best_tau_sq": None if best is None else {"point": best["point"], "label": labels[best["point"]],
                                                  "tau_sq_integral_N2m2s": best["tau_sq_integral_N2m2s"],
                                                  "tau_sq_ratio": best["tau_sq_ratio"]},
        "failed": [{"point": r["point"], "label": labels[r["point"]], "status": r["status"],
                    "message": (r["message"] or "").splitlines()[0] if r["message"] else ""}
                   for r in rows if r["status"] != "solved"],
    }
    write_text_atomic(folder / "study.json", json.dumps(json_ready(summary), indent=2) + "\n")
    write_text_atomic(folder / "study.md", study_markdown(spec, rows, fronts, summary))
    written += [folder / "study.json", folder / "study.md"]
    for axis in spec.axes:
        written.append(metrics_vs_axis(folder / f"metrics_vs_{_safe(axis.field)}.png", spec, rows, axis))
    beside = {name: read_csv(folder.parent / name / "table.csv") for name in spec.beside
              if (folder.parent / name / "table.csv").is_file()}
    for front in fronts:
        written.append(pareto_figure(folder / f"pareto_{_safe(front.x)}_{_safe(front.y)}.png", spec, rows, front,
                                     beside))
    if any(a.field == POSTURE_FIELD for a in spec.axes):
        written.append(posture_figure(folder / "postures.png", spec, rows))
    return written
