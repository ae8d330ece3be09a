"""The robot's hardware as the config describes it: the foot `[grip]` (pad, adhesion, friction) and the actuator
`[servo]` (torque–speed line, pulse mapping)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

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
