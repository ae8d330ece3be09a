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

from tripod_opt.motion.gait import Gait, Phase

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

    @cached_property
    def _basis_polynomials(self) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
        """Coefficients of L_j, Pv_j = ∫₀^σ L_j and Pq_j = ∫₀^σ (σ − s) L_j(s) ds = σ ∫₀^σ L_j − ∫₀^σ s L_j(s) ds."""
        la = self._lagrange
        pv = [P.polyint(c) for c in la]
        pq = [P.polysub(P.polymul([0.0, 1.0], P.polyint(c)), P.polyint(P.polymul([0.0, 1.0], c))) for c in la]
        return la, pv, pq

    def basis(self, sigma) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(La, Pv, Pq) at fraction(s) σ: weights of the knot accelerations in a, v/h and q/h², each
        (n_knots,) for a scalar σ or (n_knots, K) for K fractions."""
        return tuple(np.array([P.polyval(sigma, c) for c in polys]) for polys in self._basis_polynomials)

    def interval_coefficients(self, sigma, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows giving (q, v, a) at σ as linear maps of the interval vector [q_k, v_k, a_knot_0 … a_knot_last];
        for K fractions σ (and steps h) the rows are (K, 2 + n_knots)."""
        la, pv, pq = self.basis(sigma)
        sigma, h = np.asarray(sigma, float), np.asarray(h, float)
        one, zero = np.ones_like(sigma), np.zeros_like(sigma)
        cq = np.concatenate([[one, h * sigma], h * h * pq]).T
        cv = np.concatenate([[zero, one], h * pv]).T
        ca_ = np.concatenate([[zero, zero], la]).T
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
        h = np.diff(self.node_times)[idx]
        cols = np.array([self._interval_cols(int(k)) for k in range(self.n_intervals)])[idx]  # (K, 2 + n_knots)
        samples = np.broadcast_to(np.arange(times.size)[:, None], cols.shape)
        out = []
        for rows in self.scheme.interval_coefficients(sigma, h):
            mat = np.zeros((self.n_cols, times.size))
            mat[cols, samples] = rows  # an interval's columns are distinct
            out.append(mat)
        return out[0], out[1], out[2]

    def continuity(self) -> tuple[np.ndarray, np.ndarray]:
        """(Dq, Dv), each (n_cols, N): X @ D = 0 ties node k+1 to the end of interval k (the defects)."""
        n = self.n_intervals
        dq = np.zeros((self.n_cols, n))
        dv = np.zeros((self.n_cols, n))
        for k in range(n):
            h = self.node_times[k + 1] - self.node_times[k]
            cq, cv, _ = (row[0] for row in self.scheme.interval_coefficients(np.array([1.0]), np.array([h])))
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

    def from_knots(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, a_interior: np.ndarray) -> np.ndarray:
        """The (nz, n_cols) matrix holding q, v, a at the nodes (nz, N+1) and a at the interior knots (nz, N·n_int).

        The inverse of reading a channel at `knot_times`: a motion sampled there becomes the channel's values.
        """
        n = self.n_intervals
        x = np.zeros((q.shape[0], self.n_cols))
        x[:, [self.col_q(k) for k in range(n + 1)]] = q
        x[:, [self.col_v(k) for k in range(n + 1)]] = v
        x[:, [self.col_a(k) for k in range(n + 1)]] = a
        if self.scheme.n_interior:
            x[:, [self.col_interior(k, j) for k in range(n) for j in range(self.scheme.n_interior)]] = a_interior
        return x

    def node_bounds(self, q_bounds: tuple[np.ndarray, np.ndarray] | None,
                    v_bounds: tuple[np.ndarray, np.ndarray] | None, nz: int) -> tuple[np.ndarray, np.ndarray]:
        """Simple bounds (lower, upper), each (nz, n_cols), on the node values of q and v; ±inf elsewhere.

        `q_bounds` and `v_bounds` are (lower, upper) pairs broadcast to (nz, N+1), or None for no bound.
        """
        lo = np.full((nz, self.n_cols), -np.inf)
        hi = np.full((nz, self.n_cols), np.inf)
        n = self.n_intervals + 1
        for col, bounds in ((self.col_q, q_bounds), (self.col_v, v_bounds)):
            if bounds is None:
                continue
            cols = [col(k) for k in range(n)]
            lo[:, cols] = np.broadcast_to(bounds[0], (nz, n))
            hi[:, cols] = np.broadcast_to(bounds[1], (nz, n))
        return lo, hi


@dataclass(frozen=True)
class PointGrid:
    """The constraint points of a whole cycle, phase after phase (a switch time belongs to both phases)."""

    t: np.ndarray  # (M,) s
    phase: np.ndarray  # (M,) int
    on_node: np.ndarray  # (M,) bool: the point is a node of its phase's grid
    weights: np.ndarray  # (M,) quadrature weights of ∫ over the cycle (composite Simpson per interval) [s]

    @property
    def size(self) -> int:
        return self.t.size

    def cols(self, phase: int) -> np.ndarray:
        return np.flatnonzero(self.phase == phase)


@dataclass(frozen=True)
class Transcription:
    """How a gait is discretised, apart from what it must satisfy: grids, constraint points, quadrature.

    Every phase has `nodes_per_phase` equal intervals; the trunk channel runs
    on the union of the phase grids, each swing channel on its phase's grid.
    Path constraints and integrands are evaluated at `points_per_interval`
    uniform points per interval (the interval's knots among them).
    """

    scheme: Scheme
    nodes_per_phase: int
    points_per_interval: int

    def node_times(self, phase: Phase) -> np.ndarray:
        return np.linspace(phase.start_s, phase.end_s, self.nodes_per_phase + 1)

    def point_times(self, phase: Phase) -> np.ndarray:
        """Uniform constraint points of a phase, both ends included."""
        n = self.nodes_per_phase * self.points_per_interval
        return phase.start_s + phase.duration_s * np.arange(n + 1) / n

    def quadrature(self, phase: Phase) -> np.ndarray:
        """Composite Simpson weights over a phase's constraint points (interval ends shared) [s]."""
        n, per = self.nodes_per_phase, self.points_per_interval
        w_int = simpson_weights(per, phase.duration_s / n)
        w = np.zeros(n * per + 1)
        for k in range(n):
            w[k * per : (k + 1) * per + 1] += w_int
        return w

    def points(self, gait: Gait) -> PointGrid:
        t, phase, on_node, weights = [], [], [], []
        for p in gait.phases:
            times = self.point_times(p)
            t.append(times)
            phase.append(np.full(times.size, p.index))
            on_node.append(np.arange(times.size) % self.points_per_interval == 0)
            weights.append(self.quadrature(p))
        return PointGrid(*(np.concatenate(x) for x in (t, phase, on_node, weights)))

    def trunk_grid(self, gait: Gait) -> ChannelGrid:
        """The trunk's grid: every phase's nodes, switch times once."""
        return ChannelGrid(self.scheme, np.unique(np.concatenate([self.node_times(p) for p in gait.phases])))

    def unit_grid(self) -> ChannelGrid:
        """A phase's grid in its normalised time s ∈ [0, 1] (free timing: t = t_k + s T_k)."""
        return ChannelGrid(self.scheme, np.linspace(0.0, 1.0, self.nodes_per_phase + 1))

    def phase_grid(self, phase: Phase) -> ChannelGrid:
        return ChannelGrid(self.scheme, self.node_times(phase))


def locate(times: np.ndarray, node_times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval index and fraction σ ∈ [0, 1] of each time on a grid of node times."""
    idx = np.clip(np.searchsorted(node_times, times, side="right") - 1, 0, node_times.size - 2)
    sigma = (times - node_times[idx]) / (node_times[idx + 1] - node_times[idx])
    return idx, np.clip(sigma, 0.0, 1.0)
