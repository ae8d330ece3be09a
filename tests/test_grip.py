"""Grip on the wall: Pinocchio's 3-D wrench against a hand sum, the contact rows, and hand cases.

Conventions (those of `tripod_opt.grip`): wall z = 0, z out of the wall, gravity −y, bodies at
z = h, feet at z = 0. Per stance foot the wall's wrench is w = (f_n, f_tx, f_ty, m_x, m_y),
f_n > 0 pushing into the wall, pull = −f_n, pad load N = f_n + F_adh. Equilibrium:
Σ_feet (wall wrench about O) + (F, M_O) = 0, with (F, M_O) the gravito-inertial wrench.

Static robot of weight W with its centre of mass c = (x_c, y_c, h): F = (0, −W, 0) and
M_O = c × F = (h W, 0, −x_c W). A foot at (x, y, 0) adds (y f_n + m_x, −x f_n + m_y) to the
wall's in-plane moment about O, so the out-of-plane balance is

    Σ f_n = 0,    Σ (y f_n + m_x) = −h W,    Σ (−x f_n + m_y) = 0.

The moment h W about the x axis (the top of the robot tips out of the wall) must be held by a
normal-force couple across the feet's y-spread or by the pads. Circular sets use the inscribed
n-gon with facet normals at 2πk/n: along a facet normal (here ±x, ±y, n = 16) the extent is
c_n = cos(π/n) times the disc's, at a vertex exactly the disc's.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from PIL import Image
from scipy.optimize import linprog

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.grip import (
    F_N,
    M_PAD,
    N_WRENCH,
    OUT_OF_PLANE,
    POINT_FEET_STATEMENT,
    GripSample,
    analyse_grip,
    contact_rows,
    cop_margin_m,
    cop_utilisation,
    foot_adhesion_need,
    friction_utilisation,
    gravito_inertial_wrench,
    grip_markdown,
    grip_summary,
    in_plane_residual,
    least_adhesion,
    polygon_normals,
    wrench_balance_rows,
)
from tripod_opt.analysis.stability import cross2, zmp_on_support_line
from tripod_opt.config import Config, ConfigError, GaitConfig, GripConfig, PhaseConfig, validate_grip
from tripod_opt.model.robot import DEFAULT_URDF, load_robot
from tripod_opt.motion.baseline import baseline_trajectory, stance_ik
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.outputs.grip_figure import write_grip_figures

ROBOT = load_robot()
H = ROBOT.body_height_m
W = ROBOT.weight_N
BRANCH = (-1, 1, 1)
FACETS = 16
C16 = math.cos(math.pi / FACETS)
REL = 1e-11  # later LP stages may move by the earlier stages' slack, grip.LEXICOGRAPHIC_TOL = 1e-12 (relative)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# --- helpers -----------------------------------------------------------------------------------------


def static_sample(feet, shear, com=(0.0, 0.0), weight=W, h=H) -> GripSample:
    """Hand sample of a robot at rest: F = (0, −W, 0), M_O = c × F, with shear that balances in the plane."""
    force = np.array([0.0, -weight, 0.0])
    moment = np.cross([com[0], com[1], h], force)
    sample = GripSample(np.array(feet, float), np.array(shear, float), force, moment)
    assert np.abs(in_plane_residual(sample)).max() < 1e-15, "hand case: the shear must balance the in-plane wrench"
    return sample


def balancing_com_x(feet, shear, weight=W) -> float:
    """x_c that balances the in-plane moment of a hand-made shear: Σ (x f_ty − y f_tx) = x_c W."""
    feet, shear = np.asarray(feet, float), np.asarray(shear, float)
    return float(np.sum(feet[:, 0] * shear[:, 1] - feet[:, 1] * shear[:, 0]) / weight)


def gauge(shear: np.ndarray, facets: int = FACETS) -> np.ndarray:
    """Polygon gauge of a shear: the least ρ with the shear inside the inscribed n-gon of radius ρ."""
    return np.max(np.asarray(shear) @ polygon_normals(facets).T, axis=-1) / math.cos(math.pi / facets)


def static_traj(feet, swing_leg: int, pose=(0.0, 0.0, 0.0)) -> Trajectory:
    """One sample of the URDF robot at rest with its feet on `feet` (stance IK of all three legs)."""
    pose = np.array(pose, float)
    q = np.concatenate([pose, stance_ik(ROBOT, pose, np.array(feet, float), BRANCH)])[None, :]
    zero = np.zeros_like(q)
    return Trajectory(t=np.zeros(1), q=q, v=zero, a=zero, phase=np.zeros(1, int), swing_leg=np.array([swing_leg]),
                      footholds=np.array(feet, float)[None])


def wrench_by_bodies(robot, q, v, a):
    """Hand sum over the bodies: F = Σ mᵢ (g − a_cᵢ), M_O = Σ cᵢ × mᵢ (g − a_cᵢ) − Σ L̇_cᵢ.

    Per body, from its local spatial velocity (v, ω) and acceleration (a, α) (Featherstone, Rigid
    Body Dynamics Algorithms, 2008, ch. 2): the classical acceleration of the centre of mass at
    lever ℓ is a + α × ℓ + ω × (v + ω × ℓ) and L̇_c = R (I_c α + ω × I_c ω), rotated to the world by R.
    """
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, a)
    force, moment = np.zeros(3), np.zeros(3)
    for j in range(1, model.njoints):
        body = model.inertias[j]
        rot, origin = data.oMi[j].rotation, data.oMi[j].translation
        vel, acc = data.v[j], data.a[j]
        omega, lever = vel.angular, body.lever
        a_com = acc.linear + np.cross(acc.angular, lever) + np.cross(omega, vel.linear + np.cross(omega, lever))
        f = body.mass * (model.gravity.linear - rot @ a_com)
        l_rate = rot @ (body.inertia @ acc.angular + np.cross(omega, body.inertia @ omega))
        force += f
        moment += np.cross(origin + rot @ lever, f) - l_rate
    return force, moment


@pytest.fixture(scope="module")
def baseline():
    cfg = Config()
    gait = build_gait(cfg.gait)
    traj = baseline_trajectory(ROBOT, gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction, dt_s=0.1)
    return gait, traj, analyse_torques(ROBOT, traj)


@pytest.fixture(scope="module")
def baseline_grip(baseline):
    gait, traj, torques = baseline
    return analyse_grip(ROBOT, traj, torques.contact_forces, GripConfig())


# --- the gravito-inertial wrench -----------------------------------------------------------------------


def test_pinocchio_wrench_equals_a_hand_sum_over_bodies(baseline):
    """Centroidal momentum rate (Pinocchio) = per-body Newton–Euler sum, on random states and baseline samples."""
    _gait, traj, _torques = baseline
    rng = np.random.default_rng(7)
    k_random = 6
    q = np.vstack([traj.q[::7], rng.uniform(-1.0, 1.0, (k_random, 9)) * [0.05, 0.05, 0.5, 1, 2, 1, 2, 1, 2]])
    v = np.vstack([traj.v[::7], rng.uniform(-5.0, 5.0, (k_random, 9))])
    a = np.vstack([traj.a[::7], rng.uniform(-50.0, 50.0, (k_random, 9))])
    zeros = np.zeros(len(q), int)
    random_traj = Trajectory(t=np.arange(len(q), dtype=float), q=q, v=v, a=a, phase=zeros, swing_leg=zeros,
                             footholds=np.zeros((len(q), 3, 2)))
    wrench = gravito_inertial_wrench(ROBOT, random_traj)
    for k in range(len(q)):
        force, moment = wrench_by_bodies(ROBOT, q[k], v[k], a[k])
        np.testing.assert_allclose(wrench.force_N[k], force, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wrench.moment_Nm[k], moment, rtol=0, atol=1e-12)
    # every body at height h, z principal: the in-plane moment is h ẑ × F (M_x = −h F_y, M_y = h F_x)
    np.testing.assert_allclose(wrench.moment_Nm[:, 0], -H * wrench.force_N[:, 1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(wrench.moment_Nm[:, 1], H * wrench.force_N[:, 0], rtol=0, atol=1e-14)
    assert np.all(wrench.force_N[:, 2] == 0.0)


def test_static_wrench_and_feet_on_the_wall():
    """At rest: F = (0, −W, 0), M_O = (h W, 0, −x_c W); the URDF's foot pins put every foot on z = 0."""
    traj = static_traj([[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]], swing_leg=0)
    wrench = gravito_inertial_wrench(ROBOT, traj)
    x_c = pin.centerOfMass(ROBOT.model, ROBOT.model.createData(), traj.q[0])[0]
    np.testing.assert_allclose(wrench.force_N[0], [0.0, -W, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(wrench.moment_Nm[0], [H * W, 0.0, -x_c * W], rtol=0, atol=1e-15)
    assert H == 0.05 and W == pytest.approx(0.117 * 9.81, abs=1e-12)
    np.testing.assert_array_equal(wrench.feet_m[0, :, 2], 0.0)
    # x, y: the stance IK meets the footholds to 1e-12 (the URDF prints its hip angles to 12 digits)
    np.testing.assert_allclose(wrench.feet_m[0, :, :2], [[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]], rtol=0, atol=1e-12)


def test_in_plane_part_is_the_in_plane_solution(baseline, baseline_grip):
    """F_xy = −Σ λ and M_z = −Σ p × λ: the base rows that the in-plane forces balance; the ZMP of
    stability.py is the point of the support line where M_z of the gravito-inertial wrench vanishes:
    (p_a + s d) × F = M_z,O gives s = (M_z,O − p_a × F) / (d × F)."""
    _gait, traj, torques = baseline
    wrench = baseline_grip.wrench
    assert np.abs(baseline_grip.in_plane_residual).max() < 1e-14
    for k in range(traj.t.size):
        a, b = np.flatnonzero(traj.stance[k])
        p_a, p_b = wrench.feet_m[k, a, :2], wrench.feet_m[k, b, :2]
        d, force = p_b - p_a, wrench.force_N[k, :2]
        s = (wrench.moment_Nm[k, 2] - cross2(p_a, force)) / cross2(d, force)
        lam = torques.contact_forces[k]
        assert s == pytest.approx(float(zmp_on_support_line(p_a, p_b, lam[a], lam[b]).s), abs=1e-10)


# --- the rows -------------------------------------------------------------------------------------------------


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


# --- hand cases ----------------------------------------------------------------------------------------------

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


# --- the robot ---------------------------------------------------------------------------------------------------


def test_robot_at_rest_on_three_symmetric_feet():
    """The URDF robot at rest on (±0.09, 0.05), (0, −0.11): M_O = (h W, 0, −x_c W) from Pinocchio, so the
    normal forces are those of the hand case (they do not depend on x_c); each foot's need is its
    friction gauge over μ minus its f_n (the shear is the least-Στ² in-plane solution), and
    F* = max over the feet."""
    feet = np.array([[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]])
    traj = static_traj(feet, swing_leg=0)
    lam = analyse_torques(ROBOT, traj).contact_forces
    cfg = GripConfig(friction_mu=0.8).point_feet()
    grip = analyse_grip(ROBOT, traj, lam, cfg)
    pull = H * W / (2 * 0.16)
    # three point feet are determinate: the three out-of-plane balance rows at the feet Pinocchio places
    at = grip.wrench.feet_m[0, :, :2]
    balance = np.array([np.ones(3), at[:, 1], -at[:, 0]])
    exact = np.linalg.solve(balance, -np.concatenate([grip.wrench.force_N[0], grip.wrench.moment_Nm[0]])[[2, 3, 4]])
    np.testing.assert_allclose(grip.foot_wrench[0, :, F_N], exact, rtol=1e-12)
    # the stance IK puts the feet within 1e-12 m of the footholds (test_static_wrench_and_feet_on_the_wall):
    # over levers of 0.16 m that moves the hand case's forces by up to ~1e-11 of themselves
    np.testing.assert_allclose(grip.foot_wrench[0, :, F_N], [-pull, -pull, 2 * pull], rtol=1e-11)
    need = np.maximum(0.0, gauge(lam[0]) / cfg.friction_mu - grip.foot_wrench[0, :, F_N])
    np.testing.assert_allclose(grip.foot_adhesion_N[0], need, rtol=REL)
    assert grip.least_adhesion_N[0] == pytest.approx(need.max(), rel=1e-12)
    assert grip.point_feet_adhesion_N[0] == grip.least_adhesion_N[0]


def test_robot_at_rest_on_two_feet_aligned_vertically():
    """Feet 1 and 3 of the URDF robot at (0.07, ±0.07), leg 2 lifted: the upper foot pulls h W / d
    (d = 0.14 m), the lower one pushes as much (determinate for point feet). Pad loads F − h W / d and
    F + h W / d must carry the planned shears: F* = max(h W / d + g_1 / μ, g_3 / μ − h W / d), with
    gᵢ = gauge(λᵢ) the shear measured by the friction polygon."""
    traj = static_traj([[0.07, 0.07], [-0.09, 0.05], [0.07, -0.07]], swing_leg=2)
    lam = analyse_torques(ROBOT, traj).contact_forces
    cfg = GripConfig(friction_mu=0.8)
    grip = analyse_grip(ROBOT, traj, lam, cfg.point_feet())
    feet = grip.wrench.feet_m[0]
    assert feet[0, 0] == pytest.approx(feet[2, 0], abs=1e-12)  # aligned vertically (stance IK to 1e-12)
    couple = H * W / (feet[0, 1] - feet[2, 1])
    np.testing.assert_allclose(grip.pull_N[0, [0, 2]], [couple, -couple], rtol=1e-12)
    assert np.all(np.isnan(grip.foot_wrench[0, 1]))
    expected = max(couple + gauge(lam[0, 0]) / cfg.friction_mu, gauge(lam[0, 2]) / cfg.friction_mu - couple)
    assert grip.least_adhesion_N[0] == pytest.approx(expected, rel=1e-12)


def test_robot_at_rest_on_two_feet_aligned_horizontally():
    """Feet 1 and 2 at (±0.09, 0.05), leg 3 lifted: point feet cannot hold it (the h W ≈ 0.057 N·m
    of the issue); rectangular pads need F* = h W / (2 Y) when friction is slack."""
    traj = static_traj([[0.09, 0.05], [-0.09, 0.05], [0.0, -0.11]], swing_leg=3)
    lam = analyse_torques(ROBOT, traj).contact_forces
    cfg = GripConfig(pad_shape="rectangle", half_sizes_m=(0.01, 0.01), friction_mu=0.8)
    grip = analyse_grip(ROBOT, traj, lam, cfg)
    assert H * W == pytest.approx(0.0574, abs=1e-4)
    assert grip.point_feet_adhesion_N[0] == math.inf
    assert grip.least_adhesion_N[0] == pytest.approx(H * W / 0.02, rel=1e-12)


def test_least_adhesion_of_the_gait_is_the_max_over_samples(baseline, baseline_grip):
    """One LP with one F for every sample (the rows stacked) gives max_k F*_k: the samples share only F,
    and every row set grows with F."""
    _gait, traj, torques = baseline
    picks = np.arange(0, traj.t.size, 6)
    rows = contact_rows(baseline_grip.config)
    blocks_ub, blocks_eq, rhs_eq, bounds = [], [], [], []
    for k in picks:
        legs = np.flatnonzero(traj.stance[k])
        feet = baseline_grip.wrench.feet_m[k, legs, :2]
        blocks_ub.append(np.kron(np.eye(len(legs)), rows.wrench))
        blocks_eq.append(wrench_balance_rows(feet)[list(OUT_OF_PLANE)])
        rhs_eq.append(-np.concatenate([baseline_grip.wrench.force_N[k], baseline_grip.wrench.moment_Nm[k]])[
            list(OUT_OF_PLANE)])
        for lam in torques.contact_forces[k, legs]:
            bounds += [(None, None), (lam[0], lam[0]), (lam[1], lam[1]), (None, None), (None, None)]
    n_w = sum(b.shape[1] for b in blocks_ub)
    a_ub = np.zeros((sum(b.shape[0] for b in blocks_ub), n_w + 1))
    a_eq = np.zeros((3 * len(picks), n_w + 1))
    r = c = 0
    for k, (ub, eq) in enumerate(zip(blocks_ub, blocks_eq)):
        a_ub[r : r + ub.shape[0], c : c + ub.shape[1]] = ub
        a_ub[r : r + ub.shape[0], -1] = -np.tile(rows.adhesion, ub.shape[1] // N_WRENCH)
        a_eq[3 * k : 3 * k + 3, c : c + ub.shape[1]] = eq
        r, c = r + ub.shape[0], c + ub.shape[1]
    cost = np.zeros(n_w + 1)
    cost[-1] = 1.0
    result = linprog(cost, A_ub=a_ub, b_ub=np.zeros(len(a_ub)), A_eq=a_eq, b_eq=np.concatenate(rhs_eq),
                     bounds=[*bounds, (0.0, None)], method="highs")
    assert result.status == 0
    assert result.x[-1] == pytest.approx(baseline_grip.least_adhesion_N[picks].max(), rel=1e-12)


def test_baseline_swing_of_leg_3_needs_h_fy_over_two_pad_radii(baseline, baseline_grip):
    """Swing of leg 3: the support line 1–2 is horizontal, so the pads hold M_x = −h F_y, each up to
    R c N; Σ N = 2 F, so F*_k = h |F_y,k| / (2 R c) while friction is slack. The peak of the cycle."""
    gait, traj, _torques = baseline
    rows = traj.swing_leg == 3
    expected = H * np.abs(baseline_grip.wrench.force_N[rows, 1]) / (2 * 0.01 * C16)
    np.testing.assert_allclose(baseline_grip.least_adhesion_N[rows], expected, rtol=1e-12)
    summary = grip_summary(gait, baseline_grip)
    assert summary["least_adhesion_at"]["swing_leg"] == 3
    assert summary["least_adhesion_N"] == pytest.approx(baseline_grip.least_adhesion_N.max(), rel=0)


def test_every_distribution_is_admissible_and_balanced(baseline_grip):
    """At its own F*_k every foot wrench satisfies its rows, and with the planned shear the wall's
    wrench balances the gravito-inertial one in all six components."""
    grip = baseline_grip
    rows = contact_rows(grip.config)
    for k in range(grip.traj.t.size):
        legs = np.flatnonzero(grip.traj.stance[k])
        w = grip.foot_wrench[k, legs]
        scale = 1 + REL
        assert rows.slack(w, grip.least_adhesion_N[k] * scale).min() >= 0
        assert foot_adhesion_need(rows, w).max() <= grip.least_adhesion_N[k] * scale
        total = wrench_balance_rows(grip.wrench.feet_m[k, legs, :2]) @ w.ravel()
        total += np.concatenate([grip.wrench.force_N[k], grip.wrench.moment_Nm[k]])
        assert np.abs(total).max() < 1e-14


def test_height_zero_reduces_to_the_in_plane_analysis(tmp_path, baseline):
    """h = 0 (foot pins of length 0): the in-plane dynamics are those of h = 0.05 (the plane's height
    does not enter them), M_x = M_y = 0, so no foot pulls, no pad moment is needed, point feet hold in
    every sample and F*_k is the planned forces' friction need alone: max over the feet of gauge(λ)/μ."""
    gait, traj, torques = baseline
    urdf = tmp_path / "flat.urdf"
    urdf.write_text(Path(DEFAULT_URDF).read_text().replace('xyz="0.06 0 -0.05"', 'xyz="0.06 0 0"'))
    flat = load_robot(urdf)
    assert flat.body_height_m == 0.0
    flat_torques = analyse_torques(flat, traj)
    np.testing.assert_allclose(flat_torques.contact_forces, torques.contact_forces, rtol=0, atol=1e-14)
    np.testing.assert_allclose(flat_torques.tau, torques.tau, rtol=0, atol=1e-14)
    cfg = GripConfig(friction_mu=0.5).point_feet()
    grip = analyse_grip(flat, traj, flat_torques.contact_forces, cfg)
    assert np.all(grip.wrench.moment_Nm[:, :2] == 0.0)
    np.testing.assert_allclose(grip.pull_N[traj.stance], 0.0, atol=1e-15)
    np.testing.assert_array_equal(grip.foot_wrench[traj.stance][:, M_PAD], 0.0)
    lam = flat_torques.contact_forces
    need = np.where(traj.stance, gauge(lam) / cfg.friction_mu, 0.0).max(axis=1)
    np.testing.assert_allclose(grip.least_adhesion_N, need, rtol=1e-12)
    summary = grip_summary(gait, grip)
    assert summary["point_feet"]["statement"] == "feasible for point feet"
    assert summary["max_abs_out_of_plane_moment_Nm"] == 0.0


# --- outputs --------------------------------------------------------------------------------------------------------


def test_summary_is_json_and_says_infeasible_for_point_feet(baseline, baseline_grip):
    gait, _traj, _torques = baseline
    summary = grip_summary(gait, baseline_grip)
    text = json.dumps(summary, allow_nan=False)
    assert json.loads(text) == summary
    point = summary["point_feet"]
    assert point["least_adhesion_N"] is None and point["statement"] == POINT_FEET_STATEMENT
    assert point["infeasible_fraction"] == 1.0 and point["infeasible_phases"] == [0, 1, 2]
    assert summary["feasible"] and 0 < summary["grip_utilisation"] < 1
    assert summary["per_foot"]["3"]["required_pull_N"] == 0.0  # the bottom foot only ever pushes
    for foot in ("1", "2"):
        entry = summary["per_foot"][foot]
        assert entry["required_pull_N"] > 0 and entry["peak_pull_at"]["swing_leg"] != int(foot)
        assert entry["adhesion_utilisation"] == pytest.approx(entry["required_pull_N"] / 5.0, rel=1e-12)
    markdown = grip_markdown({"baseline": summary})
    assert "## Grip on the wall" in markdown and POINT_FEET_STATEMENT in markdown
    assert f"{summary['least_adhesion_N']:.3g}" in markdown


def test_transfer_phases_hold_on_point_feet_and_the_figure_is_written(tmp_path, baseline, baseline_grip):
    """Three feet on the wall (transfer phases) hold on point feet; swing phases do not."""
    gait, _traj, _torques = baseline
    other = build_gait(GaitConfig(phases=(PhaseConfig(1, 1.8), PhaseConfig(0, 0.4), PhaseConfig(2, 1.8),
                                          PhaseConfig(0, 0.4), PhaseConfig(3, 1.6))))
    traj = baseline_trajectory(ROBOT, other, BRANCH, blend_fraction=0.4, dt_s=0.1)
    grip = analyse_grip(ROBOT, traj, analyse_torques(ROBOT, traj).contact_forces, GripConfig())
    three = traj.stance.all(axis=1)
    assert three.any() and np.all(np.isfinite(grip.point_feet_adhesion_N[three]))
    assert np.all(grip.point_feet_adhesion_N[~three] == math.inf)
    written = write_grip_figures(tmp_path, {"baseline": (gait, baseline_grip), "optimal": (other, grip)})
    assert [p.name for p in written] == ["grip_cycle.png"]
    assert written[0].read_bytes()[:8] == PNG_MAGIC and written[0].stat().st_size > 20_000
    with Image.open(written[0]) as image:
        assert min(image.size) > 300
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grip_cycle.png"]

