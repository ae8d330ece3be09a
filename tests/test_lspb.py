"""LSPB (Craig §7.3) on its own: blend value, continuity, end points, integrals, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tripod_opt.motion.lspb import lspb

SETTINGS = settings(max_examples=50, deadline=None)
joint = st.floats(-2.5, 2.5, allow_nan=False)
cases = st.tuples(
    st.tuples(joint, joint).map(np.array),
    st.tuples(joint, joint).map(np.array),
    st.floats(0.1, 5.0),
    st.floats(0.05, 0.5),  # blend as a fraction of the duration
)


@SETTINGS
@given(cases)
def test_end_points_and_rest(case):
    q0, qf, T, frac = case
    tb = frac * T
    p, v, a = lspb(q0, qf, T, tb, 0.0)
    np.testing.assert_allclose(p, q0, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    p, v, a = lspb(q0, qf, T, tb, T)
    np.testing.assert_allclose(p, qf, atol=1e-14)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    # clamped outside [0, T]
    np.testing.assert_allclose(lspb(q0, qf, T, tb, -1.0)[0], q0, atol=1e-15)
    np.testing.assert_allclose(lspb(q0, qf, T, tb, T + 1.0)[0], qf, atol=1e-14)


@SETTINGS
@given(cases)
def test_blend_acceleration_value_and_profile(case):
    q0, qf, T, frac = case
    tb = frac * T
    expected = (qf - q0) / (tb * (T - tb))
    for t in np.linspace(0.0, tb, 7)[1:-1]:
        np.testing.assert_allclose(lspb(q0, qf, T, tb, t)[2], expected, rtol=1e-14, atol=1e-14)
    for t in np.linspace(T - tb, T, 7)[1:-1]:
        np.testing.assert_allclose(lspb(q0, qf, T, tb, t)[2], -expected, rtol=1e-14, atol=1e-14)
    if T - 2 * tb > 1e-9:
        for t in np.linspace(tb, T - tb, 7)[1:-1]:
            p, v, a = lspb(q0, qf, T, tb, t)
            np.testing.assert_array_equal(a, 0.0)
            np.testing.assert_allclose(v, expected * tb, rtol=1e-13, atol=1e-14)
            # linear segment: position on the line through the midpoint with slope q̈_b t_b
            np.testing.assert_allclose(p, 0.5 * (q0 + qf) + expected * tb * (t - 0.5 * T), rtol=1e-12, atol=1e-13)


def test_craig_numbers():
    """q 0 → 1 rad in 4 s, t_b = 1 s: q̈_b = 1/3 rad/s², cruise 1/3 rad/s, q(t_b) = 1/6 rad, q(2) = 1/2."""
    p, v, a = lspb(np.array([0.0]), np.array([1.0]), 4.0, 1.0, 1.0)
    assert (p[0], v[0], a[0]) == (pytest.approx(1 / 6), pytest.approx(1 / 3), pytest.approx(1 / 3))
    p, v, a = lspb(np.array([0.0]), np.array([1.0]), 4.0, 1.0, 2.0)
    assert (p[0], v[0], a[0]) == (pytest.approx(0.5), pytest.approx(1 / 3), 0.0)
    p, v, a = lspb(np.array([0.0]), np.array([1.0]), 4.0, 1.0, 3.5)
    assert (p[0], v[0], a[0]) == (pytest.approx(1 - 0.5 / 3 * 0.25), pytest.approx(0.5 / 3), pytest.approx(-1 / 3))


@SETTINGS
@given(cases)
def test_position_and_velocity_continuous_at_the_switches(case):
    q0, qf, T, frac = case
    tb = frac * T
    eps = 1e-9 * T
    scale = 1.0 + float(np.max(np.abs(qf - q0))) / (tb * (T - tb))
    for switch in (tb, T - tb):
        left = lspb(q0, qf, T, tb, switch - eps)
        right = lspb(q0, qf, T, tb, switch + eps)
        np.testing.assert_allclose(left[0], right[0], atol=1e-8 * scale)
        np.testing.assert_allclose(left[1], right[1], atol=1e-7 * scale)


@SETTINGS
@given(cases)
def test_velocity_and_position_are_integrals(case):
    """Integrating a (piecewise constant, the grid holds the switches) gives v; integrating v gives q."""
    q0, qf, T, frac = case
    tb = frac * T
    t = np.unique(np.concatenate([np.linspace(0, T, 2001), [tb, T - tb]]))
    # the acceleration jumps at the switches: integrate one-sided, piece by piece (lspb takes the whole time array
    # at once: sampled one time at a time, the 2,000 steps cost 0.3 s per example, 17 s per run of this test)
    p, v, a = lspb(q0, qf, T, tb, t)
    dt = np.diff(t)[:, None]
    mid = lspb(q0, qf, T, tb, 0.5 * (t[:-1] + t[1:]))[2]  # the acceleration inside each step
    v_int = np.vstack([np.zeros_like(v[:1]), np.cumsum(mid * dt, axis=0)])
    p_int = q0 + np.vstack([np.zeros_like(p[:1]), np.cumsum(0.5 * (v[:-1] + v[1:]) * dt, axis=0)])
    np.testing.assert_allclose(v_int, v, atol=1e-10 * (1 + np.max(np.abs(v))))
    # trapezoid on v has error O(dt² a) per unit time
    dt = T / 2000
    np.testing.assert_allclose(p_int, p, atol=dt**2 * T * float(np.max(np.abs(a))) + 1e-12)


def test_scalar_and_zero_motion():
    p, v, a = lspb(0.3, 0.3, 2.0, 0.5, 0.7)
    assert (float(p), float(v), float(a)) == (pytest.approx(0.3), 0.0, 0.0)


@pytest.mark.parametrize("duration,blend", [(0.0, 0.1), (-1.0, 0.1), (2.0, 0.0), (2.0, -0.1), (2.0, 1.0000001)])
def test_bad_input_raises(duration, blend):
    with pytest.raises(ValueError, match="lspb"):
        lspb(np.zeros(2), np.ones(2), duration, blend, 0.5)
