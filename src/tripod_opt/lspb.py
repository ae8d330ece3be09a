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
    q0: np.ndarray, qf: np.ndarray, duration_s: float, blend_s: float, t: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration at time t ∈ [0, duration_s] (clamped)."""
    if duration_s <= 0:
        raise ValueError(f"lspb: duration_s must be > 0, got {duration_s}")
    if not 0 < blend_s <= duration_s / 2:
        raise ValueError(f"lspb: blend_s must be in (0, duration_s/2], got {blend_s}")
    q0 = np.asarray(q0, dtype=float)
    qf = np.asarray(qf, dtype=float)
    acc = (qf - q0) / (blend_s * (duration_s - blend_s))
    t = float(np.clip(t, 0.0, duration_s))
    if t <= blend_s:
        return q0 + 0.5 * acc * t**2, acc * t, acc.copy()
    if t < duration_s - blend_s:
        return q0 + acc * blend_s * (t - 0.5 * blend_s), acc * blend_s, np.zeros_like(acc)
    tr = duration_s - t
    return qf - 0.5 * acc * tr**2, acc * tr, -acc
