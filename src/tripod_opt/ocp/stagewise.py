"""The gait NLP re-ordered stage by stage, for fatrop (`ocp.route = "fatrop"`).

fatrop (Vanroye et al., 2023) solves NLPs whose variables and rows come stage by stage,

    w = (x_0, u_0, x_1, u_1, …, x_K),  rows of stage k: x_{k+1} − F_k(x_k, u_k) = 0, then
    path rows of (x_k, u_k) only,

with a Lagrangian Hessian that is block diagonal by stage; its Riccati recursion then costs O(K) instead of a
general sparse factorisation. `GaitOcp` groups its variables by channel (the trunk over the whole cycle, one
swing channel per phase, the forces per point), its point rows read the next node's acceleration, and the
periodic rows tie the last stage to the first, so its NLP has no such structure as it stands.

`StagewiseNlp` builds the same optimisation problem in that form, without changing any row:

- a stage is an interval of the trunk's grid (every phase's nodes), and a final stage K;
- every constraint point, with its rows (and the terms of the objective it carries), belongs to the interval
  that holds it; a row of x alone (collocation continuity) to the earliest stage that still uses all of its
  variables; a row that reads points of several stages (the periodic rows read the first and the last point)
  to the final stage, its reads of the trunk's pose and rate there replaced by the point vectors z = B x + b
  they equal (the assembly passes them through unchanged, which is checked);
- each original variable v lives as a control in the first stage s that uses it (its *home*: it keeps its
  bounds and initial guess there) and, when a later stage uses it too, as a state carried unchanged up to its
  last use by the gap-closing rows x_{s+1}[v] − (copy of v in stage s) = 0: the start state of the periodic
  rows and the epigraph variable of the peak |τ| term are such carried constants;
- a collocation continuity row q_{k+1} − F(q_k, v_k, a_k, …) = 0 (coefficient exactly 1 on q_{k+1}, which
  nothing reads before stage k + 1) is itself the gap-closing row of q_{k+1}: q_{k+1} is then a state of stage
  k + 1 only, not also a control of stage k;
- each row of stage s is the original row with every variable read from its copy in stage s.

At a point where the copies agree (every feasible point) the rows and the objective are the original ones, so
the problems have the same optima. The derivatives come from the same `LiftedNlp` machinery as IPOPT's lifted
route (the rows are rebuilt as SX expressions of the stage-wise vector; the point assembly, Pinocchio and the
C++ library are shared), so the Hessian is exact; fatrop needs the gradient of the Lagrangian beside it and a
full symmetric Hessian (IPOPT takes the upper triangle).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tripod_opt.ocp.lifted import N_T, N_U, N_Z, Lift, LiftedNlp, NlpCallback
from tripod_opt.ocp.result import OcpResult

# The barrier parameter's path decides which local optimum fatrop reaches from the baseline and how fast. With
# mu_init 1e-3 and mu_superlinear_decrease_power 1.2 it reached IPOPT's (every limit row) at N = 3, 10 and 20 in
# 29, 44 and 50 iterations (with fatrop's default power 1.5: 65, 52 and 85); mu_init 1e-1, or 1e-2 at N = 20, or
# the power 1.3 at N = 20, land in other optima. With the screened rows (the default) N = 10 takes 37. tolerance:
# IPOPT's tol.
FATROP_DEFAULTS = {"mu_init": 1e-3, "mu_superlinear_decrease_power": 1.2, "tolerance": 1e-8, "max_iter": 1000,
                   "print_level": 0}
# From an optimum of a neighbouring grid (`ocp.start = "coarse"`, `GaitOcp.near_optimum`): with the default 1e-3,
# and with 1e-5 or 1e-6, fatrop stopped unsolved from the coarse optimum at N = 6 (from 3) and N = 20 (from 10),
# and the run fell back to the baseline; with 1e-4 it solved N = 6, 20 and 40 in 37, 33 and 37 iterations,
# against 38, 49 and 70 from the baseline (docs/optimisation.md "Coarse-to-fine start").
NEAR_OPTIMUM_FATROP = {"mu_init": 1e-4}


@dataclass(frozen=True)
class StageLayout:
    """Where everything of the original NLP is in the stage-wise one (K + 1 stages)."""

    nx: tuple[int, ...]  # states per stage
    nu: tuple[int, ...]  # controls per stage
    ng: tuple[int, ...]  # path rows per stage
    home: np.ndarray  # (n_x,) index in w of each original variable's home copy (bounds, initial guess)
    copies: np.ndarray  # (n_x, K + 1) index in w of the copy of v in stage s, −1 where there is none
    row_index: np.ndarray  # (n_g,) index in the stage-wise rows of each original row
    row_stage: np.ndarray  # (n_g,) stage of each original row
    point_stage: np.ndarray  # (M,) stage of each constraint point
    closing: np.ndarray  # (n_g,) bool: the row is the gap-closing row of the variable it defines (continuity)

    @property
    def n_stages(self) -> int:
        return len(self.nx)

    @property
    def n_w(self) -> int:
        return int(sum(self.nx) + sum(self.nu))


def _stage_offsets(nx, nu) -> np.ndarray:
    return np.cumsum([0, *[a + b for a, b in zip(nx, nu)]])


def point_stages(ocp) -> np.ndarray:
    """The interval of the trunk's grid holding each constraint point; a phase's end point belongs to its last
    interval (it is evaluated there), a node inside a phase to the interval it starts."""
    nodes = ocp.transcription.trunk_grid(ocp.gait).node_times
    n, per = ocp.transcription.nodes_per_phase, ocp.transcription.points_per_interval
    stage = np.zeros(ocp.grid.size, dtype=np.int64)
    for phase in ocp.gait.phases:
        cols = ocp.grid.cols(phase.index)
        first = int(np.argmin(np.abs(nodes - phase.start_s)))
        stage[cols] = first + np.minimum(np.arange(cols.size) // per, n - 1)
    return np.clip(stage, 0, nodes.size - 2)


def _pass_through(lift: Lift) -> dict[str, list[tuple[int, int]]]:
    """Per point-assembly function, the pairs (i, j) with u_i = z_j exactly (the trunk's pose, rate and
    acceleration, the swing joints, the stance forces)."""
    z, feet = ca.SX.sym("z", N_Z), ca.SX.sym("feet", 6)
    pairs = {}
    for _, _, fn, _ in lift.phases:
        if fn.name() in pairs:
            continue
        u = fn(z, feet)
        pairs[fn.name()] = [(i, j) for i in range(N_U) for j in range(N_Z) if ca.is_equal(u[i], z[j])]
    return pairs


def _rows_of(sp: ca.Sparsity) -> list[np.ndarray]:
    """Per row of a sparsity, its columns."""
    rows, cols = (np.asarray(a, dtype=np.int64) for a in sp.get_triplet())
    order = np.argsort(rows, kind="stable")
    splits = np.searchsorted(rows[order], np.arange(1, sp.size1()))
    return np.split(cols[order], splits)


class StagewiseNlp:
    """The stage-wise form of a lifted-route `GaitOcp`'s NLP (module docstring) and its fatrop solver."""

    def __init__(self, ocp):
        if ocp.lift is None or ocp.nlp is None:
            raise ValueError("stagewise: the NLP must be built on the lifted route (SX rows of x, U, T, p)")
        self.ocp = ocp
        lift, x, g = ocp.lift, ocp.x, ocp.g
        n_g = int(g.numel())
        k_last = ocp.transcription.trunk_grid(ocp.gait).node_times.size - 1  # the final stage K
        self.point_stage = point_stages(ocp)
        uv, tv = ca.vec(lift.u), ca.vec(lift.tau)
        # rows reading points of different stages (the periodic rows) go to the final stage
        lo, hi, first_point = self._point_stages_of_rows(g, uv, tv, n_g)
        spread = np.flatnonzero(lo != hi)
        g = self._pass_through_reads(g, lift, spread)
        jx = _rows_of(ca.jacobian_sparsity(g, x))
        row_stage = np.where(first_point >= 0, lo, -1)
        row_stage[spread] = k_last
        x_only = np.flatnonzero(row_stage < 0)
        point_uses, uses = self._uses(lift, x, jx, row_stage)
        defined = self._definitions(g, x, jx, row_stage, x_only, point_uses, k_last)
        self.layout = self._layout(uses, row_stage, k_last, defined)
        self._build(g, x, lift)

    @staticmethod
    def _pass_through_reads(g: ca.SX, lift: Lift, spread: np.ndarray) -> ca.SX:
        """g with the rows `spread` reading z = B x + b where they read a pass-through entry of U (u_i = z_j), so
        that they read x, not the points of several stages."""
        if not spread.size:
            return g
        rows = ca.vertsplit(g)
        pairs = _pass_through(lift)
        old, new = [], []
        for start, count, fn, _ in lift.phases:
            points = np.arange(start, start + count)
            u_i, z_j = (np.array(a, dtype=np.int64) for a in zip(*pairs[fn.name()]))
            old.append((points[:, None] * N_U + u_i[None, :]).ravel())  # vec(U) and vec(z) are point-major
            new.append((points[:, None] * N_Z + z_j[None, :]).ravel())
        uv, tv = ca.vec(lift.u), ca.vec(lift.tau)
        replaced = ca.vertsplit(ca.substitute(ca.vertcat(*[rows[r] for r in spread]), uv[np.concatenate(old).tolist()],
                                              ca.vec(lift.zexpr)[np.concatenate(new).tolist()]))
        for r, expr in zip(spread, replaced):
            if ca.depends_on(expr, ca.vertcat(uv, tv)):
                raise ValueError(f"stagewise: row {r} reads points of several stages beyond their pass-through "
                                 "entries; it has no stage")
            rows[r] = expr
        return ca.vertcat(*rows)

    def _uses(self, lift: Lift, x: ca.SX, jx: list[np.ndarray],
              row_stage: np.ndarray) -> tuple[list[set[int]], list[set[int]]]:
        """Per variable, the stages of the points that read it, and of every row and point that reads it; the rows
        of x alone (row_stage −1) are placed here, in the earliest stage that still uses all of their variables."""
        n_x = int(x.numel())
        z_vars = _rows_of(ca.jacobian_sparsity(ca.vec(lift.zexpr), x))  # z is point-major: row = point·21 + i
        point_uses: list[set[int]] = [set() for _ in range(n_x)]
        for zi, cols in enumerate(z_vars):
            for v in cols:
                point_uses[v].add(int(self.point_stage[zi // N_Z]))
        uses = [set(u) for u in point_uses]
        for r in np.flatnonzero(row_stage >= 0):
            for v in jx[r]:
                uses[v].add(int(row_stage[r]))
        x_only = np.flatnonzero(row_stage < 0)
        for r in x_only:  # from the uses of points and point rows only: the order of these rows does not matter
            last = [max(uses[v]) for v in jx[r] if uses[v]]
            row_stage[r] = min(last) if last else 0
        for r in x_only:
            for v in jx[r]:
                uses[v].add(int(row_stage[r]))
        return point_uses, uses

    def _point_stages_of_rows(self, g: ca.SX, uv: ca.SX, tv: ca.SX, n_g: int) -> tuple[np.ndarray, ...]:
        """Per row, the lowest and highest stage of the points it reads (U or T), and one such point (−1: none)."""
        rows, points = [], []
        for sym, width in ((uv, N_U), (tv, N_T)):
            r, c = ca.jacobian_sparsity(g, sym).get_triplet()
            rows.append(np.asarray(r, dtype=np.int64))
            points.append(np.asarray(c, dtype=np.int64) // width)
        rows, points = np.concatenate(rows), np.concatenate(points)
        stage = self.point_stage[points]
        lo, hi = np.full(n_g, np.iinfo(np.int64).max), np.full(n_g, -1)
        np.minimum.at(lo, rows, stage)
        np.maximum.at(hi, rows, stage)
        first_point = np.full(n_g, -1)
        first_point[rows] = points
        lo[hi < 0] = -1
        return lo, hi, first_point

    def _definitions(self, g: ca.SX, x: ca.SX, jx: list[np.ndarray], row_stage: np.ndarray, x_only: np.ndarray,
                     point_uses: list[set[int]], k_last: int) -> dict[int, int]:
        """v ↦ r: equality rows of x alone that can be the gap-closing row of v, the collocation continuity
        q_{k+1} − F(q_k, v_k, a_k, …) = 0: v enters with coefficient exactly 1 and nothing else reads v before
        the next stage. v is then a state of the next stage only, not also a control of this one."""
        ocp = self.ocp
        cand = [int(r) for r in x_only if ocp.lbg[r] == ocp.ubg[r] and row_stage[r] < k_last]
        if not cand:
            return {}
        rows = ca.vertsplit(g)
        jac = ca.jacobian(ca.vertcat(*[rows[r] for r in cand]), x)
        unit: dict[int, list[int]] = {}
        for (i, v), e in zip(zip(*jac.sparsity().get_triplet()), jac.nonzeros()):
            if e.is_constant() and float(e) == 1.0:
                unit.setdefault(i, []).append(v)
        readers: list[list[int]] = [[] for _ in range(len(point_uses))]
        for r, cols in enumerate(jx):
            for v in cols:
                readers[v].append(r)
        defined: dict[int, int] = {}
        for i, r in enumerate(cand):
            stage = row_stage[r]
            for v in unit.get(i, []):
                others = [row_stage[o] for o in readers[v] if o != r] + list(point_uses[v])
                if v not in defined and all(o > stage for o in others):
                    defined[v] = r
                    break
        return defined

    # --- the layout ---------------------------------------------------------------------------------

    def _layout(self, uses: list[set[int]], row_stage: np.ndarray, k_last: int,
                defined: dict[int, int]) -> StageLayout:
        n_x, n_s = len(uses), k_last + 1
        home_stage = np.array([min(min(u), k_last - 1) if u else 0 for u in uses], dtype=np.int64)
        is_defined = np.zeros(n_x, dtype=bool)
        for v, r in defined.items():  # a state from the stage after its gap-closing row
            home_stage[v], is_defined[v] = row_stage[r] + 1, True
        last_stage = np.array([max(max(u), h) if u else h for u, h in zip(uses, home_stage)], dtype=np.int64)
        s_ = np.arange(n_s)[:, None]
        state = (last_stage >= s_) & ((home_stage < s_) | (is_defined & (home_stage == s_)))
        control = ~is_defined & (home_stage == s_)
        states = [np.flatnonzero(row) for row in state]
        controls = [np.flatnonzero(row) for row in control]
        nx, nu = tuple(int(a.size) for a in states), tuple(int(a.size) for a in controls)
        offsets = _stage_offsets(nx, nu)
        copies = np.full((n_x, n_s), -1, dtype=np.int64)
        for s in range(n_s):
            copies[states[s], s] = offsets[s] + np.arange(nx[s])
            copies[controls[s], s] = offsets[s] + nx[s] + np.arange(nu[s])
        home = copies[np.arange(n_x), home_stage]
        closing = np.zeros(row_stage.size, dtype=bool)
        closing[list(defined.values())] = True
        # the gap-closing row of each state of stage s + 1: its definition, or the carry x_{s+1}[v] − (v in s)
        self._gap = [[defined[v] if is_defined[v] and home_stage[v] == s + 1 else -1 for v in states[s + 1]]
                     for s in range(n_s - 1)]
        ng = tuple(int(np.count_nonzero((row_stage == s) & ~closing)) for s in range(n_s))
        # stage-wise rows: for k < K the gap-closing rows (x_{k+1}), then stage k's path rows; stage K's path rows
        row_index = np.empty(row_stage.size, dtype=np.int64)
        start = 0
        for s in range(n_s):
            if s + 1 < n_s:
                for i, r in enumerate(self._gap[s]):
                    if r >= 0:
                        row_index[r] = start + i
                start += nx[s + 1]
            mine = np.flatnonzero((row_stage == s) & ~closing)
            row_index[mine] = start + np.arange(mine.size)
            start += mine.size
        self._states = states
        return StageLayout(nx, nu, ng, home, copies, row_index, row_stage, self.point_stage, closing)

    # --- the stage-wise NLP -------------------------------------------------------------------------

    def _build(self, g: ca.SX, x: ca.SX, lift: Lift) -> None:
        ocp, lay = self.ocp, self.layout
        n_s, n_w = lay.n_stages, lay.n_w
        w = ca.SX.sym("w", n_w)
        self.w = w
        rows = ca.vertsplit(g)
        z_cols = [None] * ocp.grid.size
        for s in range(n_s):
            read = np.where(lay.copies[:, s] >= 0, lay.copies[:, s], lay.home)  # x as stage s reads it
            mine = np.flatnonzero(lay.row_stage == s)
            points = np.flatnonzero(lay.point_stage == s)
            exprs = [rows[r] for r in mine] + [lift.zexpr[:, p] for p in points]
            if not exprs:
                continue
            out = ca.substitute(exprs, [x], [w[read.tolist()]])
            for r, expr in zip(mine, out[:mine.size]):
                rows[r] = expr
            for p, col in zip(points, out[mine.size:]):
                z_cols[p] = col
        g_w = []
        for s in range(n_s):
            if s + 1 < n_s:
                nxt, gap = self._states[s + 1], np.asarray(self._gap[s], dtype=np.int64)
                carried = nxt[gap < 0]
                carry = iter(ca.vertsplit(w[lay.copies[carried, s + 1].tolist()] - w[lay.copies[carried, s].tolist()])
                             if carried.size else [])
                g_w += [rows[r] if r >= 0 else next(carry) for r in gap]
            mine = np.flatnonzero((lay.row_stage == s) & ~lay.closing)
            g_w += [rows[r] for r in mine]
        self.g = ca.vertcat(*g_w)
        self.f = ca.substitute(ocp.f, x, w[lay.home.tolist()])
        zexpr = ca.hcat(z_cols)
        self.nlp = LiftedNlp(w, Lift(zexpr, lift.u, lift.tau, lift.phases), self.f, self.g, ocp.p,
                             ocp.bridge.point_model(), ocp.bridge.stats)
        self.lbx, self.ubx, self.lbg, self.ubg = self.bounds(ocp)  # the built problem's (tests read them)
        self._check_structure()

    def to_stagewise(self, x: np.ndarray) -> np.ndarray:
        """The stage-wise vector whose every copy of v holds x[v]."""
        lay = self.layout
        w = np.zeros(lay.n_w)
        v, s = np.nonzero(lay.copies >= 0)
        w[lay.copies[v, s]] = np.asarray(x, dtype=float)[v]
        return w

    def from_stagewise(self, w: np.ndarray) -> np.ndarray:
        return np.asarray(w, dtype=float)[self.layout.home]

    def stage_of_variable(self) -> np.ndarray:
        """(n_w,) the stage each stage-wise variable belongs to."""
        lay = self.layout
        offsets = _stage_offsets(lay.nx, lay.nu)
        return np.searchsorted(offsets, np.arange(lay.n_w), side="right") - 1

    def _check_structure(self) -> None:
        """The Hessian is block diagonal by stage (fatrop would drop anything else without a word)."""
        stage = self.stage_of_variable()
        rows, cols = (np.asarray(a) for a in self.nlp.hess_sparsity.get_triplet())
        if np.any(stage[rows] != stage[cols]):
            raise ValueError("stagewise: the Lagrangian Hessian couples different stages")

    # --- fatrop -------------------------------------------------------------------------------------

    def solver(self, options: dict) -> tuple:
        """fatrop's nlpsol on this NLP, with the callbacks it must outlive."""
        lay = self.layout
        n_p = self.ocp.p0.size
        nlp = _Remembered(self.nlp)
        jac = NlpCallback("jac_g", nlp, n_p)
        xs, ps = ca.MX.sym("x", self.nlp.n_x), ca.MX.sym("p", n_p)
        derivatives = {"nlp_grad_f": _Gradient(nlp, n_p),
                       "nlp_jac_g": ca.Function("nlp_jac_g", [xs, ps], jac(xs, ps), ["x", "p"], ["g", "jac_g_x"]),
                       "nlp_hess_l": _LagrangianHessian(nlp, n_p), "nlp_grad": _Values(nlp, n_p)}
        functions = {"fg": _Oracle(nlp, n_p, derivatives), "jac_g_callback": jac, **derivatives}
        solver_options = {
            "structure_detection": "manual", "N": lay.n_stages - 1, "nx": list(lay.nx), "nu": list(lay.nu),
            "ng": list(lay.ng), "fatrop": options, "error_on_fail": False, "print_time": False,
            "calc_lam_p": False, "calc_lam_x": False,
        }
        return ca.nlpsol("gait_ocp_stagewise", "fatrop", functions["fg"], solver_options), functions

    def bounds(self, ocp) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(lbx, ubx, lbg, ubg) of the stage-wise NLP from `ocp`'s: the built problem's, or those of a copy
        that moved some (`GaitOcp.with_rows_moved_in`). Copies of a variable are free; the rows that carry a
        copy to the next stage are equalities (= 0)."""
        lay = self.layout
        lbx, ubx = np.full(self.nlp.n_x, -np.inf), np.full(self.nlp.n_x, np.inf)
        lbx[lay.home], ubx[lay.home] = ocp.lbx, ocp.ubx
        lbg, ubg = np.zeros(self.nlp.n_g), np.zeros(self.nlp.n_g)
        lbg[lay.row_index], ubg[lay.row_index] = ocp.lbg, ocp.ubg
        return lbx, ubx, lbg, ubg

    def solve(self, solver, ocp, x0: np.ndarray) -> dict:
        """fatrop from x0 (original order) with `ocp`'s parameters and bounds; the result in original order."""
        lbx, ubx, lbg, ubg = self.bounds(ocp)
        start = time.perf_counter()
        sol = solver(x0=self.to_stagewise(x0), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=ocp.p0)
        elapsed = time.perf_counter() - start
        stats = solver.stats()
        w = np.array(sol["x"]).ravel()
        lam_w = np.array(sol["lam_g"]).ravel()
        return {"x": self.from_stagewise(w), "f": float(sol["f"]), "seconds": elapsed, "stats": stats,
                "lam_x": np.array(sol["lam_x"]).ravel()[self.layout.home], "lam_g": lam_w[self.layout.row_index]}


class _Remembered:
    """A LiftedNlp whose last Jacobian and gradient are kept: fatrop asks for ∂g/∂x, ∇f and then the Hessian
    (which needs both, for the Lagrangian's gradient) at the same point."""

    def __init__(self, nlp: LiftedNlp):
        self.nlp = nlp
        self.n_x, self.n_g = nlp.n_x, nlp.n_g
        self.jac_sparsity, self.hess_sparsity = nlp.jac_sparsity, nlp.hess_sparsity
        self._kept: dict[str, tuple[object, np.ndarray]] = {}

    def _kept_or(self, name: str, x, p, compute) -> np.ndarray:
        state = self.nlp.state(x, p)  # the same object while x and p do not change
        kept = self._kept.get(name)
        if kept is None or kept[0] is not state:
            kept = (state, np.array(compute(x, p)))
            self._kept[name] = kept
        return kept[1]

    def f(self, x, p) -> float:
        return self.nlp.f(x, p)

    def g(self, x, p) -> np.ndarray:
        return self.nlp.g(x, p)

    def gradient(self, x, p) -> np.ndarray:
        return self._kept_or("gradient", x, p, self.nlp.gradient)

    def jacobian(self, x, p) -> np.ndarray:
        return self._kept_or("jacobian", x, p, self.nlp.jacobian)

    def hessian(self, x, p, lam_f: float, lam_g) -> np.ndarray:
        return self.nlp.hessian(x, p, lam_f, lam_g)


def _lagrangian_gradient(nlp: _Remembered, x, p, lam_f: float, lam_g, jac_rows, jac_cols) -> np.ndarray:
    jac = nlp.jacobian(x, p)
    return lam_f * nlp.gradient(x, p) + np.bincount(jac_cols, weights=jac * lam_g[jac_rows], minlength=nlp.n_x)


def _symmetric(triu: ca.Sparsity) -> tuple[ca.Sparsity, np.ndarray]:
    """The full symmetric pattern of an upper triangle, and for each of its non-zeros the triangle's."""
    rows, cols = (np.asarray(a, dtype=np.int64) for a in triu.get_triplet())
    off = rows != cols
    r = np.concatenate([rows, cols[off]])
    c = np.concatenate([cols, rows[off]])
    source = np.concatenate([np.arange(rows.size), np.flatnonzero(off)])
    n = triu.size1()
    order = np.lexsort((r, c))  # CasADi's column-major order
    full = ca.Sparsity.triplet(n, n, r[order].tolist(), c[order].tolist())
    return full, source[order]


class _Oracle(NlpCallback):
    """The NLP (x, p) → (f, g) for nlpsol, handing fatrop our derivative functions when it asks for them by name
    (nlpsol would otherwise differentiate the callback, which has no derivatives)."""

    def __init__(self, nlp: _Remembered, n_p: int, derivatives: dict[str, ca.Function]):
        self.derivatives = derivatives
        NlpCallback.__init__(self, "fg", nlp, n_p)

    def get_factory(self, name, s_in, s_out, aux, opts):
        if name in self.derivatives:
            return self.derivatives[name]
        return NlpCallback.get_factory(self, name, s_in, s_out, aux, opts)


class _Gradient(ca.Callback):
    """fatrop's `nlp_grad_f`: (x, p) → ∇f (one output, IPOPT's has f beside it)."""

    def __init__(self, nlp: _Remembered, n_p: int):
        ca.Callback.__init__(self)
        self.nlp, self.n_p = nlp, n_p
        self.construct("nlp_grad_f", {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ("x", "p")[i]

    def get_name_out(self, i: int) -> str:
        return "grad_f_x"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense((self.nlp.n_x, self.n_p)[i], 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.nlp.n_x, 1)

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        x = np.frombuffer(arg[0], dtype=np.float64)
        p = np.frombuffer(arg[1], dtype=np.float64) if arg[1] is not None else np.zeros(0)
        if res[0] is not None:
            np.frombuffer(res[0], dtype=np.float64)[:] = self.nlp.gradient(x, p)
        return 0


class _LagrangianCallback(ca.Callback):
    """A callback of fatrop's oracle on (x, p, σ, λ): the inputs, their sparsity and the Jacobian's triplets,
    shared by the Lagrangian's Hessian and the values at the solution; subclasses name their outputs."""

    NAME: str = ""
    OUTPUTS: tuple[str, ...] = ()

    def __init__(self, nlp: _Remembered, n_p: int):
        ca.Callback.__init__(self)
        self.nlp, self.n_p = nlp, n_p
        self.setup()
        jr, jc = (np.asarray(a, dtype=np.int64) for a in nlp.jac_sparsity.get_triplet())
        self.jac_rows, self.jac_cols = jr, jc
        self.construct(self.NAME, {})

    def setup(self) -> None:
        """What a subclass needs before `construct` asks for its sparsity."""

    def get_n_in(self) -> int:
        return 4

    def get_n_out(self) -> int:
        return len(self.OUTPUTS)

    def get_name_in(self, i: int) -> str:
        return ("x", "p", "lam_f", "lam_g")[i]

    def get_name_out(self, i: int) -> str:
        return self.OUTPUTS[i]

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense((self.nlp.n_x, self.n_p, 1, self.nlp.n_g)[i], 1)

    def has_eval_buffer(self) -> bool:
        return True

    def inputs(self, arg) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        nlp = self.nlp
        x = np.frombuffer(arg[0], dtype=np.float64)
        p = np.frombuffer(arg[1], dtype=np.float64) if arg[1] is not None else np.zeros(0)
        lam_f = float(np.frombuffer(arg[2], dtype=np.float64)[0]) if arg[2] is not None else 0.0
        lam_g = np.frombuffer(arg[3], dtype=np.float64) if arg[3] is not None else np.zeros(nlp.n_g)
        return x, p, lam_f, lam_g

    def gradient(self, x, p, lam_f, lam_g) -> np.ndarray:
        return _lagrangian_gradient(self.nlp, x, p, lam_f, lam_g, self.jac_rows, self.jac_cols)


class _LagrangianHessian(_LagrangianCallback):
    """fatrop's `nlp_hess_l`: (x, p, σ, λ) → (∇ₓ(σ f + λᵀ g), ∇²ₓ(σ f + λᵀ g)) with the full symmetric Hessian."""

    NAME = "nlp_hess_l"
    OUTPUTS = ("grad_gamma_x", "hess_gamma_x_x")

    def setup(self) -> None:
        self.full, self.source = _symmetric(self.nlp.hess_sparsity)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.nlp.n_x, 1) if i == 0 else self.full

    def eval_buffer(self, arg, res) -> int:
        x, p, lam_f, lam_g = self.inputs(arg)
        if res[0] is not None:
            np.frombuffer(res[0], dtype=np.float64)[:] = self.gradient(x, p, lam_f, lam_g)
        if res[1] is not None:
            np.frombuffer(res[1], dtype=np.float64)[:] = self.nlp.hessian(x, p, lam_f, lam_g)[self.source]
        return 0


def fatrop_options(ipopt: dict, near_optimum: bool = False) -> dict:
    """FATROP_DEFAULTS (and NEAR_OPTIMUM_FATROP from a neighbour's optimum) with the IPOPT options that have a
    fatrop counterpart (max_iter, tol) taken over."""
    options = dict(FATROP_DEFAULTS)
    if near_optimum:
        options.update(NEAR_OPTIMUM_FATROP)
    if "max_iter" in ipopt:
        options["max_iter"] = int(ipopt["max_iter"])
    if "tol" in ipopt:
        options["tolerance"] = float(ipopt["tol"])
    return options


def stagewise_solver(ocp) -> tuple:
    """The stage-wise NLP of `ocp` (built once) and fatrop's solver for its options, kept beside its IPOPT
    solvers (shared by its `with_config` copies, which may change the options)."""
    if "stagewise" not in ocp._solvers:
        ocp._solvers["stagewise"] = StagewiseNlp(ocp)
    stagewise = ocp._solvers["stagewise"]
    options = fatrop_options(ocp.cfg.ocp.ipopt, ocp.near_optimum)
    key = ("fatrop", repr(sorted(options.items())))
    if key not in ocp._solvers:
        ocp._solvers[key] = stagewise.solver(options)
    return stagewise, *ocp._solvers[key]


def build_stagewise(ocp) -> float:
    """Build what `solve_stagewise` will use; returns the seconds it took (0 when it was already built)."""
    if ("fatrop", repr(sorted(fatrop_options(ocp.cfg.ocp.ipopt, ocp.near_optimum).items()))) in ocp._solvers:
        return 0.0
    start = time.perf_counter()
    stagewise_solver(ocp)
    return time.perf_counter() - start


def solve_stagewise(ocp, warm=None):
    """`GaitOcp.solve` on the fatrop route: from the problem's warm start or from `warm`'s primal values (the
    plugin ignores dual starts; docs/optimisation.md has what that costs), with no iteration hook."""
    stagewise, solver, _ = stagewise_solver(ocp)
    x0 = ocp.x0
    if warm is not None:
        if warm.x.size != ocp.x.numel():
            raise ValueError("warm start: the previous solution has another NLP shape")
        x0 = warm.x
    ocp.bridge.stats.reset()
    out = stagewise.solve(solver, ocp, x0)
    stats = out["stats"]
    success = bool(stats.get("success", False))
    status = "Solve_Succeeded" if success else f"fatrop_{stats.get('return_status', 'unknown')}"
    x = out["x"]
    return OcpResult(status=status, success=success, iterations=int(stats.get("iter_count", -1)),
                     solve_time_s=out["seconds"], bridge_time_s=ocp.bridge.stats.total_seconds,
                     cost_terms=ocp.cost_terms(x), objective=out["f"], x=x, worst_violation=ocp.violations(x),
                     start=ocp.guess.source if warm is None else "previous solution",
                     lam_x=out["lam_x"], lam_g=out["lam_g"], row_violation=ocp.row_violation(x))


class _Values(_LagrangianCallback):
    """nlpsol's `nlp_grad` (its f and g at the solution): (x, p, σ, λ) → (f, g, ∇ₓ(σ f + λᵀ g), NaN for the
    gradient in p, which nothing here asks for: calc_lam_p is off)."""

    NAME = "nlp_grad"
    OUTPUTS = ("f", "g", "grad_gamma_x", "grad_gamma_p")

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense((1, self.nlp.n_g, self.nlp.n_x, self.n_p)[i], 1)

    def eval_buffer(self, arg, res) -> int:
        x, p, lam_f, lam_g = self.inputs(arg)
        outs = [None if r is None or len(r) == 0 else np.frombuffer(r, dtype=np.float64) for r in res]
        if outs[0] is not None:
            outs[0][:] = self.nlp.f(x, p)
        if outs[1] is not None:
            outs[1][:] = self.nlp.g(x, p)
        if outs[2] is not None:
            outs[2][:] = self.gradient(x, p, lam_f, lam_g)
        if outs[3] is not None:
            outs[3][:] = np.nan
        return 0
