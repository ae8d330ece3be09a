"""The closed-loop execution of a plan by a batch of robots, integrated together in lockstep.

Each sample of the batch is a robot (the execution robot, or a perturbed copy: `errors`) with its own errors;
all share the plan, the grid (`plan.execution_grid`) and the actuation. Per RK4 step (`checks.simulate.rk4_step`,
the forward simulation's step; the constrained dynamics of all the batch's robots in one library call,
`model.native.ModelBatch`), the joint torques at every stage come from the actuation at that stage's state:

- position servos: the servo loop (`servo_loop`) on the error between the command in force and the measured
  angle, clipped to the servo line;
- torque control: the command in force (plan torque plus LQR feedback, `lqr`, computed at its command's start
  from the measured state), clipped to the servo line at the stage's speed.

A command issued at step g is in force for a sample from step g + its delay on (before the first command:
the first). Stance feet are pinned where they are (`checks.simulate`'s Baumgarte-stabilised KKT system): first on the
plan's footholds plus the sample's placement error, each leg's angles from the closed-form IK of the plan's
trunk pose, where the robot settles on its three feet under the first command for `SETTLE_S` before t = 0
(`_settle`), and starts the cycle from that pose with the plan's velocity at t = 0 (a periodic gait is in
motion there), made consistent with the pinned feet; at touchdown where the executed swing foot is, after a
perfectly plastic impact (v⁺ = v − M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹J v, the feet's velocity zeroed; the same map makes the
initial velocity consistent). A lift-off releases the foot.

Checked at every step: the ZMP margin on the support line (swing phases), the joint limits, each joint's run
of saturated steps, and divergence (a non-finite state ends that sample). Recorded every `record_every` steps
of each phase (about `output.dt_s`) and at the cycle's end, for the grip analysis and the trajectory files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from tripod_opt.analysis.stability import ZmpOnLine, zmp_on_support_line
from tripod_opt.checks.simulate import BAUMGARTE_OMEGA, BAUMGARTE_ZETA, Evaluator, rk4_step
from tripod_opt.execution.errors import SampleErrors
from tripod_opt.execution.lqr import LqrSchedule
from tripod_opt.execution.plan import Grid, Plan
from tripod_opt.execution.servo_loop import Backlash, ServoLoop, on_servo_line, servo_torque
from tripod_opt.model.kinematics import UnreachableError, inverse_kinematics
from tripod_opt.model.native import ModelBatch, new_batch_dynamics
from tripod_opt.model.robot import BASE_DOF, Robot

SETTLE_S = 0.5  # s of the robot settling on its placed feet before t = 0 (`_settle`): the servo poles are
# near 100-170 rad/s, so their transients are long gone


@dataclass(frozen=True)
class Actuation:
    """How the joints are driven (`execution.mode`): "position" servos on `command_q`, or "torque" with `lqr`."""

    mode: str
    loop: ServoLoop  # the servo line limits both; the loop's gains serve the position mode
    command_q: np.ndarray | None = None  # (N, 6) the plan's joint angles at the commands
    stage_q: np.ndarray | None = None  # (G, 3, 6) instead, the ideal commander's: the plan at each step's stages
    lqr: LqrSchedule | None = None
    feedback: bool = True  # torque mode: False feeds the plan's torques alone


@dataclass
class Event:
    """A failure found while integrating: what, when (first time), and the joint (0–5) or foot (0–2)."""

    kind: str
    time_s: float
    phase: int
    where: int | None = None
    value: float | None = None
    detail: str | None = None  # the grip's: which limit


@dataclass
class SampleRun:
    """One sample's executed cycle: the records (K samples) and what the step checks found."""

    t: np.ndarray  # (K,)
    phase: np.ndarray  # (K,)
    q: np.ndarray  # (K, 9)
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray  # (K, 6) applied
    forces: np.ndarray  # (K, 3, 2) simulated
    feet: np.ndarray  # (K, 3, 2) where each stance foot is pinned (NaN while it swings)
    zmp_s: np.ndarray  # (K,) NaN outside swing phases
    min_zmp_margin_m: float
    saturated_s: np.ndarray  # (6,) time each joint spent on its servo line
    longest_saturation_s: np.ndarray  # (6,)
    events: list[Event] = field(default_factory=list)


class RobotsEvaluator:
    """`checks.simulate.Evaluator`'s call for a batch whose state s belongs to robot s."""

    def __init__(self, robots: list[Robot], omega: float = BAUMGARTE_OMEGA, zeta: float = BAUMGARTE_ZETA):
        self.omega, self.zeta = omega, zeta
        batches = [new_batch_dynamics(r) for r in robots]
        self.batch = ModelBatch(batches) if all(b is not None for b in batches) else None
        self.python = None if self.batch is not None else [Evaluator(r, omega, zeta) for r in robots]

    def __call__(self, q, v, tau, stance, targets):
        u = np.zeros_like(v)
        u[:, BASE_DOF:] = tau
        if self.batch is not None:
            return self.batch.contact_forward(q, v, u, stance, targets, self.omega, self.zeta)
        parts = [ev(q[s:s + 1], v[s:s + 1], tau[s:s + 1], stance[s:s + 1], targets[s:s + 1])
                 for s, ev in enumerate(self.python)]
        return np.concatenate([a for a, _ in parts]), np.concatenate([f for _, f in parts])


def _feet(robot: Robot, data: pin.Data, q: np.ndarray) -> np.ndarray:
    pin.framesForwardKinematics(robot.model, data, q)
    return np.stack([data.oMf[f].translation[:2].copy() for f in robot.foot_frame_ids])


def plastic_impact(robot: Robot, q: np.ndarray, v: np.ndarray, legs: tuple[int, ...]) -> np.ndarray:
    """v⁺ = v − M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹J v: the velocity after the feet `legs` are stopped by a plastic contact
    (the impulse that zeroes their velocity; Featherstone, "Rigid Body Dynamics Algorithms", 2008, ch. 11)."""
    model = robot.model
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = np.vstack([pin.getFrameJacobian(model, data, robot.foot_frame_ids[leg - 1],
                                          pin.LOCAL_WORLD_ALIGNED)[:2] for leg in legs])
    m_inv_jt = np.linalg.solve(mass, jac.T)
    return v - m_inv_jt @ np.linalg.solve(jac @ m_inv_jt, jac @ v)


def stance_of(plan: Plan, phase: int) -> tuple[int, ...]:
    p = plan.gait.phases[phase]
    return p.stance_legs if p.is_swing else (1, 2, 3)


def initial_state(plan: Plan, robot: Robot, errors: SampleErrors) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, feet (3, 2)) at t = 0: the plan's trunk pose, each leg by IK on its (misplaced) foothold with the
    plan's knee branch, the plan's velocity made consistent with phase 0's pinned feet. Raises UnreachableError."""
    q, v, _ = plan.at(np.array([0.0]), 0)
    q, v = q[0].copy(), v[0].copy()
    feet = np.asarray(plan.gait.phases[0].footholds_start_m, float) + errors.foothold_offset_m
    for i, leg in enumerate(robot.legs):
        rows = slice(BASE_DOF + 2 * i, BASE_DOF + 2 * i + 2)
        knee_sign = 1 if q[rows][1] >= 0 else -1
        q[rows] = inverse_kinematics(leg, q[:3], feet[i], knee_sign, leg_number=i + 1)
    return q, plastic_impact(robot, q, v, stance_of(plan, 0)), feet


class _Checks:
    """The per-step checks of a batch: ZMP margin, joint limits, saturation runs."""

    def __init__(self, samples: int, robot: Robot, grid: Grid):
        self.events: list[list[Event]] = [[] for _ in range(samples)]
        self.min_margin = np.full(samples, np.inf)
        self.run_s = np.zeros((samples, 6))
        self.saturated_s = np.zeros((samples, 6))
        self.longest_s = np.zeros((samples, 6))
        self.lower, self.upper = robot.q_lower, robot.q_upper
        self._seen = [set() for _ in range(samples)]
        self.grid = grid

    def first(self, s: int, event: Event) -> None:
        if event.kind not in self._seen[s]:
            self._seen[s].add(event.kind)
            self.events[s].append(event)

    def step(self, g: int, alive: np.ndarray, q: np.ndarray, forces: np.ndarray, feet: np.ndarray,
             stance_legs: tuple[int, ...], saturated: np.ndarray, limit_s: float) -> np.ndarray:
        """Check the state at the start of step g; returns the ZMP s (S,) (NaN outside swing)."""
        t, phase, h = float(self.grid.step_t[g]), int(self.grid.step_phase[g]), float(self.grid.step_h[g])
        z = _zmp(feet, forces, stance_legs)
        s_line = np.full(q.shape[0], np.nan) if z is None else z.s
        if z is not None:
            margin = np.where(alive, z.margin_m, np.inf)
            self.min_margin = np.minimum(self.min_margin, margin)
            for s in np.flatnonzero(margin < 0.0):
                self.first(s, Event("zmp", t, phase, None, float(margin[s])))
        joints = q[:, BASE_DOF:]
        for s in np.flatnonzero(alive & np.any((joints < self.lower) | (joints > self.upper), axis=1)):
            j = int(np.argmax(np.maximum(self.lower - joints[s], joints[s] - self.upper)))
            self.first(s, Event("joint_limit", t, phase, j, float(joints[s, j])))
        self.run_s = np.where(saturated, self.run_s + h, 0.0)
        self.saturated_s += np.where(saturated, h, 0.0)
        self.longest_s = np.maximum(self.longest_s, self.run_s)
        for s in np.flatnonzero(alive & np.any(self.run_s > limit_s, axis=1)):
            j = int(np.argmax(self.run_s[s]))
            self.first(s, Event("saturation", t + h, phase, j, float(self.run_s[s, j])))
        return s_line


class _Actuators:
    """The joint torques of a batch at any state of the step being integrated (`rk4_step`'s `torques`): the
    command in force for each sample, its measured angles' noise, its gain error and the gearbox gaps. The
    first stage's torque and saturation flags are kept: the step's record and checks use them."""

    def __init__(self, actuation: Actuation, gain: np.ndarray, commands: int):
        self.actuation, self.gain = actuation, gain
        self.backlash = Backlash(gain.shape[0], actuation.loop)
        self.issued = np.zeros((gain.shape[0], commands, 6))  # torque mode: each command as issued
        self.rows = np.arange(gain.shape[0])
        self.active = np.zeros(gain.shape[0], dtype=int)  # the command in force (ideal commander: the step)
        self.noise = np.zeros((gain.shape[0], 6))
        self.holding = False  # settling: the first command as it is at t = 0, at every stage
        self.tau0 = self.saturated0 = np.zeros((gain.shape[0], 6))

    def issue(self, j: int, q: np.ndarray, v: np.ndarray, noise: np.ndarray, feet: FeetJacobians,
              stance_legs: tuple[int, ...], hold: bool = False) -> None:
        """Torque mode: command j from the state measured at its start (`hold`: about the plan's pose at rest)."""
        if self.actuation.mode == "torque":
            self.issued[:, j] = _torque_command(self.actuation, j, q, v, noise, self.gain, feet, stance_legs, hold)

    def __call__(self, stage: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        act, loop = self.actuation, self.actuation.loop
        omega = v[:, BASE_DOF:]
        if act.mode == "position":
            command = (act.command_q[self.active] if act.stage_q is None
                       else act.stage_q[self.active, 0 if self.holding else (0, 1, 1, 2)[stage]])
            error = command - (q[:, BASE_DOF:] + self.noise)
            tau, saturated = servo_torque(loop, self.gain, error, omega)
        else:
            tau, saturated = on_servo_line(self.issued[self.rows, self.active], omega, loop.stall_Nm,
                                           loop.no_load_rad_s)
        if stage == 0:
            self.tau0, self.saturated0 = tau, saturated
        return np.where(self.backlash.transmits(), tau, 0.0)


def execute(plan: Plan, grid: Grid, actuation: Actuation, robots: list[Robot], errors: list[SampleErrors],
            record_every: int, max_saturation_s: float) -> list[SampleRun]:
    """Execute `plan` on every robot of the batch with its errors (module docstring)."""
    n = len(robots)
    evaluate = RobotsEvaluator(robots)
    q, v = np.zeros((n, 9)), np.zeros((n, 9))
    targets = np.full((n, 3, 2), np.nan)
    alive = np.ones(n, dtype=bool)
    dead_after = np.full(n, np.inf)  # records after this time do not count (a diverged or unplaced sample)
    checks = _Checks(n, robots[0], grid)
    for s, (robot, err) in enumerate(zip(robots, errors)):
        try:
            q[s], v[s], targets[s] = initial_state(plan, robot, err)
        except UnreachableError as exc:
            alive[s], dead_after[s] = False, -np.inf
            q[s], v[s], targets[s] = plan.q[0], 0.0, plan.gait.phases[0].footholds_start_m
            checks.first(s, Event("unreachable", 0.0, 0, exc.leg - 1 if exc.leg else None))
    delay = np.array([int(round(e.delay_s / grid.step)) for e in errors])
    noise = np.stack([e.noise_rad[:grid.command_t.size] for e in errors])  # (S, N, 6)
    actuators = _Actuators(actuation, np.stack([e.gain_scale for e in errors]), grid.command_t.size)
    feet_jacobians = FeetJacobians(robots)
    q, v = _settle(evaluate, actuators, grid, q, v, targets, noise[:, 0], feet_jacobians)
    v0 = plan.at(np.array([0.0]), 0)[1][0]  # the cycle starts in motion: the plan's velocity, made consistent
    for s in np.flatnonzero(alive):
        v[s] = plastic_impact(robots[s], q[s], v0, stance_of(plan, 0))
    records: list[tuple] = []
    steps_in_phase, legs, stance = 0, (), np.zeros((n, 3))
    for g in range(grid.steps):
        phase = int(grid.step_phase[g])
        if g == 0 or phase != grid.step_phase[g - 1]:
            if g > 0:
                _switch(plan, robots, q, v, targets, alive, int(grid.step_phase[g - 1]), phase)
            legs = stance_of(plan, phase)
            stance = np.tile([1.0 if leg in legs else 0.0 for leg in (1, 2, 3)], (n, 1))
            steps_in_phase = 0
        j = int(grid.step_command[g])
        if g == grid.command_step[j]:
            actuators.issue(j, q, v, noise[:, j], feet_jacobians, legs)
        actuators.active = np.maximum(g - delay, 0) if actuation.stage_q is not None else \
            grid.step_command[np.maximum(g - delay, 0)]
        actuators.noise = noise[:, j]
        h = float(grid.step_h[g])
        step = rk4_step(evaluate, q, v, h, actuators, stance, targets)
        applied = np.where(actuators.backlash.transmits(), actuators.tau0, 0.0)
        feet = np.where(stance[:, :, None] > 0, targets, np.nan)
        s_line = checks.step(g, alive, q, step.forces, feet, legs, actuators.saturated0, max_saturation_s)
        if steps_in_phase % record_every == 0:
            records.append((grid.step_t[g], phase, q.copy(), v.copy(), step.a, applied, step.forces, feet, s_line))
        actuators.backlash.advance(actuators.tau0, h)
        ok = step.stages_finite & np.all(np.isfinite(step.q), axis=1) & np.all(np.isfinite(step.v), axis=1)
        for s in np.flatnonzero(alive & ~ok):
            checks.first(s, Event("diverged", float(grid.step_t[g]), phase))
            dead_after[s] = grid.step_t[g]
        alive &= ok
        q = np.where(alive[:, None], step.q, q)
        v = np.where(alive[:, None], step.v, v)
        steps_in_phase += 1
    tau = actuators(0, q, v)  # the command in force at the cycle's end
    acc, forces = evaluate(q, v, tau, stance, targets)
    feet = np.where(stance[:, :, None] > 0, targets, np.nan)
    records.append((grid.end_s, int(grid.step_phase[-1]), q.copy(), v.copy(), acc, tau, forces, feet,
                    _zmp_s(feet, forces, legs)))
    return _runs(records, checks, dead_after)


def _settle(evaluate: RobotsEvaluator, actuators: _Actuators, grid: Grid, q: np.ndarray, v: np.ndarray,
            targets: np.ndarray, noise: np.ndarray, feet_jacobians: FeetJacobians) -> tuple[np.ndarray, np.ndarray]:
    """The robot put on the wall: all three feet pinned where they were placed, the first command held (in
    torque mode re-issued every command period) for SETTLE_S, unchecked; the state it comes to rest in starts
    the cycle. Without it a sample would start where the IK put it, its servos fighting the misplaced feet at
    once, and its first milliseconds would be an artefact of that start."""
    stance = np.ones((q.shape[0], 3))
    h = grid.step
    period = max(1, int(round(grid.command_period[0] / h)))
    actuators.active, actuators.noise, actuators.holding = np.zeros(q.shape[0], dtype=int), noise, True
    for k in range(int(round(SETTLE_S / h))):
        if k % period == 0:
            actuators.issue(0, q, v, noise, feet_jacobians, (1, 2, 3), hold=True)
        step = rk4_step(evaluate, q, v, h, actuators, stance, targets)
        ok = step.stages_finite[:, None] & np.isfinite(step.q) & np.isfinite(step.v)
        q, v = np.where(ok, step.q, q), np.where(ok, step.v, v)
        actuators.backlash.advance(actuators.tau0, h)
    actuators.holding = False
    return q, v


def _zmp(feet: np.ndarray, forces: np.ndarray, legs: tuple[int, ...]) -> ZmpOnLine | None:
    """The ZMP of each sample on the support line of the stance feet `legs` (None unless two feet)."""
    if len(legs) != 2:
        return None
    a, b = legs[0] - 1, legs[1] - 1
    return zmp_on_support_line(feet[:, a], feet[:, b], forces[:, a], forces[:, b])


def _zmp_s(feet: np.ndarray, forces: np.ndarray, legs: tuple[int, ...]) -> np.ndarray:
    """The ZMP's line coordinate of each sample (NaN unless two stance feet)."""
    z = _zmp(feet, forces, legs)
    return np.full(feet.shape[0], np.nan) if z is None else z.s


def _switch(plan: Plan, robots: list[Robot], q: np.ndarray, v: np.ndarray, targets: np.ndarray, alive: np.ndarray,
            old: int, new: int) -> None:
    """Touchdown of the old phase's swing foot where it is (a plastic impact), lift-off of the new one's."""
    landing = plan.gait.phases[old].swing_leg
    for s in np.flatnonzero(alive):
        if landing:
            targets[s, landing - 1] = _feet(robots[s], robots[s].model.createData(), q[s])[landing - 1]
        v[s] = plastic_impact(robots[s], q[s], v[s], stance_of(plan, new))


class FeetJacobians:
    """The (x, y) rows of each sample's feet Jacobians at a measured state, on the sample's own robot."""

    def __init__(self, robots: list[Robot]):
        self.robots = robots
        self.data = [r.model.createData() for r in robots]

    def __call__(self, q: np.ndarray, legs: tuple[int, ...]) -> np.ndarray:
        """(S, 2n, 9) for the stance feet `legs`."""
        out = np.zeros((q.shape[0], 2 * len(legs), 9))
        for s, (robot, data) in enumerate(zip(self.robots, self.data)):
            pin.computeJointJacobians(robot.model, data, q[s])
            pin.updateFramePlacements(robot.model, data)
            out[s] = np.vstack([pin.getFrameJacobian(robot.model, data, robot.foot_frame_ids[leg - 1],
                                                     pin.LOCAL_WORLD_ALIGNED)[:2] for leg in legs])
        return out


def on_the_feet_motions(jac: np.ndarray, error: np.ndarray) -> np.ndarray:
    """The part of each sample's error (S, 9) that the pinned feet allow: e − J⁺J e, J⁺ = Jᵀ(JJᵀ)⁻¹ (the
    projection onto the null space of the feet's Jacobian, as constraint-consistent controllers do: Mistry &
    Righetti, "Operational space control of constrained and underactuated systems", RSS 2011)."""
    jjt = jac @ jac.transpose(0, 2, 1)
    normal = np.linalg.solve(jjt, (jac @ error[:, :, None]))
    return error - (jac.transpose(0, 2, 1) @ normal)[:, :, 0]


def _torque_command(actuation: Actuation, j: int, q: np.ndarray, v: np.ndarray, noise: np.ndarray,
                    gain: np.ndarray, feet: FeetJacobians, stance_legs: tuple[int, ...],
                    hold: bool = False) -> np.ndarray:
    """τ_j = τ_plan − K_j δx per sample, δx = x_measured − x_plan restricted to the motions the sample's pinned
    feet allow (`on_the_feet_motions`: the rest no torque can correct, and fed back it would only push the feet
    against the wall, a misplaced foot most of all), the joint rows of K scaled by the sample's gain error
    (`hold`: the reference at rest, for the settling before t = 0)."""
    lqr = actuation.lqr
    if not actuation.feedback:
        return np.tile(lqr.tau_ff[j], (q.shape[0], 1))
    measured_q = q.copy()
    measured_q[:, BASE_DOF:] += noise
    reference = lqr.x_ref[j].copy()
    if hold:
        reference[9:] = 0.0
    jac = feet(measured_q, stance_legs)
    error = np.concatenate([on_the_feet_motions(jac, measured_q - reference[:9]),
                            on_the_feet_motions(jac, v - reference[9:])], axis=1)
    return lqr.tau_ff[j] - gain * (error @ lqr.gains[j].T)


def _runs(records: list[tuple], checks: _Checks, dead_after: np.ndarray) -> list[SampleRun]:
    t = np.array([r[0] for r in records])
    phase = np.array([r[1] for r in records], dtype=int)
    stacked = [np.stack([r[k] for r in records], axis=1) for k in range(2, 9)]  # (S, K, …)
    out = []
    for s in range(dead_after.size):
        q, v, a, tau, forces, feet, zmp_s = (x[s] for x in stacked)
        dead = t > dead_after[s]
        for x in (q, v, a, tau, forces, zmp_s):
            x[dead] = np.nan
        out.append(SampleRun(t, phase, q, v, a, tau, forces, feet, zmp_s, float(checks.min_margin[s]),
                             checks.saturated_s[s].copy(), checks.longest_s[s].copy(),
                             sorted(checks.events[s], key=lambda e: e.time_s)))
    return out

