"""IPOPT's side of a solve: the package's options, the iteration hook (progress, stop requests, the watchdog) and
Ctrl-C during a solve."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable

import casadi as ca
import numpy as np

from tripod_opt.ocp.result import Iteration
from tripod_opt.ocp.watchdog import Watchdog

DEFAULT_IPOPT = {
    "max_iter": 1000,
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "print_level": 5,
    "print_frequency_iter": 10,
    "sb": "yes",
    # monotone (Fiacco–McCormick) barrier: from the baseline it takes as many iterations as the adaptive one, each
    # cheaper (no quality-function search, one factorisation), and it reaches the optimum the full-row NLP reaches
    # (docs/optimisation.md, "Screened limit rows")
    "mu_strategy": "monotone",
}

WARM_START_IPOPT = {  # start from given primal and dual values, with the barrier parameter already small
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-6,
    "mu_strategy": "adaptive",  # from a nearby optimum: 10 iterations after a 1 mm margin change, 19 monotone
}

# A primal start that is already the optimum of a neighbouring problem (another grid: `ocp.start = "coarse"`):
# IPOPT's default barrier (0.1) would first push it back to the middle of its bounds. Started at 1e-6, N = 80
# from the N = 10 optimum takes 22 iterations, against 45 at 0.1 (which then lands in another local optimum) and
# 46 from the baseline (docs/optimisation.md "Coarse-to-fine start").
# Only for nearly feasible starts: from the screened optimum crossing a speed limit it cost 2 iterations and reached
# a 9 % worse optimum. The fatrop route has its own value (stagewise.NEAR_OPTIMUM_FATROP).
# The monotone barrier also with free durations or footholds (whose solves from the baseline use the adaptive one,
# FREE_SCHEDULE_IPOPT): from the N = 3 optimum with durations free, N = 10 took 21 iterations to the optimum the
# baseline start reaches, while the adaptive barrier, whatever its mu_init, stalled far from feasibility.
NEAR_OPTIMUM_IPOPT = {"mu_init": 1e-6, "mu_strategy": "monotone"}

# Free durations or footholds (`schedule.py`): IPOPT's adaptive barrier. From the baseline at 10 nodes per phase the
# monotone one took 118 / 32 / 75 iterations (durations / footholds / both free), the adaptive one 83 / 25 / 76
# (experiments/free_*.toml), to the same optima but durations free's, 0.6 % lower (9.403e-4 against 9.460e-4).
FREE_SCHEDULE_IPOPT = {"mu_strategy": "adaptive"}


class SigintDuringSolve:
    """Ctrl-C during `solve`: IPOPT ends at once and the solve raises KeyboardInterrupt after it returns.

    Python's default handler raises KeyboardInterrupt wherever Python code runs; during a solve that is inside
    one of CasADi's callbacks (the bridge, the lifted route's derivatives, the iteration hook), where CasADi
    turns it into an evaluation error: IPOPT gives up (NonIpopt_Exception_Thrown) and the interrupt would be
    lost, reported as a failed solve. This handler raises the same way and records that it did, so `solve`
    re-raises once IPOPT has returned. Installed only over Python's default handler in the main thread: a
    process that ignores SIGINT (a Dask worker) keeps ignoring it.
    """

    pending = False  # a SIGINT arrived during the current solve

    def __enter__(self) -> SigintDuringSolve:
        self.previous = None
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            type(self).pending = False
            self.previous = signal.signal(signal.SIGINT, self._handle)
        return self

    @classmethod
    def _handle(cls, signum, frame) -> None:
        cls.pending = True
        raise KeyboardInterrupt

    def __exit__(self, kind, value, traceback) -> None:
        if self.previous is None:  # not installed (another thread, or SIGINT handled elsewhere)
            return
        signal.signal(signal.SIGINT, self.previous)
        pending, type(self).pending = type(self).pending, False
        if pending and kind is None:
            raise KeyboardInterrupt


class IterationHook(ca.Callback):
    """nlpsol's `iteration_callback`: reports each iteration, and stops IPOPT when `should_stop()` says so or the
    watchdog (`watchdog.py`: stalled far from feasibility, or diverging) trips."""

    def __init__(self, n_x: int, n_g: int, n_p: int):
        ca.Callback.__init__(self)
        self.sizes = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "p": n_p, "lam_p": n_p, "f": 1}
        self.progress: Callable[[Iteration], None] | None = None
        self.should_stop: Callable[[], bool] | None = None
        self.watchdog: Watchdog | None = None
        self.count = 0
        self.bounds: tuple[np.ndarray, np.ndarray] | None = None  # (lbg, ubg) of the solve, set by `start`
        self.started = time.perf_counter()
        self.construct("iteration_hook", {})

    def start(self, bounds: tuple[np.ndarray, np.ndarray], progress, should_stop, watchdog: Watchdog) -> None:
        """Set up the hook for one solve."""
        self.bounds, self.progress, self.should_stop, self.watchdog = bounds, progress, should_stop, watchdog
        self.count, self.started = 0, time.perf_counter()

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        self.count += 1
        if SigintDuringSolve.pending:  # Ctrl-C arrived while no Python callback ran: stop at this iteration
            return [1]
        violation = 0.0
        if self.bounds is not None and self.sizes["g"]:
            g = np.asarray(arg[2]).ravel()
            with np.errstate(invalid="ignore"):
                violation = float(np.max(np.maximum(self.bounds[0] - g, g - self.bounds[1]), initial=0.0))
        objective = float(arg[1])
        if self.progress is not None:
            self.progress(Iteration(self.count - 1, objective, max(violation, 0.0),
                                    time.perf_counter() - self.started))
        tripped = self.watchdog is not None and self.watchdog(objective, violation)
        asked = self.should_stop is not None and self.should_stop()
        return [1 if tripped or asked else 0]
