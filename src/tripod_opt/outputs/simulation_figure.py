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
    colours = ("C0", "C1", "C2")
    for leg in range(3):
        for c, name in enumerate(("hip", "knee")):
            ax = axes[leg, c]
            j = joint_rows(leg + 1).start + c
            ax.plot(ref_t, np.degrees(ref_q[:, j]), color="0.6", lw=2.5, label="planned")
            ax.plot(result.t, np.degrees(result.q[:, j]), color=colours[leg], lw=1.0, ls="--", label="simulated")
            ax.set_ylabel(f"leg {leg + 1} {name} (deg)")
            _clip_to(ax, np.degrees(ref_q[:, j]), 5.0)
    axes[0, 0].legend(loc="best", fontsize=8)
    for c, comp in enumerate(("x", "y")):
        ax = axes[3, c]
        for leg in range(3):
            ax.plot(result.t, result.planned_forces[:, leg, c] * 1e3, color=colours[leg], lw=2.5, alpha=0.35)
            ax.plot(result.t, result.contact_forces[:, leg, c] * 1e3, color=colours[leg], lw=1.0, ls="--",
                    label=f"foot {leg + 1}")
        ax.set_ylabel(f"wall force {comp} (mN)")
        _clip_to(ax, result.planned_forces[:, :, c] * 1e3, 50.0)
    axes[3, 0].legend(loc="best", fontsize=8, title="thick: planned, dashed: simulated")
    tiny = 1e-18
    axes[4, 0].semilogy(result.t, result.joint_error_rad + tiny, color="k", lw=1.0, label="max |joint error| (rad)")
    trunk = np.linalg.norm(result.q[:, :2] - result.planned_q[:, :2], axis=1)
    axes[4, 0].semilogy(result.t, trunk + tiny, color="C3", lw=1.0, label="trunk position error (m)")
    axes[4, 0].legend(loc="best", fontsize=8)
    force_err = np.linalg.norm(result.contact_forces - result.planned_forces, axis=-1).max(axis=1)
    axes[4, 1].semilogy(result.t, force_err + tiny, color="k", lw=1.0, label="max |force error| (N)")
    axes[4, 1].semilogy(result.t, result.stance_drift_m.max(axis=1) + tiny, color="C3", lw=1.0,
                        label="stance-foot drift (m)")
    axes[4, 1].legend(loc="best", fontsize=8)
    for ax in axes[4]:
        ax.set_xlabel("t (s)")
    for ax in axes.ravel():
        for d in result.phases[1:]:
            ax.axvline(d.start_s, color="0.85", lw=0.8, zorder=0)
    fig.suptitle(title or f"forward simulation (RK4, {result.dt_s * 1e3:g} ms) vs plan")
    return save_figure(fig, Path(path))
