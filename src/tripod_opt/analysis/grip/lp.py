"""The least-adhesion distribution of a sample by linear programmes: one sample (the reference) and many stacked.

A sample (`GripSample`) is one instant: the stance feet, their planned shear and the gravito-inertial
wrench to hold. Its answer (`Distribution`) is the distribution of that wrench over the feet that needs
the least adhesion, found by four lexicographic LPs (`least_adhesion`: adhesion, the feet's own needs,
the pulls, the pad moments). `least_adhesions_lp` solves the same LPs of many samples at once, stacked
block-diagonally; `closed_forms.least_adhesions` reaches the same optima without a solver where it can.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from tripod_opt.analysis.grip.contact import (
    F_N,
    IN_PLANE,
    N_WRENCH,
    OUT_OF_PLANE,
    ContactRows,
    foot_adhesion_need,
    wrench_balance_rows,
)

LEXICOGRAPHIC_TOL = 1e-12  # relative slack on an earlier LP stage's optimum: room for rounding, not for drift
FEASIBILITY_TOL = 1e-9  # N, N·m: equality imbalance of a phase-one vertex that still counts as holding
BATCH_SAMPLES = 50  # samples per stacked LP (`least_adhesions_lp`)
LP_STAGES = 4  # adhesion, feet's needs, pulls, pad moments (`least_adhesion`)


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


def no_distribution(n: int) -> Distribution:
    """The answer for a sample on n feet that no adhesion holds: inf adhesion and needs, NaN wrenches."""
    return Distribution(math.inf, np.full((n, N_WRENCH), np.nan), np.full(n, math.inf))


def _distribution(rows: ContactRows, n: int, x: np.ndarray | None, adhesion_N: float) -> Distribution:
    if x is None:
        return no_distribution(n)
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
