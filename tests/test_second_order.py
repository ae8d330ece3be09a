"""Exact second derivatives of τ_full (`rnea_second_order`) against central differences of first derivatives.

References are the analytical first derivatives the bridge already trusts:
`pin.computeRNEADerivatives` on the split-base model, and `InverseDynamics.jacobians`.
Tests of the C++ route skip, with the reason, when `make ext` has not built the library.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from tripod_opt.model.native import SecondOrderInverseDynamics, contact_second_derivatives
from tripod_opt.model.point_dynamics import (
    WORLD_ALIGNED,
    InverseDynamics,
    _force_weighted_point_hessian,
    _point_hessians,
    split_planar_base,
)
from tripod_opt.model.robot import load_robot
from tripod_opt.ocp.bridge import BridgeStats, PointwiseCallback

needs_library = pytest.mark.skipif(
    not SecondOrderInverseDynamics.available(), reason=SecondOrderInverseDynamics.unavailable_reason()
)
# Central-difference steps. Along q: truncation ~h² |∂⁴τ|, rounding ~1e-16 |∂τ| / h. Along v, a, f the
# Jacobians of τ are at most quadratic (∂τ/∂q in v), where central differences are exact: only rounding
# is left, and a larger step shrinks it.
STEP_Q = 1e-6
STEP_POLYNOMIAL = 1e-3
DIMS = (9, 9, 9, 6)  # q, v, a, f per point


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def model(robot):
    return split_planar_base(robot.model)


@pytest.fixture(scope="module")
def exact(robot, model):
    return SecondOrderInverseDynamics(model, robot.foot_frame_ids)


def random_state(n_points: int, seed: int) -> list[np.ndarray]:
    """(M, n) arrays q, v, a, f: any angle, brisk rates, forces of the order of the robot's weight (1.1 N)."""
    rng = np.random.default_rng(seed)
    return [
        rng.uniform(-np.pi, np.pi, (n_points, 9)),
        rng.uniform(-3.0, 3.0, (n_points, 9)),
        rng.uniform(-5.0, 5.0, (n_points, 9)),
        rng.uniform(-2.0, 2.0, (n_points, 6)),
    ]


def relative_error(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.abs(actual - expected).max() / max(np.abs(expected).max(), 1e-12))


def differences(jacobians, x: list[np.ndarray], wrt: int) -> list[np.ndarray]:
    """Central differences of every block of `jacobians(x)` along input `wrt`: (M, n_out, n_i, n_wrt) each."""
    step = STEP_Q if wrt == 0 else STEP_POLYNOMIAL
    columns = []
    for k in range(x[wrt].shape[1]):
        plus, minus = [xi.copy() for xi in x], [xi.copy() for xi in x]
        plus[wrt][:, k] += step
        minus[wrt][:, k] -= step
        columns.append([(p - m) / (2.0 * step) for p, m in zip(jacobians(plus), jacobians(minus))])
    return [np.stack([column[i] for column in columns], axis=-1) for i in range(len(columns[0]))]


def rnea_jacobians(model: pin.Model):
    """x = [q, v, a] (M, nv) → [∂τ/∂q, ∂τ/∂v, M] (M, nv, nv) from pin.computeRNEADerivatives."""
    data = model.createData()

    def jacobians(x: list[np.ndarray]) -> list[np.ndarray]:
        out: list[list[np.ndarray]] = [[], [], []]
        for q, v, a in zip(*x):
            d_q, d_v, mass = (np.array(block) for block in pin.computeRNEADerivatives(model, data, q, v, a))
            for store, block in zip(out, (d_q, d_v, np.triu(mass) + np.triu(mass, 1).T)):
                store.append(block)
        return [np.stack(blocks) for blocks in out]

    return jacobians


# ---------------------------------------------------------------- the C++ route


@needs_library
def test_pinocchio_tensors_equal_differences_of_computeRNEADerivatives(model, exact):
    """Also pins down Pinocchio's index convention: dqdv is (τ, q, v), dadq is (τ, a, q)."""
    x = random_state(4, seed=1)[:3]
    tensors = exact.rnea_second_order(*x)
    by_q = differences(rnea_jacobians(model), x, 0)  # [∂/∂q of ∂τ/∂q, of ∂τ/∂v, of M]
    by_v = differences(rnea_jacobians(model), x, 1)
    checks = {
        "dqdq": by_q[0],  # [m, i, j, k] = ∂²τ_i/∂q_j∂q_k
        "dvdv": by_v[1],  # ∂²τ_i/∂v_j∂v_k
        "dqdv": by_v[0],  # ∂(∂τ_i/∂q_j)/∂v_k
        "dadq": by_q[2],  # ∂M_ij/∂q_k
    }
    for key, expected in checks.items():
        assert relative_error(tensors[key], expected) <= 1e-6, (key, relative_error(tensors[key], expected))
    # the other reading of dqdv (Pinocchio's header comment) is wrong by far
    assert relative_error(tensors["dqdv"].swapaxes(2, 3), by_v[0]) > 1e-2


@needs_library
def test_frame_jacobians_equal_python_pinocchio(robot, model, exact):
    x = random_state(3, seed=2)
    jac = exact.rnea_second_order(*x[:3])["frame_jacobians"]
    data = model.createData()
    for j, q in enumerate(x[0]):
        pin.computeJointJacobians(model, data, q)
        for i, frame in enumerate(robot.foot_frame_ids):
            np.testing.assert_allclose(jac[j, i], pin.getFrameJacobian(model, data, frame, WORLD_ALIGNED), atol=1e-15)


@needs_library
@pytest.mark.parametrize("seed", [3, 4])
def test_every_block_equals_differences_of_the_bridge_jacobians(robot, model, exact, seed):
    reference = InverseDynamics(model, robot.foot_frame_ids)
    x = random_state(5, seed)
    blocks = exact.exact_second_derivatives(x)
    for wrt_second in range(4):
        expected = differences(reference.jacobians, x, wrt_second)
        for wrt_first in range(4):
            key = (wrt_first, wrt_second)
            if key in blocks:
                error = relative_error(blocks[key], expected[wrt_first])
                assert error <= 1e-6, (key, error)
            else:  # left out as structurally zero: the differences must agree
                assert np.abs(expected[wrt_first]).max() <= 1e-9, key
    assert {key: block.shape for key, block in blocks.items()} == {
        key: block.shape for key, block in reference.second_derivatives(x).items()
    }


@needs_library
def test_second_call_does_not_carry_the_first_point(robot, model, exact):
    """Pinocchio's tensors must be zero on entry; the library zeroes them before every point."""
    first, second = random_state(1, seed=5), random_state(1, seed=6)
    exact.exact_second_derivatives(first)
    again = exact.exact_second_derivatives(second)
    fresh = SecondOrderInverseDynamics(model, robot.foot_frame_ids).exact_second_derivatives(second)
    both = exact.exact_second_derivatives([np.vstack(pair) for pair in zip(first, second)])
    expected = differences(InverseDynamics(model, robot.foot_frame_ids).jacobians, second, 0)
    for key, block in again.items():
        np.testing.assert_array_equal(block, fresh[key])
        np.testing.assert_array_equal(both[key][1:], block)
    assert relative_error(again[(0, 0)], expected[0]) <= 1e-6


@needs_library
def test_second_derivatives_use_the_exact_route(exact):
    x = random_state(2, seed=7)
    assert exact.exact and exact.reason == ""
    routed, direct = exact.second_derivatives(x), exact.exact_second_derivatives(x)
    assert routed.keys() == direct.keys()
    for key in routed:
        np.testing.assert_array_equal(routed[key], direct[key])


@needs_library
def test_drops_into_the_bridge_callback(robot, model, exact):
    """Through `PointwiseCallback`, CasADi's Hessian of a weighted sum of τ equals differences of its gradient."""
    n_points = 3
    function = PointwiseCallback("exact_id", exact, n_points, BridgeStats())
    symbols = [ca.MX.sym(f"x{i}", n, n_points) for i, n in enumerate(DIMS)]
    weighted = ca.sum1(ca.sum2(np.random.default_rng(8).normal(size=(9, n_points)) * function(*symbols)))
    z = ca.vertcat(*[ca.vec(s) for s in symbols])
    gradient = ca.Function("g", symbols, [ca.gradient(weighted, z)])
    hessian = ca.Function("h", symbols, [ca.hessian(weighted, z)[0]])
    x = [xi.T.copy() for xi in random_state(n_points, seed=9)]  # CasADi: one column per point

    def unflat(flat: np.ndarray) -> list[np.ndarray]:
        parts = np.split(flat, np.cumsum([n * n_points for n in DIMS])[:-1])
        return [p.reshape((n, n_points), order="F") for p, n in zip(parts, DIMS)]

    z0 = np.concatenate([xi.ravel(order="F") for xi in x])
    columns = []
    for k in range(z0.size):
        dz = np.zeros_like(z0)
        dz[k] = STEP_Q
        plus, minus = (np.array(gradient(*unflat(z0 + s * dz))).ravel() for s in (1.0, -1.0))
        columns.append((plus - minus) / (2.0 * STEP_Q))
    assert relative_error(np.array(hessian(*x)), np.stack(columns, axis=1)) <= 1e-6


# ---------------------------------------------------------------- pure Python parts, always run


def python_frame_jacobians(robot, model: pin.Model, q: np.ndarray) -> np.ndarray:
    data = model.createData()
    jac = np.empty((q.shape[0], len(robot.foot_frame_ids), 6, model.nv))
    for j, q_j in enumerate(q):
        pin.computeJointJacobians(model, data, q_j)
        for i, frame in enumerate(robot.foot_frame_ids):
            jac[j, i] = pin.getFrameJacobian(model, data, frame, WORLD_ALIGNED)
    return jac


def test_contact_tensor_equals_differences_of_the_force_weighted_hessian(robot, model):
    """∂²(Σ Jᵀf)/∂q² (third-order kinematics) against differences of the bridge's second order."""
    q, f = random_state(4, seed=10)[0], random_state(4, seed=11)[3].reshape(4, 3, 2)
    d_qq, d_qf = contact_second_derivatives(python_frame_jacobians(robot, model, q), f)

    def second_order(x: list[np.ndarray]) -> list[np.ndarray]:
        return [_force_weighted_point_hessian(python_frame_jacobians(robot, model, x[0]), f)]

    expected = differences(second_order, [q], 0)[0]
    assert relative_error(d_qq, expected) <= 1e-6
    np.testing.assert_allclose(d_qq, d_qq.transpose(0, 2, 1, 3), atol=1e-15)  # symmetric in (k, a, b)
    np.testing.assert_allclose(d_qq, d_qq.transpose(0, 3, 2, 1), atol=1e-15)
    # ∂²c_k/∂q_a∂f_ic = ∂²p_ic/∂q_k∂q_a
    hess = _point_hessians(python_frame_jacobians(robot, model, q))
    np.testing.assert_array_equal(d_qf[:, :, :, 2], hess[:, 1, 0])  # foot 2, x
    np.testing.assert_array_equal(d_qf[:, :, :, 5], hess[:, 2, 1])  # foot 3, y


def test_without_the_library_the_fallback_says_why_and_differences(robot, model, tmp_path):
    missing = tmp_path / "_rnea2.so"
    assert not SecondOrderInverseDynamics.available(missing)
    assert "not built" in SecondOrderInverseDynamics.unavailable_reason(missing)
    fallback = SecondOrderInverseDynamics(model, robot.foot_frame_ids, library_path=missing)
    assert not fallback.exact and "make ext" in fallback.reason
    x = random_state(2, seed=12)
    expected = InverseDynamics(model, robot.foot_frame_ids).second_derivatives(x)
    got = fallback.second_derivatives(x)
    assert got.keys() == expected.keys()
    for key in got:
        np.testing.assert_array_equal(got[key], expected[key])
    with pytest.raises(RuntimeError, match="not built"):
        fallback.exact_second_derivatives(x)


def test_a_broken_library_file_is_reported_not_raised(robot, model, tmp_path):
    broken = tmp_path / "_rnea2.so"
    broken.write_bytes(b"not an ELF file")
    fallback = SecondOrderInverseDynamics(model, robot.foot_frame_ids, library_path=broken)
    assert not fallback.exact and "not loadable" in fallback.reason
    assert SecondOrderInverseDynamics.unavailable_reason(broken) == fallback.reason


@needs_library
def test_a_library_built_for_another_pinocchio_is_refused(robot, model, monkeypatch, tmp_path):
    import shutil

    import pinocchio

    from tripod_opt.model import native

    copy = tmp_path / "_rnea2.so"  # another path: _load caches per path
    shutil.copy(native.LIBRARY_PATH, copy)
    monkeypatch.setattr(pinocchio, "__version__", "0.0.1")
    refused = SecondOrderInverseDynamics(model, robot.foot_frame_ids, library_path=copy)
    assert not refused.exact
    assert "built against Pinocchio" in refused.reason and "0.0.1" in refused.reason


@needs_library
@pytest.mark.parametrize("threads", [1, 2])
def test_weighted_and_first_order_library_routes_equal_the_python_ones(robot, model, exact, threads, monkeypatch):
    """The library's one-pass routes (τ and its Jacobian; Σ_k w_k ∇²τ_k with the contact term contracted in C++)
    against the Python loop and against the contraction of the tensor blocks checked above; threads split points."""
    import tripod_opt.model.native as module

    monkeypatch.setattr(module, "THREADS", threads)
    x = random_state(7, seed=21)
    w = np.random.default_rng(22).normal(size=(7, 9))
    values, jacobians = exact.values_and_jacobians(x)
    np.testing.assert_allclose(values, InverseDynamics.values(exact, x), rtol=0, atol=1e-13)
    for got, expected in zip(jacobians, InverseDynamics.jacobians(exact, x)):
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    weighted = exact.weighted_second_derivatives(x, w)
    from_blocks = InverseDynamics.weighted_second_derivatives(exact, x, w)  # contracts exact_second_derivatives
    assert np.abs(weighted - from_blocks).max() <= 1e-12 * np.abs(from_blocks).max()
    np.testing.assert_allclose(weighted, weighted.transpose(0, 2, 1), atol=1e-12)  # a Hessian is symmetric
