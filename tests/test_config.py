"""Experiment configuration: paper defaults, and every bad input named by its dotted field."""

from __future__ import annotations

import dataclasses
import typing

import pytest

from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import load_config, parse_config
from tripod_opt.config.rules import BOUNDS, CHOICES, SECTIONS, Bound
from tripod_opt.config.sections import Config, PhaseConfig

PAPER_PHASES = [{"swing_leg": 1, "duration_s": 2.0}, {"swing_leg": 2, "duration_s": 2.0},
                {"swing_leg": 3, "duration_s": 2.0}]


def _error(table: dict) -> ConfigError:
    with pytest.raises(ConfigError) as err:
        parse_config(table)
    assert str(err.value).startswith(f"{err.value.field}: ")
    return err.value


def test_defaults_are_the_paper_values():
    cfg = parse_config({})
    assert cfg == Config()
    g = cfg.gait
    assert g.stride_m == 0.03
    assert g.trunk_start_m == (0.0, 0.0)
    assert g.footholds_m == ((0.09, 0.05), (-0.09, 0.05), (0.01, -0.11))
    assert g.phases == (PhaseConfig(1, 2.0), PhaseConfig(2, 2.0), PhaseConfig(3, 2.0))
    assert g.cycle_s == 6.0
    assert cfg.baseline.blend_fraction == 0.25
    assert cfg.output.dt_s == 0.01
    assert cfg.robot.urdf == "" and cfg.urdf_path() is None
    assert cfg.robot.knee_branch == (-1, 1, 1)
    assert cfg.ocp.weights.acc_reg == 1e-6  # docs/model.md numerical notes


@pytest.mark.parametrize("table,field", [
    ({"bogus": 1}, "bogus"),
    ({"gait": {"stridem": 0.03}}, "gait.stridem"),
    ({"ocp": {"trunk": {"colour": "red"}}}, "ocp.trunk.colour"),
    ({"gait": {"phases": [{"swing_leg": 1, "duration_s": 2.0, "extra": 1}]}}, "gait.phases[0].extra"),
])
def test_unknown_key(table, field):
    err = _error(table)
    assert err.field == field
    assert "unknown key" in err.reason


@pytest.mark.parametrize("table,field", [
    ({"gait": {"stride_m": "0.03"}}, "gait.stride_m"),
    ({"gait": {"stride_m": True}}, "gait.stride_m"),
    ({"gait": {"phases": [{"swing_leg": 1.0, "duration_s": 2.0}]}}, "gait.phases[0].swing_leg"),
    ({"gait": {"footholds_m": [[0.09, 0.05], [-0.09, "x"], [0.01, -0.11]]}}, "gait.footholds_m[1][1]"),
    ({"gait": {"footholds_m": 3}}, "gait.footholds_m"),
    ({"output": {"animation": 1}}, "output.animation"),
    ({"output": {"figures": "no"}}, "output.figures"),
    ({"baseline": 0.25}, "baseline"),
    ({"experiment": {"name": 7}}, "experiment.name"),
])
def test_wrong_type(table, field):
    assert _error(table).field == field


@pytest.mark.parametrize("duration", [0.0, -1.0])
def test_non_positive_swing_duration(duration):
    phases = [dict(p) for p in PAPER_PHASES]
    phases[1]["duration_s"] = duration
    err = _error({"gait": {"phases": phases}})
    assert err.field == "gait.phases[1].duration_s"
    assert "> 0" in err.reason


def test_negative_transfer_duration():
    phases = [PAPER_PHASES[0], {"swing_leg": 0, "duration_s": -0.5}, *PAPER_PHASES[1:]]
    err = _error({"gait": {"phases": phases}})
    assert err.field == "gait.phases[1].duration_s"
    # a zero-length transfer phase is allowed
    ok = parse_config({"gait": {"phases": [PAPER_PHASES[0], {"swing_leg": 0, "duration_s": 0.0}, *PAPER_PHASES[1:]]}})
    assert ok.gait.phases[1] == PhaseConfig(0, 0.0)


@pytest.mark.parametrize("legs", [[1, 1, 3], [1, 2], [1, 2, 3, 1], [3, 2, 2]])
def test_each_leg_must_swing_once(legs):
    err = _error({"gait": {"phases": [{"swing_leg": leg, "duration_s": 2.0} for leg in legs]}})
    assert err.field == "gait.phases"
    assert "exactly once" in err.reason


def test_other_ranges():
    assert _error({"gait": {"phases": [{"swing_leg": 4, "duration_s": 2.0}]}}).field == "gait.phases[0].swing_leg"
    assert _error({"gait": {"stride_m": 0.0}}).field == "gait.stride_m"
    assert _error({"baseline": {"blend_fraction": 0.6}}).field == "baseline.blend_fraction"
    assert _error({"output": {"dt_s": 0.0}}).field == "output.dt_s"
    assert _error({"robot": {"knee_branch": [1, 0, 1]}}).field == "robot.knee_branch[1]"
    assert _error({"gait": {"footholds_m": [[0.09, 0.05], [-0.09, 0.05]]}}).field == "gait.footholds_m"


def test_any_order_of_legs_is_accepted():
    cfg = parse_config({"gait": {"phases": [{"swing_leg": 3, "duration_s": 1.0}, {"swing_leg": 0, "duration_s": 0.5},
                                            {"swing_leg": 1, "duration_s": 1.5}, {"swing_leg": 2, "duration_s": 2.0}]}})
    assert [p.swing_leg for p in cfg.gait.phases] == [3, 0, 1, 2]
    assert cfg.gait.cycle_s == 5.0


def test_load_config_from_toml(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(
        """
[experiment]
name = "short_steps"

[robot]
urdf = "robots/other.urdf"

[gait]
stride_m = 0.02
footholds_m = [[0.08, 0.04], [-0.08, 0.04], [0.0, -0.1]]

[[gait.phases]]
swing_leg = 1
duration_s = 1.5

[[gait.phases]]
swing_leg = 0
duration_s = 0.25

[[gait.phases]]
swing_leg = 2
duration_s = 1.5

[[gait.phases]]
swing_leg = 3
duration_s = 1.5
"""
    )
    cfg = load_config(path)
    assert cfg.source == str(path)
    assert cfg.experiment.name == "short_steps"
    assert cfg.gait.stride_m == 0.02
    assert cfg.gait.footholds_m == ((0.08, 0.04), (-0.08, 0.04), (0.0, -0.1))
    assert cfg.gait.phases == (PhaseConfig(1, 1.5), PhaseConfig(0, 0.25), PhaseConfig(2, 1.5), PhaseConfig(3, 1.5))
    assert cfg.gait.cycle_s == pytest.approx(4.75)
    assert cfg.urdf_path() == tmp_path / "robots" / "other.urdf"  # relative to the config file
    assert cfg.baseline.blend_fraction == 0.25  # untouched sections keep the paper defaults


def test_load_config_errors_name_the_file_or_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[gait\nstride_m = 1\n")
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    assert err.value.field == str(bad) and "TOML" in err.value.reason
    with pytest.raises(ConfigError) as err:
        load_config(tmp_path / "missing.toml")
    assert err.value.field == str(tmp_path / "missing.toml")
    typo = tmp_path / "typo.toml"
    typo.write_text("[gait]\nstride = 0.03\n")
    with pytest.raises(ConfigError) as err:
        load_config(typo)
    assert err.value.field == "gait.stride"


# --- issue 10: every bad input is one line naming the field -----------------------------------------------


def test_a_phase_without_its_duration_names_the_key():
    err = _error({"gait": {"phases": [{"swing_leg": 1}, *PAPER_PHASES[1:]]}})
    assert err.field == "gait.phases[0].duration_s" and "missing" in err.reason


@pytest.mark.parametrize("gaits", [[], ["baseline", "baseline"]])
def test_gaits_must_list_each_gait_at_most_once_and_at_least_one(gaits):
    assert _error({"experiment": {"gaits": gaits}}).field == "experiment.gaits"


@pytest.mark.parametrize("name", ["", " ", ".", "..", "a/b", "../up", "a\\b", ".hidden", "x" * 201])
def test_experiment_name_must_be_a_plain_folder_name(name):
    assert _error({"experiment": {"name": name}}).field == "experiment.name"


@pytest.mark.parametrize(("options", "words"), [
    ({"max_iterr": 5}, ["not an IPOPT option", "max_iter?"]),
    ({"max_iter": "5"}, ["an integer"]),
    ({"tol": -1.0}, ["-1", "0 < tol"]),
    ({"mu_strategy": "bogus"}, ["'bogus'", "monotone, adaptive"]),
    ({"sb": True}, ["a string"]),
    ({"output_file": 3}, ["a string"]),
])
def test_ipopt_options_are_checked_against_ipopt_before_any_solve(options, words):
    err = _error({"ocp": {"ipopt": {"print_level": 0, **options}}})
    assert err.field == f"ocp.ipopt.{next(iter(options))}"
    for word in words:
        assert word in err.reason, err.reason


def test_valid_ipopt_options_pass(tmp_path):
    log = tmp_path / "never_written.log"
    cfg = parse_config({"ocp": {"ipopt": {"max_iter": 5, "print_level": 3, "mu_strategy": "monotone",
                                          "hessian_approximation": "limited-memory", "output_file": str(log)}}})
    assert cfg.ocp.ipopt["max_iter"] == 5
    assert not log.exists()  # the check opens no file an option names


def test_the_grid_has_an_upper_bound_with_its_reason():
    err = _error({"ocp": {"nodes_per_phase": 2000}})
    assert err.field == "ocp.nodes_per_phase" and "<= 200" in err.reason and "MB" in err.reason
    assert parse_config({"ocp": {"nodes_per_phase": 200}}).ocp.nodes_per_phase == 200
    assert _error({"ocp": {"points_per_interval": 1000}}).field == "ocp.points_per_interval"
    err = _error({"ocp": {"nodes_per_phase": 200, "points_per_interval": 16}})  # each within its own bound
    assert err.field == "ocp.nodes_per_phase" and "9600 constraint points" in err.reason


def test_huge_numbers_print_in_short_form():
    err = _error({"stability": {"zmp_margin_m": -1e300}})
    assert "-1e+300" in err.reason and len(str(err)) < 80


def test_a_short_swing_is_blamed_on_its_duration():
    phases = [dict(p) for p in PAPER_PHASES]
    phases[2]["duration_s"] = 0.02
    err = _error({"gait": {"phases": phases}})
    assert err.field == "gait.phases[2].duration_s" and "output.dt_s = 0.01 s" in err.reason


def _outside(bound: Bound, kind: type) -> list:
    """Values just outside `bound` of the field's type."""
    step = 1 if kind is int else 1e-9
    out = []
    if bound.low is not None:
        out.append(bound.low if bound.low_open else bound.low - step)
    if bound.high is not None:
        out.append(bound.high if bound.high_open else bound.high + step)
    return [kind(v) if kind is int else float(v) for v in out]


def _cases_of_the_tables():
    for cls, section in SECTIONS.items():
        hints = typing.get_type_hints(cls)
        for name, bound in BOUNDS.get(cls, {}).items():
            kind = hints[name]
            for value in _outside(bound, int if kind is int else float):
                default = getattr(cls(), name)
                if "tuple[tuple" in str(kind).replace("typing.Tuple", "tuple"):  # per phase or foot: 3 pairs
                    yield section, name, [[value, value]] * 3
                else:
                    yield section, name, [value] * len(default) if isinstance(default, tuple) else value


@pytest.mark.parametrize(("section", "name", "value"), list(_cases_of_the_tables()))
def test_the_bounds_table_is_what_validation_enforces(section, name, value):
    table: dict = {}
    node = table
    for part in section.split("."):
        node = node.setdefault(part, {})
    node[name] = value
    assert _error(table).field == f"{section}.{name}"


def test_every_choice_of_the_tables_is_accepted_and_others_are_not():
    for cls, section in SECTIONS.items():
        for name, words in CHOICES.get(cls, {}).items():
            many = isinstance(getattr(cls(), name), tuple)
            for word in words:
                table: dict = {}
                node = table
                for part in section.split("."):
                    node = node.setdefault(part, {})
                node[name] = [word] if many else word
                try:
                    parse_config(table)
                except ConfigError as exc:  # another rule may need more keys, never this one
                    assert exc.field.split("[")[0] != f"{section}.{name}", exc
                node[name] = ["bogus"] if many else "bogus"
                assert _error(table).field.split("[")[0] == f"{section}.{name}"


def test_the_configuration_reference_is_rendered_from_the_dataclasses():
    """docs/configuration.md is `configdoc.render()`; after changing config.py, regenerate it with
    `python -m tripod_opt.configdoc docs/configuration.md`."""
    from pathlib import Path

    from tripod_opt import configdoc

    committed = Path(__file__).resolve().parents[1] / "docs" / "configuration.md"
    assert committed.read_text() == configdoc.render()
    text = committed.read_text()
    for cls, section in SECTIONS.items():  # every key of every table is in it, with its default
        for f in dataclasses.fields(cls):
            if not dataclasses.is_dataclass(typing.get_type_hints(cls)[f.name]):
                assert f"| `{f.name}` | " in text.split(f"## `[{section}]`")[1], (section, f.name)
    assert "## `[[gait.phases]]`" in text and "| `duration_s` | required |" in text


@dataclasses.dataclass(frozen=True)
class _HalfDocumented:
    length_m: float = 1.0
    """Documented."""
    colour: str = "red"


def test_a_field_without_a_docstring_cannot_reach_the_reference():
    from tripod_opt import configdoc

    with pytest.raises(ValueError, match="colour"):
        configdoc.field_docs(_HalfDocumented)


def test_a_coarse_start_needs_a_coarser_grid():
    err = _error({"ocp": {"nodes_per_phase": 10, "start": "coarse", "coarse_nodes_per_phase": 10}})
    assert err.field == "ocp.coarse_nodes_per_phase" and "fewer than ocp.nodes_per_phase (10)" in err.reason
    cfg = parse_config({"ocp": {"nodes_per_phase": 20, "start": "coarse"}})
    assert (cfg.ocp.start, cfg.ocp.coarse_nodes_per_phase) == ("coarse", 10)
    # with the baseline start the coarse grid is unused, so it is not checked against the grid
    assert parse_config({"ocp": {"nodes_per_phase": 5}}).ocp.coarse_nodes_per_phase == 10
