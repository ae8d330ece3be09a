"""The headline gait as a Crocoddyl shooting problem (`build_crocoddyl`), and its motion between the nodes.

What could not be expressed is said where it is built:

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

from dataclasses import dataclass

import crocoddyl
import numpy as np
import pinocchio as pin

from peers_ours import Problem, baseline_motion, crocoddyl_model, output_times, reach_knee_bounds, torques_of

BASE_DOF = 3
N_JOINTS = 6
BAUMGARTE = np.array([100.0, 20.0])  # (Kp 1/s², Kd 1/s): critically damped, 0.1 s, stable for RK4 at 42.5 ms
CONTACT_DAMPING = 1e-12  # regularises J M⁻¹ Jᵀ, whose wall-normal rows are zero (planar motion)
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

