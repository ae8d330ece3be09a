"""Solve time of the headline gait OCP against the grid size, and against ADAM's symbolic dynamics.

Run: `.venv/bin/python benchmarks/solve_time.py` (`--quick`: only N = 10, 20;
the ADAM comparison needs the `bench` extra, else it is skipped with the reason).

Prints, in one run:

1. for N = 10, 20, 40, 80 nodes per phase of `experiments/optimal_gait.toml`
   (or the same config written below, if that file is absent): build time,
   solve time, IPOPT iterations, status, the share of the solve spent inside
   the Pinocchio bridge's callbacks, and ∫Στ² dt. If the largest grid is
   predicted (from the smaller ones) to take longer than `BUDGET_S`, its
   `max_iter` is capped and the output says so;
2. the default grid (N = 20) with the dynamics rows from ADAM's symbolic
   CasADi functions and IPOPT's exact Hessian, against the bridge: ratio of
   solve times, iterations, and whether the objectives agree;
3. where the time of the bridge solve at N = 20 goes: CasADi's per-function
   wall times from `solver.stats()`, split into the bridge's callbacks (by
   derivative order) and the rest, plus IPOPT's own time (linear algebra).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from tripod_opt.config import Config, load_config, parse_config, replace_section
from tripod_opt.model.robot import Robot, load_robot
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.problem import GaitOcp, OcpResult

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "optimal_gait.toml"
GRIDS = (10, 20, 40, 80)
QUICK_GRIDS = (10, 20)
DEFAULT_N = 20
BUDGET_S = 240.0  # largest grid: cap max_iter when the predicted solve exceeds this (whole run < 15 min)
TARGET_S = 2.0  # issue 4: default grid on a 2-core machine
FIELD_S = 0.1  # the field's fastest whole-gait planners
HEADLINE = {
    "gait": {
        "phases": [
            {"swing_leg": 0, "duration_s": 0.3},
            {"swing_leg": 1, "duration_s": 1.7},
            {"swing_leg": 0, "duration_s": 0.3},
            {"swing_leg": 2, "duration_s": 1.7},
            {"swing_leg": 0, "duration_s": 0.3},
            {"swing_leg": 3, "duration_s": 1.7},
        ]
    },
    "stability": {"zmp_margin_m": 0.005},
    "ocp": {"nodes_per_phase": DEFAULT_N, "trunk": {"mode": "free"}, "ipopt": {"print_level": 0}},
}


@contextlib.contextmanager
def quiet_stdout():
    """Silence file descriptor 1 (CasADi's `print_time` table of `GaitOcp.solve`), keep Python's own prints."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def base_config() -> tuple[Config, str]:
    if EXPERIMENT.is_file():
        return load_config(EXPERIMENT), str(EXPERIMENT.relative_to(ROOT))
    return parse_config(HEADLINE), "the headline config written in this script (experiments/optimal_gait.toml absent)"


def grid_config(cfg: Config, n: int, max_iter: int | None = None) -> Config:
    ipopt = {**cfg.ocp.ipopt, "print_level": 0}
    if max_iter is not None:
        ipopt["max_iter"] = max_iter
    return replace_section(cfg, "ocp", nodes_per_phase=n, ipopt=ipopt)


def build(robot: Robot, cfg: Config, bridge=None) -> tuple[GaitOcp, float]:
    start = time.perf_counter()
    ocp = GaitOcp(robot, build_gait(cfg.gait), cfg, bridge=bridge)
    return ocp, time.perf_counter() - start


def solve(ocp: GaitOcp) -> OcpResult:
    with quiet_stdout():
        return ocp.solve()


# --------------------------------------------------------------------------- ADAM route


class _NoStats:
    """Stats stub: symbolic dynamics have no callbacks to time."""

    total_seconds = 0.0

    def reset(self) -> None:
        pass


class AdamDynamics:
    """`GaitOcp` bridge whose inverse dynamics are ADAM's one-point SX function mapped over M points."""

    def __init__(self, point_function: ca.Function):
        self.point_function = point_function
        self.stats = _NoStats()

    def inverse_dynamics(self, n_points: int) -> ca.Function:
        return self.point_function.map(n_points)


def adam_point_function(robot: Robot) -> tuple[ca.Function | None, str]:
    """ADAM's (q, v, a, f) → τ_full of one point, as built (and checked) by benchmarks/bridge.py."""
    spec = importlib.util.spec_from_file_location("bridge_benchmark", Path(__file__).with_name("bridge.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.adam_inverse_dynamics(str(robot.urdf_path), robot.body_height_m)


# --------------------------------------------------------------------------- time breakdown


def breakdown(ocp: GaitOcp) -> tuple[float, dict, dict, int]:
    """Re-solve `ocp` with a solver of our own: wall time, solver.stats(), bridge stats, iterations."""
    solver = ca.nlpsol("s", "ipopt", {"x": ocp.x, "f": ocp.f, "g": ocp.g},
                       {"ipopt": ocp.ipopt_options(), "print_time": False, "error_on_fail": False})
    ocp.bridge.stats.reset()
    start = time.perf_counter()
    solver(x0=ocp.x0, lbx=ocp.lbx, ubx=ocp.ubx, lbg=ocp.lbg, ubg=ocp.ubg)
    elapsed = time.perf_counter() - start
    stats = solver.stats()
    return elapsed, stats, ocp.bridge.stats.as_dict(), int(stats["iter_count"])


def print_breakdown(ocp: GaitOcp) -> None:
    elapsed, stats, bridge, iterations = breakdown(ocp)
    n_points, n_x, n_g = ocp.grid.size, int(ocp.x.numel()), int(ocp.g.numel())
    print(f"\nWhere the time goes: bridge solve, N = {ocp.transcription.nodes_per_phase} "
          f"({n_points} constraint points, {n_x} variables, {n_g} constraints), re-solved: "
          f"{elapsed:.2f} s, {iterations} iterations, {elapsed / max(iterations, 1) * 1e3:.0f} ms/iteration")
    print(f"{'CasADi function':<16}{'calls':>7}{'t_wall s':>10}{'ms/call':>9}{'share':>7}")
    names = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
    in_functions = 0.0
    for name in names:
        calls, wall = int(stats.get(f"n_call_{name}", 0)), float(stats.get(f"t_wall_{name}", 0.0))
        in_functions += wall
        print(f"{name:<16}{calls:>7}{wall:>10.3f}{wall / max(calls, 1) * 1e3:>9.2f}{wall / elapsed:>7.0%}")
    ipopt_own = elapsed - in_functions
    print(f"{'IPOPT itself':<16}{'':>7}{ipopt_own:>10.3f}{'':>9}{ipopt_own / elapsed:>7.0%}"
          "   (KKT factorisation, line search: total − function evaluations)")

    print(f"\n{'bridge callbacks':<16}{'calls':>7}{'cached':>7}{'s':>9}{'µs/point':>10}{'share':>7}")
    for order, data in bridge.items():
        computed = data["points"] - data["cached"] * n_points
        per_point = data["seconds"] / computed * 1e6 if computed > 0 else float("nan")
        print(f"{order:<16}{data['calls']:>7}{data['cached']:>7}{data['seconds']:>9.3f}{per_point:>10.1f}"
              f"{data['seconds'] / elapsed:>7.0%}")
    hess_wall = float(stats.get("t_wall_nlp_hess_l", 0.0))
    hess_bridge = bridge["hessian"]["seconds"]
    hess_calls = max(int(stats.get("n_call_nlp_hess_l", 0)), 1)
    first_bridge = bridge["value"]["seconds"] + bridge["jacobian"]["seconds"]
    casadi_rest = in_functions - hess_bridge - first_bridge
    print(f"\nnlp_hess_l: {hess_wall:.2f} s = bridge second-derivative callback {hess_bridge:.2f} s "
          f"({hess_bridge / hess_calls * 1e3:.0f} ms/call: central differences in q of the analytical "
          f"Jacobians, 2 × 9 Jacobian evaluations per point) + CasADi's MX virtual machine "
          f"{hess_wall - hess_bridge:.2f} s ({(hess_wall - hess_bridge) / hess_calls * 1e3:.0f} ms/call)")
    print(f"Totals: bridge value + Jacobian {first_bridge:.2f} s ({first_bridge / elapsed:.0%}), "
          f"bridge Hessian {hess_bridge:.2f} s ({hess_bridge / elapsed:.0%}), CasADi MX evaluation outside "
          f"the bridge {casadi_rest:.2f} s ({casadi_rest / elapsed:.0%}), IPOPT itself {ipopt_own:.2f} s "
          f"({ipopt_own / elapsed:.0%})")
    per_iter_ms = elapsed / max(iterations, 1) * 1e3
    print(f"Target ≤ {TARGET_S:g} s at {iterations} iterations needs ≤ {TARGET_S / max(iterations, 1) * 1e3:.0f} "
          f"ms/iteration (now {per_iter_ms:.0f}); the field's ~{FIELD_S * 1e3:.0f} ms needs "
          f"≤ {FIELD_S / max(iterations, 1) * 1e3:.1f} ms/iteration.")


class TrivialDynamics(AdamDynamics):
    """Cheap SX stand-in for the dynamics (same shapes, nonlinear in q, v): the cost of the rest of the NLP graph."""

    def __init__(self):
        q, v, a, f = ca.SX.sym("q", 9), ca.SX.sym("v", 9), ca.SX.sym("a", 9), ca.SX.sym("f", 6)
        tau = a + ca.sin(q) * v * v + ca.vertcat(f, f[:3]) * ca.cos(q)
        super().__init__(ca.Function("trivial_dynamics", [q, v, a, f], [tau]))


def hessian_call_ms(ocp: GaitOcp, repeats: int = 3) -> tuple[float, int]:
    """ms per nlp_hess_l evaluation at (near) the warm start, all multipliers 1; its MX instruction count."""
    solver = ca.nlpsol("s", "ipopt", {"x": ocp.x, "f": ocp.f, "g": ocp.g}, {"ipopt": ocp.ipopt_options()})
    hess = solver.get_function("nlp_hess_l")
    args = {"x": ocp.x0, "p": [], "lam_f": 1.0, "lam_g": np.ones(int(ocp.g.numel()))}
    hess.call(args)
    start = time.perf_counter()
    for k in range(repeats):
        hess.call({**args, "x": ocp.x0 + 1e-7 * (k + 1)})
    return (time.perf_counter() - start) / repeats * 1e3, int(hess.n_instructions())


def print_hessian_split(robot: Robot, cfg: Config, ocp_bridge: GaitOcp, adam: AdamDynamics | None) -> None:
    print(f"\nnlp_hess_l alone at the warm start, N = {DEFAULT_N}, by dynamics route (mean of 3 calls):")
    routes = [("Pinocchio bridge", ocp_bridge), ("trivial SX stand-in (no dynamics cost)",
                                                 build(robot, cfg, TrivialDynamics())[0])]
    if adam is not None:
        routes.append(("ADAM SX", build(robot, cfg, adam)[0]))
    for label, ocp in routes:
        ms, instructions = hessian_call_ms(ocp)
        print(f"  {label:<40}{ms:>8.1f} ms/call  ({instructions} MX instructions)")


# --------------------------------------------------------------------------- main


def predict_per_iteration(results: dict, n: int) -> float:
    """Seconds per IPOPT iteration at N = n, from a power law through the two largest grids solved."""
    sizes = sorted(results)[-2:]
    per = [results[k][1].solve_time_s / max(results[k][1].iterations, 1) for k in sizes]
    if len(sizes) == 1:
        return per[0] * n / sizes[0]
    # at least quadratic: the bridge's second-order callback output has (9 M)² rows, and CasADi's handling of
    # it in nlp_hess_l grows with M² (an uncapped N = 80 ran > 6 min on a loaded 2-core machine)
    power = max(math.log(per[1] / per[0]) / math.log(sizes[1] / sizes[0]), 2.0)
    return per[1] * (n / sizes[1]) ** power


def row(n: int, build_s: float, res: OcpResult, note: str = "") -> str:
    share = res.bridge_time_s / res.solve_time_s if res.solve_time_s > 0 else float("nan")
    tau_sq = res.cost_terms.get("tau_sq", float("nan"))
    return (f"{n:>4}{build_s:>9.2f}{res.solve_time_s:>10.2f}{res.iterations:>6}  {res.status:<28}"
            f"{share:>7.0%}{tau_sq:>14.6e}{res.solve_time_s / max(res.iterations, 1) * 1e3:>9.0f}  {note}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only N = 10, 20")
    args = parser.parse_args()
    wall_start = time.perf_counter()

    robot = load_robot()
    cfg, source = base_config()
    print(f"Gait OCP solve time: {source}; trunk {cfg.ocp.trunk.mode}, ZMP margin "
          f"{cfg.stability.zmp_margin_m * 1e3:g} mm, Hessian {cfg.ocp.hessian}, scheme {cfg.ocp.scheme}, "
          f"{cfg.ocp.points_per_interval} constraint points per interval; {os.cpu_count()} CPUs")
    header = (f"{'N':>4}{'build s':>9}{'solve s':>10}{'iter':>6}  {'status':<28}{'bridge':>7}"
              f"{'∫Στ² dt':>14}{'ms/iter':>9}")
    print(header)
    print("-" * len(header))
    results: dict[int, tuple[GaitOcp, OcpResult, float]] = {}
    for n in QUICK_GRIDS if args.quick else GRIDS:
        max_iter, note = None, ""
        if n == GRIDS[-1] and results:
            # per-iteration cost ~ N^p (p ≥ 2) from the two largest grids so far; iterations like them (+50 %)
            per_iter = predict_per_iteration(results, n)
            expected_iter = int(1.5 * max(r.iterations for _, r, _ in results.values()))
            predicted = per_iter * expected_iter
            if predicted > BUDGET_S:
                max_iter = max(int(BUDGET_S / per_iter), 5)
                note = f"max_iter capped at {max_iter} (predicted {predicted:.0f} s uncapped)"
        ocp, build_s = build(robot, grid_config(cfg, n, max_iter))
        res = solve(ocp)
        results[n] = (ocp, res, build_s)
        print(row(n, build_s, res, note), flush=True)
    print("bridge = time inside the Pinocchio bridge's callbacks / solve time; ∫Στ² dt = cost_terms['tau_sq'] "
          "[N² m² s]")

    ocp_bridge, res_bridge, build_bridge = results[DEFAULT_N]
    adam_one, status = adam_point_function(robot)
    print(f"\nADAM route, N = {DEFAULT_N}: dynamics rows from ADAM's symbolic CasADi (SX) functions mapped over the "
          "points, IPOPT exact Hessian (CasADi AD)")
    if adam_one is None:
        print(f"  skipped: {status}")
    else:
        ocp_adam, build_adam = build(robot, grid_config(cfg, DEFAULT_N), AdamDynamics(adam_one))
        res_adam = solve(ocp_adam)
        print(header)
        print("-" * len(header))
        print(row(DEFAULT_N, build_bridge, res_bridge, "Pinocchio bridge (row above)"))
        print(row(DEFAULT_N, build_adam, res_adam, "ADAM (bridge share n/a)"))
        tau_b, tau_a = res_bridge.cost_terms["tau_sq"], res_adam.cost_terms["tau_sq"]
        rel = abs(tau_a - tau_b) / max(abs(tau_b), 1e-300)
        obj_rel = abs(res_adam.objective - res_bridge.objective) / max(abs(res_bridge.objective), 1e-300)
        agree = "agree" if rel < 1e-4 and res_adam.success and res_bridge.success else "DISAGREE"
        print(f"solve time ADAM / bridge = {res_adam.solve_time_s / res_bridge.solve_time_s:.2f}  "
              f"({res_adam.solve_time_s:.2f} s / {res_bridge.solve_time_s:.2f} s); iterations ADAM "
              f"{res_adam.iterations}, bridge {res_bridge.iterations}; objectives {agree}: ∫Στ² dt "
              f"{tau_a:.6e} vs {tau_b:.6e} (rel. diff {rel:.1e}), scaled objective rel. diff {obj_rel:.1e}")

    print_breakdown(ocp_bridge)
    print_hessian_split(robot, grid_config(cfg, DEFAULT_N), ocp_bridge,
                        None if adam_one is None else AdamDynamics(adam_one))
    print(f"\nTotal benchmark wall time {time.perf_counter() - wall_start:.0f} s")


if __name__ == "__main__":
    main()
