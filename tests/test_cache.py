"""The per-process store of built problems (ocp/cache.py): reused exactly when only NLP parameters change."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from problems import ROBOT, config
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp import cache


@pytest.fixture(autouse=True)
def empty_store():
    cache.clear()
    yield
    cache.clear()


def test_a_new_margin_or_weight_reuses_the_nlp_and_its_solvers():
    cfg = config(nodes=2, margin=0.004)
    gait = build_gait(cfg.gait)
    first, reused_first = cache.problem_for(ROBOT, gait, cfg)
    other = dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, weights=dataclasses.replace(
        cfg.ocp.weights, tau_sq=2.0)), stability=dataclasses.replace(cfg.stability, zmp_margin_m=0.006))
    second, reused_second = cache.problem_for(ROBOT, gait, other)
    assert (reused_first, reused_second) == (False, True)
    assert second.nlp is first.nlp and second._solvers is first._solvers
    assert not np.array_equal(second.p0, first.p0)  # the new margin and weight are the parameters' values
    assert second.cfg is other


def test_another_grid_builds_another_problem():
    cfg = config(nodes=2)
    gait = build_gait(cfg.gait)
    first, _ = cache.problem_for(ROBOT, gait, cfg)
    finer = config(nodes=3)
    second, reused = cache.problem_for(ROBOT, gait, finer)
    assert not reused and second.nlp is not first.nlp and second.x.numel() > first.x.numel()


def test_the_oldest_shape_is_forgotten(monkeypatch):
    monkeypatch.setattr(cache, "KEEP", 1)
    a, b = config(nodes=2), config(nodes=2, constraints={"reach": False})
    gait = build_gait(a.gait)
    cache.problem_for(ROBOT, gait, a)
    cache.problem_for(ROBOT, gait, b)
    _, reused = cache.problem_for(ROBOT, gait, a)
    assert not reused
