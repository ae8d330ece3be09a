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
