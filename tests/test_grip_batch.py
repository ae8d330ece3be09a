"""The fast least-adhesion routes against the per-sample LPs they replace (analysis/grip.py).

`least_adhesion` solves one sample by four lexicographic HiGHS LPs: the reference. The fast routes
are `least_adhesions` (with the planned shear, two and three stance feet in closed form) and
`least_adhesions_lp` (samples stacked into one sparse LP per stage; free shear). Where the LP has a unique
answer the routes must give it; where it leaves a choice (the split of the pad moments between
the pads, stage 4) every route must return one of its optima. So each test compares, sample by
sample, the optimum of every stage — the least adhesion F*, Σ of the feet's needs, Σ of the pulls,
Σ |m| — and checks that the fast route's wrench satisfies the rows at F* and balances the
gravito-inertial wrench.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.grip import (
    F_N,
    F_T,
    IN_PLANE,
    LEXICOGRAPHIC_TOL,
    M_PAD,
    OUT_OF_PLANE,
    GripSample,
    analyse_grip,
    contact_rows,
    gravito_inertial_wrench,
    least_adhesion,
    least_adhesions,
    least_adhesions_lp,
    wrench_balance_rows,
)
from tripod_opt.config import GaitConfig, GripConfig, PhaseConfig
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait

ROBOT = load_robot()
BRANCH = (-1, 1, 1)
# Each stage keeps the earlier optima only to LEXICOGRAPHIC_TOL (relative), and a stage's optimum moves with
# them by up to the number of feet (Σ tᵢ ≤ n F): two routes may differ by a few times n · LEXICOGRAPHIC_TOL.
STAGE_REL = 100 * LEXICOGRAPHIC_TOL
MODELS = {
    "default pad": GripConfig(),
    "small pad": GripConfig(radius_m=0.005),
    "large pad": GripConfig(radius_m=0.02),
    "rectangle": GripConfig(pad_shape="rectangle", half_sizes_m=(0.012, 0.006)),
    "high friction": GripConfig(friction_mu=3.0),
    "point feet": GripConfig().point_feet(),
}


def _samples(traj):
    wrench = gravito_inertial_wrench(ROBOT, traj)
    lam = analyse_torques(ROBOT, traj).contact_forces
    out = []
    for k in range(traj.t.size):
        legs = np.flatnonzero(traj.stance[k])
        out.append(GripSample(wrench.feet_m[k, legs, :2], lam[k, legs], wrench.force_N[k], wrench.moment_Nm[k]))
    return out


@pytest.fixture(scope="module")
def two_feet():
    """The paper's gait every 0.05 s: two stance feet throughout, all three support lines."""
    gait = build_gait(GaitConfig())
    return _samples(baseline_trajectory(ROBOT, gait, BRANCH, 0.25, dt_s=0.05))


@pytest.fixture(scope="module")
def with_transfers():
    """A schedule with transfer phases (three feet on the wall), every 0.1 s."""
    gait = build_gait(GaitConfig(phases=(PhaseConfig(0, 0.5), PhaseConfig(1, 1.5), PhaseConfig(0, 0.5),
                                         PhaseConfig(2, 1.5), PhaseConfig(0, 0.5), PhaseConfig(3, 1.5))))
    return _samples(baseline_trajectory(ROBOT, gait, BRANCH, 0.25, dt_s=0.1))


def stage_values(dist) -> np.ndarray:
    """The four objectives of `least_adhesion` at a distribution: F*, Σ needs, Σ pulls, Σ |m|."""
    w = dist.wrench
    return np.array([dist.adhesion_N, dist.foot_adhesion_N.sum(), np.maximum(0.0, -w[:, F_N]).sum(),
                     np.abs(w[:, M_PAD]).sum()])


def assert_same_optima(fast, reference, stages: int = 4) -> None:
    for k, (got, ref) in enumerate(zip(fast, reference)):
        if math.isinf(ref.adhesion_N):
            assert math.isinf(got.adhesion_N), k
            assert np.all(np.isnan(got.wrench)), k
            continue
        np.testing.assert_allclose(stage_values(got)[:stages], stage_values(ref)[:stages], rtol=STAGE_REL,
                                   atol=1e-13, err_msg=f"sample {k}")


def assert_admissible(samples, dists, rows, free_shear: bool = False) -> None:
    """At its own F* every foot wrench satisfies the rows, the balance holds and the shear is the planned one."""
    for k, (sample, dist) in enumerate(zip(samples, dists)):
        if math.isinf(dist.adhesion_N):
            continue
        assert rows.slack(dist.wrench, dist.adhesion_N * (1 + STAGE_REL) + 1e-13).min() >= 0, k
        balanced = list(OUT_OF_PLANE + IN_PLANE) if free_shear else list(OUT_OF_PLANE)
        total = wrench_balance_rows(sample.feet_m) @ dist.wrench.ravel()
        total += np.concatenate([sample.force_N, sample.moment_Nm])
        assert np.abs(total[balanced]).max() < 1e-13, k
        if not free_shear:
            np.testing.assert_array_equal(dist.wrench[:, F_T], sample.shear_N)


@pytest.mark.parametrize("model", list(MODELS))
def test_closed_form_of_two_feet_meets_every_stage_of_the_lps(two_feet, model):
    rows = contact_rows(MODELS[model])
    fast = least_adhesions(two_feet, rows)
    reference = [least_adhesion(s, rows) for s in two_feet]
    assert_same_optima(fast, reference)
    assert_admissible(two_feet, fast, rows)
    for got, ref in zip(fast, reference):  # the normal forces are unique once the pulls are least
        if math.isfinite(ref.adhesion_N):
            np.testing.assert_allclose(got.wrench[:, F_N], ref.wrench[:, F_N], rtol=1e-9, atol=1e-12)
    if model == "point feet":
        assert all(math.isinf(d.adhesion_N) for d in fast)  # two point feet: never, as in the hand case
    else:
        assert all(math.isfinite(d.adhesion_N) for d in fast)


def _equal_cops(dist) -> bool:
    load = dist.wrench[:, F_N] + dist.adhesion_N
    cop = dist.wrench[:, M_PAD] / load[:, None]
    return bool(np.allclose(cop[0], cop[1], rtol=1e-9, atol=1e-15))


def test_closed_form_shares_the_pad_moment_by_load_where_the_lp_leaves_it_open(two_feet):
    """Stage 4 does not fix how two pads share m: the per-sample LPs return splits with unequal centres of
    pressure in some samples (same optima, checked above). The closed form takes the split in proportion
    to the pads' loads where stage 2 allows it — on the paper's gait everywhere: equal centres of pressure."""
    rows = contact_rows(GripConfig())
    assert all(_equal_cops(d) for d in least_adhesions(two_feet, rows))
    assert not all(_equal_cops(least_adhesion(s, rows)) for s in two_feet)


@pytest.mark.parametrize("model", ["default pad", "rectangle", "high friction", "point feet"])
def test_closed_form_of_three_feet_meets_every_stage_of_the_lps(with_transfers, model):
    """Transfer phases: stage 1 a vertex of planes over the pad moment, its minimisers often a segment
    (an axis-aligned pad facet is flat along it), stages 2–4 along that segment."""
    rows = contact_rows(MODELS[model])
    three = [s for s in with_transfers if len(s.feet_m) == 3]
    assert len(three) >= 10
    fast = least_adhesions(three, rows)
    reference = [least_adhesion(s, rows) for s in three]
    assert_same_optima(fast, reference)
    assert_admissible(three, fast, rows)
    assert all(math.isfinite(d.adhesion_N) for d in fast)  # three feet not in a line hold even as points
    for got, ref in zip(fast, reference):  # the normal forces: fixed by the stages here too
        np.testing.assert_allclose(got.wrench[:, F_N], ref.wrench[:, F_N], rtol=1e-8, atol=1e-11)


@pytest.mark.parametrize("model", ["default pad", "point feet"])
def test_stacked_lp_meets_every_stage_on_three_feet(with_transfers, model):
    rows = contact_rows(MODELS[model])
    three = [s for s in with_transfers if len(s.feet_m) == 3]
    stacked = least_adhesions_lp(three, rows)
    assert_same_optima(stacked, [least_adhesion(s, rows) for s in three])
    assert_admissible(three, stacked, rows)


@pytest.mark.parametrize("model", ["default pad", "point feet"])
def test_stacked_lp_with_free_shear(with_transfers, model):
    """Shear free (the in-plane balance as rows): F* of every sample as the per-sample LP, never more than
    with the planned shear; a sample the planned shear cannot hold may hold with another split."""
    rows = contact_rows(MODELS[model])
    free = least_adhesions(with_transfers, rows, free_shear=True, stages=1)
    assert_same_optima(free, [least_adhesion(s, rows, free_shear=True, stages=1) for s in with_transfers], stages=1)
    assert_admissible(with_transfers, free, rows, free_shear=True)
    planned = least_adhesions(with_transfers, rows, stages=1)
    for got, fixed in zip(free, planned):
        assert got.adhesion_N <= fixed.adhesion_N * (1 + STAGE_REL) + 1e-13


def test_stacked_lp_and_closed_form_agree_on_two_feet(two_feet):
    rows = contact_rows(GripConfig(radius_m=0.015, friction_mu=0.4))
    assert_same_optima(least_adhesions_lp(two_feet, rows), least_adhesions(two_feet, rows))


def test_fewer_stages_keep_the_least_adhesion(two_feet):
    rows = contact_rows(GripConfig())
    full = least_adhesions(two_feet, rows)
    for stages in (1, 2, 3):
        part = least_adhesions(two_feet, rows, stages=stages)
        np.testing.assert_allclose([d.adhesion_N for d in part], [d.adhesion_N for d in full], rtol=1e-15)
        assert_admissible(two_feet, part, rows)


def test_analyse_grip_equals_the_per_sample_route(two_feet):
    """analyse_grip (fast) on the baseline against least_adhesion sample by sample, point feet included."""
    cfg = GripConfig()
    gait = build_gait(GaitConfig())
    traj = baseline_trajectory(ROBOT, gait, BRANCH, 0.25, dt_s=0.05)
    grip = analyse_grip(ROBOT, traj, analyse_torques(ROBOT, traj).contact_forces, cfg)
    rows, point = contact_rows(cfg), contact_rows(cfg.point_feet())
    reference = np.array([least_adhesion(s, rows).adhesion_N for s in two_feet])
    np.testing.assert_allclose(grip.least_adhesion_N, reference, rtol=STAGE_REL)
    np.testing.assert_array_equal(grip.point_feet_adhesion_N, [least_adhesion(s, point).adhesion_N for s in two_feet])
    pulls = np.array([-least_adhesion(s, rows).wrench[:, F_N] for s in two_feet])
    np.testing.assert_allclose(grip.pull_N[traj.stance].reshape(-1, 2), pulls, rtol=1e-9, atol=1e-12)
