"""Linear segment with parabolic blends (Craig, *Introduction to Robotics*, §7.3).

The paper interpolates every swing joint this way (Sec. 2.1). From rest at
q0 to rest at qf in time T with blend time t_b (0 < t_b ≤ T/2), the blend
acceleration is

    q̈_b = (qf − q0) / (t_b (T − t_b)),

constant over [0, t_b] and −q̈_b over [T − t_b, T], zero in between, where the
velocity is q̈_b t_b. With t_b = T/4 this gives the paper's observation (i).
"""

from __future__ import annotations

import numpy as np


def lspb(
    q0: np.ndarray, qf: np.ndarray, duration_s: float, blend_s: float, t: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration at time t ∈ [0, duration_s] (clamped).

    Scalar t gives arrays shaped like q0; an array of K times gives (K, *q0.shape).
    """
    if duration_s <= 0:
        raise ValueError(f"lspb: duration_s must be > 0, got {duration_s}")
    if not 0 < blend_s <= duration_s / 2:
        raise ValueError(f"lspb: blend_s must be in (0, duration_s/2], got {blend_s}")
    q0 = np.asarray(q0, dtype=float)
    qf = np.asarray(qf, dtype=float)
    acc = (qf - q0) / (blend_s * (duration_s - blend_s))
    scalar = np.ndim(t) == 0
    t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, duration_s).reshape((-1,) + (1,) * q0.ndim)
    tr = duration_s - t
    first, last = t <= blend_s, t >= duration_s - blend_s
    zero = np.zeros_like(t)
    position = np.where(first, q0 + 0.5 * acc * t**2,
                        np.where(last, qf - 0.5 * acc * tr**2, q0 + acc * blend_s * (t - 0.5 * blend_s)))
    velocity = np.where(first, acc * t, np.where(last, acc * tr, acc * blend_s + zero))
    acceleration = np.where(first, acc + zero, np.where(last, -acc + zero, zero))
    if scalar:
        return position[0], velocity[0], acceleration[0]
    return position, velocity, acceleration
