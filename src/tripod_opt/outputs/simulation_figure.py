"""Figure of a forward simulation (`checks.simulate`) against the plan it re-simulates.

One PNG: joint angles planned vs simulated, contact forces planned vs
simulated, and the errors on a log scale. A diverging open-loop simulation
leaves the angle panels (their limits follow the plan); the error panels show it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tripod_opt.checks.simulate import SimulationResult
from tripod_opt.model.robot import joint_rows
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.outputs.drawing import new_figure, save_figure

MAX_SAMPLES = 1500  # per curve: about the panel's width in pixels, so thinning changes nothing one can see


def _thin(t: np.ndarray, *series: np.ndarray) -> tuple[np.ndarray, ...]:
    """Every k-th sample of smooth curves, k such that at most MAX_SAMPLES remain (the last one kept)."""
    step = max(1, int(np.ceil(len(t) / MAX_SAMPLES)))
    keep = np.unique(np.r_[np.arange(0, len(t), step), len(t) - 1])
    return (t[keep], *(np.asarray(y)[keep] for y in series))


def _envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The maximum of `y` over bins of samples (at most MAX_SAMPLES bins): an error curve keeps its peaks."""
    step = max(1, int(np.ceil(len(t) / MAX_SAMPLES)))
    starts = np.arange(0, len(t), step)
    return t[starts], np.maximum.reduceat(np.asarray(y), starts)


def _clip_to(ax, reference: np.ndarray, pad: float) -> None:
    """y-limits around the planned curves: a diverging simulation leaves the panel, the error panel shows it."""
    lo, hi = float(np.nanmin(reference)), float(np.nanmax(reference))
    pad = max(pad, 0.2 * (hi - lo))
    ax.set_ylim(lo - pad, hi + pad)


def plot_simulation(path: str | Path, result: SimulationResult, planned: Trajectory | None = None,
                    title: str = "") -> Path:
    """The figure of `result`; `planned` (optional) is drawn as the reference curve of the joint angles,
    else the planned samples stored in `result` are used."""
    fig = new_figure(11, 13)
    axes = fig.subplots(5, 2, sharex=True)
    ref_t = result.t if planned is None else planned.t
    ref_q = result.planned_q if planned is None else planned.q
    ref_t, ref_q = _thin(ref_t, ref_q)
    t, q, forces, planned_forces = _thin(result.t, result.q, result.contact_forces, result.planned_forces)
    colours = ("C0", "C1", "C2")
    for leg in range(3):
        for c, name in enumerate(("hip", "knee")):
            ax = axes[leg, c]
            j = joint_rows(leg + 1).start + c
            ax.plot(ref_t, np.degrees(ref_q[:, j]), color="0.6", lw=2.5, label="planned")
            ax.plot(t, np.degrees(q[:, j]), color=colours[leg], lw=1.0, ls="--", label="simulated")
            ax.set_ylabel(f"leg {leg + 1} {name} (deg)")
            _clip_to(ax, np.degrees(ref_q[:, j]), 5.0)
    axes[0, 0].legend(loc="best", fontsize=8)
    for c, comp in enumerate(("x", "y")):
        ax = axes[3, c]
        for leg in range(3):
            ax.plot(t, planned_forces[:, leg, c] * 1e3, color=colours[leg], lw=2.5, alpha=0.35)
            ax.plot(t, forces[:, leg, c] * 1e3, color=colours[leg], lw=1.0, ls="--", label=f"foot {leg + 1}")
        ax.set_ylabel(f"wall force {comp} (mN)")
        _clip_to(ax, planned_forces[:, :, c] * 1e3, 50.0)
    axes[3, 0].legend(loc="best", fontsize=8, title="thick: planned, dashed: simulated")
    tiny = 1e-18
    trunk = np.linalg.norm(result.q[:, :2] - result.planned_q[:, :2], axis=1)
    force_err = np.linalg.norm(result.contact_forces - result.planned_forces, axis=-1).max(axis=1)
    for ax, curves in ((axes[4, 0], ((result.joint_error_rad, "k", "max |joint error| (rad)"),
                                     (trunk, "C3", "trunk position error (m)"))),
                       (axes[4, 1], ((force_err, "k", "max |force error| (N)"),
                                     (result.stance_drift_m.max(axis=1), "C3", "stance-foot drift (m)")))):
        for values, colour, label in curves:
            ax.semilogy(*_envelope(result.t, values + tiny), color=colour, lw=1.0, label=label)
        ax.legend(loc="best", fontsize=8)
    for ax in axes[4]:
        ax.set_xlabel("t (s)")
    for ax in axes.ravel():
        for d in result.phases[1:]:
            ax.axvline(d.start_s, color="0.85", lw=0.8, zorder=0)
    fig.suptitle(title or f"forward simulation (RK4, {result.dt_s * 1e3:g} ms) vs plan")
    return save_figure(fig, Path(path))
