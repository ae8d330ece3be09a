"""What `benchmarks/peers.py` prints: every motion re-evaluated by our analysis and our constraint families, as a table.

Each motion, ours or Crocoddyl's (integrated exactly between its nodes, `peers_model.dense_motion`), is
sampled on our output grid (our analysis: ∫Στ² with the least-Στ² stance forces, ZMP, slip) and on a
fine grid (every constraint family of `ocp/constraints.py` at its exact limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from peers_csqp import CSQP_MAX_QP_ITER, CrocoddylResult
from peers_model import dense_motion
from peers_ours import (
    OursResult,
    Problem,
    analyse,
    check_trajectory,
    fine_grid,
    make_trajectory,
    output_times,
    torques_of,
)


@dataclass
class Evaluated:
    """One motion re-evaluated by our analysis (output grid) and our constraint families (fine grid)."""

    summary: dict  # our gait_summary on the output grid
    acc_sq: float  # ∫Σa² dt on the output grid (the regulariser's integral)
    checks: dict  # family → (violation, worst excess) on the fine grid
    fine_tau_sq: float  # ∫Στ² dt on the fine grid (trapezoid within each phase)
    fine_min_margin_m: float
    max_jump: float | None = None  # Crocoddyl: largest jump of the integrated motion into a node


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def evaluate(problem: Problem, name: str, sample, refine: int) -> Evaluated:
    """Our analysis on the output grid and the family checks on the fine grid of a motion (t, phase) → Trajectory."""
    t_out = output_times(problem)
    traj = sample(t_out, problem.gait.phase_index_at(t_out))
    summary = analyse(problem, name, traj)
    acc_sq = _trapezoid((traj.a**2).sum(axis=1), t_out)
    t_fine, labels = fine_grid(problem, refine)
    checks = check_trajectory(problem, sample, t_fine, labels)
    traj = sample(t_fine, labels)
    sq = (torques_of(problem, traj) ** 2).sum(axis=1)
    fine_sq = sum(_trapezoid(sq[labels == p.index], t_fine[labels == p.index]) for p in problem.gait.phases)
    margin = problem.cfg.stability.zmp_margin_m - checks["zmp_margin"][1]
    return Evaluated(summary, acc_sq, checks, fine_sq, margin)


def evaluate_crocoddyl(problem: Problem, result: CrocoddylResult, refine: int) -> Evaluated | None:
    if result.xs is None:
        return None
    jumps = []

    def sample(t, phase):
        q, v, a, jump = dense_motion(result.grid, result.xs, result.us, t, phase)
        jumps.append(float(jump.max()))
        return make_trajectory(t, q, v, a, phase, problem)

    out = evaluate(problem, result.label, sample, refine)
    out.max_jump = max(jumps)
    return out


def _fmt(value, spec: str) -> str:
    return "—" if value is None or (isinstance(value, float) and not np.isfinite(value)) else format(value, spec)


def print_table(problem: Problem, ours: OursResult, ours_eval: Evaluated, runs: list[CrocoddylResult],
                evals: list[Evaluated | None], refine: int) -> None:
    cfg = problem.cfg
    eps = cfg.ocp.weights.acc_reg
    width = 24
    heads = ["ours", *[r.label for r in runs]]
    ref = ours_eval.summary["tau_sq_integral_N2m2s"]
    all_evals = [ours_eval, *evals]

    def row(label, values):
        print(f"{label:<40}" + "".join(f"{v:>{width}}" for v in values))

    def per_eval(fn):
        return [("—" if e is None else fn(e)) for e in all_evals]

    print()
    row("", heads)
    row("solver", ["IPOPT", *["mim-solvers CSQP"] * len(runs)])
    row("transcription", [f"H–S collocation, {cfg.ocp.nodes_per_phase}/phase",
                          *[f"RK4 shooting, {len(r.grid.running)} nodes" for r in runs]])
    row("warm start", ["baseline", *[r.label.split(",")[0].removeprefix("from ") for r in runs]])
    row("status", [ours.status, *[r.status for r in runs]])
    row("iterations", [str(ours.iterations), *[str(r.iterations) for r in runs]])
    row("solve wall time (s)", [f"{ours.solve_time_s:.2f}", *[_fmt(r.solve_time_s, ".2f") for r in runs]])
    row("  per iteration: all / model eval. (ms)", [
        f"{ours.solve_time_s / max(ours.iterations, 1) * 1e3:.0f} / —",
        *[f"{r.solve_time_s / max(r.iterations, 1) * 1e3:.0f} / {_fmt(r.model_eval_s * 1e3, '.0f')}" for r in runs]])
    row("  ∫Στ² settled to 0.1 %: iter / s", ["—", *[("{} / {:.1f}".format(*r.settled())) if r.xs is not None
                                                     else "—" for r in runs]])
    row("QP (ADMM) iterations per SQP iteration", ["—", *[_fmt(float(np.nanmean(r.history[:, 3])), ".0f")
                                                          + f" (cap {CSQP_MAX_QP_ITER})" for r in runs]])
    row("final KKT / gaps (CSQP's norms)", ["—", *[f"{_fmt(r.kkt, '.1e')} / {_fmt(r.gaps, '.1e')}" for r in runs]])
    row("solver's own ∫Στ² + ε∫Σa² dt (N²m²s)", [f"{ours.objective:.4e}", *[_fmt(r.objective, ".4e") for r in runs]])
    row("solver's own ∫Στ² dt (N²m²s)", [f"{ours.cost_terms.get('tau_sq', np.nan):.4e}",
                                         *[(f"{r.tau_sq():.4e}" if r.us is not None else "—") for r in runs]])
    row("∫Στ² dt, our analysis (N²m²s)", per_eval(lambda e: f"{e.summary['tau_sq_integral_N2m2s']:.4e}"))
    row("  difference to ours", per_eval(lambda e: "—" if e is ours_eval else
                                         f"{(e.summary['tau_sq_integral_N2m2s'] / ref - 1) * 100:+.2f} %"))
    row("∫Στ² dt, fine grid (N²m²s)", per_eval(lambda e: f"{e.fine_tau_sq:.4e}"))
    row(f"ε∫Σa² dt, ε = {eps:g} (N²m²s)", per_eval(lambda e: f"{eps * e.acc_sq:.4e}"))
    row("peak |τ| (mN·m)", per_eval(lambda e: f"{max(e.summary['peak_abs_tau_Nm']) * 1e3:.2f}"))
    row("min ZMP margin, output grid (mm)", per_eval(
        lambda e: f"{min(e.summary['zmp_min_margin_m'].values()) * 1e3:.3f}"))
    row("min ZMP margin, fine grid (mm)", per_eval(lambda e: f"{e.fine_min_margin_m * 1e3:.3f}"))
    row("max stance slip (m)", per_eval(lambda e: f"{e.summary['max_stance_slip_m']:.1e}"))
    row("max jump into a node (state)", per_eval(lambda e: _fmt(e.max_jump, ".1e")))

    print(f"\nFine grid ({refine}× the collocation grid): worst violation of each family of constraints.py on "
          "our analysis of the motion (0 = satisfied; units as in tripod_opt.checks.verify)")
    row("family", ["ours: verify_solution", "ours: this adapter", *[r.label for r in runs]])
    for family in ours_eval.checks:
        values = [ours.checks.get(family, (None,))[0], ours_eval.checks[family][0],
                  *[None if e is None else e.checks[family][0] for e in evals]]
        row(family, [_fmt(v, ".2e") for v in values])

