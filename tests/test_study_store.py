"""Config hashes (what makes a point the same point) and the store of finished points."""

from __future__ import annotations

import copy

import numpy as np

from tripod_opt.config.sections import Config
from tripod_opt.model.robot import DEFAULT_URDF
from tripod_opt.study.spec import config_table, set_field
from tripod_opt.study.store import PointStore, config_hash
from tripod_opt.study.warm import WarmStart


def test_hash_ignores_the_name_and_sees_every_field():
    table = config_table(Config())
    key = config_hash(table)
    renamed = copy.deepcopy(table)
    renamed["experiment"]["name"] = "another"
    assert config_hash(renamed) == key
    for path, value in (("gait.stride_m", 0.0301), ("ocp.ipopt.max_iter", 10), ("gait.footholds_m[0][1]", 0.051),
                        ("robot.knee_branch", [1, 1, 1]), ("output.dt_s", 0.005)):
        changed = copy.deepcopy(table)
        set_field(changed, path, value)
        assert config_hash(changed) != key, path


def test_hash_follows_the_urdf_content_not_its_path(tmp_path):
    text = DEFAULT_URDF.read_text()
    a, b = tmp_path / "a.urdf", tmp_path / "b.urdf"
    a.write_text(text)
    b.write_text(text)
    table = config_table(Config())
    ta, tb = copy.deepcopy(table), copy.deepcopy(table)
    ta["robot"]["urdf"], tb["robot"]["urdf"] = str(a), str(b)
    assert config_hash(ta) == config_hash(tb)
    b.write_text(text.replace('mass value="0.075"', 'mass value="0.080"'))
    assert text != b.read_text()
    assert config_hash(ta) != config_hash(tb)


def _warm(k: int = 7) -> WarmStart:
    rng = np.random.default_rng(k)
    return WarmStart(np.asarray(k), rng.normal(size=5), rng.normal(size=5), rng.normal(size=3), np.array([1.0, 2.0]),
                     np.array([1, 0]), np.linspace(0, 3, 4), *(rng.normal(size=(4, 9)) for _ in range(3)))


def test_store_round_trip_and_nothing_half_written(tmp_path):
    store = PointStore(tmp_path / "points")
    assert store.load("abc") is None and store.load_warm("abc") is None
    record = {"point": 3, "status": "solved", "margin": float("-inf"), "values": {"gait.stride_m": 0.03}}
    warm = _warm()
    store.save("abc", record, warm)
    loaded = store.load("abc")
    assert loaded == {**record, "margin": None}  # JSON has no infinity: null, as in summary.json
    back = store.load_warm("abc")
    for name, value in warm.arrays().items():
        np.testing.assert_array_equal(getattr(back, name), value)
    assert sorted(p.name for p in (tmp_path / "points").iterdir()) == ["abc.json", "abc.npz"]  # no temporaries
    store.save("abc", {**record, "status": "unsolved"}, None)  # a re-run without a solution drops the old one
    assert store.load_warm("abc") is None and store.load("abc")["status"] == "unsolved"
    store.forget("abc")
    assert store.load("abc") is None
