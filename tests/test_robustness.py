"""The robustness suite's fast subset (benchmarks/robustness.py --fast): each case's status and margin."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "robustness.py"
_SPEC = importlib.util.spec_from_file_location("robustness", _PATH)
robustness = importlib.util.module_from_spec(_SPEC)
sys.modules["robustness"] = robustness  # dataclasses look their module up by name
_SPEC.loader.exec_module(robustness)

FAST = [c for c in robustness.CASES if c.fast]


def test_the_suite_is_varied_enough():
    """≥ 20 full cases and ≥ 5 fast ones, with infeasible cases in both."""
    full = [c for c in robustness.CASES if not c.fast]
    assert len(full) >= 20 and len(FAST) >= 5
    assert any(not c.feasible for c in full) and any(not c.feasible for c in FAST)
    assert len({c.name for c in robustness.CASES}) == len(robustness.CASES)


# fast_energy is the one slow case (about 240 IPOPT iterations, 15 s: docs/optimisation.md "Why energy objectives
# still take hundreds of iterations"): it runs with the end-to-end checks (`make test-slow`)
SLOW_FAST = {"fast_energy"}


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c.name in SLOW_FAST else c for c in FAST],
                         ids=[c.name for c in FAST])
def test_fast_case(case):
    """What the tool promises for each case: solved with the margin held (exit 0), infeasible with the culprit
    named (exit 1), or bad input naming the field (exit 2); never IPOPT's own status string."""
    row = robustness.run_case(case)
    if case.feasible:
        assert (row.verdict, row.exit_code) == ("solved", 0), row.diagnosis
        assert row.margin_held, f"min ZMP margin {row.min_margin_m} m < required {row.required_margin_m} m"
        assert 0.0 < row.tau_sq_ratio < 1.0 or case.name == "fast_energy"  # τ² is only the objective elsewhere
    elif row.verdict == "bad input":
        assert row.exit_code == 2 and row.diagnosis.startswith(case.culprit)
    else:
        assert (row.verdict, row.exit_code) == ("infeasible", 1), row.diagnosis
        assert row.notes["families"] == [case.culprit], row.diagnosis
        assert row.diagnosis.startswith(case.culprit)
    assert robustness.passed(case, row)


# IPOPT's path perturbed in every way the issue of a machine-dependent verdict named: another initial barrier, another
# MUMPS scaling and ordering, and one and two BLAS/OpenMP threads (set before the process starts, hence a subprocess).
# Two runs cover the four: the tool's promise (the verdict, the culprit, the margins) must not change.
PERTURBED = {
    "mu_init 0.05, 1 thread": ({"mu_init": 0.05}, "1"),
    "MUMPS unscaled, AMD order, 2 threads": ({"mumps_permuting_scaling": 0, "mumps_scaling": 0, "mumps_pivot_order": 0},
                                             "2"),
}


@pytest.mark.slow  # two whole fast suites in subprocesses (about 50 s)
@pytest.mark.parametrize("name", PERTURBED)
def test_the_fast_cases_keep_their_outcomes_when_ipopts_path_changes(name):
    ipopt, threads = PERTURBED[name]
    env = {**os.environ, "OMP_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads, "MKL_NUM_THREADS": threads}
    env["PYTHONPATH"] = os.pathsep.join([str(_PATH.parents[1] / "src"), env.get("PYTHONPATH", "")])
    done = subprocess.run([sys.executable, str(_PATH), "--fast", "--json", "--ipopt", json.dumps(ipopt)], env=env,
                          capture_output=True, text=True, timeout=900)
    rows = {row["name"]: row for row in map(json.loads, done.stdout.splitlines())}
    assert set(rows) == {c.name for c in FAST}, done.stderr[-2000:]
    for case in FAST:
        row = rows[case.name]
        assert row["passed"], f"{case.name} under {name}: {row['verdict']} ({row['diagnosis']})"
        expected = ("solved", 0) if case.feasible else (("bad input", 2) if case.culprit.startswith("gait.")
                                                        else ("infeasible", 1))
        assert (row["verdict"], row["exit_code"]) == expected, f"{case.name} under {name}: {row['diagnosis']}"
