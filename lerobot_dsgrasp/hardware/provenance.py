"""Which config the trials of a dsgrasp-trial CSV were run with: `<csv>.config.json` beside it.

A rerun resumes the trials missing from the CSV. That is only right when the trials already
in it ran with the same config: a changed threshold, epsilon base, object override or
protocol timing would otherwise mix two configs in one table ("0 trials run, 75 resumed" and
the old numbers). The record holds the config that decides a trial's outcome, flattened to
dotted keys; `compare` names what changed. Left out: where things are written (csv_path,
dataset_*), the serial port and calibration folder (the same arm on another port is the same
arm), on_config_change itself, and the methods / objects / seeds lists (a trial's key names
its method, object and seed, so growing the lists only adds trials).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

IGNORED = (
    "csv_path",
    "dataset_root",
    "dataset_repo_id",
    "on_config_change",
    "robot.port",
    "robot.calibration_dir",
    "protocol.methods",
    "protocol.objects",
    "protocol.seeds",
)


def record_path(csv_path: Path) -> Path:
    return csv_path.with_name(csv_path.name + ".config.json")


def fingerprint(encoded: dict[str, Any]) -> dict[str, Any]:
    """The config (draccus.encode of the CLI config) as {dotted key: value}, ignored keys out."""
    flat = dict(_flatten(encoded))
    return {k: v for k, v in sorted(flat.items()) if not k.startswith(IGNORED)}


def digest(config: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()


def read_record(csv_path: Path) -> dict[str, Any] | None:
    path = record_path(csv_path)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(
            f"{path} is not valid JSON ({e}): expected the config record dsgrasp-trial writes "
            "beside its CSV; delete it to accept the CSV's trials as they are"
        ) from None
    return data.get("config") if isinstance(data, dict) else None


def write_record(csv_path: Path, config: dict[str, Any]) -> None:
    path = record_path(csv_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"sha256": digest(config), "config": config}, indent=1) + "\n")


def compare(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """`key: old -> new` for every key that differs (added and removed keys included)."""
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key, "<unset>"), new.get(key, "<unset>")
        if json.dumps(a, default=str) != json.dumps(b, default=str):
            out.append(f"{key}: {_show(a)} -> {_show(b)}")
    return out


def _show(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


def _flatten(tree: Any, prefix: str = ""):
    if isinstance(tree, dict) and tree:
        for key, value in tree.items():
            yield from _flatten(value, f"{prefix}{key}.")
    else:
        yield prefix[:-1], tree
