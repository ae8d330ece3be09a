"""Servo sizing: each joint's required torque, RMS torque, speed and power against an actuator's line.

The actuator model is a DC servo at its supply voltage: a linear torque–speed line from the stall torque τ_s
at rest to zero torque at the no-load speed ω₀. That line limits the *motoring* quadrants (τ and ω of the
same sign: the motor drives the load). In the *braking* quadrants (τ ω < 0, the load back-drives the motor)
the back-EMF helps the supply, so the line does not bind there; the current limit, taken as the stall
current, does: |τ| ≤ τ_s. Per sample,

    available(ω, τ) = τ_s · max(0, 1 − |ω| / ω₀)   if τ ω > 0   (motoring)
                    = τ_s                          otherwise     (braking or at rest)

A joint passes when at every sample |τ| ≤ available, |ω| ≤ ω₀, and, when a rated continuous torque is given,
its RMS torque over the cycle is at most that rating (the thermal limit). Its margins are the smallest
available − |τ| over the cycle [N m] (negative: by how much it fails), ω₀ − peak |ω| and rating − RMS; the
required stall torque is the smallest τ_s, at the same ω₀, whose line would hold every sample (a servo to
shop for: max over samples of |τ| / (1 − |ω|/ω₀) when motoring, |τ| when braking).

The spec comes from `[servo]` (config.hardware_sections.ServoConfig); a zero stall torque or no-load speed is the URDF's
effort or velocity limit of that joint, which for the package's robot are an SG90-class micro servo's
datasheet values (0.18 N m, 0.1 s/60° = 10.47 rad/s).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tripod_opt.analysis.metrics import GaitAnalysis, trapezoid
from tripod_opt.config.hardware_sections import ServoConfig
from tripod_opt.model.robot import BASE_DOF, Robot

JOINT_LABELS = ("hip 1", "knee 1", "hip 2", "knee 2", "hip 3", "knee 3")


@dataclass(frozen=True)
class ServoSpec:
    """One servo per joint, resolved against the robot: arrays of six, joint order hip 1, knee 1, hip 2, …"""

    name: str
    stall_torque_Nm: np.ndarray
    no_load_speed_rad_s: np.ndarray
    rated_torque_Nm: float | None  # None: the RMS is reported but not checked


def servo_spec(cfg: ServoConfig, robot: Robot) -> ServoSpec:
    """The `[servo]` spec with its zeros replaced by the URDF's effort and velocity limits of each joint."""
    stall = robot.tau_max if cfg.stall_torque_Nm == 0 else np.full(6, cfg.stall_torque_Nm)
    speed = robot.v_max if cfg.no_load_speed_rad_s == 0 else np.full(6, cfg.no_load_speed_rad_s)
    return ServoSpec(cfg.name, np.asarray(stall, float), np.asarray(speed, float),
                     cfg.rated_torque_Nm if cfg.rated_torque_Nm > 0 else None)


def required_stall_Nm(no_load_rad_s: float, omega: np.ndarray, tau: np.ndarray) -> float:
    """The smallest stall torque (same no-load speed) whose envelope holds every (ω, τ) sample; inf when a
    motoring sample is at or beyond the no-load speed (no stall torque is enough)."""
    omega, tau = np.abs(np.asarray(omega, float)), np.asarray(tau, float)
    motoring = tau * np.asarray(omega, float) > 0
    slope = np.where(omega < no_load_rad_s, 1.0 - omega / no_load_rad_s, 0.0)
    with np.errstate(divide="ignore"):
        need = np.where(motoring, np.where(slope > 0, np.abs(tau) / np.where(slope > 0, slope, 1.0), np.inf),
                        np.abs(tau))
    return float(need.max(initial=0.0))


def available_torque_Nm(stall_Nm: float, no_load_rad_s: float, omega: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Torque magnitude the servo can give at each (ω, τ) sample: the line when motoring, stall when braking."""
    omega, tau = np.asarray(omega, float), np.asarray(tau, float)
    motoring = tau * omega > 0
    line = stall_Nm * np.maximum(0.0, 1.0 - np.abs(omega) / no_load_rad_s)
    return np.where(motoring, line, stall_Nm)


@dataclass(frozen=True)
class JointSizing:
    """What one joint needs over the cycle and whether its servo delivers it."""

    joint: str
    peak_torque_Nm: float
    rms_torque_Nm: float
    peak_speed_rad_s: float
    peak_power_W: float  # max |τ ω|
    torque_margin_Nm: float  # min over samples of available − |τ|; negative: the line is crossed
    torque_margin_time_s: float  # where that minimum is
    speed_margin_rad_s: float  # ω₀ − peak |ω|
    rms_margin_Nm: float | None  # rating − RMS; None when no rating is given
    passes: bool
    required_stall_Nm: float  # the smallest stall torque (at the spec's no-load speed) that would pass the line


def size_joints(spec: ServoSpec, analysis: GaitAnalysis) -> tuple[JointSizing, ...]:
    """Per joint: required peak and RMS torque, peak speed and power, and the margins against `spec`."""
    t = analysis.traj.t
    tau = analysis.torques.tau
    omega = analysis.traj.v[:, BASE_DOF:]
    duration = t[-1] - t[0]
    out = []
    for j, label in enumerate(JOINT_LABELS):
        avail = available_torque_Nm(spec.stall_torque_Nm[j], spec.no_load_speed_rad_s[j], omega[:, j], tau[:, j])
        slack = avail - np.abs(tau[:, j])
        k = int(np.argmin(slack))
        rms = float(np.sqrt(trapezoid(tau[:, j] ** 2, t) / duration))
        peak_speed = float(np.abs(omega[:, j]).max())
        speed_margin = float(spec.no_load_speed_rad_s[j] - peak_speed)
        rms_margin = None if spec.rated_torque_Nm is None else float(spec.rated_torque_Nm - rms)
        passes = slack[k] >= 0 and speed_margin >= 0 and (rms_margin is None or rms_margin >= 0)
        out.append(JointSizing(label, float(np.abs(tau[:, j]).max()), rms, peak_speed,
                               float(np.abs(tau[:, j] * omega[:, j]).max()), float(slack[k]), float(t[k]),
                               speed_margin, rms_margin, bool(passes),
                               required_stall_Nm(spec.no_load_speed_rad_s[j], omega[:, j], tau[:, j])))
    return tuple(out)


def servo_summary(spec: ServoSpec, sizing: tuple[JointSizing, ...]) -> dict:
    """The `servo` entry of a gait in summary.json: the spec, each joint's needs and margins, and the verdict."""
    return {
        "spec": {"name": spec.name, "stall_torque_Nm": spec.stall_torque_Nm.tolist(),
                 "no_load_speed_rad_s": spec.no_load_speed_rad_s.tolist(), "rated_torque_Nm": spec.rated_torque_Nm,
                 "model": "linear torque-speed line when motoring, stall torque when braking"},
        "joints": [asdict(s) for s in sizing],
        "all_pass": all(s.passes for s in sizing),
        "min_torque_margin_Nm": min(s.torque_margin_Nm for s in sizing),
        "required_stall_Nm": max(s.required_stall_Nm for s in sizing),
    }
