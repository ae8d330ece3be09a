"""Experiment configuration: TOML → frozen dataclasses, validated before any work.

Every section is a frozen dataclass whose defaults are the paper's study
(docs/model.md); each field's docstring is its entry in docs/configuration.md
(rendered by `tripod_opt.configdoc`). Unknown or missing keys, wrong types and
out-of-range values raise `ConfigError` with the dotted name of the field and
the reason, so the CLI can stop with one line before anything is computed or
written. The numeric ranges and the allowed words live in two tables, `BOUNDS`
and `CHOICES`, which both the checks and the reference read.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import functools
import io
import math
import re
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


def fmt(value: Any) -> str:
    """A value as an error message shows it: numbers in %g form (1e+300, not 300 digits), lists element-wise."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return repr(value) if isinstance(value, str) else str(value)


def fixed(value: float, decimals: int) -> str:
    """`value` with `decimals` decimals, as messages print lengths and times, but in %g form past a million
    (a stride of 1e300 would print 300 digits)."""
    return f"{value:.{decimals}f}" if abs(value) < 1e6 else f"{value:.4g}"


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
class TrunkConfig:
    """The trunk's path in the optimiser."""

    mode: str = "paper"
    """"paper": the straight line x = x0 at constant speed, no yaw; "free": optimised within the bounds below."""
    x_bounds_m: tuple[float, ...] = (-0.03, 0.03)
    """[lower, upper] of the trunk's x, absolute [m]."""
    y_offset_bounds_m: tuple[float, ...] = (-0.02, 0.02)
    """[lower, upper] of the trunk's y minus the paper's line y0 + Δy t / T [m]."""
    yaw_bounds_rad: tuple[float, ...] = (-0.6, 0.6)
    """[lower, upper] of the trunk's yaw [rad]."""


@dataclass(frozen=True)
class TimingConfig:
    """Phase durations as decision variables (docs/optimisation.md "Free timing and footholds"). Each phase runs on
    normalised time s ∈ [0, 1], t = t_k + s T_k; the schedule keeps its phases, their order and swing legs."""

    free: bool = False
    """Let the optimiser choose every phase's duration T_k within the bounds below (false: `gait.phases` as given)."""
    swing_bounds_s: tuple[float, ...] = (0.5, 4.0)
    """[lower, upper] of every swing phase's duration [s]; the lower one is the swing's floor."""
    transfer_bounds_s: tuple[float, ...] = (0.02, 2.0)
    """[lower, upper] of every transfer phase's duration [s]. The floor must be > 0: velocities are dQ/ds / T_k, so a
    phase of length 0 carries no motion (to drop a transfer, leave it out of `gait.phases`)."""
    phase_bounds_s: tuple[tuple[float, ...], ...] = ()
    """Per phase of `gait.phases` (zero-length transfers included), [lower, upper] [s] replacing the two above;
    empty: the two above. [T, T] fixes a phase at T."""
    cycle: str = "fixed"
    """"fixed": Σ T_k equals the configured cycle (the sum of `gait.phases`); "free": within `cycle_bounds_s`."""
    cycle_bounds_s: tuple[float, ...] = (1.0, 30.0)
    """[lower, upper] of the cycle Σ T_k with `cycle = "free"` [s]."""
    min_speed_m_s: float = 0.0
    """With `cycle = "free"`, climb at least this fast: Σ T_k ≤ stride / speed [m/s] (0: no bound)."""


@dataclass(frozen=True)
class FootholdsConfig:
    """Footholds as decision variables (docs/optimisation.md "Free timing and footholds"). The stride stays fixed: a
    foot lands `gait.stride_m` above where it lifted off, so the cycle still climbs one stride."""

    free: bool = False
    """Let the optimiser place each foot's foothold at t = 0 within its box (false: `gait.footholds_m` as given)."""
    box_half_m: tuple[tuple[float, ...], ...] = ((0.01, 0.01), (0.01, 0.01), (0.01, 0.01))
    """Per foot, the half-sizes (x, y) of the box around its `gait.footholds_m` entry it may be placed in [m]."""


@dataclass(frozen=True)
class ConstraintsConfig:
    """Switches of the OCP's constraint families (docs/optimisation.md); the verification checks all of them."""

    dynamics: bool = True
    """Unactuated base rows balanced by the contact forces."""
    stance: bool = True
    """Stance feet on their footholds."""
    swing: bool = True
    """Swing foot from the old to the new foothold, at rest at both ends."""
    zmp: bool = True
    """ZMP in the support line with `stability.zmp_margin_m`, swing phases."""
    reach: bool = True
    """Every foot inside its annulus with `reach.epsilon_m`."""
    joint_limits: bool = True
    """Joint position limits from the URDF."""
    velocity_limits: bool = True
    """Joint velocity limits from the URDF."""
    torque_limits: bool = True
    """Joint effort limits from the URDF."""
    periodic: bool = True
    """End of the cycle = start shifted by Δy."""
    trunk_bounds: bool = True
    """Trunk pose bounds between the nodes (at the nodes they are simple bounds)."""
    grip: bool = False
    """Feet stay on the wall with the `[grip]` pad, adhesion and μ (docs/grip.md)."""


@dataclass(frozen=True)
class WeightsConfig:
    """Weights of the objective's terms (docs/optimisation.md): the objective is Σ weight × term, each term in
    SI units, divided by its value at the warm start (the baseline)."""

    tau_sq: float = 1.0
    """Weight of ∫ Σ τ² dt (the term in N² m² s)."""
    peak_tau: float = 0.0
    """Weight of max |τ| over joints and time, an epigraph variable (the term in N m)."""
    energy: float = 0.0
    """Weight of ∫ Σ |τ q̇| dt, smoothed (the term in J)."""
    mean_tau_sq: float = 0.0
    """Weight of ∫ Σ τ² dt / T, the mean squared torque over the cycle: the servos' thermal load (the term in N² m²),
    for a free cycle (`ocp.timing.cycle = "free"`), where ∫Στ² alone would prefer the shortest one."""
    slowness: float = 0.0
    """Weight of T / Δy, the inverse climbing speed (the term in s/m): with a free cycle, a reward for climbing fast."""
    acc_reg: float = 1e-6
    """ε of the regulariser ε ∫ Σ a² dt, which removes the acceleration checkerboard (docs/model.md "Numerical
    notes"); reported with every optimum."""


@dataclass(frozen=True)
class OcpConfig:
    """The optimal control problem: grid, transcription, solver."""

    nodes_per_phase: int = 20
    """Collocation intervals per phase. The NLP's build takes about 0.45 MB per constraint point (nodes × points
    per interval × phases; 1.1 GB measured for 80 × 4 × 6): the bounds keep it near 2 GB before IPOPT factorises
    anything (2000 nodes per phase would need about 20 GB: the build seemed to hang)."""
    scheme: str = "hermite_simpson"
    """Transcription (ocp/transcription.py): "hermite_simpson" or "linear_acceleration"."""
    points_per_interval: int = 4
    """Uniform constraint points per interval, even (Simpson quadrature); like the nodes, they multiply the NLP's
    size."""
    start: str = "baseline"
    """Initial guess of the solve. "baseline": the paper's gait on this schedule. "coarse": the same problem on
    `coarse_nodes_per_phase` nodes per phase, solved from the baseline; its optimum, resampled, starts this grid
    with a small barrier parameter (ocp/coarse.py). On fine grids it saves iterations: N = 80 from the N = 10
    optimum took 22 instead of 46, 7.6–7.8 s with the coarse solve instead of 13.9–14.9 s (docs/optimisation.md
    "Coarse-to-fine start"). "file": the motion in `start_file`."""
    start_file: str = ""
    """For `start = "file"`: a trajectory file of the output contract (a `trajectory_optimal.npz`, or the
    `start_optimal.npz` a run writes when its problem is feasible but IPOPT did not converge), on a schedule with the
    same phases and swing legs; each phase is read at the same fraction of its duration. A relative path is
    relative to the config file."""
    coarse_nodes_per_phase: int = 10
    """Nodes per phase of the coarse problem of `start = "coarse"`."""
    starts: int = 1
    """Best of K starts: the baseline, then coarse-to-fine and perturbed ones (ocp/multistart.py)."""
    zmp_buffer_m: float = 1e-4
    """Added to the ZMP margin at the constraint points so that it holds between them [m]."""
    limit_resolves: int = 3
    """When the optimum still breaks a configured limit between the points (fine or output grid), re-solve,
    warm-started, with that limit's point rows moved in by twice the shortfall, up to this many times: the ZMP
    margin, and the joint, velocity and torque limits and the trunk box (0: report the broken limit and exit 4
    at once; the reach and the grip keep their point buffers only)."""
    reach_buffer_m: float = 1e-5
    """The reach annulus shrunk by this at the constraint points (beyond `reach.epsilon_m`), so that it holds
    between them: without it the optimum crossed the annulus between the points by 0.3–6 µm [m]."""
    limit_rows: str = "screened"
    """Whether the velocity and torque limits enter the NLP. "all": a row per joint at every constraint point (and
    the velocity's bounds at the nodes). "screened": neither rows nor node bounds. These two families never bind
    at the package's optima (peak use 28 % and 15 % of the limits in `optimal_gait`), yet their 2,886 rows are 40 %
    of the NLP's and half its Jacobian, which makes IPOPT's factorisations twice as costly. Screened, they are
    checked on the fine and the output grid after the solve like every limit; a crossed one rebuilds the NLP with
    all its rows and re-solves from the screened optimum, so the result always keeps them (or is diagnosed when
    that problem is infeasible). The solve may end in another local optimum than with "all" (docs/optimisation.md,
    "Screened limit rows")."""
    limit_buffer_rad: float = 1e-3
    """Joint position limits tightened by this at the points, for the same reason [rad]."""
    stall_iterations: int = 50
    """Stop IPOPT when none of its last this many iterates came within 1e-2 (scaled rows) of feasibility, and let
    the elastic problem decide whether the rows can hold (ocp/watchdog.py; every feasible case of
    benchmarks/robustness.py was within 1.5e-3 after 17 iterations, the infeasible ones never below 2.6e-2). 0: off."""
    divergence_factor: float = 1e4
    """Stop IPOPT when the objective or the largest row violation exceeds this many times its value at the start
    (floored at 1), or is not finite, and let the elastic problem decide (ocp/watchdog.py). 0: off."""
    elastic_max_iter: int = 500
    """The elastic problem's own iteration budget (checks/diagnose.py), whatever cap `[ocp.ipopt]` sets for the
    solve; an elastic solve that ends without an answer is reported as undecided."""
    hessian: str = "exact"
    """"exact" (Pinocchio's second derivatives) or "limited-memory" (IPOPT's L-BFGS)."""
    route: str = "lifted"
    """"lifted": derivatives assembled point by point (ocp/lifted.py); "reference": CasADi differentiates the
    whole MX graph through the bridge's callbacks (the original route, slow, for comparison); "fatrop": the lifted
    NLP re-ordered stage by stage, solved by fatrop (ocp/stagewise.py; exact Hessian only)."""
    trunk: TrunkConfig = field(default_factory=TrunkConfig)
    """The `[ocp.trunk]` table."""
    timing: TimingConfig = field(default_factory=TimingConfig)
    """The `[ocp.timing]` table."""
    footholds: FootholdsConfig = field(default_factory=FootholdsConfig)
    """The `[ocp.footholds]` table."""
    constraints: ConstraintsConfig = field(default_factory=ConstraintsConfig)
    """The `[ocp.constraints]` table."""
    weights: WeightsConfig = field(default_factory=WeightsConfig)
    """The `[ocp.weights]` table."""
    ipopt: dict[str, Any] = field(default_factory=dict)
    """IPOPT options, passed as is over the package's defaults; names, types and ranges are checked against
    IPOPT itself before any solve. The console shows no IPOPT output unless `--verbose` (or `print_level` here);
    ipopt.log in the results folder keeps level 5."""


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
    command_period_s: float = 0.02
    """Period of the servo commands in commands_<gait>.csv and gait_<gait>.h [s]. Default: the 20 ms (50 Hz) PWM
    frame of the SG90 datasheet."""
    neutral_pulse_us: tuple[float, ...] = (1500.0,) * 6
    """Pulse [µs] that puts each joint's servo at its centre, joints hip_1, knee_1, hip_2, knee_2, hip_3, knee_3.
    Default: 1500 µs, the SG90 datasheet's middle position."""
    us_per_rad: tuple[float, ...] = (2000.0 / math.pi,) * 6
    """Pulse change per radian the servo turns [µs/rad], per joint. Default: 2000 µs over π rad, the 500–2500 µs
    that drives an SG90-class servo through its 180° (its datasheet's nominal 1–2 ms for ±90° is often short of
    the travel: measure yours)."""
    direction: tuple[int, ...] = (1,) * 6
    """+1 when a longer pulse turns the joint the positive way (counter-clockwise seen from the robot's side of
    the wall, docs/model.md "Frames and coordinates"), −1 when its servo is mounted the other way round."""
    horn_offset_rad: tuple[float, ...] = (0.0, -1.45, 0.0, 1.45, 0.0, 1.45)
    """Joint angle at the servo's centre (the neutral pulse) [rad]: where the horn was fixed relative to the
    joint's zero; pulse = neutral_pulse_us + direction × us_per_rad × (q − horn_offset_rad). Default: hips at
    their zero, knees at ±1.45 rad, the middle of their IK branch (0 to ±2.9 rad for robot.knee_branch
    (−1, +1, +1)): every angle within the URDF's limits then fits the default ±90° travel."""
    pulse_range_us: tuple[float, ...] = (500.0, 2500.0)
    """[shortest, longest] pulse the servos take [µs]; a command outside it is an error naming the joint and the
    time (README "Exit statuses": exit 2 for the baseline, found before any solve, exit 4 for an optimum)."""


@dataclass(frozen=True)
class ExecutionConfig:
    """The plan executed by simulated actuators, closed loop (docs/execution.md). Off by default: it costs a run
    nothing then."""

    mode: str = "off"
    """"off"; "position": every joint a position servo (the SG90's own loop) on the planned angle; "torque":
    torque-controlled joints, the plan's torques plus a time-varying LQR along the plan."""
    urdf: str = ""
    """The robot that executes the plan; empty: the plan's (`robot.urdf`). A relative path is relative to the
    config file."""
    armature_kgm2: float = 8e-5
    """The executing servos' reflected rotor inertia on each joint [kg m²], whatever the plan assumed
    (`robot.armature_kgm2`): a micro servo's ~5e-9 kg m² rotor through its ~1:130 gear (docs/studies.md). It
    dominates the links' own inertia about the joints and sets how fast the servo loop is."""
    dt_s: float = 2e-3
    """RK4 step of the execution [s]; each command period is split into whole steps of at most this. The servo
    loop's fastest poles are near 170 rad/s with the default armature (docs/execution.md "The model")."""
    command_period_s: float = 0.02
    """Commands are held for this long (zero-order hold) [s]: the servo's 50 Hz PWM frame, or the LQR's update.
    0: an ideal commander, the plan itself at every RK4 stage (torque mode: the LQR at every step)."""
    loop: str = "pd"
    """Position servo loop: "pd" (τ = K_p e − K_d ω with K_d = τ_s/ω₀, the motor's back-EMF: the slope of the
    `[servo]` line) or "p" (τ = K_p e)."""
    proportional_band_rad: float = 0.07
    """Angle error at which the position servo gives its stall torque: K_p = τ_s / band [rad]. Not on the SG90's
    datasheet: an assumption (docs/execution.md "The position servo"), spread by `robustness.servo_gain_pct`."""
    dead_band_rad: float = 0.0157
    """Angle errors below this give no torque [rad]: the SG90 datasheet's 10 µs dead band of its 1000 µs for 180°
    pulse range is 1.8° wide, ±0.9°."""
    backlash_rad: float = 0.0
    """Gear backlash [rad]: a torque reversal transmits nothing while the motor crosses the gap at its no-load
    speed (backlash / ω₀ seconds). 0: none."""
    feedback: bool = True
    """Torque mode: the LQR's feedback on; false: the plan's torques alone (open loop)."""
    lqr_angle_tolerance_rad: float = 0.1
    """Bryson's rule for the LQR's state weight: an angle or trunk-yaw error of this size (and a trunk position
    error of this times 0.1 m) costs as much as a torque of `lqr_torque_tolerance_Nm` [rad]. Stiffer (0.01)
    tracks closer but yanks a leg lifted from a misplaced foothold back onto the plan, and the ZMP leaves the
    support line (docs/execution.md "Torque control: the LQR along the plan")."""
    lqr_rate_tolerance_rad_s: float = 0.5
    """The same for the rates [rad/s] (trunk velocity: times 0.1 m)."""
    lqr_torque_tolerance_Nm: float = 0.05
    """The torque of Bryson's rule [N m]."""
    max_saturation_s: float = 0.2
    """A joint held on its servo line (torque asked beyond it) longer than this without a break fails the run [s]."""


@dataclass(frozen=True)
class RobustnessConfig:
    """A Monte Carlo of model errors on the execution (docs/execution.md "The error model"): needs `execution.mode`.
    Each sample draws every error once, uniformly in ± the bound (the delay in [0, bound]), from the seed alone."""

    samples: int = 0
    """Number of samples, each run on the baseline and the optimum alike; 0: off."""
    seed: int = 0
    """Seed of the samples: sample k's errors depend on (seed, k) only, whatever the workers."""
    mass_pct: float = 5.0
    """Each body's mass and rotational inertia scaled by 1 ± this/100 [%]."""
    com_offset_m: float = 0.002
    """Each body's centre of mass moved by ± this along each in-plane axis of its link [m]."""
    link_length_m: float = 0.001
    """Each thigh and shank longer or shorter by ± this [m]."""
    foothold_m: float = 0.002
    """Each foot's wall point at t = 0 off its planned foothold by ± this in x and in y [m]."""
    servo_gain_pct: float = 20.0
    """Each joint's gain (K_p; the LQR's gain in torque mode) scaled by 1 ± this/100 [%]."""
    command_delay_s: float = 0.01
    """The commands reach the joints this much late at most [s] (one delay per sample, in whole RK4 steps)."""
    angle_noise_rad: float = 0.003
    """Standard deviation of each measured joint angle's error, redrawn every command period [rad]."""
    workers: int = 2
    """Dask worker processes of the local cluster that runs the samples (1: in this process)."""
    scheduler: str = ""
    """Address of an existing Dask scheduler to run the samples on instead (empty: a local cluster)."""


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


# --- the ranges and words the checks enforce (and docs/configuration.md shows) ------------------------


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
_GRID_MEMORY = "the build takes about 0.45 MB per constraint point"
MAX_NAME_BYTES = 200  # staging names add a dot, a suffix and a pid to it; a file name may have 255 bytes

BOUNDS: dict[type, dict[str, Bound]] = {
    RobotConfig: {"armature_kgm2": NON_NEGATIVE},
    GaitConfig: {"stride_m": POSITIVE},
    BaselineConfig: {"blend_fraction": Bound(0.0, 0.5, low_open=True)},
    StabilityConfig: {"zmp_margin_m": NON_NEGATIVE},
    ReachConfig: {"epsilon_m": NON_NEGATIVE},
    OutputConfig: {"dt_s": POSITIVE, "simulation_dt_s": POSITIVE},
    OcpConfig: {"nodes_per_phase": Bound(2, MAX_NODES_PER_PHASE, reason=_GRID_MEMORY),
                "points_per_interval": Bound(2, MAX_POINTS_PER_INTERVAL, reason=_GRID_MEMORY),
                "coarse_nodes_per_phase": Bound(2, MAX_NODES_PER_PHASE, reason=_GRID_MEMORY),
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
        _require(all(math.isfinite(v) and bound.holds(v) for v in values), f"{section}.{name}",
                 f"must be {bound.text()}, got {fmt(value)}" + (f" ({bound.reason})" if bound.reason else ""))
    for name, words in CHOICES.get(type(obj), {}).items():
        value = getattr(obj, name)
        for k, word in enumerate(value if isinstance(value, tuple) else (value,)):
            where = f"{section}.{name}[{k}]" if isinstance(value, tuple) else f"{section}.{name}"
            _require(word in words, where, f"unknown value {word!r} (allowed: {', '.join(words)})")


# --- generic TOML → dataclass conversion -------------------------------------------------


def _convert(tp: Any, value: Any, name: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(name, f"expected a table, got {type(value).__name__}")
        return _build(tp, value, name)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(name, f"expected a number, got {type(value).__name__} {fmt(value)}")
        if not math.isfinite(value):
            raise ConfigError(name, f"must be finite, got {fmt(value)}")
        return float(value)
    if tp in (int, str, bool):
        if type(value) is not tp:
            raise ConfigError(name, f"expected {tp.__name__}, got {type(value).__name__} {fmt(value)}")
        return value
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(name, f"expected an array, got {type(value).__name__} {fmt(value)}")
        (item_tp, _ellipsis) = typing.get_args(tp)
        return tuple(_convert(item_tp, item, f"{name}[{k}]") for k, item in enumerate(value))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(name, f"expected a table, got {type(value).__name__}")
        return dict(value)
    raise TypeError(f"config: unsupported field type {tp!r} for {name}")  # a bug in this module


def _build(cls: type, table: dict, prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.name != "source"]
    names = {f.name for f in fields}
    for key in table:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(where, f"unknown key (allowed: {', '.join(sorted(names))})")
    for f in fields:  # a dataclass would raise a TypeError naming neither the table nor the file
        if f.name not in table and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{prefix}.{f.name}" if prefix else f.name, "missing (this key has no default)")
    kwargs = {}
    for key, value in table.items():
        where = f"{prefix}.{key}" if prefix else key
        kwargs[key] = _convert(hints[key], value, where)
    return cls(**kwargs)


# --- semantic checks -------------------------------------------------------------------------


def _require(cond: bool, name: str, reason: str) -> None:
    if not cond:
        raise ConfigError(name, reason)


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
    _require(len(g.phases) > 0, "gait.phases", "needs at least one phase")
    swung = []
    for k, phase in enumerate(g.phases):
        _require(phase.swing_leg in (0, 1, 2, 3), f"gait.phases[{k}].swing_leg",
                 f"must be 0 (transfer) or a leg 1-3, got {phase.swing_leg}")
        where = f"gait.phases[{k}].duration_s"
        if phase.swing_leg == 0:
            _require(phase.duration_s >= 0, where, f"a transfer phase needs duration >= 0, got {fmt(phase.duration_s)}")
            continue
        _require(phase.duration_s > 0, where, f"a swing phase needs duration > 0, got {fmt(phase.duration_s)}")
        # the swing is what is short: the samples of trajectory_<gait>.npz must resolve its LSPB blends
        _require(phase.duration_s >= 4 * cfg.output.dt_s, where,
                 f"a swing of {fmt(phase.duration_s)} s is shorter than 4 output samples of output.dt_s = "
                 f"{fmt(cfg.output.dt_s)} s: lengthen the swing or lower output.dt_s")
        swung.append(phase.swing_leg)
    _require(sorted(swung) == [1, 2, 3], "gait.phases",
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
        _require(len(bounds) == 2 and bounds[0] <= bounds[1], f"ocp.timing.{key}", f"needs [lower, upper], got "
                 f"{fmt(bounds)}")
    if t.phase_bounds_s:
        _require(len(t.phase_bounds_s) == len(cfg.gait.phases), "ocp.timing.phase_bounds_s",
                 f"needs one [lower, upper] per phase of gait.phases ({len(cfg.gait.phases)}), got "
                 f"{len(t.phase_bounds_s)}")
        for k, bounds in enumerate(t.phase_bounds_s):
            _require(len(bounds) == 2 and bounds[0] <= bounds[1], f"ocp.timing.phase_bounds_s[{k}]",
                     f"needs [lower, upper], got {fmt(bounds)}")
    _require(len(f.box_half_m) == 3 and all(len(b) == 2 for b in f.box_half_m), "ocp.footholds.box_half_m",
             "needs one (x, y) per foot")
    if not (t.free or f.free):
        return
    table = "ocp.timing.free" if t.free else "ocp.footholds.free"
    _require(o.trunk.mode == "free", table, 'needs ocp.trunk.mode = "free": on the paper\'s line the trunk\'s speed '
             "is the stride over the configured cycle")
    _require(o.route == "lifted", "ocp.route", 'free timing and footholds need the "lifted" route: the reference '
             "route would differentiate 1/T_k through the bridge, and fatrop's stage layout is the trunk's one grid "
             "over the cycle, which free timing splits into one per phase, with durations and feet every stage reads")
    _require(not (f.free and o.constraints.grip), "ocp.footholds.free",
             "not with the grip family: its out-of-plane rows multiply the footholds by the feet's normal forces, "
             "which the lifted route's exact Hessian does not cover; fix the footholds or switch grip off")
    if not t.free:
        return
    bounds = phase_duration_bounds(cfg)
    low, high = sum(b[0] for b in bounds), sum(b[1] for b in bounds)
    if t.cycle == "fixed":
        _require(low <= cfg.gait.cycle_s <= high, "ocp.timing", f"the phases' bounds make cycles of {fmt(low)} to "
                 f"{fmt(high)} s, not the configured {fmt(cfg.gait.cycle_s)} s (timing.cycle = \"fixed\")")
    else:
        top = t.cycle_bounds_s[1]
        if t.min_speed_m_s > 0:
            top = min(top, cfg.gait.stride_m / t.min_speed_m_s)
        _require(max(low, t.cycle_bounds_s[0]) <= min(high, top), "ocp.timing.cycle_bounds_s",
                 f"no cycle between {fmt(t.cycle_bounds_s[0])} and {fmt(top)} s (cycle bounds and min_speed_m_s) "
                 f"fits the phases' bounds, {fmt(low)} to {fmt(high)} s")


def validate(cfg: Config) -> None:
    """Range and consistency checks that types alone cannot express."""
    for cls, section in SECTIONS.items():
        if cls not in (GripConfig, ServoConfig):  # those two have their own entry points (validate_grip, …)
            check_table(_section(cfg, section), section)
    g = cfg.gait
    problem = folder_name_problem(cfg.experiment.name)
    _require(problem is None, "experiment.name", problem or "")
    _require(len(cfg.experiment.gaits) > 0, "experiment.gaits", "needs at least one gait (allowed: baseline, optimal)")
    _require(len(set(cfg.experiment.gaits)) == len(cfg.experiment.gaits), "experiment.gaits",
             f"lists a gait twice: {list(cfg.experiment.gaits)}")
    _require(len(cfg.robot.knee_branch) == 3, "robot.knee_branch", "needs one sign per leg (3 values)")
    for k, sign in enumerate(cfg.robot.knee_branch):
        _require(sign in (-1, 1), f"robot.knee_branch[{k}]", f"must be +1 or -1, got {sign}")
    _require(len(g.trunk_start_m) == 2, "gait.trunk_start_m", "needs (x, y)")
    _require(len(g.footholds_m) == 3, "gait.footholds_m", "needs one (x, y) per leg")
    for k, foot in enumerate(g.footholds_m):
        _require(len(foot) == 2, f"gait.footholds_m[{k}]", "needs (x, y)")
    _validate_phases(cfg)
    o = cfg.ocp
    _require(o.points_per_interval % 2 == 0, "ocp.points_per_interval",
             f"must be an even number, got {o.points_per_interval}")
    phases = sum(1 for p in g.phases if p.duration_s > 0)  # zero-length transfers are dropped
    points = o.nodes_per_phase * o.points_per_interval * phases
    _require(points <= MAX_CONSTRAINT_POINTS, "ocp.nodes_per_phase",
             f"{o.nodes_per_phase} nodes × {o.points_per_interval} points per interval × {phases} phases = {points}"
             f" constraint points, more than {MAX_CONSTRAINT_POINTS} ({_GRID_MEMORY})")
    _require(o.start != "file" or bool(o.start_file), "ocp.start_file", 'needs a trajectory file for start = "file"')
    _require(o.start != "coarse" or o.coarse_nodes_per_phase < o.nodes_per_phase, "ocp.coarse_nodes_per_phase",
             f"must be fewer than ocp.nodes_per_phase ({o.nodes_per_phase}) for start = \"coarse\", got "
             f"{o.coarse_nodes_per_phase}")
    _require(o.route != "fatrop" or o.hessian == "exact", "ocp.hessian",
             f"the fatrop route needs the exact Hessian, got {o.hessian!r}")
    for key in ("x_bounds_m", "y_offset_bounds_m", "yaw_bounds_rad"):
        bounds = getattr(o.trunk, key)
        _require(len(bounds) == 2 and bounds[0] <= bounds[1], f"ocp.trunk.{key}",
                 f"needs [lower, upper], got {fmt(bounds)}")
    w = o.weights
    _require(w.tau_sq + w.peak_tau + w.energy + w.mean_tau_sq > 0, "ocp.weights",
             "at least one of tau_sq, peak_tau, energy, mean_tau_sq must be > 0")
    _validate_schedule(cfg)
    validate_ipopt(o.ipopt)
    validate_grip(cfg.grip)
    validate_servo(cfg.servo)
    e = cfg.execution
    _require(e.command_period_s == 0 or e.command_period_s >= e.dt_s, "execution.command_period_s",
             f"must be 0 or at least execution.dt_s = {fmt(e.dt_s)} s, got {fmt(e.command_period_s)}")
    _require(cfg.robustness.samples == 0 or e.mode != "off", "robustness.samples",
             f"{cfg.robustness.samples} samples need an execution: set execution.mode to \"position\" or \"torque\"")


def _section(cfg: Config, dotted: str) -> Any:
    obj = cfg
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def validate_grip(cfg: GripConfig, section: str = "grip") -> None:
    """Range checks of a `[grip]` table; raises ConfigError with the dotted field name."""
    check_table(cfg, section)
    _require(len(cfg.half_sizes_m) == 2, f"{section}.half_sizes_m", f"needs (X, Y), got {fmt(cfg.half_sizes_m)}")
    _require(cfg.polygon_facets % 4 == 0, f"{section}.polygon_facets",
             f"must be a multiple of 4 (>= 4), got {cfg.polygon_facets}")


def validate_servo(cfg: ServoConfig) -> None:
    """Range checks of a `[servo]` table; raises ConfigError with the dotted field name."""
    check_table(cfg, "servo")
    for key in ("neutral_pulse_us", "us_per_rad", "direction", "horn_offset_rad"):
        value = getattr(cfg, key)
        _require(len(value) == 6, f"servo.{key}", f"needs one value per joint (6), got {fmt(value)}")
    for k, sign in enumerate(cfg.direction):
        _require(sign in (-1, 1), f"servo.direction[{k}]", f"must be +1 or -1, got {sign}")
    low, high = (cfg.pulse_range_us + (0.0, 0.0))[:2]
    _require(len(cfg.pulse_range_us) == 2 and low < high, "servo.pulse_range_us",
             f"needs [lower, upper] with lower < upper, got {fmt(cfg.pulse_range_us)}")
    for k, pulse in enumerate(cfg.neutral_pulse_us):
        _require(low <= pulse <= high, f"servo.neutral_pulse_us[{k}]",
                 f"{fmt(pulse)} µs is outside pulse_range_us {fmt(cfg.pulse_range_us)}")


# --- IPOPT's own options -------------------------------------------------------------------------

# Options that open files: a probe must not create or read them, so only their type is checked.
_FILE_OPTIONS = ("output_file", "option_file_name")
_IPOPT_TYPE = {"is_int": "an integer", "is_double": "a number", "is_string": "a string", "is_bool": "a boolean"}


def validate_ipopt(options: dict[str, Any], section: str = "ocp.ipopt") -> None:
    """Each IPOPT option's name, type and range as IPOPT itself checks them; raises ConfigError naming it.

    IPOPT only reads its options when a solver is made, which for the gait takes seconds to minutes; a
    one-variable NLP made with one option at a time takes milliseconds and names the option at fault.
    """
    for key, value in options.items():
        where = f"{section}.{key}"
        if key in _FILE_OPTIONS:
            _require(isinstance(value, str), where, f"expected a string (a file name), got {fmt(value)}")
            continue
        if isinstance(value, (dict, list)):
            raise ConfigError(where, f"expected a number or a string, got {type(value).__name__}")
        problem = _ipopt_rejects(key, value)
        _require(problem is None, where, problem or "")


@functools.lru_cache(maxsize=256)
def _ipopt_rejects(key: str, value: Any) -> str | None:
    import casadi as ca  # only when there are options to check: the config layer needs no solver otherwise

    x = ca.SX.sym("x")
    captured = io.StringIO()  # IPOPT prints why a value is invalid, through CasADi, to Python's stdout
    try:
        with contextlib.redirect_stdout(captured):
            ca.nlpsol("option_probe", "ipopt", {"x": x, "f": x**2},
                      {"ipopt": {"print_level": 0, "sb": "yes", key: value}, "print_time": False})
    except RuntimeError as exc:
        return _ipopt_reason(key, value, str(exc), captured.getvalue())
    return None


@functools.lru_cache(maxsize=1)
def _ipopt_option_names() -> tuple[str, ...]:
    """Every option IPOPT documents, from its own listing (for "did you mean" only: names are checked by IPOPT)."""
    import casadi as ca

    x = ca.SX.sym("x")
    listing = io.StringIO()
    options = {"print_options_documentation": "yes", "print_advanced_options": "yes", "print_level": 5, "sb": "yes",
               "max_iter": 0}
    with contextlib.redirect_stdout(listing):
        ca.nlpsol("option_list", "ipopt", {"x": x, "f": x**2}, {"ipopt": options, "print_time": False})(x0=1.0)
    return tuple(re.findall(r"^(\w+)\s{2,}", listing.getvalue(), re.M))


def _ipopt_reason(key: str, value: Any, error: str, printed: str) -> str:
    if "No such IPOPT option" in error:
        close = difflib.get_close_matches(key, _ipopt_option_names(), n=1)
        return "not an IPOPT option" + (f" (did you mean {close[0]}?)" if close else " (see IPOPT's options reference)")
    for check, kind in _IPOPT_TYPE.items():
        if f'"{check}()" failed' in error:
            return f"IPOPT expects {kind}, got {type(value).__name__} {fmt(value)}"
    lines = [line.strip() for line in printed.splitlines()]
    if "Valid Settings:" in lines:
        start = lines.index("Valid Settings:") + 1
        words = [line.split()[0] for line in lines[start:] if line and not line.startswith("Default")]
        return f"IPOPT rejects {fmt(value)} (allowed: {', '.join(words)})"
    for line in lines:
        interval = re.fullmatch(r"(\S+ <=?) \(.*\) (<=? \S+)", line)  # IPOPT's "0 < (1e-08) <= +inf"
        if interval:
            return f"IPOPT rejects {fmt(value)} (allowed: {interval[1]} {key} {interval[2]})"
    return f"IPOPT rejects {fmt(value)}"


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
