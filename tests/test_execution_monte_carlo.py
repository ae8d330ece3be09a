"""The Monte Carlo: samples from the seed alone, the same whatever the chunks and the workers."""

import dataclasses

import numpy as np
import pytest

from execution_cases import grid_of, short_case
from tripod_opt.checks.simulate import Evaluator
from tripod_opt.config.execution_sections import RobustnessConfig
from tripod_opt.execution.errors import draw_errors, perturbed_robot
from tripod_opt.execution.monte_carlo import NOMINAL, ExecutionJob, chunks, run_jobs
from tripod_opt.execution.rollout import RobotsEvaluator
from tripod_opt.execution.stage import actuation_of

ERRORS = RobustnessConfig(samples=4, seed=7)


def test_a_sample_depends_on_the_seed_and_its_index_only():
    a, b = draw_errors(ERRORS, 3, 50), draw_errors(dataclasses.replace(ERRORS, samples=400), 3, 80)
    assert np.array_equal(a.mass_scale, b.mass_scale) and a.delay_s == b.delay_s
    assert np.array_equal(a.noise_rad, b.noise_rad[:50])  # more command periods extend the same noise
    c = draw_errors(dataclasses.replace(ERRORS, seed=8), 3, 50)
    assert not np.array_equal(a.mass_scale, c.mass_scale)
    assert np.all(np.abs(a.mass_scale - 1) <= ERRORS.mass_pct / 100) and 0 <= a.delay_s <= ERRORS.command_delay_s


def test_a_perturbed_robot_has_the_sample_s_masses_and_links():
    _, _, robot, _, _, _ = short_case()
    errors = draw_errors(ERRORS, 0, 1)
    sample = perturbed_robot(robot, errors)
    for leg, (base, moved) in enumerate(zip(robot.legs, sample.legs)):
        assert moved.thigh_m == pytest.approx(base.thigh_m + errors.link_delta_m[leg, 0], abs=1e-15)
        assert moved.shank_m == pytest.approx(base.shank_m + errors.link_delta_m[leg, 1], abs=1e-15)
        assert moved.shank_mass_kg == pytest.approx(base.shank_mass_kg * errors.mass_scale[2 + 2 * leg])
    assert sample.trunk_mass_kg == pytest.approx(robot.trunk_mass_kg * errors.mass_scale[0])
    assert robot.model.inertias[1].mass == pytest.approx(robot.trunk_mass_kg)  # the original is untouched


def test_a_batch_of_different_robots_in_one_library_call_equals_each_robot_alone():
    _, _, robot, _, _, plan = short_case()
    robots = [perturbed_robot(robot, draw_errors(ERRORS, k, 1)) for k in range(3)]
    rng = np.random.default_rng(0)
    q = np.tile(plan.q[0], (3, 1)) + rng.normal(0, 0.01, (3, 9))
    v, tau = rng.normal(0, 0.1, (3, 9)), rng.normal(0, 0.02, (3, 6))
    stance, targets = np.array([[0.0, 1.0, 1.0]] * 3), np.tile(plan.gait.footholds_m, (3, 1, 1))
    acc, forces = RobotsEvaluator(robots)(q, v, tau, stance, targets)
    for s, r in enumerate(robots):  # the Python route of checks.simulate, robot by robot
        evaluate = Evaluator(r, 50.0, 1.0)
        evaluate.batch = None
        a, f = evaluate(q[s:s + 1], v[s:s + 1], tau[s:s + 1], stance[s:s + 1], targets[s:s + 1])
        assert a[0] == pytest.approx(acc[s], rel=1e-9, abs=1e-9)
        assert f[0] == pytest.approx(forces[s], rel=1e-9, abs=1e-12)


@pytest.fixture(scope="module")
def jobs():
    cfg, _, robot, _, _, plan = short_case()
    grid = grid_of(cfg, plan)

    def job(samples):
        return ExecutionJob(plan, grid, actuation_of(cfg, robot, plan, grid), str(robot.urdf_path),
                            cfg.execution.armature_kgm2, ERRORS, cfg.grip, 5, cfg.execution.max_saturation_s,
                            samples)
    return job


def test_the_records_do_not_depend_on_the_chunks_or_the_workers(jobs):
    """Samples 0–3 as one batch in this process, and as two chunks on a Dask cluster (in-process, threads): the
    same records to the bit."""
    from distributed import LocalCluster

    alone = run_jobs([jobs((0, 1, 2, 3))], workers=1)[0].records
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster:
        split = run_jobs([jobs((2, 3)), jobs((0, 1))], workers=2, scheduler=cluster.scheduler_address)
    assert [r["sample"] for r in alone] == [0, 1, 2, 3]
    assert split[1].records + split[0].records == alone
    assert len({r["min_zmp_margin_m"] for r in alone}) == 4  # the samples differ


def test_chunks_cover_every_sample_once_the_nominal_in_the_first():
    assert chunks(7, 2) == [(NOMINAL, 0, 1, 2, 3), (4, 5, 6)]
    assert chunks(0, 2) == [(NOMINAL,)]
    assert sum(chunks(260, 2), ()) == (NOMINAL, *range(260)) and max(len(c) for c in chunks(260, 2)) == 51
