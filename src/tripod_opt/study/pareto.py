"""Pareto fronts of a study's table: the points no other point beats in every chosen metric at once.

Point a dominates point b when a is at least as good in every metric and strictly better in one. With the
metrics turned so that smaller is better (a "max:" column is negated), b is on the front when no a dominates
it. Rows with a missing metric (an unsolved point) are never on the front and dominate nothing. Equal rows
do not dominate each other, so both stay on the front.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tripod_opt.study.table import numeric


def non_dominated(values: np.ndarray, maximise: Sequence[bool]) -> np.ndarray:
    """(n,) bool: row k of the (n, m) `values` is on the Pareto front (NaN rows never are)."""
    values = np.asarray(values, dtype=float)
    sign = np.where(np.asarray(maximise, dtype=bool), -1.0, 1.0)
    v = values * sign
    valid = np.all(np.isfinite(v), axis=1)
    on_front = valid.copy()
    for k in np.flatnonzero(valid):
        others = v[valid]
        dominated = np.all(others <= v[k], axis=1) & np.any(others < v[k], axis=1)
        on_front[k] = not dominated.any()
    return on_front


@dataclass(frozen=True)
class Front:
    x: str  # column names as given (a "max:" prefix maximises)
    y: str
    points: tuple[int, ...]  # point indices on the front, in increasing x
    mask: np.ndarray  # (rows,) bool, in the order of the rows given

    def as_dict(self, rows: list[dict[str, Any]]) -> dict:
        by_point = {r["point"]: r for r in rows}
        return {"x": self.x, "y": self.y, "points": [
            {"point": k, "x": numeric(by_point[k], self.x), "y": numeric(by_point[k], self.y)} for k in self.points]}


def pareto_front(rows: list[dict[str, Any]], x: str, y: str) -> Front:
    """The front of two table columns over the rows (only solved rows count)."""
    values = np.array([[numeric(r, x), numeric(r, y)] if r["status"] == "solved" else [np.nan, np.nan]
                       for r in rows]).reshape(len(rows), 2)
    mask = non_dominated(values, [x.startswith("max:"), y.startswith("max:")])
    order = sorted(np.flatnonzero(mask), key=lambda k: values[k, 0])
    return Front(x, y, tuple(int(rows[k]["point"]) for k in order), mask)
