"""The gait NLP evaluated point by point: values, gradient, Jacobian and Lagrangian Hessian for IPOPT.

Everything in the NLP is a function of four sets of numbers (docs/optimisation.md, "Evaluation"):

- x, the decision vector, and p, the NLP parameters (weights, margins, the objective's scale);
- the point vectors z_m = B_m x + b_m at every constraint point m (21: trunk pose, rate and
  acceleration; the swing leg's joints q, v, a; the contact forces) — affine in x through the
  transcription's coefficients;
- u_m = A_m(z_m) = (q, v, a, f) (33): the full motion, stance legs by IK (`motion.assembly`);
- τ_m = τ_full(u_m) (9): Pinocchio's inverse dynamics with contact forces (the bridge's point model).

On this route `problem.GaitOcp` builds the rows and the objective as CasADi SX expressions of
(x, U, T, p) with U and T free symbols — mostly linear, so CasADi only differentiates small closed
forms — and the assembly A as one small SX function per phase, mapped over the phase's points. The
bridge gives J = ∂τ/∂u and ∇²_u τ_k from Pinocchio (exact with the C++ library, else finite
differences of its analytical Jacobians). The chain rule through z = Bx + b, u = A(z), τ = τ(u) is
assembled here per point in NumPy (with K = J A_z = ∂τ/∂z):

    ∂g/∂x = g_x + (g_U A_z + g_T K) B
    ∇f    = f_x + Bᵀ A_zᵀ (f_U + Jᵀ f_T)
    ∇²L   = Σ_m B_mᵀ [A_zᵀ Q A_z + Σ_i c_i ∇²A_i] B_m,          L = σ f + λᵀ g = Φ(x, U, T, p),
    Q     = Φ_UU + Φ_UT J + Jᵀ Φ_TU + Jᵀ Φ_TT J + Σ_k (Φ_T)_k ∇²_u τ_k,   c = Φ_U + Jᵀ Φ_T.

This is the second-order chain rule for the composition x → z → u → (u, τ(u)) → Φ; it holds because
Φ is affine in x itself (collocation continuity, slack and epigraph variables enter linearly), which
`LiftedNlp` checks when it is built. IPOPT gets these through nlpsol's `grad_f`, `jac_g` and
`hess_lag` options (CasADi callbacks, `NlpCallback`), so CasADi never differentiates the bridge.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy import sparse

from tripod_opt.ocp import codegen

N_Z = 21  # point vector: pose, pose rate, pose acceleration (3 each); swing q, v, a (2 each); forces (6)
N_U = 33  # (q, v, a, f) per point
N_T = 9  # τ_full per point
U_SLICES = ((0, 9), (9, 18), (18, 27), (27, 33))  # q, v, a, f inside u: the bridge's inputs


@dataclass(frozen=True)
class Lift:
    """The lifted symbols of a GaitOcp: z(x) (21, M), free U (33, M) and T (9, M), and the assembly by phase."""

    zexpr: ca.SX  # (21 + the free schedule's rows, M) in x
    u: ca.SX  # (33 + the same rows, M) free
    tau: ca.SX  # (9, M) free
    # (first point, points, (z, feet) ↦ u of one point, the phase's footholds (6,)): `problem._point_assembly`
    phases: tuple[tuple[int, int, ca.Function, np.ndarray], ...]


def _csc(sp: ca.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) of every structural non-zero, in CasADi's (column-major) order."""
    rows, cols = sp.get_triplet()
    return np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)


class _Fast:
    """A CasADi Function called through its FunctionBuffer: inputs and outputs are NumPy arrays of non-zeros
    (column-major), bound once, so no DM is built on the way (a DM round trip costs ~35 ns per entry, the
    whole of this module's budget). The returned arrays are overwritten by the next call."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self._buffer, self._eval = fn.buffer()
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self._buffer.set_res(i, memoryview(r))

    def __call__(self, *inputs) -> list[np.ndarray]:
        for a, value in zip(self.args, inputs):
            a[:] = np.ravel(value)
        self._eval()
        return self.res


class _Blocks:
    """Scatter a block-diagonal sparse output (rows and columns point-major) into dense (M, r, c) blocks."""

    def __init__(self, sp: ca.Sparsity, n_points: int, n_rows: int, n_cols: int, what: str):
        rows, cols = _csc(sp)
        point, col_point = rows // n_rows, cols // n_cols
        if np.any(point != col_point):
            raise ValueError(f"lifted: {what} couples different points (expected one block per point)")
        self.shape = (n_points, n_rows, n_cols)
        self.flat = (point * n_rows + rows % n_rows) * n_cols + cols % n_cols

    def dense(self, values: np.ndarray) -> np.ndarray:
        out = np.zeros(int(np.prod(self.shape)))
        out[self.flat] = values
        return out.reshape(self.shape)

    def pattern(self) -> np.ndarray:
        return self.dense(np.ones(self.flat.size)) != 0


class _Product:
    """out[k] = Σ a[i] b[j] over a fixed list of (k, i, j): a sparse product with a fixed result pattern."""

    def __init__(self, out: np.ndarray, a: np.ndarray, b: np.ndarray, size: int):
        self.out, self.a, self.b, self.size = out, a, b, size

    def __call__(self, a_values: np.ndarray, b_values: np.ndarray) -> np.ndarray:
        return np.bincount(self.out, weights=a_values[self.a] * b_values[self.b], minlength=self.size)


def _padded_rows(rows: np.ndarray, n_rows: int) -> np.ndarray:
    """For each row r, the positions k with rows[k] == r, padded with −1 to a common width."""
    order = np.argsort(rows, kind="stable")
    counts = np.bincount(rows, minlength=n_rows)
    width = max(1, int(counts.max(initial=0)))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.arange(order.size) - np.repeat(starts, counts)
    padded = np.full((n_rows, width), -1, dtype=np.int64)
    padded[rows[order], slot] = order
    return padded


def _expand(entries: np.ndarray, padded: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, k) of every entry i with every valid k of `padded[entries[i]]`."""
    k = padded[entries]
    valid = k >= 0
    return np.broadcast_to(np.arange(entries.size)[:, None], k.shape)[valid], k[valid]


@dataclass
class _State:
    """Everything evaluated at one (x, p); first-order quantities on demand."""

    x: np.ndarray
    p: np.ndarray
    z: np.ndarray  # (M, 21)
    u: np.ndarray  # (M, 33)
    tau: np.ndarray  # (M, 9)
    f: float
    g: np.ndarray
    bridge_inputs: list[np.ndarray]
    jac_u: np.ndarray  # (M, 9, 33) J
    a_z: np.ndarray | None = None  # (M, 33, 21) A_z
    k_z: np.ndarray | None = None  # (M, 9, 21) K = J A_z


class LiftedNlp:
    """f, g, ∇f, ∂g/∂x and ∇²L of a GaitOcp built on the lifted route, at any (x, p) (module docstring)."""

    def __init__(self, x: ca.SX, lift: Lift, f: ca.SX, g: ca.SX, p: ca.SX, point_model, stats=None,
                 progress: Callable[[str], None] | None = None):
        done = progress or (lambda _what: None)  # each stage, once finished: a large grid takes minutes
        self.point_model, self.stats = point_model, stats
        self.n_x, self.n_g, self.n_p = int(x.numel()), int(g.numel()), int(p.numel())
        self.n_points = m = int(lift.u.shape[1])
        # N_Z and N_U, plus the free schedule's rows (`schedule.py`), which u passes on from z
        self.n_z, self.n_u = int(lift.zexpr.shape[0]), int(lift.u.shape[0])
        self._affine_map(x, lift.zexpr)
        done("the point vectors' affine map z = Bx + b")
        self._assembly(lift.phases)
        done("the stance IK functions (compiled or loaded)")
        uv, tv = ca.vec(lift.u), ca.vec(lift.tau)
        args = [x, uv, tv, p]
        self._fg_fn = _Fast(ca.Function("lifted_fg", args, [f, g]))
        gx, gu, gt = ca.jacobian(g, x), ca.jacobian(g, uv), ca.jacobian(g, tv)
        self._jac_fn = _Fast(ca.Function("lifted_jac", args, [gx, gu, gt]))
        self._grad_fn = _Fast(ca.Function("lifted_grad", args,
                                          [ca.gradient(f, x), ca.gradient(f, uv), ca.gradient(f, tv)]))
        done(f"f, g and their first derivatives ({self.n_g} rows)")
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", self.n_g)
        phi = lam_f * f + ca.dot(lam_g, g)
        ut = ca.vertcat(uv, tv)
        grad_x = ca.gradient(phi, x)
        if ca.depends_on(grad_x, ca.vertcat(x, ut)):
            raise ValueError("lifted: the Lagrangian must be affine in x apart from the point vectors")
        h_ut, grad_ut = ca.hessian(phi, ut)
        self._hess_fn = _Fast(ca.Function("lifted_hess", [*args, lam_f, lam_g], [h_ut, grad_ut]))
        done("the Lagrangian's second derivatives in the point variables")
        n_uv = self.n_u * m
        rows, cols = _csc(h_ut.sparsity())
        self._h_parts = {}
        for key, (r0, c0, nr, nc) in {"uu": (0, 0, self.n_u, self.n_u), "ut": (0, n_uv, self.n_u, N_T),
                                      "tt": (n_uv, n_uv, N_T, N_T)}.items():
            mask = (rows >= r0) & (rows < r0 + nr * m) & (cols >= c0) & (cols < c0 + nc * m)
            sp = ca.Sparsity.triplet(nr * m, nc * m, (rows[mask] - r0).tolist(), (cols[mask] - c0).tolist())
            self._h_parts[key] = (mask, _Blocks(sp, m, nr, nc, f"Φ_{key}"))
        self._has_ut = bool(self._h_parts["ut"][0].any())
        self._jacobian_plan(gx, gu, gt)
        done("the plan of ∂g/∂x")
        self._hessian_plan()
        done("the plan of ∇²L")
        self._cache: _State | None = None

    # --- the affine map and the assembly -----------------------------------------------------------

    def _affine_map(self, x: ca.SX, zexpr: ca.SX) -> None:
        """z = B x + b (point-major), B's non-zeros, and for each z entry its B entries (padded)."""
        zx = ca.vec(zexpr)
        jac = ca.jacobian(zx, x)
        if ca.depends_on(jac, x):
            raise ValueError("lifted: the point vectors must be affine in x")
        b0, bmat = (r.copy() for r in _Fast(ca.Function("lifted_affine", [x], [zx, jac]))(np.zeros(self.n_x)))
        self.b = b0
        self.b_rows, self.b_cols = _csc(jac.sparsity())
        self.b_vals = bmat
        self._b_by_z = _padded_rows(self.b_rows, self.n_z * self.n_points)
        shape = (self.n_z * self.n_points, self.n_x)
        self._b_csr = sparse.csr_array((bmat, (self.b_rows, self.b_cols)), shape=shape)
        self._bt_csr = self._b_csr.T.tocsr()

    def _assembly(self, phases) -> None:
        """Per phase: z ↦ u, its Jacobian A_z and the curvature Σ c_i ∇²A_i, one-point functions of (z, feet)
        shared by the phases that swing the same leg, compiled (`codegen`) and mapped over the phase's points."""
        z1, c1, f1 = ca.SX.sym("z", self.n_z), ca.SX.sym("c", self.n_u), ca.SX.sym("feet", 6)
        kinds: dict[str, list[ca.Function]] = {}
        patterns: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for _, _, point_fn, _ in phases:
            name = point_fn.name()
            if name in kinds:
                continue
            u1 = point_fn(z1, f1)
            a1, curv1 = ca.jacobian(u1, z1), ca.hessian(ca.dot(c1, u1), z1)[0]
            kinds[name] = [ca.Function(name, [z1, f1], [u1]),
                           ca.Function(f"{name}_a_z", [z1, f1], [ca.densify(a1)]),
                           ca.Function(f"{name}_curv", [z1, c1, f1], [ca.densify(curv1)])]
            patterns[name] = (_dense_pattern(a1.sparsity()), _dense_pattern(curv1.sparsity()))
        flat = codegen.compiled([fn for fns in kinds.values() for fn in fns])
        kinds = {name: flat[3 * k:3 * k + 3] for k, name in enumerate(kinds)}
        self._phases = []
        a_pattern = np.zeros((self.n_points, self.n_u, self.n_z), dtype=bool)
        curv_pattern = np.zeros((self.n_points, self.n_z, self.n_z), dtype=bool)
        for start, count, point_fn, feet in phases:
            u_fn, a_fn, c_fn = kinds[point_fn.name()]
            maps = (_Fast(u_fn.map(f"{u_fn.name()}_{count}", "serial", count, [1], [])),
                    _Fast(a_fn.map(f"{a_fn.name()}_{count}", "serial", count, [1], [])),
                    _Fast(c_fn.map(f"{c_fn.name()}_{count}", "serial", count, [2], [])))
            self._phases.append((slice(start, start + count), np.asarray(feet, dtype=float), *maps))
            a_pattern[start:start + count], curv_pattern[start:start + count] = patterns[point_fn.name()]
        self._a_pattern, self._curv_pattern = a_pattern, curv_pattern

    # a (n, count) matrix's column-major non-zeros are the row-major entries of its (count, n) transpose
    def _u_of(self, z: np.ndarray) -> np.ndarray:
        u = np.empty((self.n_points, self.n_u))
        for cols, feet, u_fn, _, _ in self._phases:
            u[cols] = u_fn(z[cols], feet)[0].reshape(-1, self.n_u)
        return u

    def _a_of(self, z: np.ndarray) -> np.ndarray:
        out = np.empty((self.n_points, self.n_u, self.n_z))
        for cols, feet, _, a_fn, _ in self._phases:
            out[cols] = a_fn(z[cols], feet)[0].reshape(-1, self.n_z, self.n_u).transpose(0, 2, 1)
        return out

    def _curv_of(self, z: np.ndarray, c: np.ndarray) -> np.ndarray:
        out = np.empty((self.n_points, self.n_z, self.n_z))
        for cols, feet, _, _, c_fn in self._phases:
            out[cols] = c_fn(z[cols], c[cols], feet)[0].reshape(-1, self.n_z, self.n_z).transpose(0, 2, 1)
        return out

    # --- fixed patterns and products -------------------------------------------------------------

    def _jacobian_plan(self, gx: ca.SX, gu: ca.SX, gt: ca.SX) -> None:
        """The pattern of ∂g/∂x and the index plans of g_U A_z + g_T K (= D, per z entry) and D B."""
        n_x, n_g, m = self.n_x, self.n_g, self.n_points
        gx_r, gx_c = _csc(gx.sparsity())
        gu_r, gu_c = _csc(gu.sparsity())
        gt_r, gt_c = _csc(gt.sparsity())
        # D = g_U A_z + g_T K over (row, point·21 + j): pairs from g_U's (r, p·33 + i) × A_z[p, i, j]
        gu_p, gu_i = gu_c // self.n_u, gu_c % self.n_u
        a_pad = self._a_pattern.reshape(m * self.n_u, self.n_z)
        e_u, j_u = np.nonzero(a_pad[gu_p * self.n_u + gu_i])
        gt_p, gt_k = gt_c // N_T, gt_c % N_T
        e_t = np.repeat(np.arange(gt_r.size), self.n_z)
        j_t = np.tile(np.arange(self.n_z), gt_r.size)
        d_keys_u = (gu_p[e_u] * self.n_z + j_u) * n_g + gu_r[e_u]
        d_keys_t = (gt_p[e_t] * self.n_z + j_t) * n_g + gt_r[e_t]
        d_keys, inverse = np.unique(np.concatenate([d_keys_u, d_keys_t]), return_inverse=True)
        self._d_size = d_keys.size
        self._d_u = _Product(inverse[:e_u.size], e_u, (gu_p[e_u] * self.n_u + gu_i[e_u]) * self.n_z + j_u, d_keys.size)
        self._d_t = _Product(inverse[e_u.size:], e_t, (gt_p[e_t] * N_T + gt_k[e_t]) * self.n_z + j_t, d_keys.size)
        # ∂g/∂x = g_x + D B
        d_rows, d_z = d_keys % n_g, d_keys // n_g
        d_idx, kb = _expand(d_z, self._b_by_z)
        out_keys = self.b_cols[kb] * n_g + d_rows[d_idx]
        jac_keys = np.unique(np.concatenate([gx_c * n_g + gx_r, out_keys]))
        self.jac_sparsity = ca.Sparsity.triplet(n_g, n_x, (jac_keys % n_g).tolist(), (jac_keys // n_g).tolist())
        self._jac_from_gx = np.searchsorted(jac_keys, gx_c * n_g + gx_r)
        # B is constant: D ↦ (D B)'s non-zeros is one fixed sparse matrix
        self._db = sparse.csr_array((self.b_vals[kb], (np.searchsorted(jac_keys, out_keys), d_idx)),
                                    shape=(jac_keys.size, d_keys.size))

    def _hessian_plan(self) -> None:
        """The structural pattern of each H_m and the plan mapping B_mᵀ H_m B_m into triu(∇²L)."""
        offsets = np.cumsum([0, *self.point_model.in_dims])
        w = np.zeros((self.n_u, self.n_u))
        for i in range(4):
            for j in range(4):
                if not self.point_model.second_block_is_zero(i, j):
                    w[offsets[i]:offsets[i + 1], offsets[j]:offsets[j + 1]] = 1.0
        uu, ut, tt = (self._h_parts[k][1].pattern().astype(float) for k in ("uu", "ut", "tt"))
        dense_j = np.ones((N_T, self.n_u))
        q = uu + ut @ dense_j + (ut @ dense_j).transpose(0, 2, 1) + dense_j.T @ tt @ dense_j + w
        a = self._a_pattern.astype(float)
        pattern = (a.transpose(0, 2, 1) @ (q > 0) @ a + self._curv_pattern) > 0
        p_idx, i_idx, j_idx = np.nonzero(pattern)
        e, ki = _expand(p_idx * self.n_z + i_idx, self._b_by_z)
        kj_pad = self._b_by_z[(p_idx * self.n_z + j_idx)[e]]
        valid = kj_pad >= 0
        e = np.broadcast_to(e[:, None], kj_pad.shape)[valid]
        ki = np.broadcast_to(ki[:, None], kj_pad.shape)[valid]
        kj = kj_pad[valid]
        ci, cj = self.b_cols[ki], self.b_cols[kj]
        upper = ci <= cj
        e, ki, kj, ci, cj = e[upper], ki[upper], kj[upper], ci[upper], cj[upper]
        keys = cj * self.n_x + ci
        h_keys = np.unique(keys)
        self.hess_sparsity = ca.Sparsity.triplet(self.n_x, self.n_x, (h_keys % self.n_x).tolist(),
                                                 (h_keys // self.n_x).tolist())
        # B is constant: the point blocks H_m ↦ triu(Σ_m B_mᵀ H_m B_m) is one fixed sparse matrix
        local = (p_idx[e] * self.n_z + i_idx[e]) * self.n_z + j_idx[e]
        self._h_map = sparse.csr_array((self.b_vals[ki] * self.b_vals[kj], (np.searchsorted(h_keys, keys), local)),
                                       shape=(h_keys.size, self.n_points * self.n_z * self.n_z))

    # --- evaluation --------------------------------------------------------------------------------

    def _timed(self, order: int, start: float) -> None:
        if self.stats is not None:
            self.stats.by_order(order).add(self.n_points, time.perf_counter() - start)

    def state(self, x: np.ndarray, p: np.ndarray) -> _State:
        x, p = np.asarray(x, dtype=float).ravel(), np.asarray(p, dtype=float).ravel()
        c = self._cache
        if c is not None and np.array_equal(c.x, x) and np.array_equal(c.p, p):
            return c
        zflat = self.b + self._b_csr @ x
        z = zflat.reshape(self.n_points, self.n_z)
        u = self._u_of(z)
        inputs = [np.ascontiguousarray(u[:, a:b]) for a, b in U_SLICES]
        start = time.perf_counter()
        # IPOPT asks for the Jacobian at nearly every point it evaluates: both come from one pass
        tau, jacobians = self.point_model.values_and_jacobians(inputs)
        self._timed(1, start)
        f, g = self._fg_fn(x, u, tau, p)
        jac_u = np.concatenate(jacobians, axis=2)
        if jac_u.shape[2] < self.n_u:  # τ does not depend on the schedule's rows of u
            jac_u = np.concatenate([jac_u, np.zeros((*jac_u.shape[:2], self.n_u - jac_u.shape[2]))], axis=2)
        self._cache = _State(x.copy(), p.copy(), z, u, tau, float(f[0]), g.copy(), inputs, jac_u=jac_u)
        return self._cache

    def _first_order(self, s: _State) -> _State:
        if s.a_z is None:
            s.a_z = self._a_of(s.z)
            s.k_z = np.matmul(s.jac_u, s.a_z)
        return s

    def f(self, x: np.ndarray, p: np.ndarray) -> float:
        return self.state(x, p).f

    def g(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.state(x, p).g

    def gradient(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        s = self._first_order(self.state(x, p))
        fx, fu, ft = self._grad_fn(s.x, s.u, s.tau, s.p)
        m = self.n_points
        fz = (np.einsum("mij,mi->mj", s.a_z, fu.reshape(m, self.n_u))
              + np.einsum("mkj,mk->mj", s.k_z, ft.reshape(m, N_T))).ravel()
        return fx + self._bt_csr @ fz

    def jacobian(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Non-zeros of ∂g/∂x in the order of `jac_sparsity`."""
        s = self._first_order(self.state(x, p))
        gx, gu, gt = self._jac_fn(s.x, s.u, s.tau, s.p)
        d = self._d_u(gu, s.a_z.ravel()) + self._d_t(gt, s.k_z.ravel())
        out = self._db @ d
        out[self._jac_from_gx] += gx
        return out

    def hessian(self, x: np.ndarray, p: np.ndarray, lam_f: float, lam_g: np.ndarray) -> np.ndarray:
        """Non-zeros of triu(∇²L) in the order of `hess_sparsity`."""
        s = self._first_order(self.state(x, p))
        m = self.n_points
        h_vals, grad_ut = self._hess_fn(s.x, s.u, s.tau, s.p, lam_f, lam_g)
        uu, ut, tt = (blocks.dense(h_vals[mask]) for mask, blocks in (self._h_parts[k] for k in ("uu", "ut", "tt")))
        phi_u, phi_t = grad_ut[:self.n_u * m].reshape(m, self.n_u), grad_ut[self.n_u * m:].reshape(m, N_T)
        j, a_z, k_z = s.jac_u, s.a_z, s.k_z
        start = time.perf_counter()
        q = self.point_model.add_weighted_second_derivatives(s.bridge_inputs, phi_t, uu)  # uu is ours: in place
        self._timed(2, start)
        # A_zᵀ (Jᵀ Φ_TT J) A_z = Kᵀ Φ_TT K with K = J A_z: through the 9 torques, not the 33 inputs
        h = np.matmul(a_z.transpose(0, 2, 1), np.matmul(q, a_z)) + np.matmul(k_z.transpose(0, 2, 1), np.matmul(tt, k_z))
        if self._has_ut:  # Φ_UT: terms mixing motion and torque (the energy)
            cross = np.matmul(np.matmul(a_z.transpose(0, 2, 1), ut), k_z)
            h += cross + cross.transpose(0, 2, 1)
        h += self._curv_of(s.z, phi_u + np.einsum("mku,mk->mu", j, phi_t))
        return self._h_map @ h.ravel()


def _dense_pattern(sp: ca.Sparsity) -> np.ndarray:
    rows, cols = _csc(sp)
    out = np.zeros((sp.size1(), sp.size2()), dtype=bool)
    out[rows, cols] = True
    return out


class NlpCallback(ca.Callback):
    """One of the functions IPOPT calls — the NLP itself ("fg"), "grad_f", "jac_g" or "hess_lag" — as a
    CasADi callback on a `LiftedNlp` (nlpsol's signatures: (x, p) → (f, g), (f, ∇f), (g, ∂g/∂x);
    (x, p, lam_f, lam_g) → triu(∇²L))."""

    def __init__(self, kind: str, nlp: LiftedNlp, n_p: int = 0):
        ca.Callback.__init__(self)
        self.kind, self.nlp = kind, nlp
        n_x, n_g = nlp.n_x, nlp.n_g
        self._in = [ca.Sparsity.dense(n_x, 1), ca.Sparsity.dense(n_p, 1)]
        self._in_names = ["x", "p"]
        if kind == "hess_lag":
            self._in += [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(n_g, 1)]
            self._in_names += ["lam_f", "lam_g"]
        self._out = {
            "fg": [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(n_g, 1)],
            "grad_f": [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(n_x, 1)],
            "jac_g": [ca.Sparsity.dense(n_g, 1), nlp.jac_sparsity],
            "hess_lag": [nlp.hess_sparsity],
        }[kind]
        self._out_names = {"fg": ["f", "g"], "grad_f": ["f", "grad_f_x"], "jac_g": ["g", "jac_g_x"],
                           "hess_lag": ["triu_hess_gamma_x_x"]}[kind]
        self.construct(f"lifted_{kind}", {})

    def get_n_in(self) -> int:
        return len(self._in)

    def get_n_out(self) -> int:
        return len(self._out)

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self._in[i]

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._out[i]

    def get_name_in(self, i: int) -> str:
        return self._in_names[i]

    def get_name_out(self, i: int) -> str:
        return self._out_names[i]

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        x = np.frombuffer(arg[0], dtype=np.float64)
        p = np.frombuffer(arg[1], dtype=np.float64) if arg[1] is not None else np.zeros(0)
        outs = [None if r is None or len(r) == 0 else np.frombuffer(r, dtype=np.float64) for r in res]
        nlp = self.nlp
        if self.kind == "hess_lag":
            lam_f = float(np.frombuffer(arg[2], dtype=np.float64)[0]) if arg[2] is not None else 0.0
            lam_g = np.frombuffer(arg[3], dtype=np.float64) if arg[3] is not None else np.zeros(nlp.n_g)
            if outs[0] is not None:
                outs[0][:] = nlp.hessian(x, p, lam_f, lam_g)
            return 0
        first = {"fg": nlp.f, "grad_f": nlp.f, "jac_g": nlp.g}[self.kind]
        second = {"fg": nlp.g, "grad_f": nlp.gradient, "jac_g": nlp.jacobian}[self.kind]
        if outs[0] is not None:
            outs[0][:] = first(x, p)
        if outs[1] is not None:
            outs[1][:] = second(x, p)
        return 0


def nlp_functions(nlp: LiftedNlp, n_p: int) -> dict[str, NlpCallback]:
    """The four callbacks nlpsol needs; keep the dict alive as long as the solver (CasADi holds raw pointers)."""
    return {kind: NlpCallback(kind, nlp, n_p) for kind in ("fg", "grad_f", "jac_g", "hess_lag")}
