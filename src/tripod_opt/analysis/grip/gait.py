"""The grip of one sampled gait (`analyse_grip`), and the least adhesion that holds each sample with any shear.

`analyse_grip` takes the planned motion and its in-plane contact forces, computes the gravito-inertial
wrench (`wrench`), and distributes it over the stance feet of every sample at once
(`closed_forms.least_adhesions`) for the configured pad and for point feet. `least_adhesion_to_hold` is
the check the optimiser's `grip` family is verified with (free shear, stage 1 only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tripod_opt.analysis.grip.closed_forms import least_adhesions
from tripod_opt.analysis.grip.contact import F_N, F_T, IN_PLANE, N_WRENCH, contact_rows, wrench_balance_rows
from tripod_opt.analysis.grip.lp import GripSample
from tripod_opt.analysis.grip.utilisation import (
    adhesion_utilisation,
    cop_margin_m,
    cop_utilisation,
    friction_utilisation,
)
from tripod_opt.analysis.grip.wrench import GravitoInertialWrench, gravito_inertial_wrench
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.config.validation import validate_grip
from tripod_opt.model.robot import N_LEGS, Robot
from tripod_opt.motion.trajectory import Trajectory

ABSURD_WRENCH = 1e12  # N, N·m, m: beyond any meaning here, and near where HiGHS reads a number as infinite


@dataclass(frozen=True)
class GripAnalysis:
    """The grip of one sampled gait. Per-foot arrays are (K, 3), NaN for a swinging foot and for
    samples with no admissible distribution; the wrench is the least-adhesion distribution."""

    config: GripConfig
    traj: Trajectory
    wrench: GravitoInertialWrench
    foot_wrench: np.ndarray  # (K, 3, 5) wall on foot: (f_n, f_tx, f_ty, m_x, m_y)
    least_adhesion_N: np.ndarray  # (K,) least F_adh of each sample; inf where none exists
    foot_adhesion_N: np.ndarray  # (K, 3) each stance foot's own least F_adh in that distribution
    point_feet_adhesion_N: np.ndarray  # (K,) least F_adh of the same sample on point feet (same μ)
    in_plane_residual: np.ndarray  # (K, 3): (F_x, F_y, M_z) of planned shear + gravito-inertial wrench

    @property
    def pull_N(self) -> np.ndarray:
        """(K, 3) required pull −f_n."""
        return -self.foot_wrench[..., F_N]

    @property
    def adhesion_utilisation(self) -> np.ndarray:
        """(K, 3) pull / F_adh (configured); 0 where the foot pushes."""
        return adhesion_utilisation(self.pull_N, self.config)

    @property
    def friction_utilisation(self) -> np.ndarray:
        return friction_utilisation(self.foot_wrench, self.config, self.config.adhesion_N)

    @property
    def cop_margin_m(self) -> np.ndarray:
        return cop_margin_m(self.foot_wrench, self.config, self.config.adhesion_N)

    @property
    def cop_utilisation(self) -> np.ndarray:
        return cop_utilisation(self.foot_wrench, self.config, self.config.adhesion_N)


def in_plane_residual(sample: GripSample) -> np.ndarray:
    """(F_x, F_y, M_z) of the planned shear plus the gravito-inertial wrench: zero when the in-plane
    solution balances the motion (the rows the grip LP leaves to it)."""
    planned = np.zeros((len(sample.feet_m), N_WRENCH))
    planned[:, F_T] = sample.shear_N
    total = wrench_balance_rows(sample.feet_m) @ planned.ravel() + np.concatenate([sample.force_N, sample.moment_Nm])
    return total[list(IN_PLANE)]


def _in_plane_residuals(wrench: GravitoInertialWrench, contact_forces: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """`in_plane_residual` of every sample at once (K, 3): F_xy + Σ λ and M_z + Σ p × λ over the stance feet."""
    lam = np.where(stance[..., None], contact_forces, 0.0)
    feet = wrench.feet_m[..., :2]
    moment = np.sum(feet[..., 0] * lam[..., 1] - feet[..., 1] * lam[..., 0], axis=1)
    return np.column_stack([wrench.force_N[:, :2] + lam.sum(axis=1), wrench.moment_Nm[:, 2] + moment])


def _samples(traj: Trajectory, wrench: GravitoInertialWrench, contact_forces: np.ndarray):
    stance = traj.stance
    for k in range(traj.t.size):
        legs = np.flatnonzero(stance[k])
        yield legs, GripSample(wrench.feet_m[k, legs, :2], contact_forces[k, legs], wrench.force_N[k],
                               wrench.moment_Nm[k])


def analyse_grip(robot: Robot, traj: Trajectory, contact_forces: np.ndarray, cfg: GripConfig) -> GripAnalysis:
    """Least-adhesion distribution of every sample, for the configured pad and for point feet.

    `contact_forces` (K, 3, 2) is the planned in-plane force of the wall on each foot
    (`TorqueAnalysis.contact_forces`: least Σ τ² for the baseline and for a resampled optimum).
    All samples at once (`least_adhesions`); point feet need only the least adhesion (stage 1).
    """
    validate_grip(cfg)
    wrench = gravito_inertial_wrench(robot, traj)
    stance, samples = zip(*_samples(traj, wrench, contact_forces)) if traj.t.size else ((), ())
    samples = list(samples)
    pads = least_adhesions(samples, contact_rows(cfg))
    points = pads if cfg.pad_size_m == 0.0 else least_adhesions(samples, contact_rows(cfg.point_feet()), stages=1)
    k_count = traj.t.size
    foot_wrench = np.full((k_count, N_LEGS, N_WRENCH), np.nan)
    foot_need = np.full((k_count, N_LEGS), np.nan)
    for k, (legs, dist) in enumerate(zip(stance, pads)):
        foot_wrench[k, legs] = dist.wrench
        foot_need[k, legs] = dist.foot_adhesion_N
    residual = _in_plane_residuals(wrench, contact_forces, traj.stance)
    return GripAnalysis(config=cfg, traj=traj, wrench=wrench, foot_wrench=foot_wrench,
                        least_adhesion_N=np.array([d.adhesion_N for d in pads], dtype=float),
                        foot_adhesion_N=foot_need,
                        point_feet_adhesion_N=np.array([d.adhesion_N for d in points], dtype=float),
                        in_plane_residual=residual)


def least_adhesion_to_hold(robot: Robot, traj: Trajectory, contact_forces: np.ndarray, cfg: GripConfig) -> np.ndarray:
    """(K,) the least adhesion with which the feet can hold each sample: with any shear that balances the
    in-plane wrench (free shear), the necessary condition the OCP's grip family imposes.

    With the given shear first (`contact_forces`, closed form); only where that needs more than
    cfg.adhesion_N, again with the shear free (stacked LP). A value ≤ F_adh there is therefore an upper
    bound of the free-shear least adhesion, exact wherever it exceeds F_adh.
    """
    validate_grip(cfg)
    wrench = gravito_inertial_wrench(robot, traj)
    samples = [s for _, s in _samples(traj, wrench, contact_forces)]
    # a motion the verification is asked about may be anything (an IK out of reach gives NaN, a whipped
    # leg 1e43 N): NaN there, which the verification counts as violated
    usable = [k for k, s in enumerate(samples)
              if all(np.all(np.abs(x) < ABSURD_WRENCH) for x in (s.feet_m, s.shear_N, s.force_N, s.moment_Nm))]
    rows = contact_rows(cfg)
    least = np.full(len(samples), np.nan)
    least[usable] = [d.adhesion_N for d in least_adhesions([samples[k] for k in usable], rows, stages=1)]
    short = np.flatnonzero(least > cfg.adhesion_N)
    if short.size:
        free = least_adhesions([samples[k] for k in short], rows, free_shear=True, stages=1)
        least[short] = np.minimum(least[short], [d.adhesion_N for d in free])
    return least
