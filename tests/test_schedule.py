"""Free timing and footholds (ocp/schedule.py, ocp/chosen.py): the new variables' derivatives against finite
differences, the fixed optimum reproduced when the bounds are collapsed, and the schedule a solution chose."""

from __future__ import annotations

import copy

import casadi as ca
import numpy as np
import pytest

from problems import ROBOT, transfer_schedule
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import parse_config
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.chosen import chosen_config
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.ocp.schedule import DURATION_SCALE_S, FOOTHOLD_SCALE_M

BASE = {"gait": {"phases": transfer_schedule()}, "stability": {"zmp_margin_m": 0.005},
        "ocp": {"nodes_per_phase": 3, "trunk": {"mode": "free"}, "ipopt": {"print_level": 0}}}


IPOPT_BOUND_RELAX = 1e-8  # IPOPT's default bound_relax_factor


def _relaxation(bound, scale: float):
    """How far IPOPT may leave a bound of a variable stored in units of `scale`: 1e-8 × max(1, |stored bound|)."""
    return IPOPT_BOUND_RELAX * np.maximum(scale, np.abs(bound))


def _config(**ocp) -> dict:
    table = copy.deepcopy(BASE)
    table["ocp"].update(ocp)
    return table


def _dense(sp: ca.Sparsity, values: np.ndarray) -> np.ndarray:
    return np.array(ca.DM(sp, values))


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.fixture(scope="module")
def free():
    """Durations, footholds and the cycle free, every cost term on (the energy's scaled epigraph, the mean Στ²
    and the slowness read the durations and the cycle through the points), at a random point near the start."""
    cfg = parse_config(_config(timing={"free": True, "cycle": "free", "cycle_bounds_s": [4.0, 8.0]},
                               footholds={"free": True},
                               weights={"tau_sq": 1.0, "peak_tau": 0.2, "energy": 0.3, "mean_tau_sq": 0.5,
                                        "slowness": 0.1, "acc_reg": 1e-6}))
    ocp = GaitOcp(ROBOT, build_gait(cfg.gait), cfg)
    rng = np.random.default_rng(7)
    x = ocp.x0 + 0.01 * rng.normal(size=ocp.x0.size)
    return ocp, x, rng.normal(size=ocp.g.numel())


def _fourth_order(fn, x: np.ndarray, d: np.ndarray, step: float = 1e-6) -> np.ndarray:
    near = fn(x + step * d) - fn(x - step * d)
    far = fn(x + 2 * step * d) - fn(x - 2 * step * d)
    return (8 * near - far) / (12 * step)


def test_the_durations_and_footholds_are_variables_in_every_point_vector(free):
    ocp, _, _ = free
    assert ocp.schedule.free_timing and ocp.schedule.free_feet
    assert ocp.nlp.n_z == 21 + 3 + 6 and ocp.nlp.n_u == 33 + 3 + 6
    durations, feet = (np.flatnonzero(np.array(ca.DM(ca.jacobian(ocp.x, v).sparsity(), 1)).sum(axis=1))
                       for v in (ocp.schedule.durations, ocp.schedule.feet))
    assert durations.size == len(ocp.gait.phases) and feet.size == 6


def test_gradient_and_jacobian_equal_finite_differences_along_the_schedule(free):
    """Directions that move only the durations and footholds, and random ones: ∇f and ∂g/∂x of the lifted route
    against fourth-order central differences of f and g."""
    ocp, x, _ = free
    nlp, p = ocp.nlp, ocp.p0
    rng = np.random.default_rng(3)
    schedule = np.zeros(x.size, dtype=bool)
    for v in (ocp.schedule.durations, ocp.schedule.feet):
        schedule |= np.array(ca.DM(ca.jacobian(v, ocp.x).sparsity(), 1)).sum(axis=0).astype(bool)
    jac = _dense(nlp.jac_sparsity, nlp.jacobian(x, p))
    for d in (np.where(schedule, rng.normal(size=x.size), 0.0), rng.normal(size=x.size)):
        fd_f = _fourth_order(lambda xx: np.array([nlp.f(xx, p)]), x, d)
        assert nlp.gradient(x, p) @ d == pytest.approx(fd_f[0], rel=1e-6)
        assert _relative(jac @ d, _fourth_order(lambda xx: nlp.g(xx, p).copy(), x, d)) <= 1e-6


def test_hessian_equals_differences_of_the_lagrangian_gradient(free):
    ocp, x, lam = free
    nlp, p, sigma = ocp.nlp, ocp.p0, 0.7

    def grad_lagrangian(xx: np.ndarray) -> np.ndarray:
        return sigma * nlp.gradient(xx, p) + _dense(nlp.jac_sparsity, nlp.jacobian(xx, p)).T @ lam

    upper = _dense(nlp.hess_sparsity, nlp.hessian(x, p, sigma, lam))
    hess = upper + np.triu(upper, 1).T
    rng = np.random.default_rng(5)
    for _ in range(2):
        d = rng.normal(size=x.size)
        assert _relative(hess @ d, _fourth_order(grad_lagrangian, x, d)) <= 1e-6


def test_with_every_bound_collapsed_free_timing_reproduces_the_fixed_optimum():
    """Each phase's duration bounded to [T_k, T_k] and the footholds' boxes to zero: the free problem (per-phase
    normalised channels, the trunk's continuity through u, the feet from the point vectors) is the fixed one.

    Both are solved on the same barrier path (the fixed problem's monotone one): free schedules otherwise get
    IPOPT's adaptive barrier (ipopt.FREE_SCHEDULE_IPOPT), which here walks to another local optimum of the same
    problem (5 % lower at 3 nodes per phase, and the fixed problem re-solved from it stays there), so comparing
    the two paths would compare local optima, not formulations."""
    same_path = {"ipopt": {"print_level": 0, "mu_strategy": "monotone"}}
    fixed_cfg = parse_config(_config(**same_path))
    phases = [[p["duration_s"]] * 2 for p in transfer_schedule()]
    collapsed = parse_config(_config(timing={"free": True, "phase_bounds_s": phases},
                                     footholds={"free": True, "box_half_m": [[0.0, 0.0]] * 3}, **same_path))
    gait = build_gait(fixed_cfg.gait)
    fixed = GaitOcp(ROBOT, gait, fixed_cfg).solve()
    ocp = GaitOcp(ROBOT, gait, collapsed)
    free = ocp.solve()
    assert fixed.success and free.success
    assert free.cost_terms["tau_sq"] == pytest.approx(fixed.cost_terms["tau_sq"], rel=1e-6)
    chosen = ocp.chosen_gait(free.x)
    np.testing.assert_allclose([p.duration_s for p in chosen.phases], [p.duration_s for p in gait.phases],
                               atol=1e-12)
    np.testing.assert_allclose(chosen.footholds_m, gait.footholds_m, atol=1e-12)


@pytest.fixture(scope="module")
def free_optimum():
    """Durations and footholds free (fixed cycle), solved: (config, problem, result)."""
    cfg = parse_config(_config(timing={"free": True}, footholds={"free": True}))
    ocp = GaitOcp(ROBOT, build_gait(cfg.gait), cfg)
    return cfg, ocp, ocp.solve()


def test_a_free_solution_s_schedule_stays_in_its_bounds_and_its_motion_on_it(free_optimum):
    cfg, ocp, result = free_optimum
    assert result.success
    chosen = ocp.chosen_gait(result.x)
    assert sum(p.duration_s for p in chosen.phases) == pytest.approx(cfg.gait.cycle_s, abs=1e-9)  # a fixed cycle
    for phase, (lo, hi) in zip(chosen.phases, ocp.schedule.duration_bounds_s):
        # IPOPT relaxes every bound by bound_relax_factor (1e-8) relative and, since 3.14, does not project the
        # result back (honor_original_bounds = no): a bound holds to that much, not to rounding
        assert lo - _relaxation(lo, DURATION_SCALE_S) <= phase.duration_s <= hi + _relaxation(hi, DURATION_SCALE_S)
    offset = chosen.footholds_m - ocp.gait.footholds_m
    edge = np.abs(ocp.gait.footholds_m) + np.array(cfg.ocp.footholds.box_half_m)
    assert np.all(np.abs(offset) <= np.array(cfg.ocp.footholds.box_half_m) + _relaxation(edge, FOOTHOLD_SCALE_M))
    active = ocp.schedule.active_bounds(chosen)
    assert set(active) == {"durations", "footholds"} and len(active["durations"]) == len(chosen.phases)
    # the motion on the chosen schedule: its phases switch where the schedule says, and the feet are where it put them
    t = np.array([p.start_s + 0.5 * p.duration_s for p in chosen.phases])
    traj = ocp.trajectory(result.x, t)
    np.testing.assert_array_equal(traj.phase, np.arange(len(chosen.phases)))
    np.testing.assert_allclose(traj.footholds, np.stack([p.footholds_end_m for p in chosen.phases]))
    # the chosen schedule as a config: the fixed problem on it has the same numbers
    fixed = chosen_config(cfg, chosen)
    assert not fixed.ocp.timing.free and not fixed.ocp.footholds.free
    np.testing.assert_allclose(build_gait(fixed.gait).footholds_m, chosen.footholds_m)


def test_a_start_on_its_own_schedule_starts_the_free_problem_there(free_optimum):
    """A free optimum as the start of the same problem (`start_gait` = the schedule it chose, as a coarse
    start or the elastic problem's feasible point passes it): the free durations and footholds start at its
    values and the channels at its motion, so the start is that optimum (every row holding as it did). Read on
    the gait's own schedule instead, the same motion is misplaced in time (each phase's motion read at the
    nominal switch times) and breaks the rows by more than 1 (scaled)."""
    cfg, ocp, result = free_optimum
    gait = ocp.gait
    assert result.success
    chosen = ocp.chosen_gait(result.x)
    assert max(abs(a.duration_s - b.duration_s) for a, b in zip(chosen.phases, gait.phases)) > 0.1
    motion = ("the optimum", lambda t: ocp.trajectory(result.x, t))
    again = GaitOcp(ROBOT, gait, cfg, start=motion, start_gait=chosen)
    np.testing.assert_allclose(again.x0, result.x, atol=1e-6)  # IPOPT's bound relaxation, clipped back
    assert again.row_violation(again.x0) <= 1e-6
    misread = GaitOcp(ROBOT, gait, cfg, start=motion)
    assert misread.row_violation(misread.x0) > 1.0


@pytest.mark.parametrize(("ocp", "field", "reason"), [
    ({"trunk": {"mode": "paper"}, "timing": {"free": True}}, "ocp.timing.free", 'needs ocp.trunk.mode = "free"'),
    ({"footholds": {"free": True}, "constraints": {"grip": True}}, "ocp.footholds.free", "not with the grip family"),
    ({"timing": {"free": True}, "route": "fatrop"}, "ocp.route", 'need the "lifted" route'),
    ({"timing": {"free": True, "swing_bounds_s": [2.5, 3.0]}}, "ocp.timing", "not the configured 6 s"),
    ({"timing": {"free": True, "phase_bounds_s": [[0.3, 0.3]]}}, "ocp.timing.phase_bounds_s", "one [lower, upper]"),
    ({"timing": {"free": True, "transfer_bounds_s": [0.0, 1.0]}}, "ocp.timing.transfer_bounds_s", "no time to scale"),
    ({"timing": {"free": True, "cycle": "free", "cycle_bounds_s": [2.0, 3.0], "min_speed_m_s": 0.02}},
     "ocp.timing.cycle_bounds_s", "no cycle between"),
    ({"footholds": {"free": True, "box_half_m": [[0.05, 0.0]] * 3}}, "ocp.footholds.box_half_m", "turn a support line"),
])
def test_a_schedule_that_cannot_be_is_bad_input_naming_the_field(ocp, field, reason):
    with pytest.raises(ConfigError) as err:
        parse_config(_config(**ocp))
    assert err.value.field == field and reason in err.value.reason
