"""Cost of the CasADi–Pinocchio bridge per collocation point, against raw Pinocchio and ADAM.

Run: `.venv/bin/python benchmarks/bridge.py` (ADAM rows need the `bench` extra:
`pip install -e .[bench]`; without it they are skipped with the reason).

Prints µs per point for the bridged inverse dynamics (value, value + Jacobian,
Hessian of a weighted sum) at M = 1, 30, 180 points, both as one callback for
all points and as a one-point callback mapped with `Function.map`, the ratio to
the raw Pinocchio calls they wrap, ADAM's symbolic CasADi dynamics for the same
quantity, and IPOPT on a small NLP with the exact Hessian and with L-BFGS.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable

import casadi as ca
import numpy as np
import pinocchio as pin

import harness
from tripod_opt.model.robot import load_robot
from tripod_opt.ocp.bridge import PinocchioBridge
from tripod_opt.testing import base_balance_nlp

SIZES = (1, 30, 180)
WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def best_time_s(fun: Callable[[], object], repeats: int = 5, min_repeat_s: float = 0.06) -> float:
    """`harness.best_time_s` with shorter repeats (0.3 s in all for the default five): many rows to time."""
    return harness.best_time_s(fun, repeats, min_repeat_s)


def random_state(n_points: int, seed: int = 0) -> list[ca.DM]:
    rng = np.random.default_rng(seed)
    return [ca.DM(rng.uniform(-1.0, 1.0, (n, n_points))) for n in (9, 9, 9, 6)]


def value_and_jacobian(function: ca.Function, n_points: int) -> tuple[ca.Function, ca.Function, ca.Function]:
    """Functions (q, v, a, f) → τ; → [τ, ∂τ/∂(q, v, a, f)]; → Hessian of w·τ, built on `function`."""
    symbols = [ca.MX.sym(name, n, n_points) for name, n in zip("qvaf", (9, 9, 9, 6))]
    z = ca.vertcat(*[ca.vec(s) for s in symbols])
    tau = function(*symbols)
    weights = np.random.default_rng(1).normal(size=tau.shape)
    value = ca.Function("value", symbols, [tau])
    jac = ca.Function("value_jacobian", symbols, [tau, ca.jacobian(tau, z)])
    hess = ca.Function("hessian", symbols, [ca.hessian(ca.sum1(ca.sum2(weights * tau)), z)[0]])
    return value, jac, hess


def raw_pinocchio(bridge: PinocchioBridge) -> dict[str, float]:
    """µs per raw Pinocchio call (split-base model, as used by the bridge; composite model for reference)."""
    model, data = bridge.model, bridge.model.createData()
    original, data_original = bridge.robot.model, bridge.robot.model.createData()
    q, v, a = (np.asarray(x)[:, 0].copy() for x in random_state(1)[:3])
    feet = bridge.robot.foot_frame_ids

    def value_calls() -> None:
        pin.rnea(model, data, q, v, a)
        pin.computeJointJacobians(model, data, q)
        for frame in feet:
            pin.getFrameJacobian(model, data, frame, WORLD_ALIGNED)

    def jacobian_calls() -> None:
        pin.computeRNEADerivatives(model, data, q, v, a)
        for frame in feet:
            pin.getFrameJacobian(model, data, frame, WORLD_ALIGNED)

    return {
        "rnea": best_time_s(lambda: pin.rnea(model, data, q, v, a)) * 1e6,
        "rnea (composite base)": best_time_s(lambda: pin.rnea(original, data_original, q, v, a)) * 1e6,
        "computeRNEADerivatives": best_time_s(lambda: pin.computeRNEADerivatives(model, data, q, v, a)) * 1e6,
        "value calls (rnea + computeJointJacobians + 3 getFrameJacobian)": best_time_s(value_calls) * 1e6,
        "Jacobian calls (computeRNEADerivatives + 3 getFrameJacobian)": best_time_s(jacobian_calls) * 1e6,
    }


def adam_inverse_dynamics(urdf: str, body_height_m: float) -> tuple[ca.Function | None, str]:
    """One-point SX function (q, v, a, f) → τ_full (9) from ADAM: M(q) ν̇ + h(q, ν) − Σ J_footᵀ f.

    ADAM has a 6-dof floating base; the planar base is embedded as
    H = (R_z(θ), (x, y, h)), ν = (ẋ, ẏ, 0, 0, 0, θ̇) in its mixed representation
    (linear velocity of the base origin and angular velocity, both in world axes),
    which coincides with our v; the planar rows (x, y, yaw) are kept.
    """
    try:
        from adam.casadi import KinDynComputations
    except ImportError as error:  # the benchmark-only extra is missing
        return None, f"ADAM not importable ({error}); install the `bench` extra"
    joints = [f"{kind}_{i}" for i in (1, 2, 3) for kind in ("hip", "knee")]
    gravity = np.array([0.0, -9.81, 0.0, 0.0, 0.0, 0.0])
    kin_dyn = KinDynComputations(urdf, joints, "trunk", gravity=gravity)
    q, v, a, f = ca.SX.sym("q", 9), ca.SX.sym("v", 9), ca.SX.sym("a", 9), ca.SX.sym("f", 6)
    c, s = ca.cos(q[2]), ca.sin(q[2])
    pose = ca.vertcat(
        ca.horzcat(c, -s, 0, q[0]), ca.horzcat(s, c, 0, q[1]), ca.horzcat(0, 0, 1, body_height_m), ca.DM([[0, 0, 0, 1]])
    )
    rows = [0, 1, 5, *range(6, 12)]  # planar base rows, then the six joints

    def lift(x: ca.SX) -> ca.SX:
        return ca.vertcat(x[0], x[1], 0, 0, 0, x[2], x[3:])

    joints_q, nu, nu_dot = q[3:], lift(v), lift(a)
    tau = kin_dyn.mass_matrix(pose, joints_q) @ nu_dot + kin_dyn.bias_force(pose, joints_q, nu[:6], nu[6:])
    for i in range(3):
        jac = kin_dyn.jacobian(f"foot_{i + 1}", pose, joints_q)
        tau -= jac[:2, :].T @ f[2 * i : 2 * i + 2]
    return ca.Function("adam_inverse_dynamics", [q, v, a, f], [tau[rows]]), "ok"


def check_adam_matches(adam_one: ca.Function, bridge: PinocchioBridge) -> float:
    state = random_state(5, seed=3)
    return float(np.abs(np.array(adam_one.map(5)(*state)) - np.array(bridge.inverse_dynamics(5)(*state))).max())


def ipopt_comparison(robot, n_points: int) -> list[tuple[str, str, int, float, float]]:
    """The tests' small NLP (base rows of τ balanced by a, q near a reference) with both Hessian routes."""
    rows = []
    for route in ("exact", "limited-memory"):
        bridge = PinocchioBridge(robot, hessian=route == "exact")
        nlp, x0, _ = base_balance_nlp(bridge, n_points)
        options = {"print_time": False, "ipopt.print_level": 0, "ipopt.hessian_approximation": route}
        solver = ca.nlpsol("s", "ipopt", nlp, options)
        start = time.perf_counter()
        solver(x0=x0, lbg=0.0, ubg=0.0)
        elapsed = time.perf_counter() - start
        stats = solver.stats()
        rows.append((route, stats["return_status"], stats["iter_count"], elapsed, bridge.stats.total_seconds))
    return rows


def main() -> None:
    robot = load_robot()
    bridge = PinocchioBridge(robot)
    raw = raw_pinocchio(bridge)
    print("Raw Pinocchio, µs per call (one point)")
    for name, us in raw.items():
        print(f"  {name:<66} {us:7.2f}")
    raw_value = raw["rnea"]
    raw_jac = raw["rnea"] + raw["computeRNEADerivatives"]
    wrapped_value = raw["value calls (rnea + computeJointJacobians + 3 getFrameJacobian)"]
    wrapped_jac = wrapped_value + raw["Jacobian calls (computeRNEADerivatives + 3 getFrameJacobian)"]
    print(f"  ratio ×raw: to rnea ({raw_value:.2f}) | to rnea + computeRNEADerivatives ({raw_jac:.2f})")
    print(f"  ratio ×wrap: to the calls the bridge makes, value ({wrapped_value:.2f}) | val+jac ({wrapped_jac:.2f})")

    adam_one, adam_status = adam_inverse_dynamics(str(robot.urdf_path), robot.body_height_m)
    if adam_one is not None:
        adam_status = f"ok, |τ_ADAM − τ_bridge| = {check_adam_matches(adam_one, bridge):.1e}"
    print(f"\nADAM: {adam_status}")

    print("\nInverse dynamics (q, v, a, f) → τ_full, µs per point; in-callback = time inside the bridge's callbacks")
    header = (
        f"{'variant':<34}{'M':>5}{'value':>8}{'×raw':>6}{'×wrap':>6}"
        f"{'val+jac':>9}{'×raw':>6}{'×wrap':>6}{'in-cb':>7}{'hessian':>9}"
    )
    print(header)
    print("-" * len(header))
    variants: list[tuple[str, Callable[[int], ca.Function]]] = [
        ("bridge: one callback, all points", bridge.inverse_dynamics),
        ("bridge: 1-point callback .map(M)", lambda m: bridge.inverse_dynamics(1).map(m)),
    ]
    if adam_one is not None:
        variants.append(("ADAM SX, .map(M)", adam_one.map))
    for label, make in variants:
        for m in SIZES:
            value, jac, hess = value_and_jacobian(make(m), m)
            # alternate two states: the bridge memoises its last inputs (IPOPT re-evaluates at the same x)
            states = itertools.cycle([random_state(m, seed=0), random_state(m, seed=1)])
            t_value = best_time_s(lambda value=value, states=states: value.call(next(states))) * 1e6 / m
            bridge.stats.reset()
            t_jac = best_time_s(lambda jac=jac, states=states: jac.call(next(states))) * 1e6 / m
            points = bridge.stats.jacobian.points  # (calls of `jac`) × M, for both variants
            in_callback = f"{bridge.stats.total_seconds / points * 1e6:7.2f}" if points else f"{'–':>7}"
            t_hess = best_time_s(lambda hess=hess, states=states: hess.call(next(states)), 2, 0.1) * 1e6 / m
            print(
                f"{label:<34}{m:>5}{t_value:>8.2f}{t_value / raw_value:>6.1f}{t_value / wrapped_value:>6.1f}"
                f"{t_jac:>9.2f}{t_jac / raw_jac:>6.1f}{t_jac / wrapped_jac:>6.1f}{in_callback}{t_hess:>9.1f}"
            )

    print("\nIPOPT, small NLP (q, a at 30 points; base rows of τ = 0): exact Hessian vs L-BFGS")
    print(f"{'hessian':<16}{'status':<28}{'iter':>6}{'solve s':>10}{'bridge s':>10}{'share':>8}")
    for route, status, iterations, elapsed, in_bridge in ipopt_comparison(robot, 30):
        print(f"{route:<16}{status:<28}{iterations:>6}{elapsed:>10.3f}{in_bridge:>10.3f}{in_bridge / elapsed:>8.0%}")


if __name__ == "__main__":
    main()
