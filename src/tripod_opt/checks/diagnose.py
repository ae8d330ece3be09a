"""Infeasibility diagnosis: which constraint family, in which phase, when, by how much.

When IPOPT cannot satisfy the gait OCP, the same problem is solved again in
elastic form (`Elastic`, a relaxation of `GaitOcp`'s rows): each constraint
family gets, in each phase, one slack s ≥ 0 that relaxes all its rows there
(lb − s ≤ row ≤ ub + s, rows in scaled units), with the penalty ρ Σ s. The
optimum is the least uniform relaxation per family and phase — an exact
penalty: for ρ above the multipliers, slack stays zero wherever the original
problem is feasible. The (family, phase) pairs left with slack are the
diagnosis. Families marked `hard` (the dynamics) stay exact: they are
physics, not a requirement that could be given up.
A (family, phase) pair is named only when some of its rows are violated by
more than SLACK_TOL (scaled) at the elastic optimum: slack left on rows that
all hold is not a shortfall (an elastic solve that stopped early leaves some).
`run_optimal` asks for a diagnosis only when IPOPT reported the problem
infeasible (`problem.INFEASIBLE`); the elastic solve gets at least IPOPT's
default iteration limit, whatever cap the config set for the original.
For the ZMP family the shortfall is also given in metres: the required margin
minus the smallest margin of the elastic motion at the constraint points. It
can be read against the baseline's ZMP figure.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from tripod_opt.analysis.stability import zmp_on_support_line
from tripod_opt.config import Config
from tripod_opt.ocp.channels import sparse_dm
from tripod_opt.ocp.constraints import ConstraintBlock, Zmp
from tripod_opt.ocp.problem import DEFAULT_IPOPT, SUCCESS, GaitOcp, Rows, Variables

SLACK_TOL = 1e-6  # scaled units: rows with less slack than this count as satisfied
ELASTIC_PENALTY = 1e3  # per unit of scaled slack, against an objective normalised to ≈ 1
OBJECTIVE_WEIGHT = 1e-3  # what is left of the original objective in the elastic one


@dataclass
class Elastic:
    """One slack per (block, phase): lb − s ≤ row ≤ ub + s, and ρ Σ s added to the objective."""

    penalty: float = ELASTIC_PENALTY
    slacks: list[tuple[ConstraintBlock, np.ndarray, ca.MX]] = field(default_factory=list)

    def relax(self, block: ConstraintBlock, row: ca.MX, lower: np.ndarray, upper: np.ndarray,
              variables: Variables, rows: Rows) -> None:
        phases = np.unique(block.phase)
        slack = variables.add(f"slack_{block.family}", (phases.size, 1), 0.0, np.inf, 0.0)
        spread = sparse_dm((block.phase[:, None] == phases[None, :]).astype(float)) @ slack
        rows.add(row + spread, lower, np.full(lower.size, np.inf))
        rows.add(row - spread, np.full(upper.size, -np.inf), upper)
        self.slacks.append((block, phases, slack))

    def objective(self, f: ca.MX) -> ca.MX:
        total = 0.0
        for _, _, slack in self.slacks:
            total = total + ca.sum1(slack)
        return OBJECTIVE_WEIGHT * f + self.penalty * total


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

    def as_dict(self) -> dict:
        return {"elastic_status": self.status, "shortfalls": [asdict(s) for s in self.shortfalls]}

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


def elastic_config(cfg: Config, ipopt: dict | None = None) -> Config:
    """`cfg` for the elastic solve: IPOPT's options with at least the default iteration limit, then `ipopt`, and
    every limit row.

    The elastic problem keeps IPOPT's adaptive barrier unless the config names one: with the monotone one (the
    solves' default) the elastic solve of a 60 mm ZMP margin ran out of its 1000 iterations and its relaxed
    rows named twelve row groups instead of the ZMP's."""
    options = {"mu_strategy": "adaptive", **cfg.ocp.ipopt}
    options["max_iter"] = max(int(options.get("max_iter", 0)), DEFAULT_IPOPT["max_iter"])
    options.update(ipopt or {})
    # every family's rows, screened ones too (`ocp.limit_rows`): a velocity or torque limit may be the culprit
    return dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, ipopt=options, limit_rows="all"))


def diagnose(ocp: GaitOcp, progress=print, ipopt: dict | None = None) -> Diagnosis:
    """Re-solve `ocp`'s problem elastically and report the rows that need slack, by family and phase.

    `ipopt` overrides IPOPT's options of the elastic solve (after `elastic_config`)."""
    progress("diagnosing: solving the elastic problem (every constraint family relaxed with a penalised slack)")
    relaxation = Elastic()
    elastic = GaitOcp(ocp.robot, ocp.gait, elastic_config(ocp.cfg, ipopt), bridge=ocp.bridge, relaxation=relaxation,
                      catalogue=tuple(type(f) for f in ocp.families), progress=progress)
    result = elastic.solve()
    found: dict[tuple[str, int], Shortfall] = {}
    units = {f.name: f.unit for f in ocp.families}
    values = dict(zip((id(b) for b in elastic.blocks), elastic.block_values(result.x)))
    slack_values = elastic.values(result.x, [s for _, _, s in relaxation.slacks]) if relaxation.slacks else []
    for (block, phases, _), slack in zip(relaxation.slacks, slack_values):
        excess = block.excess(values[id(block)])  # physical, > 0 where violated
        for phase, amount in zip(phases, np.ravel(slack)):
            if amount <= SLACK_TOL:
                continue
            rows = (block.phase == phase) & (excess / block.scale > SLACK_TOL)
            if not rows.any():  # slack on rows that hold: not a shortfall
                continue
            k = int(np.argmax(np.where(block.phase == phase, excess, -np.inf)))
            key = (block.family, int(phase))
            entry = Shortfall(block.family, int(phase), ocp.gait.phases[int(phase)].swing_leg, int(rows.sum()),
                              float(excess[k]), float(block.time_s[k]), block.label, unit=units.get(block.family, ""))
            old = found.get(key)
            if old is None or entry.max_slack > old.max_slack:
                found[key] = entry
    zmp_family = next((f for f in ocp.families if isinstance(f, Zmp)), None)
    if zmp_family is not None and any(f == zmp_family.name for f, _ in found):
        margins = _point_zmp_margins(elastic, result.x)
        for (family, phase), entry in list(found.items()):
            if family == zmp_family.name:
                found[(family, phase)] = Shortfall(**{**asdict(entry),
                                                      "zmp_shortfall_m": zmp_family.margin_m - margins[phase]})
    ordered = tuple(sorted(found.values(), key=lambda s: (s.phase, s.family)))
    return Diagnosis(status=result.status, shortfalls=ordered)
