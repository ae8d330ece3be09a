"""The transcription (transcription.py): exactness, defects, quadrature and order of both schemes."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from tripod_opt.ocp.transcription import ChannelGrid, Scheme, locate, simpson_weights

# degree of the acceleration polynomial each scheme represents exactly
EXACT_DEGREE = {"hermite_simpson": 2, "linear_acceleration": 1}


def _grid(name: str, rng: np.random.Generator, n: int = 5) -> ChannelGrid:
    """Non-uniform node times on [0.3, ~3]."""
    return ChannelGrid(Scheme(name), 0.3 + np.cumsum(np.r_[0.0, rng.uniform(0.2, 0.8, n)]))


def _fill(grid: ChannelGrid, q_poly: np.ndarray) -> np.ndarray:
    """Channel matrix (nz, n_cols) sampling polynomials q_poly (nz, deg+1) at the knots (q, v, a at nodes)."""
    nodes, inner = grid.knot_times()
    n = grid.n_intervals
    X = np.zeros((q_poly.shape[0], grid.n_cols))
    for r, c in enumerate(q_poly):
        X[r, [grid.col_q(k) for k in range(n + 1)]] = P.polyval(nodes, c)
        X[r, [grid.col_v(k) for k in range(n + 1)]] = P.polyval(nodes, P.polyder(c))
        X[r, [grid.col_a(k) for k in range(n + 1)]] = P.polyval(nodes, P.polyder(c, 2))
        if inner.size:
            cols = [grid.col_interior(k, j) for k in range(n) for j in range(grid.scheme.n_interior)]
            X[r, cols] = P.polyval(inner, P.polyder(c, 2))
    return X


@pytest.mark.parametrize("name", list(EXACT_DEGREE))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_representable_motion_is_exact(name, seed):
    rng = np.random.default_rng(seed)
    grid = _grid(name, rng)
    q_poly = rng.normal(size=(3, EXACT_DEGREE[name] + 3))  # q of degree deg(a) + 2
    X = _fill(grid, q_poly)
    t = np.sort(np.r_[rng.uniform(grid.node_times[0], grid.node_times[-1], 40), grid.node_times])
    cq, cv, ca_ = grid.coefficients(t)
    assert cq.shape == (grid.n_cols, t.size)
    for r, c in enumerate(q_poly):
        np.testing.assert_allclose(X[r] @ cq, P.polyval(t, c), rtol=0, atol=1e-11)
        np.testing.assert_allclose(X[r] @ cv, P.polyval(t, P.polyder(c)), rtol=0, atol=1e-11)
        np.testing.assert_allclose(X[r] @ ca_, P.polyval(t, P.polyder(c, 2)), rtol=0, atol=1e-11)
    dq, dv = grid.continuity()
    assert dq.shape == dv.shape == (grid.n_cols, grid.n_intervals)
    np.testing.assert_allclose(X @ dq, 0.0, atol=1e-12)
    np.testing.assert_allclose(X @ dv, 0.0, atol=1e-12)


def test_hermite_simpson_cubic_acceleration_violates_q_continuity_by_h5_over_120():
    """a = t³ (q = t⁵/20): Simpson integrates a exactly (v defect 0) but not (1 − s) a (q defect h⁵/120)."""
    rng = np.random.default_rng(3)
    grid = _grid("hermite_simpson", rng)
    X = _fill(grid, np.array([[0, 0, 0, 0, 0, 1 / 20]]))
    dq, dv = grid.continuity()
    h = np.diff(grid.node_times)
    np.testing.assert_allclose((X @ dq)[0], h**5 / 120, rtol=1e-9)
    np.testing.assert_allclose((X @ dv)[0], 0.0, atol=1e-12)


def test_linear_acceleration_quadratic_acceleration_violates_continuity():
    """a = t² (q = t⁴/12): the trapezoid misses h³/6 in v, the q row misses h⁴/12."""
    rng = np.random.default_rng(4)
    grid = _grid("linear_acceleration", rng)
    X = _fill(grid, np.array([[0, 0, 0, 0, 1 / 12]]))
    dq, dv = grid.continuity()
    h = np.diff(grid.node_times)
    np.testing.assert_allclose((X @ dv)[0], -(h**3) / 6, rtol=1e-9)
    np.testing.assert_allclose((X @ dq)[0], -(h**4) / 12, rtol=1e-9)


@pytest.mark.parametrize("name", list(EXACT_DEGREE))
def test_column_layout_and_knot_times(name):
    grid = ChannelGrid(Scheme(name), np.array([0.0, 1.0, 3.0]))
    n_int = grid.scheme.n_interior
    assert grid.n_cols == 9 + 2 * n_int
    cols = [grid.col_q(k) for k in range(3)] + [grid.col_v(k) for k in range(3)] + [grid.col_a(k) for k in range(3)]
    cols += [grid.col_interior(k, j) for k in range(2) for j in range(n_int)]
    assert sorted(cols) == list(range(grid.n_cols))
    nodes, inner = grid.knot_times()
    np.testing.assert_array_equal(nodes, [0.0, 1.0, 3.0])
    np.testing.assert_allclose(inner, [0.5, 2.0] if n_int else [])


def test_locate_is_right_continuous_and_clips_the_end():
    idx, sigma = locate(np.array([0.0, 0.5, 1.0, 2.9, 3.0]), np.array([0.0, 1.0, 3.0]))
    np.testing.assert_array_equal(idx, [0, 0, 1, 1, 1])
    np.testing.assert_allclose(sigma, [0.0, 0.5, 0.0, 0.95, 1.0])


@pytest.mark.parametrize("points", [2, 4, 6, 8])
def test_simpson_weights_integrate_cubics_exactly(points):
    rng = np.random.default_rng(points)
    h = 0.37
    s = np.linspace(0.0, h, points + 1)
    w = simpson_weights(points, h)
    assert w.shape == (points + 1,)
    for _ in range(5):
        c = rng.normal(size=4)
        exact = P.polyval(h, P.polyint(c))
        np.testing.assert_allclose(w @ P.polyval(s, c), exact, rtol=1e-13, atol=1e-15)
    # not exact for a quartic: composite Simpson error −(b − a) h_s⁴ f⁗ / 180 with h_s = h / points
    quartic = w @ s**4 - h**5 / 5
    np.testing.assert_allclose(quartic, h * (h / points) ** 4 * 24 / 180, rtol=1e-9)


def test_simpson_weights_reject_odd_counts():
    with pytest.raises(ValueError, match="even"):
        simpson_weights(3, 1.0)


def _propagate_sin(name: str, n: int, horizon: float = 2.0) -> tuple[float, float]:
    """Integrate q̈ = −sin t through the continuity conditions from exact (q, v)(0); max error vs sin, cos."""
    scheme = Scheme(name)
    grid = ChannelGrid(scheme, np.linspace(0.0, horizon, n + 1))
    nodes, inner = grid.knot_times()
    X = np.zeros((1, grid.n_cols))
    X[0, [grid.col_a(k) for k in range(n + 1)]] = -np.sin(nodes)
    if inner.size:
        X[0, [grid.col_interior(k, j) for k in range(n) for j in range(scheme.n_interior)]] = -np.sin(inner)
    X[0, grid.col_v(0)] = 1.0
    dq, dv = grid.continuity()
    for k in range(n):  # X @ D[:, k] = 0 is linear in the next node value (coefficient +1)
        X[0, grid.col_q(k + 1)] -= (X @ dq)[0, k]
        X[0, grid.col_v(k + 1)] -= (X @ dv)[0, k]
    np.testing.assert_allclose(X @ dq, 0.0, atol=1e-14)
    np.testing.assert_allclose(X @ dv, 0.0, atol=1e-14)
    t = np.linspace(0.0, horizon, 1001)
    cq, cv, _ = grid.coefficients(t)
    return float(np.abs(X @ cq - np.sin(t)).max()), float(np.abs(X @ cv - np.cos(t)).max())


@pytest.mark.parametrize(("name", "order"), [("hermite_simpson", 4), ("linear_acceleration", 2)])
def test_convergence_order_on_sin(name, order):
    errors = np.array([_propagate_sin(name, n) for n in (4, 8, 16, 32)])
    observed = np.log2(errors[:-1] / errors[1:])  # per halving of h, for q and v
    assert np.all(observed > order - 0.2), observed
    assert np.all(observed < order + 0.5), observed
