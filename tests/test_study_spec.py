"""Study files: axis expansion (grid and zip), dotted and derived fields, and the errors that stop a study."""

from __future__ import annotations

import math

import pytest

from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import parse_config
from tripod_opt.config.sections import Config
from tripod_opt.study.spec import config_table, expand, parse_path, parse_study, point_config, set_field

BASE = {"output": {"simulate": False}, "ocp": {"nodes_per_phase": 3}}


def study(axes: dict, **keys) -> dict:
    return {"study": {"name": "s", **keys}, "axes": axes, "base": BASE}


def test_config_table_round_trips():
    cfg = parse_config({"gait": {"stride_m": 0.02}, "ocp": {"ipopt": {"max_iter": 7}}})
    assert parse_config(config_table(cfg)) == cfg
    assert config_table(Config())["gait"]["phases"][0] == {"swing_leg": 1, "duration_s": 2.0}


def test_grid_is_the_product_first_axis_slowest(tmp_path):
    spec = parse_study(study({"gait.stride_m": [0.02, 0.03], "stability.zmp_margin_m": [0.0, 0.005, 0.01]}),
                       tmp_path / "s.toml")
    points = expand(spec)
    assert [p.index for p in points] == list(range(6))
    assert [tuple(v for _, v in p.values) for p in points] == [
        (0.02, 0.0), (0.02, 0.005), (0.02, 0.01), (0.03, 0.0), (0.03, 0.005), (0.03, 0.01)]
    cfg = point_config(points[4].table, spec.source)
    assert cfg.gait.stride_m == 0.03 and cfg.stability.zmp_margin_m == 0.005
    assert cfg.ocp.nodes_per_phase == 3 and not cfg.output.simulate  # the base's overrides are kept
    assert cfg.experiment.gaits == ("baseline", "optimal")
    assert points[4].label == "stride_m=0.03, zmp_margin_m=0.005"


def test_zip_pairs_the_values_and_needs_equal_lengths(tmp_path):
    axes = {"gait.stride_m": [0.02, 0.03], "stability.zmp_margin_m": [0.0, 0.01]}
    points = expand(parse_study(study(axes, combine="zip"), tmp_path / "s.toml"))
    assert [tuple(v for _, v in p.values) for p in points] == [(0.02, 0.0), (0.03, 0.01)]
    with pytest.raises(ConfigError) as err:
        parse_study(study({**axes, "ocp.nodes_per_phase": [3, 4, 5]}, combine="zip"), tmp_path / "s.toml")
    assert err.value.field == "axes"


def test_indexed_and_derived_fields():
    table = config_table(Config())
    set_field(table, "gait.footholds_m[2][1]", -0.12)
    set_field(table, "gait.phases[1].duration_s", 4.0)
    set_field(table, "ocp.ipopt.max_iter", 5)  # IPOPT options are a free table: new keys are allowed
    cfg = parse_config(table)
    assert cfg.gait.footholds_m[2] == (0.01, -0.12)
    assert cfg.gait.phases[1].duration_s == 4.0
    assert cfg.ocp.ipopt == {"max_iter": 5}
    before = [p.duration_s for p in cfg.gait.phases]
    set_field(table, "gait.cycle_s", 12.0)
    after = [p.duration_s for p in parse_config(table).gait.phases]
    assert math.isclose(sum(after), 12.0)
    assert all(math.isclose(a / b, 12.0 / sum(before)) for a, b in zip(after, before))  # proportions kept
    assert parse_path("gait.footholds_m[2][1]") == ["gait", "footholds_m", 2, 1]


@pytest.mark.parametrize(("path", "value"), [("gait.no_such_field", 1.0), ("gait.footholds_m[5][0]", 0.0),
                                             ("ocp.weights.tau_sq.x", 1.0), ("gait.cycle_s", -3.0),
                                             ("not a path", 1)])
def test_an_unknown_field_stops_the_study_naming_it(tmp_path, path, value):
    with pytest.raises(ConfigError) as err:
        parse_study(study({path: [value]}), tmp_path / "s.toml")
    assert err.value.field == f"axes.{path}"


def test_a_bad_value_is_the_point_s_problem_not_the_study_s(tmp_path):
    points = expand(parse_study(study({"stability.zmp_margin_m": [0.005, -1.0]}), tmp_path / "s.toml"))
    point_config(points[0].table, "")
    with pytest.raises(ConfigError) as err:
        point_config(points[1].table, "")
    assert err.value.field == "stability.zmp_margin_m"


def test_study_keys_are_checked(tmp_path):
    for bad, field in (({"workers": 3}, "study.workers"), ({"combine": "outer"}, "study.combine"),
                       ({"pareto": [["cycle_s", "nonsense"]]}, "study.pareto"), ({"colour": 1}, "study.colour")):
        with pytest.raises(ConfigError) as err:
            parse_study(study({"gait.stride_m": [0.03]}, **bad), tmp_path / "s.toml")
        assert err.value.field == field
    with pytest.raises(ConfigError) as err:
        parse_study({"study": {}, "axes": {"gait.stride_m": [0.03]}, "base": {"ocp": {"nodes": 3}}},
                    tmp_path / "s.toml")
    assert err.value.field == "base.ocp.nodes"


def test_base_file_is_relative_to_the_study_file(tmp_path):
    (tmp_path / "exp.toml").write_text("[gait]\nstride_m = 0.025\n[ocp]\nnodes_per_phase = 4\n")
    sub = tmp_path / "studies"
    sub.mkdir()
    spec = parse_study({"study": {"base": "../exp.toml"}, "axes": {"ocp.nodes_per_phase": [5]},
                        "base": {"ocp": {"scheme": "linear_acceleration"}}}, sub / "mine.toml")
    assert spec.name == "mine"
    cfg = point_config(expand(spec)[0].table, spec.source)
    assert (cfg.gait.stride_m, cfg.ocp.nodes_per_phase, cfg.ocp.scheme) == (0.025, 5, "linear_acceleration")


def test_sweep_of_a_bad_study_file_exits_2_with_one_line(tmp_path, capsys):
    from tripod_opt import cli

    path = tmp_path / "bad.toml"
    path.write_text('[study]\nname = "bad"\n[axes]\n"gait.strides_m" = [0.02]\n')
    assert cli.main(["sweep", str(path), "--results-dir", str(tmp_path / "results")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "axes.gait.strides_m" in err[0]
    assert not (tmp_path / "results").exists()
