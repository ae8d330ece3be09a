"""The headline gait solved twice: by this package (collocation, IPOPT) and by Crocoddyl (shooting, mim-solvers CSQP).

Run: `make peers` (builds `.venv-peers` with the `peers` extra), or
`.venv-peers/bin/python benchmarks/peers.py [CONFIG] [--runs baseline:1,ours:1,ours:2] [--max-iter 60] [--quick]`
(default config `experiments/optimal_gait.toml`; a full run takes about 3 minutes on 2 cores).

One run solves ours (IPOPT from the baseline), then Crocoddyl's problem from the same baseline
and from our optimum (`--runs`: START:D, with dt = h / (points_per_interval · D)). It prints, per
solve: status, iterations, wall time (also per iteration, and the share spent evaluating the
models), when ∫Στ² settled, and the solver's own objective; per trajectory, re-evaluated by *our*
analysis (`analyse_gait`: torques from the least-Στ² contact forces, ZMP, slip): ∫Στ² dt and its
difference to ours in %, ε∫Σa² dt, peak |τ|, the min ZMP margin on the output and the fine grid,
the stance slip; then every constraint family of `ocp/constraints.py` on a 10× fine grid of each
trajectory. docs/peers.md explains where the formulations differ and what that does.

The modules: `peers_ours` (every call into tripod_opt), `peers_model` (the Crocoddyl problem, its docstring
says what could not be expressed), `peers_csqp` (the CSQP runs) and `peers_table` (the re-evaluation and
the table).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import crocoddyl
import numpy as np
import pinocchio as pin

from peers_csqp import CSQP_MAX_ITER, solve_crocoddyl
from peers_model import CrocoddylGait, build_crocoddyl
from peers_ours import Problem, baseline_motion, load_problem, make_trajectory, solve_ours, torques_of
from peers_table import evaluate, evaluate_crocoddyl, print_table

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "optimal_gait.toml"
FINE_REFINE = 10
DEFAULT_RUNS = "baseline:1,ours:1,ours:2"


def node_guess(problem: Problem, motion, cg: CrocoddylGait) -> tuple[list, list]:
    """States at the nodes and the least-Στ² torques at the interval starts of a motion (t → Trajectory)."""
    traj = motion(cg.node_t)
    xs = [np.concatenate([q, v]) for q, v in zip(traj.q, traj.v)]
    xs[0] = cg.x0.copy()
    tau = torques_of(problem, motion(cg.node_t[:-1]))
    return xs, list(tau)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=str(EXPERIMENT))
    parser.add_argument("--max-iter", type=int, default=CSQP_MAX_ITER, help="CSQP iterations per run")
    parser.add_argument("--runs", default=DEFAULT_RUNS,
                        help="Crocoddyl runs, comma-separated START:D with START baseline or ours and "
                             f"dt = h / (points_per_interval · D) (default {DEFAULT_RUNS})")
    parser.add_argument("--quick", action="store_true", help="only baseline:1,ours:1")
    args = parser.parse_args(argv)
    check_crocoddyl_abi()
    problem = load_problem(Path(args.config))
    cfg = problem.cfg
    print(f"{Path(args.config).name}: {len(problem.gait.phases)} phases, cycle {problem.gait.cycle_s:g} s, "
          f"N = {cfg.ocp.nodes_per_phase} per phase, ZMP margin {cfg.stability.zmp_margin_m * 1e3:g} mm, "
          f"ε = {cfg.ocp.weights.acc_reg:g}; crocoddyl {crocoddyl.__version__}, pinocchio {pin.__version__}")

    print("ours: IPOPT from the baseline ...", flush=True)
    ours = solve_ours(problem, FINE_REFINE)
    start = ours.motion(np.array([0.0]))
    x0 = np.concatenate([start.q[0], start.v[0]])

    per = cfg.ocp.points_per_interval
    motions = {"baseline": lambda t: baseline_motion(problem, t), "ours": ours.motion}
    plans = []
    for spec in ("baseline:1,ours:1" if args.quick else args.runs).split(","):
        name, divisor = spec.split(":")
        d = int(divisor)
        plans.append((f"from {name}" + (f", dt/{d}" if d > 1 else ""), d * per, motions[name]))
    grids: dict[int, CrocoddylGait] = {}
    runs = []
    for label, steps, motion in plans:
        if steps not in grids:
            grids[steps] = build_crocoddyl(problem, x0, steps)
        cg = grids[steps]
        dts = ", ".join(f"{d * 1e3:.4g}" for d in sorted(set(np.round(cg.dt, 12))))
        print(f"Crocoddyl {label}: {len(cg.running)} nodes (dt {dts} ms), {cg.n_rows} constraint rows, "
              f"≤ {args.max_iter} iterations ...", flush=True)
        xs0, us0 = node_guess(problem, motion, cg)
        runs.append(solve_crocoddyl(cg, xs0, us0, label, args.max_iter))

    print("re-evaluating every motion with our analysis and on the fine grid ...", flush=True)

    def ours_sample(t, phase):
        traj = ours.motion(t)
        return make_trajectory(t, traj.q, traj.v, traj.a, phase, problem)

    ours_eval = evaluate(problem, "ours", ours_sample, FINE_REFINE)
    evals = [evaluate_crocoddyl(problem, r, FINE_REFINE) for r in runs]
    print_table(problem, ours, ours_eval, runs, evals, FINE_REFINE)
    return 0


def check_crocoddyl_abi() -> None:
    """Stop with a clear message if Crocoddyl was built against another Pinocchio than the one loaded.

    crocoddyl 3.2.1's wheels are built on libpinocchio 4.0.0; with 4.1.0 their dynamics are wrong
    (gravity ignored, ABA values off) or they crash.
    """
    model = pin.buildSampleModelManipulator()
    state = crocoddyl.StateMultibody(model)
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, crocoddyl.ActuationModelFull(state),
                                                           crocoddyl.CostModelSum(state, model.nv))
    data = dam.createData()
    q = pin.neutral(model)
    v, u = np.full(model.nv, 0.1), np.full(model.nv, 0.2)
    dam.calc(data, np.concatenate([q, v]), u)
    reference = pin.aba(model, model.createData(), q, v, u)
    if not np.allclose(data.xout, reference, rtol=1e-8, atol=1e-8):
        raise SystemExit(f"peers: crocoddyl {crocoddyl.__version__} disagrees with pinocchio {pin.__version__} "
                         "(built against another Pinocchio); use the peers extra's versions (make peers)")


if __name__ == "__main__":
    sys.exit(main())
