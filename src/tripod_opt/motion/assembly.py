"""The full motion (q, v, a) of a phase from its free parts: the trunk and the swing leg's joints.

In every phase the stance legs are not free. Their joint angles are the
closed-form IK of their footholds (paper eq. 2–3) and their rates follow from
differentiating eq. (1) (`kinematics.rates_core`), so a stance foot cannot
slip, at any time and on any grid. One function does this for every caller:

- the optimiser, on CasADi SX scalars (one constraint point);
- the baseline and the resampled optimum, on NumPy arrays (one entry per sample).

The backend follows the inputs (`kinematics` closed forms accept either).
Coordinates are in the order of docs/model.md: x_b, y_b, θ_b, then hip and
knee of legs 1, 2, 3.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tripod_opt.model.kinematics import ik_core, rates_core
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Phase

Rows = list  # nine entries: scalars (SX, float) or (K,) arrays


def assemble_phase(robot: Robot, phase: Phase, knee_branch: Sequence[int], trunk: tuple[Sequence, Sequence, Sequence],
                   swing: tuple[Sequence, Sequence, Sequence] | None,
                   footholds_m: Sequence | None = None) -> tuple[Rows, Rows, Rows]:
    """(q, v, a) rows of one phase: trunk (pose, rate, acceleration) as given, swing joints as given, stance by IK.

    `trunk` holds three (x_b, y_b, θ_b) triples; `swing` three (hip, knee)
    pairs for the swing leg, or None in a transfer phase. `footholds_m` are
    the (x, y) of the three feet during the phase (default: where they are
    when it starts); only the stance feet are read.
    """
    pose, pose_d, pose_dd = (tuple(part) for part in trunk)
    feet = phase.footholds_start_m if footholds_m is None else footholds_m
    q, v, a = list(pose), list(pose_d), list(pose_dd)
    for i, leg in enumerate(robot.legs):
        if phase.swing_leg == i + 1:
            if swing is None:
                raise ValueError(f"assemble_phase: phase {phase.index} swings leg {i + 1} but no swing motion given")
            for rows, part in zip((q, v, a), swing):
                rows.extend(part)
            continue
        # NumPy scalars become floats: np.float64 − SX would go through NumPy's operators, not CasADi's
        foot = tuple(float(c) if isinstance(c, np.generic) else c for c in (feet[i][0], feet[i][1]))
        q2, q3 = ik_core(leg, pose, foot, knee_branch[i])
        qd2, qd3, qdd2, qdd3 = rates_core(leg, pose, pose_d, pose_dd, q2, q3)
        q += [q2, q3]
        v += [qd2, qd3]
        a += [qdd2, qdd3]
    return q, v, a


def stack_rows(rows: Rows, count: int) -> np.ndarray:
    """(K, 9) array of nine NumPy rows (arrays or scalars broadcast to K samples)."""
    return np.stack([np.broadcast_to(np.asarray(r, dtype=float), (count,)) for r in rows], axis=1)
