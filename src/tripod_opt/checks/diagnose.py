"""The elastic problem: whether the rows can hold, and if not which constraint family, phase, time and amount.

When a solve ends without an optimum, in whichever way (IPOPT's infeasibility verdict, a failed restoration,
an iteration or time cap, the watchdog's stall or divergence stop, a numerical failure) and its last iterate
breaks the rows, the same problem is solved again in elastic form (`Elastic`, a relaxation of `GaitOcp`'s
rows): each constraint family gets, in each phase, one slack s ≥ 0 that relaxes the finite sides of all its
rows there (lb − s ≤ row ≤ ub + s, rows in scaled units), with the penalty ρ Σ s. The elastic problem always
has a solution, and its optimum is the least uniform relaxation per family and phase — an exact penalty: for
ρ above the multipliers, slack stays zero wherever the original problem is feasible. `decide` turns it into
the verdict the user is told: slack needed — infeasible, and the (family, phase) pairs left with slack are
the diagnosis; no slack — feasible, and the elastic optimum is a feasible point to start from; no elastic
optimum within its own budget (`ocp.elastic_max_iter`) — undecided. Families marked `hard` (the dynamics)
stay exact: they are physics, not a requirement that could be given up.

The elastic problem starts from the solve's initial guess, not from where the failed solve stopped, so that
the verdict does not depend on the failed solve's path; each slack starts at the violation it relaxes there.
A (family, phase) pair is named only when some of its rows are violated by more than SLACK_TOL (scaled) at
the elastic optimum: slack left on rows that all hold is not a shortfall. For the ZMP family the shortfall
is also given in metres: the required margin minus the smallest margin of the elastic motion at the
constraint points. It can be read against the baseline's ZMP figure.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from tripod_opt.analysis.stability import zmp_on_support_line
from tripod_opt.config.sections import Config
from tripod_opt.ocp.builder import Rows, Variables
from tripod_opt.ocp.constraints import ConstraintBlock, Zmp
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.result import SUCCESS, Iteration, OcpResult

SLACK_TOL = 1e-6  # scaled units: rows with less slack than this count as satisfied
# ρ per unit of scaled slack, against the objective normalised to ≈ 1 and weighted by OBJECTIVE_WEIGHT. Exact
# while ρ exceeds OBJECTIVE_WEIGHT × the sum of the multipliers of the rows one slack relaxes: at the optima of
# benchmarks/robustness.py the largest row multiplier was 0.13 (a family's group in one phase has ≤ ~500 relaxed
# rows at 10 nodes per phase — six joints' two sides at 41 points: sum ≤ 65, so ρ = 1 leaves a factor 15). With
# ρ = 1e3 the elastic problem was a pure feasibility problem to IPOPT's scaling: 140 iterations and 12 s at 4
# nodes per phase (ending "acceptable") and 200–700 at 10, against 61 and 46.
ELASTIC_PENALTY = 1.0
OBJECTIVE_WEIGHT = 1e-3  # what is left of the original objective in the elastic one


@dataclass(frozen=True)
class Relaxed:
    """The relaxed rows of one block, lb − s ≤ row ≤ ub + s (scaled rows), s the slack of the row's family and
    phase (`Elastic`)."""

    block: ConstraintBlock
    slack: ca.MX  # (n, 1): each row's slack (the copy at its point)
    rows: slice  # where its relaxed rows are in the NLP's g


@dataclass
class Elastic:
    """The elastic relaxation of `GaitOcp`'s rows: lb − s ≤ row ≤ ub + s, s ≥ 0, and ρ Σ s added to the objective.

    One slack per constraint family and phase: the elastic optimum is the least uniform relaxation of each family
    in each phase (scaled rows), a number with a meaning of its own (half the width of an empty window; how far a
    foothold is out of reach). (One slack per row would make it an L1 relaxation, whose amounts are not unique: two
    one-sided rows of an empty window need a total slack of its width, shared between them in any proportion.)

    The slack of a (family, phase) is held as one copy per constraint point, consecutive copies tied by
    s_k − s_k' = 0, and shared by every row of the family at that point (the six joints' limits, the torque rows):
    a single variable in every row of a phase would be a dense column of IPOPT's linear systems, which doubled the
    elastic solve's time per iteration at 10 nodes per phase, while the rows of one point already share its
    variables, so a copy there adds no coupling. One copy per row instead (as before) made the elastic problem of
    a 60 mm ZMP margin 18650 rows and 8190 variables; per family and point it is 14 % and 45 % smaller.

    A side with an infinite bound gets no relaxed row: a one-sided row stays one row, a two-sided or equality row
    becomes two. Every copy starts at the largest violation its (family, phase) has at the initial guess
    (`starts`), so that IPOPT starts from a point that satisfies every relaxed row."""

    penalty: float = ELASTIC_PENALTY
    slacks: list[Relaxed] = field(default_factory=list)
    _copy: dict[tuple[str, int, float], ca.MX] = field(default_factory=dict)  # (family, phase, time) → its copy
    _first: dict[tuple[str, int], ca.MX] = field(default_factory=dict)  # one copy per (family, phase): penalised
    _last: dict[tuple[str, int], ca.MX] = field(default_factory=dict)  # the chain's end so far
    _excess: dict[tuple[str, int], list[ca.MX]] = field(default_factory=dict)  # violations it relaxes
    _variables: list[tuple[ca.MX, list[tuple[str, int]]]] = field(default_factory=list)  # and each entry's group

    def relax(self, block: ConstraintBlock, row: ca.MX, lower: np.ndarray, upper: np.ndarray,
              variables: Variables, rows: Rows) -> None:
        step = max(block.per_point, 1)
        point = [(block.family, int(p), float(t)) for p, t in zip(block.phase[::step], block.time_s[::step])]
        new = [key for key in dict.fromkeys(point) if key not in self._copy]
        if new:
            copies = variables.add(f"slack_{block.family}", (len(new), 1), 0.0, np.inf, 0.0)
            chain = []
            for i, key in enumerate(new):
                group = key[:2]
                if group in self._last:
                    chain.append(copies[i] - self._last[group])
                else:
                    self._first[group] = copies[i]
                self._copy[key], self._last[group] = copies[i], copies[i]
            if chain:
                rows.add(ca.vertcat(*chain), np.zeros(len(chain)), np.zeros(len(chain)))
            self._variables.append((copies, [key[:2] for key in new]))
        per_row = ca.vertcat(*[self._copy[point[r // step]] for r in range(block.size)])
        first = rows.size
        below, above = np.flatnonzero(np.isfinite(lower)), np.flatnonzero(np.isfinite(upper))
        if below.size:
            idx = below.tolist()
            rows.add(row[idx] + per_row[idx], lower[below], np.full(below.size, np.inf))
        if above.size:
            idx = above.tolist()
            rows.add(row[idx] - per_row[idx], np.full(above.size, -np.inf), upper[above])
        finite = 1e30  # an infinite side never binds: a large number keeps the start's arithmetic free of inf − inf
        excess = ca.fmax(ca.DM(np.maximum(lower, -finite)) - row, row - ca.DM(np.minimum(upper, finite)))
        for phase in np.unique(block.phase):
            members = np.flatnonzero(block.phase == phase).tolist()
            self._excess.setdefault((block.family, int(phase)), []).append(ca.mmax(excess[members]))
        self.slacks.append(Relaxed(block, per_row, slice(first, rows.size)))

    @property
    def starts(self) -> list[tuple[ca.MX, ca.MX]]:
        """(variable, expression of its start value): each copy at its group's largest violation, or 0."""
        start = {group: ca.fmax(ca.mmax(ca.vertcat(*parts)), 0.0) for group, parts in self._excess.items()}
        return [(copies, ca.vertcat(*[start[group] for group in groups])) for copies, groups in self._variables]

    def objective(self, f: ca.MX) -> ca.MX:
        return OBJECTIVE_WEIGHT * f + self.penalty * sum(self._first.values(), 0.0)


@dataclass(frozen=True)
class Shortfall:
    family: str
    phase: int
    swing_leg: int
    rows: int  # rows of this family and phase that needed slack
    max_slack: float  # physical units of the family's rows
    time_s: float  # when the largest slack occurs
    label: str
    zmp_shortfall_m: float | None = None  # ZMP only: required margin − smallest margin at the constraint points
    unit: str = ""  # of max_slack: the family's (e.g. N for grip, the adhesion missing)


@dataclass(frozen=True)
class Diagnosis:
    status: str  # IPOPT status of the elastic solve
    shortfalls: tuple[Shortfall, ...]
    iterations: int = -1  # of the elastic solve
    solve_time_s: float = float("nan")

    def as_dict(self) -> dict:
        return {"elastic_status": self.status, "elastic_iterations": self.iterations,
                "elastic_solve_time_s": self.solve_time_s, "shortfalls": [asdict(s) for s in self.shortfalls]}

    def text(self) -> str:
        unsolved = "" if self.status in SUCCESS else f", which itself ended with {self.status}"
        if not self.shortfalls:
            return (f"infeasibility diagnosis (elastic re-solve{unsolved}): the elastic problem needs no slack"
                    " (the failure is numerical, not a conflict of constraints)")
        lines = [f"infeasibility diagnosis (elastic re-solve{unsolved}): constraints that cannot all hold:"]
        for s in self.shortfalls:
            extra = f", ZMP margin short by {s.zmp_shortfall_m * 1e3:.2f} mm" if s.zmp_shortfall_m is not None else ""
            lines.append(
                f"  {s.family} in phase {s.phase} (swing leg {s.swing_leg or 'none'}): {s.rows} rows, "
                f"worst {s.max_slack:.4g}{' ' + s.unit if s.unit else ''} at t = {s.time_s:.3f} s ({s.label}){extra}"
            )
        return "\n".join(lines)


def _point_zmp_margins(ocp: GaitOcp, x: np.ndarray) -> dict[int, float]:
    """Smallest ZMP margin (m) at the constraint points of each swing phase: what the ZMP slack relaxes.

    Measured at the points, not on a finer grid: between the points an elastic motion may be anything
    (docs/model.md "Numerical notes": a swing leg whipped round can satisfy the points while the ZMP
    leaves the line in between).
    """
    (forces,) = ocp.values(x, ocp.points.forces)
    out = {}
    for phase in ocp.gait.swing_phases:
        cols = ocp.points.cols(phase.index)
        ia, ib = [leg - 1 for leg in phase.stance_legs]
        zmp = zmp_on_support_line(phase.footholds_start_m[ia], phase.footholds_start_m[ib],
                                  forces[2 * ia : 2 * ia + 2, cols].T, forces[2 * ib : 2 * ib + 2, cols].T)
        out[phase.index] = float(np.min(zmp.margin_m))
    return out


def elastic_config(cfg: Config, ipopt: dict | None = None, limit_rows: str | None = None) -> Config:
    """`cfg` for the elastic solve: IPOPT's options with the elastic problem's own iteration budget
    (`ocp.elastic_max_iter`, whatever cap the config set for the solve), then `ipopt`; `limit_rows` overrides
    `ocp.limit_rows`.

    The elastic problem keeps IPOPT's adaptive barrier unless the config names one: with the monotone one (the
    solves' default) the elastic solve of a 60 mm ZMP margin ran out of its 1000 iterations and its relaxed
    rows named twelve row groups instead of the ZMP's."""
    options = {"mu_strategy": "adaptive", **cfg.ocp.ipopt}
    options["max_iter"] = cfg.ocp.elastic_max_iter
    for cap in ("max_cpu_time", "max_wall_time"):  # the solve's caps are not the elastic problem's
        options.pop(cap, None)
    options.update(ipopt or {})
    ocp_cfg = dataclasses.replace(cfg.ocp, ipopt=options, limit_rows=limit_rows or cfg.ocp.limit_rows)
    return dataclasses.replace(cfg, ocp=ocp_cfg)


@dataclass(frozen=True)
class ElasticSolve:
    """The elastic problem of a GaitOcp, its relaxation and IPOPT's result on it."""

    ocp: GaitOcp
    relaxation: Elastic
    result: OcpResult

    @property
    def solved(self) -> bool:
        return self.result.success


def solve_elastic(ocp: GaitOcp, progress=print, ipopt: dict | None = None,
                  limit_rows: str | None = None, iterations: Callable[[Iteration], None] | None = None) -> ElasticSolve:
    """Build and solve the elastic problem of `ocp` from the same initial guess (`elastic_config`); `iterations`
    is the solve's progress hook (a log line every few IPOPT iterations in a run)."""
    relaxation = Elastic()
    elastic = GaitOcp(ocp.robot, ocp.gait, elastic_config(ocp.cfg, ipopt, limit_rows), bridge=ocp.bridge,
                      relaxation=relaxation, catalogue=tuple(type(f) for f in ocp.families), progress=progress)
    return ElasticSolve(elastic, relaxation, elastic.solve(progress=iterations))


def diagnosis_of(solve: ElasticSolve) -> Diagnosis:
    """The (family, phase) pairs whose rows need slack at the elastic point, with where and how much."""
    elastic, relaxation, result = solve.ocp, solve.relaxation, solve.result
    found: dict[tuple[str, int], Shortfall] = {}
    units = {f.name: f.unit for f in elastic.families}
    values = dict(zip((id(b) for b in elastic.blocks), elastic.block_values(result.x)))
    slack_values = elastic.values(result.x, [r.slack for r in relaxation.slacks]) if relaxation.slacks else []
    for relaxed, slack in zip(relaxation.slacks, slack_values):
        block, slack = relaxed.block, np.ravel(slack)
        excess = block.excess(values[id(block)])  # physical, > 0 where violated
        # a row counts when it needs slack and is violated: slack left on rows that hold is not a shortfall
        short = (slack > SLACK_TOL) & (excess / block.scale > SLACK_TOL)
        for phase in np.unique(block.phase[short]):
            rows = short & (block.phase == phase)
            k = int(np.argmax(np.where(rows, excess, -np.inf)))
            key = (block.family, int(phase))
            entry = Shortfall(block.family, int(phase), elastic.gait.phases[int(phase)].swing_leg, int(rows.sum()),
                              float(excess[k]), float(block.time_s[k]), block.label, unit=units.get(block.family, ""))
            old = found.get(key)
            if old is None or entry.max_slack > old.max_slack:
                found[key] = entry
    zmp_family = next((f for f in elastic.families if isinstance(f, Zmp)), None)
    if zmp_family is not None and any(f == zmp_family.name for f, _ in found):
        margins = _point_zmp_margins(elastic, result.x)
        for (family, phase), entry in list(found.items()):
            if family == zmp_family.name:
                found[(family, phase)] = Shortfall(**{**asdict(entry),
                                                      "zmp_shortfall_m": zmp_family.margin_m - margins[phase]})
    ordered = tuple(sorted(found.values(), key=lambda s: (s.phase, s.family)))
    return Diagnosis(status=result.status, shortfalls=ordered, iterations=result.iterations,
                     solve_time_s=result.solve_time_s)


def diagnose(ocp: GaitOcp, progress=print, ipopt: dict | None = None) -> Diagnosis:
    """Re-solve `ocp`'s problem elastically and report the rows that need slack, by family and phase.

    The elastic problem has every limit row, the screened families' too (`ocp.limit_rows`): a velocity or torque
    limit may be the conflict, and without them the relaxed motion runs fast and IPOPT needs more iterations
    (screened, 123, 95 and 46 iterations on the three infeasible cases of benchmarks/robustness.py, against 48,
    52 and 33 with every row). `ipopt` overrides IPOPT's options of the elastic solve (after `elastic_config`)."""
    return _elastic(ocp, progress, ipopt)[0]


def _elastic(ocp: GaitOcp, progress, ipopt: dict | None,
             iterations: Callable[[Iteration], None] | None = None) -> tuple[Diagnosis, ElasticSolve]:
    progress("diagnosing: solving the elastic problem (every constraint row relaxed with a penalised slack)")
    solve = solve_elastic(ocp, progress, ipopt, limit_rows="all", iterations=iterations)
    progress(f"the elastic problem: {solve.result.status} after {solve.result.iterations} iterations "
             f"({solve.result.solve_time_s:.2f} s)")
    return diagnosis_of(solve), solve


FEASIBLE_TOL = SLACK_TOL  # scaled rows: a point whose rows all hold within this is feasible


@dataclass(frozen=True)
class Decision:
    """What a solve that ended without an optimum means for the problem, as the elastic problem decides it.

    - "infeasible": the elastic optimum needs slack: `diagnosis` names the family, phase, time and amount;
    - "feasible": a point satisfying every row exists (`point`: its problem and decision vector) — the last
      iterate itself when it already satisfied them, else the elastic optimum, which needs no slack;
    - "undecided": the elastic solve ended without an optimum as well (its own budget, `ocp.elastic_max_iter`).
    """

    verdict: str
    diagnosis: Diagnosis | None  # None when the last iterate was already feasible (no elastic solve)
    point: tuple[GaitOcp, np.ndarray] | None
    source: str  # where `point` comes from
    seconds: float

    def text(self) -> str:
        """One line, or the diagnosis' lines when infeasible."""
        if self.verdict == "infeasible":
            return self.diagnosis.text()
        if self.verdict == "feasible":
            if self.diagnosis is None:
                return "the last iterate satisfies every row"
            return (f"the elastic problem needs no slack ({self.diagnosis.iterations} iterations, "
                    f"{self.seconds:.1f} s): the rows can all hold")
        d = self.diagnosis
        return (f"the elastic problem did not decide either: it ended with {d.status} after {d.iterations} "
                f"iterations ({self.seconds:.1f} s; budget ocp.elastic_max_iter)")

    def as_dict(self) -> dict:
        return {"verdict": self.verdict, "source": self.source, "seconds": self.seconds,
                **({"elastic": self.diagnosis.as_dict()} if self.diagnosis is not None else {})}


def decide(ocp: GaitOcp, result: OcpResult, progress=print,
           iterations: Callable[[Iteration], None] | None = None) -> Decision:
    """The elastic problem's decision on `result`, a solve of `ocp` that ended without an optimum (any way:
    IPOPT's infeasibility verdict, a failed restoration, a cap, the watchdog, a numerical failure); `iterations`
    is the elastic solve's progress hook."""
    started = time.perf_counter()
    if result.row_violation <= FEASIBLE_TOL:
        return Decision("feasible", None, (ocp, result.x), "the last iterate", 0.0)
    diagnosis, solve = _elastic(ocp, progress, None, iterations)
    seconds = time.perf_counter() - started
    if diagnosis.shortfalls and solve.solved:
        return Decision("infeasible", diagnosis, None, "", seconds)
    if solve.solved:
        return Decision("feasible", diagnosis, (solve.ocp, solve.result.x), "the elastic problem", seconds)
    return Decision("undecided", diagnosis, None, "", seconds)
