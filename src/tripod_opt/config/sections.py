"""The run's sections and the root `Config`: experiment, robot, gait (with its phases), baseline, stability,
reach and output; `Config` gathers them with the OCP's tables (`ocp_sections`), the grip and the servo
(`hardware_sections`) and the execution and its robustness (`execution_sections`).

Every section is a frozen dataclass whose defaults are the paper's study (docs/model.md); each field's
docstring is its entry in docs/configuration.md (rendered by `tripod_opt.configdoc`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tripod_opt.config.execution_sections import ExecutionConfig, RobustnessConfig
from tripod_opt.config.hardware_sections import GripConfig, ServoConfig
from tripod_opt.config.ocp_sections import OcpConfig


@dataclass(frozen=True)
class PhaseConfig:
    """One phase of the cycle, an entry of the `[[gait.phases]]` array; both keys are required."""

    swing_leg: int
    """The leg that swings, 1–3 (docs/model.md "Frames and coordinates"), or 0 for a transfer phase (all three
    feet on the wall while the trunk moves)."""
    duration_s: float
    """Length of the phase [s]: > 0 for a swing phase, >= 0 for a transfer phase (0: dropped)."""


PAPER_PHASES = (PhaseConfig(1, 2.0), PhaseConfig(2, 2.0), PhaseConfig(3, 2.0))


@dataclass(frozen=True)
class ExperimentConfig:
    """What to run and where its results go (`results/<name>/`)."""

    name: str = "experiment"
    """Folder name of the results under `--results-dir`: a plain name (no '/', '\\', not '.' or '..', not
    hidden, at most 200 bytes)."""
    gaits: tuple[str, ...] = ("baseline",)
    """Which gaits to produce, at least one: "baseline" (the paper's LSPB gait), "optimal" (the OCP's optimum,
    compared with the baseline, which is then computed too)."""


@dataclass(frozen=True)
class RobotConfig:
    """The robot model."""

    urdf: str = ""
    """URDF file; empty: the package's robot/tripod.urdf. A relative path is relative to the config file."""
    knee_branch: tuple[int, ...] = (-1, 1, 1)
    """Sign of the knee angle of legs 1, 2, 3 (+1 or −1): which of the two IK solutions (paper eq. 2) a leg
    takes."""
    armature_kgm2: float = 0.0
    """Reflected rotor inertia added to each joint's diagonal of M [kg m²] (0: the paper's model)."""


@dataclass(frozen=True)
class GaitConfig:
    """The gait cycle. Positions are world (x, y) in the wall plane: x horizontal to the right, y up."""

    stride_m: float = 0.03
    """Δy: how far the trunk and every foot climb per cycle [m]."""
    trunk_start_m: tuple[float, ...] = (0.0, 0.0)
    """World (x, y) of the trunk centre at t = 0 [m]."""
    footholds_m: tuple[tuple[float, ...], ...] = ((0.09, 0.05), (-0.09, 0.05), (0.01, -0.11))
    """World (x, y) of feet 1, 2, 3 at t = 0 [m]: three pairs, each reachable from its hip at every phase switch
    (checked before any solve). A foot's foothold moves up by `stride_m` when its leg has swung."""
    phases: tuple[PhaseConfig, ...] = PAPER_PHASES
    """The cycle as `[[gait.phases]]` tables (`swing_leg`, `duration_s`), in order; each leg swings exactly once.
    Default: legs 1, 2, 3 for 2 s each (the paper's Table 2)."""

    @property
    def cycle_s(self) -> float:
        return sum(p.duration_s for p in self.phases)


@dataclass(frozen=True)
class BaselineConfig:
    """The paper's gait (LSPB swing, straight trunk), the reference of every optimum."""

    blend_fraction: float = 0.25
    """LSPB blend time as a fraction of the swing phase [–]."""
    schedule: str = "paper"
    """"paper": three swing phases of T/3 in the experiment's leg order (Table 2); "experiment": the
    experiment's own `gait.phases`."""


@dataclass(frozen=True)
class StabilityConfig:
    """The ZMP constraint (docs/model.md "ZMP on the support line")."""

    zmp_margin_m: float = 0.0
    """Required distance of the ZMP from both ends of the support line during a swing [m]. A positive margin
    needs transfer phases (at a direct swing-to-swing switch the margin is zero)."""


@dataclass(frozen=True)
class ReachConfig:
    """Reachability of every foot from its hip (docs/model.md "Reachability")."""

    epsilon_m: float = 0.002
    """Keep |foot − hip| this far inside the annulus |L1 − L2| … L1 + L2 [m]."""


@dataclass(frozen=True)
class OutputConfig:
    """What a run writes besides summary.json (docs/model.md "Outputs")."""

    dt_s: float = 0.01
    """Sampling step of trajectory_<gait>.npz and the figures [s]; a swing phase needs at least 4 samples."""
    animation: bool = True
    """Write the GIF of one cycle per gait."""
    figures: bool = True
    """Write the PNG figures (false: numbers only, for quick iterations; about half a run's time without the GIF)."""
    replay: bool = True
    """Write replay_<gait>.html, the cycle in 3-D in a browser, offline (outputs/replay.py; the headline run's two
    take 0.47 s of CPU, 0.24 s of it to load the viewer)."""
    simulate: bool = True
    """Forward-simulate the optimal torques (open loop, and restarted every 0.1 s)."""
    simulation_dt_s: float = 1e-3
    """RK4 step of that simulation [s]."""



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
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    robustness: RobustnessConfig = field(default_factory=RobustnessConfig)
    source: str = ""  # path of the TOML file, set by load_config

    def relative_path(self, value: str) -> Path | None:
        """A path given in the config: relative to the config file's folder; None when empty."""
        if not value:
            return None
        path = Path(value)
        if not path.is_absolute() and self.source:
            path = Path(self.source).parent / path
        return path

    def urdf_path(self, urdf: str | None = None) -> Path | None:
        """`robot.urdf` (or `urdf`, e.g. `execution.urdf`) as a path, relative to the config file; None if empty."""
        return self.relative_path(self.robot.urdf if urdf is None else urdf)
