"""Crocoddyl's problem solved by mim-solvers' constrained SQP (CSQP), in a forked child, with its history."""

from __future__ import annotations

import time
from dataclasses import dataclass

import mim_solvers
import numpy as np

from peers_model import CrocoddylGait

CSQP_MAX_ITER = 60
CSQP_TOLERANCE = 1e-6  # mim-solvers' default KKT tolerance
CSQP_MAX_QP_ITER = 1000  # mim-solvers' default ADMM iterations per QP
CSQP_REG_INIT = 1.0  # initial regularisation; with mim-solvers' default (1e-9) the first steps from the baseline
# diverge (gaps grow to 1e5) until a NaN aborts the process


@dataclass
class CrocoddylResult:
    label: str  # which run: warm start and grid
    status: str  # "converged" (CSQP's KKT ≤ tolerance), "max_iter", "no step accepted" or "crashed (...)"
    iterations: int  # SQP iterations (QP solves that were followed by a step)
    solve_time_s: float
    kkt: float
    gaps: float  # ‖gaps‖₁ (CSQP's measure)
    constraint_norm: float  # ‖constraint violation‖₁ (CSQP's measure)
    history: np.ndarray  # (iterations, 4): wall time (s) since the start, Σ dt ‖u‖², KKT, ADMM iterations of the QP
    objective: float  # its own ∫Στ² + ε∫Σa² (the cost, un-normalised)
    model_eval_s: float  # one calc + calcDiff of the whole problem at the solution (each iteration does one)
    xs: np.ndarray | None
    us: np.ndarray | None
    grid: CrocoddylGait

    def tau_sq(self) -> float:
        """Its own ∫Στ² dt: Σ dt ‖u_k‖² (the torque is held over each step)."""
        return float(np.sum(self.grid.dt * (self.us**2).sum(axis=1)))

    def settled(self, rel: float = 1e-3) -> tuple[int, float]:
        """First iteration (and its time) from which Σ dt ‖u‖² stays within `rel` of its final value."""
        final = self.history[-1, 1]
        off = np.flatnonzero(np.abs(self.history[:, 1] / final - 1.0) > rel)
        k = 0 if off.size == 0 else min(off[-1] + 1, len(self.history) - 1)
        return k + 1, float(self.history[k, 0])


class _Recorder(mim_solvers.CallbackAbstract):
    def __init__(self, dt: np.ndarray):
        mim_solvers.CallbackAbstract.__init__(self)
        self.dt, self.rows, self.start = dt, [], time.perf_counter()

    def __call__(self, solver, *args):
        us = np.array(solver.us)
        self.rows.append((time.perf_counter() - self.start, float(np.sum(self.dt * (us**2).sum(axis=1))),
                          float(solver.KKT), float(min(solver.qp_iters, solver.max_qp_iters))))


def _csqp(cg: CrocoddylGait, xs0: list, us0: list, max_iter: int) -> dict:
    solver = mim_solvers.SolverCSQP(cg.problem)
    solver.termination_tolerance = CSQP_TOLERANCE
    solver.max_qp_iters = CSQP_MAX_QP_ITER
    recorder = _Recorder(cg.dt)
    solver.setCallbacks([recorder])
    recorder.start = tic = time.perf_counter()
    converged = solver.solve(xs0, us0, max_iter, False, CSQP_REG_INIT)
    elapsed = time.perf_counter() - tic
    tic = time.perf_counter()
    for _ in range(3):
        cost = cg.problem.calc(solver.xs, solver.us)
        cg.problem.calcDiff(solver.xs, solver.us)
    model_eval = (time.perf_counter() - tic) / 3
    if converged:
        status = "converged"
    elif solver.iter >= max_iter:
        status = "max_iter"
    else:
        status = "no step accepted"
    return {"status": status, "iterations": int(solver.iter), "solve_time_s": elapsed, "kkt": float(solver.KKT),
            "gaps": float(solver.gap_norm), "constraint_norm": float(solver.constraint_norm),
            "history": np.array(recorder.rows), "objective": float(cost) * cg.j_ref,
            "model_eval_s": model_eval, "xs": np.array(solver.xs), "us": np.array(solver.us)}


def solve_crocoddyl(cg: CrocoddylGait, xs0: list, us0: list, label: str, max_iter: int) -> CrocoddylResult:
    """CSQP in a forked child: a NaN in a trial step of its line search ("step_error") aborted the whole process."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)

    def run():
        try:
            child.send(_csqp(cg, xs0, us0, max_iter))
        except Exception as exc:  # noqa: BLE001 - reported as the run's status
            child.send({"status": f"crashed ({type(exc).__name__}: {exc})"})
        child.close()

    proc = ctx.Process(target=run)
    proc.start()
    child.close()
    try:
        out = parent.recv()
    except EOFError:
        proc.join()
        out = {"status": f"crashed (exit code {proc.exitcode})"}
    proc.join()
    empty = np.full((1, 4), np.nan)
    return CrocoddylResult(label, out["status"], out.get("iterations", 0), out.get("solve_time_s", np.nan),
                           out.get("kkt", np.nan), out.get("gaps", np.nan), out.get("constraint_norm", np.nan),
                           out.get("history", empty), out.get("objective", np.nan), out.get("model_eval_s", np.nan),
                           out.get("xs"), out.get("us"), cg)

