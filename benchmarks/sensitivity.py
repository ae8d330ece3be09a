"""What each limit costs, checked: the headline optimum's three costliest limits (ocp/sensitivity.py, from the
multipliers) against warm re-solves with each limit moved by a small step.

    python benchmarks/sensitivity.py [experiment.toml] [--step 0.05]

For each of the three, the predicted change of the optimal objective, dJ*/d(limit) × step, beside the change a
warm-started re-solve of the same NLP with that limit moved (`sensitivity.moved`) reaches, and their ratio. The
step tightens the limit (a loosened one may leave the active set at once).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    from tripod_opt.config.load import load_config
    from tripod_opt.experiment import prepare
    from tripod_opt.ocp.problem import GaitOcp
    from tripod_opt.ocp.sensitivity import moved, sensitivities

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment", nargs="?", default=str(ROOT / "experiments" / "optimal_gait.toml"))
    parser.add_argument("--step", type=float, default=0.05, help="the step, in each limit's display unit")
    args = parser.parse_args(argv)
    cfg = load_config(args.experiment)
    prep = prepare(cfg)
    ocp = GaitOcp(prep.robot, prep.gait, cfg)
    result = ocp.solve()
    print(f"{Path(args.experiment).name}: {result.status} after {result.iterations} iterations, "
          f"∫Στ² {result.cost_terms.get('tau_sq', float('nan')):.7e}")
    entries = sensitivities(ocp, result)[:3]
    ocp.build_solver(warm=True)
    before = result.objective / ocp.objective_scale
    print("| limit | value | dJ*/d(limit) | step | predicted ΔJ* | re-solved ΔJ* | ratio | iterations |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    worst = 0.0
    for e in entries:
        step = -e.loosen * args.step  # tighten
        other, _ = moved(ocp, e, step)
        again = other.solve(warm=result)
        change = again.objective / other.objective_scale - before
        predicted = e.d_objective_per_unit * step
        ratio = change / predicted
        worst = max(worst, abs(ratio - 1.0))
        print(f"| {e.limit} | {e.value:.4g} {e.unit} | {e.percent_per_unit:+.3g} %/{e.unit} | {step:+g} {e.unit} | "
              f"{predicted:+.4e} | {change:+.4e} | {ratio:.4f} | {again.iterations} |")
    print(f"largest relative disagreement: {worst:.2%} (the issue's bar: 10 %)")
    return 0 if worst <= 0.1 else 1


if __name__ == "__main__":
    sys.exit(main())
