"""The stage-wise route (ocp/stagewise.py): the same NLP re-ordered for fatrop, and fatrop's optimum.

Two kinds of checks:

- structure, independent of fatrop: with every copy of a variable set to the same value (w = P x) the
  stage-wise rows are the original rows, their Jacobian and the Lagrangian Hessian pulled back through P are
  the original ones, the gap-closing rows vanish, and every row sits in fatrop's blocks (a path row reads its
  own stage only, a gap-closing row its stage and, with coefficient 1, one state of the next);
- fatrop's solve on a small grid reaches IPOPT's optimum (∫Στ² within 0.1 %).

The trunk is free, the schedule has transfer phases and every cost term is on in the structure checks, so
the periodic rows (carried start state) and the peak-|τ| epigraph (carried constant) are exercised.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from problems import ROBOT, config, transfer_schedule
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import parse_config
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.channels import ChannelId
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.stagewise import StagewiseNlp, fatrop_options, stagewise_solver

WEIGHTS = {"tau_sq": 1.0, "peak_tau": 0.3, "energy": 0.5, "acc_reg": 1e-6}


def _route(cfg, route: str):
    return dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, route=route))


@pytest.fixture(scope="module")
def every_term():
    cfg = _route(config(nodes=3, trunk="free", margin=0.005, phases=transfer_schedule(), weights=WEIGHTS), "fatrop")
    ocp = GaitOcp(ROBOT, build_gait(cfg.gait), cfg)
    return ocp, StagewiseNlp(ocp)


def _dense(sp: ca.Sparsity, values: np.ndarray) -> np.ndarray:
    return np.array(ca.DM(sp, values))


def _copies(stagewise: StagewiseNlp) -> np.ndarray:
    """P: (n_w, n_x), w = P x puts x[v] into every copy of v."""
    lay = stagewise.layout
    p = np.zeros((lay.n_w, lay.copies.shape[0]))
    v, s = np.nonzero(lay.copies >= 0)
    p[lay.copies[v, s], v] = 1.0
    return p


def _carry_rows(stagewise: StagewiseNlp) -> np.ndarray:
    """The gap-closing rows that only carry a copy (x_{k+1}[v] − v in stage k), not an original row."""
    mask = np.ones(stagewise.nlp.n_g, dtype=bool)
    mask[stagewise.layout.row_index] = False
    return np.flatnonzero(mask)


def test_every_variable_has_one_home_with_its_bounds(every_term):
    ocp, stagewise = every_term
    lay = stagewise.layout
    assert np.unique(lay.home).size == ocp.x.numel()
    np.testing.assert_array_equal(stagewise.lbx[lay.home], ocp.lbx)
    np.testing.assert_array_equal(stagewise.ubx[lay.home], ocp.ubx)
    assert np.unique(lay.row_index).size == ocp.g.numel()
    closing = int(np.count_nonzero(lay.closing))  # the continuity rows that define the next node's q and v
    assert closing > 0 and sum(lay.ng) + closing == ocp.g.numel() and lay.nu[-1] == 0
    assert stagewise.nlp.n_g == ocp.g.numel() + sum(lay.nx[1:]) - closing


def test_same_rows_objective_and_derivatives_where_the_copies_agree(every_term):
    ocp, stagewise = every_term
    rng = np.random.default_rng(5)
    x = ocp.x0 + 0.02 * rng.normal(size=ocp.x0.size)
    w = stagewise.to_stagewise(x)
    p, big_p = ocp.p0, _copies(stagewise)
    np.testing.assert_array_equal(big_p @ x, w)
    ref, nlp = ocp.nlp, stagewise.nlp
    rows = stagewise.layout.row_index
    assert nlp.f(w, p) == pytest.approx(ref.f(x, p), rel=1e-14)
    np.testing.assert_allclose(nlp.g(w, p)[rows], ref.g(x, p), rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(nlp.g(w, p)[_carry_rows(stagewise)], 0.0)
    np.testing.assert_allclose(nlp.gradient(w, p) @ big_p, ref.gradient(x, p), rtol=1e-12, atol=1e-14)
    jac_w = _dense(nlp.jac_sparsity, nlp.jacobian(w, p))
    np.testing.assert_allclose(jac_w[rows] @ big_p, _dense(ref.jac_sparsity, ref.jacobian(x, p)), rtol=1e-12,
                               atol=1e-13)
    lam = rng.normal(size=ocp.g.numel())
    lam_w = rng.normal(size=nlp.n_g)  # the gap-closing rows are linear: their multipliers add no curvature
    lam_w[rows] = lam
    h_w = _dense(nlp.hess_sparsity, nlp.hessian(w, p, 0.7, lam_w))
    h_x = _dense(ref.hess_sparsity, ref.hessian(x, p, 0.7, lam))
    sym = lambda h: np.triu(h) + np.triu(h, 1).T  # noqa: E731
    pulled = big_p.T @ sym(h_w) @ big_p
    assert np.abs(pulled - sym(h_x)).max() <= 1e-10 * np.abs(h_x).max()


def test_rows_and_hessian_fit_fatrops_blocks(every_term):
    _, stagewise = every_term
    lay, nlp = stagewise.layout, stagewise.nlp
    stage = stagewise.stage_of_variable()
    offsets = np.cumsum([0, *[a + b for a, b in zip(lay.nx, lay.nu)]])
    is_state = np.arange(lay.n_w) - offsets[stage] < np.asarray(lay.nx)[stage]
    rows, cols = (np.asarray(a) for a in nlp.jac_sparsity.get_triplet())
    values = nlp.jacobian(stagewise.to_stagewise(stagewise.ocp.x0), stagewise.ocp.p0)
    row_start = 0
    for k in range(lay.n_stages):
        n_gap = lay.nx[k + 1] if k + 1 < lay.n_stages else 0
        gap = (rows >= row_start) & (rows < row_start + n_gap)
        path = (rows >= row_start + n_gap) & (rows < row_start + n_gap + lay.ng[k])
        assert np.all(stage[cols[path]] == k)
        ahead = gap & (stage[cols] == k + 1)
        assert np.all(gap <= ((stage[cols] == k) | ahead))
        # the next stage's states enter as the identity: row i of the block reads state i with coefficient 1
        np.testing.assert_array_equal(cols[ahead] - offsets[k + 1], rows[ahead] - row_start)
        assert np.all(is_state[cols[ahead]]) and np.all(values[ahead] == 1.0)
        assert np.count_nonzero(ahead) == n_gap
        row_start += n_gap + lay.ng[k]
    assert row_start == nlp.n_g
    h_rows, h_cols = (np.asarray(a) for a in nlp.hess_sparsity.get_triplet())
    assert np.all(stage[h_rows] == stage[h_cols])


def _indices(ocp: GaitOcp, expr) -> np.ndarray:
    return np.asarray(ca.jacobian_sparsity(ca.vec(expr), ocp.x).get_triplet()[1])


def test_carried_states_hold_the_start_state_and_the_epigraph(every_term):
    """The periodic rows (final stage) read the trunk's start pose and rate, carried from stage 0; the peak-|τ|
    epigraph variable is read by the rows of every point, so it is a constant carried through those stages."""
    ocp, stagewise = every_term
    lay = stagewise.layout
    trunk = ocp.channels[ChannelId()]
    start = _indices(ocp, trunk.sym[:, [trunk.grid.col_q(0), trunk.grid.col_v(0)]])
    assert start.size == 6 and np.all(lay.copies[start] >= 0)
    final = lay.n_stages - 1
    assert np.count_nonzero(lay.row_stage == final) >= 6 and lay.nx[final] > 0
    (peak,) = _indices(ocp, ocp.terms["peak_tau"])
    assert np.all(lay.copies[peak, np.unique(lay.point_stage)] >= 0)
    assert lay.home[peak] == lay.copies[peak, 0]  # a control of the first stage, a state after it


def test_fatrop_reaches_ipopts_optimum():
    """On the package's default NLP (screened limit rows): fatrop's solution, given to IPOPT on the same NLP as a
    primal-dual warm start, passes IPOPT's own optimality test, so IPOPT ends where it started (measured: at
    once, 0 iterations). Not a comparison with a cold IPOPT solve: which of the NLP's two families of optima a
    solver reaches from the baseline depends on its barrier path (with every limit row at N = 3 IPOPT's monotone
    barrier lands in the lower one, ∫Στ² 1.687e-3, fatrop and IPOPT's adaptive barrier in the upper, 1.774e-3),
    so such a comparison would pass or fail with the path. 1e-6: a few barrier steps from μ = 1e-6 (the warm
    start's) move ∫Στ² by far less; another optimum is 5 % away."""
    cfg = config(nodes=3, trunk="free", margin=0.005, phases=transfer_schedule(), limit_rows="screened")
    gait = build_gait(cfg.gait)
    fatrop = GaitOcp(ROBOT, gait, _route(cfg, "fatrop")).solve()
    assert fatrop.success and fatrop.iterations > 0
    assert max(fatrop.worst_violation.values()) <= 1e-8
    ipopt = GaitOcp(ROBOT, gait, cfg).solve(warm=fatrop)
    assert ipopt.success and ipopt.x.size == fatrop.x.size
    assert ipopt.cost_terms["tau_sq"] == pytest.approx(fatrop.cost_terms["tau_sq"], rel=1e-6)


def test_config_refuses_fatrop_without_the_exact_hessian():
    with pytest.raises(ConfigError, match="ocp.hessian"):
        parse_config({"ocp": {"route": "fatrop", "hessian": "limited-memory"}})
    with pytest.raises(ConfigError, match="ocp.route"):
        parse_config({"ocp": {"route": "riccati"}})
    assert parse_config({"ocp": {"route": "fatrop"}}).ocp.route == "fatrop"


def test_copies_of_the_problem_share_the_stagewise_nlp_and_key_solvers_by_options(every_term):
    """`with_config` may change fatrop's options (max_iter, tol): another solver on the same stage-wise NLP."""
    ocp, _ = every_term
    nlp, solver, _ = stagewise_solver(ocp)
    looser = ocp.with_config(dataclasses.replace(ocp.cfg, ocp=dataclasses.replace(
        ocp.cfg.ocp, ipopt={**ocp.cfg.ocp.ipopt, "tol": 1e-6})))
    same_nlp, other, _ = stagewise_solver(looser)
    assert same_nlp is nlp and other is not solver
    assert stagewise_solver(ocp)[1] is solver and ocp.build_solver() == 0.0
    assert fatrop_options(looser.cfg.ocp.ipopt)["tolerance"] == 1e-6


def test_elastic_diagnosis_runs_on_the_fatrop_route():
    """The diagnosis' slack variables and penalty are carried like any other variable: an out-of-reach foothold
    (leg 3's annulus shrunk by 30 mm) fails on fatrop and the elastic re-solve names reach where leg 3 stands."""
    from tripod_opt.checks.diagnose import diagnose
    from tripod_opt.experiment import prepare

    cfg = parse_config({"reach": {"epsilon_m": 0.03},
                        "ocp": {"route": "fatrop", "nodes_per_phase": 3, "constraints": {"zmp": False},
                                "ipopt": {"print_level": 0, "max_iter": 200}}})
    prep = prepare(cfg)
    ocp = GaitOcp(prep.robot, prep.gait, cfg)
    assert not ocp.solve().success
    diagnosis = diagnose(ocp, progress=lambda _m: None)
    assert {s.family for s in diagnosis.shortfalls} == {"reach"}
    assert sorted(s.phase for s in diagnosis.shortfalls) == [0, 1, 2]


def test_a_copy_with_moved_bounds_is_solved_with_them(every_term):
    """The stage-wise NLP is built once per problem; the bounds of the copy being solved (a limit re-solve moves
    them, `GaitOcp.with_rows_moved_in`) must reach fatrop, not the built problem's."""
    ocp, stagewise = every_term
    moved = ocp.with_rows_moved_in({"joint_limits": 1e-3})
    lbx, ubx, lbg, ubg = stagewise.bounds(moved)
    lay = stagewise.layout
    np.testing.assert_array_equal(lbg[lay.row_index], moved.lbg)
    np.testing.assert_array_equal(ubg[lay.row_index], moved.ubg)
    np.testing.assert_array_equal(ubx[lay.home], moved.ubx)
    assert not np.array_equal(ubg, stagewise.ubg) and not np.array_equal(ubx, stagewise.ubx)
    carry = _carry_rows(stagewise)
    assert np.all(lbg[carry] == 0.0) and np.all(ubg[carry] == 0.0)
