"""The tripod in MuJoCo, built from `robot/tripod.urdf` (benchmarks/mujoco_replay.py uses it).

MuJoCo reads the URDF itself (`mujoco.MjSpec.from_file`); this module then makes it the robot of
docs/model.md:

- the planar base: slide x, slide y and hinge z joints on the trunk, in that order (Pinocchio's composite root
  PX·PY·RZ: the trunk's pose is Trans(x, y)·Rz(θ) about its own origin), the trunk at z = h, the height of the
  foot pins read from the URDF as `tripod_opt.model.robot.load_robot` does;
- gravity (0, −9.81, 0) m/s², in the wall plane;
- the rods' inertia about their own axis, 0 in the URDF (slender rods), set to 1e-12 kg m²: MuJoCo needs a
  positive-definite inertia, and with every joint about z no body turns about its x axis, so the value never
  enters the dynamics;
- no joint limits (the forward simulation of `tripod_opt.checks.simulate` has none: the plan keeps them) and no
  contacts between the robot's own geometry (the URDF's visuals are cylinders that touch at the joints);
- a site at each foot (the `foot_<i>` link, the pin's tip on the wall), and per leg one `connect` equality to
  each of its two footholds (before and after its swing); `eq_active` switches them per phase;
- a torque motor on each of the six joints, unlimited (the plan keeps the URDF's effort limits).

Joint angles are read and written by name, so MuJoCo's qpos order never has to match ours.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

ROD_AXIAL_INERTIA_KGM2 = 1e-12
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
JOINTS = ("hip_1", "knee_1", "hip_2", "knee_2", "hip_3", "knee_3")


@dataclass(frozen=True)
class TripodModel:
    """A compiled MuJoCo model of the tripod and where our coordinates are in it."""

    model: mujoco.MjModel
    qpos_of: np.ndarray  # (9,) index in qpos of our q = (x_b, y_b, θ_b, hip_1, knee_1, …)
    dof_of: np.ndarray  # (9,) index in qvel
    foot_sites: tuple[int, int, int]
    stance_eq: dict[tuple[int, int], int]  # (leg 1–3, 0 before its swing / 1 after) → equality id

    def set_state(self, data: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
        data.qpos[self.qpos_of] = q
        data.qvel[self.dof_of] = v

    def state(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return data.qpos[self.qpos_of].copy(), data.qvel[self.dof_of].copy()


def build_model(urdf: Path, footholds_m: np.ndarray, stride_m: float, pin_height_m: float, timestep_s: float,
                integrator: str = "RK4", solref: tuple[float, float] | None = None,
                solimp: tuple[float, ...] | None = None) -> TripodModel:
    """The model with its two footholds per leg (`footholds_m` (3, 2) at t = 0, the second `stride_m` above).

    `solref` and `solimp` are the equality constraints' softness (MuJoCo's defaults when None: a 20 ms time
    constant, critical damping, impedance 0.9–0.95); `integrator`: "RK4", "Euler", "implicitfast"."""
    spec = mujoco.MjSpec.from_file(str(urdf))
    spec.option.gravity = [0.0, -9.81, 0.0]
    spec.option.timestep = timestep_s
    spec.option.integrator = {"RK4": mujoco.mjtIntegrator.mjINT_RK4, "Euler": mujoco.mjtIntegrator.mjINT_EULER,
                              "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[integrator]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    trunk = spec.body("trunk")
    trunk.pos = [0.0, 0.0, pin_height_m]
    for name, kind, axis in zip(BASE_JOINTS, (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_SLIDE,
                                              mujoco.mjtJoint.mjJNT_HINGE), np.eye(3)):
        trunk.add_joint(name=name, type=kind, axis=axis.tolist())
    for body in spec.bodies:
        if body.name.startswith(("thigh_", "shank_")):
            inertia = np.array(body.fullinertia, float)
            inertia[0] = max(inertia[0], ROD_AXIAL_INERTIA_KGM2)
            body.fullinertia = inertia.tolist()
    for joint in spec.joints:
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    for name in JOINTS:
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE)
    world = spec.worldbody
    for leg in (1, 2, 3):
        spec.body(f"foot_{leg}").add_site(name=f"foot_{leg}", pos=[0.0, 0.0, 0.0])
        for after in (0, 1):
            x, y = footholds_m[leg - 1] + np.array([0.0, after * stride_m])
            world.add_site(name=f"foothold_{leg}_{after}", pos=[float(x), float(y), 0.0])
            eq = spec.add_equality(name=f"stance_{leg}_{after}", type=mujoco.mjtEq.mjEQ_CONNECT,
                                   objtype=mujoco.mjtObj.mjOBJ_SITE, name1=f"foot_{leg}",
                                   name2=f"foothold_{leg}_{after}", active=False)
            if solref is not None:
                eq.solref = list(solref)
            if solimp is not None:
                eq.solimp = list(solimp)
    model = spec.compile()
    names = (*BASE_JOINTS, *JOINTS)
    joint_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    actuators = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in JOINTS]
    if actuators != list(range(6)):
        raise ValueError(f"mujoco_model: actuators out of order: {actuators}")
    return TripodModel(
        model=model,
        qpos_of=np.array([model.jnt_qposadr[j] for j in joint_ids]),
        dof_of=np.array([model.jnt_dofadr[j] for j in joint_ids]),
        foot_sites=tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"foot_{leg}") for leg in (1, 2, 3)),
        stance_eq={(leg, after): mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"stance_{leg}_{after}")
                   for leg in (1, 2, 3) for after in (0, 1)},
    )


def check_against_pinocchio(tm: TripodModel, robot, samples: int = 20, seed: int = 0) -> dict[str, float]:
    """The largest relative differences between MuJoCo's and Pinocchio's mass matrix, bias forces (Coriolis,
    centrifugal, gravity: `mj_rne` without acceleration against `rnea(q, v, 0)`) and foot positions at random
    states: the same robot in both engines, or the replay means nothing."""
    import pinocchio as pin

    model, data, pin_data = tm.model, mujoco.MjData(tm.model), robot.model.createData()
    rng = np.random.default_rng(seed)
    worst = {"mass_matrix": 0.0, "bias": 0.0, "feet_m": 0.0}
    column = np.zeros(model.nv)
    for _ in range(samples):
        q, v = rng.uniform(-1.0, 1.0, 9), rng.uniform(-1.0, 1.0, 9)
        tm.set_state(data, q, v)
        mujoco.mj_forward(model, data)
        bias = np.zeros(model.nv)
        mujoco.mj_rne(model, data, 0, bias)
        mass = np.zeros((9, 9))
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        gravity = np.zeros(model.nv)
        mujoco.mj_rne(model, data, 0, gravity)
        for i, dof in enumerate(tm.dof_of):  # M e_i = rne(q, 0, e_i) − rne(q, 0, 0)
            data.qacc[:] = 0.0
            data.qacc[dof] = 1.0
            mujoco.mj_rne(model, data, 1, column)
            mass[:, i] = (column - gravity)[tm.dof_of]
        ref_mass = pin.crba(robot.model, pin_data, q)
        ref_mass = np.triu(ref_mass) + np.triu(ref_mass, 1).T
        ref_bias = pin.rnea(robot.model, pin_data, q, v, np.zeros(9))
        pin.framesForwardKinematics(robot.model, pin_data, q)
        feet = np.array([pin_data.oMf[f].translation for f in robot.foot_frame_ids])
        worst["mass_matrix"] = max(worst["mass_matrix"], np.abs(mass - ref_mass).max() / np.abs(ref_mass).max())
        worst["bias"] = max(worst["bias"], np.abs(bias[tm.dof_of] - ref_bias).max() / np.abs(ref_bias).max())
        worst["feet_m"] = max(worst["feet_m"], np.abs(data.site_xpos[list(tm.foot_sites)] - feet).max())
    return worst
