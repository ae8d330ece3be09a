"""The plan executed by simulated actuators (`[execution]`) and the Monte Carlo of model errors on that execution
(`[robustness]`)."""

from __future__ import annotations

from dataclasses import dataclass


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
