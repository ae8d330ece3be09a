"""Servo commands: the plan's angles at the command samples, the calibration's signs, the C header, the range."""

from __future__ import annotations

import dataclasses
import math
import shutil
import subprocess

import numpy as np
import pytest

from tripod_opt.config.errors import ConfigError
from tripod_opt.config.hardware_sections import ServoConfig
from tripod_opt.config.load import parse_config
from tripod_opt.experiment import baseline_motion, prepare
from tripod_opt.model.robot import BASE_DOF
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.outputs.servo_commands import (
    JOINTS,
    Calibration,
    check_baseline,
    command_table,
    command_times,
    header_text,
    read_csv,
    write_commands,
    write_csv,
)
from tripod_opt.testing import transfer_schedule


class _Log:
    def __init__(self):
        self.lines, self.errors = [], []

    def __call__(self, line):
        self.lines.append(line)

    def error(self, line):
        self.errors.append(line)


@pytest.fixture(scope="module")
def headline():
    """The headline schedule (a transfer before each swing) and its baseline on that schedule."""
    cfg = parse_config({"gait": {"phases": transfer_schedule()}, "baseline": {"schedule": "experiment"}})
    prep = prepare(cfg)
    return cfg, prep.gait, baseline_motion(cfg, prep.robot, prep.gait)


def _ramp(t_end: float, joint: int, q_from: float, q_to: float):
    """A motion whose joint `joint` goes linearly from q_from to q_to over [0, t_end], the others at zero."""
    def motion(t):
        t = np.asarray(t, float)
        q = np.zeros((t.size, 9))
        q[:, BASE_DOF + joint] = q_from + (q_to - q_from) * t / t_end
        zeros = np.zeros(t.size, dtype=int)
        return Trajectory(t, q, np.zeros_like(q), np.zeros_like(q), zeros, zeros, np.zeros((t.size, 3, 2)))
    return motion


def test_the_csv_round_trip_reproduces_the_plan_at_the_command_samples(headline, tmp_path):
    """CSV → angles gives the baseline sampled at t_k = k · 20 ms (its own function, not the 10 ms samples), to
    the file's 1e-9 rad; the degrees are the same angles; the pulses command them to within half a microsecond."""
    cfg, gait, motion = headline
    table = command_table("baseline", gait, motion, cfg.servo)
    t, rad, deg, pulse = read_csv(write_csv(tmp_path / "commands_baseline.csv", table))
    assert t.size == 300 and t == pytest.approx(0.02 * np.arange(300), abs=1e-12)  # 6 s cycle, t = 6 s is row 0
    plan = motion(t).q[:, BASE_DOF:]
    assert np.abs(rad - plan).max() < 1e-9
    assert np.abs(np.radians(deg) - plan).max() < 1e-7
    cal = Calibration.from_config(cfg.servo)
    half_us = 0.5 / np.asarray(cfg.servo.us_per_rad)
    assert np.all(np.abs(cal.angle_rad(pulse) - plan) <= half_us + 1e-12)
    assert np.abs(cal.pulse_us(plan) - pulse).max() <= 0.5


def test_the_samples_follow_the_runs_gait_not_the_config():
    """A schedule other than the config's (as the optimiser's chosen durations will be) sets the command times:
    k · P before its own cycle's end, the last one less than a period before it."""
    cfg = parse_config({"gait": {"phases": transfer_schedule()}})
    longer = build_gait(dataclasses.replace(cfg.gait, phases=tuple(
        dataclasses.replace(p, duration_s=p.duration_s + 0.0023 * k) for k, p in enumerate(cfg.gait.phases))))
    t = command_times(longer, 0.02)
    assert longer.cycle_s == pytest.approx(6.0345)
    assert t[0] == 0.0 and t[-1] < longer.cycle_s <= t[-1] + 0.02 and np.diff(t) == pytest.approx(0.02)
    assert t.size == 302


def test_the_pulse_signs_follow_the_calibration():
    """pulse = neutral + direction · µs/rad · (q − horn offset): the neutral pulse at the horn's offset, longer
    pulses for larger angles with direction +1 and shorter with −1, mirrored about the neutral; µs/rad scales it."""
    joint = 3  # knee_2
    motion = _ramp(1.0, joint, 0.5, 1.5)
    base = dict(neutral_pulse_us=(1500.0,) * 6, us_per_rad=(600.0,) * 6, horn_offset_rad=(0, 0, 0, 1.0, 0, 0),
                command_period_s=0.1)
    gait = build_gait(parse_config({"gait": {"phases": [{"swing_leg": leg, "duration_s": 1 / 3} for leg in (1, 2, 3)]}
                                    }).gait)
    ahead = command_table("x", gait, motion, ServoConfig(**base, direction=(1,) * 6))
    mirrored = command_table("x", gait, motion, ServoConfig(**base, direction=(1, 1, 1, -1, 1, 1)))
    q = ahead.q_rad[:, joint]
    assert np.all(np.diff(q) > 0)
    assert np.all(np.diff(ahead.pulse_us[:, joint]) > 0) and np.all(np.diff(mirrored.pulse_us[:, joint]) < 0)
    assert np.all(ahead.pulse_us[:, joint] + mirrored.pulse_us[:, joint] == 3000)
    assert ahead.pulse_us[5, joint] == 1500 and q[5] == pytest.approx(1.0)  # at the horn's offset: neutral
    assert ahead.pulse_us[:, joint] == pytest.approx(1500 + 600 * (q - 1.0), abs=0.5)
    assert np.all(ahead.pulse_us[:, [0, 1, 2, 4, 5]] == 1500)  # the joints at their zero = their horn offset
    doubled = command_table("x", gait, motion, ServoConfig(**{**base, "us_per_rad": (1200.0,) * 6}))
    assert doubled.pulse_us[:, joint] - 1500 == pytest.approx(2 * (ahead.pulse_us[:, joint] - 1500), abs=1.0)


def test_an_uncommandable_baseline_is_bad_input_naming_the_joint_and_the_time(headline):
    """Knee 1 of the baseline swings from −1.68 to −1.32 rad: a horn at −0.9 rad with a ±0.5 rad range
    (±318 µs) cannot reach the start; prepare stops with the field, the joint and the first time out."""
    cfg, gait, motion = headline
    narrow = dataclasses.replace(cfg.servo, pulse_range_us=(1182.0, 1818.0), us_per_rad=(636.0,) * 6,
                                 horn_offset_rad=(1.03, -0.9, -1.02, 1.66, -0.51, 1.02))
    t = command_times(gait, narrow.command_period_s)
    pulses = Calibration.from_config(narrow).pulse_us(motion(t).q[:, BASE_DOF:])
    first = np.flatnonzero(np.rint(pulses[:, 1]) < 1182)[0]
    with pytest.raises(ConfigError) as err:
        check_baseline(narrow, gait, motion)
    assert err.value.field == "servo.pulse_range_us"
    assert f"knee_1 at t = {t[first]:.3f} s" in err.value.reason and "horn_offset_rad[1] = -0.9" in err.value.reason
    with pytest.raises(ConfigError, match="servo.pulse_range_us"):
        prepare(dataclasses.replace(cfg, servo=narrow))


def test_a_motion_out_of_range_writes_no_command_files_and_says_why(tmp_path):
    """write_commands (the path of an optimum) records the joint, the first time and the worst pulse, and writes
    neither file of that gait; the gait that fits is written."""
    cfg = ServoConfig(command_period_s=0.1)
    gait = build_gait(parse_config({}).gait)
    log = _Log()
    entries = write_commands(tmp_path, cfg, {"fits": (gait, _ramp(6.0, 0, -1.0, 1.0)),
                                             "swings": (gait, _ramp(6.0, 2, 0.0, 2.0))}, log)
    assert entries["fits"]["written"] and (tmp_path / "commands_fits.csv").is_file()
    bad = entries["swings"]
    assert not bad["written"] and not list(tmp_path.glob("*swings*"))
    (found,) = bad["out_of_range"]
    crossing = math.pi / 2 / 2.0 * 6.0  # hip_2 passes π/2 (2500 µs) at this time
    assert found["joint"] == "hip_2" and crossing < found["time_s"] <= crossing + 0.1
    assert found["worst_pulse_us"] == round(1500 + 2000 / math.pi * 2.0 * 5.9 / 6.0)
    assert "hip_2" in log.errors[0] and "NOT written" in log.lines[-1]
    assert bad["margin_us"][2] < 0 <= min(entries["fits"]["margin_us"])


def test_the_defaults_hold_every_angle_within_the_urdf_limits():
    """The default horn offsets put the hips' ±90° and the knees' IK branches (0 … ±2.9 rad) inside 500–2500 µs."""
    cfg = parse_config({})
    prep = prepare(cfg)
    cal = Calibration.from_config(cfg.servo)
    branch = np.array(cfg.robot.knee_branch, float)
    lower, upper = prep.robot.q_lower.copy(), prep.robot.q_upper.copy()
    lower[1::2], upper[1::2] = np.minimum(0.0, branch * 2.9), np.maximum(0.0, branch * 2.9)
    for q in (lower, upper):
        assert np.all((cal.pulse_us(q) >= 500 - 1e-9) & (cal.pulse_us(q) <= 2500 + 1e-9))


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler (Debian's gcc) to build the header with")
def test_the_c_header_compiles_and_reads_back_the_csv(headline, tmp_path):
    """gait_<gait>.h compiled by gcc (C99, every warning an error) with a program that prints it: the same rows,
    times and pulses as the CSV, the angles to float precision."""
    cfg, gait, motion = headline
    table = command_table("baseline", gait, motion, cfg.servo)
    cal = Calibration.from_config(cfg.servo)
    (tmp_path / "gait_baseline.h").write_text(header_text(table, cal))
    (tmp_path / "dump.c").write_text("""
#include <stdio.h>
#include "gait_baseline.h"
int main(void) {
    printf("%d %d %lu %s %s\\n", GAIT_BASELINE_SAMPLES, GAIT_BASELINE_JOINTS, GAIT_BASELINE_PERIOD_US,
           GAIT_BASELINE_JOINT_NAMES[0], GAIT_BASELINE_JOINT_NAMES[5]);
    for (int k = 0; k < GAIT_BASELINE_SAMPLES; k++) {
        printf("%.6f", k * GAIT_BASELINE_PERIOD_US * 1e-6);
        for (int j = 0; j < GAIT_BASELINE_JOINTS; j++)
            printf(",%.9e,%u", GAIT_BASELINE_ANGLE_RAD[k][j], (unsigned)GAIT_BASELINE_PULSE_US[k][j]);
        printf("\\n");
    }
    return 0;
}
""")
    exe = tmp_path / "dump"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-o", str(exe),
                    str(tmp_path / "dump.c")], check=True, capture_output=True, text=True)
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines()
    assert lines[0].split() == ["300", "6", "20000", "hip_1", "knee_3"]
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    t, rad, deg, pulse = read_csv(write_csv(tmp_path / "commands_baseline.csv", table))
    assert data[:, 0] == pytest.approx(t, abs=1e-9)
    assert np.all(data[:, 2::2].astype(int) == pulse)
    assert data[:, 1::2] == pytest.approx(rad, rel=1e-7, abs=1e-7)
    assert len(JOINTS) == 6
