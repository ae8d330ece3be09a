"""What the execution costs: the time per sample, and which model error makes the samples fail.

Run: `.venv/bin/python benchmarks/execution.py` (`--samples N`, default 200, 0 skips section 3; `--errors K`:
also the per-error table with K samples each, default 0: skipped; `--steps`: also the nominal executions at 2, 1
and 0.5 ms).

0. The position servos' fastest closed-loop poles, with and without the rotor inertia (what sets the RK4 step).
1. The plans: the baseline and the headline optimum of `experiments/robust_gait.toml` (IPOPT, a few seconds).
2. One chunk of 50 samples of each gait in this process, as a worker runs it: the time per sample and gait, and
   how it splits between the integration (`rollout.execute`) and the verdicts (the grip analysis at every
   record, `outcome.assess`).
3. The experiment's Monte Carlo as a run does it (`execution.stage.execute_gaits`): N samples × 2 gaits on a
   local Dask cluster of `robustness.workers` (2) processes; the wall time, to be compared with the issue's
   target of 200 samples × 2 gaits in 3 minutes on 2 cores, and the worker time per sample and gait.
4. With `--errors K`: the optimum of the design study's base (15 mm margin, joints 50 mrad inside their limits)
   executed on K samples with every error of the default model, then with one at a time, by the position servos
   and by the LQR at three angle tolerances (the default 0.1 rad, 0.05, 0.01): the successes and the commonest
   first failure of each.

Times are wall-clock on this machine; the load average is printed at the start and the end.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections import Counter
from pathlib import Path

from tripod_opt.analysis.metrics import analyse_gait
from tripod_opt.config.load import load_config, replace_section
from tripod_opt.execution.errors import draw_errors, perturbed_robot
from tripod_opt.execution.outcome import assess
from tripod_opt.execution.plan import Plan, execution_grid
from tripod_opt.execution.rollout import execute
from tripod_opt.execution.stage import actuation_of, execute_gaits, robot_of
from tripod_opt.experiment import Log, prepare, run_optimal
from tripod_opt.motion.baseline import baseline_trajectory

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "robust_gait.toml"
ERRORS = ("mass_pct", "com_offset_m", "link_length_m", "foothold_m", "servo_gain_pct", "command_delay_s",
          "angle_noise_rad")


def plans(cfg):
    prep = prepare(cfg)
    traj = baseline_trajectory(prep.robot, prep.baseline_gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                               cfg.output.dt_s)
    optimal = run_optimal(cfg, prep, Log(echo=None))
    return prep, {"baseline": (prep.baseline_gait, analyse_gait(prep.robot, "baseline", traj)),
                  "optimal": (prep.gait, optimal.analysis)}


def servo_poles(cfg, prep, runs) -> None:
    """The position servos' closed loop linearised at mid-swing of each of the baseline's phases (the servo's PD
    as state feedback on `linearise`'s A, B): its fastest poles, with and without the rotor inertia, which set
    the RK4 step (RK4 is stable for |hλ| below about 2.8 on the real axis)."""
    import numpy as np
    import pinocchio as pin

    from tripod_opt.analysis.servo import servo_spec
    from tripod_opt.execution.linearise import ConstrainedDynamicsJacobian
    from tripod_opt.execution.servo_loop import servo_loop
    from tripod_opt.model.robot import load_robot

    print("\n0. the position servos' fastest closed-loop poles at mid-swing of the baseline's phases")
    gait, analysis = runs["baseline"]
    for armature in (0.0, cfg.execution.armature_kgm2):
        robot = load_robot(prep.robot.urdf_path, armature)
        loop = servo_loop(cfg.execution, servo_spec(cfg.servo, robot))
        gain = np.zeros((6, 18))
        gain[:, 3:9], gain[:, 12:] = -np.diag(loop.kp_Nm_rad), -np.diag(loop.kd_Nms_rad)
        jacobian, data, fastest = ConstrainedDynamicsJacobian(robot), robot.model.createData(), []
        for phase in gait.phases:
            rows = np.flatnonzero(analysis.traj.phase == phase.index)
            k = rows[rows.size // 2]
            q = analysis.traj.q[k]
            pin.framesForwardKinematics(robot.model, data, q)
            feet = np.stack([data.oMf[f].translation[:2] for f in robot.foot_frame_ids])
            lin = jacobian(q, analysis.traj.v[k], analysis.torques.tau[k], phase.stance_legs, feet)
            poles = np.linalg.eigvals(lin.A + lin.B @ gain)
            fastest.append(poles[np.argmax(np.abs(poles))])
        print(f"   armature {armature:g} kg m²: " + ", ".join(f"{p.real:.0f}{p.imag:+.0f}j /s" for p in fastest)
              + f"; RK4 stable below {2.8 / max(abs(p) for p in fastest) * 1e3:.2f} ms")


def step_convergence(cfg, prep, runs) -> None:
    """The nominal executions at 2, 1 and 0.5 ms: their largest tracking error and smallest ZMP margin."""
    print("\n0b. the nominal executions against the RK4 step")
    for dt in (2e-3, 1e-3, 5e-4):
        c = replace_section(cfg, "execution", dt_s=dt)
        c = replace_section(c, "robustness", samples=0)
        gaits = execute_gaits(c, prep.robot, runs, lambda line: None).gaits
        print(f"   {dt * 1e3:g} ms: " + "; ".join(
            f"{name} largest joint error {g.nominal_record['max_tracking_error_rad'] * 1e3:.2f} mrad, grip need "
            f"{g.nominal_record['grip_need_N']:.3f} N" for name, g in gaits.items()))


def chunk_time(cfg, prep, runs) -> None:
    print("\n2. one chunk of 50 samples in this process: the integration, then the verdicts")
    robot = robot_of(cfg, prep.robot)
    for name, (gait, analysis) in runs.items():
        plan = Plan.of(name, gait, analysis)
        grid = execution_grid(gait, cfg.execution.command_period_s, cfg.execution.dt_s)
        record_every = max(1, int(round(cfg.output.dt_s / grid.step)))
        actuation = actuation_of(cfg, robot, plan, grid)
        errors = [draw_errors(cfg.robustness, k, grid.command_t.size) for k in range(50)]
        robots = [perturbed_robot(robot, e) for e in errors]
        start, cpu = time.perf_counter(), time.process_time()
        executed = execute(plan, grid, actuation, robots, errors, record_every, cfg.execution.max_saturation_s)
        middle = time.perf_counter()
        for r, run, e in zip(robots, executed, errors):
            assess(plan, r, run, e, cfg.grip)
        end, cpu_end = time.perf_counter(), time.process_time()
        print(f"   {name:9s}: {(end - start) / 50:.3f} s per sample ({(cpu_end - cpu) / 50:.3f} s of CPU): "
              f"integration {(middle - start) / 50:.3f} s, verdicts with the grip {(end - middle) / 50:.3f} s "
              f"({grid.steps} RK4 steps of {grid.step * 1e3:g} ms, {executed[0].t.size} records checked)")


def monte_carlo(cfg, prep, runs, samples: int) -> None:
    cfg = replace_section(cfg, "robustness", samples=samples)
    print(f"\n3. the run's Monte Carlo: {samples} samples × 2 gaits on {cfg.robustness.workers} Dask workers")
    start = time.perf_counter()
    result = execute_gaits(cfg, prep.robot, runs, lambda line: None)
    wall = time.perf_counter() - start
    entry = result.summary
    print(f"   wall {wall:.1f} s (target: 180 s for 200 × 2 on 2 cores), worker time per sample and gait "
          f"{entry['worker_time_per_sample_s']:.3f} s, CPU {entry['cpu_time_per_sample_s']:.3f} s")
    for name, g in entry["gaits"].items():
        print(f"   {name:9s}: {g['successes']} of {g['samples']} succeed, first failures {g['first_failures']}")


def per_error(cfg, samples: int) -> None:
    print(f"\n4. one error at a time, {samples} samples each, the design study's base (margin 15 mm, joint buffer "
          "50 mrad)")
    cfg = replace_section(cfg, "stability", zmp_margin_m=0.015)
    cfg = dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, limit_buffer_rad=0.05))
    prep = prepare(cfg)
    optimal = run_optimal(cfg, prep, Log(echo=None))
    runs = {"optimal": (prep.gait, optimal.analysis)}
    settings = (("position", {}), ("torque", {}), ("torque, tol 0.05", {"lqr_angle_tolerance_rad": 0.05}),
                ("torque, tol 0.01", {"lqr_angle_tolerance_rad": 0.01}))
    print(f"   {'error alone':16s}" + "".join(f"{label:>30s}" for label, _ in settings))
    for error in ("none (all)", *ERRORS):
        cells = []
        for label, changes in settings:
            mode = label.split(",")[0]
            c = replace_section(cfg, "execution", mode=mode, **changes)
            kept = {} if error == "none (all)" else {e: 0.0 for e in ERRORS if e != error}
            c = replace_section(c, "robustness", samples=samples, workers=1, **kept)
            records = execute_gaits(c, prep.robot, runs, lambda line: None).gaits["optimal"].records
            first = Counter(r["failure"]["kind"] for r in records if r["failure"])
            ok = sum(r["success"] for r in records)
            cells.append(f"{ok:3d}/{samples} ok, " + (", ".join(f"{k} {n}" for k, n in first.most_common(1))
                                                       or "-"))
        print(f"   {error:16s}" + "".join(f"{cell:>30s}" for cell in cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--errors", type=int, default=0)
    parser.add_argument("--steps", action="store_true", help="also the nominal executions at 2, 1 and 0.5 ms")
    args = parser.parse_args()
    print(f"load average at the start: {os.getloadavg()}")
    cfg = load_config(EXPERIMENT)
    cfg = replace_section(cfg, "output", simulate=False, figures=False, animation=False)
    cfg = replace_section(cfg, "ocp", ipopt={**cfg.ocp.ipopt, "print_level": 0})
    start = time.perf_counter()
    prep, runs = plans(cfg)
    print(f"1. plans: {time.perf_counter() - start:.1f} s")
    servo_poles(cfg, prep, runs)
    if args.steps:
        step_convergence(cfg, prep, runs)
    chunk_time(cfg, prep, runs)
    if args.samples:
        monte_carlo(cfg, prep, runs, args.samples)
    if args.errors:
        per_error(cfg, args.errors)
    print(f"\nload average at the end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
