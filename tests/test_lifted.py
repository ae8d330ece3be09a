"""The point-by-point evaluation of the NLP (lifted.py) against independent truth.

Two references, both independent of the chain rule assembled in lifted.py:

- the reference route: the same NLP built as one CasADi MX graph through the bridge's callbacks, whose
  derivatives CasADi computes itself (its second derivatives: finite differences of Pinocchio's analytical
  Jacobians inside the bridge);
- central finite differences of the lifted route's own gradient and Jacobian (the Hessian of the
  Lagrangian is the Jacobian of its gradient), at random points and multipliers.

Every cost term is on (∫τ², peak |τ| epigraph, energy epigraph, the acceleration regulariser), the trunk
is free and the schedule has transfer phases, so every family and term contributes.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from problems import ROBOT, config, transfer_schedule
from tripod_opt.model.kinematics import hip_position, reach_bounds_m
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.problem import GaitOcp

WEIGHTS = {"tau_sq": 1.0, "peak_tau": 0.3, "energy": 0.5, "acc_reg": 1e-6}


@pytest.fixture(scope="module")
def routes():
    cfg = config(nodes=3, trunk="free", margin=0.005, phases=transfer_schedule(), weights=WEIGHTS)
    gait = build_gait(cfg.gait)
    lifted = GaitOcp(ROBOT, gait, cfg)
    reference = GaitOcp(ROBOT, gait, dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, route="reference")))
    rng = np.random.default_rng(3)
    x = lifted.x0 + 0.02 * rng.normal(size=lifted.x0.size)
    lam = rng.normal(size=lifted.g.numel())
    return lifted, reference, x, lam


def _dense(sp: ca.Sparsity, values: np.ndarray) -> np.ndarray:
    return np.array(ca.DM(sp, values))


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def test_same_nlp_shape_and_parameters(routes):
    lifted, reference, _, _ = routes
    assert lifted.x.numel() == reference.x.numel() and lifted.g.numel() == reference.g.numel()
    np.testing.assert_array_equal(lifted.lbg, reference.lbg)
    np.testing.assert_array_equal(lifted.ubx, reference.ubx)
    np.testing.assert_array_equal(lifted.x0, reference.x0)
    assert lifted.params.names == reference.params.names
    np.testing.assert_allclose(lifted.p0, reference.p0, rtol=1e-14)


def test_values_gradient_and_jacobian_equal_casadi_on_the_reference_graph(routes):
    lifted, reference, x, _ = routes
    fn = ca.Function("ref", [reference.x, reference.p],
                     [reference.f, reference.g, ca.gradient(reference.f, reference.x),
                      ca.jacobian(reference.g, reference.x)])
    f, g, grad, jac = (np.array(v) for v in fn(x, reference.p0))
    nlp = lifted.nlp
    assert nlp.f(x, lifted.p0) == pytest.approx(f.item(), rel=1e-13)
    np.testing.assert_allclose(nlp.g(x, lifted.p0), g.ravel(), rtol=1e-12, atol=1e-14)
    assert relative(nlp.gradient(x, lifted.p0), grad.ravel()) <= 1e-12
    assert relative(_dense(nlp.jac_sparsity, nlp.jacobian(x, lifted.p0)), jac) <= 1e-12


def test_hessian_equals_the_reference_routes(routes):
    """Agreement to the reference's own accuracy: its second derivatives are finite differences (~1e-9)."""
    lifted, reference, x, lam = routes
    sigma, lam_g = ca.MX.sym("sigma"), ca.MX.sym("lam_g", reference.g.numel())
    lagrangian = sigma * reference.f + ca.dot(lam_g, reference.g)
    fn = ca.Function("h", [reference.x, reference.p, sigma, lam_g], [ca.triu(ca.hessian(lagrangian, reference.x)[0])])
    expected = np.array(fn(x, reference.p0, 0.7, lam))
    got = _dense(lifted.nlp.hess_sparsity, lifted.nlp.hessian(x, lifted.p0, 0.7, lam))
    assert relative(got, expected) <= 1e-7
    assert lifted.nlp.hess_sparsity.nnz() <= np.count_nonzero(np.triu(np.ones_like(expected)) * (expected != 0)) * 1.5


def test_hessian_equals_differences_of_the_lagrangian_gradient(routes):
    """∇²L against central differences of ∇L = σ∇f + ∂gᵀλ, both from the lifted route, along random directions.

    Fourth-order differences: the Lagrangian is far from quadratic in places (the stance IK near the edge of
    the workspace), and second-order ones need a tiny step there."""
    lifted, _, x, lam = routes
    nlp, p = lifted.nlp, lifted.p0
    sigma = 0.7

    def grad_lagrangian(xx: np.ndarray) -> np.ndarray:
        jac = _dense(nlp.jac_sparsity, nlp.jacobian(xx, p))
        return sigma * nlp.gradient(xx, p) + jac.T @ lam

    upper = _dense(nlp.hess_sparsity, nlp.hessian(x, p, sigma, lam))
    hess = upper + np.triu(upper, 1).T
    rng = np.random.default_rng(5)
    for _ in range(3):
        d = rng.normal(size=x.size)
        step = 1e-6
        near = grad_lagrangian(x + step * d) - grad_lagrangian(x - step * d)
        far = grad_lagrangian(x + 2 * step * d) - grad_lagrangian(x - 2 * step * d)
        fd = (8 * near - far) / (12 * step)
        assert relative(hess @ d, fd) <= 1e-6


def test_both_routes_reach_the_same_optimum():
    cfg = config(nodes=3, trunk="free", margin=0.005, phases=transfer_schedule())
    gait = build_gait(cfg.gait)
    lifted = GaitOcp(ROBOT, gait, cfg).solve()
    reference = GaitOcp(ROBOT, gait, dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, route="reference")))
    ref = reference.solve()
    assert lifted.success and ref.success
    assert lifted.cost_terms["tau_sq"] == pytest.approx(ref.cost_terms["tau_sq"], rel=1e-7)
    np.testing.assert_allclose(lifted.x, ref.x, atol=1e-6)


def test_everything_is_finite_where_stance_feet_are_out_of_reach(routes):
    """An iterate far off the feasible set (the trunk moved by decimetres): stance feet beyond the annulus, yet
    f, g, ∇f, ∂g/∂x and ∇²L — the compiled IK functions, their Jacobians and curvatures inside — are finite
    (IPOPT stopped on 'NaN detected for output g' before the IK was guarded)."""
    lifted, _, _, lam = routes
    nlp, p = lifted.nlp, lifted.p0
    x = lifted.x0 + 8.0 * np.random.default_rng(11).normal(size=lifted.x0.size)
    pose = nlp.state(x, p).u[:, :3]
    farthest = 0.0
    for leg, geometry in enumerate(ROBOT.legs):
        stance = lifted.points.swing_leg != leg + 1
        feet = lifted.points.footholds[stance, leg]
        hips = np.array([hip_position(geometry, q) for q in pose[stance]])
        farthest = max(farthest, float(np.max(np.linalg.norm(feet - hips, axis=1)) / reach_bounds_m(geometry)[1]))
    assert farthest > 1.5  # some stance foot is half a leg length out of reach
    for values in (nlp.f(x, p), nlp.g(x, p), nlp.gradient(x, p), nlp.jacobian(x, p), nlp.hessian(x, p, 0.7, lam)):
        assert np.all(np.isfinite(values))
