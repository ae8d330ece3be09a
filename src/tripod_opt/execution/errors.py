"""The model-error samples of `[robustness]` (docs/execution.md "The error model") and the robots they describe.

Sample k draws, from its own generator `default_rng(SeedSequence(seed, spawn_key=(k,)))` and in a fixed order,
every error once: a function of (seed, k) alone, so a sample is the same whichever worker runs it, in whatever
batch, and the same for the baseline and the optimum. Each error is uniform in ± its bound (the delay in
[0, bound]); the angle-sensor noise is Gaussian, one draw per joint and command period, drawn after the rest.

- masses: each of the seven bodies' mass and rotational inertia scaled by the same factor 1 + U(−p, p)/100
  (a heavier rod of the same shape);
- centres of mass: each body's moved by U(−d, d) along the x and y axes of its link frame;
- link lengths: each thigh (the knee joint's placement) and shank (the foot frame's placement) changed by
  U(−d, d) along the link;
- footholds: each foot's wall point at t = 0 off the plan's by U(−d, d) in x and in y (where the robot was put
  on the wall; later footholds are wherever the executed swing lands);
- servo gains: each joint's K_p (in torque mode its row of the LQR gain) scaled by 1 + U(−p, p)/100;
- command delay: U(0, d), one per sample, in whole RK4 steps;
- angle-sensor noise: N(0, σ²) on each measured joint angle, redrawn every command period.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tripod_opt.config.execution_sections import RobustnessConfig
from tripod_opt.model.robot import Robot, robot_from_model

BODIES = 7  # trunk, then thigh and shank of legs 1–3: the joints 1 … 7 of the model carry them


@dataclass(frozen=True)
class SampleErrors:
    """The errors of one sample (index −1: the nominal execution, none at all)."""

    index: int
    mass_scale: np.ndarray  # (7,) per body (model joints 1 … 7)
    com_offset_m: np.ndarray  # (7, 2) in each body's frame
    link_delta_m: np.ndarray  # (3, 2) thigh, shank of legs 1–3
    foothold_offset_m: np.ndarray  # (3, 2)
    gain_scale: np.ndarray  # (6,)
    delay_s: float
    noise_rad: np.ndarray  # (N, 6) per command period and joint

    @property
    def nominal(self) -> bool:
        return self.index < 0


def no_errors(commands: int) -> SampleErrors:
    """The nominal execution: the execution robot as it is, no delay, no noise."""
    return SampleErrors(-1, np.ones(BODIES), np.zeros((BODIES, 2)), np.zeros((3, 2)), np.zeros((3, 2)), np.ones(6),
                        0.0, np.zeros((commands, 6)))


def draw_errors(cfg: RobustnessConfig, index: int, commands: int) -> SampleErrors:
    """Sample `index`'s errors, `commands` command periods of noise (module docstring)."""
    rng = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(index,)))

    def uniform(bound: float, shape) -> np.ndarray:
        return rng.uniform(-bound, bound, shape)

    mass = 1.0 + uniform(cfg.mass_pct, BODIES) / 100.0
    com = uniform(cfg.com_offset_m, (BODIES, 2))
    links = uniform(cfg.link_length_m, (3, 2))
    feet = uniform(cfg.foothold_m, (3, 2))
    gain = 1.0 + uniform(cfg.servo_gain_pct, 6) / 100.0
    delay = float(rng.uniform(0.0, cfg.command_delay_s))
    noise = rng.normal(0.0, 1.0, (commands, 6)) * cfg.angle_noise_rad
    return SampleErrors(index, mass, com, links, feet, gain, delay, noise)


def perturbed_robot(robot: Robot, errors: SampleErrors) -> Robot:
    """A copy of `robot` with the sample's masses, centres of mass and link lengths (`robot` is not changed)."""
    if errors.nominal:
        return robot
    model = pin.Model(robot.model)
    for body in range(BODIES):
        joint = body + 1
        inertia = model.inertias[joint]
        lever = inertia.lever + np.array([*errors.com_offset_m[body], 0.0])
        scale = errors.mass_scale[body]
        model.inertias[joint] = pin.Inertia(inertia.mass * scale, lever, inertia.inertia * scale)
    for leg in range(3):
        knee = model.getJointId(f"knee_{leg + 1}")
        placement = model.jointPlacements[knee].copy()
        placement.translation = placement.translation + np.array([errors.link_delta_m[leg, 0], 0.0, 0.0])
        model.jointPlacements[knee] = placement
        for name in (f"foot_{leg + 1}", f"foot_{leg + 1}_pin"):
            if not model.existFrame(name):
                continue
            frame = model.frames[model.getFrameId(name)]
            moved = frame.placement.copy()
            moved.translation = moved.translation + np.array([errors.link_delta_m[leg, 1], 0.0, 0.0])
            frame.placement = moved
            model.frames[model.getFrameId(name)] = frame
    return robot_from_model(model, robot.urdf_path)
