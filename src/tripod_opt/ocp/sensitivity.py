"""What each limit costs: dJ*/d(limit) at an optimum, from the solver's multipliers, with no extra solve.

By the envelope theorem (Fiacco, *Introduction to Sensitivity and Stability Analysis in Nonlinear
Programming*, 1983, Thm. 3.4.1; Nocedal & Wright §12.8), at a regular optimum of min f(x; p) s.t. l ≤ g(x; p) ≤ u
the optimal objective moves with a bound as dJ*/du_i = −λ_i (and dJ*/dl_i = −λ_i), λ the multiplier of that row
in IPOPT's sign (positive where the upper bound is active, negative where the lower is), and with a parameter
as dJ*/dp = ∂L/∂p = ∂f/∂p + λᵀ ∂g/∂p (CasADi's `lam_p`; computed here from the same expressions, which the
lifted route's callbacks do not give CasADi). A configured limit sets many rows and node bounds at once — the
trunk's x bound every point's row and every node's simple bound — so its sensitivity is the sum over them.

The NLP is scaled (rows by their physical scale, the objective by its value at the start: `problem.py`), so a
scaled multiplier becomes a physical one by the row's scale over the objective's scale. Each entry gives the
limit's value and dJ*/d(limit) per unit a designer thinks in (mm, mrad, rad/s, mN·m, N, 0.1 s), also as % of
∫Στ² dt, and what loosening the limit by that unit buys (`gain_per_unit`: the objective's decrease, > 0 when the
limit binds), by which the entries are sorted. `moved` gives the same NLP with one limit moved (a warm re-solve
checks the prediction: tests/test_sensitivity.py, benchmarks/sensitivity.py).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tripod_opt.ocp.constraints import JointLimits, Reach, TorqueLimits, TrunkBounds, VelocityLimits
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import OcpResult
from tripod_opt.ocp.schedule import DURATION_SCALE_S, FOOTHOLD_SCALE_M

ACTIVE = 1e-10  # |λ| (scaled) below this is an inactive bound
DISPLAY = {"m": ("mm", 1e-3), "rad": ("mrad", 1e-3), "rad/s": ("rad/s", 1.0), "N·m": ("mN·m", 1e-3),
           "N": ("N", 1.0), "s": ("0.1 s", 0.1)}  # SI unit → (display unit, SI per display unit)


@dataclass(frozen=True)
class Sensitivity:
    """dJ*/d(limit) of one configured limit at the optimum."""

    limit: str  # e.g. "trunk x upper", "leg 1 hip lower", "ZMP margin"
    family: str
    value: float  # the limit's value in `unit`
    unit: str  # display unit
    d_objective_per_unit: float  # dJ* per unit increase of the limit's value (J*: the objective in its SI unit)
    percent_per_unit: float  # the same, % of ∫Στ² dt at the optimum
    loosen: int  # +1: loosening the limit increases its value (an upper bound); −1: decreases it
    # bounds it moves: (entries of lbg or ubg, their d(bound)/d(limit) in SI, scaled) and the same for x
    rows: tuple[np.ndarray, np.ndarray, np.ndarray] = field(default=(np.zeros(0, int),) * 3, repr=False)
    xs: tuple[np.ndarray, np.ndarray, np.ndarray] = field(default=(np.zeros(0, int),) * 3, repr=False)
    parameter: str = ""  # the NLP parameter it is, if one (moved through the config instead)

    @property
    def gain_per_unit(self) -> float:
        """The objective's decrease per unit of loosening (> 0 when the limit costs)."""
        return -self.loosen * self.d_objective_per_unit

    @property
    def gain_percent_per_unit(self) -> float:
        return -self.loosen * self.percent_per_unit

    def as_dict(self) -> dict:
        return {"limit": self.limit, "family": self.family, "value": self.value, "unit": self.unit,
                "d_objective_per_unit": self.d_objective_per_unit, "percent_per_unit": self.percent_per_unit,
                "gain_percent_per_unit_loosened": self.gain_percent_per_unit}


def _display(unit: str) -> tuple[str, float]:
    return DISPLAY.get(unit, (unit, 1.0))


class _Gather:
    """Sums −λ (d bound/d limit) over the rows and node bounds one limit moves (scaled → physical)."""

    def __init__(self, ocp: GaitOcp, result: OcpResult):
        self.ocp, self.lam_g, self.lam_x = ocp, result.lam_g, result.lam_x
        self.scale = ocp.objective_scale  # J_scaled = J · scale

    def rows(self, index: np.ndarray, slope: np.ndarray, side: int) -> tuple[float, tuple]:
        """dJ/d(limit) from rows `index` whose `side` bound (+1 upper, −1 lower) moves by `slope` (scaled) per
        unit of the limit; only rows whose multiplier says that side is active count."""
        lam = self.lam_g[index]
        on = side * lam > ACTIVE
        return float(-np.sum(lam[on] * slope[on]) / self.scale), (index[on], slope[on], np.full(on.sum(), side))

    def xs(self, index: np.ndarray, slope: np.ndarray, side: int) -> tuple[float, tuple]:
        lam = self.lam_x[index]
        on = side * lam > ACTIVE
        return float(-np.sum(lam[on] * slope[on]) / self.scale), (index[on], slope[on], np.full(on.sum(), side))


def _box_entries(ocp: GaitOcp, g: _Gather, family) -> list[Sensitivity]:
    """Every coordinate and side of the family's boxes: its rows between the nodes and its node bounds."""
    out = []
    boxes = family.boxes()
    base_lo, base_hi = ocp.node_bounds([b for f in ocp.enabled for b in f.boxes()])
    blocks = {b.label: (b, rows) for b, rows in zip(ocp.blocks, ocp.block_rows)
              if b.family == family.name and rows is not None}
    unit = family.unit.split(",")[0].strip() if family.name != "trunk_bounds" else ""
    for box in boxes:
        block = blocks.get(box.label)
        for k, coord in enumerate(box.coords):
            coord_unit = unit or ("rad" if coord == 2 else "m")
            shown, per = _display(coord_unit)
            for side, name, value in ((+1, "upper", box.upper[k]), (-1, "lower", box.lower[k])):
                d_rows, rows = 0.0, (np.zeros(0, int),) * 3
                if block is not None:
                    b, where = block
                    index = np.arange(where.start, where.stop)[k::len(box.coords)]
                    d_rows, rows = g.rows(index, np.full(index.size, 1.0) / b.scale[k::len(box.coords)], side)
                moved = [dataclasses.replace(b2, **{name: tuple(v + (1e-3 if (b2 is box and i == k) else 0.0)
                                                               for i, v in enumerate(getattr(b2, name)))})
                         for f in ocp.enabled for b2 in f.boxes()]
                lo, hi = ocp.node_bounds(moved)
                new, old = (hi, base_hi) if side > 0 else (lo, base_lo)
                changed = np.flatnonzero(new != old)
                slope = (new[changed] - old[changed]) / 1e-3
                d_xs, xs = g.xs(changed, slope, side)
                d = (d_rows + d_xs) * per
                label = f"{box.label.split(',')[0] if family.name != 'trunk_bounds' else _trunk_label(coord)} {name}"
                out.append(Sensitivity(label, family.name, value / per, shown, d, 0.0, side, rows, xs))
    return out


def _trunk_label(coord: int) -> str:
    return ("trunk x", "trunk y − the paper's line", "trunk yaw")[coord]


def _reach_entries(ocp: GaitOcp, g: _Gather, family: Reach) -> list[Sensitivity]:
    out = []
    for b, where in zip(ocp.blocks, ocp.block_rows):
        if b.family != family.name or where is None:
            continue
        index = np.arange(where.start, where.stop)
        leg = b.label.split(" hip")[0]
        for side, name in ((+1, "outer"), (-1, "inner")):
            bound = (b.upper if side > 0 else b.lower)[0]  # the squared radius the rows hold (buffers in)
            radius = float(np.sqrt(bound))
            # d(r²)/dr = 2r: the bound of every row moves by 2r per unit of the radius
            d, rows = g.rows(index, np.full(index.size, 2.0 * radius) / b.scale, side)
            eps = family.epsilon_m + family.buffer_m
            configured = radius + eps if side > 0 else radius - eps
            out.append(Sensitivity(f"reach {leg} {name} radius", family.name, configured * 1e3, "mm", d * 1e-3, 0.0,
                                   side, rows))
    return out


def _torque_entries(ocp: GaitOcp, g: _Gather, family: TorqueLimits) -> list[Sensitivity]:
    out = []
    for b, where in zip(ocp.blocks, ocp.block_rows):
        if b.family != family.name or where is None:
            continue
        for j in range(6):
            index = np.arange(where.start, where.stop)[j::6]
            for side, name in ((+1, "upper"), (-1, "lower")):
                d, rows = g.rows(index, np.ones(index.size) / b.scale[j::6], side)
                out.append(Sensitivity(f"joint {j + 1} torque {name}", family.name,
                                       side * family.tau_max[j] * 1e3, "mN·m", d * 1e-3, 0.0, side, rows))
    return out


def _grip_entries(ocp: GaitOcp, g: _Gather) -> list[Sensitivity]:
    """F_adh: the upper bound of every 'adhesion each contact row needs' row."""
    index, slope = [], []
    for b, where in zip(ocp.blocks, ocp.block_rows):
        if b.family == "grip" and where is not None and "≤ F_adh" in b.label:
            index.append(np.arange(where.start, where.stop))
            slope.append(1.0 / b.scale)
    if not index:
        return []
    d, rows = g.rows(np.concatenate(index), np.concatenate(slope), +1)
    return [Sensitivity("adhesion F_adh", "grip", ocp.cfg.grip.adhesion_N, "N", d, 0.0, +1, rows)]


def _parameter_entries(ocp: GaitOcp, result: OcpResult) -> list[Sensitivity]:
    """The ZMP margin, an NLP parameter: ∂L/∂p at the optimum."""
    if "zmp.margin_m" not in ocp.params.names:
        return []
    k = ocp.params.names.index("zmp.margin_m")
    df, dg = ocp.values(result.x, [ca.jacobian(ocp.f, ocp.p), ca.jacobian(ocp.g, ocp.p)])
    d = (float(df.ravel()[k]) + float(result.lam_g @ dg[:, k])) / ocp.objective_scale
    margin = ocp.cfg.stability.zmp_margin_m
    return [Sensitivity("ZMP margin", "zmp", margin * 1e3, "mm", d * 1e-3, 0.0, -1, parameter="zmp.margin_m")]


def _indices(ocp: GaitOcp, var) -> np.ndarray:
    """Where the entries of a decision variable are in x."""
    jac = np.array(ca.DM(ca.jacobian(var, ocp.x).sparsity(), 1))
    return np.array([int(np.flatnonzero(row)[0]) for row in jac])


def schedule_entries(ocp: GaitOcp, result: OcpResult) -> list[Sensitivity]:
    """A free schedule's bounds (durations, the cycle, the footholds' boxes): multipliers of their variables and
    of the cycle's row, at the free problem's optimum."""
    sched, g = ocp.schedule, _Gather(ocp, result)
    out: list[Sensitivity] = []
    if sched.free_timing:
        index = _indices(ocp, sched.durations)
        for k, (i, (lo, hi)) in enumerate(zip(index, sched.duration_bounds_s)):
            for side, name, value in ((+1, "upper", hi), (-1, "lower", lo)):
                d, xs = g.xs(np.array([i]), np.array([1.0 / DURATION_SCALE_S]), side)
                out.append(Sensitivity(f"phase {k} duration {name}", "timing", value / 0.1, "0.1 s", d * 0.1, 0.0,
                                       side, xs=xs))
        rows = np.arange(ocp.schedule_rows.start, ocp.schedule_rows.stop)
        for side, name in ((+1, "upper"), (-1, "lower")):
            d, found = g.rows(rows, np.ones(rows.size), side)
            value = ocp.gait.cycle_s if sched.cycle == "fixed" else sched.cycle_bounds_s[side > 0]
            label = "cycle (fixed)" if sched.cycle == "fixed" else f"cycle {name}"
            if sched.cycle == "fixed" and side < 0:
                continue  # one equality: its multiplier's sign says which way
            if sched.cycle == "fixed":
                lam = result.lam_g[rows]
                d, found = float(-lam.sum() / g.scale), (rows, np.ones(rows.size), np.sign(lam).astype(int))
            out.append(Sensitivity(label, "timing", value / 0.1, "0.1 s", d * 0.1, 0.0, side, found))
    if sched.free_feet:
        index = _indices(ocp, sched.feet)
        nominal, half = sched.gait.footholds_m.ravel(), sched.box_half_m.ravel()
        for n, i in enumerate(index):
            for side, name in ((+1, "upper"), (-1, "lower")):
                d, xs = g.xs(np.array([i]), np.array([1.0 / FOOTHOLD_SCALE_M]), side)
                value = nominal[n] + side * half[n]
                out.append(Sensitivity(f"foot {n // 2 + 1} {'xy'[n % 2]} {name} (box)", "footholds", value * 1e3,
                                       "mm", d * 1e-3, 0.0, side, xs=xs))
    return out


def sensitivities(ocp: GaitOcp, result: OcpResult, free: tuple[GaitOcp, OcpResult] | None = None,
                  tol: float = 1e-12) -> list[Sensitivity]:
    """Every configured limit of `ocp` at its optimum `result` with dJ*/d(limit), the binding ones first (by what
    loosening them buys); `free` adds a free schedule's bounds from its own optimum. Limits whose derivative is
    below `tol` (SI) are left out: they do not bind."""
    g = _Gather(ocp, result)
    entries: list[Sensitivity] = _parameter_entries(ocp, result)
    for family in ocp.enabled:
        if isinstance(family, (JointLimits, VelocityLimits, TrunkBounds)):
            entries += _box_entries(ocp, g, family)
        elif isinstance(family, Reach):
            entries += _reach_entries(ocp, g, family)
        elif isinstance(family, TorqueLimits):
            entries += _torque_entries(ocp, g, family)
    entries += _grip_entries(ocp, g)
    if free is not None:
        entries += schedule_entries(*free)
    tau_sq = result.cost_terms.get("tau_sq", np.nan)
    objective = result.objective / ocp.objective_scale
    base = tau_sq if np.isfinite(tau_sq) and tau_sq > 0 else objective
    kept = [dataclasses.replace(e, percent_per_unit=100.0 * e.d_objective_per_unit / base) for e in entries
            if abs(e.d_objective_per_unit) > tol]
    return sorted(kept, key=lambda e: -e.gain_per_unit)


def moved(ocp: GaitOcp, entry: Sensitivity, step: float) -> tuple[GaitOcp, Callable | None]:
    """`ocp` with `entry`'s limit moved by `step` (its display unit, in the direction that increases its value):
    the same NLP with the bounds it sets moved (or, for the ZMP margin, the parameter), for a warm re-solve."""
    if entry.parameter:
        cfg = ocp.cfg
        margin = cfg.stability.zmp_margin_m + step * 1e-3
        return ocp.with_config(dataclasses.replace(cfg, stability=dataclasses.replace(cfg.stability,
                                                                                        zmp_margin_m=margin))), None
    si = step * _si_per_unit(entry.unit)
    lbg, ubg, lbx, ubx = ocp.lbg.copy(), ocp.ubg.copy(), ocp.lbx.copy(), ocp.ubx.copy()
    for (index, slope, side), (lower, upper) in ((entry.rows, (lbg, ubg)), (entry.xs, (lbx, ubx))):
        up, down = side > 0, side < 0
        upper[index[up]] += slope[up] * si
        lower[index[down]] += slope[down] * si
    return ocp.with_bounds(lbx, ubx, lbg, ubg), None


def _si_per_unit(unit: str) -> float:
    return {"mm": 1e-3, "mrad": 1e-3, "mN·m": 1e-3, "0.1 s": 0.1}.get(unit, 1.0)


def summary(entries: list[Sensitivity], count: int = 12) -> list[dict]:
    """summary.json's `gaits.optimal.sensitivities`: the binding limits, costliest first."""
    return [e.as_dict() for e in entries[:count]]
