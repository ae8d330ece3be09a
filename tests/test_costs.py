"""Cost terms (costs.py) against dense numpy integrals of the same motion (Pinocchio RNEA torques)."""

from __future__ import annotations

import numpy as np
import pytest

from problems import ROBOT, build, cubic_swing_x, transfer_schedule
from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.metrics import trapezoid
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.ocp.costs import POWER_SCALE_W

CASES = {
    "paper": {"nodes": 3},
    "free_transfer": {"nodes": 3, "trunk": "free", "phases": transfer_schedule()},
}


def _dense_integrals(ocp, sample, per_phase: int = 600) -> dict[str, float]:
    """Phase-wise trapezoid of Στ², Σa² and Σ|τ q̇| on a fine grid (least-Στ² forces, as the baseline)."""
    total = {"tau_sq": 0.0, "acc_reg": 0.0, "energy": 0.0}
    for phase in ocp.gait.phases:
        t = np.linspace(phase.start_s, phase.end_s, per_phase + 1)
        t[-1] -= 1e-12  # the phase's own one-sided value at its end
        traj = sample(t)
        tau = analyse_torques(ROBOT, traj).tau
        total["tau_sq"] += trapezoid((tau**2).sum(axis=1), t)
        total["acc_reg"] += trapezoid((traj.a**2).sum(axis=1), t)
        total["energy"] += trapezoid(np.abs(tau * traj.v[:, 3:]).sum(axis=1), t)
    return total


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    ocp = build(weights={"energy": 1.0}, **CASES[request.param])
    xc = cubic_swing_x(ocp, ocp.x0)
    return ocp, xc, _dense_integrals(ocp, lambda t: ocp.trajectory(xc, t))


def test_tau_sq_is_the_integral_of_the_squared_torques(case):
    ocp, xc, dense = case
    assert ocp.cost_terms(xc)["tau_sq"] == pytest.approx(dense["tau_sq"], rel=1e-4)


def test_acc_reg_is_the_integral_of_the_squared_accelerations(case):
    ocp, xc, dense = case
    assert ocp.cost_terms(xc)["acc_reg"] == pytest.approx(dense["acc_reg"], rel=1e-4)


def _energy_variables(ocp) -> np.ndarray:
    """Indices in x of the energy's epigraph variables, column-major (joint, point) like the power."""
    return np.array([i for i in range(ocp.x.numel()) if ocp.x[i].name().startswith("energy_power")])


def _least_epigraph(ocp, x):
    """x with every epigraph variable at the |τ q̇| of its point: the least s the rows allow."""
    (tau,), (v,) = ocp.values(x, ocp.points.tau), ocp.values(x, ocp.points.v)
    power = tau * v[3:, :]
    out = x.copy()
    out[_energy_variables(ocp)] = np.abs(power).ravel(order="F") / POWER_SCALE_W
    return out, power


def test_energy_is_the_integral_of_the_absolute_power_at_the_least_epigraph(case):
    """∫Σ s dt with s = |τ q̇| at the points is the dense ∫Σ|τ q̇| dt (Simpson against the trapezoid of a fine
    grid; the kinks of |·| cost Simpson its order, hence 2e-3), with no smoothing bias."""
    ocp, xc, dense = case
    x, power = _least_epigraph(ocp, xc)
    assert _energy_variables(ocp).size == power.size
    assert ocp.cost_terms(x)["energy"] == pytest.approx(dense["energy"], rel=2e-3)


def test_the_energy_rows_are_the_epigraph_of_the_absolute_power(case):
    """s − τq̇ ≥ 0 and s + τq̇ ≥ 0 hold at the least epigraph with one of them active at each point, and a
    smaller s violates one."""
    ocp, xc, _ = case
    x, power = _least_epigraph(ocp, xc)
    (g,) = ocp.values(x, ocp.g)
    g = g.ravel()
    lower = ocp.lbg
    shrunk = x.copy()
    shrunk[_energy_variables(ocp)] *= 0.5
    (g_shrunk,) = ocp.values(shrunk, ocp.g)
    rows = np.flatnonzero(np.abs(g_shrunk.ravel() - g) > 0)  # the rows that read s: the epigraph's
    assert rows.size == 2 * power.size
    assert np.all(g[rows] >= lower[rows] - 1e-12)
    assert np.sum(g_shrunk.ravel()[rows] < lower[rows]) >= np.count_nonzero(np.abs(power) > 1e-9)


def test_tau_sq_of_the_warm_start_is_the_baselines(case):
    ocp, _, _ = case
    knee = ocp.cfg.robot.knee_branch
    dense = _dense_integrals(ocp, lambda t: baseline_trajectory(ROBOT, ocp.gait, knee, t=t))
    assert ocp.cost_terms(ocp.x0)["tau_sq"] == pytest.approx(dense["tau_sq"], rel=1e-2)


def test_the_energy_of_the_warm_start_is_the_baselines(case):
    """The epigraph starts at the least s its rows allow, |τ q̇| of the start: the objective is then normalised by
    the baseline's own energy. (A constant start at the largest |τ q̇| the limits allow put the scale 600× off;
    energy alone then took 313 to 926 iterations depending on that constant, 341 from this start.)"""
    ocp, _, _ = case
    start, _ = _least_epigraph(ocp, ocp.x0)
    np.testing.assert_array_equal(ocp.x0, start)
    knee = ocp.cfg.robot.knee_branch
    dense = _dense_integrals(ocp, lambda t: baseline_trajectory(ROBOT, ocp.gait, knee, t=t))
    assert ocp.cost_terms(ocp.x0)["energy"] == pytest.approx(dense["energy"], rel=1e-2)


def test_objective_is_the_weighted_sum_normalised_at_the_warm_start(case):
    ocp, xc, _ = case
    def f(x):
        return ocp.values(x, ocp.f)[0].item()

    assert f(ocp.x0) == pytest.approx(1.0, rel=1e-12)
    w = ocp.cfg.ocp.weights
    terms = ocp.cost_terms(xc)
    assert set(terms) == {"tau_sq", "energy", "acc_reg"}
    raw = w.tau_sq * terms["tau_sq"] + w.energy * terms["energy"] + w.acc_reg * terms["acc_reg"]
    assert f(xc) == pytest.approx(raw * ocp.objective_scale, rel=1e-12)


def test_terms_with_zero_weight_are_not_built():
    ocp = build(nodes=3)
    assert set(ocp.cost_terms(ocp.x0)) == {"tau_sq", "acc_reg"}
    ocp = build(nodes=3, weights={"acc_reg": 0.0, "peak_tau": 1.0})
    assert set(ocp.terms) == {"tau_sq", "peak_tau"}
