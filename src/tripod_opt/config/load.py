"""TOML → frozen dataclasses: `load_config` (a file), `parse_config` (a parsed table), both validated before
they return; unknown and missing keys and wrong types raise `ConfigError` naming the key. `replace_section`
copies a config with one section changed."""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from pathlib import Path
from typing import Any

from tripod_opt.config.errors import ConfigError, fmt
from tripod_opt.config.sections import Config
from tripod_opt.config.validation import validate


def _convert(tp: Any, value: Any, name: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(name, f"expected a table, got {type(value).__name__}")
        return _build(tp, value, name)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(name, f"expected a number, got {type(value).__name__} {fmt(value)}")
        if not math.isfinite(value):
            raise ConfigError(name, f"must be finite, got {fmt(value)}")
        return float(value)
    if tp in (int, str, bool):
        if type(value) is not tp:
            raise ConfigError(name, f"expected {tp.__name__}, got {type(value).__name__} {fmt(value)}")
        return value
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(name, f"expected an array, got {type(value).__name__} {fmt(value)}")
        (item_tp, _ellipsis) = typing.get_args(tp)
        return tuple(_convert(item_tp, item, f"{name}[{k}]") for k, item in enumerate(value))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(name, f"expected a table, got {type(value).__name__}")
        return dict(value)
    raise TypeError(f"config: unsupported field type {tp!r} for {name}")  # a bug in this module


def _build(cls: type, table: dict, prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.name != "source"]
    names = {f.name for f in fields}
    for key in table:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(where, f"unknown key (allowed: {', '.join(sorted(names))})")
    for f in fields:  # a dataclass would raise a TypeError naming neither the table nor the file
        if f.name not in table and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{prefix}.{f.name}" if prefix else f.name, "missing (this key has no default)")
    kwargs = {}
    for key, value in table.items():
        where = f"{prefix}.{key}" if prefix else key
        kwargs[key] = _convert(hints[key], value, where)
    return cls(**kwargs)



def parse_config(table: dict, source: str = "") -> Config:
    cfg = _build(Config, table, "")
    cfg = dataclasses.replace(cfg, source=source)
    validate(cfg)
    return cfg


def load_config(path: str | Path) -> Config:
    """Read and validate an experiment TOML file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read the config file ({exc.strerror})") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML ({exc})") from None
    return parse_config(table, source=str(path))


def replace_section(cfg: Config, section: str, **changes: Any) -> Config:
    """A copy of `cfg` with fields of one section changed (tests and benchmarks use this)."""
    return dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **changes)})
