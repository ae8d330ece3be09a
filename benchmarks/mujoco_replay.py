"""The headline optimum replayed in MuJoCo beside our own forward simulation (a second physics engine).

Run: `make mujoco` (installs the `mujoco` extra into .venv), or
`.venv/bin/python benchmarks/mujoco_replay.py [CONFIG]` (default `experiments/optimal_gait.toml`; about a
minute on 2 cores). docs/peers.md "A second engine: MuJoCo" has the table and explains every difference.

What is compared. Our optimum is solved as `tripod-opt run` solves it. Both engines are then fed the planned
torques (`checks.simulate.planned_torques`: least Σ τ² contact forces on the plan) with the stance feet held on
their footholds, each phase started from the planned state and restarted from the plan every 0.1 s, as our
forward simulation does (`simulate_gaits(..., restarts=(0.1,))`): open loop the gait is unstable (eigenvalues up
to ≈ 47 /s in the swings of legs 1 and 2), and the restarts keep both engines near the plan, so that what differs
is the engines. Ours: Pinocchio's rigid-body dynamics, the feet pinned exactly (a KKT system with Baumgarte
terms that act on drift only), RK4 with the torque exact at each stage, 1 ms. MuJoCo: the model of
`mujoco_model.py` from the URDF, the feet held by `connect` equalities switched per phase (`eq_active`), which
MuJoCo solves as soft constraints (`solref`, `solimp`), torque motors fed the planned torque at each step's
midpoint and held over the step, its RK4 or Euler integrator.

Per MuJoCo setting the table gives, against ours over every sample of the cycle: the largest joint and trunk
differences (and the joint one in % of the largest joint excursion of the cycle), the largest contact-force
difference (and in % of the largest planned force), the largest difference of the ZMP margin on the support line
(mm, and in % of the support line's length) and the smallest margin each engine gives, and how far MuJoCo lets a
stance foot leave its foothold (the soft constraints' give). The settings shrink MuJoCo's step and stiffen its
constraints, so that the part of the difference each causes shows as it shrinks.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mujoco_model import TripodModel, build_model, check_against_pinocchio
from tripod_opt.analysis.stability import trajectory_zmp
from tripod_opt.checks.simulate import planned_torques, simulate_gaits
from tripod_opt.cli import console_ipopt
from tripod_opt.config.load import load_config, replace_section
from tripod_opt.experiment import Log, prepare, run_optimal
from tripod_opt.model.robot import BASE_DOF, Robot
from tripod_opt.motion.gait import Gait

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "optimal_gait.toml"
RESTART_S = 0.1
OURS_DT_S = 1e-3
SWITCH_EPS_S = 1e-12  # left-sided samples at a step's end, as checks/simulate.py takes them


@dataclass(frozen=True)
class Setting:
    """One MuJoCo configuration of the table."""

    label: str
    timestep_s: float
    integrator: str = "RK4"
    solref: tuple[float, float] | None = None  # None: MuJoCo's default (0.02 s, damping ratio 1)
    solimp: tuple[float, ...] | None = None  # None: MuJoCo's default (0.9, 0.95, 0.001, 0.5, 2)


STIFF_IMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
SETTINGS = (
    Setting("default: RK4 1 ms, solref 0.02 s, solimp 0.9-0.95", 1e-3),
    Setting("Euler 1 ms (MuJoCo's default integrator)", 1e-3, "Euler"),
    Setting("RK4 0.25 ms", 2.5e-4),
    Setting("solimp 0.9999 (MuJoCo's stiffest)", 1e-3, solimp=STIFF_IMP),
    Setting("solref 2 ms, solimp 0.9999", 1e-3, solref=(0.002, 1.0), solimp=STIFF_IMP),
    Setting("Euler 1 ms, solref 2 ms, solimp 0.9999", 1e-3, "Euler", solref=(0.002, 1.0), solimp=STIFF_IMP),
    Setting("Euler 0.25 ms, solref 0.5 ms, solimp 0.9999", 2.5e-4, "Euler", solref=(0.0005, 1.0), solimp=STIFF_IMP),
    Setting("RK4 0.25 ms, solref 2 ms, solimp 0.9999", 2.5e-4, solref=(0.002, 1.0), solimp=STIFF_IMP),
    Setting("RK4 0.25 ms, solref 0.5 ms, solimp 0.9999", 2.5e-4, solref=(0.0005, 1.0), solimp=STIFF_IMP),
    Setting("RK4 0.1 ms, solref 0.2 ms, solimp 0.9999", 1e-4, solref=(0.0002, 1.0), solimp=STIFF_IMP),
)


@dataclass(frozen=True)
class Replay:
    """Samples of every phase, in the layout of `checks.simulate.SimulationResult` (a switch time twice)."""

    t: np.ndarray  # (K,)
    q: np.ndarray  # (K, 9)
    forces: np.ndarray  # (K, 3, 2) force of the wall on each foot, world (x, y)
    drift_m: np.ndarray  # (K,) largest distance of a stance foot from its foothold
    swing_leg: np.ndarray  # (K,)
    footholds: np.ndarray  # (K, 3, 2)
    phase: np.ndarray  # (K,)


def _phase_grid(start_s: float, duration_s: float, dt_s: float) -> tuple[np.ndarray, float]:
    """Step starts and the step of a phase (the same grid as checks/simulate.py at `dt_s`)."""
    n = max(1, int(round(duration_s / dt_s)))
    h = duration_s / n
    return start_s + h * np.arange(n), h


def _wall_forces(robot: Robot, pin_data, q: np.ndarray, qfrc_constraint: np.ndarray, stance: list[int]) -> np.ndarray:
    """The (x, y) wall forces on the stance feet whose Jacobian-transpose sum is MuJoCo's constraint force
    (least squares over the nine coordinates; exact when the force is a sum of foot forces)."""
    import pinocchio as pin

    forces = np.zeros((3, 2))
    if not stance:
        return forces
    pin.computeJointJacobians(robot.model, pin_data, q)
    pin.updateFramePlacements(robot.model, pin_data)
    jac = np.vstack([pin.getFrameJacobian(robot.model, pin_data, robot.foot_frame_ids[leg - 1],
                                          pin.LOCAL_WORLD_ALIGNED)[:2] for leg in stance])
    solution = np.linalg.lstsq(jac.T, qfrc_constraint, rcond=None)[0]
    forces[[leg - 1 for leg in stance]] = solution.reshape(-1, 2)
    return forces


def replay_mujoco(robot: Robot, gait: Gait, motion, tm: TripodModel, dt_s: float) -> Replay:
    """Every phase in MuJoCo under the planned torques, restarted from the plan every RESTART_S."""
    import pinocchio as pin

    model, data = tm.model, mujoco.MjData(tm.model)
    pin_data = robot.model.createData()
    out_t, out_q, out_f, out_drift, out_swing, out_feet, out_phase = [], [], [], [], [], [], []
    for phase in gait.phases:
        starts, h = _phase_grid(phase.start_s, phase.duration_s, dt_s)
        n = starts.size
        ends = starts + h
        ends[-1] = phase.end_s
        samples = np.concatenate([starts + SWITCH_EPS_S, starts + 0.5 * h, ends - SWITCH_EPS_S, [phase.start_s]])
        plan = motion(samples)
        tau, _ = planned_torques(robot, plan)
        tau_r, tau_m, tau_l = tau[:n], tau[n:2 * n], tau[2 * n:3 * n]
        stance = list(phase.stance_legs) if phase.is_swing else [1, 2, 3]
        data.eq_active[:] = 0
        for leg in stance:  # a leg stands on its old foothold before its swing, on the new one after
            swung = any(p.swing_leg == leg and p.end_s <= phase.start_s + 1e-12 for p in gait.phases)
            data.eq_active[tm.stance_eq[(leg, int(swung))]] = 1
        every = max(1, int(round(RESTART_S / h)))
        q_rows, f_rows = [plan.q[-1]], []
        for k in range(n):
            if k % every == 0:  # the plan's state: the exact phase start, then the right-sided sample
                tm.set_state(data, plan.q[-1] if k == 0 else plan.q[k], plan.v[-1] if k == 0 else plan.v[k])
            data.ctrl[:] = tau_r[k]
            mujoco.mj_forward(model, data)
            q_now, _ = tm.state(data)
            f_rows.append(_wall_forces(robot, pin_data, q_now, data.qfrc_constraint[tm.dof_of], stance))
            data.ctrl[:] = tau_m[k]
            mujoco.mj_step(model, data)
            q_rows.append(tm.state(data)[0])
        data.ctrl[:] = tau_l[-1]
        mujoco.mj_forward(model, data)
        f_rows.append(_wall_forces(robot, pin_data, q_rows[-1], data.qfrc_constraint[tm.dof_of], stance))
        q_phase = np.array(q_rows)
        drift = np.zeros(n + 1)
        for k, qk in enumerate(q_phase):
            pin.framesForwardKinematics(robot.model, pin_data, qk)
            feet = np.array([pin_data.oMf[f].translation[:2] for f in robot.foot_frame_ids])
            drift[k] = max(np.linalg.norm(feet[leg - 1] - phase.footholds_start_m[leg - 1]) for leg in stance)
        out_t.append(np.append(starts, phase.end_s))
        out_q.append(q_phase)
        out_f.append(np.array(f_rows))
        out_drift.append(drift)
        out_swing.append(np.full(n + 1, phase.swing_leg))
        out_feet.append(np.repeat(phase.footholds_start_m[None], n + 1, axis=0))
        out_phase.append(np.full(n + 1, phase.index))
    cat = np.concatenate
    return Replay(cat(out_t), cat(out_q), cat(out_f), cat(out_drift), cat(out_swing), cat(out_feet), cat(out_phase))


def compare(ours, replay: Replay, gait: Gait) -> dict[str, float]:
    """The table's row: MuJoCo against ours, sample by sample."""
    joint = np.abs(replay.q[:, BASE_DOF:] - ours.q[:, BASE_DOF:]).max()
    excursion = (ours.planned_q[:, BASE_DOF:].max(axis=0) - ours.planned_q[:, BASE_DOF:].min(axis=0)).max()
    trunk = np.linalg.norm(replay.q[:, :2] - ours.q[:, :2], axis=1).max()
    yaw = np.abs(replay.q[:, 2] - ours.q[:, 2]).max()
    force = np.linalg.norm(replay.forces - ours.contact_forces, axis=-1).max()
    scale = np.linalg.norm(ours.planned_forces, axis=-1).max()
    z_mj = trajectory_zmp(replay.swing_leg, replay.footholds, replay.forces)
    z_ours = trajectory_zmp(replay.swing_leg, replay.footholds, ours.contact_forces)
    swing = np.isfinite(z_ours.margin_m) & np.isfinite(z_mj.margin_m)
    margin = np.abs(z_mj.margin_m[swing] - z_ours.margin_m[swing]).max()
    return {"joint_rad": joint, "joint_pct": 100 * joint / excursion, "trunk_m": trunk, "yaw_rad": yaw,
            "force_N": force, "force_pct": 100 * force / scale, "zmp_mm": 1e3 * margin,
            "zmp_pct": 100 * margin / np.nanmin(z_ours.length_m[swing]),
            "min_margin_mj_mm": 1e3 * np.nanmin(z_mj.margin_m[swing]),
            "min_margin_ours_mm": 1e3 * np.nanmin(z_ours.margin_m[swing]), "drift_m": replay.drift_m.max()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("config", nargs="?", default=str(EXPERIMENT))
    args = parser.parse_args(argv)
    cfg = console_ipopt(replace_section(load_config(args.config), "output", simulate=False), verbose=False)
    prep = prepare(cfg)
    start = time.perf_counter()
    optimal = run_optimal(cfg, prep, Log(echo=None))
    if not optimal.solved:
        print(f"no optimum: {optimal.message}")
        return 1
    print(f"optimum of {Path(args.config).name}: {optimal.entry['solver']['status']}, "
          f"{optimal.entry['solver']['iterations']} iterations ({time.perf_counter() - start:.1f} s)")
    start = time.perf_counter()
    (ours,) = simulate_gaits(prep.robot, prep.gait, optimal.motion, dt_s=OURS_DT_S, restarts=(RESTART_S,))
    print(f"ours: RK4 {OURS_DT_S * 1e3:g} ms, restarted every {RESTART_S:g} s ({time.perf_counter() - start:.1f} s); "
          f"against the plan: joints {ours.joint_error_rad.max():.2e} rad")
    tm = build_model(prep.robot.urdf_path, prep.gait.footholds_m, prep.gait.stride_m, prep.robot.body_height_m, 1e-3)
    same = check_against_pinocchio(tm, prep.robot)
    print("MuJoCo against Pinocchio at 20 random states (relative): mass matrix {mass_matrix:.1e}, bias forces "
          "{bias:.1e}; feet {feet_m:.1e} m".format(**same))
    if max(same.values()) > 1e-9:
        print("the two engines do not model the same robot: stopping")
        return 1
    # each setting is compared with ours on ours' 1 ms grid: a smaller step's replay is sampled back onto it
    header = ("MuJoCo setting", "joints rad", "% exc.", "trunk m", "yaw rad", "forces N", "% max", "ZMP margin mm",
              "% line", "min margin mm (MuJoCo / ours)", "foot drift m", "s")
    print("\n| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for setting in SETTINGS:
        start = time.perf_counter()
        tm = build_model(prep.robot.urdf_path, prep.gait.footholds_m, prep.gait.stride_m, prep.robot.body_height_m,
                         setting.timestep_s, setting.integrator, setting.solref, setting.solimp)
        replay = replay_mujoco(prep.robot, prep.gait, optimal.motion, tm, setting.timestep_s)
        replay = _onto(replay, ours)
        row = compare(ours, replay, prep.gait)
        print(f"| {setting.label} | {row['joint_rad']:.2e} | {row['joint_pct']:.3f} | {row['trunk_m']:.2e} | "
              f"{row['yaw_rad']:.2e} | {row['force_N']:.2e} | {row['force_pct']:.2f} | {row['zmp_mm']:.3f} | "
              f"{row['zmp_pct']:.3f} | {row['min_margin_mj_mm']:.3f} / {row['min_margin_ours_mm']:.3f} | "
              f"{row['drift_m']:.2e} | {time.perf_counter() - start:.1f} |")
        sys.stdout.flush()
    return 0


def _onto(replay: Replay, ours) -> Replay:
    """The samples of `replay` at ours' times, phase by phase: a step of ours is a whole number of MuJoCo's."""
    rows = []
    for p in np.unique(ours.phase):
        mine, theirs = np.flatnonzero(replay.phase == p), np.flatnonzero(ours.phase == p)
        ratio, rest = divmod(mine.size - 1, theirs.size - 1)
        if rest:
            raise ValueError(f"phase {p}: {mine.size - 1} MuJoCo steps are not a multiple of ours, {theirs.size - 1}")
        rows.append(mine[::ratio])
    rows = np.concatenate(rows)
    return Replay(*(getattr(replay, f.name)[rows] for f in dataclasses.fields(Replay)))


if __name__ == "__main__":
    raise SystemExit(main())
