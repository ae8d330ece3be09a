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
the per-foot wrenches for a given F_adh, so the optimiser reuses exactly these
rows as its `grip` constraint family (ocp/constraints.py; there the in-plane
shear is a decision variable; here it is taken from the planned motion, see
`least_adhesion`).

`least_adhesion` solves one sample by lexicographic LPs: the reference.
`analyse_grip` solves every sample at once with the same optima
(`least_adhesions`: closed forms on two and three stance feet, stacked sparse
LPs otherwise; docs/grip.md "Every sample at once").
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.sparse as sp
from scipy.optimize import linprog

from tripod_opt.analysis.metrics import GaitAnalysis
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
FEASIBILITY_TOL = 1e-9  # N, N·m: equality imbalance of a phase-one vertex that still counts as holding
LEVER_TOL_M = 1e-9  # a lever arm shorter than this is rounding (support lines horizontal to the IK's 1e-14 m)
BATCH_SAMPLES = 50  # samples per stacked LP (`least_adhesions_lp`)
ABSURD_WRENCH = 1e12  # N, N·m, m: beyond any meaning here, and near where HiGHS reads a number as infinite
LP_STAGES = 4  # adhesion, feet's needs, pulls, pad moments (`least_adhesion`)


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
        moment[k] = _cross3(data.com[0], force[k]) - rate.angular
        pin.updateFramePlacements(model, data)  # the call above ran the forward kinematics
        feet[k] = [data.oMf[fid].translation for fid in robot.foot_frame_ids]
    off_wall = float(np.abs(feet[..., 2]).max()) if feet.size else 0.0
    if off_wall > FEET_ON_WALL_TOL_M:
        raise ValueError(f"grip: the feet are {off_wall:.3g} m off the wall z = 0; the analysis needs them on it")
    return GravitoInertialWrench(force_N=force, moment_Nm=moment, feet_m=feet)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors (np.cross costs ~20 µs a call, most of the loop above)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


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
    """A ≤/= LP over x with bounds, in scipy.optimize.linprog's form, and its lexicographic objectives."""

    a_ub: np.ndarray
    b_ub: np.ndarray
    a_eq: np.ndarray
    b_eq: np.ndarray
    bounds: list[tuple[float | None, float | None]]
    objectives: tuple[np.ndarray, ...]  # stage by stage (`least_adhesion`)


def _lexicographic(lp: _Lp, stages: int) -> tuple[np.ndarray, list[float]] | None:
    """Minimise the first `stages` objectives in turn, each stage keeping the earlier ones at their optima.

    Returns the last stage's solution and every stage's optimum, or None when the first stage is
    infeasible; any other failure raises GripSolveError (a failed solve is reported, never papered
    over). An LP because the rows and every objective are linear; HiGHS (scipy.optimize.linprog)
    because its simplex ends on a vertex, so the closed-form hand cases are met to rounding, where an
    interior-point or QP solver would leave residuals of its tolerance.
    """
    a_ub, b_ub = lp.a_ub, lp.b_ub
    x, optima = None, []
    for stage, cost in enumerate(lp.objectives[:stages]):
        result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=lp.a_eq, b_eq=lp.b_eq, bounds=lp.bounds, method="highs")
        if result.status == 2 and stage == 0:
            return None
        if result.status != 0:
            raise GripSolveError(f"grip LP, stage {stage + 1} of {stages}: {result.message}")
        x = result.x
        optima.append(float(cost @ x))
        a_ub = np.vstack([a_ub, cost])
        b_ub = np.append(b_ub, _keep(np.array([optima[-1]]))[0])
    return x, optima


def _keep(optima: np.ndarray) -> np.ndarray:
    """Upper bound that holds an earlier stage at its optimum: room for rounding, not for drift."""
    return optima + LEXICOGRAPHIC_TOL * np.maximum(np.abs(optima), 1e-3)


def _sample_lp(sample: GripSample, rows: ContactRows, free_shear: bool) -> _Lp:
    """The LP of one sample (`least_adhesion`); x = [w…, t…, p…, (s_x, s_y)…, F]."""
    feet = np.asarray(sample.feet_m, dtype=float).reshape(-1, 2)
    n = len(feet)
    shear = np.asarray(sample.shear_N, dtype=float).reshape(n, 2)
    n_rows = len(rows.adhesion)
    n_w = N_WRENCH * n
    t_col, p_col, s_col, f_col = n_w, n_w + n, n_w + 2 * n, n_w + 4 * n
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
    balanced = list(OUT_OF_PLANE + IN_PLANE) if free_shear else list(OUT_OF_PLANE)
    a_eq = np.zeros((len(balanced), f_col + 1))
    a_eq[:, :n_w] = wrench_balance_rows(feet)[balanced]
    b_eq = -np.concatenate([sample.force_N, sample.moment_Nm])[balanced]
    bounds: list[tuple[float | None, float | None]] = []
    for i in range(n):
        shear_bounds = [(None, None)] * 2 if free_shear else [(s, s) for s in shear[i]]
        bounds += [(None, None), *shear_bounds, (None, None), (None, None)]
    bounds += [(0.0, None)] * (4 * n + 1)
    objectives = [np.zeros(f_col + 1) for _ in range(4)]
    for stage, cols in enumerate((slice(f_col, f_col + 1), slice(t_col, p_col), slice(p_col, s_col),
                                  slice(s_col, f_col))):
        objectives[stage][cols] = 1.0
    return _Lp(a_ub, np.zeros(len(a_ub)), a_eq, b_eq, bounds, tuple(objectives))


def _distribution(rows: ContactRows, n: int, x: np.ndarray | None, adhesion_N: float) -> Distribution:
    if x is None:
        return Distribution(math.inf, np.full((n, N_WRENCH), np.nan), np.full(n, math.inf))
    wrench = x[: N_WRENCH * n].reshape(n, N_WRENCH)
    return Distribution(adhesion_N, wrench, foot_adhesion_need(rows, wrench))


def least_adhesion(sample: GripSample, rows: ContactRows, free_shear: bool = False,
                   stages: int = LP_STAGES) -> Distribution:
    """The distribution that needs the least adhesion, by four lexicographic LPs (one sample).

    Variables: per stance foot i its wrench wᵢ, its own adhesion need tᵢ ≥ 0, its pull pᵢ ≥ max(0, −f_nᵢ)
    and bounds sᵢ ≥ (|m_xᵢ|, |m_yᵢ|); the common adhesion F ≥ 0. Constraints: `rows` with tᵢ in place
    of F_adh (rows.wrench wᵢ ≤ rows.adhesion tᵢ), tᵢ ≤ F, and the out-of-plane balance (rows F_z, M_x,
    M_y of `wrench_balance_rows`) with the gravito-inertial wrench. The shear f_t of each foot is fixed
    to the planned in-plane solution (bounds lb = ub): the joint torques of the plan were computed
    with those forces, and the in-plane balance holds by construction. With `free_shear` the shear
    is a variable too, held by the in-plane balance rows (F_x, F_y, M_z) instead: the least adhesion
    of any split of the in-plane forces, what the optimiser's grip family can reach.

    1. minimise F: the least adhesion F* of this sample (inf when no F suffices);
    2. minimise Σ tᵢ: the feet that do not bind need as little as the binding one allows;
    3. minimise Σ pᵢ: no pull that the first two stages do not require;
    4. minimise Σ (|m_xᵢ| + |m_yᵢ|): no pad moment either (e.g. none exchanged between two pads),
       so each centre of pressure is as central as the earlier stages allow.

    `stages` < 4 stops early (only F* is then meaningful, the wrench is any least-adhesion one).
    The out-of-plane problem is statically indeterminate (two pads: 6 unknowns, 3 equations); the
    real split depends on the compliance of legs and pads. This is the most favourable one, so the
    least F_adh is a necessary condition for the gait to hold. `least_adhesions` solves the same LPs
    for many samples at once.
    """
    n = len(np.asarray(sample.feet_m).reshape(-1, 2))
    solved = _lexicographic(_sample_lp(sample, rows, free_shear), stages)
    if solved is None:
        return _distribution(rows, n, None, math.inf)
    x, optima = solved
    return _distribution(rows, n, x, optima[0])


def _bounds_array(bounds: list[tuple[float | None, float | None]]) -> np.ndarray:
    """(n, 2) float bounds, None as ∓inf."""
    lower = [-np.inf if lo is None else lo for lo, _ in bounds]
    upper = [np.inf if hi is None else hi for _, hi in bounds]
    return np.column_stack([lower, upper]).astype(float)


def _feasible(lps: list[_Lp]) -> np.ndarray:
    """(K,) bool: the sample's LP is feasible for some F (phase one of the simplex, samples stacked).

    Every equality row gets slacks e⁺, e⁻ ≥ 0 and Σ (e⁺ + e⁻) is minimised: zero exactly when the
    rows can hold, which for F unbounded above is the first stage's feasibility. A vertex solution
    leaves e = 0 to rounding where the rows hold; `FEASIBILITY_TOL` separates that from a real
    imbalance (at least mN, mN·m on these robots).
    """
    out = []
    for part in _chunks(lps):
        slacks = [np.hstack([np.eye(len(lp.b_eq)), -np.eye(len(lp.b_eq))]) for lp in part]
        phase_one = [_Lp(np.hstack([lp.a_ub, np.zeros((len(lp.b_ub), s.shape[1]))]), lp.b_ub,
                         np.hstack([lp.a_eq, s]), lp.b_eq, [*lp.bounds, *[(0.0, None)] * s.shape[1]],
                         (np.concatenate([np.zeros(lp.a_ub.shape[1]), np.ones(s.shape[1])]),))
                     for lp, s in zip(part, slacks)]
        stack = _Stack(phase_one)
        out.append(stack.optima(stack.solve(stack.cost(0), "feasibility"), 0) <= FEASIBILITY_TOL)
    return np.concatenate(out)


def _chunks(items: list) -> list[list]:
    return [items[i : i + BATCH_SAMPLES] for i in range(0, len(items), BATCH_SAMPLES)]


class _Stack:
    """Per-sample LPs stacked block-diagonally into one sparse LP (one HiGHS call per stage)."""

    def __init__(self, lps: list[_Lp]):
        self.lps = lps
        self.a_ub = sp.block_diag([sp.csr_matrix(lp.a_ub) for lp in lps], format="csr")  # csr: no stored zeros
        self.b_ub = np.concatenate([lp.b_ub for lp in lps])
        self.a_eq = sp.block_diag([sp.csr_matrix(lp.a_eq) for lp in lps], format="csr")
        self.b_eq = np.concatenate([lp.b_eq for lp in lps])
        self.bounds = _bounds_array([b for lp in lps for b in lp.bounds])
        self.owner = np.concatenate([np.full(lp.a_ub.shape[1], j) for j, lp in enumerate(lps)])
        self.starts = np.concatenate([[0], np.cumsum([lp.a_ub.shape[1] for lp in lps])])

    def cost(self, stage: int) -> np.ndarray:
        return np.concatenate([lp.objectives[stage] for lp in self.lps])

    def solve(self, cost: np.ndarray, what: str) -> np.ndarray:
        result = linprog(cost, A_ub=self.a_ub, b_ub=self.b_ub, A_eq=self.a_eq, b_eq=self.b_eq, bounds=self.bounds,
                         method="highs")
        if result.status != 0:
            raise GripSolveError(f"grip LP ({what}, {len(self.lps)} samples stacked): {result.message}")
        return result.x

    def optima(self, x: np.ndarray, stage: int) -> np.ndarray:
        """Each sample's own objective value at x."""
        return np.bincount(self.owner, weights=self.cost(stage) * x, minlength=len(self.lps))

    def keep(self, stage: int, optima: np.ndarray) -> None:
        """Add one row per sample holding its stage objective at its own optimum (`_lexicographic`)."""
        cost = self.cost(stage)
        rows = sp.csr_matrix((cost, (self.owner, np.arange(cost.size))), shape=(len(self.lps), cost.size))
        rows.eliminate_zeros()
        self.a_ub = sp.vstack([self.a_ub, rows], format="csr")
        self.b_ub = np.concatenate([self.b_ub, _keep(optima)])

    def sample(self, x: np.ndarray, j: int) -> np.ndarray:
        return x[self.starts[j] : self.starts[j + 1]]


def _always_feasible(rows: ContactRows) -> bool:
    """Every row loosens with F_adh (a > 0): then any sample on two or more distinct feet has a distribution
    for F large enough (the balance rows are solvable in (f_n, m) and, with the shear free, in f_t), so the
    phase-one LP can be skipped."""
    return bool(np.all(rows.adhesion > 0))


def least_adhesions_lp(samples: list[GripSample], rows: ContactRows, free_shear: bool = False,
                       stages: int = LP_STAGES) -> list[Distribution]:
    """`least_adhesion` of many samples, stacked: one sparse LP per stage and batch of samples.

    The samples share no variable, so the stacked LP (block-diagonal rows, the sum of the samples'
    objectives) is separable: its optimum is every sample's own optimum. Each stage then holds every
    sample at its own optimum (one row per sample, the tolerance of `_lexicographic`), so the stages
    are exactly those of the per-sample LPs; a test checks the two routes agree. Infeasible samples
    (no F at all, e.g. two point feet) would make the stack infeasible: a phase-one LP (`_feasible`)
    finds them first. Batches of `BATCH_SAMPLES`: the dual simplex's work per iteration grows with the
    stack, the call overhead shrinks with it; ~50 samples is the measured optimum.
    """
    sizes = [len(np.asarray(s.feet_m).reshape(-1, 2)) for s in samples]
    lps = [_sample_lp(s, rows, free_shear) for s in samples]
    feasible = np.ones(len(lps), bool) if _always_feasible(rows) or not lps else _feasible(lps)
    out = [_distribution(rows, n, None, math.inf) for n in sizes]
    keep = np.flatnonzero(feasible)
    for part in _chunks(list(keep)):
        stack = _Stack([lps[k] for k in part])
        first = x = None
        for stage in range(stages):
            x = stack.solve(stack.cost(stage), f"stage {stage + 1} of {stages}")
            optima = stack.optima(x, stage)
            first = optima if first is None else first
            stack.keep(stage, optima)
        for j, k in enumerate(part):
            out[k] = _distribution(rows, sizes[k], stack.sample(x, j), float(first[j]))
    return out


# --- two stance feet: the same LP in closed form ----------------------------------------------------------


@dataclass(frozen=True)
class _RowGroups:
    """`ContactRows` split by what they bound; every row reads u·x ≤ a N with N = f_n + F_adh."""

    friction_u: np.ndarray  # (nf, 2) on the shear
    friction_a: np.ndarray  # (nf,) > 0
    pad_u: np.ndarray  # (np, 2) on the pad moment
    pad_a: np.ndarray  # (np,) ≥ 0 (0: that direction of m is not allowed at all)


def _row_groups(rows: ContactRows) -> _RowGroups:
    w = rows.wrench
    if not np.allclose(w[:, F_N], -rows.adhesion, rtol=0, atol=1e-15):
        raise ValueError("grip: contact rows must read u·x ≤ a (f_n + F_adh) (see contact_rows)")
    on_shear = np.any(w[:, F_T] != 0, axis=1)
    on_pad = np.any(w[:, M_PAD] != 0, axis=1)
    if np.any(on_shear & on_pad) or np.any(on_shear & ~(rows.adhesion > 0)):
        raise ValueError("grip: a contact row mixes shear and pad moment, or bounds the shear without adhesion")
    return _RowGroups(w[on_shear][:, F_T], rows.adhesion[on_shear], w[on_pad][:, M_PAD], rows.adhesion[on_pad])


def _interval(c0: np.ndarray, c1: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """{f : c0 − f c1 ≤ rhs} for rows (K, r) (moment rows: c1 a lever arm [m]): its ends (K,) and whether
    it is empty.

    Rounding decides two things here, as a solver's tolerances would. A row with a lever arm below
    LEVER_TOL_M (a support line that is horizontal up to the IK's 1e-14 m) says nothing reliable
    about f: its end is taken with the row loosened by FEASIBILITY_TOL (far away unless the row is
    violated by more). Rows that pin f from both sides (a point foot: m(f) = 0) meet only up to
    rounding: when the ends cross, the set is the middle of all rows loosened by FEASIBILITY_TOL,
    if that is not empty. A row with c1 = 0 is empty when c0 > rhs + FEASIBILITY_TOL.
    """
    flat = c1 == 0.0
    weak = np.abs(c1) < LEVER_TOL_M
    with np.errstate(divide="ignore", invalid="ignore"):
        loose = (c0 - rhs - FEASIBILITY_TOL) / c1
        bound = np.where(weak, loose, (c0 - rhs) / c1)

    def ends(b):
        lo = np.max(np.where(~flat & (c1 > 0), b, -np.inf), axis=1, initial=-np.inf)
        hi = np.min(np.where(~flat & (c1 < 0), b, np.inf), axis=1, initial=np.inf)
        return lo, hi

    lo, hi = ends(bound)
    loose_lo, loose_hi = ends(loose)
    empty = np.any(flat & (c0 > rhs + FEASIBILITY_TOL), axis=1) | (loose_lo > loose_hi)
    crossed = lo > hi
    with np.errstate(invalid="ignore"):
        mid = 0.5 * (loose_lo + loose_hi)
    return np.where(crossed, mid, lo), np.where(crossed, mid, hi), empty


def _max_of_lines(alpha: np.ndarray, beta: np.ndarray, f: np.ndarray) -> np.ndarray:
    """max_j (α_j + β_j f) for lines (K, L) at points f (K, C): (K, C); NaN where f is NaN (no candidate)."""
    out = np.full(f.shape, -np.inf)
    with np.errstate(invalid="ignore"):  # 0 · ±inf at an unbounded interval's end: not a candidate
        for j in range(alpha.shape[1]):  # line by line: no (K, C, L) temporary
            np.fmax(out, alpha[:, j : j + 1] + beta[:, j : j + 1] * f, out=out)
    return np.where(np.isnan(f), np.nan, out)


def _crossings(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """(K, L(L−1)/2) abscissae where two lines α + β f meet (NaN for parallel ones)."""
    i, j = np.triu_indices(alpha.shape[1], 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (alpha[:, j] - alpha[:, i]) / (beta[:, i] - beta[:, j])
    return np.where(np.isfinite(f), f, np.nan)


def _argmin_on(values: np.ndarray, f: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest value among candidates f (K, C) inside [lo, hi], and where; inf when none is."""
    inside = np.isfinite(f) & (f >= lo[:, None]) & (f <= hi[:, None])
    values = np.where(inside, values, np.inf)
    k = np.argmin(values, axis=1)
    rows = np.arange(len(f))
    return values[rows, k], f[rows, k]


def _two_feet(samples: list[GripSample], rows: ContactRows, stages: int) -> list[Distribution]:
    """`least_adhesion` of samples on two stance feet, without an LP solver (fixed shear).

    Reduction (module conventions; docs/grip.md "The distribution"). Write the normal forces
    f_n1 = −e − f, f_n2 = −e + f with e = F_z / 2, so the force balance holds for every f; the pads'
    moments must then sum to m(f) = b − f v, b = (−M_x + e (y_1 + y_2), −M_y − e (x_1 + x_2)),
    v = (d_y, −d_x), d = p_2 − p_1 (balance rows M_x, M_y). Every pad row is u·m ≤ a N: the pad
    set is a cone, so two pads hold a total m exactly when γ(m) ≤ N_1 + N_2, with γ(m) = max_k u_k·m / a_k
    (and u_k·m ≤ 0 where a_k = 0), split as m_i = θ_i m. The fixed shear enters only as a lower bound
    on each pad load, N_i ≥ ℓ_i = max(0, max_k u_k·f_ti / a_k). With G = F − e (so N_{1,2} = G ∓ f):

    1. F* − e = min over f of max(ℓ_1 + f, ℓ_2 − f, max_k u_k·m(f) / (2 a_k), −e): the lower envelope
       of lines, minimised at a crossing of two of them;
    2. for f in the stage-1 set I (F = F*), the least Σ tᵢ over the split is
       T(f) = c_1 + c_2 + max(0, γ(m(f)) − τ_1 − τ_2), cᵢ = max(0, ℓᵢ − f_ni), τ_1 = max(ℓ_1, −e − f),
       τ_2 = max(ℓ_2, −e + f) (each foot's need is flat until its gauge share reaches τᵢ, then rises
       one for one). T is convex and piecewise linear: its minimum over I is at a breakpoint;
    3. among the f with T(f) = T* (an interval), the least Σ pᵢ = max(0, e + f) + max(0, e − f), even
       in f: the f nearest 0;
    4. the least Σ ‖mᵢ‖₁ is ‖m(f*)‖₁, reached by every split m_i = θ_i m that keeps T* (and by others):
       the LP leaves the split open. Here the pads share m in proportion to their loads, θ_1 = N_1 / ΣN,
       as far as stage 2 allows (clipped into its range of θ_1): centres of pressure as equal as they
       can be. The LP route returns whichever optimal vertex its simplex reaches.

    The same tolerances as `_lexicographic`: each stage keeps the earlier optima to LEXICOGRAPHIC_TOL.
    `stages` < 4: the wrench is the one of stage 3 (or, for 1, f at stage 1's crossing).
    """
    groups = _row_groups(rows)
    k_count = len(samples)
    feet = np.array([s.feet_m for s in samples], dtype=float).reshape(k_count, 2, 2)
    shear = np.array([s.shear_N for s in samples], dtype=float).reshape(k_count, 2, 2)
    force = np.array([s.force_N for s in samples], dtype=float).reshape(k_count, 3)
    moment = np.array([s.moment_Nm for s in samples], dtype=float).reshape(k_count, 3)
    ell = np.maximum(0.0, np.max(shear @ groups.friction_u.T / groups.friction_a, axis=2, initial=0.0))  # (K, 2)
    e = force[:, 2] / 2.0
    d = feet[:, 1] - feet[:, 0]
    # a support line horizontal or vertical up to the IK's rounding is exactly so: a lever arm of 1e-13 m
    # would tilt the flat optima of stages 2-3 by more than their tolerance, and pick their far end
    v = np.column_stack([d[:, 1], -d[:, 0]])
    v = np.where(np.abs(v) < LEVER_TOL_M, 0.0, v)
    b = np.column_stack([-moment[:, 0] + e * feet[:, :, 1].sum(axis=1), -moment[:, 1] - e * feet[:, :, 0].sum(axis=1)])
    ub, uv = b @ groups.pad_u.T, v @ groups.pad_u.T  # u_k·b, u_k·v: (K, np)
    held = groups.pad_a > 0  # pad directions that loosen with the load
    zero_lo, zero_hi, no_pad = _interval(ub[:, ~held], uv[:, ~held], np.zeros((k_count, int((~held).sum()))))
    a = groups.pad_a[held]
    gauge_alpha, gauge_beta = ub[:, held] / a, -uv[:, held] / a  # γ(m(f)) = max(0, max_k α_k + β_k f)
    one = np.ones((k_count, 1))
    alpha = np.hstack([ell[:, :1], ell[:, 1:], gauge_alpha / 2.0, -e[:, None]])
    beta = np.hstack([one, -one, gauge_beta / 2.0, 0.0 * one])
    candidates = np.hstack([_crossings(alpha, beta), zero_lo[:, None], zero_hi[:, None]])
    g_star, f1 = _argmin_on(_max_of_lines(alpha, beta, candidates), candidates, zero_lo, zero_hi)
    feasible = np.isfinite(g_star) & ~no_pad
    adhesion = np.where(feasible, g_star + e, np.inf)
    f = np.where(feasible, f1, 0.0)
    if stages >= 2:
        f = np.where(feasible, _two_feet_later_stages(ell, e, ub, uv, groups.pad_a, zero_lo, zero_hi,
                                                      np.where(feasible, adhesion, 0.0), stages), 0.0)
    g = adhesion - e
    load = np.column_stack([g - f, g + f])  # N_1, N_2 at F*
    m_total = b - f[:, None] * v
    gamma = np.maximum(0.0, np.max(m_total @ groups.pad_u[held].T / a, axis=1, initial=0.0))
    normal = np.column_stack([-e - f, -e + f])
    # stages < 4, pads in proportion to their loads: within every pad when the total is (stage 1's γ ≤ ΣN)
    theta = _pad_shares(gamma, normal, ell, load, stages >= 4)
    wrench = np.zeros((k_count, 2, N_WRENCH))
    wrench[:, :, F_N] = normal
    wrench[:, :, F_T] = shear
    wrench[:, :, M_PAD] = theta[:, :, None] * m_total[:, None, :]
    needs = foot_adhesion_need(rows, wrench)
    return [Distribution(float(adhesion[k]), wrench[k], needs[k]) if feasible[k]
            else _distribution(rows, 2, None, math.inf) for k in range(k_count)]


def _two_feet_later_stages(ell: np.ndarray, e: np.ndarray, ub: np.ndarray, uv: np.ndarray, pad_a: np.ndarray,
                           zero_lo: np.ndarray, zero_hi: np.ndarray, adhesion: np.ndarray, stages: int) -> np.ndarray:
    """Stages 2 and 3 of `_two_feet`: the f of the least Σ tᵢ, then of the least Σ pᵢ (one per sample).

    ell (K, 2) the pad loads' lower bounds, e (K,) F_z / 2, ub and uv (K, np) u_k·b and u_k·v of the pad rows
    with their a_k (np,), [zero_lo, zero_hi] the f allowed by the rows with a_k = 0, adhesion (K,) stage 1's F*.
    """
    k_count = len(e)
    g_cap = adhesion - e + LEXICOGRAPHIC_TOL * np.maximum(np.abs(adhesion), 1e-3)  # F ≤ F* kept as the LP keeps it
    # the stage-1 set I at F*: N_1 ≥ ℓ_1, N_2 ≥ ℓ_2, every pad row at ΣN = 2G
    rhs = 2.0 * pad_a * g_cap[:, None]
    pad_lo, pad_hi, _ = _interval(ub, uv, rhs)
    lo = np.maximum.reduce([ell[:, 1] - g_cap, pad_lo, zero_lo])
    hi = np.minimum.reduce([g_cap - ell[:, 0], pad_hi, zero_hi])
    mid = 0.5 * (lo + hi)
    lo, hi = np.where(lo > hi, mid, lo), np.where(lo > hi, mid, hi)  # a point, up to rounding
    held = pad_a > 0
    alpha, beta = ub[:, held] / pad_a[held], -uv[:, held] / pad_a[held]
    l1, l2 = ell[:, :1], ell[:, 1:]
    e1 = e[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        breaks = [lo[:, None], hi[:, None], -l1 - e1, l2 + e1, _crossings(alpha, beta), -alpha / beta,
                  (l1 + l2 - alpha) / beta, (l1 - e1 - alpha) / (beta - 1.0), (l2 - e1 - alpha) / (beta + 1.0),
                  (-2.0 * e1 - alpha) / beta]
    f = np.hstack(breaks)

    def total_need(f):  # T(f) of `_two_feet`, stage 2
        gamma = np.maximum(0.0, _max_of_lines(alpha, beta, f)) if alpha.shape[1] else np.zeros_like(f)
        tau = np.maximum(l1, -e1 - f) + np.maximum(l2, -e1 + f)
        return np.maximum(0.0, l1 + e1 + f) + np.maximum(0.0, l2 + e1 - f) + np.maximum(0.0, gamma - tau)

    with np.errstate(invalid="ignore"):  # ∞ − ∞ at an unbounded end: not a candidate
        need = total_need(f)
    t_star, f2 = _argmin_on(need, f, lo, hi)
    if stages < 3:
        return f2
    cap = t_star + LEXICOGRAPHIC_TOL * np.maximum(np.abs(t_star), 1e-3)
    on_optimum = (need <= cap[:, None]) & np.isfinite(f) & (f >= lo[:, None]) & (f <= hi[:, None])
    s_lo = np.min(np.where(on_optimum, f, np.inf), axis=1)
    s_hi = np.max(np.where(on_optimum, f, -np.inf), axis=1)
    return np.where(np.isfinite(s_lo), np.clip(0.0, s_lo, s_hi), f2) if k_count else f2


def _pad_shares(gamma: np.ndarray, normal_N: np.ndarray, ell: np.ndarray, load: np.ndarray,
                keep_needs: bool) -> np.ndarray:
    """(K, n) fractions θᵢ of the total pad moment m that pad i takes (Σ θᵢ = 1, split m_i = θᵢ m).

    Stage 4's choice where the LP leaves one (`_two_feet`): gauge shares aᵢ = θᵢ γ(m) as nearly in
    proportion to the loads Nᵢ as the stage-2 optimum allows, aᵢ = clip(κ Nᵢ, loᵢ, hiᵢ) with κ such that
    Σ aᵢ = γ(m). Foot i's need max(0, max(ℓᵢ, aᵢ) − f_ni) is flat until aᵢ reaches τᵢ = max(ℓᵢ, f_ni):
    with γ ≤ Σ τᵢ the shares stay below their τᵢ; otherwise they are at least τᵢ, at most Nᵢ (the CoP in
    the pad). With `keep_needs` False (fewer stages): plain proportion to the loads.
    """
    total = load.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        proportional = np.where(total > 0, load / total, 1.0 / load.shape[1])
    if not keep_needs:
        return proportional
    tau = np.maximum(ell, normal_N)
    excess = (gamma > tau.sum(axis=1))[:, None]
    lo, hi = np.where(excess, tau, 0.0), np.where(excess, load, tau)
    hi = np.maximum(lo, hi)  # equal up to rounding when crossed
    with np.errstate(divide="ignore", invalid="ignore"):
        kinks = np.where(load[:, None, :] > 0, np.stack([lo, hi], axis=1) / load[:, None, :], 0.0)
    kinks = np.sort(np.maximum(kinks.reshape(len(load), -1), 0.0), axis=1)  # (K, 2n) kinks of Σ clip(κ N)
    kinks = np.hstack([np.zeros((len(load), 1)), kinks])

    def filled(kappa):  # Σ clip(κ Nᵢ, loᵢ, hiᵢ) at kappa (K, C)
        return np.clip(kappa[:, :, None] * load[:, None, :], lo[:, None, :], hi[:, None, :]).sum(axis=2)

    at = filled(kinks)
    reached = at >= gamma[:, None] - 1e-15 * np.maximum(1.0, gamma[:, None])
    j = np.clip(np.argmax(reached, axis=1), 1, kinks.shape[1] - 1)
    rows = np.arange(len(load))
    k0, k1, s0, s1 = kinks[rows, j - 1], kinks[rows, j], at[rows, j - 1], at[rows, j]
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(s1 > s0, k0 + (gamma - s0) * (k1 - k0) / (s1 - s0), k1)
    kappa = np.where(at[:, -1] < gamma, kinks[:, -1], kappa)  # rounding above Σ hiᵢ
    shares = np.clip(kappa[:, None] * load, lo, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = shares / shares.sum(axis=1, keepdims=True)
    return np.where((gamma[:, None] > 0) & np.isfinite(theta), theta, proportional)


def _pins_zero(normals: np.ndarray) -> bool:
    """Rows u_k·m ≤ 0 leave only m = 0: their normals leave no angular gap of π or more."""
    if len(normals) == 0:
        return False
    angles = np.sort(np.arctan2(normals[:, 1], normals[:, 0]))
    gaps = np.diff(np.concatenate([angles, [angles[0] + 2 * np.pi]]))
    return bool(gaps.max() < np.pi - 1e-12)


def _three_feet(samples: list[GripSample], rows: ContactRows,
                stages: int) -> tuple[list[Distribution | None], np.ndarray]:
    """`least_adhesion` of samples on three stance feet (fixed shear) without an LP solver; and which it left.

    Write f_ni = −e + gᵢ, e = F_z / 3, Σ gᵢ = 0. The moment balance Σ f_ni pᵢ^⊥ + m = −M_xy
    (p^⊥ = (y, −x)) fixes (g_2, g_3) = V⁻¹ (b − m), V = [(p_2 − p_1)^⊥, (p_3 − p_1)^⊥], b = −M_xy + e Σ pᵢ^⊥:
    on three feet not in a line the total pad moment m fixes the normal forces. With G = F − e, stage 1
    is min over m ∈ R² of max(ℓᵢ − gᵢ(m), γ(m) / 3, −e) (the pads share m as in `_two_feet`): a convex
    piecewise-linear function, least at a vertex where three of its planes meet — all triples are tried.
    The minimisers are that vertex or, where a plane is flat along an edge (an axis-aligned pad facet
    and a foot plane, often), a segment of m: stages 2–4 then run along it (`_along_segment`), and the
    split is `_pad_shares`. Samples whose minimisers are a face, whose feet are in a line, or whose pad
    rows neither all loosen with the load nor are a point foot's, are returned as None for the LP.
    """
    groups = _row_groups(rows)
    k_count = len(samples)
    out: list[Distribution | None] = [None] * k_count
    held = groups.pad_a > 0
    point = not held.any() and _pins_zero(groups.pad_u)
    if k_count == 0 or not (held.all() or point):
        return out, np.ones(k_count, bool)
    feet = np.array([s.feet_m for s in samples], dtype=float).reshape(k_count, 3, 2)
    shear = np.array([s.shear_N for s in samples], dtype=float).reshape(k_count, 3, 2)
    force = np.array([s.force_N for s in samples], dtype=float).reshape(k_count, 3)
    moment = np.array([s.moment_Nm for s in samples], dtype=float).reshape(k_count, 3)
    ell = np.maximum(0.0, np.max(shear @ groups.friction_u.T / groups.friction_a, axis=2, initial=0.0))  # (K, 3)
    e = force[:, 2] / 3.0
    perp = np.stack([feet[..., 1], -feet[..., 0]], axis=-1)  # pᵢ^⊥
    b = -moment[:, :2] + e[:, None] * perp.sum(axis=1)
    v = np.stack([perp[:, 1] - perp[:, 0], perp[:, 2] - perp[:, 0]], axis=-1)  # (K, 2, 2), columns
    det = v[:, 0, 0] * v[:, 1, 1] - v[:, 0, 1] * v[:, 1, 0]
    in_line = np.abs(det) < LEVER_TOL_M * np.maximum(np.abs(v).max(axis=(1, 2)), LEVER_TOL_M)
    det = np.where(in_line, 1.0, det)
    inv = np.stack([np.stack([v[:, 1, 1], -v[:, 0, 1]], -1), np.stack([-v[:, 1, 0], v[:, 0, 0]], -1)], 1)
    inv = inv / det[:, None, None]
    g0_23 = np.einsum("kij,kj->ki", inv, b)  # g_{2,3} at m = 0
    g0 = np.column_stack([-g0_23.sum(axis=1), g0_23])  # (K, 3)
    g_m = np.concatenate([inv.sum(axis=1, keepdims=True), -inv], axis=1)  # (K, 3, 2): ∂gᵢ/∂m
    alpha = ell - g0  # foot planes G ≥ αᵢ + βᵢ·m
    beta = -g_m
    if point:
        m = np.zeros((k_count, 2))
        g_star = np.maximum(np.max(alpha, axis=1), -e)
        unique = np.ones(k_count, bool)
    else:
        pad_beta = np.broadcast_to(groups.pad_u / (3.0 * groups.pad_a[:, None]), (k_count, len(groups.pad_a), 2))
        alpha = np.hstack([alpha, np.zeros((k_count, len(groups.pad_a))), -e[:, None]])
        beta = np.concatenate([beta, pad_beta, np.zeros((k_count, 1, 2))], axis=1)
        end0, end1, g_star, unique = _lowest_vertex(alpha, beta, adhesion_scale=np.abs(e) + 1e-3)
        end0, end1 = np.nan_to_num(end0), np.nan_to_num(end1)
        m = end0
        if stages >= 2:
            normal0 = -e[:, None] + g0 + np.einsum("kij,kj->ki", g_m, end0)
            normal1 = np.einsum("kij,kj->ki", g_m, end1 - end0)
            s_star = _along_segment(ell, normal0, normal1, groups.pad_u, groups.pad_a, end0, end1 - end0)
            m = end0 + s_star[:, None] * (end1 - end0)
    g = g0 + np.einsum("kij,kj->ki", g_m, m)
    normal = -e[:, None] + g
    load = g_star[:, None] + g
    adhesion = g_star + e
    if point:
        theta = np.zeros((k_count, 3))
    else:
        gamma = np.maximum(0.0, np.max(m @ groups.pad_u.T / groups.pad_a, axis=1))
        theta = _pad_shares(gamma, normal, ell, load, stages >= 4)
    wrench = np.zeros((k_count, 3, N_WRENCH))
    wrench[:, :, F_N] = normal
    wrench[:, :, F_T] = shear
    wrench[:, :, M_PAD] = theta[:, :, None] * m[:, None, :]
    needs = foot_adhesion_need(rows, wrench)
    solved = unique & ~in_line & np.isfinite(adhesion)
    for k in np.flatnonzero(solved):
        out[k] = Distribution(float(adhesion[k]), wrench[k], needs[k])
    return out, ~solved


def _optimal_interval(values: np.ndarray, s: np.ndarray, lo: np.ndarray, hi: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a convex piecewise-linear function sampled at candidates s (K, C) that include its breakpoints
    and the ends [lo, hi]: its minimum and the ends of the set where it stays within LEXICOGRAPHIC_TOL of it
    (the next stage's domain, as `_lexicographic` keeps it)."""
    low, _ = _argmin_on(values, s, lo, hi)
    cap = low + LEXICOGRAPHIC_TOL * np.maximum(np.abs(low), 1e-3)
    inside = np.isfinite(s) & (s >= lo[:, None]) & (s <= hi[:, None]) & (values <= cap[:, None])
    return low, np.min(np.where(inside, s, np.inf), axis=1), np.max(np.where(inside, s, -np.inf), axis=1)


def _along_segment(ell: np.ndarray, normal0: np.ndarray, normal1: np.ndarray, pad_u: np.ndarray, pad_a: np.ndarray,
                   m0: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """Stages 2–4 of `_three_feet` when stage 1's minimisers are a segment m(s) = m0 + s m1, s ∈ [0, 1].

    Along it every quantity is affine in s: the normal forces f_n = normal0 + s normal1 and the pad gauges
    γ_k = (u_k·m(s)) / a_k. Stage 2 minimises T(s) = Σ cᵢ + max(0, γ − Σ τᵢ) (`_two_feet`), stage 3
    Σ max(0, −f_ni), stage 4 ‖m(s)‖₁, each a convex piecewise-linear function of s minimised over the
    previous stage's optimal interval at its breakpoints. Returns s (K,); where stage 4 still leaves an
    interval, its middle.
    """
    k_count = len(ell)
    zero, one = np.zeros(k_count), np.ones(k_count)
    q0, q1 = m0 @ pad_u.T / pad_a, m1 @ pad_u.T / pad_a  # γ_k(s) = q0 + q1 s
    with np.errstate(divide="ignore", invalid="ignore"):
        kinks_f = (ell - normal0) / normal1  # f_ni = ℓᵢ: where cᵢ and τᵢ bend
        kinks_pull = -normal0 / normal1
        kinks_gauge = np.hstack([_crossings(q0, q1), -q0 / q1])
        tau_pieces = []  # Σ τᵢ is a sum of one piece per foot: ℓᵢ (flat) or f_ni (affine)
        for choice in itertools.product((0, 1), repeat=ell.shape[1]):
            c = np.array(choice, bool)
            tau_pieces.append((np.where(c, normal0, ell).sum(axis=1), np.where(c, normal1, 0.0).sum(axis=1)))
        kinks_excess = np.hstack([(t0[:, None] - q0) / (q1 - t1[:, None]) for t0, t1 in tau_pieces])
    s = np.hstack([zero[:, None], one[:, None], kinks_f, kinks_gauge, kinks_excess])
    s = np.where(np.isfinite(s), s, np.nan)

    def at(s):  # the normal forces and gauge at candidates s: (K, C, n), (K, C)
        f_n = normal0[:, None, :] + s[:, :, None] * normal1[:, None, :]
        gauge = np.maximum(0.0, np.max(q0[:, None, :] + s[:, :, None] * q1[:, None, :], axis=2))
        return f_n, gauge

    with np.errstate(invalid="ignore"):
        f_n, gauge = at(s)
        need = (np.maximum(0.0, ell[:, None, :] - f_n).sum(axis=2)
                + np.maximum(0.0, gauge - np.maximum(ell[:, None, :], f_n).sum(axis=2)))
    _, lo, hi = _optimal_interval(need, s, zero, one)
    s = np.hstack([lo[:, None], hi[:, None], kinks_pull])
    with np.errstate(invalid="ignore"):
        pulls = np.maximum(0.0, -(normal0[:, None, :] + s[:, :, None] * normal1[:, None, :])).sum(axis=2)
    _, lo, hi = _optimal_interval(pulls, s, lo, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.hstack([lo[:, None], hi[:, None], -m0 / m1])
        moments = np.abs(m0[:, None, :] + s[:, :, None] * m1[:, None, :]).sum(axis=2)
    _, lo, hi = _optimal_interval(moments, s, lo, hi)
    return np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)


def _lowest_vertex(alpha: np.ndarray, beta: np.ndarray, adhesion_scale: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Minimise max_j (α_j + β_j·m) over m ∈ R² (planes (K, L), (K, L, 2)) by trying every vertex.

    Returns the ends (K, 2) of the minimisers' segment (equal where the minimiser is unique), the
    minimum (K,), and whether the minimisers are a point or a segment: every vertex within the stages'
    tolerance of the minimum lies on that segment to FEASIBILITY_TOL (else a face: left to the LP).
    """
    k_count, n_planes = alpha.shape
    i, j, k = (np.array(c) for c in zip(*itertools.combinations(range(n_planes), 3)))
    r1, r2 = beta[:, i] - beta[:, j], beta[:, i] - beta[:, k]  # (K, T, 2)
    c1, c2 = alpha[:, j] - alpha[:, i], alpha[:, k] - alpha[:, i]
    det = r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        mx = (c1 * r2[..., 1] - c2 * r1[..., 1]) / det
        my = (r1[..., 0] * c2 - r2[..., 0] * c1) / det
    ok = np.abs(det) > 1e-14 * np.maximum(1.0, np.abs(r1).max(axis=-1) * np.abs(r2).max(axis=-1))
    mx, my = np.where(ok, mx, np.nan), np.where(ok, my, np.nan)
    value = np.full(mx.shape, -np.inf)
    with np.errstate(invalid="ignore"):
        for p in range(n_planes):
            np.fmax(value, alpha[:, p : p + 1] + beta[:, p : p + 1, 0] * mx + beta[:, p : p + 1, 1] * my, out=value)
    value = np.where(ok, value, np.inf)
    best = np.argmin(value, axis=1)
    rows = np.arange(k_count)
    low = value[rows, best]
    near = value <= (low + LEXICOGRAPHIC_TOL * np.maximum(np.abs(low), adhesion_scale))[:, None]
    # the minimisers' hull: a point or, where a plane of the envelope is flat along it, a segment
    mx, my = np.where(near, mx, np.nan), np.where(near, my, np.nan)
    first = np.column_stack([mx[rows, best], my[rows, best]])

    def farthest(p):
        k = np.nanargmax(np.where(near, np.hypot(mx - p[:, :1], my - p[:, 1:]), -1.0), axis=1)
        return np.column_stack([mx[rows, k], my[rows, k]])

    end0 = farthest(first)
    end1 = farthest(end0)
    along = end1 - end0
    length = np.hypot(along[:, 0], along[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.abs(along[:, :1] * (my - end0[:, 1:]) - along[:, 1:] * (mx - end0[:, :1])) / length[:, None]
    off = np.where(length[:, None] > FEASIBILITY_TOL, off, 0.0)
    in_line = np.nanmax(np.where(near, off, 0.0), axis=1) <= FEASIBILITY_TOL
    point = length <= FEASIBILITY_TOL
    end1 = np.where(point[:, None], end0, end1)
    return end0, end1, low, np.isfinite(low) & in_line


def least_adhesions(samples: list[GripSample], rows: ContactRows, free_shear: bool = False,
                    stages: int = LP_STAGES) -> list[Distribution]:
    """`least_adhesion` of every sample, fast: with the planned shear, two stance feet in closed form
    (`_two_feet`) and three where the optimum is a vertex (`_three_feet`); everything else (free shear,
    feet in a line, a minimiser that is not unique) by the stacked LP (`least_adhesions_lp`). The tests
    check every route against the per-sample LPs."""
    out: list[Distribution | None] = [None] * len(samples)
    size = [len(np.asarray(s.feet_m).reshape(-1, 2)) for s in samples]
    if not free_shear:
        two = [k for k in range(len(samples)) if size[k] == 2]
        for k, dist in zip(two, _two_feet([samples[k] for k in two], rows, stages) if two else []):
            out[k] = dist
        three = [k for k in range(len(samples)) if size[k] == 3]
        for k, dist in zip(three, _three_feet([samples[k] for k in three], rows, stages)[0]):
            out[k] = dist
    rest = [k for k in range(len(samples)) if out[k] is None]
    for k, dist in zip(rest, least_adhesions_lp([samples[k] for k in rest], rows, free_shear, stages) if rest else []):
        out[k] = dist
    return out  # type: ignore[return-value]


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


def _in_plane_residuals(wrench: GravitoInertialWrench, contact_forces: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """`in_plane_residual` of every sample at once (K, 3): F_xy + Σ λ and M_z + Σ p × λ over the stance feet."""
    lam = np.where(stance[..., None], contact_forces, 0.0)
    feet = wrench.feet_m[..., :2]
    moment = np.sum(feet[..., 0] * lam[..., 1] - feet[..., 1] * lam[..., 0], axis=1)
    return np.column_stack([wrench.force_N[:, :2] + lam.sum(axis=1), wrench.moment_Nm[:, 2] + moment])


def _samples(traj: Trajectory, wrench: GravitoInertialWrench, contact_forces: np.ndarray):
    stance = traj.stance
    for k in range(traj.t.size):
        legs = np.flatnonzero(stance[k])
        yield legs, GripSample(wrench.feet_m[k, legs, :2], contact_forces[k, legs], wrench.force_N[k],
                               wrench.moment_Nm[k])


def analyse_grip(robot: Robot, traj: Trajectory, contact_forces: np.ndarray, cfg: GripConfig) -> GripAnalysis:
    """Least-adhesion distribution of every sample, for the configured pad and for point feet.

    `contact_forces` (K, 3, 2) is the planned in-plane force of the wall on each foot
    (`TorqueAnalysis.contact_forces`: least Σ τ² for the baseline and for a resampled optimum).
    All samples at once (`least_adhesions`); point feet need only the least adhesion (stage 1).
    """
    validate_grip(cfg)
    wrench = gravito_inertial_wrench(robot, traj)
    stance, samples = zip(*_samples(traj, wrench, contact_forces)) if traj.t.size else ((), ())
    samples = list(samples)
    pads = least_adhesions(samples, contact_rows(cfg))
    points = pads if cfg.pad_size_m == 0.0 else least_adhesions(samples, contact_rows(cfg.point_feet()), stages=1)
    k_count = traj.t.size
    foot_wrench = np.full((k_count, N_LEGS, N_WRENCH), np.nan)
    foot_need = np.full((k_count, N_LEGS), np.nan)
    for k, (legs, dist) in enumerate(zip(stance, pads)):
        foot_wrench[k, legs] = dist.wrench
        foot_need[k, legs] = dist.foot_adhesion_N
    residual = _in_plane_residuals(wrench, contact_forces, traj.stance)
    return GripAnalysis(config=cfg, traj=traj, wrench=wrench, foot_wrench=foot_wrench,
                        least_adhesion_N=np.array([d.adhesion_N for d in pads], dtype=float),
                        foot_adhesion_N=foot_need,
                        point_feet_adhesion_N=np.array([d.adhesion_N for d in points], dtype=float),
                        in_plane_residual=residual)


def least_adhesion_to_hold(robot: Robot, traj: Trajectory, contact_forces: np.ndarray, cfg: GripConfig) -> np.ndarray:
    """(K,) the least adhesion with which the feet can hold each sample: with any shear that balances the
    in-plane wrench (free shear), the necessary condition the OCP's grip family imposes.

    With the given shear first (`contact_forces`, closed form); only where that needs more than
    cfg.adhesion_N, again with the shear free (stacked LP). A value ≤ F_adh there is therefore an upper
    bound of the free-shear least adhesion, exact wherever it exceeds F_adh.
    """
    validate_grip(cfg)
    wrench = gravito_inertial_wrench(robot, traj)
    samples = [s for _, s in _samples(traj, wrench, contact_forces)]
    # a motion the verification is asked about may be anything (an IK out of reach gives NaN, a whipped
    # leg 1e43 N): NaN there, which the verification counts as violated
    usable = [k for k, s in enumerate(samples)
              if all(np.all(np.abs(x) < ABSURD_WRENCH) for x in (s.feet_m, s.shear_N, s.force_N, s.moment_Nm))]
    rows = contact_rows(cfg)
    least = np.full(len(samples), np.nan)
    least[usable] = [d.adhesion_N for d in least_adhesions([samples[k] for k in usable], rows, stages=1)]
    short = np.flatnonzero(least > cfg.adhesion_N)
    if short.size:
        free = least_adhesions([samples[k] for k in short], rows, free_shear=True, stages=1)
        least[short] = np.minimum(least[short], [d.adhesion_N for d in free])
    return least


def grip_entry(robot: Robot, gait: Gait, analysis: GaitAnalysis, cfg: GripConfig) -> tuple[GripAnalysis, dict]:
    """The grip of one analysed gait and its `grip` entry in summary.json (what a run reports per gait).

    The shear is the gait's own in-plane solution, `analysis.torques.contact_forces`, the forces its
    torques were computed with.
    """
    grip = analyse_grip(robot, analysis.traj, analysis.torques.contact_forces, cfg)
    return grip, grip_summary(gait, grip)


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
