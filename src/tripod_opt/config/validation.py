"""The checks that types alone cannot express: `validate` (a whole `Config`: every section's table, then shapes,
sums, parity and the consistency between sections, in a fixed order), `validate_grip`, `validate_servo`, and
the helpers the layers above reuse (`folder_name_problem`, `phase_duration_bounds`)."""

from __future__ import annotations

from typing import Any

from tripod_opt.config.errors import fmt, require
from tripod_opt.config.hardware_sections import GripConfig, ServoConfig
from tripod_opt.config.ipopt_options import validate_ipopt
from tripod_opt.config.rules import GRID_MEMORY, MAX_CONSTRAINT_POINTS, MAX_NAME_BYTES, SECTIONS, check_table
from tripod_opt.config.sections import Config


def folder_name_problem(name: str) -> str | None:
    """Why `name` cannot be a results folder of its own beside others, or None."""
    if not name.strip():
        return "must be a non-empty folder name"
    if name in (".", ".."):
        return f"{name!r} is not a folder of its own"
    if any(c in name for c in "/\\\0"):
        return f"must be a plain folder name (no '/', '\\' or NUL), got {name!r}"
    if name.startswith("."):
        return f"must not start with '.' (hidden names are the staging folders'), got {name!r}"
    if len(name.encode()) > MAX_NAME_BYTES:
        return f"must have at most {MAX_NAME_BYTES} bytes, got {len(name.encode())}"
    return None


def _validate_phases(cfg: Config) -> None:
    g = cfg.gait
    require(len(g.phases) > 0, "gait.phases", "needs at least one phase")
    swung = []
    for k, phase in enumerate(g.phases):
        require(phase.swing_leg in (0, 1, 2, 3), f"gait.phases[{k}].swing_leg",
                 f"must be 0 (transfer) or a leg 1-3, got {phase.swing_leg}")
        where = f"gait.phases[{k}].duration_s"
        if phase.swing_leg == 0:
            require(phase.duration_s >= 0, where, f"a transfer phase needs duration >= 0, got {fmt(phase.duration_s)}")
            continue
        require(phase.duration_s > 0, where, f"a swing phase needs duration > 0, got {fmt(phase.duration_s)}")
        # the swing is what is short: the samples of trajectory_<gait>.npz must resolve its LSPB blends
        require(phase.duration_s >= 4 * cfg.output.dt_s, where,
                 f"a swing of {fmt(phase.duration_s)} s is shorter than 4 output samples of output.dt_s = "
                 f"{fmt(cfg.output.dt_s)} s: lengthen the swing or lower output.dt_s")
        swung.append(phase.swing_leg)
    require(sorted(swung) == [1, 2, 3], "gait.phases",
             f"each leg must swing exactly once per cycle, got swing legs {swung}")


def phase_duration_bounds(cfg: Config) -> list[tuple[float, float]]:
    """[lower, upper] of each phase's duration with free timing, for the phases `motion.gait.build_gait` keeps (a
    zero-length transfer is dropped, its bounds with it)."""
    t = cfg.ocp.timing
    every = [tuple(b) for b in t.phase_bounds_s] or [tuple(t.swing_bounds_s if p.swing_leg else t.transfer_bounds_s)
                                                     for p in cfg.gait.phases]
    return [b for b, p in zip(every, cfg.gait.phases) if p.duration_s > 0 or p.swing_leg]


def _validate_schedule(cfg: Config) -> None:
    """`[ocp.timing]` and `[ocp.footholds]`: bounds in order, one per phase, a cycle the bounds can make."""
    t, f, o = cfg.ocp.timing, cfg.ocp.footholds, cfg.ocp
    for key in ("swing_bounds_s", "transfer_bounds_s", "cycle_bounds_s"):
        bounds = getattr(t, key)
        require(len(bounds) == 2 and bounds[0] <= bounds[1], f"ocp.timing.{key}", f"needs [lower, upper], got "
                 f"{fmt(bounds)}")
    if t.phase_bounds_s:
        require(len(t.phase_bounds_s) == len(cfg.gait.phases), "ocp.timing.phase_bounds_s",
                 f"needs one [lower, upper] per phase of gait.phases ({len(cfg.gait.phases)}), got "
                 f"{len(t.phase_bounds_s)}")
        for k, bounds in enumerate(t.phase_bounds_s):
            require(len(bounds) == 2 and bounds[0] <= bounds[1], f"ocp.timing.phase_bounds_s[{k}]",
                     f"needs [lower, upper], got {fmt(bounds)}")
    require(len(f.box_half_m) == 3 and all(len(b) == 2 for b in f.box_half_m), "ocp.footholds.box_half_m",
             "needs one (x, y) per foot")
    if not (t.free or f.free):
        return
    table = "ocp.timing.free" if t.free else "ocp.footholds.free"
    require(o.trunk.mode == "free", table, 'needs ocp.trunk.mode = "free": on the paper\'s line the trunk\'s speed '
             "is the stride over the configured cycle")
    require(o.route == "lifted", "ocp.route", 'free timing and footholds need the "lifted" route: the reference '
             "route would differentiate 1/T_k through the bridge, and fatrop's stage layout is the trunk's one grid "
             "over the cycle, which free timing splits into one per phase, with durations and feet every stage reads")
    require(not (f.free and o.constraints.grip), "ocp.footholds.free",
             "not with the grip family: its out-of-plane rows multiply the footholds by the feet's normal forces, "
             "which the lifted route's exact Hessian does not cover; fix the footholds or switch grip off")
    if not t.free:
        return
    bounds = phase_duration_bounds(cfg)
    low, high = sum(b[0] for b in bounds), sum(b[1] for b in bounds)
    if t.cycle == "fixed":
        require(low <= cfg.gait.cycle_s <= high, "ocp.timing", f"the phases' bounds make cycles of {fmt(low)} to "
                 f"{fmt(high)} s, not the configured {fmt(cfg.gait.cycle_s)} s (timing.cycle = \"fixed\")")
    else:
        top = t.cycle_bounds_s[1]
        if t.min_speed_m_s > 0:
            top = min(top, cfg.gait.stride_m / t.min_speed_m_s)
        require(max(low, t.cycle_bounds_s[0]) <= min(high, top), "ocp.timing.cycle_bounds_s",
                 f"no cycle between {fmt(t.cycle_bounds_s[0])} and {fmt(top)} s (cycle bounds and min_speed_m_s) "
                 f"fits the phases' bounds, {fmt(low)} to {fmt(high)} s")


def validate(cfg: Config) -> None:
    """Range and consistency checks that types alone cannot express."""
    for cls, section in SECTIONS.items():
        if cls not in (GripConfig, ServoConfig):  # those two have their own entry points (validate_grip, …)
            check_table(_section(cfg, section), section)
    g = cfg.gait
    problem = folder_name_problem(cfg.experiment.name)
    require(problem is None, "experiment.name", problem or "")
    require(len(cfg.experiment.gaits) > 0, "experiment.gaits", "needs at least one gait (allowed: baseline, optimal)")
    require(len(set(cfg.experiment.gaits)) == len(cfg.experiment.gaits), "experiment.gaits",
             f"lists a gait twice: {list(cfg.experiment.gaits)}")
    require(len(cfg.robot.knee_branch) == 3, "robot.knee_branch", "needs one sign per leg (3 values)")
    for k, sign in enumerate(cfg.robot.knee_branch):
        require(sign in (-1, 1), f"robot.knee_branch[{k}]", f"must be +1 or -1, got {sign}")
    require(len(g.trunk_start_m) == 2, "gait.trunk_start_m", "needs (x, y)")
    require(len(g.footholds_m) == 3, "gait.footholds_m", "needs one (x, y) per leg")
    for k, foot in enumerate(g.footholds_m):
        require(len(foot) == 2, f"gait.footholds_m[{k}]", "needs (x, y)")
    _validate_phases(cfg)
    o = cfg.ocp
    require(o.points_per_interval % 2 == 0, "ocp.points_per_interval",
             f"must be an even number, got {o.points_per_interval}")
    phases = sum(1 for p in g.phases if p.duration_s > 0)  # zero-length transfers are dropped
    points = o.nodes_per_phase * o.points_per_interval * phases
    require(points <= MAX_CONSTRAINT_POINTS, "ocp.nodes_per_phase",
             f"{o.nodes_per_phase} nodes × {o.points_per_interval} points per interval × {phases} phases = {points}"
             f" constraint points, more than {MAX_CONSTRAINT_POINTS} ({GRID_MEMORY})")
    require(o.start != "file" or bool(o.start_file), "ocp.start_file", 'needs a trajectory file for start = "file"')
    require(o.start != "coarse" or o.coarse_nodes_per_phase < o.nodes_per_phase, "ocp.coarse_nodes_per_phase",
             f"must be fewer than ocp.nodes_per_phase ({o.nodes_per_phase}) for start = \"coarse\", got "
             f"{o.coarse_nodes_per_phase}")
    require(o.route != "fatrop" or o.hessian == "exact", "ocp.hessian",
             f"the fatrop route needs the exact Hessian, got {o.hessian!r}")
    for key in ("x_bounds_m", "y_offset_bounds_m", "yaw_bounds_rad"):
        bounds = getattr(o.trunk, key)
        require(len(bounds) == 2 and bounds[0] <= bounds[1], f"ocp.trunk.{key}",
                 f"needs [lower, upper], got {fmt(bounds)}")
    w = o.weights
    require(w.tau_sq + w.peak_tau + w.energy + w.mean_tau_sq > 0, "ocp.weights",
             "at least one of tau_sq, peak_tau, energy, mean_tau_sq must be > 0")
    _validate_schedule(cfg)
    validate_ipopt(o.ipopt)
    validate_grip(cfg.grip)
    validate_servo(cfg.servo)
    e = cfg.execution
    require(e.command_period_s == 0 or e.command_period_s >= e.dt_s, "execution.command_period_s",
             f"must be 0 or at least execution.dt_s = {fmt(e.dt_s)} s, got {fmt(e.command_period_s)}")
    require(cfg.robustness.samples == 0 or e.mode != "off", "robustness.samples",
             f"{cfg.robustness.samples} samples need an execution: set execution.mode to \"position\" or \"torque\"")


def _section(cfg: Config, dotted: str) -> Any:
    obj = cfg
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def validate_grip(cfg: GripConfig, section: str = "grip") -> None:
    """Range checks of a `[grip]` table; raises ConfigError with the dotted field name."""
    check_table(cfg, section)
    require(len(cfg.half_sizes_m) == 2, f"{section}.half_sizes_m", f"needs (X, Y), got {fmt(cfg.half_sizes_m)}")
    require(cfg.polygon_facets % 4 == 0, f"{section}.polygon_facets",
             f"must be a multiple of 4 (>= 4), got {cfg.polygon_facets}")


def validate_servo(cfg: ServoConfig) -> None:
    """Range checks of a `[servo]` table; raises ConfigError with the dotted field name."""
    check_table(cfg, "servo")
    for key in ("neutral_pulse_us", "us_per_rad", "direction", "horn_offset_rad"):
        value = getattr(cfg, key)
        require(len(value) == 6, f"servo.{key}", f"needs one value per joint (6), got {fmt(value)}")
    for k, sign in enumerate(cfg.direction):
        require(sign in (-1, 1), f"servo.direction[{k}]", f"must be +1 or -1, got {sign}")
    low, high = (cfg.pulse_range_us + (0.0, 0.0))[:2]
    require(len(cfg.pulse_range_us) == 2 and low < high, "servo.pulse_range_us",
             f"needs [lower, upper] with lower < upper, got {fmt(cfg.pulse_range_us)}")
    for k, pulse in enumerate(cfg.neutral_pulse_us):
        require(low <= pulse <= high, f"servo.neutral_pulse_us[{k}]",
                 f"{fmt(pulse)} µs is outside pulse_range_us {fmt(cfg.pulse_range_us)}")
