"""Figures of the execution's Monte Carlo (`execution.stage`): the distributions of the samples' smallest ZMP
margin and peak grip utilisation, and the tracking error over the cycle.

`execution_histograms.png`: one histogram per gait on shared bins, the nominal execution marked, the failing
side of each limit shaded; margins beyond the panel's range (a resultant nearly along the support line makes
the ZMP run off to metres) are counted in its end bins. `execution_tracking.png`: per gait the median and the
5–95 % band over the samples of the largest joint error at each recorded time, with the nominal execution.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from tripod_opt.execution.stage import ExecutionResult
from tripod_opt.outputs.drawing import gait_colour, new_figure, save_figure

MARGIN_RANGE_MM = (-100.0, 20.0)
UTILISATION_RANGE = (0.0, 3.0)


def _histogram(ax, values: dict[str, np.ndarray], nominal: dict[str, float], span: tuple[float, float],
               limit: float, fail_above: bool, label: str) -> None:
    bins = np.linspace(*span, 41)
    for k, (name, x) in enumerate(values.items()):
        finite = x[np.isfinite(x)]
        ax.hist(np.clip(finite, *span), bins=bins, histtype="step", lw=1.6, color=gait_colour(name, k),
                label=f"{name} ({finite.size} samples)")
        if np.isfinite(nominal[name]):
            ax.axvline(np.clip(nominal[name], *span), color=gait_colour(name, k), ls="--", lw=1.0)
    ax.axvspan(limit, span[1], color="tab:red", alpha=0.08) if fail_above else ax.axvspan(span[0], limit,
                                                                                         color="tab:red", alpha=0.08)
    ax.axvline(limit, color="tab:red", lw=0.8)
    ax.set_xlabel(label)
    ax.set_ylabel("samples")
    ax.legend(fontsize=8, title="dashed: no model error", title_fontsize=8)


def plot_histograms(path: Path, result: ExecutionResult) -> Path:
    fig = new_figure(11, 4.2)
    left, right = fig.subplots(1, 2)
    gaits = result.gaits
    margins = {n: 1e3 * np.array([r["min_zmp_margin_m"] for r in g.records], float) for n, g in gaits.items()}
    grips = {n: np.array([r["peak_grip_utilisation"] for r in g.records], float) for n, g in gaits.items()}
    _histogram(left, margins, {n: 1e3 * g.nominal_record["min_zmp_margin_m"] for n, g in gaits.items()},
               MARGIN_RANGE_MM, 0.0, False, "smallest ZMP margin over the cycle (mm; ends: beyond)")
    _histogram(right, grips, {n: g.nominal_record["peak_grip_utilisation"] for n, g in gaits.items()},
               UTILISATION_RANGE, 1.0, True, "peak grip utilisation: least F_adh needed / F_adh")
    left.set_title("ZMP on the support line (shaded: fails)")
    right.set_title("grip on the wall (shaded: fails)")
    return save_figure(fig, path)


def plot_tracking(path: Path, result: ExecutionResult) -> Path:
    fig = new_figure(11, 4.2)
    ax = fig.subplots()
    for k, (name, g) in enumerate(result.gaits.items()):
        colour = gait_colour(name, k)
        if g.tracking_error_rad.shape[0]:
            with np.errstate(all="ignore"):
                p5, p50, p95 = np.nanpercentile(1e3 * g.tracking_error_rad, [5, 50, 95], axis=0)
            ax.fill_between(g.t, p5, p95, color=colour, alpha=0.2, lw=0)
            ax.plot(g.t, p50, color=colour, lw=1.6, label=f"{name}: median, 5–95 % of the samples")
        ax.plot(g.t, 1e3 * g.nominal_tracking_error_rad, color=colour, lw=1.0, ls="--",
                label=f"{name}: no model error")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("largest joint error |q − q_plan| (mrad)")
    ax.set_ylim(bottom=0.0)
    ax.set_title("tracking error over the cycle")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def execution_figure_jobs(out: Path, result: ExecutionResult) -> list:
    """The execution's figure jobs for `drawing.draw_all`: the histograms only with samples."""
    jobs = [functools.partial(plot_tracking, out / "execution_tracking.png", result)]
    if any(g.records for g in result.gaits.values()):
        jobs.append(functools.partial(plot_histograms, out / "execution_histograms.png", result))
    return jobs
