"""Joint torques and stance-foot forces of a given motion, from Pinocchio.

With the motion (q, v, a) given, RNEA gives the generalised forces; the
three unactuated base rows must be balanced by the stance-foot forces λ
(docs/model.md "Contact forces and torques"):

    rnea(q, v, a) = Sᵀ τ + Σ_stance J_footᵀ λ_foot,

J_foot the world-aligned (x, y) rows of the foot frame Jacobian. Two stance
feet give four unknowns for three equations; the free internal force is
fixed by minimising Σ τ² (an equality-constrained least-squares problem,
solved exactly through its KKT system). The paper guesses these forces
iteratively (its eq. 8, garbled); this is the exact resolution.

The paper's Fig. 3 decomposition, computed with Pinocchio:
τ_M = [M(q) a]_j (crba), τ_H = [rnea(q, v, 0) − g(q)]_j, τ_G = [g(q)]_j
(computeGeneralizedGravity), τ_R = −[Σ J_footᵀ λ]_j, with τ = τ_M + τ_H + τ_G + τ_R.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tripod_opt.model.robot import BASE_DOF, Robot
from tripod_opt.motion.trajectory import Trajectory


def foot_jacobians(robot: Robot, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """(3, 2, 9): ∂(foot x, y)/∂v in the world frame for each foot, at configuration q."""
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    return np.stack([
        pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:2] for fid in robot.foot_frame_ids
    ])


def foot_positions(robot: Robot, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """(3, 2) world (x, y) of the feet, metres."""
    pin.framesForwardKinematics(robot.model, data, q)
    return np.stack([data.oMf[fid].translation[:2].copy() for fid in robot.foot_frame_ids])


def resolve_contact_forces(tau_full: np.ndarray, jacobians: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """Stance-foot forces (3, 2) [N] balancing the base rows of `tau_full` with least Σ τ².

    Minimise ‖τ_j(λ)‖², τ_j = tau_full_j − B λ, subject to A λ = tau_full_b,
    where A, B are the base and joint rows of the stacked Jᵀ of the stance feet.
    """
    legs = np.flatnonzero(stance)
    forces = np.zeros((3, 2))
    if legs.size == 0:
        return forces
    jt = np.concatenate([jacobians[i].T for i in legs], axis=1)  # (9, 2 n)
    a_mat, b_mat = jt[:BASE_DOF], jt[BASE_DOF:]
    n = jt.shape[1]
    kkt = np.zeros((n + BASE_DOF, n + BASE_DOF))
    kkt[:n, :n] = b_mat.T @ b_mat
    kkt[:n, n:] = a_mat.T
    kkt[n:, :n] = a_mat
    rhs = np.concatenate([b_mat.T @ tau_full[BASE_DOF:], tau_full[:BASE_DOF]])
    sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0] if legs.size == 1 else np.linalg.solve(kkt, rhs)
    forces[legs] = sol[:n].reshape(-1, 2)
    return forces


def resolve_contact_forces_batch(tau_full: np.ndarray, jacobians: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """`resolve_contact_forces` at K samples at once: tau_full (K, 9), jacobians (K, 3, 2, 9), stance (K, 3).

    The KKT systems of samples with the same stance feet are solved together (two or three feet: square
    and regular; other cases go through the one-sample route).
    """
    forces = np.zeros((tau_full.shape[0], 3, 2))
    patterns, which = np.unique(stance, axis=0, return_inverse=True)
    for k, pattern in enumerate(patterns):
        rows = np.flatnonzero(which.ravel() == k)
        legs = np.flatnonzero(pattern)
        if legs.size < 2:
            for r in rows:
                forces[r] = resolve_contact_forces(tau_full[r], jacobians[r], stance[r])
            continue
        jt = jacobians[np.ix_(rows, legs)].transpose(0, 3, 1, 2).reshape(rows.size, -1, 2 * legs.size)  # (R, 9, 2n)
        a_mat, b_mat = jt[:, :BASE_DOF], jt[:, BASE_DOF:]
        n = 2 * legs.size
        kkt = np.zeros((rows.size, n + BASE_DOF, n + BASE_DOF))
        kkt[:, :n, :n] = b_mat.transpose(0, 2, 1) @ b_mat
        kkt[:, :n, n:] = a_mat.transpose(0, 2, 1)
        kkt[:, n:, :n] = a_mat
        joints = np.einsum("rji,rj->ri", b_mat, tau_full[rows, BASE_DOF:])
        rhs = np.concatenate([joints, tau_full[rows, :BASE_DOF]], axis=1)
        sol = np.linalg.solve(kkt, rhs[..., None])[..., 0]
        forces[np.ix_(rows, legs)] = sol[:, :n].reshape(rows.size, legs.size, 2)
    return forces


@dataclass(frozen=True)
class TorqueAnalysis:
    """Per-sample torques (K, 6) [N·m], contact forces (K, 3, 2) [N] and checks."""

    tau: np.ndarray
    contact_forces: np.ndarray  # force of the wall on foot i, world (x, y); zero when swinging
    tau_M: np.ndarray  # inertial, M(q) a
    tau_H: np.ndarray  # Coriolis and centrifugal, C(q, v) v
    tau_G: np.ndarray  # gravity, g(q)
    tau_R: np.ndarray  # reaction, −Jᵀ λ
    base_residual: np.ndarray  # (K, 3): base rows of rnea − Σ Jᵀ λ (zero when the forces balance)
    foot_positions_m: np.ndarray  # (K, 3, 2) from Pinocchio forward kinematics


def analyse_torques(robot: Robot, traj: Trajectory, contact_forces: np.ndarray | None = None) -> TorqueAnalysis:
    """Torques of a trajectory; forces resolved by least Σ τ² unless given (the optimiser's)."""
    model = robot.model
    data = model.createData()
    k_count = traj.t.size
    out = {name: np.zeros((k_count, 6)) for name in ("tau", "M", "H", "G", "R")}
    forces = np.zeros((k_count, 3, 2))
    residual = np.zeros((k_count, 3))
    feet = np.zeros((k_count, 3, 2))
    zero = np.zeros(model.nv)
    for k in range(k_count):
        q, v, a = traj.q[k], traj.v[k], traj.a[k]
        full = pin.rnea(model, data, q, v, a).copy()
        jac = foot_jacobians(robot, data, q)
        feet[k] = np.stack([data.oMf[fid].translation[:2] for fid in robot.foot_frame_ids])
        lam = resolve_contact_forces(full, jac, traj.stance[k]) if contact_forces is None else contact_forces[k]
        forces[k] = lam
        generalised_contact = np.einsum("icv,ic->v", jac, lam)
        net = full - generalised_contact
        residual[k] = net[:BASE_DOF]
        gravity = pin.computeGeneralizedGravity(model, data, q).copy()
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        out["tau"][k] = net[BASE_DOF:]
        out["M"][k] = (mass @ a)[BASE_DOF:]
        out["H"][k] = (pin.rnea(model, data, q, v, zero) - gravity)[BASE_DOF:]
        out["G"][k] = gravity[BASE_DOF:]
        out["R"][k] = -generalised_contact[BASE_DOF:]
    return TorqueAnalysis(
        tau=out["tau"], contact_forces=forces, tau_M=out["M"], tau_H=out["H"], tau_G=out["G"], tau_R=out["R"],
        base_residual=residual, foot_positions_m=feet,
    )
