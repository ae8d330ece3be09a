"""`servo.png`: every joint's operating points (ω, τ) over the cycle against the servo's torque–speed envelope.

One panel per joint (rows legs 1–3, columns hip / knee). The envelope is the region `analysis.servo` allows:
the linear line in the motoring quadrants (τ ω > 0), the stall torque in the braking ones. Each gait's samples
are drawn as a line through the cycle in its colour and style; the title gives the verdict and the margin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Polygon

from tripod_opt.analysis.metrics import GaitAnalysis
from tripod_opt.analysis.servo import JointSizing, ServoSpec
from tripod_opt.model.robot import BASE_DOF
from tripod_opt.outputs.drawing import gait_colour, gait_style, new_figure, save_figure

MNM_PER_NM = 1e3


def envelope_vertices(stall_Nm: float, no_load_rad_s: float) -> np.ndarray:
    """(6, 2) vertices (ω, τ) of the allowed region: the line in quadrants I and III, stall in II and IV."""
    s, w = stall_Nm, no_load_rad_s
    return np.array([[0, s], [w, 0], [w, -s], [0, -s], [-w, 0], [-w, s]], dtype=float)


def plot_servo(path: Path, spec: ServoSpec, runs: dict[str, tuple[GaitAnalysis, tuple[JointSizing, ...]]]) -> Path:
    """Operating points of each gait in `runs` (name → analysis, sizing) against `spec`, one panel per joint."""
    fig = new_figure(10.5, 10.0)
    axes = fig.subplots(3, 2)
    for j, ax in enumerate(axes.ravel()):
        env = envelope_vertices(spec.stall_torque_Nm[j], spec.no_load_speed_rad_s[j]) * [1.0, MNM_PER_NM]
        ax.add_patch(Polygon(env, closed=True, facecolor="tab:green", alpha=0.12, edgecolor="tab:green", lw=1.2))
        verdicts = []
        for k, (name, (analysis, sizing)) in enumerate(runs.items()):
            omega = analysis.traj.v[:, BASE_DOF + j]
            tau = analysis.torques.tau[:, j] * MNM_PER_NM
            ax.plot(omega, tau, color=gait_colour(name, k), ls=gait_style(name, k), lw=1.1, label=name)
            s = sizing[j]
            verdicts.append(f"{name}: {'pass' if s.passes else 'FAIL'}, margin {s.torque_margin_Nm * 1e3:.0f} mN·m")
        ax.axhline(0, color="0.6", lw=0.5)
        ax.axvline(0, color="0.6", lw=0.5)
        ax.grid(alpha=0.3)
        ax.set_title(f"{sizing_label(j)}\n" + "; ".join(verdicts), fontsize=8.5)
        ax.set_xlabel("joint speed ω [rad/s]")
        ax.set_ylabel("joint torque τ [mN·m]")
        pad = 1.1
        ax.set_xlim(-pad * spec.no_load_speed_rad_s[j], pad * spec.no_load_speed_rad_s[j])
        ax.set_ylim(-pad * spec.stall_torque_Nm[j] * MNM_PER_NM, pad * spec.stall_torque_Nm[j] * MNM_PER_NM)
    axes[0, 0].legend(fontsize=8)
    rated = "" if spec.rated_torque_Nm is None else f", rated {spec.rated_torque_Nm * 1e3:g} mN·m RMS"
    fig.suptitle(f"Servo sizing against {spec.name}: stall {spec.stall_torque_Nm.max() * 1e3:g} mN·m, "
                 f"no-load {spec.no_load_speed_rad_s.max():g} rad/s{rated}\n"
                 "(green: allowed — the torque–speed line when motoring, stall torque when braking)", fontsize=10)
    return save_figure(fig, path)


def sizing_label(j: int) -> str:
    return f"leg {j // 2 + 1} {('hip', 'knee')[j % 2]}"
