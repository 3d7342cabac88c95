"""Argument checks shared by the control core.

Every error names the field, the value it got and what would be accepted, so a typo in a
robot YAML or a CLI flag is fixed from the message alone.
"""

from __future__ import annotations

import math
from numbers import Integral, Real


def _is_real(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def require_positive(field: str, value: object, unit: str = "") -> float:
    """A finite number > 0."""
    if not _is_real(value) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{field}={value!r} is invalid: expected a finite number > 0{_u(unit)}")
    return float(value)


def require_non_negative(field: str, value: object, unit: str = "") -> float:
    """A finite number >= 0."""
    if not _is_real(value) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{field}={value!r} is invalid: expected a finite number >= 0{_u(unit)}")
    return float(value)


def require_in_range(
    field: str, value: object, low: float, high: float, unit: str = "", low_open: bool = True
) -> float:
    """A finite number in (low, high] (or [low, high] with low_open=False)."""
    ok = _is_real(value) and math.isfinite(value) and value <= high
    ok = ok and (value > low if low_open else value >= low)
    if not ok:
        bracket = "(" if low_open else "["
        raise ValueError(
            f"{field}={value!r} is invalid: expected a number in {bracket}{low:g}, {high:g}]"
            f"{_u(unit)}"
        )
    return float(value)


def require_int_at_least(field: str, value: object, low: int) -> int:
    """An integer >= low (bools are refused: `True` is not a tick count)."""
    if not isinstance(value, Integral) or isinstance(value, bool) or value < low:
        raise ValueError(f"{field}={value!r} is invalid: expected an integer >= {low}")
    return int(value)


def require_choice(field: str, value: object, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ValueError(f"{field}={value!r} is invalid: expected one of {', '.join(choices)}")
    return str(value)


def _u(unit: str) -> str:
    return f" ({unit})" if unit else ""


def require_int_in_range(field: str, value: object, low: int, high: int) -> int:
    """An integer in [low, high] (bools are refused)."""
    if not isinstance(value, Integral) or isinstance(value, bool) or not low <= value <= high:
        raise ValueError(f"{field}={value!r} is invalid: expected an integer in [{low}, {high}]")
    return int(value)


def require_optional(check, field: str, value: object, *args, **kwargs):
    """None, or a value `check` accepts."""
    return None if value is None else check(field, value, *args, **kwargs)
