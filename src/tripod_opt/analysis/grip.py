"""Will it stay on the wall? Adhesion, friction and pad moments at every stance foot.

The in-plane analysis (`dynamics`, `stability`) treats the robot as a planar
mechanism whose feet take any in-plane force. But the trunk and legs move in
the plane z = h above the wall (h = 0.05 m, the paper's Sec. 4 "body height"; the URDF's foot
pins drop h to the wall), so gravity and the in-plane inertial forces have a
moment about in-plane axes of the wall. Only the feet's normal forces and the
moments of their pads can hold it. This module computes, for a planned motion:

1. the robot's 3-D gravito-inertial wrench in the wall frame (Pinocchio);
2. per sample, the distribution of that wrench over the stance feet that
   needs the least adhesion (a linear programme);
3. per gait and per foot, the required pull, the utilisation of adhesion and
   friction, the centre-of-pressure margin in the pad and the least adhesion
   that makes the gait feasible, for the configured pad and for point feet.

Conventions (all SI, wall frame W)
----------------------------------
- The wall is the plane z = 0; x horizontal (right), y vertical (up), z out of
  the wall towards the robot; gravity g = (0, −9.81, 0) m/s². The bodies move
  in z = h, the feet touch the wall at z = 0. Out of the plane the robot is
  quasi-static: no motion along z, no rotation about x or y.
- Gravito-inertial wrench about the wall origin O (Newton–Euler of the whole
  robot; Featherstone, Rigid Body Dynamics Algorithms, 2008, ch. 2):
  F = Σ mᵢ (g − a_cᵢ),  M_O = Σ cᵢ × mᵢ (g − a_cᵢ) − Σ dL_cᵢ/dt,
  cᵢ, a_cᵢ the position and acceleration of body i's centre of mass and L_cᵢ
  its angular momentum about it. The robot is in equilibrium when the wall's
  wrench on the feet plus (F, M_O) is zero.
- Per stance foot, the wall's wrench on the foot is w = (f_n, f_tx, f_ty, m_x, m_y):
  f_n > 0 pushes the foot into the wall (the wall pushes back along +z);
  the pull is −f_n; f_t = (f_tx, f_ty) is the in-plane (shear) force, the
  same vector as `TorqueAnalysis.contact_forces`; m = (m_x, m_y) is the pad's
  moment about the foot point, about in-plane axes. The moment about z is not
  limited (the in-plane model's point feet carry none, and no pad model here
  limits it).
- Admissible set for an adhesion F_adh ≥ 0 and friction coefficient μ, with the
  pad's normal load N = f_n + F_adh (a suction or magnetic pad is pressed by
  its own adhesion):
    adhesion   −f_n ≤ F_adh                              (N ≥ 0),
    friction   |f_t| ≤ μ N                               (Coulomb cone shifted by the adhesion),
    pad        centre of pressure r inside the pad,      r = (−m_y, m_x) / N:
               circle of radius R: |m| ≤ R N;
               rectangle of half-sizes (X, Y) along (x, y): |m_x| ≤ Y N, |m_y| ≤ X N.
  These are the contact wrench cone of a surface contact (Caron, Pham &
  Nakamura, ICRA 2015) with N in place of f_n and the moment about the
  normal left free. With it free the cone is exactly this product: Caron et
  al.'s yaw bounds satisfy τ_max − τ_min = 2μ(X + Y)N − 2 max(Y|f_tx|, μ|m_x|)
  − 2 max(X|f_ty|, μ|m_y|) ≥ 0 whenever the friction and CoP rows hold.
- Linearisation: the friction disc |f_t| ≤ μ N and the circular pad's
  |m| ≤ R N are replaced by the regular polygon of `polygon_facets` facets
  inscribed in the disc, facet normals at angles 2πk/n (so along ±x and ±y
  when n is a multiple of 4). Every polygon point lies inside the disc, so the
  rows are conservative: they lose at most the factor cos(π/n) (1.9 % for
  n = 16) and are exact in the directions of the polygon's vertices. The
  rectangle's rows are exact.

Everything downstream of `contact_rows` and `wrench_balance_rows` is linear in
the per-foot wrenches for a given F_adh, so the optimiser can reuse exactly
these rows as a constraint family (there the in-plane shear is a decision
variable; here it is taken from the planned motion, see `least_adhesion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import linprog

from tripod_opt.config import GripConfig, validate_grip
from tripod_opt.model.robot import N_LEGS, Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory

WRENCH_LABELS = ("f_n", "f_tx", "f_ty", "m_x", "m_y")  # per-foot wrench components, in this order
N_WRENCH = len(WRENCH_LABELS)
F_N, F_T, M_PAD = 0, slice(1, 3), slice(3, 5)  # where each part sits in a per-foot wrench
OUT_OF_PLANE = (2, 3, 4)  # rows F_z, M_x, M_y of `wrench_balance_rows` (the ones the grip decides)
IN_PLANE = (0, 1, 5)  # rows F_x, F_y, M_z: balanced by the in-plane solution
FEET_ON_WALL_TOL_M = 1e-9  # the URDF's foot pins must put the feet on z = 0
POINT_FEET_STATEMENT = "infeasible for point feet"
LEXICOGRAPHIC_TOL = 1e-12  # relative slack on an earlier LP stage's optimum: room for rounding, not for drift


# --- the admissible set as linear rows -------------------------------------------------------------


@dataclass(frozen=True)
class ContactRows:
    """Linear inequalities of one foot: `wrench @ w <= adhesion * F_adh` row by row.

    w = (f_n, f_tx, f_ty, m_x, m_y) [N, N, N, N·m, N·m]. Every row has the form
    u·x − a (f_n + F_adh) ≤ 0 with x the shear or the pad moment, a ≥ 0, so the
    set grows with F_adh: whatever is admissible for one F_adh stays so for any
    larger one.
    """

    wrench: np.ndarray  # (R, 5)
    adhesion: np.ndarray  # (R,) coefficient a ≥ 0 of F_adh
    labels: tuple[str, ...]  # one per row: "adhesion", "friction k", "pad k" / "pad ±m_x" …

    def slack(self, w: np.ndarray, adhesion_N: float) -> np.ndarray:
        """adhesion·F_adh − wrench @ w per row (≥ 0: admissible); w may be (…, 5)."""
        return self.adhesion * adhesion_N - np.asarray(w) @ self.wrench.T


def polygon_normals(facets: int) -> np.ndarray:
    """(n, 2) unit facet normals u_k = (cos 2πk/n, sin 2πk/n) of the regular n-gon used for discs.

    The n-gon {x : u_k·x ≤ ρ cos(π/n) ∀k} is the one inscribed in the disc of radius ρ
    (its vertices, at angles (2k + 1)π/n, lie on the circle).
    """
    angles = 2.0 * np.pi * np.arange(facets) / facets
    return np.column_stack([np.cos(angles), np.sin(angles)])


def _disc_rows(columns: slice, radius: float, facets: int, label: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Rows u_k·x − ρ cos(π/n) f_n ≤ ρ cos(π/n) F_adh for the disc |x| ≤ ρ N (ρ = μ or R)."""
    apothem = radius * math.cos(math.pi / facets)
    rows = np.zeros((facets, N_WRENCH))
    rows[:, columns] = polygon_normals(facets)
    rows[:, F_N] = -apothem
    return rows, np.full(facets, apothem), [f"{label} {k}" for k in range(facets)]


def contact_rows(cfg: GripConfig) -> ContactRows:
    """The admissible set of one foot (module docstring) as linear rows in (w, F_adh).

    Rows: 1 adhesion row; n friction rows (inscribed n-gon of the cone, n = `polygon_facets`);
    then n pad rows for a circle (inscribed n-gon) or 4 exact rows for a rectangle. A point foot
    (size 0) keeps its rows: they force m = 0.
    """
    adhesion_row = np.zeros((1, N_WRENCH))
    adhesion_row[0, F_N] = -1.0  # −f_n ≤ F_adh
    friction, friction_a, friction_labels = _disc_rows(F_T, cfg.friction_mu, cfg.polygon_facets, "friction")
    if cfg.pad_shape == "circle":
        pad, pad_a, pad_labels = _disc_rows(M_PAD, cfg.radius_m, cfg.polygon_facets, "pad")
    else:
        half_x, half_y = cfg.half_sizes_m
        pad = np.zeros((4, N_WRENCH))
        pad[:, M_PAD] = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
        pad_a = np.array([half_y, half_y, half_x, half_x])  # |m_x| ≤ Y N (r_y), |m_y| ≤ X N (r_x)
        pad[:, F_N] = -pad_a
        pad_labels = ["pad +m_x", "pad -m_x", "pad +m_y", "pad -m_y"]
    return ContactRows(
        wrench=np.vstack([adhesion_row, friction, pad]),
        adhesion=np.concatenate([[1.0], friction_a, pad_a]),
        labels=("adhesion", *friction_labels, *pad_labels),
    )


def wrench_balance_rows(feet_m: np.ndarray) -> np.ndarray:
    """(6, 5 n): the wall's total wrench about O from the stacked per-foot wrenches of n feet.

    Row order (F_x, F_y, F_z, M_x, M_y, M_z), like a Pinocchio Force (linear, angular). A foot at
    p = (x, y, 0) with force f = (f_tx, f_ty, f_n) and pad moment (m_x, m_y, 0) contributes
    f and p × f + m = (y f_n + m_x, −x f_n + m_y, x f_ty − y f_tx). Equilibrium with the
    gravito-inertial wrench (F, M_O): `rows @ w + (F, M_O) = 0`.
    """
    feet_m = np.asarray(feet_m, dtype=float).reshape(-1, 2)
    rows = np.zeros((6, N_WRENCH * len(feet_m)))
    for i, (x, y) in enumerate(feet_m):
        c = N_WRENCH * i
        rows[0, c + 1] = rows[1, c + 2] = rows[2, c] = 1.0
        rows[3, c], rows[3, c + 3] = y, 1.0
        rows[4, c], rows[4, c + 4] = -x, 1.0
        rows[5, c + 1], rows[5, c + 2] = -y, x
    return rows


# --- the gravito-inertial wrench from Pinocchio ------------------------------------------------------


@dataclass(frozen=True)
class GravitoInertialWrench:
    """Per sample k: the robot's gravito-inertial wrench about the wall origin O, wall frame."""

    force_N: np.ndarray  # (K, 3) F = m g − ṗ
    moment_Nm: np.ndarray  # (K, 3) M_O = c × F − L̇_c
    feet_m: np.ndarray  # (K, 3, 3) foot positions from Pinocchio (z = 0 on the wall)


def gravito_inertial_wrench(robot: Robot, traj: Trajectory) -> GravitoInertialWrench:
    """(F, M_O) of every sample from Pinocchio's centroidal momentum rate on the URDF.

    `pin.computeCentroidalMomentumTimeVariation` gives ḣ_c = (ṗ, L̇_c), the rate of the robot's
    linear momentum and of its angular momentum about the centre of mass c, in world axes
    (Orin, Goswami & Lee 2013); then F = m g − ṗ and M_O = c × F − L̇_c. With every body at
    height h and z a principal axis of every body, M_O's in-plane part is h ẑ × F: the tests
    check both against a hand sum over the bodies.
    """
    model = robot.model
    data = model.createData()
    k_count = traj.t.size
    force = np.zeros((k_count, 3))
    moment = np.zeros((k_count, 3))
    feet = np.zeros((k_count, N_LEGS, 3))
    for k in range(k_count):
        rate = pin.computeCentroidalMomentumTimeVariation(model, data, traj.q[k], traj.v[k], traj.a[k])
        force[k] = data.mass[0] * model.gravity.linear - rate.linear
        moment[k] = np.cross(data.com[0], force[k]) - rate.angular
        pin.updateFramePlacements(model, data)  # the call above ran the forward kinematics
        feet[k] = [data.oMf[fid].translation for fid in robot.foot_frame_ids]
    off_wall = float(np.abs(feet[..., 2]).max())
    if off_wall > FEET_ON_WALL_TOL_M:
        raise ValueError(f"grip: the feet are {off_wall:.3g} m off the wall z = 0; the analysis needs them on it")
    return GravitoInertialWrench(force_N=force, moment_Nm=moment, feet_m=feet)


# --- the distribution of one sample --------------------------------------------------------------------


@dataclass(frozen=True)
class GripSample:
    """The distribution problem of one instant: stance feet, their planned shear and the wrench to hold."""

    feet_m: np.ndarray  # (n, 2) wall (x, y) of the stance feet
    shear_N: np.ndarray  # (n, 2) planned in-plane force of the wall on each stance foot
    force_N: np.ndarray  # (3,) gravito-inertial force F
    moment_Nm: np.ndarray  # (3,) gravito-inertial moment M_O about the wall origin


@dataclass(frozen=True)
class Distribution:
    """The least-adhesion distribution of one sample; NaN wrenches and inf adhesion when there is none."""

    adhesion_N: float  # least F_adh for which the sample has an admissible distribution (inf: none at all)
    wrench: np.ndarray  # (n, 5) per stance foot, (f_n, f_tx, f_ty, m_x, m_y)
    foot_adhesion_N: np.ndarray  # (n,) least F_adh that admits each foot's own wrench (≤ adhesion_N)


class GripSolveError(RuntimeError):
    """The LP solver failed for a reason other than infeasibility (a bug or a numerical breakdown)."""


@dataclass(frozen=True)
class _Lp:
    """A ≤/= LP over x with bounds, in scipy.optimize.linprog's form."""

    a_ub: np.ndarray
    b_ub: np.ndarray
    a_eq: np.ndarray
    b_eq: np.ndarray
    bounds: list[tuple[float | None, float | None]]


def _lexicographic(lp: _Lp, objectives: list[np.ndarray]) -> tuple[np.ndarray, list[float]] | None:
    """Minimise the objectives in turn, each stage keeping the earlier ones at their optima.

    Returns the last stage's solution and every stage's optimum, or None when the first stage is
    infeasible; any other failure raises GripSolveError (a failed solve is reported, never papered
    over). An LP because the rows and every objective are linear; HiGHS (scipy.optimize.linprog)
    because its simplex ends on a vertex, so the closed-form hand cases are met to rounding, where an
    interior-point or QP solver would leave residuals of its tolerance.
    """
    a_ub, b_ub = lp.a_ub, lp.b_ub
    x, optima = None, []
    for stage, cost in enumerate(objectives):
        result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=lp.a_eq, b_eq=lp.b_eq, bounds=lp.bounds, method="highs")
        if result.status == 2 and stage == 0:
            return None
        if result.status != 0:
            raise GripSolveError(f"grip LP, stage {stage + 1} of {len(objectives)}: {result.message}")
        x = result.x
        optima.append(float(cost @ x))
        a_ub = np.vstack([a_ub, cost])
        b_ub = np.append(b_ub, optima[-1] + LEXICOGRAPHIC_TOL * max(abs(optima[-1]), 1e-3))
    return x, optima


def least_adhesion(sample: GripSample, rows: ContactRows) -> Distribution:
    """The distribution that needs the least adhesion, by four lexicographic LPs.

    Variables: per stance foot i its wrench wᵢ, its own adhesion need tᵢ ≥ 0, its pull pᵢ ≥ max(0, −f_nᵢ)
    and bounds sᵢ ≥ (|m_xᵢ|, |m_yᵢ|); the common adhesion F ≥ 0. Constraints: `rows` with tᵢ in place
    of F_adh (rows.wrench wᵢ ≤ rows.adhesion tᵢ), tᵢ ≤ F, and the out-of-plane balance (rows F_z, M_x,
    M_y of `wrench_balance_rows`) with the gravito-inertial wrench. The shear f_t of each foot is fixed
    to the planned in-plane solution (bounds lb = ub): the joint torques of the plan were computed
    with those forces, and the in-plane balance holds by construction. The optimiser, whose shear
    forces are decision variables, uses the same rows with the shear free.

    1. minimise F: the least adhesion F* of this sample (inf when no F suffices);
    2. minimise Σ tᵢ: the feet that do not bind need as little as the binding one allows;
    3. minimise Σ pᵢ: no pull that the first two stages do not require;
    4. minimise Σ (|m_xᵢ| + |m_yᵢ|): no pad moment either (e.g. none exchanged between two pads),
       so each centre of pressure is as central as the earlier stages allow.

    The out-of-plane problem is statically indeterminate (two pads: 6 unknowns, 3 equations); the
    real split depends on the compliance of legs and pads. This is the most favourable one, so the
    least F_adh is a necessary condition for the gait to hold.
    """
    feet = np.asarray(sample.feet_m, dtype=float).reshape(-1, 2)
    n = len(feet)
    shear = np.asarray(sample.shear_N, dtype=float).reshape(n, 2)
    n_rows = len(rows.adhesion)
    n_w = N_WRENCH * n
    t_col, p_col, s_col, f_col = n_w, n_w + n, n_w + 2 * n, n_w + 4 * n  # x = [w…, t…, p…, (s_x, s_y)…, F]
    a_ub = np.zeros((n * (n_rows + 6), f_col + 1))
    for i in range(n):
        block = slice(i * n_rows, (i + 1) * n_rows)
        a_ub[block, N_WRENCH * i : N_WRENCH * (i + 1)] = rows.wrench
        a_ub[block, t_col + i] = -rows.adhesion
        r = n * n_rows + 6 * i
        a_ub[r, [t_col + i, f_col]] = 1.0, -1.0  # tᵢ ≤ F
        a_ub[r + 1, [N_WRENCH * i + F_N, p_col + i]] = -1.0, -1.0  # −f_nᵢ ≤ pᵢ
        for j, (axis, sign) in enumerate(((3, 1.0), (3, -1.0), (4, 1.0), (4, -1.0))):
            a_ub[r + 2 + j, [N_WRENCH * i + axis, s_col + 2 * i + (axis - 3)]] = sign, -1.0  # ±m ≤ s
    a_eq = np.zeros((len(OUT_OF_PLANE), f_col + 1))
    a_eq[:, :n_w] = wrench_balance_rows(feet)[list(OUT_OF_PLANE)]
    b_eq = -np.concatenate([sample.force_N, sample.moment_Nm])[list(OUT_OF_PLANE)]
    bounds: list[tuple[float | None, float | None]] = []
    for i in range(n):
        bounds += [(None, None), *[(s, s) for s in shear[i]], (None, None), (None, None)]
    bounds += [(0.0, None)] * (4 * n + 1)
    objectives = [np.zeros(f_col + 1) for _ in range(4)]
    for stage, cols in enumerate((slice(f_col, f_col + 1), slice(t_col, p_col), slice(p_col, s_col),
                                  slice(s_col, f_col))):
        objectives[stage][cols] = 1.0
    solved = _lexicographic(_Lp(a_ub, np.zeros(len(a_ub)), a_eq, b_eq, bounds), objectives)
    if solved is None:
        return Distribution(math.inf, np.full((n, N_WRENCH), np.nan), np.full(n, math.inf))
    x, optima = solved
    wrench = x[:n_w].reshape(n, N_WRENCH)
    return Distribution(optima[0], wrench, foot_adhesion_need(rows, wrench))


def foot_adhesion_need(rows: ContactRows, wrench: np.ndarray) -> np.ndarray:
    """(…,) least F_adh ≥ 0 that admits each foot wrench (…, 5): max over rows with a > 0 of (W w) / a.

    Rows with a = 0 (a point foot's m = 0) do not depend on F_adh and are not part of the need.
    """
    scaled = np.asarray(wrench) @ rows.wrench.T
    with_adhesion = rows.adhesion > 0
    return np.maximum(0.0, np.max(scaled[..., with_adhesion] / rows.adhesion[with_adhesion], axis=-1))


# --- per-foot figures of a distribution ----------------------------------------------------------------


def _ratio(required: np.ndarray, available: np.ndarray) -> np.ndarray:
    """required / available; 0 where nothing is required, inf where something is but none is available."""
    required = np.asarray(required, dtype=float)
    available = np.broadcast_to(np.asarray(available, dtype=float), required.shape)
    out = np.full(required.shape, np.nan)
    need = np.isfinite(required)
    out[need & (required <= 0)] = 0.0
    pos = need & (required > 0)
    out[pos & (available > 0)] = required[pos & (available > 0)] / available[pos & (available > 0)]
    out[pos & ~(available > 0)] = np.inf
    return out


def pad_load_N(wrench: np.ndarray, adhesion_N: float) -> np.ndarray:
    """N = f_n + F_adh: the pad's normal load (…,)."""
    return np.asarray(wrench)[..., F_N] + adhesion_N


def friction_utilisation(wrench: np.ndarray, cfg: GripConfig, adhesion_N: float) -> np.ndarray:
    """|f_t| / (μ N) against the exact (round) cone; ≤ 1 admissible."""
    wrench = np.asarray(wrench)
    return _ratio(np.linalg.norm(wrench[..., F_T], axis=-1), cfg.friction_mu * pad_load_N(wrench, adhesion_N))


def centre_of_pressure_m(wrench: np.ndarray, adhesion_N: float) -> np.ndarray:
    """(…, 2) CoP offset r from the pad centre: m = r × (N ẑ) gives r = (−m_y, m_x) / N."""
    wrench = np.asarray(wrench)
    load = pad_load_N(wrench, adhesion_N)[..., None]
    moment = np.stack([-wrench[..., 4], wrench[..., 3]], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = moment / load
    return np.where((moment == 0) & (load >= 0), 0.0, np.where(load > 0, r, np.nan))


def cop_margin_m(wrench: np.ndarray, cfg: GripConfig, adhesion_N: float) -> np.ndarray:
    """Distance of the CoP inside the pad's edge [m] (exact shape; negative outside; 0 for point feet)."""
    r = centre_of_pressure_m(wrench, adhesion_N)
    if cfg.pad_shape == "circle":
        return cfg.radius_m - np.linalg.norm(r, axis=-1)
    half_x, half_y = cfg.half_sizes_m
    return np.minimum(half_x - np.abs(r[..., 0]), half_y - np.abs(r[..., 1]))


def cop_utilisation(wrench: np.ndarray, cfg: GripConfig, adhesion_N: float) -> np.ndarray:
    """|r| / R (circle) or max(|r_x| / X, |r_y| / Y) (rectangle); ≤ 1 inside the pad."""
    r = np.abs(centre_of_pressure_m(wrench, adhesion_N))
    if cfg.pad_shape == "circle":
        return _ratio(np.linalg.norm(r, axis=-1), np.asarray(cfg.radius_m))
    half_x, half_y = cfg.half_sizes_m
    return np.fmax(_ratio(r[..., 0], np.asarray(half_x)), _ratio(r[..., 1], np.asarray(half_y)))


# --- one gait ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GripAnalysis:
    """The grip of one sampled gait. Per-foot arrays are (K, 3), NaN for a swinging foot and for
    samples with no admissible distribution; the wrench is the least-adhesion distribution."""

    config: GripConfig
    traj: Trajectory
    wrench: GravitoInertialWrench
    foot_wrench: np.ndarray  # (K, 3, 5) wall on foot: (f_n, f_tx, f_ty, m_x, m_y)
    least_adhesion_N: np.ndarray  # (K,) least F_adh of each sample; inf where none exists
    foot_adhesion_N: np.ndarray  # (K, 3) each stance foot's own least F_adh in that distribution
    point_feet_adhesion_N: np.ndarray  # (K,) least F_adh of the same sample on point feet (same μ)
    in_plane_residual: np.ndarray  # (K, 3): (F_x, F_y, M_z) of planned shear + gravito-inertial wrench

    @property
    def pull_N(self) -> np.ndarray:
        """(K, 3) required pull −f_n."""
        return -self.foot_wrench[..., F_N]

    @property
    def adhesion_utilisation(self) -> np.ndarray:
        """(K, 3) pull / F_adh (configured); 0 where the foot pushes."""
        return _ratio(self.pull_N, np.asarray(self.config.adhesion_N))

    @property
    def friction_utilisation(self) -> np.ndarray:
        return friction_utilisation(self.foot_wrench, self.config, self.config.adhesion_N)

    @property
    def cop_margin_m(self) -> np.ndarray:
        return cop_margin_m(self.foot_wrench, self.config, self.config.adhesion_N)

    @property
    def cop_utilisation(self) -> np.ndarray:
        return cop_utilisation(self.foot_wrench, self.config, self.config.adhesion_N)


def in_plane_residual(sample: GripSample) -> np.ndarray:
    """(F_x, F_y, M_z) of the planned shear plus the gravito-inertial wrench: zero when the in-plane
    solution balances the motion (the rows the grip LP leaves to it)."""
    planned = np.zeros((len(sample.feet_m), N_WRENCH))
    planned[:, F_T] = sample.shear_N
    total = wrench_balance_rows(sample.feet_m) @ planned.ravel() + np.concatenate([sample.force_N, sample.moment_Nm])
    return total[list(IN_PLANE)]


def _samples(traj: Trajectory, wrench: GravitoInertialWrench, contact_forces: np.ndarray):
    for k in range(traj.t.size):
        legs = np.flatnonzero(traj.stance[k])
        yield legs, GripSample(wrench.feet_m[k, legs, :2], contact_forces[k, legs], wrench.force_N[k],
                               wrench.moment_Nm[k])


def analyse_grip(robot: Robot, traj: Trajectory, contact_forces: np.ndarray, cfg: GripConfig) -> GripAnalysis:
    """Least-adhesion distribution of every sample, for the configured pad and for point feet.

    `contact_forces` (K, 3, 2) is the planned in-plane force of the wall on each foot
    (`TorqueAnalysis.contact_forces`: least Σ τ² for the baseline, the optimiser's λ for the optimum).
    """
    validate_grip(cfg)
    wrench = gravito_inertial_wrench(robot, traj)
    rows = contact_rows(cfg)
    point_rows = contact_rows(cfg.point_feet())
    k_count = traj.t.size
    foot_wrench = np.full((k_count, N_LEGS, N_WRENCH), np.nan)
    foot_need = np.full((k_count, N_LEGS), np.nan)
    least = np.zeros(k_count)
    point = np.zeros(k_count)
    residual = np.zeros((k_count, 3))
    for k, (legs, sample) in enumerate(_samples(traj, wrench, contact_forces)):
        dist = least_adhesion(sample, rows)
        least[k] = dist.adhesion_N
        foot_wrench[k, legs] = dist.wrench
        foot_need[k, legs] = dist.foot_adhesion_N
        point[k] = dist.adhesion_N if cfg.pad_size_m == 0.0 else least_adhesion(sample, point_rows).adhesion_N
        residual[k] = in_plane_residual(sample)
    return GripAnalysis(config=cfg, traj=traj, wrench=wrench, foot_wrench=foot_wrench, least_adhesion_N=least,
                        foot_adhesion_N=foot_need, point_feet_adhesion_N=point, in_plane_residual=residual)


# --- summary.json and report.md --------------------------------------------------------------------------------


def _json_float(x: float) -> float | None:
    """JSON has no inf or NaN: those become null (the text next to them says why)."""
    return float(x) if math.isfinite(x) else None


def _where(gait: Gait, traj: Trajectory, k: int) -> dict:
    phase = gait.phases[int(traj.phase[k])]
    return {"time_s": float(traj.t[k]), "phase": phase.index, "swing_leg": phase.swing_leg}


def _nan_extreme(values: np.ndarray, largest: bool = True) -> float:
    """nanmax / nanmin that returns NaN for an all-NaN array instead of warning."""
    values = np.asarray(values, dtype=float)
    if np.all(np.isnan(values)):
        return math.nan
    return float(np.nanmax(values) if largest else np.nanmin(values))


def _peak(values: np.ndarray) -> int:
    """Index of the largest value, inf counting as largest and NaN ignored."""
    finite = np.where(np.isnan(values), -np.inf, values)
    return int(np.argmax(finite))


def least_adhesion_by_phase(gait: Gait, traj: Trajectory, least: np.ndarray) -> dict[str, float | None]:
    """max over each phase's samples of the least F_adh [N] (null: no F_adh suffices), keyed by phase index."""
    return {str(p.index): _json_float(float(np.max(least[traj.phase == p.index]))) for p in gait.phases
            if np.any(traj.phase == p.index)}


def grip_summary(gait: Gait, grip: GripAnalysis) -> dict:
    """The `grip` entry of one gait in summary.json (SI units in the key names; null = infinite)."""
    cfg, traj = grip.config, grip.traj
    worst = _peak(grip.least_adhesion_N)
    least = float(grip.least_adhesion_N[worst])
    point_worst = _peak(grip.point_feet_adhesion_N)
    point_least = float(grip.point_feet_adhesion_N[point_worst])
    point_bad = ~np.isfinite(grip.point_feet_adhesion_N)
    per_foot = {}
    for i in range(N_LEGS):
        pull = grip.pull_N[:, i]
        peak_pull = _nan_extreme(pull)  # NaN: the foot never has a distribution (point feet, swing only)
        per_foot[str(i + 1)] = {
            "required_pull_N": _json_float(max(peak_pull, 0.0) if math.isfinite(peak_pull) else peak_pull),
            "peak_pull_at": _where(gait, traj, _peak(pull)) if peak_pull > 0 else None,
            "required_adhesion_N": _json_float(_nan_extreme(grip.foot_adhesion_N[:, i])),
            "adhesion_utilisation": _json_float(_nan_extreme(grip.adhesion_utilisation[:, i])),
            "friction_utilisation": _json_float(_nan_extreme(grip.friction_utilisation[:, i])),
            "cop_utilisation": _json_float(_nan_extreme(grip.cop_utilisation[:, i])),
            "min_cop_margin_m": _json_float(_nan_extreme(grip.cop_margin_m[:, i], largest=False)),
        }
    size = {"radius_m": cfg.radius_m} if cfg.pad_shape == "circle" else {"half_sizes_m": list(cfg.half_sizes_m)}
    pad = {"shape": cfg.pad_shape, **size, "description": cfg.describe_pad()}
    return {
        "pad": pad,
        "adhesion_N": cfg.adhesion_N,
        "friction_mu": cfg.friction_mu,
        "polygon_facets": cfg.polygon_facets,
        "shear": "planned",
        "feasible": bool(least <= cfg.adhesion_N),
        "least_adhesion_N": _json_float(least),
        "least_adhesion_at": _where(gait, traj, worst),
        "least_adhesion_by_phase_N": least_adhesion_by_phase(gait, traj, grip.least_adhesion_N),
        "grip_utilisation": _json_float(least / cfg.adhesion_N) if cfg.adhesion_N > 0 else None,
        "per_foot": per_foot,
        "point_feet": {
            "least_adhesion_N": _json_float(point_least),
            "least_adhesion_at": _where(gait, traj, point_worst),
            "infeasible_fraction": float(point_bad.mean()),
            "infeasible_phases": sorted({int(p) for p in traj.phase[point_bad]}),
            "statement": POINT_FEET_STATEMENT if point_bad.any() else "feasible for point feet",
        },
        "max_abs_out_of_plane_moment_Nm": float(np.abs(grip.wrench.moment_Nm[:, :2]).max()),
        "max_in_plane_residual": float(np.abs(grip.in_plane_residual).max()),
    }


def _fmt(value: float | None, unit_scale: float = 1.0, digits: int = 3) -> str:
    return "∞" if value is None else f"{value * unit_scale:.{digits}g}"


def _fmt_at(at: dict | None) -> str:
    if at is None:
        return "—"
    phase = f"swing {at['swing_leg']}" if at["swing_leg"] else "transfer"
    return f"t = {at['time_s']:.2f} s ({phase}, phase {at['phase']})"


def grip_markdown(grips: dict[str, dict]) -> str:
    """The report.md section: one column per gait, from `grip_summary` entries keyed by gait name."""
    names = list(grips)
    first = grips[names[0]]
    lines = ["## Grip on the wall", "",
             f"Foot model: {first['pad']['description']}, adhesion F_adh = {first['adhesion_N']:g} N, "
             f"μ = {first['friction_mu']:g} ({first['polygon_facets']}-facet inner polygons); shear forces from the "
             "planned in-plane solution. Forces in N; utilisations are required / available, max over the cycle.",
             "",
             "| quantity | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]

    def row(label: str, cell) -> None:
        lines.append(f"| {label} | " + " | ".join(cell(grips[n]) for n in names) + " |")

    row("least F_adh, this pad (N)", lambda g: _fmt(g["least_adhesion_N"]))
    row("  … where it peaks", lambda g: _fmt_at(g["least_adhesion_at"]))
    row("feasible with F_adh", lambda g: "yes" if g["feasible"] else "**no**")
    row("least F_adh, point feet (N)", lambda g: _fmt(g["point_feet"]["least_adhesion_N"]))
    row("point feet", lambda g: g["point_feet"]["statement"] + (
        f" ({100 * g['point_feet']['infeasible_fraction']:.0f} % of samples)"
        if g["point_feet"]["infeasible_fraction"] else ""))
    for foot in ("1", "2", "3"):
        row(f"foot {foot}: required pull (N)", lambda g, f=foot: _fmt(g["per_foot"][f]["required_pull_N"]))
        row(f"foot {foot}: … at", lambda g, f=foot: _fmt_at(g["per_foot"][f]["peak_pull_at"]))
        row(f"foot {foot}: adhesion / friction / CoP utilisation",
            lambda g, f=foot: " / ".join(_fmt(g["per_foot"][f][key], digits=2) for key in
                                        ("adhesion_utilisation", "friction_utilisation", "cop_utilisation")))
        row(f"foot {foot}: min CoP margin (mm)", lambda g, f=foot: _fmt(g["per_foot"][f]["min_cop_margin_m"], 1e3))
    row("max \\|M_x\\|, \\|M_y\\| about the wall (N·m)", lambda g: _fmt(g["max_abs_out_of_plane_moment_Nm"]))
    return "\n".join(lines) + "\n"
