"""Every sample at once (`least_adhesions`): the LPs of `lp.least_adhesion` in closed form on two and three feet.

With the planned shear the out-of-plane problem of two or three stance feet reduces to the least of a
convex piecewise-linear function of one variable (two feet: the normal-force couple f) or two (three
feet: the total pad moment m), minimised at a breakpoint or vertex, NumPy over all samples together
(docs/grip.md "Every sample at once"). The samples the reductions do not cover (free shear, feet in a
line, a minimiser that is not unique) go to the stacked LP (`lp.least_adhesions_lp`); the tests check
every route against the per-sample LPs stage by stage.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.grip.contact import F_N, F_T, M_PAD, N_WRENCH, ContactRows, foot_adhesion_need
from tripod_opt.analysis.grip.lp import (
    FEASIBILITY_TOL,
    LEXICOGRAPHIC_TOL,
    LP_STAGES,
    Distribution,
    GripSample,
    least_adhesions_lp,
    no_distribution,
)

LEVER_TOL_M = 1e-9  # a lever arm shorter than this is rounding (support lines horizontal to the IK's 1e-14 m)


# --- the rows by what they bound, and minima of piecewise-linear functions -----------------------------------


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


def _arrays(samples: list[GripSample], n_feet: int, groups: _RowGroups
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The samples on n stance feet as arrays: feet (K, n, 2), shear (K, n, 2), force (K, 3), moment (K, 3), and
    ℓ (K, n), each pad load's lower bound from its fixed shear, ℓᵢ = max(0, max_k u_k·f_ti / a_k)."""
    k_count = len(samples)
    feet = np.array([s.feet_m for s in samples], dtype=float).reshape(k_count, n_feet, 2)
    shear = np.array([s.shear_N for s in samples], dtype=float).reshape(k_count, n_feet, 2)
    force = np.array([s.force_N for s in samples], dtype=float).reshape(k_count, 3)
    moment = np.array([s.moment_Nm for s in samples], dtype=float).reshape(k_count, 3)
    ell = np.maximum(0.0, np.max(shear @ groups.friction_u.T / groups.friction_a, axis=2, initial=0.0))
    return feet, shear, force, moment, ell


def _foot_wrenches(normal_N: np.ndarray, shear_N: np.ndarray, theta: np.ndarray, moment_Nm: np.ndarray) -> np.ndarray:
    """(K, n, 5) per-foot wrenches from the normal forces (K, n), the fixed shear (K, n, 2) and each pad's share
    θᵢ (K, n) of the total pad moment (K, 2)."""
    wrench = np.zeros((*normal_N.shape, N_WRENCH))
    wrench[:, :, F_N] = normal_N
    wrench[:, :, F_T] = shear_N
    wrench[:, :, M_PAD] = theta[:, :, None] * moment_Nm[:, None, :]
    return wrench


# --- two stance feet -----------------------------------------------------------------------------------------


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

    The same tolerances as `lp._lexicographic`: each stage keeps the earlier optima to LEXICOGRAPHIC_TOL.
    `stages` < 4: the wrench is the one of stage 3 (or, for 1, f at stage 1's crossing).
    """
    groups = _row_groups(rows)
    k_count = len(samples)
    feet, shear, force, moment, ell = _arrays(samples, 2, groups)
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
    wrench = _foot_wrenches(normal, shear, theta, m_total)
    needs = foot_adhesion_need(rows, wrench)
    return [Distribution(float(adhesion[k]), wrench[k], needs[k]) if feasible[k]
            else no_distribution(2) for k in range(k_count)]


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


# --- three stance feet ---------------------------------------------------------------------------------------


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
    feet, shear, force, moment, ell = _arrays(samples, 3, groups)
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
    wrench = _foot_wrenches(normal, shear, theta, m)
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


# --- every sample: the closed forms where they hold, the stacked LP elsewhere --------------------------------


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
