"""A refused config value names its field by the full path the user typed, in every CLI.

draccus wraps the ValueError of a dataclass `__post_init__` in a `ParsingError("Couldn't
instantiate class X")` that has lost where X sits (`robot.control`), and reports a value it
cannot parse as "`robot.control.epsilon_pct`: Couldn't parse 'abc' into a float". LeRobot's
`parser.wrap` (lerobot-record, -teleoperate, -replay, ...) prints a `DecodingError` as one
line, `error: <message>`, and exits 1; any other parsing error ends in a traceback.

`install()` registers draccus decoders for our config classes (and for LeRobot's RobotConfig
and TeleoperatorConfig bases, acting only when the chosen type is one of ours) that re-raise
both kinds as `ConfigFieldError`, a DecodingError whose message is ours with the field rooted
at the path draccus knows: `robot.control.epsilon_pct=0.1 is below the certified floor ...`.
So that message is the last line a user reads. It runs when the robots register, i.e. when
LeRobot's `register_third_party_plugins()` imports this plugin, before any config is parsed.
Decoding itself is draccus's own; only the errors change.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Sequence
from typing import Any

from draccus.parsers import decoding
from draccus.utils import DecodingError, ParsingError

from lerobot_dsgrasp.control.validation import describe_type, rooted

OUR_PACKAGE = "lerobot_dsgrasp"


class ConfigFieldError(DecodingError, ValueError):
    """A config value refused; the message names the field from the root of the config."""

    def __init__(self, key_path: Sequence[str], message: str):
        # The path is in the message already: an empty key_path keeps draccus from adding it
        # again (a union field, teleop: TeleoperatorConfig | None, re-wraps its members' errors).
        DecodingError.__init__(self, (), message)
        self.field_path = tuple(key_path)
        self.rooted_message = message  # what control.validation.error_message looks for

    def __str__(self) -> str:
        return self.message


def field_error(cls: type, raw: Any, path: Sequence[str], err: BaseException) -> ConfigFieldError:
    """`err`, raised while decoding a `cls` at `path` from `raw`, as a ConfigFieldError."""
    path = tuple(str(p) for p in path)
    if isinstance(err, ConfigFieldError):
        return err
    if isinstance(err, DecodingError):
        return _undecodable(cls, raw, path, err)
    cause = err.__cause__ if isinstance(err, ParsingError) else err
    if isinstance(cause, ValueError | TypeError):
        return ConfigFieldError(path, rooted(str(cause), path))
    return ConfigFieldError(path, rooted(str(err), path))


def _undecodable(cls: type, raw: Any, path: tuple[str, ...], err: DecodingError):
    key = tuple(str(k) for k in err.key_path)
    rel = key[len(path) :] if key[: len(path)] == path else key
    name = ".".join(key)
    if not rel:
        # "The fields `x` are not valid for ...", "Missing required field(s) ..."
        fields = ", ".join(f.name for f in dataclasses.fields(cls) if f.init)
        text = err.message.splitlines()[0]
        return ConfigFieldError(key, f"{name or cls.__name__}: {text}; the fields are {fields}")
    depth, value, tp = _lookup(cls, raw, rel)
    if tp is None:
        return ConfigFieldError(key, f"{name}: {' '.join(err.message.split())}")
    where = (*path, *rel[:depth])
    nested = _nested_error(tp, value, where)
    if nested is not None:
        return nested
    name = ".".join(where)
    return ConfigFieldError(key, f"{name}={value!r} is invalid: expected {describe_type(tp)}")


def _nested_error(tp: object, value: Any, where: tuple[str, ...]) -> ConfigFieldError | None:
    """A nested config inside a union (`design: DesignConfig | None`) that draccus could not
    decode as any member: decode it as its dataclass member, whose refusal names the inner
    field (design.corner_k_span), instead of naming the whole mapping."""
    if not isinstance(value, dict):
        return None
    for member in typing.get_args(tp):
        if isinstance(member, type) and dataclasses.is_dataclass(member) and _ours(member):
            try:
                _decode_dataclass(member, value, where)
            except ConfigFieldError as err:
                return err
    return None


def _lookup(cls: type, raw: Any, rel: tuple[str, ...]) -> tuple[int, Any, object | None]:
    """The field `rel` names under `cls` (down through nested configs, stopping at a list or
    mapping field, whose item draccus names as field.0): how many parts name it, its raw value
    and its annotation (None if unknown)."""
    tp: object | None = cls
    value = raw
    for depth, part in enumerate(rel):
        if not (isinstance(tp, type) and dataclasses.is_dataclass(tp)):
            return depth, value, tp if depth else None
        tp = typing.get_type_hints(tp).get(part)
        value = value.get(part) if isinstance(value, dict) else None
    return len(rel), value, tp


def _ours(cls: type) -> bool:
    origin = typing.get_origin(cls) or cls
    return getattr(origin, "__module__", "").startswith(OUR_PACKAGE + ".")


def _decode_dataclass(cls, d, path=()):
    """draccus's decode_dataclass; the errors of our classes come out as ConfigFieldError."""
    try:
        return _draccus_decode_dataclass(cls, d, path)
    except ConfigFieldError:
        raise
    except DecodingError as e:
        if not _ours(cls):
            raise
        raise field_error(cls, d, path, e) from e
    except ParsingError as e:
        # only this class's own refusal (a nested class of LeRobot's keeps its error)
        if not _ours(cls) or not str(e).startswith(f"Couldn't instantiate class {_name(cls)} "):
            raise
        raise field_error(cls, d, path, e) from e


def _name(cls) -> str:
    from draccus.utils import stringify_type

    return stringify_type(cls)


_draccus_decode_dataclass = decoding.decode_dataclass


def install() -> None:
    """Wrap draccus's dataclass decoding (idempotent). draccus looks `decode_dataclass` up
    in its module at each call (choice classes) or when it builds a field's decoder (cached,
    hence the cache_clear), so every config it decodes goes through the wrapper; only errors
    of lerobot_dsgrasp classes are changed."""
    if decoding.decode_dataclass is not _decode_dataclass:
        decoding.decode_dataclass = _decode_dataclass
        decoding.get_decoding_fn.cache_clear()
