"""draccus parsing shared by the console scripts: a bad value ends as one ValueError whose
message is the dataclass check's own (it names the field, the value and what is accepted)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path


def config_error_message(err: BaseException, prefixes: tuple[str, ...] = ()) -> str:
    """The innermost ValueError under draccus's parsing errors, else draccus's first line.

    draccus wraps the ValueError of a dataclass __post_init__ in one or more ParsingErrors;
    `prefixes`, when given, keeps only messages that start with one of them.
    """
    cause = err
    while cause.__cause__ is not None:
        cause = cause.__cause__
    if isinstance(cause, ValueError) and (not prefixes or str(cause).startswith(prefixes)):
        return str(cause)
    return str(err).splitlines()[0]


def parse_config(cls, argv: Sequence[str] | None, prog: str):
    """draccus.parse with `--config_path=<yaml>` as the base; a ValueError names the field."""
    import draccus
    from draccus.utils import ParsingError

    args = list(sys.argv[1:] if argv is None else argv)
    config_path = None
    for i, a in enumerate(args):
        if a.startswith("--config_path="):
            config_path = a.split("=", 1)[1]
            del args[i]
            break
        if a == "--config_path" and i + 1 < len(args):
            config_path = args[i + 1]
            del args[i : i + 2]
            break
    if config_path is not None and not Path(config_path).is_file():
        raise ValueError(f"config_path={config_path!r} is not a file")
    try:
        return draccus.parse(cls, config_path=config_path, args=args, prog=prog)
    except ParsingError as err:
        raise ValueError(config_error_message(err)) from err
