"""How the gait is discretised: piecewise-polynomial accelerations on a phase-wise grid.

Each coordinate of a *channel* (the trunk pose, or one swing leg's two joint
angles) is represented on its intervals k = 0 … N−1 (step h_k) by an
acceleration polynomial through values at the scheme's knots σ_j ∈ [0, 1]:

- ``hermite_simpson``: knots 0, ½, 1 — a piecewise-quadratic acceleration;
  the continuity conditions below are then exactly the Hermite–Simpson
  defects of the double integrator q̈ = a in separated form (Betts,
  *Practical Methods for Optimal Control*, §4.6), order 4;
- ``linear_acceleration``: knots 0, 1 — piecewise-linear acceleration, order 2.

Velocity and position follow by exact integration,

    v(σ) = v_k + h Σ_j Pv_j(σ) a_j,     q(σ) = q_k + h σ v_k + h² Σ_j Pq_j(σ) a_j,
    Pv_j(σ) = ∫₀^σ L_j,                  Pq_j(σ) = ∫₀^σ (σ − s) L_j(s) ds,

with L_j the Lagrange basis of the knots, and the node values of the next
interval are tied by q_{k+1} = q(1), v_{k+1} = v(1) (a_{k+1} is shared). So
the motion is *defined* between nodes — the same formulas resample a
solution onto any grid — and path constraints can be imposed wherever the
problem chooses (`points_per_interval` uniform points per interval).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.polynomial import polynomial as P

SCHEMES = {"hermite_simpson": (0.0, 0.5, 1.0), "linear_acceleration": (0.0, 1.0)}


@dataclass(frozen=True)
class Scheme:
    name: str

    @cached_property
    def knots(self) -> np.ndarray:
        return np.array(SCHEMES[self.name])

    @property
    def n_interior(self) -> int:
        """Acceleration knots strictly inside an interval (own variables of the interval)."""
        return len(self.knots) - 2

    @cached_property
    def _lagrange(self) -> list[np.ndarray]:
        polys = []
        for j, kj in enumerate(self.knots):
            c = np.array([1.0])
            for m, km in enumerate(self.knots):
                if m != j:
                    c = P.polymul(c, np.array([-km, 1.0]) / (kj - km))
            polys.append(c)
        return polys

    def basis(self, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(La, Pv, Pq) at fraction σ: weights of the knot accelerations in a, v/h and q/h²."""
        la = np.array([P.polyval(sigma, c) for c in self._lagrange])
        pv = np.array([P.polyval(sigma, P.polyint(c)) for c in self._lagrange])
        # ∫₀^σ (σ − s) L(s) ds = σ ∫₀^σ L − ∫₀^σ s L(s) ds
        pq = np.array([
            sigma * P.polyval(sigma, P.polyint(c)) - P.polyval(sigma, P.polyint(P.polymul([0.0, 1.0], c)))
            for c in self._lagrange
        ])
        return la, pv, pq

    def interval_coefficients(self, sigma: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows giving (q, v, a) at σ as linear maps of the interval vector [q_k, v_k, a_knot_0 … a_knot_last]."""
        la, pv, pq = self.basis(sigma)
        cq = np.concatenate([[1.0, h * sigma], h * h * pq])
        cv = np.concatenate([[0.0, 1.0], h * pv])
        ca_ = np.concatenate([[0.0, 0.0], la])
        return cq, cv, ca_


def simpson_weights(points_per_interval: int, h: float) -> np.ndarray:
    """Composite Simpson weights on the points_per_interval + 1 uniform points of one interval (even count)."""
    if points_per_interval % 2:
        raise ValueError(f"points_per_interval must be even for Simpson's rule, got {points_per_interval}")
    w = np.ones(points_per_interval + 1)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return w * h / (3.0 * points_per_interval)


@dataclass(frozen=True)
class ChannelGrid:
    """The grid of one channel: node times and the column layout of its variable matrix.

    A channel with nz coordinates is one (nz, n_cols) matrix X laid out as
    [q nodes (N+1) | v nodes (N+1) | a nodes (N+1) | interior a knots (N · n_interior)].
    Every quantity at any time is X @ C for a constant matrix C, so the same
    code serves the symbolic constraints and the numeric resampling.
    """

    scheme: Scheme
    node_times: np.ndarray  # (N+1,) s

    @property
    def n_intervals(self) -> int:
        return self.node_times.size - 1

    @property
    def n_cols(self) -> int:
        n = self.n_intervals
        return 3 * (n + 1) + n * self.scheme.n_interior

    def col_q(self, k: int) -> int:
        return k

    def col_v(self, k: int) -> int:
        return self.n_intervals + 1 + k

    def col_a(self, k: int) -> int:
        return 2 * (self.n_intervals + 1) + k

    def col_interior(self, k: int, j: int) -> int:
        return 3 * (self.n_intervals + 1) + k * self.scheme.n_interior + j

    def _interval_cols(self, k: int) -> list[int]:
        inner = [self.col_interior(k, j) for j in range(self.scheme.n_interior)]
        return [self.col_q(k), self.col_v(k), self.col_a(k), *inner, self.col_a(k + 1)]

    def coefficients(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Cq, Cv, Ca), each (n_cols, len(times)): q(t) = X @ Cq and so on."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        idx, sigma = locate(times, self.node_times)
        out = [np.zeros((self.n_cols, times.size)) for _ in range(3)]
        for m, (k, s) in enumerate(zip(idx, sigma)):
            h = self.node_times[k + 1] - self.node_times[k]
            cols = self._interval_cols(int(k))
            for mat, row in zip(out, self.scheme.interval_coefficients(float(s), float(h))):
                mat[cols, m] += row
        return out[0], out[1], out[2]

    def continuity(self) -> tuple[np.ndarray, np.ndarray]:
        """(Dq, Dv), each (n_cols, N): X @ D = 0 ties node k+1 to the end of interval k (the defects)."""
        n = self.n_intervals
        dq = np.zeros((self.n_cols, n))
        dv = np.zeros((self.n_cols, n))
        for k in range(n):
            h = self.node_times[k + 1] - self.node_times[k]
            cq, cv, _ = self.scheme.interval_coefficients(1.0, float(h))
            cols = self._interval_cols(k)
            dq[cols, k] -= cq
            dv[cols, k] -= cv
            dq[self.col_q(k + 1), k] += 1.0
            dv[self.col_v(k + 1), k] += 1.0
        return dq, dv

    def knot_times(self) -> tuple[np.ndarray, np.ndarray]:
        """Times of the node columns (N+1) and of the interior knots (N · n_interior), for warm starts."""
        h = np.diff(self.node_times)
        interior = self.scheme.knots[1:-1]
        inner = (self.node_times[:-1, None] + h[:, None] * interior[None, :]).ravel()
        return self.node_times.copy(), inner


def locate(times: np.ndarray, node_times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval index and fraction σ ∈ [0, 1] of each time on a grid of node times."""
    idx = np.clip(np.searchsorted(node_times, times, side="right") - 1, 0, node_times.size - 2)
    sigma = (times - node_times[idx]) / (node_times[idx + 1] - node_times[idx])
    return idx, np.clip(sigma, 0.0, 1.0)
