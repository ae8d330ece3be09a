"""Figures of one experiment: the paper's Figs. 3–5 and the optimal-vs-baseline comparisons.

A leaf of the package: it reads `Gait` and `GaitAnalysis` objects and writes
PNG files; nothing else imports it except the CLI and `animation`.

`write_figures(out_dir, robot, runs, zmp_margin_m)` writes, into `out_dir`,

- ``fig3_decomposition.png`` — the paper's Fig. 3: τ_M, τ_H, τ_G, τ_R and the
  total τ of all six joints over the swing phase of leg 1. **One file**, with
  one column block per gait present (baseline left, optimal right); in each
  block the rows are legs 1–3 and the columns hip / knee;
- ``fig4_phase2_torques.png``, ``fig5_phase3_torques.png`` — the paper's
  Figs. 4–5: total torque of every hip (panel a) and knee (panel b) over the
  swing phase of leg 2, resp. leg 3, time from the start of that phase;
- ``torques_cycle.png`` — all six torques over the cycle;
- ``zmp.png`` — ZMP line coordinate s(t) and the signed margin per swing phase;
- ``contact_forces.png`` — (x, y) wall force on each foot over the cycle;
- ``paths.png`` — trunk and foot paths, footholds, equal axes;
- ``gait_strip.png`` — stick-figure snapshots over the cycle;
- ``torque_bars.png`` — peak |τ| and RMS τ per joint.

Conventions in every figure: torques in mN·m; baseline solid, optimal dashed
(any other gait dotted), overlaid when both are present; a figure with only
the baseline is the same figure with one gait. Swing phases are always found
through `gait.phases` by their swing leg, never by index, so two gaits may
have different schedules (e.g. extra transfer phases); times inside a phase
are measured from that gait's phase start. Samples are assigned to phases by
`traj.phase` (right-continuous: a sample at a switch belongs to the new
phase, with its one-sided values).

Figures are `matplotlib.figure.Figure` objects drawn on the Agg canvas
directly: the module never imports pyplot nor changes the global backend, so
no figure is registered anywhere and each is cleared after saving. Every file
is written under a temporary name in `out_dir` and moved into place with
`os.replace`, so a half-written figure never appears under its final name.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from tripod_opt.analysis.metrics import GaitAnalysis, gait_summary
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait, Phase
from tripod_opt.outputs.drawing import (
    LEG_COLOURS,
    draw_robot,
    draw_schedule,
    finite,
    footholds_of,
    gait_colour,
    gait_handles,
    gait_style,
    leg_handles,
    mark_boundaries,
    new_figure,
    ordered_runs,
    phase_label,
    save_figure,
    stick_figure,
)

MNM_PER_NM = 1e3  # torques are plotted in mN·m
MM_PER_M = 1e3
JOINT_NAMES = ("hip", "knee")
COMPONENTS = (  # attribute of TorqueAnalysis, label, colour
    ("tau_M", "τ_M inertial  M(q)a", "tab:blue"),
    ("tau_H", "τ_H Coriolis/centrifugal  C(q,v)v", "tab:orange"),
    ("tau_G", "τ_G gravity  g(q)", "tab:green"),
    ("tau_R", "τ_R reaction  −Jᵀλ", "tab:purple"),
)

Runs = dict[str, tuple[Gait, GaitAnalysis]]


# --- helpers ------------------------------------------------------------------------------------


def swing_phase_of(gait: Gait, leg: int) -> Phase | None:
    """The (first) swing phase of `leg` in the schedule, or None if the leg never swings."""
    return next((p for p in gait.phases if p.swing_leg == leg), None)


def _phase_rows(analysis: GaitAnalysis, phase: Phase) -> np.ndarray:
    return np.flatnonzero(analysis.traj.phase == phase.index)


def _swing_samples(ordered: list[tuple[str, Gait, GaitAnalysis]], leg: int):
    """(k, name, analysis, rows, t) of each gait that swings `leg`: its samples there, t from the phase start."""
    for k, (name, gait, analysis) in enumerate(ordered):
        phase = swing_phase_of(gait, leg)
        if phase is not None:
            rows = _phase_rows(analysis, phase)
            yield k, name, analysis, rows, analysis.traj.t[rows] - phase.start_s


def _joint_label(j: int) -> str:
    return f"leg {j // 2 + 1} {JOINT_NAMES[j % 2]} (joint {j % 2 + 1})"


# --- the paper's figures ------------------------------------------------------------------------


def fig3_decomposition(path: Path, runs: Runs) -> Path:
    """Paper Fig. 3: torque parts M/H/G/R and total, 6 joints, swing phase of leg 1; one column block per gait."""
    ordered = ordered_runs(runs)
    fig = new_figure(max(9.0, 4.6 * len(ordered) + 0.4), 8.4, layout="constrained")
    axes = fig.subplots(3, 2 * len(ordered), sharex="col", squeeze=False)
    for block, name, analysis, rows, t in _swing_samples(ordered, 1):
        tq = analysis.torques
        for j in range(6):
            ax = axes[j // 2, 2 * block + j % 2]
            for attr, label, colour in COMPONENTS:
                ax.plot(t, getattr(tq, attr)[rows, j] * MNM_PER_NM, color=colour, lw=1.2, label=label)
            ax.plot(t, tq.tau[rows, j] * MNM_PER_NM, color="k", lw=2.0, label="τ total")
            ax.axhline(0, color="0.6", lw=0.5)
            ax.set_title(f"{name}: {_joint_label(j)}", fontsize=9)
            ax.grid(alpha=0.3)
            if j % 2 == 0:
                ax.set_ylabel("torque [mN·m]")
            if j // 2 == 2:
                ax.set_xlabel("time from the phase start [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=5 if len(ordered) > 1 else 3, fontsize=8.5)
    fig.suptitle("Fig. 3 — joint torque decomposition τ = τ_M + τ_H + τ_G + τ_R over the swing phase of leg 1")
    return save_figure(fig, path)


def fig_phase_torques(path: Path, runs: Runs, swing_leg: int, number: int) -> Path:
    """Paper Figs. 4–5: every hip (a) and knee (b) torque over the swing phase of `swing_leg`."""
    ordered = ordered_runs(runs)
    fig = new_figure(11.0, 4.4, layout="constrained")
    axes = fig.subplots(1, 2, sharex=True)
    for k, name, analysis, rows, t in _swing_samples(ordered, swing_leg):
        for joint, ax in enumerate(axes):
            for i in range(3):
                ax.plot(t, analysis.torques.tau[rows, 2 * i + joint] * MNM_PER_NM, color=LEG_COLOURS[i],
                        ls=gait_style(name, k), lw=1.5)
    for joint, ax in enumerate(axes):
        ax.axhline(0, color="0.6", lw=0.5)
        ax.grid(alpha=0.3)
        ax.set_xlabel(f"time from the start of the swing phase of leg {swing_leg} [s]")
        ax.set_ylabel(f"joint {joint + 1} ({JOINT_NAMES[joint]}) torque [mN·m]")
        ax.set_title(f"({'ab'[joint]}) joint {joint + 1}: {JOINT_NAMES[joint]} of each leg", fontsize=10)
    axes[0].legend(handles=leg_handles() + gait_handles(ordered, colour="0.3"), fontsize=8.5, ncol=2)
    fig.suptitle(f"Fig. {number} — joint torques during the swing phase of leg {swing_leg}")
    return save_figure(fig, path)


# --- comparisons over the cycle -----------------------------------------------------------------


def _cycle_panels(ordered):
    """A 3 × 2 grid of panels over the whole cycle, each column under a strip showing the phase schedules."""
    fig = new_figure(12.0, 9.0, layout="constrained")
    grid = fig.add_gridspec(4, 2, height_ratios=[0.18 + 0.12 * len(ordered), 1, 1, 1])
    strips = [fig.add_subplot(grid[0, c]) for c in range(2)]
    axes = [fig.add_subplot(grid[1 + n // 2, n % 2], sharex=strips[n % 2]) for n in range(6)]
    for strip in strips:
        draw_schedule(strip, ordered)
    return fig, axes


def torques_cycle(path: Path, runs: Runs) -> Path:
    """τ of all six joints over the whole cycle, gaits overlaid, phase schedule on top."""
    ordered = ordered_runs(runs)
    fig, axes = _cycle_panels(ordered)
    for k, (name, _gait, analysis) in enumerate(ordered):
        for j, ax in enumerate(axes):
            ax.plot(analysis.traj.t, analysis.torques.tau[:, j] * MNM_PER_NM, color=gait_colour(name, k),
                    ls=gait_style(name, k), lw=1.3)
    for j, ax in enumerate(axes):
        mark_boundaries(ax, ordered)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.grid(alpha=0.3)
        ax.set_title(_joint_label(j), fontsize=9)
        ax.set_ylabel("torque [mN·m]")
        if j >= 4:
            ax.set_xlabel("time [s]")
    axes[0].legend(handles=gait_handles(ordered), fontsize=8.5)
    fig.suptitle("Joint torques over one gait cycle (vertical lines: phase switches)")
    return save_figure(fig, path)


def contact_forces(path: Path, runs: Runs) -> Path:
    """World (x, y) force of the wall on each foot over the cycle (zero while the foot swings)."""
    ordered = ordered_runs(runs)
    fig, axes = _cycle_panels(ordered)
    for k, (name, _gait, analysis) in enumerate(ordered):
        f = analysis.torques.contact_forces
        for n, ax in enumerate(axes):
            ax.plot(analysis.traj.t, f[:, n // 2, n % 2], color=gait_colour(name, k), ls=gait_style(name, k), lw=1.3)
    for n, ax in enumerate(axes):
        mark_boundaries(ax, ordered)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.grid(alpha=0.3)
        ax.set_title(f"foot {n // 2 + 1}: {'xy'[n % 2]} force", fontsize=9)
        ax.set_ylabel(f"F_{'xy'[n % 2]} [N]")
        if n >= 4:
            ax.set_xlabel("time [s]")
    axes[0].legend(handles=gait_handles(ordered), fontsize=8.5)
    fig.suptitle("Contact forces of the wall on the feet (world frame; gravity is −y)")
    return save_figure(fig, path)


def zmp(path: Path, runs: Runs, zmp_margin_m: float) -> Path:
    """ZMP line coordinate s(t) and signed margin per swing phase, with the admissible band."""
    ordered = ordered_runs(runs)
    fig = new_figure(13.0, 7.0, layout="constrained")
    axes = fig.subplots(2, 3, sharex="col", squeeze=False)
    for col, leg in enumerate((1, 2, 3)):
        ax_s, ax_m = axes[0, col], axes[1, col]
        stance = tuple(i for i in (1, 2, 3) if i != leg)
        lengths = []
        s_range = [0.0, 1.0]
        m_range = [min(0.0, zmp_margin_m * MM_PER_M), zmp_margin_m * MM_PER_M]
        for k, name, analysis, rows, t in _swing_samples(ordered, leg):
            s = finite(analysis.zmp.s[rows])
            margin = finite(analysis.zmp.margin_m[rows])
            ax_s.plot(t, s, color=gait_colour(name, k), ls=gait_style(name, k), lw=1.5, label=name)
            ax_m.plot(t, margin * MM_PER_M, color=gait_colour(name, k), ls=gait_style(name, k), lw=1.5, label=name)
            if np.isfinite(s).any():
                s_range = [min(s_range[0], np.nanmin(s)), max(s_range[1], np.nanmax(s))]
                m_range = [min(m_range[0], np.nanmin(margin) * MM_PER_M), max(m_range[1], np.nanmax(margin) * MM_PER_M)]
            lengths.append(float(np.nanmedian(analysis.zmp.length_m[rows])))
        if lengths:
            length = float(np.mean(lengths))
            lo, hi = zmp_margin_m / length, 1.0 - zmp_margin_m / length
            ax_s.axhspan(lo, hi, color="tab:green", alpha=0.12, lw=0,
                         label=f"admissible (margin {zmp_margin_m * MM_PER_M:g} mm)")
        for value in (0.0, 1.0):
            ax_s.axhline(value, color="0.3", lw=1.0)
        pad = 0.1 * (s_range[1] - s_range[0])
        ax_s.set_ylim(max(s_range[0], -3.0) - pad, min(s_range[1], 4.0) + pad)
        ends = ax_s.twinx()  # the support line's ends, named by their feet
        ends.set_ylim(ax_s.get_ylim())
        ends.set_yticks([0.0, 1.0], [f"foot {stance[0]}", f"foot {stance[1]}"], fontsize=8.5)
        ax_s.set_title(f"swing of leg {leg}: support line foot {stance[0]} → foot {stance[1]}", fontsize=10)
        ax_s.set_ylabel("ZMP line coordinate s [–]")
        ax_m.axhline(0, color="0.3", lw=1.0)
        ax_m.axhspan(-2e3, 0.0, color="tab:red", alpha=0.07, lw=0, label="outside the segment")
        if zmp_margin_m > 0:
            ax_m.axhline(zmp_margin_m * MM_PER_M, color="tab:green", ls=":", lw=1.2, label="required margin")
        ax_m.set_ylabel("signed margin min(s, 1−s)·|d| [mm]")
        ax_m.set_xlabel(f"time from the start of the swing of leg {leg} [s]")
        for ax in (ax_s, ax_m):
            ax.grid(alpha=0.3)
        pad = 0.08 * (m_range[1] - m_range[0]) + 1.0
        ax_m.set_ylim(max(m_range[0], -1e3) - pad, min(m_range[1], 1e3) + pad)
        if col == 0:
            ax_s.legend(fontsize=8, loc="best")
            ax_m.legend(fontsize=8, loc="best")
    fig.suptitle("ZMP on the support line (inside the segment: 0 ≤ s ≤ 1, margin > 0)")
    return save_figure(fig, path)


def paths(path: Path, robot: Robot, runs: Runs) -> Path:
    """Trunk path and foot paths (Pinocchio FK) with footholds; overview plus zooms, equal axes."""
    ordered = ordered_runs(runs)
    fig = new_figure(12.0, 7.0, layout="constrained")
    grid = fig.add_gridspec(2, 3, width_ratios=[1.6, 1, 1])
    main = fig.add_subplot(grid[:, 0])
    zooms = [fig.add_subplot(grid[r, 1 + c]) for r in range(2) for c in range(2)]
    name0, gait0, analysis0 = ordered[0]
    draw_robot(main, stick_figure(robot, analysis0.traj.q[0]), analysis0.traj.stance[0], alpha=0.35)
    for k, (name, gait, analysis) in enumerate(ordered):
        trunk = analysis.traj.q[:, :2]
        feet = analysis.torques.foot_positions_m
        style = dict(ls=gait_style(name, k), lw=1.6)
        for ax in (main, zooms[0]):
            ax.plot(trunk[:, 0], trunk[:, 1], color=gait_colour(name, k), **style)
        for i in range(3):
            for ax in (main, zooms[1 + i]):
                ax.plot(feet[:, i, 0], feet[:, i, 1], color=LEG_COLOURS[i], **style)
        holds = footholds_of(gait)
        for i in range(3):
            start, end = holds[0, i], holds[-1, i]
            for ax in (main, zooms[1 + i]):
                ax.plot(*start, "o", mfc="white", mec=LEG_COLOURS[i], ms=7, mew=1.5)
                ax.plot(*end, "o", color=LEG_COLOURS[i], ms=5)
        for ax in (main, zooms[0]):
            ax.plot(*trunk[0], "o", mfc="white", mec=gait_colour(name, k), ms=6)
            ax.plot(*trunk[-1], "o", color=gait_colour(name, k), ms=4)
    main.set_title(f"overview (robot at t = 0, {name0})", fontsize=10)
    zooms[0].set_title("trunk centre (x_b, y_b)", fontsize=10)
    for i in range(3):
        zooms[1 + i].set_title(f"foot {i + 1}", fontsize=10)
    for ax in [main, *zooms]:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.ticklabel_format(useOffset=False)
    main.xaxis.set_major_locator(MaxNLocator(5))
    for ax in zooms:
        ax.margins(0.25)
        ax.xaxis.set_major_locator(MaxNLocator(4))
    handles = gait_handles(ordered) + leg_handles() + [
        Line2D([], [], ls="", marker="o", mfc="white", mec="0.3", label="foothold / position at t = 0"),
        Line2D([], [], ls="", marker="o", color="0.3", label="foothold / position at t = T"),
    ]
    main.legend(handles=handles, fontsize=8, loc="lower left")
    fig.suptitle("Trunk and foot paths over one cycle (wall plane, gravity −y)")
    return save_figure(fig, path)


def snapshot_indices(analysis: GaitAnalysis, count: int) -> np.ndarray:
    """Indices of `count` samples evenly spaced in time over the cycle (first and last included)."""
    t = analysis.traj.t
    times = np.linspace(t[0], t[-1], count)
    return np.unique(np.clip(np.searchsorted(t, times), 0, t.size - 1))


def gait_strip(path: Path, robot: Robot, runs: Runs, snapshots: int = 8) -> Path:
    """Stick-figure snapshots side by side (shifted in x), one row per gait, with the paths."""
    ordered = ordered_runs(runs)
    fig = new_figure(16.0, 2.9 * len(ordered) + 0.7, layout="constrained")
    axes = fig.subplots(len(ordered), 1, squeeze=False)[:, 0]
    step = 0.0
    for ax, (name, gait, analysis) in zip(axes, ordered):
        traj = analysis.traj
        feet = analysis.torques.foot_positions_m
        figures = [stick_figure(robot, q) for q in traj.q]
        points = np.concatenate([np.concatenate([f.trunk_m, f.knees_m, f.feet_m]) for f in figures])
        step = 1.25 * max(float(np.ptp(points[:, 0])), 0.1)
        bottom = float(points[:, 1].min())
        for n, k in enumerate(snapshot_indices(analysis, snapshots)):
            off = np.array([n * step, 0.0])
            draw_robot(ax, figures[k], traj.stance[k], offset_m=off, linewidth=1.5)
            ax.plot(traj.q[:, 0] + off[0], traj.q[:, 1], color="k", lw=1.0, zorder=6)
            for i in range(3):
                ax.plot(feet[:, i, 0] + off[0], feet[:, i, 1], color=LEG_COLOURS[i], lw=0.8, alpha=0.6)
                ax.plot(traj.footholds[k, i, 0] + off[0], traj.footholds[k, i, 1], "x", color="0.25", ms=5,
                        mew=1.0, zorder=6)
            phase = gait.phases[traj.phase[k]]
            ax.text(off[0], bottom - 0.012, f"t = {traj.t[k]:.2f} s, {phase_label(phase)}", ha="center",
                    va="top", fontsize=8.5)
        ax.set_aspect("equal")
        ax.set_ylabel("y [m]")
        durations = " / ".join(f"{p.duration_s:.2f}" for p in gait.phases)
        feet = ", ".join(f"({x * 1e3:.0f}, {y * 1e3:.0f})" for x, y in gait.footholds_m)
        ax.set_title(f"{name}: phases {durations} s, footholds {feet} mm", fontsize=10, loc="left")
        ax.tick_params(axis="x", labelbottom=False)
        ax.margins(x=0.02, y=0.14)
    fig.suptitle(f"Gait snapshots over one cycle, each shifted right by {step:.2f} m (stance feet filled, "
                 "swing foot hollow, × = foothold the foot is on or going to; lines: trunk and foot paths)",
                 fontsize=10)
    return save_figure(fig, path)


def torque_bars(path: Path, runs: Runs) -> Path:
    """Peak |τ| and RMS τ per joint, grouped by gait (values from `metrics.gait_summary`)."""
    ordered = ordered_runs(runs)
    fig = new_figure(12.0, 4.6, layout="constrained")
    axes = fig.subplots(1, 2)
    x = np.arange(6)
    width = 0.8 / len(ordered)
    for k, (name, gait, analysis) in enumerate(ordered):
        summary = gait_summary(gait, analysis)
        for ax, key in zip(axes, ("peak_abs_tau_Nm", "rms_tau_Nm")):
            values = np.array(summary[key]) * MNM_PER_NM
            bars = ax.bar(x + (k - (len(ordered) - 1) / 2) * width, values, width, label=name,
                          color=gait_colour(name, k), alpha=0.8, hatch="//" if gait_style(name, k) != "-" else None,
                          edgecolor="white")
            ax.bar_label(bars, fmt="%.1f", fontsize=7, padding=1)
    labels = [f"leg {j // 2 + 1}\n{JOINT_NAMES[j % 2]}" for j in range(6)]
    for ax, title in zip(axes, ("peak |τ| per joint", "RMS τ per joint, √(∫τ² dt / T)")):
        ax.set_xticks(x, labels)
        ax.set_ylabel("torque [mN·m]")
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=8.5)
        ax.margins(y=0.12)
    fig.suptitle("Joint torque figures of merit over one cycle")
    return save_figure(fig, path)


# --- entry point ----------------------------------------------------------------------------------


def figure_jobs(out_dir: Path, robot: Robot, runs: Runs, zmp_margin_m: float) -> list[Callable[[], Path]]:
    """One job per figure of the module docstring, each writing its PNG into `out_dir` (`drawing.draw_all`).

    `runs` maps a gait name ("baseline", "optimal") to its schedule and
    analysis; at least one run is needed. `zmp_margin_m` is the config's ZMP
    margin (m), drawn as the admissible band of s.
    """
    if not runs:
        raise ValueError("write_figures: no gaits to plot")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        functools.partial(fig3_decomposition, out_dir / "fig3_decomposition.png", runs),
        functools.partial(fig_phase_torques, out_dir / "fig4_phase2_torques.png", runs, swing_leg=2, number=4),
        functools.partial(fig_phase_torques, out_dir / "fig5_phase3_torques.png", runs, swing_leg=3, number=5),
        functools.partial(torques_cycle, out_dir / "torques_cycle.png", runs),
        functools.partial(zmp, out_dir / "zmp.png", runs, zmp_margin_m),
        functools.partial(contact_forces, out_dir / "contact_forces.png", runs),
        functools.partial(paths, out_dir / "paths.png", robot, runs),
        functools.partial(gait_strip, out_dir / "gait_strip.png", robot, runs),
        functools.partial(torque_bars, out_dir / "torque_bars.png", runs),
    ]


def write_figures(out_dir: Path, robot: Robot, runs: Runs, zmp_margin_m: float) -> list[Path]:
    """Write every figure of the module docstring into `out_dir` (in this process); return the paths written."""
    return [job() for job in figure_jobs(out_dir, robot, runs, zmp_margin_m)]


__all__ = ["figure_jobs", "swing_phase_of", "write_figures"]
