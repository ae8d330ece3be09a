"""Second derivatives of τ_full per collocation point: exact (C++ library) against the bridge's finite differences.

Run: `.venv/bin/python benchmarks/second_order.py` after `make ext` (without the
library the exact rows are skipped with the reason).

Prints µs per point at M = 246 points (the headline OCP's count) for
`InverseDynamics.second_derivatives` (central differences of the analytical
Jacobians) and `SecondOrderInverseDynamics.exact_second_derivatives`, split
into the C++ call and the NumPy contact term, and how far the two routes differ.
"""

from __future__ import annotations

import numpy as np

from harness import best_time_s
from tripod_opt.model.native import SecondOrderInverseDynamics, contact_second_derivatives
from tripod_opt.model.point_dynamics import InverseDynamics, split_planar_base
from tripod_opt.model.robot import load_robot

N_POINTS = 246


def main() -> None:
    robot = load_robot()
    model = split_planar_base(robot.model)
    rng = np.random.default_rng(0)
    x = [
        rng.uniform(-np.pi, np.pi, (N_POINTS, 9)),
        rng.uniform(-3.0, 3.0, (N_POINTS, 9)),
        rng.uniform(-5.0, 5.0, (N_POINTS, 9)),
        rng.uniform(-2.0, 2.0, (N_POINTS, 6)),
    ]
    fd = InverseDynamics(model, robot.foot_frame_ids)
    exact = SecondOrderInverseDynamics(model, robot.foot_frame_ids)

    print(f"Second derivatives of τ_full (all 8 nonzero blocks), M = {N_POINTS} points, µs per point")
    t_fd = best_time_s(lambda: fd.second_derivatives(x), repeats=3) * 1e6 / N_POINTS
    print(f"  {'finite differences (InverseDynamics.second_derivatives)':<58}{t_fd:9.1f}")
    if not exact.exact:
        print(f"  exact route skipped: {exact.reason}")
        return
    t_exact = best_time_s(lambda: exact.exact_second_derivatives(x)) * 1e6 / N_POINTS
    tensors = exact.rnea_second_order(*x[:3])
    forces = x[3].reshape(N_POINTS, 3, 2)
    t_cpp = best_time_s(lambda: exact.rnea_second_order(*x[:3])) * 1e6 / N_POINTS
    t_contact = best_time_s(lambda: contact_second_derivatives(tensors["frame_jacobians"], forces)) * 1e6 / N_POINTS
    print(f"  {'exact (SecondOrderInverseDynamics.exact_second_derivatives)':<58}{t_exact:9.1f}")
    print(f"  {'  of which C++ (ComputeRNEASecondOrderDerivatives + feet J)':<58}{t_cpp:9.1f}")
    print(f"  {'  of which NumPy contact term':<58}{t_contact:9.1f}")
    print(f"  speed-up ×{t_fd / t_exact:.0f}")

    blocks_fd, blocks_exact = fd.second_derivatives(x), exact.exact_second_derivatives(x)
    print("Finite differences against exact, max |Δ| / max |exact| per block (inputs 0 q, 1 v, 2 a, 3 f):")
    for key in sorted(blocks_exact):
        difference = np.abs(blocks_fd[key] - blocks_exact[key]).max() / np.abs(blocks_exact[key]).max()
        print(f"  {key}: {difference:.1e}")


if __name__ == "__main__":
    main()
