"""The schedule as decision variables: phase durations and footholds (`[ocp.timing]`, `[ocp.footholds]`).

A new kind of decision variable of the OCP, in one place (docs/developing.md "Where to add things"): this
module creates the variables, their bounds and rows, and the per-point quantities the rest of the problem reads
from them; `GaitOcp` asks it for those and knows nothing of how they are made.

- **Durations** T_k, one per phase, bounded per phase (`config.phase_duration_bounds`). Each phase runs on
  normalised time s ∈ [0, 1], t = t_k + s T_k with t_k = Σ_{j<k} T_j, so d/dt = (1/T_k) d/ds (as TOWR scales
  its phases): the channels hold Q(s), Q' = dQ/ds, Q'' = d²Q/ds² on a fixed grid in s, and the point assembly
  turns them into v = Q'/T_k, a = Q''/T_k². The cycle Σ T_k equals the configured one (`cycle = "fixed"`) or lies
  within `cycle_bounds_s` and the speed bound (`cycle = "free"`).
- **Footholds** at t = 0, one (x, y) per foot inside a box around its configured one. The stride stays fixed:
  foot i is at p_i + n_i(k) (0, Δy) in phase k, n_i(k) the number of its swings that ended by then, so the cycle
  still climbs one stride and its end is its start shifted by Δy.

Both enter the problem only through the point vectors z = B x + b (affine in x: T_k, t_m = t_k + s_m T_k, the
cycle Σ T_k, and the feet's positions), which the point assembly passes on into u; every nonlinear use (1/T_k,
the ZMP's support line, the feet of the stance IK) happens there or in the rows of u, which keeps the lifted
route's exact Hessian exact (`lifted.py` requires the Lagrangian to be affine in x apart from z).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from tripod_opt.config.sections import Config
from tripod_opt.config.validation import phase_duration_bounds
from tripod_opt.motion.gait import Gait, Phase

DURATION_SCALE_S = 1.0  # unit of a stored duration variable
FOOTHOLD_SCALE_M = 0.01  # unit of a stored foothold variable
TIMING_ROWS = ("duration", "time", "cycle")  # the timing entries of z and u, in this order
N_FEET = 6  # x, y of feet 1–3


@dataclass
class Schedule:
    """The schedule of a GaitOcp: the gait's numbers, and the durations and footholds when they are variables."""

    gait: Gait
    free_timing: bool = False
    free_feet: bool = False
    duration_bounds_s: tuple[tuple[float, float], ...] = ()
    cycle: str = "fixed"
    cycle_bounds_s: tuple[float, float] = (0.0, np.inf)
    box_half_m: np.ndarray = field(default_factory=lambda: np.zeros((3, 2)))
    durations: ca.SX | None = None  # (K, 1) scaled, once `add_variables` ran
    feet: ca.SX | None = None  # (6, 1) scaled footholds at t = 0
    start_gait: Gait | None = None  # the schedule the free parts start at (a start's own); None: the gait's

    @classmethod
    def from_config(cls, cfg: Config, gait: Gait, start_gait: Gait | None = None) -> Schedule:
        """The schedule of `cfg` on `gait`; `start_gait` (kept only when something is free) is where it starts."""
        t, f = cfg.ocp.timing, cfg.ocp.footholds
        top = t.cycle_bounds_s[1]
        if t.min_speed_m_s > 0:
            top = min(top, gait.stride_m / t.min_speed_m_s)
        return cls(gait, t.free, f.free, tuple(phase_duration_bounds(cfg)) if t.free else (), t.cycle,
                   (t.cycle_bounds_s[0], top), np.array(f.box_half_m, dtype=float),
                   start_gait=start_gait if t.free or f.free else None)

    @property
    def free(self) -> bool:
        return self.free_timing or self.free_feet

    @property
    def extra_rows(self) -> int:
        """Entries the schedule adds to every point vector z (and passes on into u)."""
        return len(TIMING_ROWS) * self.free_timing + N_FEET * self.free_feet

    # --- variables and rows ----------------------------------------------------------------------------

    def add_variables(self, add) -> None:
        """Create the free parts with `add(name, shape, lower, upper, init)` (physical bounds, scaled storage)."""
        start = self.start_gait or self.gait
        if self.free_timing:
            lo, hi = np.array(self.duration_bounds_s, dtype=float).T
            initial = np.array([p.duration_s for p in start.phases])
            column = (np.vstack([lo, hi, np.clip(initial, lo, hi)]) / DURATION_SCALE_S)[:, :, None]
            self.durations = add("phase_durations", (initial.size, 1), *column)
        if self.free_feet:  # the box is around the gait's own footholds, whatever the start
            nominal = self.gait.footholds_m.ravel()
            half = self.box_half_m.ravel()
            initial = np.clip(start.footholds_m.ravel(), nominal - half, nominal + half)
            self.feet = add("footholds", (N_FEET, 1), ((nominal - half) / FOOTHOLD_SCALE_M)[:, None],
                            ((nominal + half) / FOOTHOLD_SCALE_M)[:, None], (initial / FOOTHOLD_SCALE_M)[:, None])

    def rows(self) -> list[tuple[ca.SX, np.ndarray, np.ndarray]]:
        """(expr, lower, upper) rows of the schedule itself, in seconds: the cycle's sum."""
        if not self.free_timing:
            return []
        total = ca.sum1(self.durations * DURATION_SCALE_S)
        if self.cycle == "fixed":
            return [(total, np.array([self.gait.cycle_s]), np.array([self.gait.cycle_s]))]
        return [(total, np.array([self.cycle_bounds_s[0]]), np.array([self.cycle_bounds_s[1]]))]

    # --- the free quantities as expressions of x -------------------------------------------------------

    def duration(self, k: int):
        return self.durations[k] * DURATION_SCALE_S if self.free_timing else self.gait.phases[k].duration_s

    def start(self, k: int):
        if not self.free_timing:
            return self.gait.phases[k].start_s
        return ca.sum1(self.durations[:k]) * DURATION_SCALE_S if k else ca.SX(0.0)

    def cycle_s(self):
        return ca.sum1(self.durations) * DURATION_SCALE_S if self.free_timing else self.gait.cycle_s

    def feet_of(self, phase: Phase):
        """(6,) where each foot is during `phase`, or (the swinging one) is going: the gait's `footholds_end_m`."""
        if not self.free_feet:
            return ca.DM(np.ravel(phase.footholds_end_m))
        shift = (phase.footholds_end_m - self.gait.footholds_m).ravel()  # the strides taken by the phase's end
        return self.feet * FOOTHOLD_SCALE_M + ca.DM(shift)

    def extras(self, phase: Phase, fractions: np.ndarray) -> ca.SX:
        """The schedule's rows of z at the phase's points at normalised times `fractions` (extra_rows, m)."""
        m = fractions.size
        parts = []
        if self.free_timing:
            k = phase.index
            ones = ca.DM.ones(1, m)
            parts += [self.duration(k) * ones, self.start(k) * ones + self.duration(k) * ca.DM(fractions).T,
                      self.cycle_s() * ones]
        if self.free_feet:
            parts.append(ca.repmat(self.feet_of(phase), 1, m))
        return ca.vertcat(*parts) if parts else ca.SX(0, m)

    # --- the solution ----------------------------------------------------------------------------------

    def chosen(self, values) -> Gait:
        """The gait of a solution: `values(expr)` evaluates an expression of x at it."""
        gait = self.gait
        durations = [p.duration_s for p in gait.phases]
        if self.free_timing:
            durations = list(np.ravel(values(self.durations)) * DURATION_SCALE_S)
        footholds = gait.footholds_m
        if self.free_feet:
            footholds = np.ravel(values(self.feet)).reshape(3, 2) * FOOTHOLD_SCALE_M
        phases, start = [], 0.0
        for phase, duration in zip(gait.phases, durations):
            shift_start = phase.footholds_start_m - gait.footholds_m
            shift_end = phase.footholds_end_m - gait.footholds_m
            phases.append(replace(phase, start_s=start, duration_s=float(duration),
                                  footholds_start_m=footholds + shift_start, footholds_end_m=footholds + shift_end))
            start += float(duration)
        return replace(gait, phases=tuple(phases), footholds_m=np.array(footholds))

    def active_bounds(self, chosen: Gait, tol: float = 1e-6) -> dict:
        """Which of the schedule's bounds a solution's gait sits on (within `tol`, s or m)."""
        out: dict = {}
        if self.free_timing:
            out["durations"] = [("lower" if abs(p.duration_s - lo) <= tol else "upper" if abs(p.duration_s - hi) <= tol
                                 else "") for p, (lo, hi) in zip(chosen.phases, self.duration_bounds_s)]
            if self.cycle == "free":
                lo, hi = self.cycle_bounds_s
                out["cycle"] = ("lower" if abs(chosen.cycle_s - lo) <= tol else
                                "upper" if abs(chosen.cycle_s - hi) <= tol else "")
        if self.free_feet:
            offset = chosen.footholds_m - self.gait.footholds_m
            out["footholds"] = [[("lower" if abs(o + h) <= tol else "upper" if abs(o - h) <= tol else "")
                                 for o, h in zip(off, half)] for off, half in zip(offset, self.box_half_m)]
        return out
