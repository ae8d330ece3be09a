"""The position servo against its torque line: the envelope by hand, and one joint driven along it."""

import numpy as np
import pytest

from tripod_opt.analysis.servo import servo_spec
from tripod_opt.config.execution_sections import ExecutionConfig
from tripod_opt.config.hardware_sections import ServoConfig
from tripod_opt.execution.servo_loop import Backlash, ServoLoop, servo_loop, servo_torque
from tripod_opt.model.robot import load_robot

STALL, NO_LOAD = 0.18, 10.47  # the SG90 line of the package's URDF


def loop(**changes) -> ServoLoop:
    spec = servo_spec(ServoConfig(), load_robot())
    return servo_loop(ExecutionConfig(mode="position", **changes), spec)


def test_the_gains_come_from_the_servo_line():
    servo = loop(proportional_band_rad=0.05)
    assert servo.kp_Nm_rad == pytest.approx(np.full(6, STALL / 0.05))
    assert servo.kd_Nms_rad == pytest.approx(np.full(6, STALL / NO_LOAD))  # the back-EMF: the line's slope
    assert np.all(loop(loop="p").kd_Nms_rad == 0)


@pytest.mark.parametrize("error, omega, expected", [
    (0.01, 0.0, STALL / 0.05 * 0.01),  # linear range: K_p e
    (0.01, 2.0, STALL / 0.05 * 0.01 - STALL / NO_LOAD * 2.0),  # K_p e − K_d ω, below the line
    (1.0, 5.0, STALL * (1 - 5.0 / NO_LOAD)),  # motoring at full duty: on the line τ_s (1 − ω/ω₀)
    (1.0, 12.0, 0.0),  # motoring beyond the no-load speed: nothing
    (-1.0, 5.0, -STALL),  # braking: the current limit, τ_s, whatever the speed
    (0.01, -20.0, STALL),  # K_p e − K_d ω = 0.036 + 0.344 brakes a joint turning backwards: τ_s
    (0.005, 0.0, 0.0),  # inside the dead band: the driver is off
])
def test_one_joint_against_its_torque_line(error, omega, expected):
    servo = loop(proportional_band_rad=0.05, dead_band_rad=0.008)
    tau, saturated = servo_torque(servo, np.ones(6), np.full((1, 6), error), np.full((1, 6), omega))
    assert tau == pytest.approx(np.full((1, 6), expected), abs=1e-15)
    linear = abs(STALL / 0.05 * error - STALL / NO_LOAD * omega)
    assert np.all(saturated == (abs(error) >= 0.008 and linear > abs(expected) + 1e-15))


def test_a_rotor_driven_at_full_duty_follows_the_line_to_the_no_load_speed():
    """A joint of inertia I with a far target: I ω̇ = τ_s (1 − ω/ω₀), so ω = ω₀ (1 − e^(−t/T)), T = I ω₀ / τ_s
    (the DC motor's mechanical time constant); RK4 of the servo law against that closed form."""
    servo = loop(proportional_band_rad=0.05, dead_band_rad=0.0)
    inertia, h = 1e-4, 1e-4
    period = inertia * NO_LOAD / STALL

    def accel(q, w):
        return servo_torque(servo, np.ones(6), np.full((1, 6), 10.0 - q), np.full((1, 6), w))[0][0, 0] / inertia

    q, w, worst = 0.0, 0.0, 0.0
    for k in range(int(0.05 / h)):
        k1q, k1w = w, accel(q, w)
        k2q, k2w = w + 0.5 * h * k1w, accel(q + 0.5 * h * k1q, w + 0.5 * h * k1w)
        k3q, k3w = w + 0.5 * h * k2w, accel(q + 0.5 * h * k2q, w + 0.5 * h * k2w)
        k4q, k4w = w + h * k3w, accel(q + h * k3q, w + h * k3w)
        q, w = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), w + h / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        worst = max(worst, abs(w - NO_LOAD * (1 - np.exp(-(k + 1) * h / period))))
    assert worst < 1e-6 * NO_LOAD
    assert w == pytest.approx(NO_LOAD * (1 - np.exp(-0.05 / period)), rel=1e-8)


def test_a_torque_reversal_crosses_the_backlash_at_the_no_load_speed():
    servo = loop(backlash_rad=0.02)
    gap = Backlash(1, servo)
    h = 1e-3
    gap.advance(np.full((1, 6), 0.05), h)
    assert gap.transmits().all()
    gap.advance(np.full((1, 6), -0.05), h)  # reversed: the motor crosses 0.02 rad at 10.47 rad/s, 1.9 ms
    assert not gap.transmits().any()
    gap.advance(np.full((1, 6), -0.05), h)
    assert not gap.transmits().any()
    gap.advance(np.full((1, 6), -0.05), h)
    assert gap.transmits().all()
