"""The contact model of one foot: its wrench, the admissible set as linear rows, the wall's total wrench.

Conventions (wall frame W, see the package face)
------------------------------------------------
- Per stance foot, the wall's wrench on the foot is w = (f_n, f_tx, f_ty, m_x, m_y):
  f_n > 0 pushes the foot into the wall (the wall pushes back along +z);
  the pull is −f_n; f_t = (f_tx, f_ty) is the in-plane (shear) force, the
  same vector as `TorqueAnalysis.contact_forces`; m = (m_x, m_y) is the pad's
  moment about the foot point, about in-plane axes. The moment about z is not
  limited (the in-plane model's point feet carry none, and no pad model here
  limits it).
- Equilibrium: the robot is in equilibrium when the wall's wrench on the feet
  (`wrench_balance_rows`) plus the gravito-inertial wrench (F, M_O) (`wrench`) is zero.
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
`lp.least_adhesion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tripod_opt.config.hardware_sections import GripConfig

WRENCH_LABELS = ("f_n", "f_tx", "f_ty", "m_x", "m_y")  # per-foot wrench components, in this order
N_WRENCH = len(WRENCH_LABELS)
F_N, F_T, M_PAD = 0, slice(1, 3), slice(3, 5)  # where each part sits in a per-foot wrench
OUT_OF_PLANE = (2, 3, 4)  # rows F_z, M_x, M_y of `wrench_balance_rows` (the ones the grip decides)
IN_PLANE = (0, 1, 5)  # rows F_x, F_y, M_z: balanced by the in-plane solution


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


def foot_adhesion_need(rows: ContactRows, wrench: np.ndarray) -> np.ndarray:
    """(…,) least F_adh ≥ 0 that admits each foot wrench (…, 5): max over rows with a > 0 of (W w) / a.

    Rows with a = 0 (a point foot's m = 0) do not depend on F_adh and are not part of the need.
    """
    scaled = np.asarray(wrench) @ rows.wrench.T
    with_adhesion = rows.adhesion > 0
    return np.maximum(0.0, np.max(scaled[..., with_adhesion] / rows.adhesion[with_adhesion], axis=-1))
