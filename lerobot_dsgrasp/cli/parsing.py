"""draccus parsing shared by the console scripts: a bad value ends as one ValueError whose
message names the field by its full dotted path (as typed: `robot.control.epsilon_pct`), the
value and what is accepted (robots/config_errors.py roots our classes' own checks)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from lerobot_dsgrasp.control.validation import error_message
from lerobot_dsgrasp.robots import config_errors


def config_error_message(err: BaseException) -> str:
    """One line for a parsing error (control.validation.error_message): the rooted message
    of our config classes when the chain holds one, else draccus's field path with the
    innermost error's text."""
    return error_message(err)


def parse_config(cls, argv: Sequence[str] | None, prog: str):
    """draccus.parse with `--config_path=<yaml>` as the base; a ValueError names the field."""
    import draccus
    from draccus.utils import ParsingError

    config_errors.install()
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
        raise ValueError(f"config_path={config_path!r} is not a file: expected a YAML config")
    try:
        return draccus.parse(cls, config_path=config_path, args=args, prog=prog)
    except ParsingError as err:
        raise ValueError(config_error_message(err)) from err
