"""Which solved neighbour each point starts from: a tree over the points, fixed before anything runs.

Fixing the tree up front makes a sweep's results independent of how the workers happen to be scheduled:
a point always starts from the same neighbour's solution. The tree is grown (Prim's algorithm) from a
root in the middle of each group, attaching at every step the point nearest to the points already in the
tree, with that nearest point as its parent. The distance between two points is the sum over numeric axes of
|Δvalue| / (the axis's range). Points that differ on a non-numeric axis (a posture, a scheme name) are in
different groups and never start from each other: a knee bent the other way is no neighbour. A root in the
middle, rather than at an end, gives an axis two branches that run in parallel.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tripod_opt.study.spec import Axis, Point


def _coordinates(points: Sequence[Point], axes: Sequence[Axis]) -> tuple[np.ndarray, list[tuple]]:
    """Normalised numeric coordinates (n, numeric axes) and each point's non-numeric values (its group)."""
    numeric = [k for k, a in enumerate(axes) if a.numeric]
    coords = np.zeros((len(points), len(numeric)))
    for c, k in enumerate(numeric):
        values = np.array([float(p.values[k][1]) for p in points])
        span = np.ptp(values)
        coords[:, c] = (values - values.min()) / (span if span > 0 else 1.0)
    groups = [tuple(repr(p.values[k][1]) for k in range(len(axes)) if k not in numeric) for p in points]
    return coords, groups


def plan_parents(points: Sequence[Point], axes: Sequence[Axis]) -> dict[int, int | None]:
    """Point index → the index of the point it starts from (None: a root, started from the baseline)."""
    coords, groups = _coordinates(points, axes)
    parents: dict[int, int | None] = {}
    for group in dict.fromkeys(groups):
        members = [k for k, g in enumerate(groups) if g == group]
        sub = coords[members]
        centre = sub.mean(axis=0)
        root = members[int(np.argmin(np.abs(sub - centre).sum(axis=1)))]
        parents[points[root].index] = None
        in_tree, left = [root], [k for k in members if k != root]
        while left:
            dist = np.abs(coords[left][:, None, :] - coords[in_tree][None, :, :]).sum(axis=2)
            i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)  # first minimum: ties go to lower indices
            parents[points[left[i]].index] = points[in_tree[j]].index
            in_tree.append(left.pop(i))
    return parents


def run_order(parents: dict[int, int | None]) -> list[int]:
    """The points with every parent before its children (submission order of the runner)."""
    order: list[int] = []
    placed: set[int] = set()

    def place(index: int) -> None:
        if index in placed:
            return
        parent = parents[index]
        if parent is not None:
            place(parent)
        placed.add(index)
        order.append(index)

    for index in sorted(parents):
        place(index)
    return order
