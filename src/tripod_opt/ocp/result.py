"""What a solve of the gait OCP gives: IPOPT's statuses, the result of a solve, and one iteration's report.

Below `problem.py` and `stagewise.py` (both return an `OcpResult`), so that neither imports the other for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
# IPOPT's own verdict that the rows cannot all hold (locally): the only statuses the elastic diagnosis is for
INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed")
CAPPED = ("Maximum_Iterations_Exceeded", "Maximum_CpuTime_Exceeded", "Maximum_WallTime_Exceeded")


@dataclass(frozen=True)
class OcpResult:
    status: str
    success: bool
    iterations: int
    solve_time_s: float
    bridge_time_s: float
    cost_terms: dict[str, float]
    objective: float
    x: np.ndarray  # scaled optimal decision vector
    worst_violation: dict[str, float]  # per family: max physical violation at the constraint points
    start: str
    lam_x: np.ndarray | None = None  # multipliers of the variable bounds, for a warm start
    lam_g: np.ndarray | None = None  # multipliers of the constraint rows
    watchdog: str = ""  # why the watchdog stopped IPOPT ("stalled", "diverged"), "" when it did not
    row_violation: float = float("nan")  # largest violation of a row's bounds at x (scaled rows)

    @property
    def stopped(self) -> bool:
        """IPOPT was stopped from outside (an iteration callback asked it to), not by its own criteria."""
        return self.status == "User_Requested_Stop"

    @property
    def outcome(self) -> str:
        """How IPOPT ended: "solved"; "infeasible" (IPOPT's own verdict that the rows cannot all hold, locally);
        "capped" (an iteration or time limit); "stalled" or "diverged" (the watchdog stopped it, `watchdog.py`);
        "stopped" (asked from outside) or "failed" (a numerical failure). Only "solved" is an answer: what the
        others mean for the problem is the elastic problem's decision (`checks.diagnose.decide`)."""
        if self.success:
            return "solved"
        if self.watchdog:
            return self.watchdog
        if self.status in INFEASIBLE:
            return "infeasible"
        if self.status in CAPPED:
            return "capped"
        return "stopped" if self.stopped else "failed"


@dataclass(frozen=True)
class Iteration:
    """What the iteration callback sees: IPOPT's iteration number, the current objective (scaled: 1 at the
    baseline) and the largest violation of a row's bounds (scaled rows, as IPOPT sees them)."""

    number: int
    objective: float
    violation: float = float("nan")
    elapsed_s: float = float("nan")  # since the solve started
