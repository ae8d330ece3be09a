"""The CasADi–Pinocchio bridge against independent truth: direct Pinocchio calls and finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from tripod_opt.model.robot import load_robot
from tripod_opt.ocp.bridge import PinocchioBridge
from tripod_opt.testing import base_balance_nlp

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
N_POINTS = 3
FUNCTIONS = {  # name: per-point input sizes
    "inverse_dynamics": (9, 9, 9, 6),
}


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def bridge(robot):
    return PinocchioBridge(robot)


def random_inputs(dims: tuple[int, ...], n_points: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.0, 1.0, (n, n_points)) for n in dims]


# ---------------------------------------------------------------- references: direct Pinocchio calls on robot.model


def reference(robot, name: str, x: list[np.ndarray]) -> np.ndarray:
    model = robot.model
    data = model.createData()
    columns = []
    for j in range(x[0].shape[1]):
        q = x[0][:, j]
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        jac = [pin.getFrameJacobian(model, data, fid, WORLD_ALIGNED)[:2] for fid in robot.foot_frame_ids]
        assert name == "inverse_dynamics"
        v, a, f = (xi[:, j] for xi in x[1:])
        tau = pin.rnea(model, data, q, v, a).copy()
        columns.append(tau - sum(jac[i].T @ f[2 * i : 2 * i + 2] for i in range(3)))
    return np.stack(columns, axis=1)


def evaluate(function: ca.Function, x: list[np.ndarray]) -> np.ndarray:
    return np.array(function(*x))


def flat(x: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([xi.ravel(order="F") for xi in x])


def unflat(z: np.ndarray, dims: tuple[int, ...], n_points: int) -> list[np.ndarray]:
    out, start = [], 0
    for n in dims:
        out.append(z[start : start + n * n_points].reshape((n, n_points), order="F"))
        start += n * n_points
    return out


def central_differences(fun, z: np.ndarray, step: float = 1e-6) -> np.ndarray:
    columns = []
    for k in range(z.size):
        dz = np.zeros_like(z)
        dz[k] = step
        columns.append((fun(z + dz) - fun(z - dz)) / (2.0 * step))
    return np.stack(columns, axis=1)


def relative_error(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.abs(actual - expected).max() / max(np.abs(expected).max(), 1e-12))


# ---------------------------------------------------------------- tests


def test_split_base_model_reproduces_the_robot(robot, bridge):
    x = random_inputs((9, 9, 9), 1, seed=11)
    q, v, a = (xi[:, 0] for xi in x)
    tau_robot = pin.rnea(robot.model, robot.model.createData(), q, v, a)
    tau_split = pin.rnea(bridge.model, bridge.model.createData(), q, v, a)
    np.testing.assert_allclose(tau_split, tau_robot, atol=1e-12)
    assert [f.name for f in bridge.model.frames] == [f.name for f in robot.model.frames]
    assert bridge.model.nq == bridge.model.nv == robot.model.nv


@pytest.mark.parametrize("name", FUNCTIONS)
def test_values_equal_direct_pinocchio_calls(robot, bridge, name):
    x = random_inputs(FUNCTIONS[name], 4, seed=1)
    got = evaluate(getattr(bridge, name)(4), x)
    np.testing.assert_allclose(got, reference(robot, name, x), rtol=1e-12, atol=1e-12)


def test_functions_are_cached_per_size(bridge):
    assert bridge.inverse_dynamics(5) is bridge.inverse_dynamics(5)
    assert bridge.inverse_dynamics(5) is not bridge.inverse_dynamics(6)


def symbolic_call(bridge, name: str, n_points: int):
    """(input sizes, the bridge Function, MX inputs, its MX output) for one bridge function at n_points."""
    dims = FUNCTIONS[name]
    function = getattr(bridge, name)(n_points)
    symbols = [ca.MX.sym(f"x{i}", n, n_points) for i, n in enumerate(dims)]
    return dims, function, symbols, function(*symbols)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_every_jacobian_block_equals_central_differences(bridge, name):
    dims, function, symbols, out = symbolic_call(bridge, name, N_POINTS)
    jac = ca.Function("jacobian_blocks", symbols, [ca.jacobian(out, s) for s in symbols])
    for seed in (2, 3):
        x = random_inputs(dims, N_POINTS, seed)
        blocks = [np.array(b) for b in jac.call(x)]
        for i, block in enumerate(blocks):

            def along_input(z, i=i, x=x):
                moved = list(x)
                moved[i] = z.reshape(x[i].shape, order="F")
                return evaluate(function, moved).ravel(order="F")

            expected = central_differences(along_input, x[i].ravel(order="F"))
            assert relative_error(block, expected) <= 1e-6, (name, i, relative_error(block, expected))


def test_contact_term_q_derivative_is_not_zero(bridge):
    """The J(q)ᵀ f term must contribute to ∂τ/∂q (it is about as large as the RNEA part here)."""
    function = bridge.inverse_dynamics(1)
    x = random_inputs(FUNCTIONS["inverse_dynamics"], 1, seed=5)
    q = ca.MX.sym("q", 9)
    d_tau_dq = ca.Function("d", [q], [ca.jacobian(function(q, *x[1:]), q)])
    with_force = np.array(d_tau_dq(x[0]))
    without = np.array(ca.Function("d0", [q], [ca.jacobian(function(q, x[1], x[2], 0), q)])(x[0]))
    assert np.abs(with_force - without).max() > 1e-3


@pytest.mark.parametrize("name", FUNCTIONS)
def test_jacobian_is_block_diagonal_over_points(bridge, name):
    n_points = 5
    dims, function, symbols, out = symbolic_call(bridge, name, n_points)
    n_out = out.shape[0]
    for s, n in zip(symbols, dims):
        pattern = ca.jacobian(out, s).sparsity()
        assert pattern.nnz() == n_points * n_out * n
        expected = ca.kron(ca.Sparsity.diag(n_points), ca.Sparsity.dense(n_out, n))
        assert pattern == expected
    # and CasADi's sparsity propagation through the callback agrees (what nlpsol uses)
    assert function.jac_sparsity(0, 0) == ca.kron(ca.Sparsity.diag(n_points), ca.Sparsity.dense(n_out, dims[0]))


@pytest.mark.parametrize("name", FUNCTIONS)
def test_hessian_equals_differences_of_the_gradient_of_a_weighted_sum(bridge, name):
    dims, function, symbols, out = symbolic_call(bridge, name, N_POINTS)
    weights = np.random.default_rng(7).normal(size=out.shape)
    z = ca.vertcat(*[ca.vec(s) for s in symbols])
    weighted = ca.sum1(ca.sum2(weights * out))
    gradient = ca.Function("g", symbols, [ca.gradient(weighted, z)])
    hessian = ca.Function("h", symbols, [ca.hessian(weighted, z)[0]])
    x = random_inputs(dims, N_POINTS, seed=8)
    got = np.array(hessian(*x))
    expected = central_differences(lambda zz: np.array(gradient(*unflat(zz, dims, N_POINTS))).ravel(), flat(x))
    assert relative_error(got, expected) <= 1e-6
    per_point = sum(dims)
    assert hessian.sparsity_out(0).nnz() <= N_POINTS * per_point**2  # no coupling between points


def test_without_hessian_the_jacobian_has_no_derivative(robot):
    bridge = PinocchioBridge(robot, hessian=False)
    q = ca.MX.sym("q", 9)
    with pytest.raises(RuntimeError):
        ca.hessian(ca.sumsqr(bridge.inverse_dynamics(1)(q, np.ones(9), np.ones(9), np.ones(6))), q)


def test_structurally_zero_inputs_are_accepted(robot, bridge):
    x = random_inputs(FUNCTIONS["inverse_dynamics"], 2, seed=9)
    q = ca.MX.sym("q", 9, 2)
    at_rest = ca.Function("g", [q], [bridge.inverse_dynamics(2)(q, ca.MX(9, 2), ca.MX(9, 2), ca.MX(6, 2))])
    zeros = [np.zeros((9, 2)), np.zeros((9, 2)), np.zeros((6, 2))]
    np.testing.assert_allclose(np.array(at_rest(x[0])), reference(robot, "inverse_dynamics", [x[0], *zeros]))


def test_stats_count_calls_and_reset(robot):
    bridge = PinocchioBridge(robot)
    function = bridge.inverse_dynamics(4)
    q = ca.MX.sym("q", 9, 4)
    rest = [np.zeros((9, 4)), np.zeros((9, 4)), np.zeros((6, 4))]
    function(np.zeros((9, 4)), *rest)
    ca.Function("j", [q], [ca.jacobian(function(q, *rest), q)])(np.zeros((9, 4)))
    assert bridge.stats.value.calls == 1 and bridge.stats.value.points == 4
    assert bridge.stats.jacobian.calls == 1 and bridge.stats.jacobian.seconds > 0.0
    assert bridge.stats.hessian.calls == 0
    bridge.stats.reset()
    assert bridge.stats.total_seconds == 0.0 and bridge.stats.value.calls == 0


def solve_base_balance(bridge: PinocchioBridge, hessian_approximation: str, n_points: int = 4) -> tuple[dict, dict]:
    """Find accelerations a and nearby configurations q whose base rows of τ vanish for given v, f."""
    nlp, x0, (_, v, f) = base_balance_nlp(bridge, n_points)
    options = {"print_time": False, "ipopt.print_level": 0, "ipopt.hessian_approximation": hessian_approximation}
    solver = ca.nlpsol("s", "ipopt", nlp, options)
    solution = solver(x0=x0, lbg=0.0, ubg=0.0)
    q_opt = np.array(solution["x"][: 9 * n_points]).reshape((9, n_points), order="F")
    a_opt = np.array(solution["x"][9 * n_points :]).reshape((9, n_points), order="F")
    residual = np.array(bridge.inverse_dynamics(n_points)(q_opt, v, a_opt, f))[:3]
    return solver.stats(), {"residual": residual, "objective": float(solution["f"])}


@pytest.mark.parametrize("hessian", [True, False])
def test_ipopt_solves_with_the_bridge(robot, hessian):
    bridge = PinocchioBridge(robot, hessian=hessian)
    stats, result = solve_base_balance(bridge, "exact" if hessian else "limited-memory")
    assert stats["success"], stats["return_status"]
    assert np.abs(result["residual"]).max() < 1e-6
    assert (bridge.stats.hessian.calls > 0) == hessian


def test_memo_of_the_last_inputs_never_serves_stale_values(robot):
    bridge = PinocchioBridge(robot)
    function = bridge.inverse_dynamics(2)
    first = random_inputs(FUNCTIONS["inverse_dynamics"], 2, seed=12)
    second = random_inputs(FUNCTIONS["inverse_dynamics"], 2, seed=13)
    for x in (first, second, second, first):
        np.testing.assert_allclose(evaluate(function, x), reference(robot, "inverse_dynamics", x), atol=1e-12)
    assert bridge.stats.value.calls == 4 and bridge.stats.value.cached == 1


def test_jacobian_after_a_value_at_other_inputs_is_fresh(robot):
    """The Jacobian reuses the frame Jacobians of the last value call only at the same q."""
    dims = FUNCTIONS["inverse_dynamics"]
    symbols = [ca.MX.sym(f"x{i}", n, 2) for i, n in enumerate(dims)]
    x_value, x_jac = random_inputs(dims, 2, seed=14), random_inputs(dims, 2, seed=15)
    results = []
    for warm_up in (x_value, x_jac, None):
        bridge = PinocchioBridge(robot)
        function = bridge.inverse_dynamics(2)
        if warm_up is not None:
            evaluate(function, warm_up)
        jacobian = ca.Function("j", symbols, [ca.jacobian(function(*symbols), ca.vertcat(*map(ca.vec, symbols)))])
        results.append(np.array(jacobian(*x_jac)))
    np.testing.assert_array_equal(results[0], results[2])
    np.testing.assert_allclose(results[1], results[2], rtol=1e-13, atol=1e-15)
