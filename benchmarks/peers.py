"""The headline gait solved twice: by this package (collocation, IPOPT) and by Crocoddyl (shooting, mim-solvers CSQP).

Run: `make peers` (builds `.venv-peers` with the `peers` extra), or
`.venv-peers/bin/python benchmarks/peers.py [CONFIG] [--runs baseline:1,ours:1,ours:2] [--max-iter 60] [--quick]`
(default config `experiments/optimal_gait.toml`; a full run takes about 3 minutes on 2 cores).

One run solves ours (IPOPT from the baseline), then Crocoddyl's problem from the same baseline
and from our optimum (`--runs`: START:D, with dt = h / (points_per_interval · D)). It prints, per
solve: status, iterations, wall time (also per iteration, and the share spent evaluating the
models), when ∫Στ² settled, and the solver's own objective; per trajectory, re-evaluated by *our*
analysis (`analyse_gait`: torques from the least-Στ² contact forces, ZMP, slip): ∫Στ² dt and its
difference to ours in %, ε∫Σa² dt, peak |τ|, the min ZMP margin on the output and the fine grid,
the stance slip; then every constraint family of `ocp/constraints.py` on a 10× fine grid of each
trajectory. docs/peers.md explains where the formulations differ and what that does.

The Crocoddyl problem (what could not be expressed is said where it is built):

- the URDF on the planar base split into PX, PY, RZ joints (same q as ours; Pinocchio's
  derivatives of the composite root joint are wrong, see `tripod_opt.model.point_dynamics`). The robot stays in
  the wall plane x–y: each stance foot is a `ContactModel3D` in LOCAL_WORLD_ALIGNED, whose
  wall-normal row is identically zero, with the damping Crocoddyl provides for a rank-deficient
  contact Jacobian (`CONTACT_DAMPING`). No rotation of the model is needed;
- one contact forward-dynamics model per node (the trunk box moves with the paper's line), the
  stance feet of the node's phase as contacts, Baumgarte gains `BAUMGARTE`;
- RK4 steps with the torque held over each step; `points_per_interval` steps per collocation
  interval, so every Crocoddyl node is one of our constraint points;
- cost ∫Στ² dt + ε∫Σa² dt (ε from the config), divided by its value on the baseline, as ours;
- inequality rows at every node but the fixed first: the ZMP rows of `constraints.zmp` with the
  buffered margin ours imposes at its points, the trunk box, the joint limits, the reach annulus
  (as the knee-angle interval it is on the knee's branch), the velocity and torque limits; every
  row divided by a physical scale, as ours;
- the swing foot lands on its new foothold at rest (equality rows at the first node of the next phase);
- periodicity cannot be expressed (Crocoddyl fixes the initial state and has no row linking two
  nodes): the start state is fixed to our optimum's, and the end trunk pose and rate are
  constrained to that start shifted by (0, Δy, 0), which are our periodic rows with x(0) given.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "optimal_gait.toml"

# =========================================================================== adapter: every call into tripod_opt
# Nothing below this section imports tripod_opt; re-point these functions when the package moves.

from tripod_opt.analysis.dynamics import analyse_torques as _analyse_torques  # noqa: E402
from tripod_opt.analysis.metrics import analyse_gait as _analyse_gait  # noqa: E402
from tripod_opt.analysis.metrics import gait_summary as _gait_summary  # noqa: E402
from tripod_opt.checks.verify import grid_times as _grid_times  # noqa: E402
from tripod_opt.checks.verify import verify_motion as _verify_motion  # noqa: E402
from tripod_opt.checks.verify import verify_solution as _verify_solution  # noqa: E402
from tripod_opt.config import load_config as _load_config  # noqa: E402
from tripod_opt.model.kinematics import reach_bounds_m as _reach_bounds_m  # noqa: E402
from tripod_opt.model.point_dynamics import split_planar_base as _split_planar_base  # noqa: E402
from tripod_opt.model.robot import load_robot as _load_robot  # noqa: E402
from tripod_opt.motion.baseline import baseline_trajectory as _baseline_trajectory  # noqa: E402
from tripod_opt.motion.gait import build_gait as _build_gait  # noqa: E402
from tripod_opt.motion.trajectory import Trajectory as _Trajectory  # noqa: E402
from tripod_opt.motion.trajectory import sample_times as _sample_times  # noqa: E402
from tripod_opt.ocp.constraints import build_families as _build_families  # noqa: E402
from tripod_opt.ocp.constraints import is_enabled as _is_enabled  # noqa: E402
from tripod_opt.ocp.problem import GaitOcp as _GaitOcp  # noqa: E402


@dataclass(frozen=True)
class Problem:
    """The experiment as both solvers read it: config, robot and phase schedule."""

    cfg: object
    robot: object
    gait: object


@dataclass(frozen=True)
class OursResult:
    status: str
    iterations: int
    solve_time_s: float
    cost_terms: dict  # our objective's terms at the optimum (SI), e.g. {"tau_sq": ..., "acc_reg": ...}
    objective: float  # Σ weight · term (SI, not normalised)
    motion: object  # t → Trajectory, as the collocation scheme defines the motion
    checks: dict  # tripod_opt.checks.verify.verify_solution on its 10× grid: family → (violation, worst excess)


def load_problem(path: Path) -> Problem:
    cfg = _load_config(path)
    return Problem(cfg, _load_robot(cfg.urdf_path()) if cfg.urdf_path() else _load_robot(), _build_gait(cfg.gait))


def solve_ours(problem: Problem, refine: int) -> OursResult:
    """Build and solve our OCP (IPOPT silent); the motion as a function of time and our own fine-grid checks."""
    cfg = problem.cfg
    cfg = dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, ipopt={**cfg.ocp.ipopt, "print_level": 0}))
    ocp = _GaitOcp(problem.robot, problem.gait, cfg)
    with _quiet_stdout():
        result = ocp.solve()
    checks = {name: (c.violation, c.worst_excess) for name, c in _verify_solution(ocp, result.x, refine).items()}
    weights = cfg.ocp.weights
    objective = sum(getattr(weights, name) * value for name, value in result.cost_terms.items())
    return OursResult(result.status, result.iterations, result.solve_time_s, dict(result.cost_terms), objective,
                      lambda t: ocp.trajectory(result.x, np.asarray(t, float)), checks)


def baseline_motion(problem: Problem, t: np.ndarray):
    """The paper's gait on the experiment's schedule at times t: the warm start of our OCP."""
    cfg = problem.cfg
    return _baseline_trajectory(problem.robot, problem.gait, cfg.robot.knee_branch, cfg.baseline.blend_fraction,
                                t=np.asarray(t, float))


def make_trajectory(t, q, v, a, phase, problem: Problem):
    """A Trajectory from samples; `phase` labels each sample (one-sided at a switch, as the fine grid needs)."""
    phases = problem.gait.phases
    swing = np.array([phases[p].swing_leg for p in phase], dtype=int)
    footholds = np.stack([phases[p].footholds_end_m for p in phase])
    return _Trajectory(t=np.asarray(t, float), q=q, v=v, a=a, phase=np.asarray(phase, int), swing_leg=swing,
                       footholds=footholds)


def output_times(problem: Problem) -> np.ndarray:
    return _sample_times(problem.gait, problem.cfg.output.dt_s)


def analyse(problem: Problem, name: str, traj) -> dict:
    """Our analysis of a sampled motion: its summary.json entry."""
    return _gait_summary(problem.gait, _analyse_gait(problem.robot, name, traj))


def torques_of(problem: Problem, traj) -> np.ndarray:
    """(K, 6) joint torques of a motion with the least-Στ² stance forces (our analysis)."""
    return _analyse_torques(problem.robot, traj).tau


def check_trajectory(problem: Problem, sample, t: np.ndarray, labels: np.ndarray) -> dict:
    """Our verification (`tripod_opt.checks.verify.verify_motion`) of any motion `sample(t, phase)` at times t.

    Every constraint family of the config at its exact limits (no point buffers), on the motion's points with
    least-Στ² forces and τ, plus verify's stance-slip and ZMP-margin checks. Returns family → (violation ≥ 0,
    worst excess = max(lower − value, value − upper), signed; undefined rows count as violated, as in verify).
    """
    cfg, robot, gait = problem.cfg, problem.robot, problem.gait
    families = _build_families(cfg, robot, gait)
    enabled = {f.name for f in families if _is_enabled(cfg, f)}
    checks, _ = _verify_motion(robot, gait, families, enabled, lambda times: sample(times, gait.phase_index_at(times)),
                               t, labels)
    return {name: (c.violation, c.worst_excess) for name, c in checks.items()}


def crocoddyl_model(problem: Problem):
    """The robot's Pinocchio model with the planar base split into PX, PY, RZ (same q, derivative-safe)."""
    return _split_planar_base(problem.robot.model)


def reach_knee_bounds(problem: Problem, leg: int) -> tuple[float, float]:
    """|θ_knee| range equivalent to the reach annulus (|L1 − L2| + ε ≤ |foot − hip| ≤ L1 + L2 − ε) of a leg."""
    geo = problem.robot.legs[leg]
    inner, outer = _reach_bounds_m(geo)
    eps = problem.cfg.reach.epsilon_m
    l1, l2 = geo.thigh_m, geo.shank_m
    cos_of = lambda r: float(np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0))  # noqa: E731
    return float(np.arccos(cos_of(outer - eps))), float(np.arccos(cos_of(inner + eps)))


@contextlib.contextmanager
def _quiet_stdout():
    """Silence file descriptor 1 (CasADi's timing table), keep Python's own prints."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


# =========================================================================== Crocoddyl transcription

import crocoddyl  # noqa: E402
import mim_solvers  # noqa: E402
import pinocchio as pin  # noqa: E402

BASE_DOF = 3
N_JOINTS = 6
BAUMGARTE = np.array([100.0, 20.0])  # (Kp 1/s², Kd 1/s): critically damped, 0.1 s, stable for RK4 at 42.5 ms
CONTACT_DAMPING = 1e-12  # regularises J M⁻¹ Jᵀ, whose wall-normal rows are zero (planar motion)
CSQP_MAX_ITER = 60
CSQP_TOLERANCE = 1e-6  # mim-solvers' default KKT tolerance
CSQP_MAX_QP_ITER = 1000  # mim-solvers' default ADMM iterations per QP
CSQP_REG_INIT = 1.0  # initial regularisation; with mim-solvers' default (1e-9) the first steps from the baseline
# diverge (gaps grow to 1e5) until a NaN aborts the process
FREE = np.inf


class PlanarBaseActuation(crocoddyl.ActuationModelAbstract):
    """τ = (0, 0, 0, u): the three base coordinates are unactuated, the six joints take u.

    Crocoddyl's floating-base actuation reads the root joint's size (one axis of the split base),
    so the selection is written out here.
    """

    def __init__(self, state):
        crocoddyl.ActuationModelAbstract.__init__(self, state, N_JOINTS)

    def calc(self, data, x, u):
        data.tau[BASE_DOF:] = u

    def calcDiff(self, data, x, u):
        pass  # dtau_du is constant, set in createData

    def commands(self, data, x, tau):
        data.u[:] = tau[BASE_DOF:]

    def createData(self):
        data = crocoddyl.ActuationDataAbstract(self)
        data.dtau_du[BASE_DOF:, :] = np.eye(N_JOINTS)
        return data


class StateRows(crocoddyl.ResidualModelAbstract):
    """r = (x[rows] − ref[rows]) / scale: bounds on chosen state coordinates, each row in its own unit.

    Crocoddyl has no row scaling; rows in metres next to rows in rad/s slowed the ADMM QP of CSQP,
    so every constraint row is divided by a physical scale, as ours divides its rows.
    """

    def __init__(self, state, nu, rows, ref, scale):
        crocoddyl.ResidualModelAbstract.__init__(self, state, len(rows), nu, True, True, False)
        self.rows, self.ref, self.scale = np.asarray(rows), np.asarray(ref, float), np.asarray(scale, float)
        self.jac = np.zeros((len(rows), state.ndx))
        self.jac[np.arange(len(rows)), self.rows] = 1.0 / self.scale

    def calc(self, data, x, u=None):
        data.r[:] = (x[self.rows] - self.ref) / self.scale

    def calcDiff(self, data, x, u=None):
        data.Rx[:, :] = self.jac


class _WrappedData(crocoddyl.ResidualDataAbstract):
    def __init__(self, model, collector):
        crocoddyl.ResidualDataAbstract.__init__(self, model, collector)
        self.inner = model.inner.createData(collector)


class ScaledRows(crocoddyl.ResidualModelAbstract):
    """Chosen rows of a Crocoddyl residual, divided by a scale (see `StateRows`)."""

    def __init__(self, state, nu, inner, rows, scale):
        crocoddyl.ResidualModelAbstract.__init__(self, state, len(rows), nu, True, True, False)
        self.inner, self.rows, self.scale = inner, np.asarray(rows), float(scale)

    def calc(self, data, x, u=None):
        self.inner.calc(data.inner, x, np.zeros(self.nu) if u is None else u)
        data.r[:] = data.inner.r[self.rows] / self.scale

    def calcDiff(self, data, x, u=None):
        self.inner.calcDiff(data.inner, x, np.zeros(self.nu) if u is None else u)
        data.Rx[:, :] = data.inner.Rx[self.rows] / self.scale

    def createData(self, collector):
        return _WrappedData(self, collector)


class ZmpResidual(crocoddyl.ResidualModelAbstract):
    """The three ZMP rows of `tripod_opt.constraints.zmp`, linear in the world (x, y) forces of the stance feet.

    With d = p_b − p_a, σ = sign(d × (−g)), ratio = margin/|d| and F = λ_a + λ_b:
    r = [σ(d×λ_b) − ratio·σ(d×F),  (1 − ratio)·σ(d×F) − σ(d×λ_b),  σ(d×F)] / (|d|·W) ≥ (0, 0, 1 % static).
    Forces and their derivatives are the contact solver's (λ of the stance contacts, in LOCAL_WORLD_ALIGNED).
    """

    def __init__(self, state, nu, names, d, sigma, ratio, scale):
        crocoddyl.ResidualModelAbstract.__init__(self, state, 3, nu, True, True, True)
        self.names = names  # the two stance contacts; λ_a, λ_b are the first two in lambda_c (ordered by name)
        n = np.array([-d[1], d[0]])  # d × λ = n · λ
        ca = np.concatenate([n, [0.0]])[None, :]  # on (λx, λy, λz) of one contact
        zero = np.zeros((1, 3))
        cross_a, cross_b = np.hstack([ca, zero]), np.hstack([zero, ca])
        self.C = sigma / scale * np.vstack([cross_b - ratio * (cross_a + cross_b),
                                            (1 - ratio) * (cross_a + cross_b) - cross_b,
                                            cross_a + cross_b])  # (3, 6) on (λ_a, λ_b)

    def calc(self, data, x, u=None):
        data.r[:] = self.C @ data.shared.pinocchio.lambda_c[:6]

    def calcDiff(self, data, x, u=None):
        contacts = data.shared.contacts.contacts
        fa, fb = (contacts[name] for name in self.names)
        data.Rx[:, :] = self.C @ np.vstack([fa.df_dx, fb.df_dx])
        data.Ru[:, :] = self.C @ np.vstack([fa.df_du, fb.df_du])


@dataclass
class CrocoddylGait:
    problem: crocoddyl.ShootingProblem
    running: list  # IntegratedActionModelRK per node
    node_t: np.ndarray  # (N+1,) node times
    node_phase: np.ndarray  # (N,) phase of each interval
    dt: np.ndarray  # (N,)
    phase_first: list  # first node index of each phase
    x0: np.ndarray
    n_rows: int  # constraint rows per trajectory (for the report)
    j_ref: float  # the cost is (∫Στ² + ε∫Σa²) / j_ref


def _foot_name(leg: int) -> str:
    return f"foot{leg}"


def _state_box(problem: Problem, nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows, lower, upper and scale of the path bounds on the state (x − reference), as one box.

    Trunk x, y − paper line, yaw with the buffers ours applies between its nodes; joint limits less
    `limit_buffer_rad`; the reach annulus as the knee-angle interval it is on the knee's branch;
    joint velocity limits. Scales as ours: 1 cm, 1 cm, 0.1 rad, 1 rad, 1 rad/s.
    """
    cfg, robot = problem.cfg, problem.robot
    ocp = cfg.ocp
    lo, hi = np.full(2 * nv, -FREE), np.full(2 * nv, FREE)
    scale = np.r_[0.01, 0.01, 0.1, np.ones(nv - BASE_DOF), np.ones(nv)]
    buf_m, buf_rad = ocp.zmp_buffer_m, ocp.limit_buffer_rad
    if ocp.constraints.trunk_bounds:
        tr = ocp.trunk
        lo[:3] = np.array([tr.x_bounds_m[0] + buf_m, tr.y_offset_bounds_m[0] + buf_m, tr.yaw_bounds_rad[0] + buf_rad])
        hi[:3] = np.array([tr.x_bounds_m[1] - buf_m, tr.y_offset_bounds_m[1] - buf_m, tr.yaw_bounds_rad[1] - buf_rad])
    if ocp.constraints.joint_limits:
        lo[BASE_DOF:nv] = robot.q_lower + buf_rad
        hi[BASE_DOF:nv] = robot.q_upper - buf_rad
    if ocp.constraints.reach:
        for leg in range(3):
            k = BASE_DOF + 2 * leg + 1
            small, large = reach_knee_bounds(problem, leg)
            if cfg.robot.knee_branch[leg] > 0:
                lo[k], hi[k] = max(lo[k], small), min(hi[k], large)
            else:
                lo[k], hi[k] = max(lo[k], -large), min(hi[k], -small)
    if ocp.constraints.velocity_limits:
        lo[nv + BASE_DOF:] = -robot.v_max
        hi[nv + BASE_DOF:] = robot.v_max
    rows = np.flatnonzero(np.isfinite(lo) | np.isfinite(hi))
    return rows, lo[rows], hi[rows], scale[rows]


def build_crocoddyl(problem: Problem, x0: np.ndarray, steps_per_interval: int | None = None) -> CrocoddylGait:
    """The shooting problem; `steps_per_interval` RK4 steps per collocation interval (default: points_per_interval)."""
    cfg, robot, gait = problem.cfg, problem.robot, problem.gait
    ocp = cfg.ocp
    if ocp.trunk.mode != "free":
        raise SystemExit("peers: the Crocoddyl transcription covers the free trunk (ocp.trunk.mode = 'free') only")
    model = crocoddyl_model(problem)
    state = crocoddyl.StateMultibody(model)
    actuation = PlanarBaseActuation(state)
    nu, nv = N_JOINTS, model.nv
    steps = ocp.nodes_per_phase * (steps_per_interval or ocp.points_per_interval)
    weight = robot.weight_N
    j_ref = _reference_objective(problem)
    box_rows, box_lo, box_hi, box_scale = _state_box(problem, nv)

    def contact_set(phase):
        contacts = crocoddyl.ContactModelMultiple(state, nu)
        for leg in phase.stance_legs:
            foot = np.array([*phase.footholds_start_m[leg - 1], 0.0])
            contacts.addContact(_foot_name(leg), crocoddyl.ContactModel3D(
                state, robot.foot_frame_ids[leg - 1], foot, pin.LOCAL_WORLD_ALIGNED, nu, BAUMGARTE))
        return contacts

    def landing(constraints, phase_before):
        """The swing foot of `phase_before` on its new foothold, at rest (x, y rows; z is the wall, always 0)."""
        leg = phase_before.swing_leg
        fid = robot.foot_frame_ids[leg - 1]
        target = np.array([*phase_before.footholds_end_m[leg - 1], 0.0])
        position = crocoddyl.ResidualModelFrameTranslation(state, fid, target, nu)
        # LOCAL: the foot frame turns about the wall normal only, so its local x, y span the wall plane (the
        # LOCAL_WORLD_ALIGNED derivative of this residual disagrees with finite differences on this model)
        velocity = crocoddyl.ResidualModelFrameVelocity(state, fid, pin.Motion.Zero(), pin.LOCAL, nu)
        for name, inner, unit in (("land_position", position, 0.01), ("land_velocity", velocity, 0.01)):
            constraints.addConstraint(name, crocoddyl.ConstraintModelResidual(
                state, ScaledRows(state, nu, inner, [0, 1], unit), np.zeros(2), np.zeros(2)))

    def box(constraints, t):
        ref = np.zeros(2 * nv)
        ref[1] = gait.paper_trunk(t)[0][1]
        constraints.addConstraint("box", crocoddyl.ConstraintModelResidual(
            state, StateRows(state, nu, box_rows, ref[box_rows], box_scale), box_lo / box_scale, box_hi / box_scale))

    running, node_t, node_phase, dts, first = [], [], [], [], []
    n_rows = 0
    for phase in gait.phases:
        dt = phase.duration_s / steps
        first.append(len(running))
        zmp = None
        if phase.is_swing and ocp.constraints.zmp:
            a, b = phase.stance_legs
            d = phase.footholds_start_m[b - 1] - phase.footholds_start_m[a - 1]
            length = float(np.linalg.norm(d))
            sigma = float(np.sign(d[0] * 9.81))  # sign of d × (−g) with g = (0, −9.81)
            static = length * weight * abs(np.cos(np.arctan2(d[1], d[0])))
            ratio = (cfg.stability.zmp_margin_m + ocp.zmp_buffer_m) / length  # the margin ours imposes at its points
            zmp = (d, sigma, ratio, length * weight, static, sorted(_foot_name(leg) for leg in phase.stance_legs))
        for k in range(steps):
            t = phase.start_s + k * dt
            costs = crocoddyl.CostModelSum(state, nu)
            costs.addCost("tau_sq", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)),
                          2.0 * ocp.weights.tau_sq / j_ref)
            if ocp.weights.acc_reg > 0:
                costs.addCost("acc_reg", crocoddyl.CostModelResidual(
                    state, crocoddyl.ResidualModelJointAcceleration(state, nu)), 2.0 * ocp.weights.acc_reg / j_ref)
            constraints = crocoddyl.ConstraintModelManager(state, nu)
            if len(running) > 0:  # x0 is fixed: state rows at node 0 would only measure the given start
                box(constraints, t)
            if ocp.constraints.torque_limits:
                constraints.addConstraint("torque", crocoddyl.ConstraintModelResidual(
                    state, crocoddyl.ResidualModelControl(state, nu), -robot.tau_max, robot.tau_max))
            if zmp is not None:
                d, sigma, ratio, scale, static, names = zmp
                residual = ZmpResidual(state, nu, names, d, sigma, ratio, scale)
                constraints.addConstraint("zmp", crocoddyl.ConstraintModelResidual(
                    state, residual, np.array([0.0, 0.0, 0.01 * static / scale]), np.full(3, FREE)))
            if k == 0 and phase.index > 0 and gait.phases[phase.index - 1].is_swing and ocp.constraints.swing:
                landing(constraints, gait.phases[phase.index - 1])
            n_rows += constraints.ng
            dam = crocoddyl.DifferentialActionModelContactFwdDynamics(
                state, actuation, contact_set(phase), costs, constraints, CONTACT_DAMPING, True)
            running.append(crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, dt))
            node_t.append(t)
            node_phase.append(phase.index)
            dts.append(dt)
    node_t.append(gait.cycle_s)

    # terminal node: periodic trunk rows against the fixed start, the last swing foot landed, the box
    last = gait.phases[-1]
    constraints = crocoddyl.ConstraintModelManager(state, nu)
    box(constraints, gait.cycle_s)
    if ocp.constraints.periodic:
        end = x0.copy()
        end[1] += gait.stride_m
        rows = np.r_[0:BASE_DOF, nv:nv + BASE_DOF]
        scale = np.array([0.01, 0.01, 0.1, 0.01, 0.01, 0.1])  # as ours: m, m, rad, m/s, m/s, rad/s
        constraints.addConstraint("periodic", crocoddyl.ConstraintModelResidual(
            state, StateRows(state, nu, rows, end[rows], scale), np.zeros(6), np.zeros(6)))
    if last.is_swing and ocp.constraints.swing:
        landing(constraints, last)
    n_rows += constraints.ng
    dam = crocoddyl.DifferentialActionModelContactFwdDynamics(
        state, actuation, contact_set(last), crocoddyl.CostModelSum(state, nu), constraints, CONTACT_DAMPING, True)
    terminal = crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, 0.0)
    shooting = crocoddyl.ShootingProblem(x0, running, terminal)  # one thread: the wheels have no multithreading
    return CrocoddylGait(shooting, running, np.array(node_t), np.array(node_phase), np.array(dts), first, x0, n_rows,
                         j_ref)


def _reference_objective(problem: Problem) -> float:
    """∫Στ² + ε∫Σa² of the baseline on the output grid: the objective scale (ours divides by its warm-start value)."""
    t = output_times(problem)
    traj = baseline_motion(problem, t)
    tau = torques_of(problem, traj)
    integrand = (tau**2).sum(axis=1) + problem.cfg.ocp.weights.acc_reg * (traj.a**2).sum(axis=1)
    return float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(t)))


@dataclass
class CrocoddylResult:
    label: str  # which run: warm start and grid
    status: str  # "converged" (CSQP's KKT ≤ tolerance), "max_iter", "no step accepted" or "crashed (...)"
    iterations: int  # SQP iterations (QP solves that were followed by a step)
    solve_time_s: float
    kkt: float
    gaps: float  # ‖gaps‖₁ (CSQP's measure)
    constraint_norm: float  # ‖constraint violation‖₁ (CSQP's measure)
    history: np.ndarray  # (iterations, 4): wall time (s) since the start, Σ dt ‖u‖², KKT, ADMM iterations of the QP
    objective: float  # its own ∫Στ² + ε∫Σa² (the cost, un-normalised)
    model_eval_s: float  # one calc + calcDiff of the whole problem at the solution (each iteration does one)
    xs: np.ndarray | None
    us: np.ndarray | None
    grid: CrocoddylGait

    def tau_sq(self) -> float:
        """Its own ∫Στ² dt: Σ dt ‖u_k‖² (the torque is held over each step)."""
        return float(np.sum(self.grid.dt * (self.us**2).sum(axis=1)))

    def settled(self, rel: float = 1e-3) -> tuple[int, float]:
        """First iteration (and its time) from which Σ dt ‖u‖² stays within `rel` of its final value."""
        final = self.history[-1, 1]
        off = np.flatnonzero(np.abs(self.history[:, 1] / final - 1.0) > rel)
        k = 0 if off.size == 0 else min(off[-1] + 1, len(self.history) - 1)
        return k + 1, float(self.history[k, 0])


class _Recorder(mim_solvers.CallbackAbstract):
    def __init__(self, dt: np.ndarray):
        mim_solvers.CallbackAbstract.__init__(self)
        self.dt, self.rows, self.start = dt, [], time.perf_counter()

    def __call__(self, solver, *args):
        us = np.array(solver.us)
        self.rows.append((time.perf_counter() - self.start, float(np.sum(self.dt * (us**2).sum(axis=1))),
                          float(solver.KKT), float(min(solver.qp_iters, solver.max_qp_iters))))


def _csqp(cg: CrocoddylGait, xs0: list, us0: list, max_iter: int) -> dict:
    solver = mim_solvers.SolverCSQP(cg.problem)
    solver.termination_tolerance = CSQP_TOLERANCE
    solver.max_qp_iters = CSQP_MAX_QP_ITER
    recorder = _Recorder(cg.dt)
    solver.setCallbacks([recorder])
    recorder.start = tic = time.perf_counter()
    converged = solver.solve(xs0, us0, max_iter, False, CSQP_REG_INIT)
    elapsed = time.perf_counter() - tic
    tic = time.perf_counter()
    for _ in range(3):
        cost = cg.problem.calc(solver.xs, solver.us)
        cg.problem.calcDiff(solver.xs, solver.us)
    model_eval = (time.perf_counter() - tic) / 3
    if converged:
        status = "converged"
    elif solver.iter >= max_iter:
        status = "max_iter"
    else:
        status = "no step accepted"
    return {"status": status, "iterations": int(solver.iter), "solve_time_s": elapsed, "kkt": float(solver.KKT),
            "gaps": float(solver.gap_norm), "constraint_norm": float(solver.constraint_norm),
            "history": np.array(recorder.rows), "objective": float(cost) * cg.j_ref,
            "model_eval_s": model_eval, "xs": np.array(solver.xs), "us": np.array(solver.us)}


def solve_crocoddyl(cg: CrocoddylGait, xs0: list, us0: list, label: str, max_iter: int) -> CrocoddylResult:
    """CSQP in a forked child: a NaN in a trial step of its line search ("step_error") aborted the whole process."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)

    def run():
        try:
            child.send(_csqp(cg, xs0, us0, max_iter))
        except Exception as exc:  # noqa: BLE001 - reported as the run's status
            child.send({"status": f"crashed ({type(exc).__name__}: {exc})"})
        child.close()

    proc = ctx.Process(target=run)
    proc.start()
    child.close()
    try:
        out = parent.recv()
    except EOFError:
        proc.join()
        out = {"status": f"crashed (exit code {proc.exitcode})"}
    proc.join()
    empty = np.full((1, 4), np.nan)
    return CrocoddylResult(label, out["status"], out.get("iterations", 0), out.get("solve_time_s", np.nan),
                           out.get("kkt", np.nan), out.get("gaps", np.nan), out.get("constraint_norm", np.nan),
                           out.get("history", empty), out.get("objective", np.nan), out.get("model_eval_s", np.nan),
                           out.get("xs"), out.get("us"), cg)


# --- Crocoddyl's motion between its nodes ---------------------------------------------------------


def dense_motion(cg: CrocoddylGait, xs: np.ndarray, us: np.ndarray, t: np.ndarray, phase: np.ndarray,
                 substeps: int = 8):
    """q, v, a at times t: from node x_k, the contact dynamics of node k under its held torque u_k.

    This is the motion the RK4 step of each interval integrates; it is integrated here again with
    `substeps` RK4 steps per interval, exactly to each requested time, and a is the contact
    forward dynamics' acceleration there. `phase` picks the interval at a switch (the ending phase's
    last interval for a point just before its end). Also returns, per interval, the jump of this
    motion into the next node, max |x_{k+1} − x(t_{k+1}⁻)|: Crocoddyl's remaining gap plus RK4's error.
    """
    nv = xs.shape[1] // 2
    diff = [m.differential for m in cg.running]
    datas = [d.createData() for d in diff]

    def accel(k, x):
        diff[k].calc(datas[k], x, us[k])
        return datas[k].xout.copy()

    def step(k, x, h):
        def f(y):
            return np.concatenate([y[nv:], accel(k, y)])
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def flow(k, tau):
        x = xs[k].copy()
        n = max(1, int(np.ceil(substeps * tau / cg.dt[k] - 1e-9)))
        for _ in range(n):
            x = step(k, x, tau / n)
        return x

    q, v, a = (np.zeros((t.size, nv)) for _ in range(3))
    for m, (tm, p) in enumerate(zip(t, phase)):
        first = cg.phase_first[p]
        last = first + int(np.sum(cg.node_phase == p)) - 1
        k = min(max(first + int(np.floor((tm - cg.node_t[first]) / cg.dt[first] + 1e-9)), first), last)
        x = flow(k, tm - cg.node_t[k]) if tm > cg.node_t[k] else xs[k].copy()
        q[m], v[m], a[m] = x[:nv], x[nv:], accel(k, x)
    jumps = np.array([np.abs(xs[k + 1] - flow(k, cg.dt[k])).max() for k in range(len(cg.running))])
    return q, v, a, jumps


# =========================================================================== the comparison


def fine_grid(problem: Problem, refine: int) -> tuple[np.ndarray, np.ndarray]:
    """refine × nodes_per_phase intervals per phase, both ends, a phase's end one-sided (verify's own grid)."""
    return _grid_times(problem.gait, refine * problem.cfg.ocp.nodes_per_phase)


def node_guess(problem: Problem, motion, cg: CrocoddylGait) -> tuple[list, list]:
    """States at the nodes and the least-Στ² torques at the interval starts of a motion (t → Trajectory)."""
    traj = motion(cg.node_t)
    xs = [np.concatenate([q, v]) for q, v in zip(traj.q, traj.v)]
    xs[0] = cg.x0.copy()
    tau = torques_of(problem, motion(cg.node_t[:-1]))
    return xs, list(tau)


@dataclass
class Evaluated:
    """One motion re-evaluated by our analysis (output grid) and our constraint families (fine grid)."""

    summary: dict  # our gait_summary on the output grid
    acc_sq: float  # ∫Σa² dt on the output grid (the regulariser's integral)
    checks: dict  # family → (violation, worst excess) on the fine grid
    fine_tau_sq: float  # ∫Στ² dt on the fine grid (trapezoid within each phase)
    fine_min_margin_m: float
    max_jump: float | None = None  # Crocoddyl: largest jump of the integrated motion into a node


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def evaluate(problem: Problem, name: str, sample, refine: int) -> Evaluated:
    """Our analysis on the output grid and the family checks on the fine grid of a motion (t, phase) → Trajectory."""
    t_out = output_times(problem)
    traj = sample(t_out, problem.gait.phase_index_at(t_out))
    summary = analyse(problem, name, traj)
    acc_sq = _trapezoid((traj.a**2).sum(axis=1), t_out)
    t_fine, labels = fine_grid(problem, refine)
    checks = check_trajectory(problem, sample, t_fine, labels)
    traj = sample(t_fine, labels)
    sq = (torques_of(problem, traj) ** 2).sum(axis=1)
    fine_sq = sum(_trapezoid(sq[labels == p.index], t_fine[labels == p.index]) for p in problem.gait.phases)
    margin = problem.cfg.stability.zmp_margin_m - checks["zmp_margin"][1]
    return Evaluated(summary, acc_sq, checks, fine_sq, margin)


def evaluate_crocoddyl(problem: Problem, result: CrocoddylResult, refine: int) -> Evaluated | None:
    if result.xs is None:
        return None
    jumps = []

    def sample(t, phase):
        q, v, a, jump = dense_motion(result.grid, result.xs, result.us, t, phase)
        jumps.append(float(jump.max()))
        return make_trajectory(t, q, v, a, phase, problem)

    out = evaluate(problem, result.label, sample, refine)
    out.max_jump = max(jumps)
    return out


def _fmt(value, spec: str) -> str:
    return "—" if value is None or (isinstance(value, float) and not np.isfinite(value)) else format(value, spec)


def print_table(problem: Problem, ours: OursResult, ours_eval: Evaluated, runs: list[CrocoddylResult],
                evals: list[Evaluated | None]) -> None:
    cfg = problem.cfg
    eps = cfg.ocp.weights.acc_reg
    width = 24
    heads = ["ours", *[r.label for r in runs]]
    ref = ours_eval.summary["tau_sq_integral_N2m2s"]
    all_evals = [ours_eval, *evals]

    def row(label, values):
        print(f"{label:<40}" + "".join(f"{v:>{width}}" for v in values))

    def per_eval(fn):
        return [("—" if e is None else fn(e)) for e in all_evals]

    print()
    row("", heads)
    row("solver", ["IPOPT", *["mim-solvers CSQP"] * len(runs)])
    row("transcription", [f"H–S collocation, {cfg.ocp.nodes_per_phase}/phase",
                          *[f"RK4 shooting, {len(r.grid.running)} nodes" for r in runs]])
    row("warm start", ["baseline", *[r.label.split(",")[0].removeprefix("from ") for r in runs]])
    row("status", [ours.status, *[r.status for r in runs]])
    row("iterations", [str(ours.iterations), *[str(r.iterations) for r in runs]])
    row("solve wall time (s)", [f"{ours.solve_time_s:.2f}", *[_fmt(r.solve_time_s, ".2f") for r in runs]])
    row("  per iteration: all / model eval. (ms)", [
        f"{ours.solve_time_s / max(ours.iterations, 1) * 1e3:.0f} / —",
        *[f"{r.solve_time_s / max(r.iterations, 1) * 1e3:.0f} / {_fmt(r.model_eval_s * 1e3, '.0f')}" for r in runs]])
    row("  ∫Στ² settled to 0.1 %: iter / s", ["—", *[("{} / {:.1f}".format(*r.settled())) if r.xs is not None
                                                     else "—" for r in runs]])
    row("QP (ADMM) iterations per SQP iteration", ["—", *[_fmt(float(np.nanmean(r.history[:, 3])), ".0f")
                                                          + f" (cap {CSQP_MAX_QP_ITER})" for r in runs]])
    row("final KKT / gaps (CSQP's norms)", ["—", *[f"{_fmt(r.kkt, '.1e')} / {_fmt(r.gaps, '.1e')}" for r in runs]])
    row("solver's own ∫Στ² + ε∫Σa² dt (N²m²s)", [f"{ours.objective:.4e}", *[_fmt(r.objective, ".4e") for r in runs]])
    row("solver's own ∫Στ² dt (N²m²s)", [f"{ours.cost_terms.get('tau_sq', np.nan):.4e}",
                                         *[(f"{r.tau_sq():.4e}" if r.us is not None else "—") for r in runs]])
    row("∫Στ² dt, our analysis (N²m²s)", per_eval(lambda e: f"{e.summary['tau_sq_integral_N2m2s']:.4e}"))
    row("  difference to ours", per_eval(lambda e: "—" if e is ours_eval else
                                         f"{(e.summary['tau_sq_integral_N2m2s'] / ref - 1) * 100:+.2f} %"))
    row("∫Στ² dt, fine grid (N²m²s)", per_eval(lambda e: f"{e.fine_tau_sq:.4e}"))
    row(f"ε∫Σa² dt, ε = {eps:g} (N²m²s)", per_eval(lambda e: f"{eps * e.acc_sq:.4e}"))
    row("peak |τ| (mN·m)", per_eval(lambda e: f"{max(e.summary['peak_abs_tau_Nm']) * 1e3:.2f}"))
    row("min ZMP margin, output grid (mm)", per_eval(
        lambda e: f"{min(e.summary['zmp_min_margin_m'].values()) * 1e3:.3f}"))
    row("min ZMP margin, fine grid (mm)", per_eval(lambda e: f"{e.fine_min_margin_m * 1e3:.3f}"))
    row("max stance slip (m)", per_eval(lambda e: f"{e.summary['max_stance_slip_m']:.1e}"))
    row("max jump into a node (state)", per_eval(lambda e: _fmt(e.max_jump, ".1e")))

    print(f"\nFine grid ({FINE_REFINE}× the collocation grid): worst violation of each family of constraints.py on "
          "our analysis of the motion (0 = satisfied; units as in tripod_opt.checks.verify)")
    row("family", ["ours: verify_solution", "ours: this adapter", *[r.label for r in runs]])
    for family in ours_eval.checks:
        values = [ours.checks.get(family, (None,))[0], ours_eval.checks[family][0],
                  *[None if e is None else e.checks[family][0] for e in evals]]
        row(family, [_fmt(v, ".2e") for v in values])


FINE_REFINE = 10
DEFAULT_RUNS = "baseline:1,ours:1,ours:2"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=str(EXPERIMENT))
    parser.add_argument("--max-iter", type=int, default=CSQP_MAX_ITER, help="CSQP iterations per run")
    parser.add_argument("--runs", default=DEFAULT_RUNS,
                        help="Crocoddyl runs, comma-separated START:D with START baseline or ours and "
                             f"dt = h / (points_per_interval · D) (default {DEFAULT_RUNS})")
    parser.add_argument("--quick", action="store_true", help="only baseline:1,ours:1")
    args = parser.parse_args(argv)
    check_crocoddyl_abi()
    problem = load_problem(Path(args.config))
    cfg = problem.cfg
    print(f"{Path(args.config).name}: {len(problem.gait.phases)} phases, cycle {problem.gait.cycle_s:g} s, "
          f"N = {cfg.ocp.nodes_per_phase} per phase, ZMP margin {cfg.stability.zmp_margin_m * 1e3:g} mm, "
          f"ε = {cfg.ocp.weights.acc_reg:g}; crocoddyl {crocoddyl.__version__}, pinocchio {pin.__version__}")

    print("ours: IPOPT from the baseline ...", flush=True)
    ours = solve_ours(problem, FINE_REFINE)
    start = ours.motion(np.array([0.0]))
    x0 = np.concatenate([start.q[0], start.v[0]])

    per = cfg.ocp.points_per_interval
    motions = {"baseline": lambda t: baseline_motion(problem, t), "ours": ours.motion}
    plans = []
    for spec in ("baseline:1,ours:1" if args.quick else args.runs).split(","):
        name, divisor = spec.split(":")
        d = int(divisor)
        plans.append((f"from {name}" + (f", dt/{d}" if d > 1 else ""), d * per, motions[name]))
    grids: dict[int, CrocoddylGait] = {}
    runs = []
    for label, steps, motion in plans:
        if steps not in grids:
            grids[steps] = build_crocoddyl(problem, x0, steps)
        cg = grids[steps]
        dts = ", ".join(f"{d * 1e3:.4g}" for d in sorted(set(np.round(cg.dt, 12))))
        print(f"Crocoddyl {label}: {len(cg.running)} nodes (dt {dts} ms), {cg.n_rows} constraint rows, "
              f"≤ {args.max_iter} iterations ...", flush=True)
        xs0, us0 = node_guess(problem, motion, cg)
        runs.append(solve_crocoddyl(cg, xs0, us0, label, args.max_iter))

    print("re-evaluating every motion with our analysis and on the fine grid ...", flush=True)

    def ours_sample(t, phase):
        traj = ours.motion(t)
        return make_trajectory(t, traj.q, traj.v, traj.a, phase, problem)

    ours_eval = evaluate(problem, "ours", ours_sample, FINE_REFINE)
    evals = [evaluate_crocoddyl(problem, r, FINE_REFINE) for r in runs]
    print_table(problem, ours, ours_eval, runs, evals)
    return 0


def check_crocoddyl_abi() -> None:
    """Stop with a clear message if Crocoddyl was built against another Pinocchio than the one loaded.

    crocoddyl 3.2.1's wheels are built on libpinocchio 4.0.0; with 4.1.0 their dynamics are wrong
    (gravity ignored, ABA values off) or they crash.
    """
    model = pin.buildSampleModelManipulator()
    state = crocoddyl.StateMultibody(model)
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, crocoddyl.ActuationModelFull(state),
                                                           crocoddyl.CostModelSum(state, model.nv))
    data = dam.createData()
    q = pin.neutral(model)
    v, u = np.full(model.nv, 0.1), np.full(model.nv, 0.2)
    dam.calc(data, np.concatenate([q, v]), u)
    reference = pin.aba(model, model.createData(), q, v, u)
    if not np.allclose(data.xout, reference, rtol=1e-8, atol=1e-8):
        raise SystemExit(f"peers: crocoddyl {crocoddyl.__version__} disagrees with pinocchio {pin.__version__} "
                         "(built against another Pinocchio); use the peers extra's versions (make peers)")


if __name__ == "__main__":
    sys.exit(main())
