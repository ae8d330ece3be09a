"""When to stop IPOPT early: a solve that has stalled far from feasibility, or that is diverging.

IPOPT proves a problem infeasible only by converging its restoration phase to a stationary point of the
violation, and on this problem that took 233–714 iterations on one machine and never happened within 1000 on
another (a 60 mm ZMP margin at 4 nodes per phase diverged to an objective of 1e13 instead): whether a user
heard the truth depended on IPOPT's path. So a solve is stopped as soon as it is clearly not converging and
the elastic problem (`checks.diagnose`) decides what the user is told. Both rules read only what every
iteration reports — the objective (scaled: 1 at the initial guess) and the largest row violation (scaled
rows, as IPOPT sees them):

- **stalled**: no iterate of the last `window` iterations came within `STALL_VIOLATION` of feasibility, and none
  had an objective below the start's: IPOPT keeps paying objective for feasibility and does not get it.
  Measured on the iteration histories of the 31 feasible and infeasible cases of `benchmarks/robustness.py`
  (every objective, grids of 4 to 16 nodes, from the baseline) and the shipped experiments, each on four IPOPT
  paths (the defaults; `mu_init` 0.05; the adaptive barrier; MUMPS unscaled with the AMD order): no feasible solve
  spent more than 19 iterations in a row both above 1e-2 and above the start's objective (τ² + peak + energy
  with `mu_init` 0.05; most spent under 10), while the infeasible ones (a 60 mm ZMP margin at 4 and 10 nodes per
  phase, the paper's trunk line with the ZMP rows, the shipped `optimal_swing` and `paper_baseline`) never once
  came below 1.7e-2 nor below the start's objective, from their first iteration to IPOPT's own verdict 44–418
  iterations later. A window of 30 stops those at iteration 29 or 30 and leaves the feasible ones a factor 1.6
  (it was 50). The objective's part is what makes it safe: the violation alone stays above 1e-2 for 41
  iterations in a row in a feasible 3-2-1 leg order at 4 nodes per phase, whose objective drops below the
  start's, and for up to 66 in the free-schedule problems (`schedule.py`: durations and footholds free), whose
  objective falls to a fifth of the start's. Those free-schedule solves get twice the window
  (`FREE_SCHEDULE_STALL_FACTOR`): on other barrier paths than the package's they looked stalled for up to 32
  iterations in a row. A feasible solve stopped by mistake is not lost: the elastic problem finds it feasible and
  it is solved again from the feasible point.
- **diverged**: the objective or the violation above `factor` times its value at the start (floored at 1), or
  not finite. The feasible solves never went above 63 times the start's objective or 7 times its violation;
  once a solve blows up it passes 1e4 within a few iterations (830 to 1.5e6 in 25).

A stop is not a verdict: the elastic problem decides whether the rows can hold, and a feasible problem is
solved again from the elastic problem's feasible point (`experiment.run_optimal`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

STALL_VIOLATION = 1e-2  # scaled rows: 1 % of a row's physical scale
# The window with free durations or footholds (`GaitOcp.watchdog_rule`): their feasible solves spent up to 18
# stalled-looking iterations in a row on the package's path (the adaptive barrier), but 26–32 with the monotone
# barrier or the probing and LOQO oracles, which a window of 30 would stop; 60 leaves those a factor 1.9.
FREE_SCHEDULE_STALL_FACTOR = 2


@dataclass(frozen=True)
class WatchdogRule:
    """The two rules' numbers (`ocp.stall_iterations`, `ocp.divergence_factor`); 0 switches a rule off."""

    window: int = 30  # iterations
    factor: float = 1e4  # × the start's objective and violation

    def watch(self) -> Watchdog:
        return Watchdog(self)


class Watchdog:
    """The state of one solve under a `WatchdogRule`: call it at every iteration; `reason` says why it tripped."""

    def __init__(self, rule: WatchdogRule):
        self.rule = rule
        self.reason = ""  # "stalled", "diverged" or "" (not tripped)
        self._recent: deque[tuple[float, float]] = deque(maxlen=max(rule.window, 1))  # (objective, violation)
        self._start: tuple[float, float] | None = None
        self._first_objective = math.nan

    def __call__(self, objective: float, violation: float) -> bool:
        """Record one iteration; True when the solve should stop."""
        if self.reason:
            return True
        if self._start is None:
            self._start = (max(abs(objective), 1.0), max(violation, 1.0))
            self._first_objective = objective
        if self.rule.factor > 0 and (not (math.isfinite(objective) and math.isfinite(violation))
                                     or objective > self.rule.factor * self._start[0]
                                     or violation > self.rule.factor * self._start[1]):
            self.reason = "diverged"
        self._recent.append((objective, violation))
        if (self.rule.window > 0 and len(self._recent) == self.rule.window
                and min(v for _, v in self._recent) > STALL_VIOLATION
                and min(f for f, _ in self._recent) > self._first_objective):
            self.reason = self.reason or "stalled"
        return bool(self.reason)
