"""Pinocchio dynamics inside CasADi: callbacks with analytical derivatives (the reference route).

The PyPI `pin` wheel ships no `pinocchio.casadi`, so CasADi reaches Pinocchio through `casadi.Callback`
objects; this module is the only place that knows how. The numbers come from `model.point_dynamics`
(τ_full and its analytical Jacobian at M points) and `model.native` (exact second derivatives from the
C++ library, finite differences of the analytical Jacobians without it). The default route
(`ocp.lifted`) calls those point models directly; this one lets CasADi differentiate its MX graph
through them, kept as the reference.

Design, and why:

- One callback takes all M collocation points at once (inputs n×M, one column per point) and loops
  over them inside: a CasADi callback call costs ≈25 µs by itself, a Pinocchio call ≈1.5–5 µs, so one
  call per point would be dominated by the overhead. Callbacks use `eval_buffer` (raw column-major
  nonzero buffers, no DM allocation).
- Jacobians are block diagonal over points (column j of the inputs only acts on column j of the
  outputs); both the Jacobian callbacks' output sparsity and `get_jac_sparsity` say so, so CasADi's
  sparsity propagation (and IPOPT) see it.
- Second derivatives (option `hessian=True`): the Jacobian callback has its own Jacobian, from the
  point model's second derivatives; blocks that vanish (τ is affine in a and f) are structurally zero.
- Each callback memoises its last inputs and outputs: IPOPT evaluates f, g, ∇f and ∂g at the same x
  through separate CasADi functions, so most value calls repeat the previous one.
- The point models use a copy of the robot's model with the planar base split into three single-axis
  joints (`point_dynamics.split_planar_base`): Pinocchio 4.1's `computeRNEADerivatives` is wrong for
  the composite root joint; `PinocchioBridge` checks at construction that the copy reproduces RNEA and
  the foot placements of the original.

Every Callback is stored on the bridge: CasADi keeps only a raw pointer to the Python object, so a
Function or solver built from a collected callback crashes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tripod_opt.model.native import SecondOrderInverseDynamics
from tripod_opt.model.point_dynamics import InverseDynamics, PointModel, check_same_dynamics, split_planar_base
from tripod_opt.model.robot import Robot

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
        self._point_model: PointModel | None = None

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

    def point_model(self) -> PointModel:
        """The per-point inverse dynamics itself (values, Jacobians, second derivatives) on NumPy arrays,
        for code that assembles its own derivatives (`lifted.py`): exact second derivatives when the
        C++ library is built (`rnea_second_order`), else finite differences of the analytical Jacobians."""
        if self._point_model is None:
            self._point_model = SecondOrderInverseDynamics(self.model, self.robot.foot_frame_ids)
        return self._point_model

    def inverse_dynamics(self, n_points: int) -> ca.Function:
        """(q, v, a, f) → τ_full (9 × M): rnea(q, v, a) − Σ_i J_foot_i(q)ᵀ f_i [N, N·m].

        f rows fx1, fy1, fx2, fy2, fx3, fy3: world-frame force of the wall on foot i [N].
        """
        return self._function(InverseDynamics, n_points, self.robot.foot_frame_ids)
