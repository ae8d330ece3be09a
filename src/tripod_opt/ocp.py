"""The gait OCP: one cycle, direct collocation, dynamics from Pinocchio through the bridge.

What is optimised (see docs/optimisation.md for the equations):

- the *channels*: the trunk pose (x_b, y_b, θ_b) over the whole cycle when
  the trunk is ``free`` (the paper's line when it is ``paper``), and the two
  joint angles of each swing leg over its swing phase, each a piecewise
  polynomial of the transcription (`transcription.ChannelGrid`);
- the stance legs are not variables: their angles are the closed-form IK of
  their footholds (paper eq. 2–3) and their rates follow from eq. (1), so a
  stance foot cannot slip at any time, on any grid;
- the contact forces λ of the stance feet at every constraint point.

At the constraint points (uniform `points_per_interval` per interval, which
include the collocation knots) the full (q, v, a) are assembled, the bridge
gives τ_full = rnea − Σ Jᵀλ, and the constraint families of
`constraints.py` and cost terms of `costs.py` are imposed.

Scaling (DESIGN.md "Numerical notes"): decision variables are stored in units
of 1 cm, 0.1 rad (trunk yaw), 1 rad (joints) and the robot's weight (forces);
every constraint row is divided by its physical scale; the objective is
divided by its value at the warm start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tripod_opt import constraints as cons
from tripod_opt import costs
from tripod_opt.baseline import baseline_trajectory
from tripod_opt.bridge import PinocchioBridge
from tripod_opt.config import Config
from tripod_opt.dynamics import analyse_torques
from tripod_opt.gait import Gait, Phase
from tripod_opt.kinematics import ik_core, rates_core
from tripod_opt.model import BASE_DOF, Robot
from tripod_opt.trajectory import Trajectory, phase_labels
from tripod_opt.transcription import ChannelGrid, Scheme, simpson_weights

TRUNK_SCALE = np.array([0.01, 0.01, 0.1])  # m, m, rad
SWING_SCALE = np.array([1.0, 1.0])  # rad
ELASTIC_PENALTY = 1e3  # per unit of scaled slack, against an objective normalised to ≈ 1
HARD_FAMILIES = ("dynamics",)  # physics: never relaxed by the elastic diagnosis
DEFAULT_IPOPT = {
    "max_iter": 1000,
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "print_level": 5,
    "print_frequency_iter": 10,
    "sb": "yes",
    "mu_strategy": "adaptive",
}


@dataclass
class _Variables:
    """Decision variables as named scaled matrices, collected in order."""

    syms: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)
    init: list = field(default_factory=list)

    def add(self, name: str, shape: tuple[int, int], lower, upper, init) -> ca.MX:
        sym = ca.MX.sym(name, *shape)
        for store, value in ((self.lower, lower), (self.upper, upper), (self.init, init)):
            store.append(np.broadcast_to(np.asarray(value, dtype=float), shape).ravel(order="F"))
        self.syms.append(sym)
        return sym

    def vector(self) -> ca.MX:
        return ca.vertcat(*[ca.vec(s) for s in self.syms])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.concatenate(self.lower), np.concatenate(self.upper), np.concatenate(self.init)


@dataclass(frozen=True)
class Channel:
    grid: ChannelGrid
    scale: np.ndarray  # (nz,) physical unit of one scaled entry (per s and s² for v and a)
    sym: ca.MX  # (nz, n_cols) scaled

    @property
    def phys(self) -> ca.MX:
        return ca.DM(self.scale) * self.sym

    def at(self, times: np.ndarray) -> tuple[ca.MX, ca.MX, ca.MX]:
        x = self.phys
        return tuple(x @ sparse_dm(c) for c in self.grid.coefficients(times))


@dataclass(frozen=True)
class OcpResult:
    status: str
    success: bool
    iterations: int
    solve_time_s: float
    bridge_time_s: float
    cost_terms: dict[str, float]
    objective: float
    x: np.ndarray  # scaled optimal decision vector
    worst_violation: dict[str, float]  # per family: max physical violation at the constraint points
    start: str


def sparse_dm(matrix: np.ndarray) -> ca.DM:
    """A CasADi DM holding only the structural non-zeros of `matrix` (keeps the NLP sparse)."""
    rows, cols = np.nonzero(matrix)
    return ca.DM.triplet(rows.tolist(), cols.tolist(), matrix[rows, cols].tolist(), *matrix.shape)


def _phase_point_times(phase: Phase, n: int, per_interval: int) -> np.ndarray:
    """Uniform constraint points of a phase, both ends included."""
    return phase.start_s + phase.duration_s * np.arange(n * per_interval + 1) / (n * per_interval)


def _assemble_function(robot: Robot, phase: Phase, knee_branch) -> ca.Function:
    """SX map (trunk pose/rate/acc, swing q/v/a) → full (q, v, a) of one point, stance legs by IK."""
    pose, pose_d, pose_dd = (ca.SX.sym(n, 3) for n in ("pose", "pose_d", "pose_dd"))
    sq, sv, sa = (ca.SX.sym(n, 2) for n in ("swing_q", "swing_v", "swing_a"))
    q, v, a = [pose], [pose_d], [pose_dd]
    for i, leg in enumerate(robot.legs):
        if phase.swing_leg == i + 1:
            q.append(sq)
            v.append(sv)
            a.append(sa)
            continue
        foot = phase.footholds_start_m[i]
        q2, q3 = ik_core(leg, ca.vertsplit(pose), (float(foot[0]), float(foot[1])), knee_branch[i])
        qd2, qd3, qdd2, qdd3 = rates_core(leg, ca.vertsplit(pose), ca.vertsplit(pose_d), ca.vertsplit(pose_dd), q2, q3)
        q.append(ca.vertcat(q2, q3))
        v.append(ca.vertcat(qd2, qd3))
        a.append(ca.vertcat(qdd2, qdd3))
    return ca.Function(f"assemble_phase{phase.index}", [pose, pose_d, pose_dd, sq, sv, sa],
                       [ca.vertcat(*q), ca.vertcat(*v), ca.vertcat(*a)])


class GaitOcp:
    """Build the NLP for `gait` from `cfg.ocp`; `solve()` runs IPOPT; `trajectory()` resamples.

    With `elastic=True` every row of the switchable constraint families gets
    a pair of penalised slacks (the infeasibility diagnosis of issue 5).
    """

    def __init__(self, robot: Robot, gait: Gait, cfg: Config, bridge: PinocchioBridge | None = None,
                 elastic: bool = False):
        self.robot, self.gait, self.cfg = robot, gait, cfg
        self.ocp = cfg.ocp
        self.scheme = Scheme(self.ocp.scheme)
        self.elastic = elastic
        self.points_per_interval = self.ocp.points_per_interval
        self.bridge = bridge or PinocchioBridge(robot, hessian=self.ocp.hessian == "exact")
        self.free_trunk = self.ocp.trunk.mode == "free"
        self._build()

    # --- building ---------------------------------------------------------------------------

    def _node_times(self, phase: Phase) -> np.ndarray:
        return np.linspace(phase.start_s, phase.end_s, self.ocp.nodes_per_phase + 1)

    def _warm_motion(self, times: np.ndarray, left: bool) -> Trajectory:
        """The baseline (the paper's scheme) on this schedule at `times`; `left` takes the phase ending at a switch."""
        t = np.clip(times - (1e-9 if left else 0.0), 0.0, self.gait.cycle_s)
        return baseline_trajectory(self.robot, self.gait, self.cfg.robot.knee_branch, self.cfg.baseline.blend_fraction,
                          t=t)

    def _channel_init(self, grid: ChannelGrid, rows: slice, scale: np.ndarray, left_end: bool) -> np.ndarray:
        nodes, inner = grid.knot_times()
        x = np.zeros((scale.size, grid.n_cols))
        at_nodes = self._warm_motion(nodes, left=False)
        if left_end:  # a swing channel ends at touch-down: the swing leg's own (left-sided) values
            end = self._warm_motion(nodes[-1:], left=True)
            for name in ("q", "v", "a"):
                getattr(at_nodes, name)[-1] = getattr(end, name)[0]
        mid = self._warm_motion(inner, left=False) if inner.size else None
        n = grid.n_intervals
        x[:, [grid.col_q(k) for k in range(n + 1)]] = at_nodes.q[:, rows].T
        x[:, [grid.col_v(k) for k in range(n + 1)]] = at_nodes.v[:, rows].T
        x[:, [grid.col_a(k) for k in range(n + 1)]] = at_nodes.a[:, rows].T
        if mid is not None:
            cols = [grid.col_interior(k, j) for k in range(n) for j in range(self.scheme.n_interior)]
            x[:, cols] = mid.a[:, rows].T
        return x / scale[:, None]

    def _channel(self, vars_: _Variables, name: str, grid: ChannelGrid, scale: np.ndarray, rows: slice,
                 lower: np.ndarray, upper: np.ndarray, left_end: bool) -> Channel:
        init = self._channel_init(grid, rows, scale, left_end)
        sym = vars_.add(name, init.shape, lower / scale[:, None], upper / scale[:, None], init)
        return Channel(grid, scale, sym)

    def _trunk_bounds(self, grid: ChannelGrid) -> tuple[np.ndarray, np.ndarray]:
        tr = self.ocp.trunk
        lo = np.full((3, grid.n_cols), -np.inf)
        hi = np.full((3, grid.n_cols), np.inf)
        nodes = [grid.col_q(k) for k in range(grid.n_intervals + 1)]
        y_line = np.array([self.gait.paper_trunk(t)[0][1] for t in grid.node_times])
        lo[0, nodes], hi[0, nodes] = tr.x_bounds_m
        lo[1, nodes], hi[1, nodes] = y_line + tr.y_offset_bounds_m[0], y_line + tr.y_offset_bounds_m[1]
        lo[2, nodes], hi[2, nodes] = tr.yaw_bounds_rad
        return lo, hi

    def _swing_bounds(self, grid: ChannelGrid, leg: int) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full((2, grid.n_cols), -np.inf)
        hi = np.full((2, grid.n_cols), np.inf)
        j = slice(2 * (leg - 1), 2 * leg)
        n = grid.n_intervals + 1
        q_cols = [grid.col_q(k) for k in range(n)]
        v_cols = [grid.col_v(k) for k in range(n)]
        if self.ocp.constraints.joint_limits:
            lo[:, q_cols] = self.robot.q_lower[j, None]
            hi[:, q_cols] = self.robot.q_upper[j, None]
        if self.ocp.constraints.velocity_limits:
            lo[:, v_cols] = -self.robot.v_max[j, None]
            hi[:, v_cols] = self.robot.v_max[j, None]
        return lo, hi

    def _build(self) -> None:
        gait, robot, ocp = self.gait, self.robot, self.ocp
        vars_ = _Variables()
        weight = robot.weight_N
        self.channels: dict[str, Channel] = {}
        if self.free_trunk:
            node_times = np.unique(np.concatenate([self._node_times(p) for p in gait.phases]))
            grid = ChannelGrid(self.scheme, node_times)
            lo, hi = self._trunk_bounds(grid)
            self.channels["trunk"] = self._channel(vars_, "trunk", grid, TRUNK_SCALE, slice(0, 3), lo, hi, False)
        for phase in gait.swing_phases:
            grid = ChannelGrid(self.scheme, self._node_times(phase))
            rows = slice(BASE_DOF + 2 * (phase.swing_leg - 1), BASE_DOF + 2 * phase.swing_leg)
            lo, hi = self._swing_bounds(grid, phase.swing_leg)
            self.channels[f"swing{phase.index}"] = self._channel(vars_, f"swing_phase{phase.index}", grid,
                                                                 SWING_SCALE, rows, lo, hi, True)

        q_cols, v_cols, a_cols, f_cols = [], [], [], []
        t_all, phase_all, swing_node, swing_node_any = [], [], [], []
        for phase in gait.phases:
            times = _phase_point_times(phase, ocp.nodes_per_phase, self.points_per_interval)
            m = times.size
            if self.free_trunk:
                pose, pose_d, pose_dd = self.channels["trunk"].at(times)
            else:
                line = [gait.paper_trunk(t) for t in times]
                pose, pose_d, pose_dd = (ca.DM(np.array([x[i] for x in line]).T) for i in range(3))
            if phase.is_swing:
                sq, sv, sa = self.channels[f"swing{phase.index}"].at(times)
            else:
                sq = sv = sa = ca.DM.zeros(2, m)
            assemble = _assemble_function(robot, phase, self.cfg.robot.knee_branch).map(m)
            q, v, a = assemble(pose, pose_d, pose_dd, sq, sv, sa)
            q_cols.append(q)
            v_cols.append(v)
            a_cols.append(a)
            warm = self._warm_motion(times, left=False)
            warm_left = self._warm_motion(times[-1:], left=True)
            warm_forces = analyse_torques(robot, warm).contact_forces
            warm_forces[-1] = analyse_torques(robot, warm_left).contact_forces[0]
            rows = []
            for i in range(3):
                if phase.swing_leg == i + 1:
                    rows.append(ca.DM.zeros(2, m))
                else:
                    init = warm_forces[:, i, :].T / weight
                    lam = vars_.add(f"force_phase{phase.index}_foot{i + 1}", (2, m), -np.inf, np.inf, init)
                    rows.append(weight * lam)
            f_cols.append(ca.vertcat(*rows))
            t_all.append(times)
            phase_all.append(np.full(m, phase.index))
            k = np.arange(m)
            swing_node.append((k % self.points_per_interval == 0) & phase.is_swing)
            swing_node_any.append(k % self.points_per_interval == 0)

        self.t = np.concatenate(t_all)
        self.point_phase = np.concatenate(phase_all)
        q, v, a, forces = (ca.hcat(c) for c in (q_cols, v_cols, a_cols, f_cols))
        tau_full = self.bridge.inverse_dynamics(self.t.size)(q, v, a, forces)
        swing = np.array([gait.phases[p].swing_leg for p in self.point_phase])
        footholds = np.stack([gait.phases[p].footholds_end_m for p in self.point_phase])
        trunk = self.channels.get("trunk")
        ends = None
        if trunk is not None:
            p, pv, _ = trunk.at(np.array([0.0, gait.cycle_s]))
            ends = ((p[:, 0], pv[:, 0]), (p[:, 1], pv[:, 1]))
        trunk_buffer = np.array([ocp.zmp_buffer_m, ocp.zmp_buffer_m, ocp.limit_buffer_rad])
        self.points = cons.PointSet(
            robot=robot, gait=gait, q=q, v=v, a=a, tau_full=tau_full, forces=forces, t=self.t,
            phase=self.point_phase, swing_leg=swing, on_swing_node=np.concatenate(swing_node), footholds=footholds,
            trunk_start=None if ends is None else ends[0], trunk_end=None if ends is None else ends[1],
            zmp_margin_m=self.cfg.stability.zmp_margin_m + ocp.zmp_buffer_m, reach_epsilon_m=self.cfg.reach.epsilon_m,
            limit_buffer_rad=ocp.limit_buffer_rad,
            # between the nodes the bounds are tightened by the same buffers as the ZMP and the joint limits
            trunk_bounds=None if trunk is None else (
                np.array([ocp.trunk.x_bounds_m[0], ocp.trunk.y_offset_bounds_m[0], ocp.trunk.yaw_bounds_rad[0]])
                + trunk_buffer,
                np.array([ocp.trunk.x_bounds_m[1], ocp.trunk.y_offset_bounds_m[1], ocp.trunk.yaw_bounds_rad[1]])
                - trunk_buffer,
                np.array([gait.paper_trunk(t)[0][1] for t in self.t])),
            on_trunk_node=np.concatenate(swing_node_any),
        )

        # constraint rows: collocation continuity (always), then the enabled families
        g, lbg, ubg = [], [], []
        for ch in self.channels.values():
            dq, dv = ch.grid.continuity()
            for d in (dq, dv):
                g.append(ca.vec(ch.sym @ sparse_dm(d)))
                lbg.append(np.zeros(d.shape[1] * ch.scale.size))
                ubg.append(np.zeros(d.shape[1] * ch.scale.size))
        self.blocks: list[cons.ConstraintBlock] = []
        for family, builder in cons.FAMILIES.items():
            if getattr(ocp.constraints, family):
                self.blocks.extend(builder(self.points))
        slack_penalty = ca.MX(0)
        self._slacks = []
        for block in self.blocks:
            row = block.expr / ca.DM(block.scale)
            lo, hi = block.lower / block.scale, block.upper / block.scale
            if not self.elastic or block.family in HARD_FAMILIES:
                g.append(row)
                lbg.append(lo)
                ubg.append(hi)
                continue
            # one slack per (block, phase): the least uniform relaxation that makes the phase feasible
            phases = np.unique(block.phase)
            slack = vars_.add(f"slack_{block.family}", (phases.size, 1), 0.0, np.inf, 0.0)
            pick = sparse_dm((block.phase[:, None] == phases[None, :]).astype(float))
            spread = pick @ slack
            g += [row + spread, row - spread]
            lbg += [lo, np.full(lo.size, -np.inf)]
            ubg += [np.full(hi.size, np.inf), hi]
            slack_penalty = slack_penalty + ca.sum1(slack)
            self._slacks.append((block, phases, slack))

        # objective: named weighted terms
        weights = np.concatenate([
            _phase_quadrature(p.duration_s, ocp.nodes_per_phase, self.points_per_interval) for p in gait.phases
        ])
        self.terms: dict[str, ca.MX] = {
            name: fn(self.points, weights) for name, fn in costs.INTEGRAL_TERMS.items()
            if getattr(ocp.weights, name) > 0
        }
        if ocp.weights.peak_tau > 0:
            peak = vars_.add("peak_tau", (1, 1), 0.0, np.inf, float(np.max(robot.tau_max)) / 0.01) * 0.01
            self.terms["peak_tau"] = peak
            tau = self.points.tau
            g.append(ca.vec(ca.vertcat(peak - tau, peak + tau)) / 0.01)
            n = 2 * int(tau.numel())
            lbg.append(np.zeros(n))
            ubg.append(np.full(n, np.inf))
        objective = sum((getattr(ocp.weights, name) * term for name, term in self.terms.items()), ca.MX(0))

        self.x = vars_.vector()
        self.lbx, self.ubx, self.x0 = vars_.arrays()
        self.g = ca.vertcat(*g)
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        self._objective_raw = objective
        self._terms_fn = ca.Function("terms", [self.x], [ca.vertcat(*self.terms.values())])
        scale_f = float(ca.Function("f0", [self.x], [objective])(self.x0))
        self.objective_scale = 1.0 / scale_f if scale_f > 0 else 1.0
        self.f = objective * self.objective_scale
        if self.elastic:
            self.f = 1e-3 * self.f + ELASTIC_PENALTY * slack_penalty
        self._blocks_fn = ca.Function("blocks", [self.x], [b.expr for b in self.blocks]) if self.blocks else None

    # --- solving ----------------------------------------------------------------------------

    def ipopt_options(self) -> dict:
        opts = dict(DEFAULT_IPOPT)
        if self.ocp.hessian == "limited-memory":
            opts["hessian_approximation"] = "limited-memory"
        opts.update(self.ocp.ipopt)
        return opts

    def solve(self) -> OcpResult:
        options = self.ipopt_options()
        solver = ca.nlpsol("gait_ocp", "ipopt", {"x": self.x, "f": self.f, "g": self.g},
                           {"ipopt": options, "error_on_fail": False, "print_time": options["print_level"] > 0})
        self.bridge.stats.reset()
        start = time.perf_counter()
        sol = solver(x0=self.x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        elapsed = time.perf_counter() - start
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        x = np.array(sol["x"]).ravel()
        return OcpResult(
            status=status,
            success=status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
            iterations=int(stats.get("iter_count", -1)),
            solve_time_s=elapsed,
            bridge_time_s=self.bridge.stats.total_seconds,
            cost_terms=self.cost_terms(x),
            objective=float(sol["f"]),
            x=x,
            worst_violation=self.violations(x),
            start=self.ocp.start,
        )

    def cost_terms(self, x: np.ndarray) -> dict[str, float]:
        values = np.array(self._terms_fn(x)).ravel()
        return {name: float(v) for name, v in zip(self.terms, values)}

    def block_values(self, x: np.ndarray) -> list[np.ndarray]:
        if self._blocks_fn is None:
            return []
        out = self._blocks_fn(x)
        out = out if isinstance(out, (list, tuple)) else [out]
        return [np.array(v).ravel() for v in out]

    def violations(self, x: np.ndarray) -> dict[str, float]:
        """Largest physical bound violation per family at the constraint points (0 when satisfied)."""
        worst: dict[str, float] = {}
        for block, value in zip(self.blocks, self.block_values(x)):
            excess = np.maximum(block.lower - value, value - block.upper)
            worst[block.family] = max(worst.get(block.family, 0.0), float(np.max(excess, initial=0.0)), 0.0)
        return worst

    def slacks(self, x: np.ndarray) -> list[tuple[cons.ConstraintBlock, np.ndarray, np.ndarray]]:
        """Elastic mode: (block, phases, scaled slack per phase) for every block."""
        if not self._slacks:
            return []
        fn = ca.Function("slacks", [self.x], [s for _, _, s in self._slacks])
        values = fn(x)
        values = values if isinstance(values, (list, tuple)) else [values]
        return [(block, phases, np.array(v).ravel()) for (block, phases, _), v in zip(self._slacks, values)]

    # --- the solution as a trajectory -------------------------------------------------------

    def channel_values(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Physical (nz, n_cols) matrix of every channel at the decision vector x."""
        fn = ca.Function("channels", [self.x], [ch.phys for ch in self.channels.values()])
        out = fn(x)
        out = out if isinstance(out, (list, tuple)) else [out]
        return {name: np.array(v) for name, v in zip(self.channels, out)}

    def trajectory(self, x: np.ndarray, t: np.ndarray) -> Trajectory:
        """The motion at times t, interpolated exactly as the transcription defines it."""
        values = self.channel_values(x)
        phase_idx, swing, footholds = phase_labels(self.gait, t)
        q = np.zeros((t.size, 9))
        v = np.zeros_like(q)
        a = np.zeros_like(q)
        if self.free_trunk:
            cq, cv, ca_ = self.channels["trunk"].grid.coefficients(t)
            x_tr = values["trunk"]
            q[:, :3], v[:, :3], a[:, :3] = (x_tr @ cq).T, (x_tr @ cv).T, (x_tr @ ca_).T
        else:
            for k, tk in enumerate(t):
                q[k, :3], v[k, :3], a[k, :3] = self.gait.paper_trunk(tk)
        for phase in self.gait.phases:
            rows = np.flatnonzero(phase_idx == phase.index)
            if rows.size == 0:
                continue
            if phase.is_swing:
                ch = self.channels[f"swing{phase.index}"]
                cq, cv, ca_ = ch.grid.coefficients(t[rows])
                x_sw = values[f"swing{phase.index}"]
                j = slice(BASE_DOF + 2 * (phase.swing_leg - 1), BASE_DOF + 2 * phase.swing_leg)
                q[rows, j], v[rows, j], a[rows, j] = (x_sw @ cq).T, (x_sw @ cv).T, (x_sw @ ca_).T
            for i, leg in enumerate(self.robot.legs):
                if phase.swing_leg == i + 1:
                    continue
                foot = phase.footholds_start_m[i]
                j = slice(BASE_DOF + 2 * i, BASE_DOF + 2 * i + 2)
                for k in rows:
                    q2, q3 = ik_core(leg, q[k, :3], foot, self.cfg.robot.knee_branch[i])
                    rates = rates_core(leg, q[k, :3], v[k, :3], a[k, :3], q2, q3)
                    q[k, j] = (q2, q3)
                    v[k, j] = rates[:2]
                    a[k, j] = rates[2:]
        return Trajectory(t=np.asarray(t, float), q=q, v=v, a=a, phase=phase_idx, swing_leg=swing,
                          footholds=footholds)


def _phase_quadrature(duration_s: float, n_intervals: int, per_interval: int) -> np.ndarray:
    """Composite Simpson weights over a phase's constraint points (interval ends shared)."""
    h = duration_s / n_intervals
    w_int = simpson_weights(per_interval, h)
    w = np.zeros(n_intervals * per_interval + 1)
    for k in range(n_intervals):
        w[k * per_interval : (k + 1) * per_interval + 1] += w_int
    return w
