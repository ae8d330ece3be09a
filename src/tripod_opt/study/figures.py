"""A study's figures, drawn from its table rows (never from solver objects: they work on stored results).

- ``<metric panels>_vs_<axis>.png`` (`metrics_vs_axis`): each metric of the study against one axis, one
  line per combination of the other axes' values; a non-numeric axis (a posture) is drawn at evenly spaced
  positions with its values as tick labels. Points without a value (unsolved, bad input) are marked × on the
  axis, so a gap is never silent.
- ``pareto_<x>_<y>.png`` (`pareto_figure`): every solved point, the non-dominated ones in red, joined in
  order, each labelled with its axis values.
- ``postures.png`` (`posture_figure`): for a `robot.knee_branch` axis, the robot in each posture at t = 0
  and its baseline and optimal ∫Στ² relative to the base config's posture's baseline.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tripod_opt.experiment import prepare
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.outputs.drawing import draw_robot, new_figure, save_figure, stick_figure
from tripod_opt.study.pareto import Front, pareto_front
from tripod_opt.study.spec import Axis, StudySpec, format_value, point_config
from tripod_opt.study.table import METRICS, Metric, numeric

POSTURE_FIELD = "robot.knee_branch"


def _metric(column: str) -> Metric:
    return METRICS.get(column.removeprefix("max:"), Metric(column, "", 1.0))


def _axis_label(axis: Axis) -> str:
    metric = METRICS.get(axis.short)
    return f"{axis.field} [{metric.unit}]" if metric is not None and metric.unit != "–" else axis.field


def _positions(axis: Axis, rows: list[dict[str, Any]]) -> tuple[np.ndarray, list[str] | None]:
    """x of each row along `axis` (its value, or the index of a non-numeric value) and tick labels if any."""
    if axis.numeric:
        return np.array([float(r[axis.field]) for r in rows]) * _axis_scale(axis), None
    labels = [format_value(v) for v in axis.values]
    return np.array([labels.index(format_value(r[axis.field])) for r in rows], dtype=float), labels


def _logarithmic(axis: Axis) -> bool:
    """Positive values spanning two decades or more (a weight 1e-5 … 1e-7) read better on a log axis."""
    values = [float(v) for v in axis.values]
    return min(values) > 0 and max(values) / min(values) >= 100


def _axis_scale(axis: Axis) -> float:
    metric = METRICS.get(axis.short)
    return metric.scale if metric is not None else 1.0


def metrics_vs_axis(path: Path, spec: StudySpec, rows: list[dict[str, Any]], axis: Axis) -> Path:
    """Each of the study's metrics against `axis`, one line per combination of the other axes."""
    others = [a for a in spec.axes if a.field != axis.field]
    metrics = list(spec.metrics)
    cols = min(3, len(metrics))
    nrows = -(-len(metrics) // cols)
    fig = new_figure(4.2 * cols + 0.6, 3.4 * nrows + 0.8)
    axes = np.atleast_1d(fig.subplots(nrows, cols, squeeze=False)).ravel()
    x, ticks = _positions(axis, rows)
    groups: dict[str, list[int]] = {}
    for k, r in enumerate(rows):
        label = ", ".join(f"{a.short}={format_value(r[a.field])}" for a in others) or "all"
        groups.setdefault(label, []).append(k)
    for ax, column in zip(axes, metrics):
        m = _metric(column)
        for n, (label, members) in enumerate(groups.items()):
            members = sorted(members, key=lambda k: x[k])
            y = np.array([numeric(rows[k], column) for k in members]) * m.scale
            ok = np.array([rows[k]["status"] == "solved" for k in members])
            y = np.where(ok, y, np.nan)
            ax.plot(x[members], y, "o-", color=f"C{n % 10}", lw=1.4, ms=4, label=label)
            missing = [x[k] for k, good in zip(members, ok & np.isfinite(y)) if not good]
            if missing:
                ax.plot(missing, np.zeros(len(missing)), "x", color=f"C{n % 10}", ms=8, mew=2,
                        transform=ax.get_xaxis_transform(), clip_on=False)
        ax.set_title(m.label, fontsize=9)
        ax.set_ylabel(m.unit)
        ax.set_xlabel(_axis_label(axis))
        ax.grid(alpha=0.3)
        if ticks is not None:
            ax.set_xticks(range(len(ticks)), ticks, rotation=30, fontsize=8)
        elif _logarithmic(axis):
            ax.set_xscale("log")
    for ax in axes[len(metrics):]:
        ax.set_visible(False)
    if len(groups) > 1:
        axes[0].legend(fontsize=7.5)
    fig.suptitle(f"{spec.name}: metrics against {axis.field} (× on the axis: no solved value)")
    return save_figure(fig, path)


def pareto_figure(path: Path, spec: StudySpec, rows: list[dict[str, Any]], front: Front,
                  beside: dict[str, list[dict[str, Any]]] | None = None) -> Path:
    """The solved points in the (x, y) plane of two metrics; the non-dominated ones in red, joined; and the fronts
    of the studies `beside` (name → its table's rows) in the same plane, for comparison."""
    mx, my = _metric(front.x), _metric(front.y)
    fig = new_figure(6.8, 5.0)
    ax = fig.subplots()
    solved = [k for k, r in enumerate(rows) if r["status"] == "solved"]
    x = np.array([numeric(rows[k], front.x) for k in solved]) * mx.scale
    y = np.array([numeric(rows[k], front.y) for k in solved]) * my.scale
    ax.plot(x, y, "o", color="0.55", ms=6, label="dominated")
    on = [n for n, k in enumerate(solved) if front.mask[k]]
    order = sorted(on, key=lambda n: x[n])
    ax.plot(x[order], y[order], "o-", color="tab:red", ms=7, lw=1.5, label="Pareto front (non-dominated)")
    for n, k in enumerate(solved):
        text = ", ".join(format_value(rows[k][a.field]) for a in spec.axes)
        ax.annotate(text, (x[n], y[n]), textcoords="offset points", xytext=(4, 4), fontsize=7.5)
    for c, (name, other) in enumerate((beside or {}).items()):
        theirs = pareto_front(other, front.x, front.y)
        by_point = {r["point"]: r for r in other}
        xy = np.array([[numeric(by_point[k], front.x) * mx.scale, numeric(by_point[k], front.y) * my.scale]
                       for k in theirs.points]).reshape(-1, 2)
        ax.plot(xy[:, 0], xy[:, 1], "s--", color=f"C{c}", ms=5, lw=1.2, label=f"{name}: its Pareto front")
    sense = {True: "maximised", False: "minimised"}
    ax.set_xlabel(f"{mx.label} [{mx.unit}] ({sense[front.x.startswith('max:')]})")
    ax.set_ylabel(f"{my.label} [{my.unit}] ({sense[front.y.startswith('max:')]})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{spec.name}: Pareto front, {len(front.points)} of {len(solved)} solved points non-dominated",
                 fontsize=10)
    return save_figure(fig, path)


def posture_figure(path: Path, spec: StudySpec, rows: list[dict[str, Any]]) -> Path:
    """Each posture (knee branch) at t = 0 and its ∫Στ² (baseline, optimum) relative to the base's baseline."""
    axis = next(a for a in spec.axes if a.field == POSTURE_FIELD)
    postures = [list(v) for v in axis.values]
    first = {format_value(p): next((r for r in rows if format_value(r[POSTURE_FIELD]) == format_value(p)), None)
             for p in postures}
    base_cfg = point_config(spec.base, spec.source)
    prep = prepare(base_cfg)
    reference = first.get(format_value(list(base_cfg.robot.knee_branch)))
    ref = numeric(reference, "baseline_tau_sq_integral_N2m2s") if reference else np.nan
    per_row = 4
    sticks = -(-len(postures) // per_row)
    fig = new_figure(3.0 * per_row, 2.6 * sticks + 3.6)
    grid = fig.add_gridspec(sticks + 1, per_row, height_ratios=[1] * sticks + [1.5])
    for n, posture in enumerate(postures):
        ax = fig.add_subplot(grid[n // per_row, n % per_row])
        q0 = baseline_trajectory(prep.robot, prep.baseline_gait, posture, base_cfg.baseline.blend_fraction,
                                 t=np.array([0.0])).q[0]
        draw_robot(ax, stick_figure(prep.robot, q0), np.ones(3, dtype=bool))
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        row = first[format_value(posture)]
        ratio = numeric(row, "tau_sq_integral_N2m2s") / ref if row else np.nan
        ax.set_title(f"{format_value(posture)}\noptimum {ratio:.3f}" if np.isfinite(ratio)
                     else f"{format_value(posture)}\n{row['status'] if row else 'not run'}", fontsize=8.5)
    bars = fig.add_subplot(grid[sticks, :])
    xs = np.arange(len(postures))
    for offset, column, colour, label in ((-0.2, "baseline_tau_sq_integral_N2m2s", "0.35", "baseline"),
                                          (0.2, "tau_sq_integral_N2m2s", "tab:red", "optimum")):
        values = [numeric(first[format_value(p)], column) / ref if first[format_value(p)] else np.nan
                  for p in postures]
        bars.bar(xs + offset, values, width=0.38, color=colour, label=label)
    bars.set_xticks(xs, [format_value(p) for p in postures], fontsize=8)
    bars.set_xlabel("knee branch per leg (sign of the knee angle, legs 1, 2, 3)")
    bars.set_ylabel(f"∫Στ² / baseline of {format_value(list(base_cfg.robot.knee_branch))}")
    bars.grid(alpha=0.3, axis="y")
    bars.legend(fontsize=8)
    fig.suptitle(f"{spec.name}: {len(postures)} leg postures at t = 0 (their baselines), and their ∫Στ²")
    return save_figure(fig, path)
