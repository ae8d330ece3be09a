"""The position servo of every joint: its loop on the angle error, its dead band, backlash, and the servo line.

Model (a hobby servo: a DC motor behind a gearbox, its potentiometer on the output shaft, an analogue loop):
the driver's duty is proportional to the angle error e = q_cmd − q_measured and saturates at ±1 once |e|
reaches the proportional band e_p; the motor's torque is τ_s (duty − ω/ω₀), τ_s the stall torque and ω₀ the
no-load speed of `[servo]`, the back-EMF being the slope τ_s/ω₀ of the servo line; the current, and so the
torque, is limited to the stall value. In the linear range that is the PD law

    τ = K_p e − K_d ω,   K_p = τ_s / e_p,   K_d = τ_s / ω₀           (loop "pd"; "p": K_d = 0)

and at full duty it is exactly the envelope `analysis.servo.available_torque_Nm` applies: motoring (τω > 0)
at most τ_s (1 − |ω|/ω₀), braking at most τ_s. So the loop's torque is clipped to that envelope
(`on_servo_line`), which is also how a torque-controlled joint's command is limited.

Inside the dead band (|e| below `execution.dead_band_rad`) the driver is off and the motor coasts: no torque.

Backlash b: when the transmitted torque changes sign, the motor first crosses the gap, unloaded, at its
no-load speed: no torque reaches the link for b / ω₀ seconds (`Backlash`), a massless-motor model of the gap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.servo import ServoSpec, available_torque_Nm
from tripod_opt.config.execution_sections import ExecutionConfig


@dataclass(frozen=True)
class ServoLoop:
    """Per-joint parameters of the position servos (arrays of six, joint order hip 1, knee 1, hip 2, …)."""

    kp_Nm_rad: np.ndarray
    kd_Nms_rad: np.ndarray
    stall_Nm: np.ndarray
    no_load_rad_s: np.ndarray
    dead_band_rad: float
    backlash_rad: float


def servo_loop(cfg: ExecutionConfig, spec: ServoSpec) -> ServoLoop:
    """The servo of `[execution]` on the `[servo]` line (module docstring for the gains)."""
    stall, no_load = np.asarray(spec.stall_torque_Nm, float), np.asarray(spec.no_load_speed_rad_s, float)
    kd = stall / no_load if cfg.loop == "pd" else np.zeros(6)
    return ServoLoop(stall / cfg.proportional_band_rad, kd, stall, no_load, cfg.dead_band_rad, cfg.backlash_rad)


def on_servo_line(tau_cmd: np.ndarray, omega: np.ndarray, stall_Nm: np.ndarray,
                  no_load_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The torque the servo gives for the command `tau_cmd` at speed `omega`, and whether the command was beyond
    the envelope (saturated). Arrays (…, 6) broadcast."""
    available = available_torque_Nm(stall_Nm, no_load_rad_s, omega, tau_cmd)
    return np.clip(tau_cmd, -available, available), np.abs(tau_cmd) > available


def loop_command(loop: ServoLoop, gain_scale: np.ndarray, error_rad: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """The loop's torque before the envelope: K_p e − K_d ω outside the dead band, 0 inside. `gain_scale` (…, 6)
    multiplies K_p (a sample's servo-gain error)."""
    tau = loop.kp_Nm_rad * gain_scale * error_rad - loop.kd_Nms_rad * omega
    return np.where(np.abs(error_rad) < loop.dead_band_rad, 0.0, tau)


def servo_torque(loop: ServoLoop, gain_scale: np.ndarray, error_rad: np.ndarray,
                 omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Torque (…, 6) of the position servos at angle error `error_rad` and speed `omega`, and the saturation flags."""
    return on_servo_line(loop_command(loop, gain_scale, error_rad, omega), omega, loop.stall_Nm, loop.no_load_rad_s)


class Backlash:
    """The gap of each joint's gearbox (module docstring): which way it last transmitted, and how long the
    motor still needs to cross the gap after a reversal. State of a batch (S, 6)."""

    def __init__(self, samples: int, loop: ServoLoop):
        self.crossing_s = loop.backlash_rad / loop.no_load_rad_s  # (6,) time to cross the gap
        self.sign = np.zeros((samples, 6))
        self.left_s = np.zeros((samples, 6))
        self.active = loop.backlash_rad > 0

    def transmits(self) -> np.ndarray:
        """(S, 6) bool: the gap is closed, torque reaches the link."""
        return self.left_s <= 0.0

    def advance(self, tau: np.ndarray, h: float) -> None:
        """After a step of length h whose torque at its start was `tau` (S, 6): a reversal opens the gap."""
        if not self.active:
            return
        self.left_s = np.maximum(0.0, self.left_s - h)
        sign = np.sign(tau)
        reversed_ = (sign != 0) & (self.sign != 0) & (sign != self.sign) & self.transmits()
        self.left_s = np.where(reversed_, self.crossing_s, self.left_s)
        self.sign = np.where(sign != 0, sign, self.sign)
