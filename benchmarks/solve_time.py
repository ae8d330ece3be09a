"""How fast the headline gait OCP solves: cold, warm-started, by route, against the grid, against ADAM.

Run: `.venv/bin/python benchmarks/solve_time.py` (`--quick`: grids N = 10, 20 only, one cold solve;
the ADAM rows need the `bench` extra, else they are skipped with the reason).

Prints, in one run, for `experiments/optimal_gait.toml` (N = its `ocp.nodes_per_phase`, 10):

1. the default grid from cold (the baseline as initial guess): solver build time (the NLP, then
   IPOPT's nlpsol), IPOPT solve time (median of 5, wall and CPU), iterations and ∫Στ² dt, on the
   lifted route (the default), with the other `ocp.limit_rows` setting, and on the reference route
   (CasADi differentiating the whole MX graph, the route of the earlier releases), and whether their
   ∫Στ² agree within 0.1 %;
2. a warm-started re-solve after the ZMP margin changes from 5 mm to 6 mm (the same built solver, the
   margin is an NLP parameter; primal and dual start from the 5 mm solution), against a cold solve at 6 mm;
3. the stage-wise route for fatrop (median of 5, as IPOPT's), beside IPOPT (or why it could not run), with its
   stage structure and where its time goes;
4. N = 10, 20, 40, 80 nodes per phase: build, solve, iterations, ms per iteration, from cold and, for N > 10,
   from the N = 10 optimum (`ocp.start = "coarse"`, the coarse solve's time included); the growth exponent in N
   of both times, and of the cold solve's time per iteration;
5. the dynamics from ADAM's symbolic CasADi functions (reference route, CasADi's exact Hessian) against
   the Pinocchio bridge on both routes;
6. where the time of a lifted solve goes: IPOPT's own work (KKT factorisations, line search) against
   the NLP callbacks, and the C++ library's second derivatives inside them.

Times are wall-clock on this machine; the CPU time (all threads of this process) is printed beside them
and the load average at the start and the end, since a loaded machine stretches wall times.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import math
import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from harness import quiet_stdout
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import load_config, replace_section
from tripod_opt.config.sections import Config
from tripod_opt.config.validation import validate
from tripod_opt.model.robot import Robot, load_robot
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.coarse import CoarseSolve
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import OcpResult
from tripod_opt.ocp.stagewise import stagewise_solver

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "optimal_gait.toml"
GRIDS = (10, 20, 40, 80)
QUICK_GRIDS = (10, 20)
COLD_REPEATS = 5
WARM_MARGIN_M = 0.006
# the targets (2 cores): what the rows are compared with
COLD_TARGET_S, BUILD_TARGET_S, WARM_TARGET_S, AGREE_REL = 1.0, 1.0, 0.2, 1e-3


def with_options(cfg: Config, n: int | None = None, route: str | None = None,
                 limit_rows: str | None = None) -> Config:
    cfg = replace_section(cfg, "ocp", ipopt={**cfg.ocp.ipopt, "print_level": 0})
    if limit_rows is not None:
        cfg = replace_section(cfg, "ocp", limit_rows=limit_rows)
    if n is not None:
        cfg = replace_section(cfg, "ocp", nodes_per_phase=n)
    if route is not None:
        cfg = replace_section(cfg, "ocp", route=route)
    return cfg


@dataclass(frozen=True)
class Built:
    ocp: GaitOcp
    nlp_s: float  # GaitOcp(...): the NLP, its constants and the lifted evaluation plans
    solver_s: float  # IPOPT's nlpsol on it

    @property
    def total_s(self) -> float:
        return self.nlp_s + self.solver_s


def build(robot: Robot, cfg: Config, bridge=None, warm: bool = False) -> Built:
    start = time.perf_counter()
    ocp = GaitOcp(robot, build_gait(cfg.gait), cfg, bridge=bridge)
    nlp_s = time.perf_counter() - start
    return Built(ocp, nlp_s, ocp.build_solver(warm=warm))


@dataclass(frozen=True)
class Timed:
    result: OcpResult
    wall_s: float
    cpu_s: float


def timed(solve: Callable[[], OcpResult]) -> Timed:
    cpu = time.process_time()
    with quiet_stdout():
        result = solve()
    return Timed(result, result.solve_time_s, time.process_time() - cpu)


def repeated(solve: Callable[[], OcpResult], repeats: int) -> tuple[Timed, float, float]:
    """The last run, and the medians of wall and CPU time over `repeats` runs."""
    runs = [timed(solve) for _ in range(repeats)]
    return runs[-1], statistics.median(r.wall_s for r in runs), statistics.median(r.cpu_s for r in runs)


def tau_sq(result: OcpResult) -> float:
    return result.cost_terms.get("tau_sq", math.nan)


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-300)


def verdict(ok: bool) -> str:
    return "meets" if ok else "MISSES"


HEADER = f"{'':<34}{'build s':>8}{'solve s':>9}{'cpu s':>7}{'iter':>6}{'ms/it':>7}  {'∫Στ² dt':>13}  status"


def line(label: str, build_s: float, wall_s: float, cpu_s: float, res: OcpResult) -> str:
    per_it = wall_s / max(res.iterations, 1) * 1e3
    return (f"{label:<34}{build_s:>8.2f}{wall_s:>9.3f}{cpu_s:>7.2f}{res.iterations:>6}{per_it:>7.1f}  "
            f"{tau_sq(res):>13.7e}  {res.status}")


# --------------------------------------------------------------------------- sections


def default_grid(robot: Robot, cfg: Config, repeats: int) -> tuple[Built, OcpResult, float]:
    """Section 1; returns the lifted route's solver, its last result and its median solve time (s)."""
    n = cfg.ocp.nodes_per_phase
    print(f"\n1. Default grid (N = {n}), from cold: baseline initial guess, median of {repeats} solves")
    print(HEADER)
    lifted = build(robot, cfg)
    last, wall, cpu = repeated(lifted.ocp.solve, repeats)
    print(line(f"lifted route (default, {cfg.ocp.limit_rows})", lifted.total_s, wall, cpu, last.result))
    other = "all" if cfg.ocp.limit_rows == "screened" else "screened"
    rows = build(robot, with_options(cfg, limit_rows=other))
    rows_last, rows_wall, rows_cpu = repeated(rows.ocp.solve, repeats)
    print(line(f"lifted route, limit_rows = \"{other}\"", rows.total_s, rows_wall, rows_cpu, rows_last.result))
    reference = build(robot, with_options(cfg, route="reference"))
    ref = timed(reference.ocp.solve)
    print(line("reference route (MX through bridge)", reference.total_s, ref.wall_s, ref.cpu_s, ref.result))
    agree = rel(tau_sq(last.result), tau_sq(ref.result))
    ocp = lifted.ocp
    print(f"   {ocp.x.numel()} variables, {ocp.g.numel()} constraints ({rows.ocp.g.numel()} with limit_rows = "
          f"\"{other}\"), {ocp.grid.size} constraint points; lifted build = NLP {lifted.nlp_s:.2f} s + nlpsol "
          f"{lifted.solver_s:.2f} s; ∫Στ² {cfg.ocp.limit_rows} vs {other} rel. diff "
          f"{rel(tau_sq(last.result), tau_sq(rows_last.result)):.1e}")
    print(f"   cold solve {wall:.3f} s ≤ {COLD_TARGET_S:g} s: {verdict(wall <= COLD_TARGET_S)}; build "
          f"{lifted.total_s:.2f} s ≤ {BUILD_TARGET_S:g} s: {verdict(lifted.total_s <= BUILD_TARGET_S)}; ∫Στ² lifted vs "
          f"reference rel. diff {agree:.1e} ≤ {AGREE_REL:g}: {verdict(agree <= AGREE_REL)}; reference / lifted "
          f"solve time {ref.wall_s / wall:.1f}×")
    return lifted, last.result, wall


def warm_resolve(cfg: Config, lifted: Built, previous: OcpResult, repeats: int) -> None:
    margin = cfg.stability.zmp_margin_m
    print(f"\n2. Warm-started re-solve: ZMP margin {margin * 1e3:g} → {WARM_MARGIN_M * 1e3:g} mm (an NLP parameter: "
          "the same NLP, its solvers kept), median of "
          f"{repeats}")
    print(HEADER)
    moved = lifted.ocp.with_config(replace_section(cfg, "stability", zmp_margin_m=WARM_MARGIN_M))
    warm_build = moved.build_solver(warm=True)
    last, wall, cpu = repeated(lambda: moved.solve(warm=previous), repeats)
    print(line(f"warm from the {margin * 1e3:g} mm solution", warm_build, wall, cpu, last.result))
    cold = timed(moved.solve)
    print(line("cold at 6 mm (for comparison)", 0.0, cold.wall_s, cold.cpu_s, cold.result))
    worst = last.result.worst_violation.get("zmp", math.nan)
    print(f"   warm re-solve {wall:.3f} s ≤ {WARM_TARGET_S:g} s: {verdict(wall <= WARM_TARGET_S)}; ∫Στ² warm vs cold "
          f"rel. diff {rel(tau_sq(last.result), tau_sq(cold.result)):.1e}; worst ZMP row violation {worst:.1e}; "
          f"build = the warm-start options' nlpsol on the same NLP, once per study")


def fatrop_route(robot: Robot, cfg: Config, ipopt: OcpResult, ipopt_wall: float, repeats: int) -> None:
    print(f"\n3. Stage-wise route for fatrop (ocp.route = \"fatrop\"), beside IPOPT, from cold, median of {repeats}")
    fat_cfg = with_options(cfg, route="fatrop")
    try:
        validate(fat_cfg)
    except ConfigError as error:
        print(f"   not available: {error}")
        return
    print(HEADER)
    try:
        built = build(robot, fat_cfg)
    except (ConfigError, ValueError, RuntimeError) as error:
        print(f"   could not be built: {error}")
        return
    last, wall, cpu = repeated(built.ocp.solve, repeats)
    res = last.result
    print(line("fatrop (stage-wise)", built.total_s, wall, cpu, res))
    print(line("IPOPT (lifted, section 1)", 0.0, ipopt_wall, math.nan, ipopt))
    agree = rel(tau_sq(res), tau_sq(ipopt))
    stagewise, solver, _ = stagewise_solver(built.ocp)
    lay = stagewise.layout
    own = solver.stats().get("fatrop", {})
    callbacks = sum(float(own.get(k, 0.0)) for k in ("eval_hess_time", "eval_jac_time", "eval_cv_time",
                                                     "eval_grad_time", "eval_obj_time"))
    print(f"   {lay.n_stages - 1} stages + the final one; states {min(lay.nx[1:])}–{max(lay.nx)}, controls "
          f"{min(lay.nu[:-1])}–{max(lay.nu)}, path rows {min(lay.ng)}–{max(lay.ng)} per stage; {lay.n_w} variables "
          f"({lay.n_w - ipopt.x.size} copies carried between stages)")
    riccati, total = float(own.get("compute_sd_time", math.nan)), float(own.get("time_total", math.nan))
    print(f"   last solve {total:.3f} s: search directions (fatrop's Riccati recursion) {riccati:.3f} s, the NLP "
          f"callbacks {callbacks:.3f} s, the rest {total - riccati - callbacks:.3f} s; fatrop / IPOPT solve time "
          f"{wall / ipopt_wall:.1f}×")
    print(f"   ∫Στ² fatrop vs IPOPT rel. diff {agree:.1e} ≤ {AGREE_REL:g}: {verdict(agree <= AGREE_REL)}")


def grids(robot: Robot, cfg: Config, sizes: tuple[int, ...]) -> None:
    coarse_n = sizes[0]
    print(f"\n4. Grid size: N nodes per phase, lifted route, one solve each: from cold (the baseline), and for "
          f"N > {coarse_n} from the N = {coarse_n} optimum (ocp.start = \"coarse\"; its time includes that "
          "coarse solve)")
    print(f"{'N':<6}{'points':>7}{'vars':>7}{'rows':>7}" + HEADER[34:])
    cold_rows, coarse_rows, per_iteration_rows = [], [], []
    coarse: CoarseSolve | None = None
    for n in sizes:
        n_cfg = with_options(cfg, n=n)
        built = build(robot, n_cfg)
        res = timed(built.ocp.solve)
        ocp = built.ocp
        cold_rows.append((n, res.wall_s))
        per_iteration_rows.append((n, res.wall_s / max(res.result.iterations, 1)))
        print(f"{n:<6}{ocp.grid.size:>7}{ocp.x.numel():>7}{ocp.g.numel():>7}"
              + line("", built.total_s, res.wall_s, res.cpu_s, res.result)[34:], flush=True)
        if coarse is None:  # the first grid is the coarse problem: its cold solve is the coarse solve
            coarse = CoarseSolve(n, ocp, res.result)
            coarse_s = res.wall_s
            coarse_rows.append((n, res.wall_s))
            continue
        start = time.perf_counter()
        fine = GaitOcp(robot, build_gait(n_cfg.gait), n_cfg, near_optimum=True, start=(coarse.name, coarse.motion))
        fine_build_s = time.perf_counter() - start + fine.build_solver()
        from_coarse = timed(fine.solve)
        total = coarse_s + from_coarse.wall_s
        coarse_rows.append((n, total))
        print(f"{'  from N = ' + str(coarse_n):<27}" + line("", fine_build_s, from_coarse.wall_s, from_coarse.cpu_s,
                                                           from_coarse.result)[34:]
              + f"; with the coarse solve {total:.2f} s; ∫Στ² vs cold rel. diff "
              f"{rel(tau_sq(from_coarse.result), tau_sq(res.result)):.1e}", flush=True)

    def exponent(rows: list[tuple[int, float]]) -> float:
        (n0, t0), (n1, t1) = rows[0], rows[-1]
        return math.log(t1 / t0) / math.log(n1 / n0)

    n0, n1 = sizes[0], sizes[-1]
    cold_growth, coarse_growth = exponent(cold_rows), exponent(coarse_rows)
    print(f"   from N = {n0} to {n1}: cold solve time ∝ N^{cold_growth:.2f} (time per iteration ∝ "
          f"N^{exponent(per_iteration_rows):.2f}); with ocp.start = \"coarse\" (coarse solve included) "
          f"∝ N^{coarse_growth:.2f}: "
          f"{'no faster than linear' if coarse_growth <= 1.0 + 0.05 else 'FASTER than linear'}")


class _NoStats:
    """Stats stub: symbolic dynamics have no callbacks to time."""

    total_seconds = 0.0

    def reset(self) -> None:
        pass


class AdamDynamics:
    """`GaitOcp` bridge (reference route) whose inverse dynamics are ADAM's one-point SX function mapped."""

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


def adam(robot: Robot, cfg: Config, lifted: OcpResult, lifted_wall: float) -> None:
    n = cfg.ocp.nodes_per_phase
    print(f"\n5. ADAM's symbolic dynamics (SX, CasADi's exact Hessian; reference route) against the bridge, N = {n}")
    point_function, status = adam_point_function(robot)
    if point_function is None:
        print(f"   skipped: {status}")
        return
    print(HEADER)
    built = build(robot, with_options(cfg, route="reference"), bridge=AdamDynamics(point_function))
    res = timed(built.ocp.solve)
    print(line("ADAM (reference route)", built.total_s, res.wall_s, res.cpu_s, res.result))
    print(line("Pinocchio, lifted (section 1)", 0.0, lifted_wall, math.nan, lifted))
    print(f"   ADAM / lifted solve time {res.wall_s / lifted_wall:.1f}×; ∫Στ² rel. diff "
          f"{rel(tau_sq(res.result), tau_sq(lifted)):.1e}")


def breakdown(lifted: Built) -> None:
    ocp = lifted.ocp
    solver, _, _ = ocp._solver(ocp.ipopt_options())
    res = timed(ocp.solve)
    stats = solver.stats()
    bridge = ocp.bridge.stats
    total = float(stats.get("t_wall_total", res.result.solve_time_s))  # IPOPT records it only when it prints
    print(f"\n6. Where a lifted solve's {total:.3f} s go ({res.result.iterations} iterations)")
    print(f"{'':<34}{'calls':>6}{'wall s':>8}{'ms/call':>9}{'share':>7}")
    callbacks = 0.0
    for name, label in (("nlp_f", "f"), ("nlp_g", "g (and τ, ∂τ/∂u: one pass)"), ("nlp_grad_f", "∇f"),
                        ("nlp_jac_g", "∂g/∂x"), ("nlp_hess_l", "∇²L")):
        calls, wall = int(stats.get(f"n_call_{name}", 0)), float(stats.get(f"t_wall_{name}", 0.0))
        callbacks += wall
        print(f"{label:<34}{calls:>6}{wall:>8.3f}{wall / max(calls, 1) * 1e3:>9.2f}{wall / total:>7.0%}")
    second = bridge.hessian
    print(f"{'  of which Pinocchio 2nd order':<34}{second.calls:>6}{second.seconds:>8.3f}"
          f"{second.seconds / max(second.calls, 1) * 1e3:>9.2f}{second.seconds / total:>7.0%}")
    first = bridge.jacobian
    print(f"{'  Pinocchio τ and ∂τ/∂u':<34}{first.calls:>6}{first.seconds:>8.3f}"
          f"{first.seconds / max(first.calls, 1) * 1e3:>9.2f}{first.seconds / total:>7.0%}")
    own = total - callbacks
    print(f"{'IPOPT itself (MUMPS, line search)':<34}{res.result.iterations:>6}{own:>8.3f}"
          f"{own / max(res.result.iterations, 1) * 1e3:>9.2f}{own / total:>7.0%}")


FREE_TARGET = 3.0  # the bar: a free-timing solve at most 3× the fixed-timing one


def free_schedule(robot: Robot, cfg: Config, fixed: OcpResult, fixed_wall: float, repeats: int) -> None:
    """The same problem with the durations free, the footholds free and both (`ocp/schedule.py`), from cold."""
    print(f"\n7. Free timing and footholds (experiments/free_*.toml), from cold, median of {repeats}, beside the "
          "fixed schedule")
    print(HEADER)
    print(line("fixed schedule (section 1)", 0.0, fixed_wall, math.nan, fixed))
    for label, timing, feet in (("durations free", True, False), ("footholds free", False, True),
                                ("durations and footholds free", True, True)):
        ocp_cfg = dataclasses.replace(cfg.ocp, timing=dataclasses.replace(cfg.ocp.timing, free=timing,
                                                                             transfer_bounds_s=(0.05, 4.0)),
                                      footholds=dataclasses.replace(cfg.ocp.footholds, free=feet))
        free_cfg = dataclasses.replace(cfg, ocp=ocp_cfg)
        built = build(robot, free_cfg)
        timing_s, wall, cpu = repeated(built.ocp.solve, repeats)
        print(line(label, built.total_s, wall, cpu, timing_s.result))
        print(f"   {label}: {wall / fixed_wall:.2f}× the fixed solve (≤ {FREE_TARGET:g}×: "
              f"{verdict(wall <= FREE_TARGET * fixed_wall)}); {timing_s.result.iterations} iterations, "
              f"{wall / max(timing_s.result.iterations, 1) * 1e3:.0f} ms each")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 10, 20 only and one cold solve")
    args = parser.parse_args()
    started = time.perf_counter()
    robot = load_robot()
    cfg = with_options(load_config(EXPERIMENT))
    load = os.getloadavg()[0]
    print(f"Gait OCP solve time: {EXPERIMENT.relative_to(ROOT)}; trunk {cfg.ocp.trunk.mode}, ZMP margin "
          f"{cfg.stability.zmp_margin_m * 1e3:g} mm, scheme {cfg.ocp.scheme}, {cfg.ocp.points_per_interval} "
          f"constraint points per interval; {os.cpu_count()} CPUs, load average {load:.1f}")
    repeats = 1 if args.quick else COLD_REPEATS
    lifted, cold, cold_wall = default_grid(robot, cfg, repeats)  # sections 3 and 5 compare with the median
    warm_resolve(cfg, lifted, cold, repeats)
    fatrop_route(robot, cfg, cold, cold_wall, repeats)
    grids(robot, cfg, QUICK_GRIDS if args.quick else GRIDS)
    adam(robot, cfg, cold, cold_wall)
    breakdown(lifted)
    free_schedule(robot, cfg, cold, cold_wall, repeats)
    print(f"\nBenchmark wall time {time.perf_counter() - started:.0f} s; load average {load:.1f} at the start, "
          f"{os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
