"""The least-adhesion LPs (analysis/grip/lp.py): hand cases of one sample, and the stacked LP of many
samples against the per-sample LPs.

Static robot of weight W with its centre of mass c = (x_c, y_c, h): F = (0, −W, 0) and
M_O = c × F = (h W, 0, −x_c W). A foot at (x, y, 0) adds (y f_n + m_x, −x f_n + m_y) to the
wall's in-plane moment about O, so the out-of-plane balance is

    Σ f_n = 0,    Σ (y f_n + m_x) = −h W,    Σ (−x f_n + m_y) = 0.

The moment h W about the x axis (the top of the robot tips out of the wall) must be held by a
normal-force couple across the feet's y-spread or by the pads. Circular sets use the inscribed
n-gon (c_n = cos(π/n), tests/test_grip_contact.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import grip_cases as cases
from grip_cases import (
    C16,
    MODELS,
    REL,
    STAGE_REL,
    H,
    W,
    assert_admissible,
    assert_same_optima,
    balancing_com_x,
    static_sample,
)
from tripod_opt.analysis.grip.closed_forms import least_adhesions
from tripod_opt.analysis.grip.contact import F_N, M_PAD, contact_rows
from tripod_opt.analysis.grip.lp import GripSample, least_adhesion, least_adhesions_lp
from tripod_opt.analysis.grip.utilisation import cop_margin_m, cop_utilisation, friction_utilisation
from tripod_opt.config.hardware_sections import GripConfig

D = 0.16  # separation of the two feet [m]


def test_two_point_feet_aligned_vertically():
    """Feet at (0, ±d/2), centre of mass on the axis, all shear on the lower foot.

    x-balance: (d/2) f_up − (d/2) f_low = −h W and f_up + f_low = 0, so f_up = −h W / d: the upper
    foot pulls h W / d, the lower one pushes as much; y-balance holds (x = 0). The upper foot then
    has pad load N = F − h W / d and no shear: its need is h W / d. The lower foot's friction
    W ≤ μ c (F + h W / d) needs F ≥ W / (μ c) − h W / d, less for μ = 2: F* = h W / d.
    """
    sample = static_sample([[0.0, D / 2], [0.0, -D / 2]], [[0.0, 0.0], [0.0, W]])
    dist = least_adhesion(sample, contact_rows(GripConfig(friction_mu=2.0).point_feet()))
    assert dist.adhesion_N == pytest.approx(H * W / D, rel=1e-12)
    np.testing.assert_allclose(dist.wrench[:, F_N], [-H * W / D, H * W / D], rtol=1e-12)
    np.testing.assert_array_equal(dist.wrench[:, M_PAD], 0.0)
    np.testing.assert_allclose(dist.foot_adhesion_N, [H * W / D, W / (2.0 * C16) - H * W / D], rtol=REL)


def test_two_pads_aligned_vertically_pull_their_whole_adhesion():
    """Same feet with circular pads R. With pull f at the upper foot (pad load F − f) and push f below
    (load F + f), the x-moment the feet can hold is d f + R c (F − f) + R c (F + f) = d f + 2 R c F,
    largest at f = F (the upper pad has no load left): F* = h W / (d + 2 R c), the upper foot pulls
    F*, the lower pad's CoP is at its (polygon's) edge, m_x = −2 R c F*."""
    radius = 0.01
    sample = static_sample([[0.0, D / 2], [0.0, -D / 2]], [[0.0, 0.0], [0.0, W]])
    dist = least_adhesion(sample, contact_rows(GripConfig(radius_m=radius, friction_mu=2.0)))
    expected = H * W / (D + 2 * radius * C16)
    assert dist.adhesion_N == pytest.approx(expected, rel=1e-12)
    assert -dist.wrench[0, F_N] == pytest.approx(expected, rel=REL)
    assert dist.wrench[1, 3] == pytest.approx(-2 * radius * C16 * expected, rel=REL)
    assert abs(dist.wrench[0, 3]) < 1e-12


def test_friction_binds_on_the_pulling_foot():
    """Vertical pair of point feet, the weight shared W/2 each. The upper foot's pad load is
    F − h W / d and must carry W/2 of shear: W/2 ≤ μ c (F − h W / d), so F* = h W / d + W / (2 μ c)
    (the lower foot, W/2 ≤ μ c (F* + h W / d), is slack). At F_adh = F* the upper foot's friction
    utilisation against the round cone is c: the facet binds, inside the circle."""
    mu = 0.5
    cfg = GripConfig(friction_mu=mu).point_feet()
    sample = static_sample([[0.0, D / 2], [0.0, -D / 2]], [[0.0, W / 2], [0.0, W / 2]])
    dist = least_adhesion(sample, contact_rows(cfg))
    expected = H * W / D + W / (2 * mu * C16)
    assert dist.adhesion_N == pytest.approx(expected, rel=1e-12)
    utilisation = friction_utilisation(dist.wrench, cfg, dist.adhesion_N)
    assert utilisation[0] == pytest.approx(C16, rel=REL)
    assert utilisation[1] < C16


def test_two_point_feet_aligned_horizontally_cannot_hold_the_robot():
    """Feet at (±d/2, 0.05): the moment h W about the x axis is about their support line, and normal
    forces on that line have no lever about it (Σ y f_n = 0.05 Σ f_n = 0). No F_adh helps."""
    sample = static_sample([[-D / 2, 0.05], [D / 2, 0.05]], [[0.0, W / 2], [0.0, W / 2]])
    dist = least_adhesion(sample, contact_rows(GripConfig(adhesion_N=1e6).point_feet()))
    assert dist.adhesion_N == math.inf
    assert np.all(np.isnan(dist.wrench)) and np.all(dist.foot_adhesion_N == math.inf)


def test_horizontal_pads_hold_the_moment_at_their_limit():
    """Rectangular pads (X, Y) at (±d/2, 0.05): Σ m_x = −h W (Σ f_n = 0), |m_xᵢ| ≤ Y (F + f_nᵢ), so
    the capacity is Y Σ (F + f_nᵢ) = 2 Y F and F* = h W / (2 Y), both pads at their limit: the CoP
    r_y = m_x / N = −Y sits on the lower edge (margin 0, utilisation 1). No pull is needed
    (f_n = 0) and no m_y; friction W/2 ≤ μ F* holds for μ = 0.5."""
    half = (0.012, 0.01)
    cfg = GripConfig(pad_shape="rectangle", half_sizes_m=half, friction_mu=0.5)
    sample = static_sample([[-D / 2, 0.05], [D / 2, 0.05]], [[0.0, W / 2], [0.0, W / 2]])
    dist = least_adhesion(sample, contact_rows(cfg))
    expected = H * W / (2 * half[1])
    assert dist.adhesion_N == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(dist.wrench[:, F_N], 0.0, atol=1e-12)
    np.testing.assert_allclose(dist.wrench[:, M_PAD], [[-H * W / 2, 0.0]] * 2, rtol=REL, atol=1e-12)
    np.testing.assert_allclose(cop_margin_m(dist.wrench, cfg, dist.adhesion_N), 0.0, atol=1e-12)
    np.testing.assert_allclose(cop_utilisation(dist.wrench, cfg, dist.adhesion_N), 1.0, rtol=REL)


def test_three_point_feet_static_and_symmetric():
    """Feet (±a, b), (0, −c): y-balance −a f_1 + a f_2 = 0 (f_1 = f_2 = f, f_3 = −2f), x-balance
    2 b f + 2 c f = −h W: each upper foot pulls h W / (2 (b + c)), the lower pushes twice that.
    Determinate (3 equations, 3 unknowns) and symmetric. With no shear on the upper feet and W on
    the lower one, whose friction W ≤ μ c (F + h W / (b + c)) is slack for μ = 4,
    F* = h W / (2 (b + c))."""
    a, b, c = 0.09, 0.05, 0.11
    sample = static_sample([[a, b], [-a, b], [0.0, -c]], [[0.0, 0.0], [0.0, 0.0], [0.0, W]])
    dist = least_adhesion(sample, contact_rows(GripConfig(friction_mu=4.0).point_feet()))
    pull = H * W / (2 * (b + c))
    assert dist.adhesion_N == pytest.approx(pull, rel=1e-12)
    np.testing.assert_allclose(dist.wrench[:, F_N], [-pull, -pull, 2 * pull], rtol=1e-12)
    assert dist.wrench[0, F_N] == dist.wrench[1, F_N]


def test_mirror_image_needs_the_same_adhesion():
    """Mirroring x → −x maps a solution to a solution (f_n, m_x kept, f_tx, m_y, M_y, M_z negated),
    so the least adhesion of a sample and of its mirror image are equal."""
    cfg = GripConfig(friction_mu=0.6)
    feet, shear = [[0.07, 0.06], [-0.02, -0.1]], [[0.1, 0.3], [-0.1, W - 0.3]]
    sample = static_sample(feet, shear, com=(balancing_com_x(feet, shear), 0.0))
    flip = np.array([-1.0, 1.0])
    mirror = GripSample(sample.feet_m * flip, sample.shear_N * flip, sample.force_N * [-1, 1, 1],
                        sample.moment_Nm * [1, -1, -1])
    rows = contact_rows(cfg)
    one, other = least_adhesion(sample, rows), least_adhesion(mirror, rows)
    assert math.isfinite(one.adhesion_N) and one.adhesion_N == pytest.approx(other.adhesion_N, rel=1e-12)


# --- many samples stacked -----------------------------------------------------------------------------------


# the shared cases of tests/grip_cases.py (built once per process), as this module's fixtures
with_transfers = pytest.fixture(scope="module")(cases.with_transfers)


@pytest.mark.parametrize("model", ["default pad", "point feet"])
def test_stacked_lp_meets_every_stage_on_three_feet(with_transfers, model):
    rows = contact_rows(MODELS[model])
    three = [s for s in with_transfers if len(s.feet_m) == 3]
    stacked = least_adhesions_lp(three, rows)
    assert_same_optima(stacked, [least_adhesion(s, rows) for s in three])
    assert_admissible(three, stacked, rows)


@pytest.mark.parametrize("model", ["default pad", "point feet"])
def test_stacked_lp_with_free_shear(with_transfers, model):
    """Shear free (the in-plane balance as rows): F* of every sample as the per-sample LP, never more than
    with the planned shear; a sample the planned shear cannot hold may hold with another split."""
    rows = contact_rows(MODELS[model])
    free = least_adhesions(with_transfers, rows, free_shear=True, stages=1)
    assert_same_optima(free, [least_adhesion(s, rows, free_shear=True, stages=1) for s in with_transfers], stages=1)
    assert_admissible(with_transfers, free, rows, free_shear=True)
    planned = least_adhesions(with_transfers, rows, stages=1)
    for got, fixed in zip(free, planned):
        assert got.adhesion_N <= fixed.adhesion_N * (1 + STAGE_REL) + 1e-13
