"""The contact rows of one foot (analysis/grip/contact.py): their count, the inscribed polygons, the exact
rectangle, the point foot; and the `[grip]` config checks.

Circular sets use the inscribed n-gon with facet normals at 2πk/n: along a facet normal (here ±x, ±y,
n = 16) the extent is c_n = cos(π/n) times the disc's, at a vertex exactly the disc's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grip_cases import C16, FACETS
from tripod_opt.analysis.grip.contact import N_WRENCH, contact_rows
from tripod_opt.analysis.grip.utilisation import cop_margin_m, cop_utilisation
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.config.validation import validate_grip


def test_rows_count_and_monotone_in_adhesion():
    """1 adhesion row + n friction rows + n (circle) or 4 (rectangle) pad rows; every F_adh coefficient ≥ 0."""
    circle = contact_rows(GripConfig())
    rect = contact_rows(GripConfig(pad_shape="rectangle", half_sizes_m=(0.01, 0.02)))
    assert circle.wrench.shape == (1 + 2 * FACETS, N_WRENCH) and len(circle.labels) == 1 + 2 * FACETS
    assert rect.wrench.shape == (1 + FACETS + 4, N_WRENCH)
    for rows in (circle, rect):
        assert np.all(rows.adhesion >= 0)
        assert rows.labels[0] == "adhesion"
        np.testing.assert_array_equal(rows.wrench[0], [-1, 0, 0, 0, 0])


def test_friction_polygon_is_inscribed_and_exact_at_its_vertices():
    """Along a facet normal the largest shear is μ N cos(π/n), at a vertex (angle π/n) exactly μ N; no
    admissible shear leaves the round cone. N = f_n + F_adh with f_n = 0.3, F_adh = 0.7 N."""
    mu, load = 0.5, 1.0
    rows = contact_rows(GripConfig(friction_mu=mu))

    def slack(angle, size):
        w = np.array([0.3, size * math.cos(angle), size * math.sin(angle), 0.0, 0.0])
        return rows.slack(w, 0.7).min()

    assert slack(0.0, mu * load * C16) == pytest.approx(0.0, abs=1e-15)
    assert slack(math.pi / FACETS, mu * load) == pytest.approx(0.0, abs=1e-15)
    for angle in np.linspace(0, 2 * math.pi, 97):
        assert slack(angle, mu * load * (1 + 1e-9)) < 0  # outside the cone: never admitted


def test_rectangle_pad_rows_are_exact():
    """CoP r = (−m_y, m_x) / N inside |r_x| ≤ X, |r_y| ≤ Y, exactly: the corner is on the boundary."""
    half_x, half_y, load = 0.01, 0.02, 2.0
    cfg = GripConfig(pad_shape="rectangle", half_sizes_m=(half_x, half_y), friction_mu=0.5)
    rows = contact_rows(cfg)
    corner = np.array([load, 0.0, 0.0, half_y * load, -half_x * load])  # r = (X, Y), F_adh = 0
    assert rows.slack(corner, 0.0).min() == pytest.approx(0.0, abs=1e-15)
    assert cop_margin_m(corner, cfg, 0.0) == pytest.approx(0.0, abs=1e-15)
    assert cop_utilisation(corner, cfg, 0.0) == pytest.approx(1.0, abs=1e-15)
    for scale in (1 + 1e-9, -(1 + 1e-9)):
        for axis in (3, 4):
            w = corner.copy()
            w[axis] *= scale
            assert rows.slack(w, 0.0).min() < 0


def test_point_foot_rows_force_zero_pad_moment():
    """Pad size 0: the pad rows read u_k·m ≤ 0 for every k, so only m = 0 is admitted, for any F_adh."""
    rows = contact_rows(GripConfig().point_feet())
    assert rows.slack(np.array([0.0, 0.0, 0.0, 0.0, 0.0]), 1.0).min() >= 0
    for m in ([1e-9, 0.0], [0.0, -1e-9]):
        assert rows.slack(np.array([0.0, 0.0, 0.0, *m]), 1e3).min() < 0


def test_config_checks_name_the_field():
    validate_grip(GripConfig())
    for changes, name in (({"pad_shape": "hexagon"}, "grip.pad_shape"), ({"radius_m": -0.01}, "grip.radius_m"),
                          ({"half_sizes_m": (0.01,)}, "grip.half_sizes_m"), ({"adhesion_N": -1.0}, "grip.adhesion_N"),
                          ({"friction_mu": 0.0}, "grip.friction_mu"), ({"polygon_facets": 6}, "grip.polygon_facets")):
        with pytest.raises(ConfigError) as err:
            validate_grip(GripConfig(**changes))
        assert err.value.field == name
    assert GripConfig().point_feet().pad_size_m == 0.0 and GripConfig().point_feet().adhesion_N == 5.0
