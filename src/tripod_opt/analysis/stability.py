"""ZMP on the support line (docs/model.md "ZMP on the support line").

During a swing phase the support polygon is the segment between the two
stance feet p_a, p_b (a the lower-numbered leg). With d = p_b − p_a,
F = λ_a + λ_b and u × w = u_x w_y − u_y w_x, the point of the line about
which the stance reactions have zero moment is

    s = (d × λ_b) / (d × F),    p_ZMP = p_a + s d.

s is unchanged by an internal force along d. The signed margin is
min(s, 1 − s)·|d| in metres: positive inside the segment, negative outside.
A resultant parallel to the line (d × F ≈ 0) leaves s undefined: the
reactions cannot press both feet the same way, reported as margin −∞.
For a horizontal line this is the classical
x_ZMP = Σ mᵢ[(ÿᵢ + g)xᵢ − ẍᵢ(yᵢ − y₀)] / Σ mᵢ(ÿᵢ + g) plus the rotational-inertia term
(Vukobratović & Borovac 2004), the textbook form of the paper's garbled eq. (9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PARALLEL_TOL = 1e-9  # |d × F| / (|d| |F|) below this counts as a resultant along the line


def cross2(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """z-component of the 2-D cross product, broadcasting over leading axes."""
    return u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]


@dataclass(frozen=True)
class ZmpOnLine:
    s: np.ndarray  # (K,) line coordinate, 0 at foot a, 1 at foot b; NaN when undefined
    point_m: np.ndarray  # (K, 2) world ZMP; NaN when undefined
    margin_m: np.ndarray  # (K,) signed distance inside the segment from its nearer end; −inf when undefined
    length_m: np.ndarray  # (K,) |d|


def zmp_on_support_line(p_a: np.ndarray, p_b: np.ndarray, force_a: np.ndarray, force_b: np.ndarray) -> ZmpOnLine:
    """ZMP coordinate s, point and signed margin for stance feet a, b; arrays (..., 2) broadcast."""
    p_a, p_b = np.asarray(p_a, float), np.asarray(p_b, float)
    d = p_b - p_a
    total = np.asarray(force_a, float) + np.asarray(force_b, float)
    num = cross2(d, np.asarray(force_b, float))
    den = cross2(d, total)
    length = np.linalg.norm(d, axis=-1)
    scale = length * np.linalg.norm(total, axis=-1)
    degenerate = np.abs(den) <= PARALLEL_TOL * np.maximum(scale, np.finfo(float).tiny)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(degenerate, np.nan, num / np.where(degenerate, 1.0, den))
    margin = np.where(degenerate, -np.inf, np.minimum(s, 1.0 - s) * length)
    point = p_a + s[..., None] * d
    return ZmpOnLine(s=s, point_m=point, margin_m=margin, length_m=length)


def trajectory_zmp(swing_leg: np.ndarray, footholds: np.ndarray, contact_forces: np.ndarray) -> ZmpOnLine:
    """Per-sample ZMP of a gait; NaN s (and NaN margin) outside swing phases.

    `footholds` (K, 3, 2) and `contact_forces` (K, 3, 2) as in the trajectory file.
    """
    k_count = swing_leg.size
    s = np.full(k_count, np.nan)
    point = np.full((k_count, 2), np.nan)
    margin = np.full(k_count, np.nan)
    length = np.full(k_count, np.nan)
    for leg in (1, 2, 3):
        rows = np.flatnonzero(swing_leg == leg)
        if rows.size == 0:
            continue
        a, b = [i - 1 for i in (1, 2, 3) if i != leg]
        z = zmp_on_support_line(
            footholds[rows, a], footholds[rows, b], contact_forces[rows, a], contact_forces[rows, b]
        )
        s[rows], point[rows], margin[rows], length[rows] = z.s, z.point_m, z.margin_m, z.length_m
    return ZmpOnLine(s=s, point_m=point, margin_m=margin, length_m=length)
