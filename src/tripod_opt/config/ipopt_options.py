"""IPOPT's own options (`[ocp.ipopt]`): each name, type and range checked by IPOPT itself, on a one-variable NLP
made with one option at a time, so that a bad option is named before any solve."""

from __future__ import annotations

import contextlib
import difflib
import functools
import io
import re
from typing import Any

from tripod_opt.config.errors import ConfigError, fmt, require

# Options that open files: a probe must not create or read them, so only their type is checked.
_FILE_OPTIONS = ("output_file", "option_file_name")
_IPOPT_TYPE = {"is_int": "an integer", "is_double": "a number", "is_string": "a string", "is_bool": "a boolean"}


def validate_ipopt(options: dict[str, Any], section: str = "ocp.ipopt") -> None:
    """Each IPOPT option's name, type and range as IPOPT itself checks them; raises ConfigError naming it.

    IPOPT only reads its options when a solver is made, which for the gait takes seconds to minutes; a
    one-variable NLP made with one option at a time takes milliseconds and names the option at fault.
    """
    for key, value in options.items():
        where = f"{section}.{key}"
        if key in _FILE_OPTIONS:
            require(isinstance(value, str), where, f"expected a string (a file name), got {fmt(value)}")
            continue
        if isinstance(value, (dict, list)):
            raise ConfigError(where, f"expected a number or a string, got {type(value).__name__}")
        problem = _ipopt_rejects(key, value)
        require(problem is None, where, problem or "")


@functools.lru_cache(maxsize=256)
def _ipopt_rejects(key: str, value: Any) -> str | None:
    import casadi as ca  # only when there are options to check: the config layer needs no solver otherwise

    x = ca.SX.sym("x")
    captured = io.StringIO()  # IPOPT prints why a value is invalid, through CasADi, to Python's stdout
    try:
        with contextlib.redirect_stdout(captured):
            ca.nlpsol("option_probe", "ipopt", {"x": x, "f": x**2},
                      {"ipopt": {"print_level": 0, "sb": "yes", key: value}, "print_time": False})
    except RuntimeError as exc:
        return _ipopt_reason(key, value, str(exc), captured.getvalue())
    return None


@functools.lru_cache(maxsize=1)
def _ipopt_option_names() -> tuple[str, ...]:
    """Every option IPOPT documents, from its own listing (for "did you mean" only: names are checked by IPOPT)."""
    import casadi as ca

    x = ca.SX.sym("x")
    listing = io.StringIO()
    options = {"print_options_documentation": "yes", "print_advanced_options": "yes", "print_level": 5, "sb": "yes",
               "max_iter": 0}
    with contextlib.redirect_stdout(listing):
        ca.nlpsol("option_list", "ipopt", {"x": x, "f": x**2}, {"ipopt": options, "print_time": False})(x0=1.0)
    return tuple(re.findall(r"^(\w+)\s{2,}", listing.getvalue(), re.M))


def _ipopt_reason(key: str, value: Any, error: str, printed: str) -> str:
    if "No such IPOPT option" in error:
        close = difflib.get_close_matches(key, _ipopt_option_names(), n=1)
        return "not an IPOPT option" + (f" (did you mean {close[0]}?)" if close else " (see IPOPT's options reference)")
    for check, kind in _IPOPT_TYPE.items():
        if f'"{check}()" failed' in error:
            return f"IPOPT expects {kind}, got {type(value).__name__} {fmt(value)}"
    lines = [line.strip() for line in printed.splitlines()]
    if "Valid Settings:" in lines:
        start = lines.index("Valid Settings:") + 1
        words = [line.split()[0] for line in lines[start:] if line and not line.startswith("Default")]
        return f"IPOPT rejects {fmt(value)} (allowed: {', '.join(words)})"
    for line in lines:
        interval = re.fullmatch(r"(\S+ <=?) \(.*\) (<=? \S+)", line)  # IPOPT's "0 < (1e-08) <= +inf"
        if interval:
            return f"IPOPT rejects {fmt(value)} (allowed: {interval[1]} {key} {interval[2]})"
    return f"IPOPT rejects {fmt(value)}"
