"""The robustness suite's fast subset (benchmarks/robustness.py --fast): each case's status and margin."""

from __future__ import annotations

import importlib.util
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


@pytest.mark.parametrize("case", FAST, ids=[c.name for c in FAST])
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
