"""Problem factories shared by the test suite and the benchmarks (one definition for both).

- `transfer_schedule`: the headline gait's schedule, a transfer phase before each swing;
- `base_balance_nlp`: a small NLP through the bridge alone (no gait), whose
  solution needs the bridge's values, Jacobians and (with the exact Hessian)
  second derivatives to be right.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tripod_opt.ocp.bridge import PinocchioBridge


def transfer_schedule(transfer_s: float = 0.3, swing_s: float = 1.7) -> list[dict]:
    """A transfer phase before each swing (legs 1, 2, 3), as `[gait] phases` tables."""
    phases = []
    for leg in (1, 2, 3):
        phases += [{"swing_leg": 0, "duration_s": transfer_s}, {"swing_leg": leg, "duration_s": swing_s}]
    return phases


def base_balance_nlp(bridge: PinocchioBridge, n_points: int, seed: int = 4) -> tuple[dict, ca.DM, tuple]:
    """Accelerations a and nearby configurations q whose base rows of τ vanish, for given v and f.

    Returns (nlp, x0, (q_ref, v, f)): minimise |a|² + 100 |q − q_ref|² + 1e3 |τ_joints|² subject to
    τ_base = 0 and the trunk y of each point fixed at its reference.
    """
    rng = np.random.default_rng(seed)
    q_ref = rng.uniform(-0.5, 0.5, (9, n_points))
    v = rng.uniform(-0.5, 0.5, (9, n_points))
    f = rng.normal(scale=0.3, size=(6, n_points))
    q, a = ca.MX.sym("q", 9, n_points), ca.MX.sym("a", 9, n_points)
    tau = bridge.inverse_dynamics(n_points)(q, v, a, f)
    nlp = {
        "x": ca.vertcat(ca.vec(q), ca.vec(a)),
        "f": ca.sumsqr(a) + 100.0 * ca.sumsqr(q - q_ref) + 1e3 * ca.sumsqr(tau[3:, :]),
        "g": ca.vertcat(ca.vec(tau[:3, :]), ca.vec(q[1, :] - q_ref[1:2, :])),
    }
    return nlp, ca.vertcat(ca.vec(q_ref), np.zeros(9 * n_points)), (q_ref, v, f)
