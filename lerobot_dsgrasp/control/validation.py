"""Argument checks shared by the control core.

Every error names the field, the value it got and what would be accepted, so a typo in a
robot YAML or a CLI flag is fixed from the message alone.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import functools
import math
import os
import re
import types
import typing
from numbers import Integral, Real

import numpy as np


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


def require_bool(field: str, value: object) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{field}={value!r} is invalid: expected true or false")
    return bool(value)


# -- every field of a config has a value of its declared type --------------------------------
def check_types(obj: object, cls: type | None = None, prefix: str = "") -> None:
    """Each init field of the dataclass `cls` (default: type(obj)) holds a value of its
    annotated type.

    Runs before the range checks, so a None or a string in a numeric field fails here with the
    field's name and what it takes, not inside numpy or a comparison. NaN and inf pass as
    numbers here, for the range checks to refuse with their range; `check_finite` at the end of
    a `__post_init__` refuses them in every field that has no range check. The message names
    the field relative to `obj`; a caller that nests it prefixes the path (`rooted`).
    """
    _check(obj, cls, prefix, finite=False)


def check_finite(obj: object, cls: type | None = None, prefix: str = "") -> None:
    """Every number in every field (lists and mappings included) is finite."""
    _check(obj, cls, prefix, finite=True)


def _check(obj: object, cls: type | None, prefix: str, finite: bool) -> None:
    for name, tp in _field_types(cls or type(obj)).items():
        value = getattr(obj, name)
        if not _fits(tp, value, finite):
            _raise_nested(tp, value)
            expected = describe_type(tp)
            if finite and _fits(tp, value, False):
                expected = f"{expected} (not NaN or infinite)"
            raise ValueError(f"{prefix}{name}={value!r} is invalid: expected {expected}")


def _raise_nested(tp: object, value: object) -> None:
    """A nested config left as a mapping (draccus keeps it when its decoding failed inside a
    union such as `DesignConfig | None`): build it, so its own check names the inner field."""
    if not isinstance(value, dict):
        return
    members = typing.get_args(tp) or (tp,)
    for member in members:
        if dataclasses.is_dataclass(member) and isinstance(member, type):
            try:
                member(**value)
            except (TypeError, ValueError) as err:
                raise ValueError(str(err)) from None


@functools.cache
def _field_types(cls: type) -> dict[str, object]:
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init and f.name in hints}


def describe_type(tp: object) -> str:
    """What a value of annotation `tp` looks like, in the words of an error message."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is type(None):
        return "null"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(describe_type(a) for a in args)
    if tp is bool:
        return "true or false"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a finite number"
    if tp is str:
        return "a string"
    if tp is typing.Any:
        return "any value"
    if origin in (list, tuple, set, collections.abc.Sequence):
        return f"a list of ({describe_type(args[0])})" if args else "a list"
    if origin in (dict, collections.abc.Mapping):
        if len(args) == 2:
            return f"a mapping of ({describe_type(args[0])}) to ({describe_type(args[1])})"
        return "a mapping"
    if isinstance(tp, type) and issubclass(tp, os.PathLike):
        return "a path"
    return f"a {getattr(tp, '__name__', tp)}"


def _fits(tp: object, value: object, finite: bool) -> bool:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is typing.Any or isinstance(tp, typing.TypeVar):
        return True
    if tp is type(None):
        return value is None
    if origin in (typing.Union, types.UnionType):
        return any(_fits(a, value, finite) for a in args)
    if tp is bool:
        return isinstance(value, bool | np.bool_)
    if tp is int:
        return isinstance(value, Integral) and not isinstance(value, bool)
    if tp is float:
        return _is_real(value) and (math.isfinite(value) or not finite)
    if tp is str:
        return isinstance(value, str)
    if origin in (list, tuple, set, collections.abc.Sequence):
        if not isinstance(value, list | tuple | set) or isinstance(value, str):
            return False
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            args = args[:1]
        return not args or all(_fits(args[0], v, finite) for v in value)
    if origin in (dict, collections.abc.Mapping):
        if not isinstance(value, dict):
            return False
        items = value.items()
        return len(args) != 2 or all(
            _fits(args[0], k, finite) and _fits(args[1], v, finite) for k, v in items
        )
    if isinstance(tp, type):
        if issubclass(tp, os.PathLike):
            return isinstance(value, str | os.PathLike)
        return isinstance(value, tp)
    return True  # an annotation this check does not model (Literal, a TypeVar bound, ...)


# -- naming a field by its full path -----------------------------------------------------------
_FIELD = re.compile(r"([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)(?==|\[)")


def leading_field(message: str) -> str | None:
    """The dotted field a message starts with (`control.epsilon_pct` in
    "control.epsilon_pct=1 is below ..."), or None."""
    m = _FIELD.match(message)
    return m.group(1) if m else None


def rooted(message: str, path: collections.abc.Sequence[str]) -> str:
    """`message` (about a field of a config at `path`) with the field named from the root:
    rooted("control.epsilon_pct=1 ...", ["robot"]) -> "robot.control.epsilon_pct=1 ...".
    A field already naming the tail of the path is not repeated ("detector.n_warm" under
    robot.control.detector); a message naming no field gets the path as a prefix."""
    path = [str(p) for p in path]
    if not path:
        return message
    field = leading_field(message)
    if field is None:
        return f"{'.'.join(path)}: {message}"
    parts = field.split(".")
    overlap = 0
    for k in range(min(len(path), len(parts)), 0, -1):
        if path[-k:] == parts[:k]:
            overlap = k
            break
    full = ".".join(path + parts[overlap:])
    return full + message[len(field) :]


def prefixed(err: ValueError, prefix: str) -> ValueError:
    """The same error (same type) about the field under `prefix` (a dotted path)."""
    message = rooted(str(err), prefix.split("."))
    try:
        new = type(err)(message)
    except TypeError:  # an error type with its own constructor
        new = ValueError(message)
    new.__cause__ = err.__cause__
    return new


def round_up(x: float) -> str:
    """x to 3 significant digits, rounded up (a floor must not round down)."""
    digits = 2 - math.floor(math.log10(abs(x))) if x else 0
    return f"{math.ceil(x * 10**digits - 1e-9) / 10**digits:g}"


def below_floor_message(
    field: str, epsilon_pct: float, floors_pct: dict[float, float], refusing: bool = True
) -> str:
    """One refusal for an epsilon below the certified floor of any declared object size
    (floors_pct: size in mm -> floor in %): it names the binding floor and every size's, so
    the accepted value is the last one the user needs to try."""
    d_bind = max(floors_pct, key=lambda d: floors_pct[d])
    each = ", ".join(f"{floors_pct[d]:.3g} % at {d:g} mm" for d in sorted(floors_pct))
    sizes = f"{min(floors_pct):g}-{max(floors_pct):g} mm" if len(floors_pct) > 1 else ""
    where = f"over the declared sizes {sizes} ({each})" if sizes else f"at D = {d_bind:g} mm"
    return (
        f"{field}={epsilon_pct:g} is below the certified floor {where}: expected {field} >= "
        f"{round_up(floors_pct[d_bind])} (the floor at D = {d_bind:g} mm)"
        + (", or set allow_below_floor=true to run uncertified" if refusing else "")
    )


def error_message(err: BaseException) -> str:
    """One line for a config error and its causes (draccus's parsing errors included, by
    duck typing): a message already rooted at the full field path (`rooted_message`) wins;
    else the path of the innermost decoding error (`key_path`) with its text and the
    innermost cause's, so both which field and why are kept; else the innermost ValueError
    with the outer error's first line."""
    chain: list[BaseException] = []
    e: BaseException | None = err
    while e is not None and e not in chain:
        chain.append(e)
        e = e.__cause__
    for e in chain:
        if getattr(e, "rooted_message", None):
            return " ".join(str(e.rooted_message).split())
    innermost = chain[-1]
    for e in chain:
        key_path = getattr(e, "key_path", None)
        if key_path:
            why = " ".join(str(getattr(e, "message", e)).split())
            if isinstance(innermost, ValueError) and innermost is not e:
                why = f"{why} ({innermost})"
            return f"{'.'.join(str(k) for k in key_path)}: {why}"
    first = " ".join(str(err).splitlines()[0].split()) if str(err) else type(err).__name__
    if isinstance(innermost, ValueError) and innermost is not err:
        return f"{innermost} ({first})"
    return first
