"""The study file: a base experiment config, axes over its fields, and how to run and draw them.

```toml
[study]
name = "cycle_time"                        # results/<name>/
base = "../experiments/optimal_gait.toml"  # optional: an experiment file, relative to this file
combine = "grid"                           # "grid": every combination of the axes; "zip": the i-th values together
warm_start = true                          # start each point from its nearest solved neighbour
workers = 2                                # Dask LocalCluster workers (when no scheduler is given)
scheduler = ""                             # a Dask scheduler address: run on that cluster instead
pareto = [["cycle_s", "tau_sq_integral_N2m2s"]]   # fronts of two table columns ("max:" maximises)
beside = ["cycle_time"]                    # other studies (their names) whose fronts the Pareto figures draw too
metrics = ["tau_sq_ratio", "max_peak_abs_tau_Nm"] # drawn against each axis (default: `table.DEFAULT_METRICS`)

[axes]                                     # dotted config field = list of values, in this order
"gait.cycle_s" = [3.0, 6.0, 12.0]

[base]                                     # optional: overrides of the base experiment, any of its keys
output = { simulate = false }
```

An axis is any dotted field of the experiment config, with indices for arrays (`gait.footholds_m[2][1]`,
`gait.phases[1].duration_s`), plus the derived field `gait.cycle_s`, which scales every phase's duration so
the cycle takes that long. Each point's config is the base config (every field, defaults included) with the
axis values set, then validated as an experiment file is: a bad value makes that point a bad-input point,
not the study; an unknown field stops the study before anything runs (`ConfigError` naming `axes.<field>`).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import parse_config
from tripod_opt.config.sections import Config
from tripod_opt.study.table import DEFAULT_METRICS, metric_name

DERIVED_FIELDS = ("gait.cycle_s",)
COMBINE = ("grid", "zip")
MAX_LOCAL_WORKERS = 2  # the machine is shared: never more local Dask workers than this
_PART = re.compile(r"([A-Za-z_]\w*)((?:\[\d+\])*)")

Key = str | int


@dataclass(frozen=True)
class Axis:
    field: str  # dotted config field
    values: tuple[Any, ...]

    @property
    def short(self) -> str:
        """The field's last name, for labels and column headers of figures."""
        return self.field.rsplit(".", 1)[-1]

    @property
    def numeric(self) -> bool:
        """All values are numbers (not bools): the axis can be drawn as a line and measured as a distance."""
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.values)


@dataclass(frozen=True)
class StudySpec:
    name: str
    source: str  # path of the study file
    base: dict = field(compare=False)  # the full experiment table of the base config (every field)
    axes: tuple[Axis, ...]
    combine: str = "grid"
    warm_start: bool = True
    workers: int = MAX_LOCAL_WORKERS
    scheduler: str = ""
    pareto: tuple[tuple[str, str], ...] = ()
    metrics: tuple[str, ...] = DEFAULT_METRICS
    beside: tuple[str, ...] = ()  # other studies' names: their fronts are drawn beside this one's (same results root)


@dataclass(frozen=True)
class Point:
    index: int
    values: tuple[tuple[str, Any], ...]  # (axis field, value), in the axes' order
    table: dict = field(compare=False)  # the point's full experiment table

    @property
    def label(self) -> str:
        return ", ".join(f"{name.rsplit('.', 1)[-1]}={format_value(v)}" for name, v in self.values)


def format_value(value: Any) -> str:
    """Compact text of an axis value: 6, 0.005, [1,-1,-1]."""
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(format_value(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


# --- config ↔ table ------------------------------------------------------------------------------


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value) if f.name != "source"}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def config_table(cfg: Config) -> dict:
    """Every field of `cfg` as a TOML-shaped table; `parse_config` of it gives `cfg` back."""
    return _plain(cfg)


def parse_path(path: str) -> list[Key]:
    """`gait.footholds_m[2][1]` → ["gait", "footholds_m", 2, 1]; ConfigError if it is not such a path."""
    keys: list[Key] = []
    for part in path.split("."):
        match = _PART.fullmatch(part)
        if match is None:
            raise ConfigError(f"axes.{path}", "not a dotted field name (e.g. gait.stride_m, gait.footholds_m[2][1])")
        keys.append(match.group(1))
        keys.extend(int(k) for k in re.findall(r"\[(\d+)\]", match.group(2)))
    return keys


def set_field(table: dict, path: str, value: Any) -> None:
    """Set the dotted field `path` of a full experiment table in place (`gait.cycle_s` scales the phases)."""
    if path == "gait.cycle_s":
        _set_cycle(table, path, value)
        return
    keys = parse_path(path)
    node: Any = table
    for depth, key in enumerate(keys):
        last = depth == len(keys) - 1
        free_table = keys[:depth] == ["ocp", "ipopt"]  # IPOPT options: any key may be added
        if isinstance(key, int):
            if not isinstance(node, list) or key >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ConfigError(f"axes.{path}", f"index {key} out of range ({size} entries)")
        elif not isinstance(node, dict) or (key not in node and not (free_table and last)):
            raise ConfigError(f"axes.{path}", f"unknown field {key!r}")
        if last:
            node[key] = copy.deepcopy(value)
        else:
            node = node[key]


def _set_cycle(table: dict, path: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
        raise ConfigError(f"axes.{path}", f"a cycle time must be a number > 0, got {value!r}")
    phases = table["gait"]["phases"]
    total = sum(p["duration_s"] for p in phases)
    for phase in phases:
        phase["duration_s"] = phase["duration_s"] * value / total


def point_config(table: dict, source: str) -> Config:
    """The point's validated Config (raises ConfigError like an experiment file)."""
    return parse_config(copy.deepcopy(table), source=source)


# --- the study file ------------------------------------------------------------------------------


def merge_tables(into: dict, over: dict) -> dict:
    """Tables merged key by key (`over` wins); arrays and values are replaced whole."""
    out = dict(into)
    for key, value in over.items():
        both = isinstance(value, dict) and isinstance(out.get(key), dict)
        out[key] = merge_tables(out[key], value) if both else value
    return out


def _base_table(base_file: str, overrides: dict, source: Path) -> dict:
    """The full table of the base experiment: `base_file` (relative to the study file) with `overrides`."""
    base: dict = {}
    origin = source
    if base_file:
        origin = (source.parent / base_file).resolve()
        try:
            base = tomllib.loads(origin.read_text())
        except OSError as exc:
            raise ConfigError("study.base", f"cannot read {origin} ({exc.strerror})") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("study.base", f"{origin}: not valid TOML ({exc})") from None
    try:
        cfg = parse_config(merge_tables(base, overrides), source=str(origin))
    except ConfigError as exc:
        raise ConfigError(f"base.{exc.field}", exc.reason) from None
    table = config_table(cfg)
    table["experiment"]["gaits"] = ["baseline", "optimal"]  # a point is always both, compared
    if cfg.urdf_path() is not None:  # absolute, so a point's config does not depend on where it is read
        table["robot"]["urdf"] = str(cfg.urdf_path().resolve())
    return table


STUDY_KEYS = {"name", "base", "combine", "warm_start", "workers", "scheduler", "pareto", "metrics", "beside"}


def _typed(study: dict, key: str, kind: type, default: Any) -> Any:
    value = study.get(key, default)
    if type(value) is not kind:
        raise ConfigError(f"study.{key}", f"expected {kind.__name__}, got {type(value).__name__} {value!r}")
    return value


def _metric_list(values: Any, where: str, axes: tuple[Axis, ...]) -> tuple[str, ...]:
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise ConfigError(where, f"expected an array of column names, got {values!r}")
    axis_fields = {a.field for a in axes}
    for v in values:
        if metric_name(v) is None and v.removeprefix("max:") not in axis_fields:
            raise ConfigError(where, f"unknown column {v!r} (a metric of study/table.py or an axis)")
    return tuple(values)


def parse_study(table: dict, source: str | Path) -> StudySpec:
    """Validate a study table (see the module docstring); ConfigError names the field."""
    source = Path(source)
    unknown = set(table) - {"study", "axes", "base"}
    if unknown:
        raise ConfigError(sorted(unknown)[0], "unknown section (allowed: study, axes, base)")
    study = dict(table.get("study", {}))
    for key in study:
        if key not in STUDY_KEYS:
            raise ConfigError(f"study.{key}", f"unknown key (allowed: {', '.join(sorted(STUDY_KEYS))})")
    name = _typed(study, "name", str, source.stem)
    if not name or "/" in name:
        raise ConfigError("study.name", "must be a non-empty folder name")
    combine = _typed(study, "combine", str, "grid")
    if combine not in COMBINE:
        raise ConfigError("study.combine", f"must be one of {', '.join(COMBINE)}, got {combine!r}")
    workers = _typed(study, "workers", int, MAX_LOCAL_WORKERS)
    if not 1 <= workers <= MAX_LOCAL_WORKERS:
        raise ConfigError("study.workers", f"must be 1 … {MAX_LOCAL_WORKERS} (the machine is shared), got {workers}")
    base = _base_table(_typed(study, "base", str, ""), table.get("base", {}), source)

    raw_axes = table.get("axes", {})
    if not isinstance(raw_axes, dict) or not raw_axes:
        raise ConfigError("axes", "needs at least one axis: \"dotted.field\" = [values]")
    axes = []
    for path, values in raw_axes.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"axes.{path}", f"expected a non-empty array of values, got {values!r}")
        set_field(copy.deepcopy(base), path, values[0])  # an unknown field stops the study here
        axes.append(Axis(path, tuple(values)))
    axes_t = tuple(axes)
    if combine == "zip" and len({len(a.values) for a in axes_t}) > 1:
        raise ConfigError("axes", "zipped axes need the same number of values: "
                          + ", ".join(f"{a.field} has {len(a.values)}" for a in axes_t))
    pareto_raw = study.get("pareto", [])
    if not isinstance(pareto_raw, list) or not all(isinstance(p, list) and len(p) == 2 for p in pareto_raw):
        raise ConfigError("study.pareto", f"expected an array of [x, y] column pairs, got {pareto_raw!r}")
    pareto = tuple(tuple(_metric_list(p, "study.pareto", axes_t)) for p in pareto_raw)
    metrics = _metric_list(study.get("metrics", list(DEFAULT_METRICS)), "study.metrics", axes_t)
    beside = study.get("beside", [])
    if not isinstance(beside, list) or not all(isinstance(b, str) and b and "/" not in b for b in beside):
        raise ConfigError("study.beside", f"expected an array of study names, got {beside!r}")
    return StudySpec(name=name, source=str(source), base=base, axes=axes_t, combine=combine,
                     warm_start=_typed(study, "warm_start", bool, True), workers=workers,
                     scheduler=_typed(study, "scheduler", str, ""), pareto=pareto, metrics=metrics,
                     beside=tuple(beside))


def load_study(path: str | Path) -> StudySpec:
    path = Path(path)
    try:
        table = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read the study file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML ({exc})") from None
    return parse_study(table, path)


def expand(spec: StudySpec) -> tuple[Point, ...]:
    """The study's points: every combination of the axes (grid, first axis slowest) or the zipped values."""
    fields = [a.field for a in spec.axes]
    if spec.combine == "grid":
        combos = itertools.product(*(a.values for a in spec.axes))
    else:
        combos = zip(*(a.values for a in spec.axes))
    points = []
    for index, combo in enumerate(combos):
        table = copy.deepcopy(spec.base)
        for path, value in zip(fields, combo):
            set_field(table, path, value)
        table["experiment"]["name"] = f"{spec.name}-{index:03d}"
        points.append(Point(index, tuple(zip(fields, combo)), table))
    return tuple(points)
