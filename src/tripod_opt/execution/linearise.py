"""Jacobians of the constrained forward dynamics, from Pinocchio's analytical derivatives.

The execution's dynamics (`checks.simulate`) are the KKT system of the pinned stance feet with Baumgarte
terms: with τ_full(q, v, a, λ) = rnea(q, v, a) − Σ J_iᵀ λ_i and p_i the stance feet's (x, y),

    F(a, λ; q, v, τ) = [ τ_full − Sᵀτ ;  p̈_i(q, v, a) + 2ζω ṗ_i(q, v) + ω² (p_i(q) − p_i*) ] = 0,

p̈_i = J_i a + J̇_i v the feet's classical acceleration. The implicit-function theorem gives the derivatives of
the solution (a, λ):

    ∂(a, λ)/∂x = −K⁻¹ ∂F/∂x,    K = ∂F/∂(a, λ) = [[M, −Jᵀ], [J, 0]],    ∂F/∂τ = [−Sᵀ; 0],

with every block of ∂F/∂(q, v) one of Pinocchio's derivative algorithms, never a hand-derived equation of
motion: ∂τ_full/∂(q, v) from `computeRNEADerivatives` and the feet's kinematic Hessian
(`model.point_dynamics.InverseDynamics`), ∂p̈_i/∂(q, v) and ∂ṗ_i/∂q from `computeForwardKinematicsDerivatives`
and `getPointClassicAccelerationDerivatives`. All on the copy of the model with a split planar root
(`split_planar_base`): Pinocchio 4.1's derivative algorithms are wrong for the composite PX·PY·RZ root of
`load_robot`, whose values they share. tests/test_execution_lqr.py checks the result against central finite
differences of the forward dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tripod_opt.checks.simulate import BAUMGARTE_OMEGA, BAUMGARTE_ZETA, ContactDynamics
from tripod_opt.model.point_dynamics import InverseDynamics, split_planar_base
from tripod_opt.model.robot import BASE_DOF, Robot

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Linearised:
    """ẋ = f(x, τ) with x = (q, v) near one state: A = ∂f/∂x (18, 18), B = ∂f/∂τ (18, 6)."""

    a: np.ndarray  # (9,) the acceleration there
    forces: np.ndarray  # (3, 2) the wall's forces there
    A: np.ndarray
    B: np.ndarray


class ConstrainedDynamicsJacobian:
    """The Jacobians of the pinned-feet forward dynamics of one robot (module docstring)."""

    def __init__(self, robot: Robot, omega: float = BAUMGARTE_OMEGA, zeta: float = BAUMGARTE_ZETA):
        self.robot, self.omega, self.zeta = robot, omega, zeta
        self.split = split_planar_base(robot.model)
        self.data = self.split.createData()
        self.inverse = InverseDynamics(self.split, robot.foot_frame_ids)
        self._forward: dict[tuple, ContactDynamics] = {}

    def __call__(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, stance_legs: tuple[int, ...],
                 footholds: np.ndarray) -> Linearised:
        nv = self.split.nv
        key = (stance_legs, np.asarray(footholds, float).tobytes())
        forward = self._forward.get(key)
        if forward is None:
            forward = self._forward[key] = ContactDynamics(self.robot, stance_legs, footholds, self.omega, self.zeta)
        a, forces = forward(q, v, tau)
        d_q, d_v, mass, d_f = (block[0] for block in self.inverse.jacobians(
            [q[None], v[None], a[None], forces.reshape(1, -1)]))
        rows = [2 * (leg - 1) + c for leg in stance_legs for c in (0, 1)]
        d_lam = d_f[:, rows]  # ∂τ_full/∂λ of the stance feet, = −Jᵀ
        jac, c_q, c_v = self._feet_rows(q, v, a, stance_legs)
        n = len(rows)
        kkt = np.zeros((nv + n, nv + n))
        kkt[:nv, :nv], kkt[:nv, nv:], kkt[nv:, :nv] = mass, d_lam, jac
        rhs = -np.block([[d_q, d_v, np.zeros((nv, 6))], [c_q, c_v, np.zeros((n, 6))]])
        rhs[BASE_DOF:nv, 2 * nv:] += np.eye(6)  # −∂F/∂τ = Sᵀ
        solution = np.linalg.solve(kkt, rhs)[:nv]
        A = np.zeros((2 * nv, 2 * nv))
        A[:nv, nv:] = np.eye(nv)
        A[nv:] = solution[:, :2 * nv]
        B = np.zeros((2 * nv, 6))
        B[nv:] = solution[:, 2 * nv:]
        return Linearised(a, forces, A, B)

    def _feet_rows(self, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                   stance_legs: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stance feet's J, and ∂/∂q, ∂/∂v of p̈ + 2ζω ṗ + ω² p, (2n, nv) each."""
        model, data = self.split, self.data
        pin.computeForwardKinematicsDerivatives(model, data, q, v, a)
        jac, c_q, c_v = [], [], []
        for leg in stance_legs:
            frame = model.frames[self.robot.foot_frame_ids[leg - 1]]
            v_dq, a_dq, a_dv, a_da = pin.getPointClassicAccelerationDerivatives(
                model, data, frame.parentJoint, frame.placement, WORLD_ALIGNED)
            j = a_da[:2]
            jac.append(j)
            c_q.append(a_dq[:2] + 2.0 * self.zeta * self.omega * v_dq[:2] + self.omega**2 * j)
            c_v.append(a_dv[:2] + 2.0 * self.zeta * self.omega * j)
        return np.vstack(jac), np.vstack(c_q), np.vstack(c_v)
