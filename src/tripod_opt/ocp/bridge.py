"""Pinocchio dynamics inside CasADi: callbacks with analytical derivatives.

The PyPI `pin` wheel ships no `pinocchio.casadi`, so CasADi reaches Pinocchio
through `casadi.Callback` objects. This
module is the only place that knows how.

Design, and why:

- One callback takes all M collocation points at once (inputs n×M, one column
  per point) and loops over them inside: a CasADi callback call costs ≈25 µs by
  itself, a Pinocchio call ≈1.5–5 µs, so one call per point would be dominated
  by the overhead. Callbacks use `eval_buffer` (raw column-major nonzero
  buffers, no DM allocation).
- First derivatives are Pinocchio's analytical ones (`computeRNEADerivatives`,
  `getFrameJacobian`); the q-dependence of the contact
  term Jᵀf uses the kinematic Hessian of the foot points, built in closed form
  from the same frame Jacobians (see `_point_hessians`).
- Jacobians are block diagonal over points (column j of the inputs only acts on
  column j of the outputs); both the Jacobian callbacks' output sparsity and
  `get_jac_sparsity` say so, so CasADi's sparsity propagation (and IPOPT) see it.
- Second derivatives (option `hessian=True`): the Jacobian callback has its own
  Jacobian, from central finite differences in q of the analytical Jacobians;
  the other blocks follow from the symmetry of second derivatives, are exact
  (∂²τ/∂v², τ being quadratic in v) or vanish (τ is affine in a and f).
  Pinocchio's Python bindings have no `computeRNEASecondOrderDerivatives`.
- Each callback memoises its last inputs and outputs: IPOPT evaluates f, g, ∇f
  and ∂g at the same x through separate CasADi functions, so most value calls
  repeat the previous one.
- Derivatives use a copy of the robot's model with the planar base split into
  three single-axis joints PX, PY, RZ: Pinocchio 4.1's `computeRNEADerivatives`
  is wrong for the composite root joint of `model.load_robot` (the yaw column
  of ∂τ/∂q and ∂τ/∂v), while values agree to machine precision. The split model
  has the same q, v, frames and inertias; `PinocchioBridge` checks at
  construction that it reproduces RNEA and the foot placements of the original.

Every Callback is stored on the bridge: CasADi keeps only a raw pointer to the
Python object, so a Function or solver built from a collected callback crashes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pinocchio as pin

from tripod_opt.model.robot import Robot

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
FD_STEP = 1e-5  # relative step for the finite-difference second derivatives (truncation ~h², rounding ~eps/h)


# --------------------------------------------------------------------------- statistics


@dataclass
class CallStats:
    """Calls, evaluated points and wall time [s] spent inside one kind of callback.

    `cached` counts the calls answered from the memo of the previous inputs (included in `calls`).
    """

    calls: int = 0
    cached: int = 0
    points: int = 0
    seconds: float = 0.0

    def add(self, points: int, seconds: float, cached: bool = False) -> None:
        self.calls += 1
        self.cached += int(cached)
        self.points += points
        self.seconds += seconds


@dataclass
class BridgeStats:
    """Time spent inside the bridge's callbacks, by derivative order; `reset()` between solves."""

    value: CallStats = field(default_factory=CallStats)
    jacobian: CallStats = field(default_factory=CallStats)
    hessian: CallStats = field(default_factory=CallStats)

    def reset(self) -> None:
        self.value, self.jacobian, self.hessian = CallStats(), CallStats(), CallStats()

    @property
    def total_seconds(self) -> float:
        return self.value.seconds + self.jacobian.seconds + self.hessian.seconds

    def by_order(self, order: int) -> CallStats:
        return (self.value, self.jacobian, self.hessian)[order]

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {name: vars(self.by_order(k)).copy() for k, name in enumerate(("value", "jacobian", "hessian"))}


# --------------------------------------------------------------------------- Pinocchio side


def split_planar_base(model: pin.Model) -> pin.Model:
    """Copy of `model` whose 3-dof composite root joint is replaced by PX → PY → RZ joints.

    Same configuration vector, inertias and frames (same frame ids); the two
    extra joints carry no body. Needed because Pinocchio's derivative
    algorithms mishandle the composite joint (module docstring).
    """
    if model.joints[1].nv != 3 or model.joints[1].shortname() != "JointModelComposite":
        raise ValueError("split_planar_base: expected a 3-dof composite root joint (model.load_robot)")
    split = pin.Model()
    split.name = model.name
    split.gravity = pin.Motion(model.gravity)
    base_x = split.addJoint(0, pin.JointModelPX(), model.jointPlacements[1], "base_x")
    base_y = split.addJoint(base_x, pin.JointModelPY(), pin.SE3.Identity(), "base_y")
    base_yaw = split.addJoint(base_y, pin.JointModelRZ(), pin.SE3.Identity(), model.names[1])
    split.appendBodyToJoint(base_yaw, model.inertias[1], pin.SE3.Identity())
    shift = base_yaw - 1
    for joint in range(2, model.njoints):
        new = split.addJoint(
            model.parents[joint] + shift, model.joints[joint], model.jointPlacements[joint], model.names[joint]
        )
        split.appendBodyToJoint(new, model.inertias[joint], pin.SE3.Identity())
    for frame in list(model.frames)[1:]:
        parent = frame.parentJoint + shift if frame.parentJoint > 0 else 0
        # append_inertia=False: the bodies' inertias were appended to their joints above
        copy = pin.Frame(frame.name, parent, frame.parentFrame, frame.placement, frame.type, frame.inertia)
        split.addFrame(copy, False)
    split.lowerPositionLimit = model.lowerPositionLimit.copy()
    split.upperPositionLimit = model.upperPositionLimit.copy()
    split.armature = model.armature.copy()  # reflected rotor inertia (robot.armature_kgm2): same dynamics
    return split


def check_same_dynamics(original: pin.Model, split: pin.Model, frame_ids: tuple[int, ...], seed: int = 0) -> None:
    """Raise if `split` does not reproduce `original`'s `pin.rnea` and frame placements at a random state."""
    rng = np.random.default_rng(seed)
    q, v, a = (rng.uniform(-1.0, 1.0, original.nv) for _ in range(3))
    d_orig, d_split = original.createData(), split.createData()
    tau_error = np.abs(pin.rnea(original, d_orig, q, v, a) - pin.rnea(split, d_split, q, v, a)).max()
    pin.framesForwardKinematics(original, d_orig, q)
    pin.framesForwardKinematics(split, d_split, q)
    place_error = max(np.abs(d_orig.oMf[f].homogeneous - d_split.oMf[f].homogeneous).max() for f in frame_ids)
    if tau_error > 1e-10 or place_error > 1e-12:
        raise ValueError(f"split base model differs: |Δτ| = {tau_error:.2e}, |Δplacement| = {place_error:.2e}")


def _cross(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """u × w along axis 2 (the 3-vector axis of (M, F, 3, ...) arrays); explicit, several times faster than np.cross."""
    u0, u1, u2 = u[:, :, 0], u[:, :, 1], u[:, :, 2]
    w0, w1, w2 = w[:, :, 0], w[:, :, 1], w[:, :, 2]
    return np.stack([u1 * w2 - u2 * w1, u2 * w0 - u0 * w2, u0 * w1 - u1 * w0], axis=2)


def _point_hessians(jac6: np.ndarray) -> np.ndarray:
    """(M, F, 3, nv, nv) second derivatives ∂²p/∂q_k∂q_l of F frame origins p (world), from their Jacobians.

    `jac6` (M, F, 6, nv) are `getFrameJacobian(..., LOCAL_WORLD_ALIGNED)`:
    rows 0–2 the origin's linear velocity, rows 3–5 the angular velocity,
    zero columns for joints not supporting the frame. For a kinematic chain
    ∂J_k/∂q_l = ω_min(k,l) × J_max(k,l) (the ancestor's axis turns the
    descendant's column; the same closed form as Pinocchio's
    `getJointKinematicHessian`), valid because joint indices increase along
    every chain and the base coordinates are Euclidean (v = q̇).
    """
    linear, angular = jac6[:, :, :3, :], jac6[:, :, 3:, :]
    cross = _cross(angular[:, :, :, :, None], linear[:, :, :, None, :])  # [m, f, :, a, b] = ω_a × J_b
    idx = np.arange(jac6.shape[-1])
    return cross[:, :, :, np.minimum.outer(idx, idx), np.maximum.outer(idx, idx)]


def _force_weighted_point_hessian(jac6: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """(M, nv, nv) Σ_i f_i · ∂²p_i/∂q² = ∂(Σ_i J_iᵀ f_i)/∂q, for world forces `forces` (M, F, 2) in the x, y plane.

    Same closed form as `_point_hessians`, contracted with f first:
    f·(ω_a × J_b) = (f × ω_a)·J_b, one batched matrix product instead of the full tensor.
    """
    m_count, n_feet, _, nv = jac6.shape
    force3 = np.zeros((m_count, n_feet, 3, 1))
    force3[:, :, :2, 0] = forces
    turned = _cross(force3, jac6[:, :, 3:, :])  # [m, f, :, a] = f × ω_a
    pairs = np.matmul(
        turned.reshape(m_count, 3 * n_feet, nv).transpose(0, 2, 1), jac6[:, :, :3, :].reshape(m_count, 3 * n_feet, nv)
    )  # [m, a, b] = Σ_f (f × ω_a)·J_b
    return np.triu(pairs) + np.swapaxes(np.triu(pairs, 1), 1, 2)


class PointModel:
    """A function evaluated independently at each of M points, with analytical Jacobians.

    Inputs are arrays (M, n_i), the output is (M, n_out). Second derivatives
    ∂²o/∂x∂y come from central differences of `jacobians` in the inputs
    `fd_inputs`; the other blocks from the symmetry ∂²o/∂x∂y = (∂²o/∂y∂x)ᵀ,
    from `exact_second_blocks`, or are structurally zero (`zero_second_blocks`).
    """

    name: str = ""
    in_names: tuple[str, ...] = ()
    in_dims: tuple[int, ...] = ()
    out_name: str = ""
    out_dim: int = 0
    fd_inputs: tuple[int, ...] = (0,)  # q
    zero_second_blocks: frozenset[tuple[int, int]] = frozenset()

    def values(self, x: list[np.ndarray]) -> np.ndarray:
        raise NotImplementedError

    def jacobians(self, x: list[np.ndarray]) -> list[np.ndarray]:
        """One (M, n_out, n_i) block per input."""
        raise NotImplementedError

    def exact_second_blocks(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """Blocks neither differenced nor obtained by symmetry (both inputs outside `fd_inputs`)."""
        return {}

    def second_block_is_zero(self, wrt_first: int, wrt_second: int) -> bool:
        return (wrt_first, wrt_second) in self.zero_second_blocks

    def second_derivatives(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """(M, n_out, n_x, n_y) blocks ∂²o/∂x∂y, keyed (x, y); all points at once."""
        blocks: dict[tuple[int, int], np.ndarray] = {}
        for y in self.fd_inputs:
            per_column = []
            for k in range(self.in_dims[y]):
                step = FD_STEP * (1.0 + np.abs(x[y][:, k]))
                plus = [xi.copy() for xi in x]
                minus = [xi.copy() for xi in x]
                plus[y][:, k] += step
                minus[y][:, k] -= step
                jac_plus, jac_minus = self.jacobians(plus), self.jacobians(minus)
                per_column.append([(jp - jm) / (2.0 * step[:, None, None]) for jp, jm in zip(jac_plus, jac_minus)])
            for wrt in range(len(x)):
                blocks[(wrt, y)] = np.stack([col[wrt] for col in per_column], axis=-1)
        others = [i for i in range(len(x)) if i not in self.fd_inputs]
        for y in others:
            for wrt in self.fd_inputs:
                blocks[(wrt, y)] = np.swapaxes(blocks[(y, wrt)], 2, 3)
        blocks.update(self.exact_second_blocks(x))
        for key in [key for key in blocks if self.second_block_is_zero(*key)]:
            del blocks[key]
        return blocks


class InverseDynamics(PointModel):
    """τ_full = rnea(q, v, a) − Σ_i J_i(q)ᵀ f_i, f_i the wall's force on foot i (world x, y) [N].

    Value: `pin.rnea` and `getFrameJacobian(LOCAL_WORLD_ALIGNED)` rows x, y.
    Jacobian: `pin.computeRNEADerivatives` (∂τ/∂q, ∂τ/∂v, M = ∂τ/∂a) minus the
    contact term's q-derivative f·∂²p/∂q² (`_force_weighted_point_hessian`); ∂τ/∂f = −Jᵀ.
    """

    name = "inverse_dynamics"
    in_names = ("q", "v", "a", "f")
    out_name = "tau"
    # τ is affine in (a, f) jointly, and M(q), J(q) do not depend on v
    zero_second_blocks = frozenset({(2, 2), (2, 3), (3, 2), (3, 3), (2, 1), (1, 2), (3, 1), (1, 3)})

    def __init__(self, model: pin.Model, foot_frame_ids: tuple[int, ...]):
        self.model, self.data, self.feet = model, model.createData(), foot_frame_ids
        self.in_dims = (model.nv, model.nv, model.nv, 2 * len(foot_frame_ids))
        self.out_dim = model.nv
        # feet frame Jacobians at the last q of `values`, reused by the Jacobian at the same x (IPOPT's next call)
        self._frame_jacobians: tuple[np.ndarray, np.ndarray] | None = None

    def _cached_frame_jacobians(self, q: np.ndarray) -> np.ndarray | None:
        cache = self._frame_jacobians
        return cache[1] if cache is not None and np.array_equal(cache[0], q) else None

    def values(self, x: list[np.ndarray]) -> np.ndarray:
        q, v, a, f = x
        model, data, feet = self.model, self.data, self.feet
        rnea, joint_jacobians, frame_jacobian = pin.rnea, pin.computeJointJacobians, pin.getFrameJacobian  # hot loop
        tau = np.empty((q.shape[0], model.nv))
        jac = np.empty((q.shape[0], len(feet), 6, model.nv))
        for tau_j, jac_j, q_j, v_j, a_j in zip(tau, jac, q, v, a):
            tau_j[:] = rnea(model, data, q_j, v_j, a_j)
            joint_jacobians(model, data, q_j)
            for i, frame in enumerate(feet):
                jac_j[i] = frame_jacobian(model, data, frame, WORLD_ALIGNED)
        self._frame_jacobians = (q.copy(), jac)
        return tau - np.einsum("mick,mic->mk", jac[:, :, :2], f.reshape(-1, len(feet), 2))

    def jacobians(self, x: list[np.ndarray]) -> list[np.ndarray]:
        q, v, a, f = x
        model, data, feet = self.model, self.data, self.feet
        derivatives, frame_jacobian = pin.computeRNEADerivatives, pin.getFrameJacobian  # hot loop
        m_count, nv = q.shape[0], model.nv
        d_q, d_v, mass = (np.empty((m_count, nv, nv)) for _ in range(3))
        jac = self._cached_frame_jacobians(q)
        if jac is not None:
            for j, (q_j, v_j, a_j) in enumerate(zip(q, v, a)):
                # returns references into `data`: copied here before the next call overwrites them
                d_q[j], d_v[j], mass[j] = derivatives(model, data, q_j, v_j, a_j)
        else:
            jac = np.empty((m_count, len(feet), 6, nv))
            for j, (q_j, v_j, a_j) in enumerate(zip(q, v, a)):
                d_q[j], d_v[j], mass[j] = derivatives(model, data, q_j, v_j, a_j)
                # computeRNEADerivatives leaves data.J and data.oMi up to date for q_j
                for i, frame in enumerate(feet):
                    jac[j, i] = frame_jacobian(model, data, frame, WORLD_ALIGNED)
        mass = np.triu(mass) + np.swapaxes(np.triu(mass, 1), 1, 2)  # Pinocchio fills the upper triangle only
        d_q -= _force_weighted_point_hessian(jac, f.reshape(m_count, len(feet), 2))
        d_f = -jac[:, :, :2, :].transpose(0, 3, 1, 2).reshape(m_count, nv, 2 * len(feet))
        return [d_q, d_v, mass, d_f]

    def exact_second_blocks(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """∂²τ/∂v² exactly: ∂τ/∂v = ∂(C(q, v) v)/∂v is linear in v, so ∂²τ/∂v∂v_k = ∂τ/∂v at (q, e_k, 0)."""
        q = x[0]
        model, data, nv = self.model, self.data, self.model.nv
        zero = np.zeros(nv)
        unit = np.eye(nv)
        out = np.empty((q.shape[0], nv, nv, nv))
        for j in range(q.shape[0]):
            for k in range(nv):
                out[j, :, :, k] = pin.computeRNEADerivatives(model, data, q[j], unit[k], zero)[1]
        return {(1, 1): out}


# --------------------------------------------------------------------------- CasADi side


def _block_diagonal(n_points: int, n_rows: int, n_cols: int) -> ca.Sparsity:
    """Sparsity of an (n_rows·M × n_cols·M) matrix with dense n_rows × n_cols blocks on the diagonal."""
    return ca.kron(ca.Sparsity.diag(n_points), ca.Sparsity.dense(n_rows, n_cols))


def _second_order_sparsity(n_points: int, n_out: int, n_x: int, n_y: int, numel_rows: bool) -> ca.Sparsity:
    """Pattern of ∂vec(J_x)/∂y, J_x the block-diagonal Jacobian of the output w.r.t. x.

    Rows index J_x's elements column-major over its full shape (`numel_rows`,
    the layout of a Jacobian function's output) or its nonzeros (the layout of
    `get_jac_sparsity`). Nonzeros come in the order [point][k of y][c of x][r of output].
    """
    j, k, c, r = np.ix_(np.arange(n_points), np.arange(n_y), np.arange(n_x), np.arange(n_out))
    if numel_rows:
        rows = (j * n_out + r) + (j * n_x + c) * (n_out * n_points)
    else:
        rows = (j * n_x + c) * n_out + r
    cols = j * n_y + k
    rows, cols = np.broadcast_arrays(rows, cols)
    n_rows = n_out * n_points * n_x * n_points if numel_rows else n_out * n_x * n_points
    return ca.Sparsity.triplet(n_rows, n_y * n_points, rows.ravel().tolist(), cols.ravel().tolist())


class PointwiseCallback(ca.Callback):
    """A `PointModel` at M points as a CasADi function; `order` 0 = value, 1 = Jacobian, 2 = its Jacobian.

    Order 0: inputs (n_i × M), output (n_out × M).
    Order 1 (CasADi's Jacobian layout): inputs as order 0 plus the nominal
    output (unused, empty); one block-diagonal output ∂o/∂x_i per input.
    Order 2: inputs as order 1 plus the nominal Jacobians (empty); outputs
    ∂vec(∂o/∂x)/∂y for each Jacobian x and each order-1 input y.
    """

    def __init__(
        self,
        name: str,
        point_model: PointModel,
        n_points: int,
        stats: BridgeStats,
        order: int = 0,
        hessian: bool = True,
        in_names: list[str] | None = None,
        out_names: list[str] | None = None,
    ):
        ca.Callback.__init__(self)
        self.point_model, self.n_points, self.stats = point_model, n_points, stats
        self.order, self.hessian = order, hessian
        self.children: list[PointwiseCallback] = []  # derivative callbacks: must live as long as this one
        self._memo: tuple[list[np.ndarray], list[np.ndarray | None]] | None = None
        pm, n_inputs = point_model, len(point_model.in_dims)
        self._in_sparsity = [ca.Sparsity.dense(n, n_points) for n in pm.in_dims]
        if order >= 1:
            self._in_sparsity.append(ca.Sparsity(pm.out_dim, n_points))
        if order == 0:
            self._out_sparsity = [ca.Sparsity.dense(pm.out_dim, n_points)]
        else:
            jac_sparsity = [_block_diagonal(n_points, pm.out_dim, n) for n in pm.in_dims]
        if order == 1:
            self._out_sparsity = jac_sparsity
        if order == 2:
            self._in_sparsity += [ca.Sparsity(s.size1(), s.size2()) for s in jac_sparsity]
            self._second_pairs: list[tuple[int, int | None]] = [
                (x, y) for x in range(n_inputs) for y in [*range(n_inputs), None]
            ]
            self._out_sparsity = [self._second_sparsity(x, y, numel_rows=True) for x, y in self._second_pairs]
        self._in_names = in_names or [*pm.in_names, *(f"i{k}" for k in range(n_inputs, len(self._in_sparsity)))]
        self._out_names = out_names or [pm.out_name if order == 0 else f"o{k}" for k in range(len(self._out_sparsity))]
        self.construct(name, {})

    def _second_sparsity(self, x: int, y: int | None, numel_rows: bool) -> ca.Sparsity:
        pm, m = self.point_model, self.n_points
        if y is None or pm.second_block_is_zero(x, y):
            n_rows = pm.out_dim * m * pm.in_dims[x] * (m if numel_rows else 1)
            return ca.Sparsity(n_rows, (pm.in_dims[y] if y is not None else pm.out_dim) * m)
        return _second_order_sparsity(m, pm.out_dim, pm.in_dims[x], pm.in_dims[y], numel_rows)

    # ---- CasADi interface
    def get_n_in(self) -> int:
        return len(self._in_sparsity)

    def get_n_out(self) -> int:
        return len(self._out_sparsity)

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self._in_sparsity[i]

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._out_sparsity[i]

    def get_name_in(self, i: int) -> str:
        return self._in_names[i]

    def get_name_out(self, i: int) -> str:
        return self._out_names[i]

    def has_jac_sparsity(self, oind: int, iind: int) -> bool:
        return True

    def get_jac_sparsity(self, oind: int, iind: int, symmetric: bool) -> ca.Sparsity:
        """Pattern of ∂(output oind nonzeros)/∂(input iind nonzeros): block diagonal over points."""
        pm, m, n_inputs = self.point_model, self.n_points, len(self.point_model.in_dims)
        n_out_nz = self._out_sparsity[oind].nnz()
        if iind >= n_inputs:  # nominal outputs: not read
            return ca.Sparsity(n_out_nz, self._in_sparsity[iind].nnz())
        if self.order == 0:
            return _block_diagonal(m, pm.out_dim, pm.in_dims[iind])
        if self.order == 1:
            return self._second_sparsity(oind, iind, numel_rows=False)
        # third derivatives are not provided, but the dependence is still point by point
        return ca.kron(ca.Sparsity.diag(m), ca.Sparsity.dense(n_out_nz // m, pm.in_dims[iind]))

    def has_jacobian(self) -> bool:
        return self.order == 0 or (self.order == 1 and self.hessian)

    def get_jacobian(self, name: str, inames: list[str], onames: list[str], opts: dict) -> ca.Function:
        child = PointwiseCallback(
            name, self.point_model, self.n_points, self.stats, self.order + 1, self.hessian, inames, onames
        )
        self.children.append(child)
        return child

    def has_eval_buffer(self) -> bool:
        return True

    def _evaluate(self, x: list[np.ndarray]) -> list[np.ndarray | None]:
        """Every output's nonzeros, flat, in CasADi's column-major order (None: structurally empty)."""
        pm = self.point_model
        if self.order == 0:
            return [pm.values(x).ravel()]
        if self.order == 1:  # block-diagonal nonzeros: [point][column][row]
            return [np.ascontiguousarray(block.transpose(0, 2, 1)).ravel() for block in pm.jacobians(x)]
        blocks = pm.second_derivatives(x)  # nonzero order [point][k of y][c of x][r of output]
        return [
            np.ascontiguousarray(blocks[pair].transpose(0, 3, 2, 1)).ravel() if pair in blocks else None
            for pair in self._second_pairs
        ]

    def eval_buffer(self, arg: list[memoryview | None], res: list[memoryview | None]) -> int:
        start = time.perf_counter()
        pm, m = self.point_model, self.n_points
        # column-major n × M buffers are row-major M × n arrays: row j = point j; None = structurally zero input
        x = [
            np.zeros((m, n)) if arg[i] is None else np.frombuffer(arg[i], dtype=np.float64).reshape(m, n)
            for i, n in enumerate(pm.in_dims)
        ]
        # None = output not requested
        out = [None if r is None or len(r) == 0 else np.frombuffer(r, dtype=np.float64) for r in res]
        if all(o is None for o in out):
            return 0
        # IPOPT evaluates f, g, ∇f and ∂g at the same x through separate CasADi functions: memoise the last inputs
        hit = self._memo is not None and all(np.array_equal(xi, mi) for xi, mi in zip(x, self._memo[0]))
        if not hit:
            self._memo = ([xi.copy() for xi in x], self._evaluate(x))
        for o, result in zip(out, self._memo[1]):
            if o is not None and result is not None:
                o[:] = result
        self.stats.by_order(self.order).add(m, time.perf_counter() - start, cached=hit)
        return 0


# --------------------------------------------------------------------------- public API


class PinocchioBridge:
    """Named CasADi functions of the robot's Pinocchio model, evaluated at M points (one column per point).

    All functions map (n × M) inputs to (n_out × M) outputs column by column,
    with exact block-diagonal Jacobians; with `hessian=True` their Jacobians
    are differentiable too (IPOPT's exact Hessian), else use IPOPT's
    `hessian_approximation = limited-memory`. Functions are cached per M and
    the bridge owns every callback: keep the bridge alive as long as any
    Function or solver built from it.
    """

    def __init__(self, robot: Robot, hessian: bool = True):
        self.robot = robot
        self.hessian = hessian
        self.model = split_planar_base(robot.model)  # derivative-safe copy; robot.model is not touched
        check_same_dynamics(robot.model, self.model, robot.foot_frame_ids)
        self.stats = BridgeStats()
        self._callbacks: dict[tuple[str, int], PointwiseCallback] = {}

    @property
    def total_mass_kg(self) -> float:
        return self.robot.total_mass_kg

    def _function(self, point_model_type: type, n_points: int, *args: object) -> PointwiseCallback:
        key = (point_model_type.name, n_points)
        if n_points < 1:
            raise ValueError(f"n_points must be ≥ 1, got {n_points}")
        if key not in self._callbacks:
            point_model = point_model_type(self.model, *args)
            self._callbacks[key] = PointwiseCallback(
                f"{point_model.name}_{n_points}", point_model, n_points, self.stats, hessian=self.hessian
            )
        return self._callbacks[key]

    def inverse_dynamics(self, n_points: int) -> ca.Function:
        """(q, v, a, f) → τ_full (9 × M): rnea(q, v, a) − Σ_i J_foot_i(q)ᵀ f_i [N, N·m].

        f rows fx1, fy1, fx2, fy2, fx3, fy3: world-frame force of the wall on foot i [N].
        """
        return self._function(InverseDynamics, n_points, self.robot.foot_frame_ids)
