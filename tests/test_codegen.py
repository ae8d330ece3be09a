"""Compiled CasADi functions (ocp/codegen.py): the same numbers as CasADi's virtual machine, built once."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from problems import config
from tripod_opt.ocp import codegen


def _functions() -> list[ca.Function]:
    z, c = ca.SX.sym("z", 4), ca.SX.sym("c", 2)
    u = ca.vertcat(ca.sin(z[0]) * z[1] ** 2 + ca.atan2(z[2], z[3]), ca.sqrt(1 + z[0] ** 2) * ca.cos(z[3]))
    return [ca.Function("probe_u", [z], [u]),
            ca.Function("probe_curv", [z, c], [ca.densify(ca.hessian(ca.dot(c, u), z)[0])])]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TRIPOD_OPT_CACHE", str(tmp_path))
    monkeypatch.setenv("TRIPOD_OPT_CODEGEN", "1")
    if not codegen.enabled():
        pytest.skip("no C compiler on this machine: codegen falls back to CasADi's virtual machine")
    return tmp_path


def test_compiled_functions_equal_the_virtual_machine(cache):
    originals = _functions()
    built = codegen.compiled(originals)
    rng = np.random.default_rng(3)
    for _ in range(5):
        z, c = rng.normal(size=4), rng.normal(size=2)
        for fn, ext in zip(originals, built):
            args = [z] if fn.n_in() == 1 else [z, c]
            np.testing.assert_allclose(np.array(ext(*args)), np.array(fn(*args)), rtol=1e-13, atol=1e-14)
    assert len(list(cache.glob("*.so"))) == 1


def test_the_library_is_built_once_and_reused(cache):
    codegen.compiled(_functions())
    (library,) = cache.glob("*.so")
    stamp = library.stat().st_mtime_ns
    codegen.compiled(_functions())
    assert [p.stat().st_mtime_ns for p in cache.glob("*.so")] == [stamp]


def test_switched_off_it_returns_the_functions_themselves(cache, monkeypatch):
    monkeypatch.setenv("TRIPOD_OPT_CODEGEN", "0")
    originals = _functions()
    assert codegen.compiled(originals) is originals
    assert not list(cache.glob("*.so"))


def test_a_failing_compiler_warns_and_falls_back(cache, monkeypatch):
    monkeypatch.setenv("CC", "false")
    originals = _functions()
    with pytest.warns(RuntimeWarning, match="compiling with"):
        assert codegen.compiled(originals) is originals
    assert not list(cache.glob("*.so")) and not list(cache.glob(".*"))  # nothing half-written


def test_the_lifted_hessian_is_the_same_compiled_or_not(cache, monkeypatch):
    from tripod_opt.model.robot import load_robot
    from tripod_opt.motion.gait import build_gait
    from tripod_opt.ocp.problem import GaitOcp

    robot, cfg = load_robot(), config(nodes=2, trunk="free", margin=0.004)
    values = []
    for flag in ("1", "0"):
        monkeypatch.setenv("TRIPOD_OPT_CODEGEN", flag)
        ocp = GaitOcp(robot, build_gait(cfg.gait), cfg)
        rng = np.random.default_rng(5)
        x = ocp.x0 * (1 + 0.01 * rng.normal(size=ocp.x0.size))
        lam = rng.normal(size=ocp.nlp.n_g)
        values.append((ocp.nlp.hessian(x, ocp.p0, 1.0, lam), ocp.nlp.jacobian(x, ocp.p0), ocp.nlp.g(x, ocp.p0)))
    for compiled_value, vm_value in zip(*values):
        scale = np.abs(vm_value).max()
        assert np.abs(compiled_value - vm_value).max() <= 1e-12 * scale


def test_the_compiled_stance_ik_is_finite_and_equal_off_the_annulus(cache):
    """The stance IK's guard (an if_else) compiled to C: the same numbers as the virtual machine on both sides
    of its switch, finite beyond the annulus (before the guard: NaN from √(1 − cos²θ3) in both)."""
    from problems import ROBOT
    from tripod_opt.model.kinematics import KNEE_GUARD, hip_position, ik_core, rates_core, reach_bounds_m

    leg = ROBOT.legs[2]
    x = ca.SX.sym("x", 11)
    pose, pose_d, pose_dd = (tuple(ca.vertsplit(x[k:k + 3])) for k in (0, 3, 6))
    q2, q3 = ik_core(leg, pose, (x[9], x[10]), 1)
    out = ca.vertcat(q2, q3, *rates_core(leg, pose, pose_d, pose_dd, q2, q3))
    originals = [ca.Function("stance_ik", [x], [out]),
                 ca.Function("stance_ik_jac", [x], [ca.densify(ca.jacobian(out, x))]),
                 ca.Function("stance_ik_curv", [x], [ca.densify(ca.hessian(ca.sum1(out), x)[0])])]
    built = codegen.compiled(originals)
    inner, outer = reach_bounds_m(leg)
    l1l2 = leg.thigh_m * leg.shank_m
    switch = np.sqrt(outer**2 - 2 * l1l2 * 2 * KNEE_GUARD)  # where the guard starts at the outer rim
    pose0 = np.array([0.005, -0.01, 0.2])
    for radius in (0.5 * (inner + outer), switch * (1 - 1e-9), switch * (1 + 1e-9), outer * 1.01, 0.15, 0.5 * inner):
        foot = hip_position(leg, pose0) + radius * np.array([0.8, -0.6])
        args = np.concatenate([pose0, [0.01, 0.02, -0.3], [0.1, -0.2, 0.5], foot])
        for fn, ext in zip(originals, built):
            ours, theirs = np.array(ext(args)), np.array(fn(args))
            assert np.all(np.isfinite(ours))
            np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12 * np.abs(theirs).max())
