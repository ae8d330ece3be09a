"""Time-varying LQR along the plan, for torque-controlled joints.

At each command j of the grid the constrained dynamics are linearised about the plan's state and torques,
ẋ = A_j x + B_j τ with x = (q, v) (`linearise`, Pinocchio's derivatives), and discretised exactly for the torque
held over the command period T_j (zero-order hold, by one matrix exponential: Van Loan, "Computing integrals
involving the matrix exponential", IEEE TAC 1978): exp([[A, B], [0, 0]] T) = [[Φ, Γ], [0, I]]. The discrete
Riccati recursion (Anderson & Moore, "Optimal Control: Linear Quadratic Methods", 1990)

    K_j = (R + Γ_jᵀ P_{j+1} Γ_j)⁻¹ Γ_jᵀ P_{j+1} Φ_j,    P_j = Q + Φ_jᵀ P_{j+1} (Φ_j − Γ_j K_j)

runs backwards over the cycle twice, the second pass ending on the first pass's P_0: the gait is periodic, so
the gains at the end of the cycle are those of a robot that goes on climbing. The weights follow Bryson's rule
(Bryson & Ho, "Applied Optimal Control", 1975), Q = diag(1/x_tol²), R = diag(1/τ_tol²)
(`execution.lqr_*_tolerance_*`; the trunk's position and velocity tolerances are the angle's and the rate's
times 0.1 m, the robot's size). The command is

    τ_j = τ_plan(t_j) − K_j δx_j,   δx_j = x_measured(t_j) − x_plan(t_j) on the motions the pinned feet allow

(`rollout.on_the_feet_motions`), held until the next command. The feet's constraint directions are not
controllable (the Baumgarte terms pull them back whatever τ does), but they are stable, which is all the
recursion needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import expm

from tripod_opt.config.execution_sections import ExecutionConfig
from tripod_opt.execution.linearise import ConstrainedDynamicsJacobian
from tripod_opt.execution.plan import Grid, Plan
from tripod_opt.model.robot import Robot

LENGTH_SCALE_M = 0.1  # the robot's size: turns an angle tolerance into a trunk position tolerance
RICCATI_PASSES = 2


@dataclass(frozen=True)
class LqrSchedule:
    """Per command j of the grid: the plan's state (18,) and torques (6,), and the gain K_j (6, 18)."""

    x_ref: np.ndarray  # (N, 18)
    tau_ff: np.ndarray  # (N, 6)
    gains: np.ndarray  # (N, 6, 18)


def bryson_weights(cfg: ExecutionConfig) -> tuple[np.ndarray, np.ndarray]:
    """Q (18, 18) and R (6, 6) of Bryson's rule (module docstring)."""
    angle, rate = cfg.lqr_angle_tolerance_rad, cfg.lqr_rate_tolerance_rad_s
    tol = np.array([angle * LENGTH_SCALE_M] * 2 + [angle] * 7 + [rate * LENGTH_SCALE_M] * 2 + [rate] * 7)
    return np.diag(tol**-2.0), np.eye(6) / cfg.lqr_torque_tolerance_Nm**2


def zero_order_hold(A: np.ndarray, B: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Γ) of ẋ = A x + B u with u held for `period_s`."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    e = expm(block * period_s)
    return e[:n, :n], e[:n, n:]


def plan_state(plan: Plan, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """The plan's state x (N, 18) and torques (N, 6) at the grid's commands."""
    x, tau = np.zeros((grid.command_t.size, 18)), np.zeros((grid.command_t.size, 6))
    for phase in plan.gait.phases:
        rows = np.flatnonzero(grid.command_phase == phase.index)
        q, v, tau[rows] = plan.at(grid.command_t[rows], phase.index)
        x[rows] = np.concatenate([q, v], axis=1)
    return x, tau


def design_lqr(robot: Robot, plan: Plan, grid: Grid, cfg: ExecutionConfig) -> LqrSchedule:
    """The gains along `plan` on `robot` (the execution robot without sampled errors)."""
    x_ref, tau_ff = plan_state(plan, grid)
    jacobian = ConstrainedDynamicsJacobian(robot)
    data = robot.model.createData()
    phi, gamma = [], []
    for j, x in enumerate(x_ref):
        phase = plan.gait.phases[grid.command_phase[j]]
        legs = phase.stance_legs if phase.is_swing else (1, 2, 3)
        pin.framesForwardKinematics(robot.model, data, x[:9])
        feet = np.stack([data.oMf[f].translation[:2] for f in robot.foot_frame_ids])  # pinned where they are
        lin = jacobian(x[:9], x[9:], tau_ff[j], legs, feet)
        f, g = zero_order_hold(lin.A, lin.B, grid.command_period[j])
        phi.append(f)
        gamma.append(g)
    Q, R = bryson_weights(cfg)
    gains = np.zeros((len(phi), 6, 2 * robot.model.nv))
    P = Q
    for _ in range(RICCATI_PASSES):
        for j in range(len(phi) - 1, -1, -1):
            f, g = phi[j], gamma[j]
            pg = P @ g
            gains[j] = np.linalg.solve(R + g.T @ pg, pg.T @ f)
            P = Q + f.T @ P @ (f - g @ gains[j])
            P = 0.5 * (P + P.T)
    return LqrSchedule(x_ref, tau_ff, gains)
