"""What the execution costs: the time per sample, and which model error makes the samples fail.

Run: `.venv/bin/python benchmarks/execution.py` (`--samples N`, default 200; `--errors K`: also the per-error
table with K samples each, default 0: skipped).

1. The plans: the baseline and the headline optimum of `experiments/robust_gait.toml` (IPOPT, a few seconds).
2. One chunk of 50 samples of each gait in this process (`execution.monte_carlo.run_job`): the worker time per
   sample and gait, and how it splits between the integration (`rollout.execute`) and the verdicts (the grip
   analysis at every record, `outcome.assess`).
3. The experiment's Monte Carlo as a run does it (`execution.stage.execute_gaits`): N samples × 2 gaits on a
   local Dask cluster of `robustness.workers` (2) processes; the wall time, to be compared with the issue's
   target of 200 samples × 2 gaits in 3 minutes on 2 cores, and the worker time per sample and gait.
4. With `--errors K`: the optimum of the design study's base (15 mm margin, joints 50 mrad inside their limits)
   executed on K samples with one error of the default model at a time, in both modes and with the stiff LQR
   (lqr_angle_tolerance_rad = 0.01) beside the default: the success rate and the commonest failure of each.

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
from tripod_opt.config import load_config, replace_section
from tripod_opt.execution.monte_carlo import ExecutionJob, run_job
from tripod_opt.execution.plan import Plan, execution_grid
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


def chunk_time(cfg, prep, runs) -> None:
    print("\n2. one chunk of 50 samples in this process")
    robot = robot_of(cfg, prep.robot)
    for name, (gait, analysis) in runs.items():
        plan = Plan.of(name, gait, analysis)
        grid = execution_grid(gait, cfg.execution.command_period_s, cfg.execution.dt_s)
        job = ExecutionJob(plan, grid, actuation_of(cfg, robot, plan, grid), str(robot.urdf_path),
                           cfg.execution.armature_kgm2, cfg.robustness, cfg.grip,
                           max(1, int(round(cfg.output.dt_s / grid.step))), cfg.execution.max_saturation_s,
                           tuple(range(50)))
        start = time.perf_counter()
        result = run_job(job)
        total = time.perf_counter() - start
        print(f"   {name:9s}: {total:6.2f} s, {total / 50:.3f} s per sample ({grid.steps} RK4 steps of "
              f"{grid.step * 1e3:g} ms, {result.t.size} records checked)")


def monte_carlo(cfg, prep, runs, samples: int) -> None:
    cfg = replace_section(cfg, "robustness", samples=samples)
    print(f"\n3. the run's Monte Carlo: {samples} samples × 2 gaits on {cfg.robustness.workers} Dask workers")
    start = time.perf_counter()
    result = execute_gaits(cfg, prep.robot, runs, lambda line: None)
    wall = time.perf_counter() - start
    entry = result.summary
    print(f"   wall {wall:.1f} s (target: 180 s for 200 × 2 on 2 cores), worker time per sample and gait "
          f"{entry['worker_time_per_sample_s']:.3f} s")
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
    settings = (("position", {}), ("torque", {}), ("torque, stiff LQR", {"lqr_angle_tolerance_rad": 0.01}))
    print(f"   {'error alone':16s}" + "".join(f"{label:>34s}" for label, _ in settings))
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
            cells.append(f"{ok:3d}/{samples} ok, " + (", ".join(f"{k} {n}" for k, n in first.most_common(2))
                                                       or "-"))
        print(f"   {error:16s}" + "".join(f"{cell:>34s}" for cell in cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--errors", type=int, default=0)
    args = parser.parse_args()
    print(f"load average at the start: {os.getloadavg()}")
    cfg = load_config(EXPERIMENT)
    cfg = replace_section(cfg, "output", simulate=False, figures=False, animation=False)
    start = time.perf_counter()
    prep, runs = plans(cfg)
    print(f"1. plans: {time.perf_counter() - start:.1f} s")
    chunk_time(cfg, prep, runs)
    monte_carlo(cfg, prep, runs, args.samples)
    if args.errors:
        per_error(cfg, args.errors)
    print(f"\nload average at the end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
