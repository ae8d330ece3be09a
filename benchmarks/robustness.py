"""Robustness suite: the headline problem (experiments/optimal_gait.toml) varied as a new user would vary it.

    python benchmarks/robustness.py            # every case (make robustness)
    python benchmarks/robustness.py --fast     # the fast subset (tests/test_robustness.py runs it too)
    python benchmarks/robustness.py default energy_alone
    python benchmarks/robustness.py --fast --ipopt '{"mu_init": 0.05}' --json   # IPOPT's path perturbed, rows as JSON

Each case is the base TOML with some keys overridden, parsed and validated like a config file, and run through
`experiment.prepare` and `experiment.run_optimal` (no simulation, animation or figures). The table gives the
verdict the tool gives (solved, infeasible, feasible but unconverged, undecided, bad input), IPOPT's last status
and iterations, the wall time of the whole solve with any elastic decision and retry, ∫Στ² of the optimum over the
baseline's, the smallest ZMP margin on the output grid against the configured one, and for a case that does not
solve the diagnosis' first line. A case passes when its outcome is the expected one: feasible cases solve with the
margin held on the output grid, infeasible ones end with the verdict "infeasible" and a diagnosis (or a bad-input
error) naming the expected culprit. The pass rule reads the verdict, never IPOPT's status string.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import sys
import time
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASE_TOML = ROOT / "experiments" / "optimal_gait.toml"
MARGIN_TOLERANCE_M = 1e-9  # rounding only: a margin 1 nm short of the configured one is still broken above that


@dataclass(frozen=True)
class Case:
    name: str
    overrides: Mapping  # TOML tables merged over the base config
    feasible: bool = True
    culprit: str = ""  # infeasible: what the diagnosis (or the bad-input error) must name
    fast: bool = False  # in the fast subset (tests/test_robustness.py)


def _phases(order: tuple[int, ...], transfer_s: float, swing_s: float) -> list[dict]:
    phases = []
    for leg in order:
        if transfer_s > 0:
            phases.append({"swing_leg": 0, "duration_s": transfer_s})
        phases.append({"swing_leg": leg, "duration_s": swing_s})
    return phases


def _weights(nodes: int | None = None, **w: float) -> dict:
    """An objective of the named terms only (acc_reg stays), optionally on another grid."""
    ocp: dict = {"weights": {"tau_sq": 0.0, "peak_tau": 0.0, "energy": 0.0, **w}}
    if nodes is not None:
        ocp["nodes_per_phase"] = nodes
    return {"ocp": ocp}


LOW_FOOTHOLDS = [[0.09, 0.04], [-0.09, 0.04], [0.01, -0.095]]

CASES: tuple[Case, ...] = (
    Case("default", {}),
    Case("stride_0.02", {"gait": {"stride_m": 0.02}}),
    Case("stride_0.04", {"gait": {"stride_m": 0.04, "footholds_m": [[0.09, 0.05], [-0.09, 0.05], [0.01, -0.10]]}}),
    Case("stride_0.05_low_footholds", {"gait": {"stride_m": 0.05, "footholds_m": LOW_FOOTHOLDS}}),
    Case("footholds_wide", {"gait": {"footholds_m": [[0.10, 0.05], [-0.10, 0.05], [0.0, -0.105]]}}),
    Case("footholds_skewed", {"gait": {"footholds_m": [[0.085, 0.06], [-0.095, 0.045], [0.02, -0.105]]}}),
    Case("order_3_2_1", {"gait": {"phases": _phases((3, 2, 1), 0.3, 1.7)}}),
    Case("order_2_1_3", {"gait": {"phases": _phases((2, 1, 3), 0.3, 1.7)}}),
    Case("cycle_4.5s", {"gait": {"phases": _phases((1, 2, 3), 0.25, 1.25)}}),
    Case("cycle_9s", {"gait": {"phases": _phases((1, 2, 3), 0.4, 2.6)}}),
    Case("no_transfer", {"gait": {"phases": _phases((1, 2, 3), 0.0, 2.0)}}),
    Case("transfer_0.6s", {"gait": {"phases": _phases((1, 2, 3), 0.6, 1.4)}}),
    # each knee's servo horn turned with its branch, as a builder would mount it: the default calibration's
    # offsets (−1.45, +1.45, +1.45 rad) fit the default branch only, and a knee 96° the other way is out of pulse range
    Case("knee_branch_all_plus", {"robot": {"knee_branch": [1, 1, 1]},
                                  "servo": {"horn_offset_rad": [0.0, 1.45, 0.0, 1.45, 0.0, 1.45]}}),
    Case("knee_branch_flipped", {"robot": {"knee_branch": [-1, -1, -1]},
                                 "servo": {"horn_offset_rad": [0.0, -1.45, 0.0, -1.45, 0.0, -1.45]}}),
    Case("zmp_margin_0", {"stability": {"zmp_margin_m": 0.0}}),
    Case("zmp_margin_8mm", {"stability": {"zmp_margin_m": 0.008}}),
    Case("grid_6", {"ocp": {"nodes_per_phase": 6}}),
    Case("grid_16", {"ocp": {"nodes_per_phase": 16}}),
    Case("linear_acceleration", {"ocp": {"scheme": "linear_acceleration", "nodes_per_phase": 12}}),
    Case("peak_tau", _weights(peak_tau=1.0)),
    Case("energy", _weights(energy=1.0)),
    Case("tau_sq_peak", _weights(tau_sq=1.0, peak_tau=1.0)),
    Case("tau_sq_energy", _weights(tau_sq=1.0, energy=1.0)),
    Case("tau_sq_peak_energy", _weights(tau_sq=1.0, peak_tau=1.0, energy=1.0)),
    # infeasible on purpose
    Case("zmp_margin_too_large", {"stability": {"zmp_margin_m": 0.06}}, feasible=False, culprit="zmp"),
    Case("paper_trunk_with_zmp", {"ocp": {"trunk": {"mode": "paper"}}}, feasible=False, culprit="zmp"),
    Case("foothold_unreachable", {"gait": {"footholds_m": [[0.2, 0.05], [-0.09, 0.05], [0.01, -0.11]]}},
         feasible=False, culprit="gait.footholds_m[0]"),
    # the fast subset: a coarse grid, seconds each
    Case("fast_default", {"ocp": {"nodes_per_phase": 4}}, fast=True),
    Case("fast_stride_0.05_low_footholds", {"gait": {"stride_m": 0.05, "footholds_m": LOW_FOOTHOLDS},
                                            "ocp": {"nodes_per_phase": 4}}, fast=True),
    Case("fast_order_3_2_1", {"gait": {"phases": _phases((3, 2, 1), 0.3, 1.7)}, "ocp": {"nodes_per_phase": 4}},
         fast=True),
    Case("fast_energy", _weights(nodes=4, energy=1.0), fast=True),
    Case("fast_zmp_margin_too_large", {"stability": {"zmp_margin_m": 0.06}, "ocp": {"nodes_per_phase": 4}},
         feasible=False, culprit="zmp", fast=True),
    Case("fast_foothold_unreachable", {"gait": {"footholds_m": [[0.2, 0.05], [-0.09, 0.05], [0.01, -0.11]]},
                                       "ocp": {"nodes_per_phase": 4}},
         feasible=False, culprit="gait.footholds_m[0]", fast=True),
)

QUIET = {"output": {"simulate": False, "animation": False}, "ocp": {"ipopt": {"print_level": 0}}}


def case_table(case: Case, ipopt: Mapping | None = None) -> dict:
    """The case's config as a TOML table: the base file, the case's overrides, quiet outputs and `ipopt` over
    `[ocp.ipopt]` (merged as a study merges its base config; copied, so that parsing never touches the case's own
    tables)."""
    from tripod_opt.study.spec import merge_tables

    table = merge_tables(merge_tables(tomllib.loads(BASE_TOML.read_text()), dict(case.overrides)), QUIET)
    return copy.deepcopy(merge_tables(table, {"ocp": {"ipopt": dict(ipopt or {})}}))


@dataclass(frozen=True)
class Row:
    name: str
    status: str  # IPOPT's status, or "bad input"
    exit_code: int
    verdict: str = ""  # solved, infeasible, feasible, undecided, bad input
    iterations: int | None = None
    time_s: float | None = None
    tau_sq_ratio: float | None = None  # optimum / baseline
    min_margin_m: float | None = None  # on the output grid, over the swing phases
    required_margin_m: float | None = None  # None: the config never got as far as a run
    diagnosis: str = ""  # first line of the diagnosis or of the bad-input error
    continuation: bool = False
    resolves: int = 0  # re-solves (experiment.tighten_limits) until the limits held between the points
    notes: dict = field(default_factory=dict)

    @property
    def margin_held(self) -> bool:
        return (self.min_margin_m is not None and self.required_margin_m is not None
                and self.min_margin_m >= self.required_margin_m - MARGIN_TOLERANCE_M)


def outcome(run, error) -> tuple[str, int]:
    """(status, exit code) as `tripod-opt run` reports them: solved 0, no optimum 1 (diagnosed only when IPOPT
    reported infeasibility), bad input 2, an optimum that breaks a configured limit between the points 4."""
    from tripod_opt.experiment import EXIT_BAD_INPUT, EXIT_LIMIT_BROKEN, EXIT_OK, EXIT_UNSOLVED

    if error is not None:
        return "bad input", EXIT_BAD_INPUT
    if not run.solved:
        return run.entry.get("verdict", "unsolved"), EXIT_UNSOLVED
    return "solved", EXIT_LIMIT_BROKEN if run.limits_broken else EXIT_OK


def first_line(diagnosis: str) -> str:
    """The diagnosis' first finding: the line after its heading when it lists constraints."""
    lines = [line.strip() for line in diagnosis.splitlines() if line.strip()]
    return lines[1] if len(lines) > 1 and lines[0].endswith(":") else (lines[0] if lines else "")


def run_case(case: Case, ipopt: Mapping | None = None) -> Row:
    from tripod_opt.analysis.metrics import analyse_gait, gait_summary
    from tripod_opt.config.errors import ConfigError
    from tripod_opt.config.load import parse_config
    from tripod_opt.experiment import Log, prepare, run_optimal
    from tripod_opt.motion.baseline import baseline_trajectory

    try:
        cfg = parse_config(case_table(case, ipopt), source=str(BASE_TOML))
        prep = prepare(cfg)
    except ConfigError as error:
        verdict, code = outcome(None, error)
        return Row(case.name, "–", code, verdict, required_margin_m=None, diagnosis=str(error).splitlines()[0])
    base = baseline_trajectory(prep.robot, prep.baseline_gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                               cfg.output.dt_s)
    baseline_tau_sq = gait_summary(prep.baseline_gait, analyse_gait(prep.robot, "baseline", base))[
        "tau_sq_integral_N2m2s"]
    started = time.perf_counter()
    run = run_optimal(cfg, prep, Log(echo=None))
    seconds = time.perf_counter() - started
    verdict, code = outcome(run, None)
    solver = run.entry["solver"]
    row = dict(name=case.name, status=solver["status"], exit_code=code, verdict=verdict,
               iterations=solver["iterations"], time_s=seconds, required_margin_m=cfg.stability.zmp_margin_m,
               continuation=bool(run.entry.get("continuation", {}).get("used")),
               resolves=len(run.entry.get("limit_resolves", [])))
    if run.solved:
        row["tau_sq_ratio"] = run.entry["tau_sq_integral_N2m2s"] / baseline_tau_sq
        row["min_margin_m"] = min(run.entry["zmp_min_margin_m"].values())
    else:
        row["diagnosis"] = first_line(run.message)
        row["notes"] = {"families": sorted({s["family"] for s in run.entry.get("diagnosis", {}).get("shortfalls", [])})}
    return Row(**row)


def passed(case: Case, row: Row) -> bool:
    """The expected outcome: solved with the margin held, or (infeasible) the culprit named."""
    if case.feasible:
        return row.exit_code == 0 and row.margin_held
    if row.verdict == "bad input":
        return row.exit_code == 2 and row.diagnosis.startswith(case.culprit)
    return row.verdict == "infeasible" and row.exit_code == 1 and case.culprit in row.notes.get("families", [])


def _fmt(value, spec: str, scale: float = 1.0) -> str:
    return "–" if value is None else format(value * scale if scale != 1.0 else value, spec)


def table(cases_rows: list[tuple[Case, Row]]) -> str:
    head = ("| case | verdict | exit | IPOPT's status | it | time (s) | ∫τ² / baseline | min ZMP margin (mm) | "
            "required (mm) | "
            "continuation | re-solves | as expected | diagnosis (first line) |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for case, row in cases_rows:
        lines.append(
            f"| {row.name} | {row.verdict} | {row.exit_code} | {row.status} | {_fmt(row.iterations, 'd')}"
            f" | {_fmt(row.time_s, '.1f')}"
            f" | {_fmt(row.tau_sq_ratio, '.3f')} | {_fmt(row.min_margin_m, '.3f', 1e3)}"
            f" | {_fmt(row.required_margin_m, 'g', 1e3)} | {'yes' if row.continuation else ''}"
            f" | {row.resolves or ''} | {'PASS' if passed(case, row) else 'FAIL'} | {row.diagnosis} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="cases to run (default: all)")
    parser.add_argument("--fast", action="store_true", help="only the fast subset")
    parser.add_argument("--ipopt", type=json.loads, default={}, help="IPOPT options (JSON) over every case's")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON lines instead of the table")
    args = parser.parse_args(argv)
    known = {c.name: c for c in CASES}
    unknown = [n for n in args.names if n not in known]
    if unknown:
        parser.error(f"unknown case(s) {', '.join(unknown)} (known: {', '.join(known)})")
    cases = [known[n] for n in args.names] if args.names else [c for c in CASES if c.fast == args.fast]
    done = []
    for case in cases:
        row = run_case(case, args.ipopt)
        done.append((case, row))
        print(f"{case.name}: {row.verdict}, {row.time_s or 0:.1f} s ({'PASS' if passed(case, row) else 'FAIL'})",
              file=sys.stderr, flush=True)
    if args.json:
        for case, row in done:
            print(json.dumps({**dataclasses.asdict(row), "margin_held": row.margin_held, "passed": passed(case, row)}))
    else:
        print(table(done))
    return 0 if all(passed(c, r) for c, r in done) else 1


if __name__ == "__main__":
    sys.exit(main())
