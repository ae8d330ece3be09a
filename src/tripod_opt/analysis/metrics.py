"""Analysis of one sampled gait and the figures of merit of docs/model.md "Outputs".

`analyse_gait` turns a Trajectory into everything the tables and plots read
(torques and their M/H/G/R parts, contact forces, ZMP, slip); `gait_summary`
reduces that to the `summary.json` entry of one gait.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.dynamics import TorqueAnalysis, analyse_torques
from tripod_opt.analysis.stability import ZmpOnLine, trajectory_zmp
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory


@dataclass(frozen=True)
class GaitAnalysis:
    name: str  # "baseline" or "optimal"
    traj: Trajectory
    torques: TorqueAnalysis
    zmp: ZmpOnLine
    slip_m: np.ndarray  # (K, 3): distance of each stance foot from its foothold; 0 when swinging


def analyse_gait(robot: Robot, name: str, traj: Trajectory, contact_forces: np.ndarray | None = None) -> GaitAnalysis:
    torques = analyse_torques(robot, traj, contact_forces)
    zmp = trajectory_zmp(traj.swing_leg, traj.footholds, torques.contact_forces)
    slip = np.linalg.norm(torques.foot_positions_m - traj.footholds, axis=-1) * traj.stance
    return GaitAnalysis(name=name, traj=traj, torques=torques, zmp=zmp, slip_m=slip)


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """∫ y dt by the trapezoidal rule over the samples."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def zmp_min_margin_by_phase(gait: Gait, analysis: GaitAnalysis) -> dict[str, float]:
    """Smallest signed ZMP margin (m) over the samples of each swing phase, keyed by phase index."""
    out = {}
    for phase in gait.swing_phases:
        rows = analysis.traj.phase == phase.index
        out[str(phase.index)] = float(np.min(analysis.zmp.margin_m[rows]))
    return out


def zmp_min_margin_by_leg(gait: Gait, analysis: GaitAnalysis) -> dict[str, float]:
    """The same minima keyed by swing leg ("leg_1", …): phase indices differ between schedules (the baseline's
    three swings against an optimum with transfer phases), the legs do not."""
    by_phase = zmp_min_margin_by_phase(gait, analysis)
    out: dict[str, float] = {}
    for phase in gait.swing_phases:
        key = f"leg_{phase.swing_leg}"
        out[key] = min(out.get(key, np.inf), by_phase[str(phase.index)])
    return dict(sorted(out.items()))


def gait_summary(gait: Gait, analysis: GaitAnalysis, solver: dict | None = None) -> dict:
    """The `summary.json` entry of one gait (docs/model.md "Outputs")."""
    t = analysis.traj.t
    tau = analysis.torques.tau
    power = np.abs(tau * analysis.traj.v[:, 3:]).sum(axis=1)
    tau_sq = (tau**2).sum(axis=1)
    duration = t[-1] - t[0]
    return {
        "peak_abs_tau_Nm": np.abs(tau).max(axis=0).tolist(),
        "rms_tau_Nm": np.sqrt([trapezoid(tau[:, j] ** 2, t) / duration for j in range(6)]).tolist(),
        "tau_sq_integral_N2m2s": trapezoid(tau_sq, t),
        "energy_J": trapezoid(power, t),
        "zmp_min_margin_m": zmp_min_margin_by_phase(gait, analysis),
        "zmp_min_margin_by_leg_m": zmp_min_margin_by_leg(gait, analysis),
        "max_stance_slip_m": float(analysis.slip_m.max()),
        "max_base_residual": float(np.abs(analysis.torques.base_residual).max()),
        "solver": solver,
    }
