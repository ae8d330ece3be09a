"""The robot: Pinocchio model of `robot/tripod.urdf` on a planar base.

The URDF describes the robot only (trunk as root link). The planar base —
x, y translation in the wall plane and yaw about the wall normal — is added
here as a composite root joint PX·PY·RZ, which keeps the configuration space
Euclidean (nq = nv = 9, docs/model.md "Frames and coordinates"), so
collocation needs no Lie-group integration.

Everything geometric the rest of the package needs (hip placements, link
lengths, foot pin height, masses) is *read back from the loaded model*: edit
the URDF and the whole package follows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

DEFAULT_URDF = Path(__file__).resolve().parents[3] / "robot" / "tripod.urdf"
GRAVITY_W = np.array([0.0, -9.81, 0.0])  # m/s², in the wall plane (docs/model.md)
N_LEGS = 3
NQ = 9
BASE_DOF = 3
LEG_NAMES = (1, 2, 3)


@dataclass(frozen=True)
class LegGeometry:
    """Planar geometry of one leg, in the trunk frame (paper eq. 1, Table 1)."""

    hip_radius_m: float  # r = a / (2√3): trunk centre to hip
    hip_angle_rad: float  # θ1ⁱ: direction of the hip from the trunk centre
    thigh_m: float  # L1
    shank_m: float  # L2
    thigh_mass_kg: float
    shank_mass_kg: float
    q_index: int  # index of the hip angle in q; the knee follows it

    @property
    def hip_xy_m(self) -> np.ndarray:
        return self.hip_radius_m * np.array([np.cos(self.hip_angle_rad), np.sin(self.hip_angle_rad)])


@dataclass(frozen=True)
class Robot:
    """A loaded robot: the Pinocchio model plus names and geometry read from it.

    `model` is never mutated after loading; algorithms create their own `data`
    with `robot.model.createData()` (Pinocchio's model/data split).
    """

    model: pin.Model
    urdf_path: Path
    legs: tuple[LegGeometry, LegGeometry, LegGeometry]
    foot_frame_ids: tuple[int, int, int]
    body_height_m: float  # h: trunk plane above the wall
    trunk_mass_kg: float
    q_lower: np.ndarray  # joint limits, 6 joints, rad
    q_upper: np.ndarray
    v_max: np.ndarray  # rad/s
    tau_max: np.ndarray  # N·m

    @property
    def total_mass_kg(self) -> float:
        return float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def weight_N(self) -> float:
        return self.total_mass_kg * float(np.linalg.norm(self.model.gravity.linear))


def _planar_root_joint() -> pin.JointModelComposite:
    root = pin.JointModelComposite()
    root.addJoint(pin.JointModelPX())
    root.addJoint(pin.JointModelPY())
    root.addJoint(pin.JointModelRZ())
    return root


def load_robot(urdf_path: str | Path = DEFAULT_URDF, armature_kgm2: float = 0.0) -> Robot:
    """Load the URDF onto a planar base with gravity (0, −9.81, 0) m/s².

    The root joint is placed at z = h, where h is read from the foot pins, so
    the trunk moves in the plane z = h and the feet touch the wall z = 0.
    `armature_kgm2` is each actuated joint's reflected rotor inertia (gear ratio² × rotor inertia), put in
    Pinocchio's `model.armature`: RNEA, CRBA and ABA then add it to the joint's diagonal of M, so every
    layer (baseline, optimum, verification, simulation) sees the same actuator.
    """
    urdf_path = Path(urdf_path)
    if not urdf_path.is_file():
        raise FileNotFoundError(f"robot.urdf: no such file: {urdf_path}")
    model = pin.buildModelFromUrdf(str(urdf_path), _planar_root_joint())
    if model.nq != NQ or model.nv != NQ:
        raise ValueError(f"robot.urdf: expected 6 revolute joints (nq = 9 with the base), got nq = {model.nq}")
    model.gravity.linear = GRAVITY_W.copy()
    armature = np.zeros(model.nv)
    armature[BASE_DOF:] = armature_kgm2  # the planar base is not actuated: no rotor on it
    model.armature = armature

    _, _, h = _read_legs(model)
    placement = model.jointPlacements[1].copy()
    placement.translation = np.array([0.0, 0.0, h])
    model.jointPlacements[1] = placement
    return robot_from_model(model, urdf_path)


def _read_legs(model: pin.Model) -> tuple[tuple[LegGeometry, ...], tuple[int, ...], float]:
    """Each leg's geometry, the foot frames and the foot pins' length h, read from a loaded model."""
    legs = []
    foot_ids = []
    heights = []
    for i in LEG_NAMES:
        hip = model.getJointId(f"hip_{i}")
        knee = model.getJointId(f"knee_{i}")
        foot = model.getFrameId(f"foot_{i}")
        if foot >= len(model.frames) or hip >= model.njoints or knee >= model.njoints:
            raise ValueError(f"robot.urdf: leg {i} needs joints hip_{i}, knee_{i} and link foot_{i}")
        hip_placement = model.jointPlacements[hip]
        knee_placement = model.jointPlacements[knee]
        foot_placement = model.frames[foot].placement  # relative to the knee joint
        hip_xy = hip_placement.translation[:2]
        legs.append(
            LegGeometry(
                hip_radius_m=float(np.linalg.norm(hip_xy)),
                hip_angle_rad=float(np.arctan2(hip_xy[1], hip_xy[0])),
                thigh_m=float(knee_placement.translation[0]),
                shank_m=float(foot_placement.translation[0]),
                thigh_mass_kg=float(model.inertias[hip].mass),
                shank_mass_kg=float(model.inertias[knee].mass),
                q_index=int(model.joints[hip].idx_q),
            )
        )
        foot_ids.append(int(foot))
        heights.append(-float(foot_placement.translation[2]))
    h = heights[0]
    if not np.allclose(heights, h):
        raise ValueError(f"robot.urdf: the foot pins differ in length: {heights}")
    return tuple(legs), tuple(foot_ids), h


def robot_from_model(model: pin.Model, urdf_path: Path) -> Robot:
    """The `Robot` of a model on the planar base (`load_robot`'s, or a copy of it with other links or masses):
    its geometry, masses and limits read back from the model."""
    legs, foot_ids, h = _read_legs(model)
    return Robot(
        model=model,
        urdf_path=urdf_path,
        legs=legs,
        foot_frame_ids=foot_ids,
        body_height_m=h,
        trunk_mass_kg=float(model.inertias[1].mass),
        q_lower=np.array(model.lowerPositionLimit[BASE_DOF:]),
        q_upper=np.array(model.upperPositionLimit[BASE_DOF:]),
        v_max=np.array(model.velocityLimit[BASE_DOF:]),
        tau_max=np.array(model.effortLimit[BASE_DOF:]),
    )


def joint_cols(leg: int) -> slice:
    """Hip and knee of leg `leg` (1–3) in a 6-vector of joint quantities (τ, limits): hip1, knee1, hip2, …"""
    return slice(2 * (leg - 1), 2 * leg)


def joint_rows(leg: int) -> slice:
    """Hip and knee of leg `leg` (1–3) in the 9-vector q, v or a (after the planar base x_b, y_b, θ_b)."""
    return slice(BASE_DOF + 2 * (leg - 1), BASE_DOF + 2 * leg)
