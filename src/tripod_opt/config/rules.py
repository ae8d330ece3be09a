"""The ranges and words the checks enforce and docs/configuration.md shows: `Bound`, the tables `BOUNDS`,
`CHOICES` and `RULES` (the rules `validation` checks in code of its own), `SECTIONS` (each section's dataclass
and its dotted table name) and `check_table`, which applies `BOUNDS` and `CHOICES` to one section."""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass
from typing import Any

from tripod_opt.config.errors import fmt, require
from tripod_opt.config.execution_sections import ExecutionConfig, RobustnessConfig
from tripod_opt.config.hardware_sections import PAD_SHAPES, GripConfig, ServoConfig
from tripod_opt.config.ocp_sections import (
    FootholdsConfig,
    OcpConfig,
    TimingConfig,
    TrunkConfig,
    WeightsConfig,
)
from tripod_opt.config.sections import (
    BaselineConfig,
    Config,
    ExperimentConfig,
    GaitConfig,
    OutputConfig,
    PhaseConfig,
    ReachConfig,
    RobotConfig,
    StabilityConfig,
)


@dataclass(frozen=True)
class Bound:
    """The interval a number (or every number of an array) must lie in; None is unbounded on that side."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False  # low itself excluded
    high_open: bool = False
    reason: str = ""  # why the bound is there, when it is not plain physics (the messages and the reference say it)

    def holds(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return self.high is None or (value < self.high if self.high_open else value <= self.high)

    def text(self) -> str:
        """"> 0", ">= 2 and <= 200", … (the reference's and the messages' wording)."""
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {fmt(self.low)}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {fmt(self.high)}")
        return " and ".join(parts)


POSITIVE, NON_NEGATIVE = Bound(0.0, low_open=True), Bound(0.0)

# The largest grids whose build fits in about 2 GB (OcpConfig.nodes_per_phase): 0.45 MB per constraint point.
MAX_NODES_PER_PHASE = 200
MAX_POINTS_PER_INTERVAL = 16
MAX_CONSTRAINT_POINTS = 4800  # 200 nodes × 4 points × 6 phases (the headline's transfer schedule)
GRID_MEMORY = "the build takes about 0.45 MB per constraint point"
MAX_NAME_BYTES = 200  # staging names add a dot, a suffix and a pid to it; a file name may have 255 bytes

BOUNDS: dict[type, dict[str, Bound]] = {
    RobotConfig: {"armature_kgm2": NON_NEGATIVE},
    GaitConfig: {"stride_m": POSITIVE},
    BaselineConfig: {"blend_fraction": Bound(0.0, 0.5, low_open=True)},
    StabilityConfig: {"zmp_margin_m": NON_NEGATIVE},
    ReachConfig: {"epsilon_m": NON_NEGATIVE},
    OutputConfig: {"dt_s": POSITIVE, "simulation_dt_s": POSITIVE},
    OcpConfig: {"nodes_per_phase": Bound(2, MAX_NODES_PER_PHASE, reason=GRID_MEMORY),
                "points_per_interval": Bound(2, MAX_POINTS_PER_INTERVAL, reason=GRID_MEMORY),
                "coarse_nodes_per_phase": Bound(2, MAX_NODES_PER_PHASE, reason=GRID_MEMORY),
                "starts": Bound(1), "zmp_buffer_m": NON_NEGATIVE, "limit_resolves": Bound(0, 10),
                "reach_buffer_m": NON_NEGATIVE,
                "limit_buffer_rad": NON_NEGATIVE, "stall_iterations": Bound(0),
                "divergence_factor": Bound(0.0), "elastic_max_iter": Bound(1)},
    WeightsConfig: {name: NON_NEGATIVE for name in ("tau_sq", "peak_tau", "energy", "acc_reg", "mean_tau_sq",
                                                   "slowness")},
    TimingConfig: {"swing_bounds_s": POSITIVE, "transfer_bounds_s": Bound(0.01, reason="a phase of length 0 has no "
                   "time to scale"), "phase_bounds_s": Bound(0.01, reason="a phase of length 0 has no time to scale"),
                   "cycle_bounds_s": POSITIVE, "min_speed_m_s": NON_NEGATIVE},
    FootholdsConfig: {"box_half_m": Bound(0.0, 0.03, reason="a box wider than ±30 mm could turn a support line "
                      "through the vertical, which the ZMP rows' orientation assumes it does not")},
    GripConfig: {"radius_m": NON_NEGATIVE, "half_sizes_m": NON_NEGATIVE, "adhesion_N": NON_NEGATIVE,
                 "friction_mu": POSITIVE, "polygon_facets": Bound(4), "ocp_buffer_N": NON_NEGATIVE},
    ServoConfig: {**{name: NON_NEGATIVE for name in ("stall_torque_Nm", "no_load_speed_rad_s", "rated_torque_Nm")},
                  "command_period_s": Bound(0.0, 1.0, low_open=True, reason="a servo frame, not a phase"),
                  "neutral_pulse_us": POSITIVE, "us_per_rad": POSITIVE, "pulse_range_us": NON_NEGATIVE,
                  "horn_offset_rad": Bound(-math.pi, math.pi)},
    ExecutionConfig: {"dt_s": Bound(0.0, 0.01, low_open=True, reason="RK4 on the servo loop's fast pole"),
                      "armature_kgm2": NON_NEGATIVE,
                      "command_period_s": NON_NEGATIVE, "proportional_band_rad": POSITIVE,
                      "dead_band_rad": NON_NEGATIVE, "backlash_rad": NON_NEGATIVE,
                      **{key: POSITIVE for key in ("lqr_angle_tolerance_rad", "lqr_rate_tolerance_rad_s",
                                                   "lqr_torque_tolerance_Nm", "max_saturation_s")}},
    RobustnessConfig: {"samples": Bound(0, 100000), "seed": Bound(0), "mass_pct": Bound(0.0, 50.0),
                       "servo_gain_pct": Bound(0.0, 90.0),
                       **{key: NON_NEGATIVE for key in ("com_offset_m", "link_length_m", "foothold_m",
                                                        "command_delay_s", "angle_noise_rad")},
                       "workers": Bound(1, 64)},
}

CHOICES: dict[type, dict[str, tuple[str, ...]]] = {
    ExperimentConfig: {"gaits": ("baseline", "optimal")},
    BaselineConfig: {"schedule": ("paper", "experiment")},
    OcpConfig: {"scheme": ("hermite_simpson", "linear_acceleration"), "start": ("baseline", "coarse", "file"),
                "hessian": ("exact", "limited-memory"), "route": ("lifted", "reference", "fatrop"),
                "limit_rows": ("all", "screened")},
    TrunkConfig: {"mode": ("paper", "free")},
    TimingConfig: {"cycle": ("fixed", "free")},
    GripConfig: {"pad_shape": PAD_SHAPES},
    ExecutionConfig: {"mode": ("off", "position", "torque"), "loop": ("pd", "p")},
}

# The rules `validate` checks in code of its own (shapes, sums, parity), as docs/configuration.md states them.
RULES: dict[type, dict[str, str]] = {
    ExperimentConfig: {"name": "a plain folder name", "gaits": "at least one, none twice"},
    RobotConfig: {"knee_branch": "3 values, each 1 or -1", "urdf": "an existing file"},
    GaitConfig: {"trunk_start_m": "(x, y)", "footholds_m": "3 × (x, y), reachable",
                 "phases": "each leg swings exactly once"},
    PhaseConfig: {"swing_leg": "0, 1, 2, 3",
                  "duration_s": "> 0 for a swing (and >= 4 output.dt_s), >= 0 for a transfer"},
    OcpConfig: {"nodes_per_phase": f"× points_per_interval × phases <= {MAX_CONSTRAINT_POINTS}",
                "points_per_interval": "even", "ipopt": "what IPOPT accepts",
                "coarse_nodes_per_phase": "< nodes_per_phase with start coarse",
                "start_file": "an existing file with start file",
                "hessian": "exact with route fatrop"},
    TrunkConfig: {key: "lower <= upper" for key in ("x_bounds_m", "y_offset_bounds_m", "yaw_bounds_rad")},
    WeightsConfig: {key: "tau_sq + peak_tau + energy + mean_tau_sq > 0"
                    for key in ("tau_sq", "peak_tau", "energy", "mean_tau_sq")},
    TimingConfig: {"swing_bounds_s": "lower <= upper", "transfer_bounds_s": "lower <= upper",
                   "phase_bounds_s": "one [lower, upper] per phase, containing none of another's",
                   "cycle_bounds_s": "lower <= upper, around reachable sums", "free": "with trunk free"},
    FootholdsConfig: {"box_half_m": "3 × (x, y)", "free": "with trunk free, not with grip"},
    GripConfig: {"half_sizes_m": "(X, Y)", "polygon_facets": "a multiple of 4"},
    ServoConfig: {**{key: "6 values" for key in ("neutral_pulse_us", "us_per_rad", "horn_offset_rad")},
                  "direction": "6 values, each 1 or -1", "pulse_range_us": "lower < upper, neutral_pulse_us inside"},
    ExecutionConfig: {"urdf": "an existing file, reachable footholds", "command_period_s": "0 or >= dt_s"},
    RobustnessConfig: {"samples": "> 0 needs execution.mode on"},
}

SECTIONS: dict[type, str] = {}  # dataclass → its dotted table name, e.g. TrunkConfig → "ocp.trunk"


def _collect_sections(cls: type, prefix: str) -> None:
    for f in dataclasses.fields(cls):
        tp = typing.get_type_hints(cls)[f.name]
        if dataclasses.is_dataclass(tp):
            SECTIONS[tp] = f"{prefix}{f.name}"
            _collect_sections(tp, f"{prefix}{f.name}.")


_collect_sections(Config, "")


def _flat(value: Any) -> tuple:
    """The numbers of a value, a tuple or a tuple of tuples."""
    if not isinstance(value, tuple):
        return (value,)
    return tuple(v for item in value for v in _flat(item))


def check_table(obj: Any, section: str) -> None:
    """The `BOUNDS` and `CHOICES` of one section's dataclass; raises ConfigError naming `section.key`."""
    for name, bound in BOUNDS.get(type(obj), {}).items():
        value = getattr(obj, name)
        values = _flat(value)
        require(all(math.isfinite(v) and bound.holds(v) for v in values), f"{section}.{name}",
                 f"must be {bound.text()}, got {fmt(value)}" + (f" ({bound.reason})" if bound.reason else ""))
    for name, words in CHOICES.get(type(obj), {}).items():
        value = getattr(obj, name)
        for k, word in enumerate(value if isinstance(value, tuple) else (value,)):
            where = f"{section}.{name}[{k}]" if isinstance(value, tuple) else f"{section}.{name}"
            require(word in words, where, f"unknown value {word!r} (allowed: {', '.join(words)})")
