"""Figure of the grip analysis over the cycle (a leaf, like `plots`).

`write_grip_figures(out_dir, runs)` writes ``grip_cycle.png``: for every gait
in `runs` (gait name → (schedule, GripAnalysis)), over the cycle,

- the phase schedule;
- the pull −f_n each stance foot needs in the least-adhesion distribution
  (negative: the foot pushes), its peak marked and labelled;
- the least adhesion F*(t) of each sample with the configured pad, the
  available F_adh, and a strip where point feet cannot hold the robot;
- the friction utilisation |f_t| / (μ (f_n + F_adh)) and the centre-of-pressure
  utilisation (CoP offset over the pad's half-size) of each foot at the
  configured F_adh.

Same conventions as `plots`: baseline solid, optimal dashed, feet in the leg
colours; the figure is drawn on the Agg canvas without pyplot and written
atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from tripod_opt.analysis.grip.gait import GripAnalysis
from tripod_opt.motion.gait import Gait
from tripod_opt.outputs.drawing import (
    LEG_COLOURS,
    draw_schedule,
    gait_colour,
    gait_handles,
    gait_style,
    leg_handles,
    mark_boundaries,
    new_figure,
    ordered_runs,
    save_figure,
)

GripRuns = dict[str, tuple[Gait, GripAnalysis]]
POINT_FEET_COLOUR = "tab:red"


def _phase_name(gait: Gait, grip: GripAnalysis, k: int) -> str:
    phase = gait.phases[int(grip.traj.phase[k])]
    return f"swing {phase.swing_leg}" if phase.is_swing else "transfer"


def _pull_panel(ax: Axes, ordered) -> None:
    for g, (name, gait, grip) in enumerate(ordered):
        t = grip.traj.t
        for i in range(3):
            pull = grip.pull_N[:, i]
            ax.plot(t, pull, color=LEG_COLOURS[i], ls=gait_style(name, g), lw=1.3)
            if np.isfinite(pull).any() and np.nanmax(pull) > 0:
                k = int(np.nanargmax(pull))
                ax.plot(t[k], pull[k], "o", color=LEG_COLOURS[i], ms=5, mfc="white" if g else LEG_COLOURS[i])
                ax.annotate(f"{name}, foot {i + 1}: peak {pull[k]:.2f} N ({_phase_name(gait, grip, k)})",
                            (t[k], pull[k]), textcoords="offset points", xytext=(-6, 6 + 16 * g), ha="right",
                            fontsize=7, color=LEG_COLOURS[i])  # gaits 16 pt apart: their peaks are close
    ax.axhline(0, color="0.4", lw=0.8)
    ax.margins(y=0.25)
    ax.set_ylabel("pull −f_n [N]")
    ax.set_title("pull each stance foot needs (least-adhesion distribution; negative: pushes)", fontsize=9)


def _adhesion_panel(ax: Axes, ordered) -> None:
    adhesion = ordered[0][2].config.adhesion_N
    ax.axhline(adhesion, color="tab:green", ls=":", lw=1.4, label=f"available F_adh = {adhesion:g} N")
    for g, (name, gait, grip) in enumerate(ordered):
        t, least = grip.traj.t, grip.least_adhesion_N
        ax.plot(t, np.where(np.isfinite(least), least, np.nan), color=gait_colour(name, g), ls=gait_style(name, g),
                lw=1.6, label=f"{name}: least F_adh, {grip.config.describe_pad()}")
        k = int(np.argmax(np.where(np.isfinite(least), least, -np.inf)))
        ax.plot(t[k], least[k], "v", color=gait_colour(name, g), ms=7)
        late = t[k] > t[0] + 0.7 * (t[-1] - t[0])  # near the right edge: the label goes to the left of the peak
        ax.annotate(f"{least[k]:.2f} N at {t[k]:.2f} s ({_phase_name(gait, grip, k)})", (t[k], least[k]),
                    textcoords="offset points", xytext=(-6 if late else 6, -12 - 12 * g),
                    ha="right" if late else "left", fontsize=7.5, color=gait_colour(name, g))
        bad = ~np.isfinite(grip.point_feet_adhesion_N)
        top = 1.0 - 0.06 * g
        ax.fill_between(t, top - 0.05, top, where=bad, transform=ax.get_xaxis_transform(), color=POINT_FEET_COLOUR,
                        alpha=0.35 if g == 0 else 0.18, lw=0, step="mid",
                        label=f"{name}: point feet infeasible" if bad.any() else None)
    finite = [grip.least_adhesion_N[np.isfinite(grip.least_adhesion_N)] for _n, _g, grip in ordered]
    top_value = max([adhesion, *[float(f.max()) for f in finite if f.size]])
    ax.set_ylim(0, 1.3 * top_value)  # room above F_adh for the point-feet strips
    ax.set_ylabel("adhesion [N]")
    ax.legend(fontsize=7.5, loc="lower left")
    ax.set_title("least adhesion that admits each sample (pad and friction polygons included)", fontsize=9)


def _utilisation_panel(ax: Axes, ordered, attr: str, title: str) -> None:
    for g, (name, _gait, grip) in enumerate(ordered):
        values = getattr(grip, attr)
        for i in range(3):
            ax.plot(grip.traj.t, np.where(np.isfinite(values[:, i]), values[:, i], np.nan), color=LEG_COLOURS[i],
                    ls=gait_style(name, g), lw=1.2)
    ax.axhline(1.0, color="tab:red", ls=":", lw=1.2)
    ax.set_ylim(bottom=0)
    ax.set_ylabel("required / available")
    ax.set_title(title, fontsize=9)


def grip_cycle(path: Path, runs: GripRuns) -> Path:
    """The cycle figure of the module docstring."""
    ordered = ordered_runs(runs)
    fig = new_figure(12.0, 12.0, layout="constrained")
    axes = fig.subplots(5, 1, sharex=True, gridspec_kw={"height_ratios": [0.5, 1.3, 1.3, 1, 1]})
    draw_schedule(axes[0], ordered)
    _pull_panel(axes[1], ordered)
    _adhesion_panel(axes[2], ordered)
    _utilisation_panel(axes[3], ordered, "friction_utilisation", "friction utilisation |f_t| / (μ (f_n + F_adh))")
    _utilisation_panel(axes[4], ordered, "cop_utilisation",
                       "centre-of-pressure utilisation: CoP offset / pad half-size (at F_adh)")
    for ax in axes[1:]:
        mark_boundaries(ax, ordered)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[1].legend(handles=gait_handles(ordered, colour="0.3") + leg_handles(), fontsize=7.5, loc="lower left",
                   ncol=2)
    axes[3].legend(handles=[Line2D([], [], color="tab:red", ls=":", label="limit")], fontsize=7.5, loc="upper left")
    cfg = ordered[0][2].config
    fig.suptitle(f"Grip on the wall: {cfg.describe_pad()}, F_adh = {cfg.adhesion_N:g} N, μ = {cfg.friction_mu:g}; "
                 "shear from the planned in-plane forces")
    return save_figure(fig, path)


def write_grip_figures(out_dir: Path, runs: GripRuns) -> list[Path]:
    """Write ``grip_cycle.png`` into `out_dir`; return the paths written."""
    if not runs:
        raise ValueError("write_grip_figures: no gaits to plot")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [grip_cycle(out_dir / "grip_cycle.png", runs)]
