"""The config's error type and how its messages print values.

`ConfigError(field, reason)` is what every bad input raises, with the dotted name of the key; `fmt` and
`fixed` print the offending value (numbers in %g form); `require` raises when a condition fails.
"""

from __future__ import annotations

from typing import Any


class ConfigError(ValueError):
    """Bad experiment input: `field` is the dotted key, the message says why."""

    def __init__(self, field_name: str, reason: str):
        super().__init__(f"{field_name}: {reason}")
        self.field = field_name
        self.reason = reason


def fmt(value: Any) -> str:
    """A value as an error message shows it: numbers in %g form (1e+300, not 300 digits), lists element-wise."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return repr(value) if isinstance(value, str) else str(value)


def fixed(value: float, decimals: int) -> str:
    """`value` with `decimals` decimals, as messages print lengths and times, but in %g form past a million
    (a stride of 1e300 would print 300 digits)."""
    return f"{value:.{decimals}f}" if abs(value) < 1e6 else f"{value:.4g}"



def require(cond: bool, name: str, reason: str) -> None:
    if not cond:
        raise ConfigError(name, reason)
