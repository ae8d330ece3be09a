"""Independent forward simulation of a planned gait (issue 5): feed the planned torques, integrate, compare.

The planner says "this motion, with these torques". Here the torques are fed
to Pinocchio's rigid-body dynamics with the stance feet as holonomic point
contacts and the motion is integrated forward, open loop; the result is
compared with the plan.

Model. In a phase with stance legs S the feet i ∈ S are pinned in the wall
plane: c(q) = foot_i(q) − foothold_i = 0 (two rows each, world x, y). With
M = crba(q), h = rnea(q, v, 0) (Coriolis, centrifugal, gravity),
J_c the LOCAL_WORLD_ALIGNED (x, y) rows of the foot frame Jacobians and
γ = J̇_c v (`getFrameClassicalAcceleration` with a = 0), the constrained
dynamics are the KKT system

    [[M, J_cᵀ], [J_c, 0]] [a; −λ] = [Sᵀτ − h; −γ − 2ζω ċ − ω² c],

λ the force of the wall on each stance foot (the same sign as in
`dynamics.py`: rnea = Sᵀτ + Σ J_footᵀ λ). The Baumgarte terms (ζ = 1,
ω = 50 rad/s by default) only act on a numerical drift of the feet; on the
plan c = ċ = 0. The swing leg is free. rnea, crba and frame Jacobians of the
composite PX·PY·RZ root are correct in Pinocchio 4.1 (its
computeRNEADerivatives is not, but no derivatives are used here).

Torques. τ(t) is the planned joint torque of `dynamics.analyse_torques` on the
planned motion (least Σ τ² resolution of the free internal force). For an
optimum this equals the optimiser's τ at the collocation points up to the
solver tolerance when the objective is ∫Σ τ² (+ the acceleration
regulariser, which does not involve λ): the internal force enters nothing but
the cost, so the optimiser picks the same least-Σ τ² force at each point
(unless a torque limit binds there, or a peak-τ / energy weight is set).
Between the points the optimiser has no forces; the same resolution gives
the τ that realises the interpolated motion. τ is pre-sampled on the 1 ms
grid of each phase — at every step's start (right-sided), midpoint and end
(left-sided, t − 1e-12) — so RK4 sees the exact τ at each stage and a
discontinuity of τ on a grid node (LSPB blend ends, phase switches) is taken
from the correct side. Within an interval τ is smooth, so the integrator
alone sets the error.

Integration. Fixed-step RK4 on (q, v) at `dt_s` (the configuration space is
Euclidean), each phase separately from the planned state at its start: the
baseline's joint velocities jump at a switch (the paper's LSPB scheme,
docs/model.md "Gait"), and resetting keeps the per-phase figures about the phase itself.

What the deviation means (measured, 1 ms; `tests/test_simulate.py`). With exact
τ at the RK4 stages a deviation has two sources: RK4's truncation error
(fourth order: 2e-11 rad over a 2 s phase, 16× more at 2 ms) and its
open-loop amplification. The robot hanging from its two upper feet (swing
leg 3) is marginally stable and the baseline is reproduced open loop to
2e-11 rad, 3e-12 N. Standing on one upper and one lower foot (swing leg 1
or 2), or on three feet in a transfer phase, the linearised constrained
dynamics have real eigenvalues of 15–47 /s (`unstable_rate`, e-folding in
20–65 ms): feed-forward torques cannot hold the robot on the plan, and the
seed error grows as e^{λt} to O(1) rad within about a second — that is the
robot, not the integrator. Restarting from the plan every 0.1 s
(`restart_s`, multiple shooting) isolates the consistency of torques and
motion: ≤ 3e-11 rad for the baseline, ≤ 6e-9 rad and ≤ 1e-8 N for a small
free-trunk optimum. Report both: the open-loop figure says how unstable the
gait is, the restarted one that the torques realise the motion.
`simulate_gaits` computes both at once: the plan is sampled and its torques
are computed once, and the restarted segments join the first steps of the
open-loop ones in one batch (bit for bit the separate results; for the
headline optimum 0.95–1.13 s against 1.16–1.47 s for two calls, 9 pairs).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from tripod_opt.analysis.dynamics import analyse_torques, resolve_contact_forces_batch
from tripod_opt.model.native import batch_dynamics
from tripod_opt.model.robot import BASE_DOF, Robot
from tripod_opt.motion.gait import Gait, Phase
from tripod_opt.motion.trajectory import Trajectory

SWITCH_EPS_S = 1e-12  # left-sided samples are taken this much before a step's end
BAUMGARTE_OMEGA = 50.0  # rad/s
BAUMGARTE_ZETA = 1.0


@dataclass(frozen=True)
class PhaseDeviation:
    """Simulated vs planned, over the samples of one phase."""

    phase: int
    swing_leg: int
    start_s: float
    end_s: float
    steps: int
    max_joint_error_rad: float  # max over samples and the six joints of |q_sim − q_plan|
    final_joint_error_rad: float  # the same at the phase's end
    max_trunk_position_error_m: float  # max |(x_b, y_b)_sim − (x_b, y_b)_plan|
    max_trunk_yaw_error_rad: float
    max_stance_drift_m: float  # max distance of a stance foot from its foothold (simulated FK)
    max_force_error_N: float  # max over samples and stance feet of |λ_sim − λ_plan|
    max_planned_force_N: float  # max |λ_plan|, for scale
    unstable_rate_1_s: float  # largest real eigenvalue of the linearised dynamics at mid-phase (> 0: unstable)
    diverged_at_s: float | None = None  # the open-loop state left the model's domain here (KKT singular or
    # non-finite); the errors above are then over the samples before it


@dataclass(frozen=True)
class SimulationResult:
    """Samples of all phases in order; a switch time appears twice (end of one phase, start of the next)."""

    t: np.ndarray  # (K,)
    phase: np.ndarray  # (K,) int
    q: np.ndarray  # (K, 9) simulated
    v: np.ndarray  # (K, 9)
    contact_forces: np.ndarray  # (K, 3, 2) simulated force of the wall on each foot, zero when swinging
    tau: np.ndarray  # (K, 6) the torques fed in
    planned_q: np.ndarray  # (K, 9)
    planned_forces: np.ndarray  # (K, 3, 2) from analyse_torques on the plan
    stance_drift_m: np.ndarray  # (K, 3): distance of each stance foot from its foothold, 0 when swinging
    phases: tuple[PhaseDeviation, ...]
    dt_s: float
    baumgarte_omega: float
    baumgarte_zeta: float
    restart_s: float | None = None  # reset to the plan every restart_s (None: open loop through each phase)

    @property
    def joint_error_rad(self) -> np.ndarray:
        """(K,) max |q_sim − q_plan| over the six joints."""
        return np.abs(self.q[:, BASE_DOF:] - self.planned_q[:, BASE_DOF:]).max(axis=1)


class ContactDynamics:
    """Constrained forward dynamics of the robot with some feet pinned on their footholds."""

    def __init__(self, robot: Robot, stance_legs: tuple[int, ...], footholds: np.ndarray,
                 omega: float = BAUMGARTE_OMEGA, zeta: float = BAUMGARTE_ZETA):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.frames = [robot.foot_frame_ids[leg - 1] for leg in stance_legs]
        self.legs = tuple(stance_legs)
        self.targets = np.concatenate([np.asarray(footholds[leg - 1], float) for leg in stance_legs]) \
            if stance_legs else np.zeros(0)
        self.omega, self.zeta = omega, zeta
        self._zero = np.zeros(self.model.nv)

    def __call__(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Acceleration (9,) and contact forces (3, 2) for state (q, v) and joint torques τ (6,)."""
        model, data = self.model, self.data
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        bias = pin.rnea(model, data, q, v, self._zero).copy()
        rhs_dyn = -bias
        rhs_dyn[BASE_DOF:] += tau
        forces = np.zeros((3, 2))
        n = 2 * len(self.frames)
        if n == 0:
            return np.linalg.solve(mass, rhs_dyn), forces
        pin.forwardKinematics(model, data, q, v, self._zero)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = np.vstack([pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:2] for f in self.frames])
        gamma = np.concatenate([
            pin.getFrameClassicalAcceleration(model, data, f, pin.LOCAL_WORLD_ALIGNED).linear[:2]
            for f in self.frames
        ])
        pos = np.concatenate([data.oMf[f].translation[:2] for f in self.frames])
        err, err_d = pos - self.targets, jac @ v
        kkt = np.zeros((model.nv + n, model.nv + n))
        kkt[: model.nv, : model.nv] = mass
        kkt[: model.nv, model.nv :] = jac.T
        kkt[model.nv :, : model.nv] = jac
        rhs = np.concatenate([rhs_dyn, -gamma - 2.0 * self.zeta * self.omega * err_d - self.omega**2 * err])
        sol = np.linalg.solve(kkt, rhs)
        forces[[leg - 1 for leg in self.legs]] = -sol[model.nv :].reshape(-1, 2)
        return sol[: model.nv], forces

    def feet(self, q: np.ndarray) -> np.ndarray:
        """(3, 2) world (x, y) of all feet."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.stack([self.data.oMf[f].translation[:2].copy() for f in self.robot.foot_frame_ids])


def phase_times(phase: Phase, dt_s: float) -> tuple[np.ndarray, float]:
    """Step start times of a phase and the (uniform) step, the last step ending exactly at the phase end."""
    n = max(1, int(round(phase.duration_s / dt_s)))
    h = phase.duration_s / n
    return phase.start_s + h * np.arange(n), h


class Evaluator:
    """Constrained accelerations of a batch of states, each with its own pinned feet and targets: the C++
    library in one call where it is built, else `ContactDynamics` state by state (the same equations)."""

    def __init__(self, robot: Robot, omega: float, zeta: float):
        self.robot, self.omega, self.zeta = robot, omega, zeta
        self.batch = batch_dynamics(robot)
        self._python: dict[tuple, ContactDynamics] = {}

    def __call__(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, stance: np.ndarray,
                 targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(S, 9) accelerations and (S, 3, 2) forces; NaN rows for states where the KKT system is singular."""
        u = np.zeros_like(v)
        u[:, BASE_DOF:] = tau
        if self.batch is not None:
            return self.batch.contact_forward(q, v, u, stance, targets, self.omega, self.zeta)
        acc, forces = np.full_like(v, np.nan), np.full((q.shape[0], 3, 2), np.nan)
        for k in range(q.shape[0]):
            legs = tuple(int(i) + 1 for i in np.flatnonzero(stance[k]))
            key = (legs, targets[k].tobytes())
            dyn = self._python.get(key)
            if dyn is None:
                dyn = self._python[key] = ContactDynamics(self.robot, legs, targets[k], self.omega, self.zeta)
            try:
                acc[k], forces[k] = dyn(q[k], v[k], tau[k])
            except np.linalg.LinAlgError:  # a diverged state reached a singular contact configuration
                pass
        return acc, forces


@dataclass
class _Run:
    """One phase's simulation: its grid, planned torques at the RK4 stages, and what is recorded."""

    phase: Phase
    starts: np.ndarray  # (n,) step start times
    h: float
    plan: Trajectory  # at right-sided step starts, midpoints, left-sided ends, then the exact phase start
    tau_r: np.ndarray  # (n, 6) planned torques there
    tau_m: np.ndarray
    tau_l: np.ndarray
    planned_tau: np.ndarray  # (3n + 1, 6)
    planned_forces: np.ndarray  # (3n + 1, 3, 2)
    stance: np.ndarray  # (3,) 1.0 where the foot is pinned
    targets: np.ndarray  # (3, 2)
    q: np.ndarray  # (n + 1, 9) simulated, NaN where not reached
    v: np.ndarray
    forces: np.ndarray  # (n + 1, 3, 2)
    diverged_at: float | None = None

    @property
    def n(self) -> int:
        return self.starts.size


def _prepare(robot: Robot, phase: Phase, traj_fn: Callable[[np.ndarray], Trajectory], dt_s: float) -> _Run:
    starts, h = phase_times(phase, dt_s)
    n = starts.size
    ends = starts + h
    ends[-1] = phase.end_s
    # step starts right-sided, midpoints, step ends left-sided, then the exact phase start
    samples = np.concatenate([starts + SWITCH_EPS_S, starts + 0.5 * h, ends - SWITCH_EPS_S, [phase.start_s]])
    plan = traj_fn(samples)
    if not np.all(plan.phase == phase.index):
        raise ValueError(f"simulate: traj_fn labels some samples of phase {phase.index} with another phase")
    tau, forces = planned_torques(robot, plan)
    legs = phase.stance_legs if phase.is_swing else (1, 2, 3)
    stance = np.array([1.0 if leg in legs else 0.0 for leg in (1, 2, 3)])
    nan = np.full((n + 1, 9), np.nan)
    return _Run(phase, starts, h, plan, tau[:n], tau[n : 2 * n], tau[2 * n : 3 * n], tau, forces, stance,
                np.asarray(phase.footholds_start_m, float), nan.copy(), nan.copy(), np.full((n + 1, 3, 2), np.nan))


def planned_torques(robot: Robot, plan: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Joint torques (K, 6) and least-Στ² stance forces (K, 3, 2) that realise a planned motion, as in
    `analysis.dynamics.analyse_torques` (the library's batched rnea where it is built)."""
    batch = batch_dynamics(robot)
    if batch is None:
        torques = analyse_torques(robot, plan)
        return torques.tau, torques.contact_forces
    tau_full, jac = batch.inverse(plan.q, plan.v, plan.a)
    planar = jac[:, :, :2, :]
    forces = resolve_contact_forces_batch(tau_full, planar, plan.stance)
    net = tau_full - np.einsum("kicv,kic->kv", planar, forces)
    return net[:, BASE_DOF:], forces


StageTorques = Callable[[int, np.ndarray, np.ndarray], np.ndarray]  # (RK4 stage 0–3, q, v) → joint torques (S, 6)


@dataclass(frozen=True)
class Rk4Step:
    """One RK4 step of a batch: the new state, and the acceleration and wall forces at the step's start."""

    q: np.ndarray  # (S, 9)
    v: np.ndarray
    a: np.ndarray  # (S, 9) at the start (stage 1)
    forces: np.ndarray  # (S, 3, 2) at the start
    stages_finite: np.ndarray  # (S,) bool: every stage's acceleration finite


def rk4_step(evaluate: Evaluator, q0: np.ndarray, v0: np.ndarray, h: np.ndarray | float, torques: StageTorques,
             stance: np.ndarray, targets: np.ndarray) -> Rk4Step:
    """The classical RK4 step of (q, v) under the constrained dynamics of `evaluate`, for a batch of states.

    `torques(stage, q, v)` gives the joint torques at each stage's state: the planned ones pre-sampled at the
    step's start, midpoint (twice) and end for the open-loop simulation, a feedback law for the execution
    (`tripod_opt.execution`), which integrates the same way.
    """
    a1, lam = evaluate(q0, v0, torques(0, q0, v0), stance, targets)
    q2, v2 = q0 + 0.5 * h * v0, v0 + 0.5 * h * a1
    a2, _ = evaluate(q2, v2, torques(1, q2, v2), stance, targets)
    q3, v3 = q0 + 0.5 * h * v2, v0 + 0.5 * h * a2
    a3, _ = evaluate(q3, v3, torques(2, q3, v3), stance, targets)
    q4, v4 = q0 + h * v3, v0 + h * a3
    a4, _ = evaluate(q4, v4, torques(3, q4, v4), stance, targets)
    q_new = q0 + h / 6.0 * (v0 + 2.0 * v2 + 2.0 * v3 + v4)
    v_new = v0 + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    finite = np.all(np.isfinite(np.concatenate([a1, a2, a3, a4], axis=1)), axis=1)
    return Rk4Step(q_new, v_new, a1, lam, finite)


class _Planned:
    """`rk4_step`'s torques of the open-loop simulation: the plan's, pre-sampled at the step's start, midpoint
    (stages 1 and 2) and end, whatever the state."""

    def __init__(self, taus: np.ndarray):
        self.taus = taus  # (3, S, 6)

    def __call__(self, stage: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.taus[(0, 1, 1, 2)[stage]]


def _integrate(runs: list[_Run], evaluate: Evaluator, restarts: list[float | None]) -> None:
    """RK4 of every run — each phase, and each restart segment of it (`restarts[r]` for run r) — in lockstep,
    one batch per stage."""
    segments = []  # (run, first step, steps)
    for r, (run, restart_s) in enumerate(zip(runs, restarts)):
        every = run.n if restart_s is None else max(1, int(round(restart_s / run.h)))
        segments += [(r, k0, min(every, run.n - k0)) for k0 in range(0, run.n, every)]
    n_seg, width = len(segments), max(length for _, _, length in segments)
    seg_len = np.array([length for _, _, length in segments])
    # per segment and step: the planned torques at the stages (padded past the segment's end)
    taus = np.zeros((3, n_seg, width, 6))
    for s_idx, (r, k0, length) in enumerate(segments):
        for i, tau in enumerate((runs[r].tau_r, runs[r].tau_m, runs[r].tau_l)):
            taus[i, s_idx, :length] = tau[k0 : k0 + length]
    h = np.array([runs[r].h for r, _, _ in segments])[:, None]
    stance = np.stack([runs[r].stance for r, _, _ in segments])
    targets = np.stack([runs[r].targets for r, _, _ in segments])
    q = np.stack([runs[r].plan.q[-1] if k0 == 0 else runs[r].plan.q[k0] for r, k0, _ in segments])
    v = np.stack([runs[r].plan.v[-1] if k0 == 0 else runs[r].plan.v[k0] for r, k0, _ in segments])
    q_out, v_out = np.full((n_seg, width, 9), np.nan), np.full((n_seg, width, 9), np.nan)
    lam_out = np.full((n_seg, width, 3, 2), np.nan)
    failed_at = np.full(n_seg, -1)  # step whose stage evaluation failed (−2: the step's result was non-finite)
    alive = np.ones(n_seg, dtype=bool)
    for j in range(width):
        act = np.flatnonzero(alive & (j < seg_len))
        if act.size == 0:
            break
        step = rk4_step(evaluate, q[act], v[act], h[act], _Planned(taus[:, act, j]), stance[act], targets[act])
        q_new, v_new, lam, stage_ok = step.q, step.v, step.forces, step.stages_finite
        step_ok = stage_ok & np.all(np.isfinite(q_new), axis=1) & np.all(np.isfinite(v_new), axis=1)
        lam_out[act[stage_ok], j] = lam[stage_ok]
        q_out[act[step_ok], j], v_out[act[step_ok], j] = q_new[step_ok], v_new[step_ok]
        # a diverged open-loop state left the model's domain (singular contacts, or non-finite)
        bad = act[~step_ok]
        failed_at[bad] = np.where(stage_ok[~step_ok], j + 1, j)
        alive[bad] = False
        q[act], v[act] = q_new, v_new
    for run in runs:
        run.q[0], run.v[0] = run.plan.q[-1], run.plan.v[-1]
    for s_idx, (r, k0, length) in enumerate(segments):
        run = runs[r]
        run.q[k0 + 1 : k0 + 1 + length], run.v[k0 + 1 : k0 + 1 + length] = q_out[s_idx, :length], v_out[s_idx, :length]
        run.forces[k0 : k0 + length] = lam_out[s_idx, :length]
        if failed_at[s_idx] >= 0:
            step = k0 + int(failed_at[s_idx])
            at = float(run.starts[step] if step < run.n else run.phase.end_s)
            run.diverged_at = at if run.diverged_at is None else min(run.diverged_at, at)
    for run in runs:
        if run.diverged_at is not None:  # nothing after the first divergence of a phase counts
            after = np.append(run.starts, run.phase.end_s) > run.diverged_at + 1e-15
            run.q[after], run.v[after], run.forces[after] = np.nan, np.nan, np.nan
            continue
        _, lam_end = evaluate(run.q[-1:], run.v[-1:], run.tau_l[-1:], run.stance[None], run.targets[None])
        run.forces[-1] = lam_end[0]


def _unstable_rate_mid(run: _Run, evaluate: Evaluator) -> float:
    """`unstable_rate` of the plan at the middle step of the phase."""
    n, mid = run.n, run.n // 2
    return unstable_rate(evaluate, run.plan.q[n + mid], run.plan.v[n + mid], run.tau_m[mid], run.stance, run.targets)


def _report(robot: Robot, run: _Run, rate: float) -> dict:
    """The per-phase arrays of the simulation (see `simulate_phase`); `rate`: the plan's `unstable_rate`."""
    n = run.n
    out_rows = np.concatenate([np.arange(n), [3 * n - 1]])  # right-sided step starts, then the left-sided end
    dyn = ContactDynamics(robot, (), np.zeros((3, 2)))
    feet = np.stack([dyn.feet(qk) if np.all(np.isfinite(qk)) else np.full((3, 2), np.nan) for qk in run.q])
    drift = np.zeros((n + 1, 3))
    for leg in np.flatnonzero(run.stance):
        drift[:, leg] = np.linalg.norm(feet[:, leg] - run.targets[leg], axis=1)
    return {
        "t": np.concatenate([run.starts, [run.phase.end_s]]), "q": run.q, "v": run.v, "forces": run.forces,
        "tau": run.planned_tau[out_rows], "planned_q": run.plan.q[out_rows],
        "planned_forces": run.planned_forces[out_rows], "drift": drift, "unstable_rate": rate,
        "diverged_at_s": run.diverged_at,
    }


def _simulate(robot: Robot, phases, traj_fn, dt_s, omega, zeta, restarts) -> list[list[dict]]:
    """Per entry of `restarts`, the per-phase arrays of every phase. The plan is sampled and its torques are
    computed once for all of them, and all are integrated in one lockstep batch."""
    evaluate = Evaluator(robot, omega, zeta)
    plans = [_prepare(robot, phase, traj_fn, dt_s) for phase in phases]
    runs = [replace(plan, q=plan.q.copy(), v=plan.v.copy(), forces=plan.forces.copy()) for _ in restarts
            for plan in plans]
    _integrate(runs, evaluate, [restart_s for restart_s in restarts for _ in plans])
    rates = [_unstable_rate_mid(plan, evaluate) for plan in plans]  # of the plan: the same for every entry
    n = len(plans)
    return [[_report(robot, run, rate) for run, rate in zip(runs[k * n:(k + 1) * n], rates)]
            for k in range(len(restarts))]


def simulate_phase(robot: Robot, phase: Phase, traj_fn: Callable[[np.ndarray], Trajectory], dt_s: float = 1e-3,
                   omega: float = BAUMGARTE_OMEGA, zeta: float = BAUMGARTE_ZETA,
                   restart_s: float | None = None) -> dict:
    """RK4 through one phase from the planned state at its start; arrays of the n + 1 samples.

    With `restart_s` the state is reset to the plan every `restart_s` (multiple shooting): the samples
    at a reset hold the state *arriving* there, so the error reported is that of one segment.
    """
    return _simulate(robot, [phase], traj_fn, dt_s, omega, zeta, [restart_s])[0][0]


def unstable_rate(evaluate: Evaluator, q: np.ndarray, v: np.ndarray, tau: np.ndarray, stance: np.ndarray,
                  targets: np.ndarray, step: float = 1e-7) -> float:
    """Largest real part (1/s) of the eigenvalues of the linearised constrained dynamics at (q, v, τ).

    Central differences of (q, v) ↦ (v, a) in all 18 directions (one batch); the constraint-violating
    directions give the Baumgarte roots −ω, so the largest real part is that of the motion on the contact
    manifold.
    """
    nv = q.size
    x0 = np.concatenate([q, v])
    dx = step * np.eye(2 * nv)
    x = np.concatenate([x0 + dx, x0 - dx])
    m = x.shape[0]
    acc, _ = evaluate(x[:, :nv], x[:, nv:], np.tile(tau, (m, 1)), np.tile(stance, (m, 1)), np.tile(targets, (m, 1, 1)))
    f = np.concatenate([x[:, nv:], acc], axis=1)
    jac = ((f[: 2 * nv] - f[2 * nv :]) / (2 * step)).T
    return float(np.max(np.linalg.eigvals(jac).real))


def _deviation(phase: Phase, run: dict) -> PhaseDeviation:
    q, qp = run["q"], run["planned_q"]
    joint = np.abs(q[:, BASE_DOF:] - qp[:, BASE_DOF:]).max(axis=1)
    force_err = np.linalg.norm(run["forces"] - run["planned_forces"], axis=-1)
    return PhaseDeviation(
        phase=phase.index, swing_leg=phase.swing_leg, start_s=phase.start_s, end_s=phase.end_s,
        steps=run["t"].size - 1,
        max_joint_error_rad=float(np.nanmax(joint)),
        final_joint_error_rad=float(joint[-1]),  # NaN when the run diverged before the end
        max_trunk_position_error_m=float(np.nanmax(np.linalg.norm(q[:, :2] - qp[:, :2], axis=1))),
        max_trunk_yaw_error_rad=float(np.nanmax(np.abs(q[:, 2] - qp[:, 2]))),
        max_stance_drift_m=float(np.nanmax(run["drift"])),
        max_force_error_N=float(np.nanmax(force_err)),
        max_planned_force_N=float(np.linalg.norm(run["planned_forces"], axis=-1).max()),
        unstable_rate_1_s=run["unstable_rate"],
        diverged_at_s=run["diverged_at_s"],
    )


def simulate_gait(robot: Robot, gait: Gait, traj_fn: Callable[[np.ndarray], Trajectory], dt_s: float = 1e-3,
                  omega: float = BAUMGARTE_OMEGA, zeta: float = BAUMGARTE_ZETA,
                  restart_s: float | None = None) -> SimulationResult:
    """Forward-simulate every phase of `gait` under the planned torques of `traj_fn` (e.g. `lambda t:
    ocp.trajectory(x, t)`), each from the planned state at its start; compare with the plan.

    `restart_s=None`: open loop through each phase. A number: reset to the plan every `restart_s`
    (multiple shooting), which separates the consistency of torques and motion from open-loop growth.
    """
    return simulate_gaits(robot, gait, traj_fn, dt_s, omega, zeta, restarts=(restart_s,))[0]


def simulate_gaits(robot: Robot, gait: Gait, traj_fn: Callable[[np.ndarray], Trajectory], dt_s: float = 1e-3,
                   omega: float = BAUMGARTE_OMEGA, zeta: float = BAUMGARTE_ZETA,
                   restarts: tuple[float | None, ...] = (None, 0.1)) -> tuple[SimulationResult, ...]:
    """`simulate_gait` for each entry of `restarts` (default: open loop, and restarted every 0.1 s), in order.

    The same as calling `simulate_gait` once per entry, but the plan is sampled and its torques computed once,
    and every simulation is integrated in one batch: the restarted segments ride along with the first steps of
    the open-loop ones.
    """
    results = []
    for restart_s, runs in zip(restarts, _simulate(robot, gait.phases, traj_fn, dt_s, omega, zeta, restarts)):

        def cat(key, runs=runs):
            return np.concatenate([r[key] for r in runs])

        results.append(SimulationResult(
            t=cat("t"), phase=np.concatenate([np.full(r["t"].size, p.index) for r, p in zip(runs, gait.phases)]),
            q=cat("q"), v=cat("v"), contact_forces=cat("forces"), tau=cat("tau"), planned_q=cat("planned_q"),
            planned_forces=cat("planned_forces"), stance_drift_m=cat("drift"),
            phases=tuple(_deviation(p, r) for p, r in zip(gait.phases, runs)),
            dt_s=dt_s, baumgarte_omega=omega, baumgarte_zeta=zeta, restart_s=restart_s,
        ))
    return tuple(results)


def simulation_summary(result: SimulationResult) -> dict:
    """JSON-ready figures of the forward simulation for summary.json."""
    phases = {str(d.phase): {k: (float(v) if isinstance(v, float) else v) for k, v in d.__dict__.items()
                             if k != "phase"} for d in result.phases}
    worst = {key: max(getattr(d, key) for d in result.phases) for key in (
        "max_joint_error_rad", "max_trunk_position_error_m", "max_trunk_yaw_error_rad", "max_stance_drift_m",
        "max_force_error_N")}
    return {
        "integrator": "RK4, fixed step, each phase from the planned state at its start",
        "dt_s": result.dt_s,
        "restart_s": result.restart_s,
        "contacts": "stance feet pinned (x, y); KKT of crba/rnea/frame Jacobians (Pinocchio)",
        "torques": "planned, analyse_torques (least sum tau^2), sampled at every RK4 stage",
        "baumgarte": {"omega_rad_s": result.baumgarte_omega, "zeta": result.baumgarte_zeta},
        **worst,
        "phases": phases,
    }
