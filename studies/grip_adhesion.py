"""Least adhesion against posture and ZMP margin: the headline experiment, one optimum per point.

Run: `.venv/bin/python studies/grip_adhesion.py` (about a minute a point on 2 shared cores).

For each of the 8 leg postures (`robot.knee_branch`) and each ZMP margin, the config of
experiments/optimal_gait.toml is changed in that one field, its baseline and optimum computed as in a
run (`experiment.run_optimal`, forward simulation off) and their grip analysed (`grip_entry`, the
`[grip]` defaults). Prints a markdown table: the least adhesion F* of the baseline and the optimum,
where the optimum's peaks, its least adhesion with the shear free, its pulls. docs/grip.md quotes it.
(A `tripod-opt sweep` study could run the same points once its table has a grip column.)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from tripod_opt.analysis.grip import grip_entry, least_adhesion_to_hold
from tripod_opt.analysis.metrics import analyse_gait
from tripod_opt.config import Config, ConfigError, load_config
from tripod_opt.experiment import Log, prepare, run_optimal
from tripod_opt.motion.baseline import baseline_trajectory

HEADLINE = Path(__file__).resolve().parent.parent / "experiments" / "optimal_gait.toml"
POSTURES = ((-1, 1, 1), (1, 1, 1), (-1, -1, 1), (1, -1, 1), (-1, 1, -1), (1, 1, -1), (-1, -1, -1), (1, -1, -1))
ZMP_MARGINS_M = (0.0, 0.005, 0.01, 0.015, 0.02)


def points(base: Config) -> list[tuple[str, Config]]:
    out = [(f"knee_branch {b}", dataclasses.replace(base, robot=dataclasses.replace(base.robot, knee_branch=b)))
           for b in POSTURES]
    out += [(f"zmp_margin {m * 1e3:g} mm",
             dataclasses.replace(base, stability=dataclasses.replace(base.stability, zmp_margin_m=m)))
            for m in ZMP_MARGINS_M]
    return out


def row(label: str, cfg: Config) -> str:
    try:
        prep = prepare(cfg)
    except ConfigError as exc:
        return f"| {label} | bad input: {exc} |"
    traj = baseline_trajectory(prep.robot, prep.baseline_gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                               cfg.output.dt_s)
    _, baseline = grip_entry(prep.robot, prep.baseline_gait, analyse_gait(prep.robot, "baseline", traj), cfg.grip)
    optimal = run_optimal(cfg, prep, Log(echo=None))
    if optimal.analysis is None:
        return f"| {label} | {baseline['least_adhesion_N']:.3f} | {optimal.entry['solver']['status']} |"
    _, grip = grip_entry(prep.robot, prep.gait, optimal.analysis, cfg.grip)
    # with F_adh = 0 every sample takes the free-shear LP: the least adhesion of any split of the shear
    free = least_adhesion_to_hold(prep.robot, optimal.analysis.traj, optimal.analysis.torques.contact_forces,
                                  dataclasses.replace(cfg.grip, adhesion_N=0.0)).max()
    at = grip["least_adhesion_at"]
    pulls = " / ".join(f"{grip['per_foot'][f]['required_pull_N']:.2f}" for f in "123")
    return (f"| {label} | {baseline['least_adhesion_N']:.3f} | {grip['least_adhesion_N']:.3f} | "
            f"swing {at['swing_leg']}, t = {at['time_s']:.2f} s | {free:.3f} | {pulls} |")


def main() -> None:
    base = load_config(HEADLINE)
    base = dataclasses.replace(base, output=dataclasses.replace(base.output, simulate=False, animation=False),
                               ocp=dataclasses.replace(base.ocp, ipopt={**base.ocp.ipopt, "print_level": 0}))
    print("| point | baseline F* (N) | optimum F* (N) | where | optimum F*, shear free (N) | pulls 1 / 2 / 3 (N) |")
    print("|---|---|---|---|---|---|")
    for label, cfg in points(base):
        print(row(label, cfg), flush=True)


if __name__ == "__main__":
    main()
