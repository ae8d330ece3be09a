"""Experiment configuration: TOML → frozen dataclasses, validated before any work.

Every section is a frozen dataclass whose defaults are the paper's study
(docs/model.md). Unknown keys, wrong types and out-of-range values raise
`ConfigError` with the dotted name of the field and the reason, so the CLI can
stop with one line before anything is computed or written.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """Bad experiment input: `field` is the dotted key, the message says why."""

    def __init__(self, field_name: str, reason: str):
        super().__init__(f"{field_name}: {reason}")
        self.field = field_name
        self.reason = reason


@dataclass(frozen=True)
class PhaseConfig:
    swing_leg: int  # 1–3, or 0 for a transfer phase (all three feet on the wall)
    duration_s: float


PAPER_PHASES = (PhaseConfig(1, 2.0), PhaseConfig(2, 2.0), PhaseConfig(3, 2.0))


@dataclass(frozen=True)
class ExperimentConfig:
    name: str = "experiment"
    gaits: tuple[str, ...] = ("baseline",)  # which gaits to produce: "baseline", "optimal"


@dataclass(frozen=True)
class RobotConfig:
    urdf: str = ""  # empty: the package's robot/tripod.urdf; relative paths are relative to the config file
    knee_branch: tuple[int, ...] = (-1, 1, 1)  # sign of the knee angle per leg (paper eq. 2 branch)
    armature_kgm2: float = 0.0  # reflected rotor inertia added to each joint's diagonal of M (0: the paper's model)


@dataclass(frozen=True)
class GaitConfig:
    stride_m: float = 0.03  # Δy per cycle
    trunk_start_m: tuple[float, ...] = (0.0, 0.0)
    footholds_m: tuple[tuple[float, ...], ...] = ((0.09, 0.05), (-0.09, 0.05), (0.01, -0.11))
    phases: tuple[PhaseConfig, ...] = PAPER_PHASES

    @property
    def cycle_s(self) -> float:
        return sum(p.duration_s for p in self.phases)


@dataclass(frozen=True)
class BaselineConfig:
    blend_fraction: float = 0.25  # LSPB blend time as a fraction of the swing phase
    schedule: str = "paper"  # "paper": three swing phases of T/3 (Table 2); "experiment": the gait.phases


@dataclass(frozen=True)
class StabilityConfig:
    zmp_margin_m: float = 0.0  # required distance of the ZMP from both ends of the support line


@dataclass(frozen=True)
class ReachConfig:
    epsilon_m: float = 0.002  # keep |foot − hip| this far inside the annulus |L1 − L2| … L1 + L2


@dataclass(frozen=True)
class OutputConfig:
    dt_s: float = 0.01  # sampling step of trajectory_<gait>.npz and the figures
    animation: bool = True  # write the GIF of one cycle
    simulate: bool = True  # forward-simulate the optimal torques (open loop and restarted every 0.1 s)
    simulation_dt_s: float = 1e-3  # RK4 step of that simulation


@dataclass(frozen=True)
class TrunkConfig:
    mode: str = "paper"  # "paper": straight line x = x0 at constant speed, no yaw; "free": optimised
    x_bounds_m: tuple[float, ...] = (-0.03, 0.03)  # trunk x, absolute
    y_offset_bounds_m: tuple[float, ...] = (-0.02, 0.02)  # trunk y minus the paper's line y0 + Δy t / T
    yaw_bounds_rad: tuple[float, ...] = (-0.6, 0.6)


@dataclass(frozen=True)
class ConstraintsConfig:
    dynamics: bool = True  # unactuated base rows balanced by contact forces
    stance: bool = True  # stance feet on their footholds
    swing: bool = True  # swing foot from the old to the new foothold, at rest at both ends
    zmp: bool = True  # ZMP in the support line with the margin, swing phases
    reach: bool = True  # annulus with ε
    joint_limits: bool = True  # position limits from the URDF
    velocity_limits: bool = True
    torque_limits: bool = True
    periodic: bool = True  # end = start shifted by Δy
    trunk_bounds: bool = True  # trunk pose bounds between the nodes (at the nodes they are simple bounds)
    grip: bool = False  # feet stay on the wall with the [grip] pad, adhesion and μ (docs/grip.md)


@dataclass(frozen=True)
class WeightsConfig:
    tau_sq: float = 1.0  # ∫ Σ τ² dt        [N² m² s]
    peak_tau: float = 0.0  # max |τ| (epigraph) [N m]
    energy: float = 0.0  # ∫ Σ |τ q̇| dt (smoothed) [J]
    acc_reg: float = 1e-6  # ε ∫ Σ a² dt, removes the acceleration checkerboard (docs/model.md)


@dataclass(frozen=True)
class OcpConfig:
    nodes_per_phase: int = 20
    scheme: str = "hermite_simpson"  # or "linear_acceleration" (see transcription.py)
    points_per_interval: int = 4  # uniform constraint points per interval (even: Simpson quadrature)
    start: str = "baseline"  # warm start
    starts: int = 1  # best of K starts: the baseline, then coarse-to-fine and perturbed ones (ocp/multistart.py)
    zmp_buffer_m: float = 1e-4  # added to the ZMP margin at the constraint points so it holds between them
    limit_buffer_rad: float = 1e-3  # joint position limits tightened by this at the points, for the same reason
    hessian: str = "exact"  # "exact" (Pinocchio's second derivatives) or "limited-memory" (IPOPT's L-BFGS)
    route: str = "lifted"  # "lifted": derivatives assembled point by point (ocp/lifted.py); "reference": CasADi
    # differentiates the whole MX graph through the bridge's callbacks (the original route, slow, for comparison);
    # "fatrop": the lifted NLP re-ordered stage by stage, solved by fatrop (ocp/stagewise.py)
    trunk: TrunkConfig = field(default_factory=TrunkConfig)
    constraints: ConstraintsConfig = field(default_factory=ConstraintsConfig)
    weights: WeightsConfig = field(default_factory=WeightsConfig)
    ipopt: dict[str, Any] = field(default_factory=dict)  # passed to IPOPT as is (over our defaults)


PAD_SHAPES = ("circle", "rectangle")


@dataclass(frozen=True)
class GripConfig:
    """The foot model `[grip]`: pad, adhesion and friction, the same at every foot. SI units."""

    pad_shape: str = "circle"
    """Pad shape: "circle" (uses `radius_m`) or "rectangle" (uses `half_sizes_m`)."""
    radius_m: float = 0.01
    """Radius R of a circular pad [m]. 0 is a point foot (no pad moment). Default: a Ø 20 mm suction cup."""
    half_sizes_m: tuple[float, ...] = (0.01, 0.01)
    """Half-sizes (X, Y) [m] of a rectangular pad along the wall's x (horizontal) and y (vertical) axes."""
    adhesion_N: float = 5.0
    """Adhesion F_adh [N]: the pull a foot can hold. Default: a Ø 20 mm suction cup at a 16 kPa pressure
    difference, π (0.01 m)² × 16 kPa ≈ 5.0 N (a small on-board pump; bench cups reach 60 kPa)."""
    friction_mu: float = 0.5
    """Coulomb friction coefficient μ of the pad on the wall [–] (rubber on painted or glazed walls: 0.5–0.8)."""
    polygon_facets: int = 16
    """Facets n of the inscribed polygons replacing the friction disc and a circular pad (conservative by at
    most the factor cos(π/n)); a multiple of 4 puts facet normals on ±x and ±y."""
    ocp_buffer_N: float = 1e-3
    """The OCP's grip family asks this much less than F_adh at its constraint points [N], so that the grip
    holds between them too (as `ocp.zmp_buffer_m` does for the ZMP); the verification checks F_adh itself."""

    @property
    def pad_size_m(self) -> float:
        """Largest extent of the pad from its centre [m]; 0 for a point foot."""
        return self.radius_m if self.pad_shape == "circle" else math.hypot(*self.half_sizes_m)

    def point_feet(self) -> GripConfig:
        """The same adhesion and friction on point feet (a pad of size zero)."""
        return dataclasses.replace(self, pad_shape="circle", radius_m=0.0)

    def describe_pad(self) -> str:
        """Human-readable pad, e.g. "circular pad R = 10 mm" (figures and report.md)."""
        if self.pad_size_m == 0.0:
            return "point feet"
        if self.pad_shape == "circle":
            return f"circular pad R = {self.radius_m * 1e3:g} mm"
        x, y = self.half_sizes_m
        return f"rectangular pad {2 * x * 1e3:g} × {2 * y * 1e3:g} mm"


@dataclass(frozen=True)
class ServoConfig:
    """The actuator `[servo]` every joint is sized against: a DC servo's linear torque–speed line. SI units.

    Zero for the stall torque or the no-load speed means "the URDF's limit" (effort, velocity): the
    package's URDF carries an SG90-class micro servo's datasheet values, the labelled default example.
    """

    name: str = "URDF limits (SG90-class micro servo)"
    """Label of the spec in summary.json and the figure."""
    stall_torque_Nm: float = 0.0
    """Torque at zero speed [N m]; the line falls to zero at the no-load speed. 0: the URDF's effort limit."""
    no_load_speed_rad_s: float = 0.0
    """Speed at zero torque [rad/s]. 0: the URDF's velocity limit."""
    rated_torque_Nm: float = 0.0
    """Continuous (thermal) torque the RMS torque must stay under [N m]; 0: not checked."""


@dataclass(frozen=True)
class Config:
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)
    stability: StabilityConfig = field(default_factory=StabilityConfig)
    reach: ReachConfig = field(default_factory=ReachConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    ocp: OcpConfig = field(default_factory=OcpConfig)
    grip: GripConfig = field(default_factory=GripConfig)
    servo: ServoConfig = field(default_factory=ServoConfig)
    source: str = ""  # path of the TOML file, set by load_config

    def urdf_path(self) -> Path | None:
        if not self.robot.urdf:
            return None
        path = Path(self.robot.urdf)
        if not path.is_absolute() and self.source:
            path = Path(self.source).parent / path
        return path


# --- generic TOML → dataclass conversion -------------------------------------------------


def _convert(tp: Any, value: Any, name: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(name, f"expected a table, got {type(value).__name__}")
        return _build(tp, value, name)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(name, f"expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ConfigError(name, f"must be finite, got {value!r}")
        return float(value)
    if tp in (int, str, bool):
        if type(value) is not tp:
            raise ConfigError(name, f"expected {tp.__name__}, got {type(value).__name__} {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(name, f"expected an array, got {type(value).__name__} {value!r}")
        (item_tp, _ellipsis) = typing.get_args(tp)
        return tuple(_convert(item_tp, item, f"{name}[{k}]") for k, item in enumerate(value))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(name, f"expected a table, got {type(value).__name__}")
        return dict(value)
    raise TypeError(f"config: unsupported field type {tp!r} for {name}")  # a bug in this module


def _build(cls: type, table: dict, prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.name != "source"}
    for key in table:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(where, f"unknown key (allowed: {', '.join(sorted(names))})")
    kwargs = {}
    for key, value in table.items():
        where = f"{prefix}.{key}" if prefix else key
        kwargs[key] = _convert(hints[key], value, where)
    return cls(**kwargs)


# --- semantic checks -------------------------------------------------------------------------


def _require(cond: bool, name: str, reason: str) -> None:
    if not cond:
        raise ConfigError(name, reason)


def validate(cfg: Config) -> None:
    """Range and consistency checks that types alone cannot express."""
    g = cfg.gait
    _require(bool(cfg.experiment.name) and "/" not in cfg.experiment.name, "experiment.name",
             "must be a non-empty folder name")
    for k, gait in enumerate(cfg.experiment.gaits):
        _require(gait in ("baseline", "optimal"), f"experiment.gaits[{k}]",
                 f"unknown gait {gait!r} (allowed: baseline, optimal)")
    _require(len(cfg.robot.knee_branch) == 3, "robot.knee_branch", "needs one sign per leg (3 values)")
    for k, sign in enumerate(cfg.robot.knee_branch):
        _require(sign in (-1, 1), f"robot.knee_branch[{k}]", f"must be +1 or -1, got {sign}")
    _require(g.stride_m > 0, "gait.stride_m", f"must be > 0, got {g.stride_m}")
    _require(len(g.trunk_start_m) == 2, "gait.trunk_start_m", "needs (x, y)")
    _require(len(g.footholds_m) == 3, "gait.footholds_m", "needs one (x, y) per leg")
    for k, foot in enumerate(g.footholds_m):
        _require(len(foot) == 2, f"gait.footholds_m[{k}]", "needs (x, y)")
    _require(len(g.phases) > 0, "gait.phases", "needs at least one phase")
    swung = []
    for k, phase in enumerate(g.phases):
        _require(phase.swing_leg in (0, 1, 2, 3), f"gait.phases[{k}].swing_leg",
                 f"must be 0 (transfer) or a leg 1-3, got {phase.swing_leg}")
        if phase.swing_leg == 0:
            _require(phase.duration_s >= 0, f"gait.phases[{k}].duration_s",
                     f"a transfer phase needs duration >= 0, got {phase.duration_s}")
        else:
            _require(phase.duration_s > 0, f"gait.phases[{k}].duration_s",
                     f"a swing phase needs duration > 0, got {phase.duration_s}")
            swung.append(phase.swing_leg)
    _require(sorted(swung) == [1, 2, 3], "gait.phases",
             f"each leg must swing exactly once per cycle, got swing legs {swung}")
    _require(0 < cfg.baseline.blend_fraction <= 0.5, "baseline.blend_fraction",
             f"must be in (0, 0.5], got {cfg.baseline.blend_fraction}")
    _require(cfg.baseline.schedule in ("paper", "experiment"), "baseline.schedule",
             f"must be 'paper' or 'experiment', got {cfg.baseline.schedule!r}")
    _require(cfg.stability.zmp_margin_m >= 0, "stability.zmp_margin_m",
             f"must be >= 0, got {cfg.stability.zmp_margin_m}")
    _require(cfg.reach.epsilon_m >= 0, "reach.epsilon_m", f"must be >= 0, got {cfg.reach.epsilon_m}")
    _require(cfg.output.dt_s > 0, "output.dt_s", f"must be > 0, got {cfg.output.dt_s}")
    _require(cfg.output.simulation_dt_s > 0, "output.simulation_dt_s",
             f"must be > 0, got {cfg.output.simulation_dt_s}")
    _require(cfg.output.dt_s <= min(p.duration_s for p in g.phases if p.swing_leg) / 4, "output.dt_s",
             f"must resolve the shortest swing phase (<= a quarter of it), got {cfg.output.dt_s}")
    o = cfg.ocp
    _require(o.zmp_buffer_m >= 0, "ocp.zmp_buffer_m", f"must be >= 0, got {o.zmp_buffer_m}")
    _require(o.nodes_per_phase >= 2, "ocp.nodes_per_phase", f"must be >= 2, got {o.nodes_per_phase}")
    _require(o.scheme in ("hermite_simpson", "linear_acceleration"), "ocp.scheme",
             f"unknown scheme {o.scheme!r} (allowed: hermite_simpson, linear_acceleration)")
    _require(o.points_per_interval >= 2 and o.points_per_interval % 2 == 0, "ocp.points_per_interval",
             f"must be an even number >= 2, got {o.points_per_interval}")
    _require(o.start in ("baseline",), "ocp.start", f"unknown warm start {o.start!r} (allowed: baseline)")
    _require(o.hessian in ("exact", "limited-memory"), "ocp.hessian",
             f"must be 'exact' or 'limited-memory', got {o.hessian!r}")
    _require(o.route in ("lifted", "reference", "fatrop"), "ocp.route",
             f"must be 'lifted', 'reference' or 'fatrop', got {o.route!r}")
    _require(o.route != "fatrop" or o.hessian == "exact", "ocp.hessian",
             f"the fatrop route needs the exact Hessian, got {o.hessian!r}")
    _require(o.trunk.mode in ("paper", "free"), "ocp.trunk.mode", f"must be 'paper' or 'free', got {o.trunk.mode!r}")
    for key in ("x_bounds_m", "y_offset_bounds_m", "yaw_bounds_rad"):
        bounds = getattr(o.trunk, key)
        _require(len(bounds) == 2 and bounds[0] <= bounds[1], f"ocp.trunk.{key}",
                 f"needs [lower, upper], got {list(bounds)}")
    for f in dataclasses.fields(WeightsConfig):
        w = getattr(o.weights, f.name)
        _require(w >= 0, f"ocp.weights.{f.name}", f"must be >= 0, got {w}")
    _require(o.weights.tau_sq + o.weights.peak_tau + o.weights.energy > 0, "ocp.weights",
             "at least one of tau_sq, peak_tau, energy must be > 0")
    validate_grip(cfg.grip)
    validate_servo(cfg.servo)
    _require(cfg.robot.armature_kgm2 >= 0, "robot.armature_kgm2", f"must be >= 0, got {cfg.robot.armature_kgm2}")
    _require(o.starts >= 1, "ocp.starts", f"must be >= 1, got {o.starts}")


def validate_grip(cfg: GripConfig, section: str = "grip") -> None:
    """Range checks of a `[grip]` table; raises ConfigError with the dotted field name."""
    def require(cond: bool, name: str, reason: str) -> None:
        if not cond:
            raise ConfigError(f"{section}.{name}", reason)

    require(cfg.pad_shape in PAD_SHAPES, "pad_shape", f"must be one of {', '.join(PAD_SHAPES)}, got {cfg.pad_shape!r}")
    require(math.isfinite(cfg.radius_m) and cfg.radius_m >= 0, "radius_m", f"must be >= 0, got {cfg.radius_m}")
    require(len(cfg.half_sizes_m) == 2, "half_sizes_m", f"needs (X, Y), got {list(cfg.half_sizes_m)}")
    require(all(math.isfinite(s) and s >= 0 for s in cfg.half_sizes_m), "half_sizes_m",
            f"must be >= 0, got {list(cfg.half_sizes_m)}")
    require(math.isfinite(cfg.adhesion_N) and cfg.adhesion_N >= 0, "adhesion_N", f"must be >= 0, got {cfg.adhesion_N}")
    require(math.isfinite(cfg.friction_mu) and cfg.friction_mu > 0, "friction_mu",
            f"must be > 0, got {cfg.friction_mu}")
    require(cfg.polygon_facets >= 4 and cfg.polygon_facets % 4 == 0, "polygon_facets",
            f"must be a multiple of 4 (>= 4), got {cfg.polygon_facets}")
    require(math.isfinite(cfg.ocp_buffer_N) and cfg.ocp_buffer_N >= 0, "ocp_buffer_N",
            f"must be >= 0, got {cfg.ocp_buffer_N}")


def validate_servo(cfg: ServoConfig) -> None:
    """Range checks of a `[servo]` table; raises ConfigError with the dotted field name."""
    for key in ("stall_torque_Nm", "no_load_speed_rad_s", "rated_torque_Nm"):
        _require(getattr(cfg, key) >= 0, f"servo.{key}", f"must be >= 0 (0: the URDF's limit), got {getattr(cfg, key)}")


def parse_config(table: dict, source: str = "") -> Config:
    cfg = _build(Config, table, "")
    cfg = dataclasses.replace(cfg, source=source)
    validate(cfg)
    return cfg


def load_config(path: str | Path) -> Config:
    """Read and validate an experiment TOML file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read the config file ({exc.strerror})") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML ({exc})") from None
    return parse_config(table, source=str(path))


def replace_section(cfg: Config, section: str, **changes: Any) -> Config:
    """A copy of `cfg` with fields of one section changed (tests and benchmarks use this)."""
    return dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **changes)})


