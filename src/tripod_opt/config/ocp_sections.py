"""The optimal control problem's tables: `[ocp]` itself (`OcpConfig`: grid, transcription, start, solver) and
its sub-tables `[ocp.trunk]`, `[ocp.timing]`, `[ocp.footholds]`, `[ocp.constraints]` and `[ocp.weights]`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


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
    stall_iterations: int = 30
    """Stop IPOPT when none of its last this many iterates came within 1e-2 (scaled rows) of feasibility and none had
    an objective below the start's, and let the elastic problem decide whether the rows can hold (ocp/watchdog.py:
    the feasible solves of benchmarks/robustness.py and the shipped experiments, on four IPOPT paths, spent at most
    19 such iterations in a row; the infeasible ones never came below 1.7e-2). Doubled with free durations or
    footholds, whose feasible solves spent up to 32 in a row with other barrier strategies. 0: off."""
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
