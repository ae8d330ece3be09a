"""Servo commands of a gait: `commands_<gait>.csv` and the same table as a C header `gait_<gait>.h`.

The plan is sampled every `[servo] command_period_s` (20 ms: the 50 Hz frame of hobby servos) at
t_k = k·P, k = 0 … n − 1, the times of the cycle before its end (t_n = T would repeat row 0: the gait is
periodic in its joint angles). The samples come from the run's motion itself, as its transcription
defines it between the nodes (`GaitOcp.trajectory` for an optimum, `baseline_trajectory` for the
paper's gait), and the times from the run's own `Gait`, so a schedule the optimiser chose is the one
commanded.

Each joint's pulse follows its calibration (`[servo]`, docs/configuration.md):

    pulse_us = neutral_pulse_us + direction · us_per_rad · (q − horn_offset_rad)

rounded to whole microseconds, what a servo driver takes (Arduino's `Servo.writeMicroseconds`). A pulse
outside `pulse_range_us` cannot be sent: it is an error naming the joint and the time. When it can be
known before any solve it is bad input (exit status 2): `check_baseline` runs on the baseline, whose
motion the config alone fixes. An optimum's angles are only known after its solve: a command out of
range is then a configured limit the optimum breaks (exit status 4), the optimum's command files are not
written and summary.json says which joint, when and by how much (`gaits.optimal.commands`).

The header holds `const` arrays (in program memory on AVR, where RAM is 2 KB) with the gait's name in
every identifier, so that a sketch can include several. The files are written into the run's staging
folder (`results.staged_folder`), which appears whole or not at all.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tripod_opt.config.errors import ConfigError
from tripod_opt.config.hardware_sections import ServoConfig
from tripod_opt.model.robot import BASE_DOF
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory

JOINTS = ("hip_1", "knee_1", "hip_2", "knee_2", "hip_3", "knee_3")  # docs/model.md: the order of τ and limits
Motion = Callable[[np.ndarray], Trajectory]
CSV_COLUMNS = ("t_s", *(f"{j}_{unit}" for j in JOINTS for unit in ("rad", "deg", "us")))


@dataclass(frozen=True)
class Calibration:
    """Each joint's servo: arrays of six in the joint order of `JOINTS`."""

    neutral_us: np.ndarray
    us_per_rad: np.ndarray
    direction: np.ndarray
    horn_offset_rad: np.ndarray
    pulse_min_us: float
    pulse_max_us: float

    @classmethod
    def from_config(cls, cfg: ServoConfig) -> Calibration:
        return cls(np.array(cfg.neutral_pulse_us, float), np.array(cfg.us_per_rad, float),
                   np.array(cfg.direction, float), np.array(cfg.horn_offset_rad, float), *cfg.pulse_range_us)

    def pulse_us(self, q_rad: np.ndarray) -> np.ndarray:
        """Exact (unrounded) pulses of joint angles (…, 6)."""
        return self.neutral_us + self.direction * self.us_per_rad * (np.asarray(q_rad) - self.horn_offset_rad)

    def angle_rad(self, pulse_us: np.ndarray) -> np.ndarray:
        """The joint angles the pulses (…, 6) command: the inverse of `pulse_us`."""
        turned = (np.asarray(pulse_us, float) - self.neutral_us) / (self.direction * self.us_per_rad)
        return self.horn_offset_rad + turned

    def describe(self, joint: int) -> str:
        return (f"neutral_pulse_us[{joint}] = {self.neutral_us[joint]:g}, us_per_rad[{joint}] = "
                f"{self.us_per_rad[joint]:g}, direction[{joint}] = {self.direction[joint]:+g}, "
                f"horn_offset_rad[{joint}] = {self.horn_offset_rad[joint]:g}")


@dataclass(frozen=True)
class CommandTable:
    """The commands of one gait cycle: n samples, six joints."""

    gait: str
    period_s: float
    cycle_s: float
    t_s: np.ndarray  # (n,)
    q_rad: np.ndarray  # (n, 6) the plan's joint angles at t_s
    pulse_us: np.ndarray  # (n, 6) int, rounded


@dataclass(frozen=True)
class OutOfRange:
    """A command the servo cannot take: the first sample out of range of one joint, and the worst."""

    joint: int
    time_s: float
    angle_rad: float
    pulse_us: int
    worst_pulse_us: int
    samples: int  # how many samples of this joint are out of range

    def text(self, cal: Calibration, gait: str) -> str:
        return (f"{gait} gait: {JOINTS[self.joint]} at t = {self.time_s:.3f} s is at {self.angle_rad:.4f} rad "
                f"({math.degrees(self.angle_rad):.1f}°), which needs {self.pulse_us} µs (worst {self.worst_pulse_us}"
                f" µs, {self.samples} samples out) with its calibration ({cal.describe(self.joint)}): outside "
                f"pulse_range_us [{cal.pulse_min_us:g}, {cal.pulse_max_us:g}]; move the horn (horn_offset_rad) or "
                f"widen the range")


def command_times(gait: Gait, period_s: float) -> np.ndarray:
    """t_k = k·P before the cycle's end (a time within 1 ns of the end is the next cycle's t = 0)."""
    n = int(math.ceil(gait.cycle_s / period_s - 1e-9))
    return np.arange(max(n, 1)) * period_s


def command_table(name: str, gait: Gait, motion: Motion, cfg: ServoConfig) -> CommandTable:
    """Sample `motion` at the command times of `gait` and convert to pulses."""
    t = command_times(gait, cfg.command_period_s)
    q = motion(t).q[:, BASE_DOF:]
    pulses = np.rint(Calibration.from_config(cfg).pulse_us(q)).astype(int)
    return CommandTable(name, cfg.command_period_s, gait.cycle_s, t, q, pulses)


def out_of_range(table: CommandTable, cal: Calibration) -> list[OutOfRange]:
    """Per joint with a pulse outside the range: its first such sample and the worst pulse."""
    bad = (table.pulse_us < cal.pulse_min_us) | (table.pulse_us > cal.pulse_max_us)
    found = []
    for j in np.flatnonzero(bad.any(axis=0)):
        rows = np.flatnonzero(bad[:, j])
        excess = np.maximum(cal.pulse_min_us - table.pulse_us[rows, j], table.pulse_us[rows, j] - cal.pulse_max_us)
        k = rows[0]
        found.append(OutOfRange(int(j), float(table.t_s[k]), float(table.q_rad[k, j]), int(table.pulse_us[k, j]),
                                int(table.pulse_us[rows[np.argmax(excess)], j]), int(rows.size)))
    return found


def check_baseline(cfg: ServoConfig, gait: Gait, motion: Motion) -> None:
    """Raise ConfigError (`servo.pulse_range_us`) when the calibration cannot command the baseline: its
    motion follows from the config alone, so this is bad input, found before any solve."""
    cal = Calibration.from_config(cfg)
    found = out_of_range(command_table("baseline", gait, motion, cfg), cal)
    if found:
        raise ConfigError("servo.pulse_range_us", found[0].text(cal, "baseline"))


def write_csv(path: Path, table: CommandTable) -> Path:
    """`commands_<gait>.csv`: t, then per joint its angle in rad and degrees and its pulse in µs."""
    lines = [",".join(CSV_COLUMNS)]
    for t, q, pulse in zip(table.t_s, table.q_rad, table.pulse_us):
        cells = [f"{t:.6f}"] + [f"{v:.9f},{math.degrees(v):.6f},{p:d}" for v, p in zip(q, pulse)]
        lines.append(",".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def read_csv(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t (n,), angles in rad, in degrees and pulses (n, 6) of a commands file."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 0], data[:, 1::3], data[:, 2::3], data[:, 3::3].astype(int)


def header_text(table: CommandTable, cal: Calibration) -> str:
    """`gait_<gait>.h`: the table as const arrays, named after the gait."""
    tag = "".join(c if c.isalnum() else "_" for c in table.gait).upper()
    rows_us = ",\n".join("  {" + ", ".join(f"{p:d}" for p in row) + "}" for row in table.pulse_us)
    rows_rad = ",\n".join("  {" + ", ".join(f"{v:.9e}f" for v in row) + "}" for row in table.q_rad)
    calibration = "\n".join(f" *   {JOINTS[j]}: {cal.describe(j)}" for j in range(len(JOINTS)))
    return f"""/* gait_{table.gait}.h: servo commands of one cycle of the {table.gait} gait, written by tripod_opt.
 *
 * Row k is the command at t = k * GAIT_{tag}_PERIOD_US microseconds from the start of the cycle; after
 * the last row the cycle starts again at row 0 (the gait is periodic in its joint angles). The cycle
 * lasts {table.cycle_s:.6f} s; the {len(table.t_s)} rows take {len(table.t_s) * table.period_s:.6f} s.
 * Joints (columns): {", ".join(JOINTS)}.
 * Pulses in microseconds, for this calibration (pulse = neutral + direction * us_per_rad * (q - horn_offset)):
{calibration}
 *   pulse range [{cal.pulse_min_us:g}, {cal.pulse_max_us:g}] us
 * On AVR the arrays are in program memory: read them with pgm_read_word / pgm_read_float.
 */
#ifndef TRIPOD_GAIT_{tag}_H
#define TRIPOD_GAIT_{tag}_H

#include <stdint.h>
#ifdef __AVR__
#include <avr/pgmspace.h>
#define GAIT_{tag}_STORAGE PROGMEM
#else
#define GAIT_{tag}_STORAGE
#endif

#define GAIT_{tag}_JOINTS {len(JOINTS)}
#define GAIT_{tag}_SAMPLES {len(table.t_s)}
#define GAIT_{tag}_PERIOD_US {round(table.period_s * 1e6)}UL
#define GAIT_{tag}_CYCLE_S {table.cycle_s:.6f}

static const char *const GAIT_{tag}_JOINT_NAMES[GAIT_{tag}_JOINTS] = {{{", ".join(f'"{j}"' for j in JOINTS)}}};

/* the servo pulses [us] */
static const uint16_t GAIT_{tag}_PULSE_US[GAIT_{tag}_SAMPLES][GAIT_{tag}_JOINTS] GAIT_{tag}_STORAGE = {{
{rows_us}
}};

/* the planned joint angles [rad] the pulses command (before rounding to whole microseconds) */
static const float GAIT_{tag}_ANGLE_RAD[GAIT_{tag}_SAMPLES][GAIT_{tag}_JOINTS] GAIT_{tag}_STORAGE = {{
{rows_rad}
}};

#endif /* TRIPOD_GAIT_{tag}_H */
"""


def commands_entry(table: CommandTable, cal: Calibration, found: list[OutOfRange], written: bool) -> dict:
    """The `commands` entry of a gait in summary.json."""
    low = table.pulse_us.min(axis=0) - cal.pulse_min_us
    high = cal.pulse_max_us - table.pulse_us.max(axis=0)
    entry = {"written": written, "period_s": table.period_s, "samples": int(table.t_s.size),
             "pulse_min_us": table.pulse_us.min(axis=0).tolist(), "pulse_max_us": table.pulse_us.max(axis=0).tolist(),
             "pulse_range_us": [cal.pulse_min_us, cal.pulse_max_us],
             "margin_us": np.minimum(low, high).tolist(),  # per joint: distance to the nearer end of the range
             "out_of_range": [{"joint": JOINTS[f.joint], "time_s": f.time_s, "angle_rad": f.angle_rad,
                               "pulse_us": f.pulse_us, "worst_pulse_us": f.worst_pulse_us, "samples": f.samples,
                               "text": f.text(cal, table.gait)} for f in found]}
    if written:
        entry["files"] = [f"commands_{table.gait}.csv", f"gait_{table.gait}.h"]
    return entry


def write_commands(out: Path, cfg: ServoConfig, plans: dict[str, tuple[Gait, Motion]], log) -> dict[str, dict]:
    """The command files of every gait whose commands are all in range, and the summary entry of each."""
    cal = Calibration.from_config(cfg)
    entries = {}
    for name, (gait, motion) in plans.items():
        table = command_table(name, gait, motion, cfg)
        found = out_of_range(table, cal)
        for problem in found:
            log.error(f"servo commands not written: {problem.text(cal, name)}")
        if not found:
            write_csv(out / f"commands_{name}.csv", table)
            (out / f"gait_{name}.h").write_text(header_text(table, cal))
        entries[name] = commands_entry(table, cal, found, written=not found)
    log(f"servo commands every {cfg.command_period_s * 1e3:g} ms: " + ", ".join(
        f"{name} {'written' if e['written'] else 'NOT written (out of range)'}" for name, e in entries.items()))
    return entries
