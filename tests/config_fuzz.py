"""The config fuzz's machinery (tests/test_config_fuzz.py runs it): every leaf field of a config
class, a set of invalid values per field type, and the verdict on each case.

A case is refused cleanly when it raises a ValueError (through a CLI: the message its parser
prints) that names the field (its dotted path as the user typed it), the value and what is
accepted ("expected ..." or "accepted: ..."). Anything else raised is an "other exception".
A case accepted is a failure unless the (class, field, kind) is in the fuzz's allowlist, each
entry with its reason: invalid kinds `type` and `nonfinite` may never be accepted; `huge`,
`negative`, `choice` and `empty` probe bounds and choice lists, which some fields rightly lack
(a seed has no upper bound, a port is free text).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import draccus


@dataclass(frozen=True)
class Leaf:
    path: tuple[str, ...]  # from the root the user types (robot, control, epsilon_pct)
    annotation: object
    owner: type  # the dataclass that declares it

    @property
    def dotted(self) -> str:
        return ".".join(self.path)


@dataclass(frozen=True)
class Case:
    leaf: Leaf
    kind: str  # type | nonfinite | huge | negative | choice | empty
    value: Any  # Python value (or, for CLI cases, the text typed after `=`)


@dataclass
class Verdict:
    case: Case
    outcome: str  # refused | accepted | unclear | other
    message: str = ""


def _members(tp: object) -> tuple[object, ...]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return typing.get_args(tp)
    return (tp,)


def _is_config(tp: object) -> bool:
    """A nested config block to recurse into (not a draccus choice class: its type varies)."""
    return (
        isinstance(tp, type)
        and dataclasses.is_dataclass(tp)
        and not issubclass(tp, draccus.ChoiceRegistry)
    )


def leaves(cls: type, prefix: tuple[str, ...] = (), skip: Callable = lambda f: False):
    """Every leaf field under `cls` (nested config blocks expanded), in declaration order."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not f.init or skip(f):
            continue
        tp = hints[f.name]
        nested = [m for m in _members(tp) if _is_config(m)]
        if nested and len([m for m in _members(tp) if m is not type(None)]) == 1:
            yield from leaves(nested[0], (*prefix, f.name), skip)
        elif any(
            isinstance(m, type) and issubclass(m, draccus.ChoiceRegistry) for m in _members(tp)
        ):
            continue  # robot: / teleop: / cameras: a type chosen elsewhere
        else:
            yield Leaf((*prefix, f.name), tp, cls)


# -- invalid values by annotation ----------------------------------------------------------------
NAN, INF = float("nan"), float("inf")


def python_cases(leaf: Leaf) -> Iterator[Case]:
    tp = leaf.annotation
    members = _members(tp)
    optional = type(None) in members
    base = [m for m in members if m is not type(None)]
    kinds = {typing.get_origin(m) or m for m in base}

    def case(kind, value):
        return Case(leaf, kind, value)

    if not optional:
        yield case("type", None)
    if float in kinds or int in kinds:
        if str not in kinds:
            yield case("type", "abc")
        yield case("type", [1.0])
        yield case("type", True)
    if float in kinds:
        yield case("nonfinite", NAN)
        yield case("nonfinite", INF)
        yield case("nonfinite", -INF)
        yield case("huge", 1e12)
        yield case("negative", -1e12)
    if int in kinds and float not in kinds:
        yield case("type", 1.5)
        yield case("huge", 10**12)
        yield case("negative", -1)
    if kinds == {bool}:
        yield case("type", "maybe")
        yield case("type", 2)
    if kinds == {str}:
        yield case("type", 3)
        yield case("choice", "no_such_choice")
        yield case("empty", "")
    if kinds & {list, tuple}:
        yield case("type", "abc")
        item = typing.get_args(base[0])[0] if typing.get_args(base[0]) else Any
        if item in (float, int):
            yield case("type", ["abc"])
            yield case("type", [None])
        if item is float:
            yield case("nonfinite", [NAN])
            yield case("huge", [1e12])
    if kinds & {dict}:
        yield case("type", "abc")
        args = typing.get_args(next(m for m in base if typing.get_origin(m) is dict))
        if args and args[1] is float:
            yield case("type", {"gripper": "abc"})
            yield case("nonfinite", {"gripper": NAN})


def cli_cases(leaf: Leaf) -> Iterator[Case]:
    """The same probes as text after `--<path>=` (draccus reads it as YAML). A number typed
    for a string field is that string (`--robot.id=3`), so that probe is left out."""
    takes_str = str in {typing.get_origin(m) or m for m in _members(leaf.annotation)}
    for c in python_cases(leaf):
        if takes_str and isinstance(c.value, int | float) and not isinstance(c.value, bool):
            continue
        text = _as_text(c.value)
        if text is not None:
            yield Case(c.leaf, c.kind, text)


def _as_text(value: Any) -> str | None:
    if value is None:
        return "null"
    if value is True:
        return None  # YAML true for a number: decoded by draccus as 1, not a probe
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value) if abs(value) < 1e6 else f"{value:.1e}"  # YAML wants the dot
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    if isinstance(value, list):
        return "[" + ", ".join(_as_text(v) or "true" for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_as_text(v)}" for k, v in value.items()) + "}"
    return None


# -- the verdict -----------------------------------------------------------------------------------
def names_value(message: str, value: Any, typed: str | None = None) -> bool:
    """The message shows the value (for a list or mapping: it, or the bad item); for a CLI
    case `value` is what draccus read the `typed` text as."""
    if typed and typed in message:
        return True
    candidates = {repr(value), str(value)}
    items = list(value) if isinstance(value, list | tuple) else []
    items += list(value.values()) if isinstance(value, dict) else []
    candidates |= {repr(v) for v in items} | {str(v) for v in items}
    if isinstance(value, str):
        candidates.add(repr(value))
        try:
            number = float(value)
            candidates |= {repr(number), str(number)}
            if number.is_integer():
                candidates.add(str(int(number)))
        except ValueError:
            pass
        if value == "null":
            candidates.add("None")
        if value == "":
            candidates = {"''", '""'}
    return any(c in message for c in candidates if c)


def judge(
    case: Case, run: Callable[[], Any], field_name: str | None = None, typed: bool = False
) -> Verdict:
    """Run one case; `field_name` is what the message must name (default: the dotted path);
    `typed`: case.value is CLI text."""
    try:
        run()
    except ValueError as e:
        msg = str(e)
        want = field_name or case.leaf.dotted
        ok = (
            want in msg
            and (
                names_value(msg, _yaml(case.value), case.value)
                if typed
                else names_value(msg, case.value)
            )
            and ("expected" in msg or "accepted" in msg)
        )
        return Verdict(case, "refused" if ok else "unclear", msg)
    except Exception as e:  # noqa: BLE001 - what the fuzz is after
        return Verdict(case, "other", f"{type(e).__name__}: {e}")
    return Verdict(case, "accepted")


def _yaml(text: str) -> Any:
    from draccus import cfgparsing

    return cfgparsing.parse_string(text)


def failures(verdicts: list[Verdict], allowed: dict[tuple[str, str], str]) -> list[str]:
    """One line per case that is neither refused cleanly nor an allowed acceptance.
    `allowed` maps (field name, kind) -> reason; the field name is the leaf's last part."""
    out = []
    for v in verdicts:
        if v.outcome == "refused":
            continue
        if v.outcome == "accepted" and (v.case.leaf.path[-1], v.case.kind) in allowed:
            continue
        # a refusal that names the field's parent (an allowance keyed by the dotted path)
        if v.outcome == "unclear" and (v.case.leaf.dotted, v.case.kind) in allowed:
            continue
        out.append(
            f"{v.case.leaf.dotted}={v.case.value!r} [{v.case.kind}]: {v.outcome} {v.message}"
        )
    return out
