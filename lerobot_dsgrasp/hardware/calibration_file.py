"""Writing the effort calibration file both tools share (the format: gripper/calibration.py).

One YAML per arm. dsgrasp-calibrate-noise and dsgrasp-calibrate-alpha each update it in
place: a tool rewrites the fields it measures and its own `measured.<tool>` block and keeps
everything else, so the order of the two runs does not matter.

Signs. Every signed level in the file (`control.detector.rest_level`,
`control.detector.free_closing_offset`) is in the frame of the file's own `effort_sign`: it is
what `gripper.effort` reads on a robot that applies that sign. A tool measures in the frame of
the robot it ran on (`robot_sign`) and converts. When a tool changes the file's sign (the
alpha tool found that a squeeze reads negative), the signed levels already in the file are
flipped with it and the threshold is recomputed from the flipped offset.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from lerobot_dsgrasp.gripper.calibration import CALIBRATED

SIGNED = ("control.detector.rest_level", "control.detector.free_closing_offset")
THRESHOLD = "control.detector.threshold"
SIGMA = "control.detector.noise_sigma"
OFFSET = "control.detector.free_closing_offset"
# The robot refuses a threshold closer than this many sigma to the free-closing level.
MIN_N_SIGMA = 3.3


def default_path(config) -> Path:
    """outputs/calibration/<robot type>[_<id>].yaml (both tools default to the same file)."""
    name = str(config.type)
    robot_id = getattr(config, "id", None)
    if robot_id:
        name += "_" + re.sub(r"[^A-Za-z0-9_.-]", "_", str(robot_id))
    return Path("outputs") / "calibration" / f"{name}.yaml"


def output_path(output: str | None, config) -> Path:
    """--output if given, else the file the robot config already names, else the default."""
    if output:
        return Path(output).expanduser()
    named = getattr(config, "effort_calibration", None)
    return Path(named).expanduser() if named else default_path(config)


def round_up(x: float, digits: int = 4) -> float:
    """x to `digits` significant digits, rounded up (a sigma or threshold must not shrink)."""
    return _round(x, digits, math.ceil)


def round_down(x: float, digits: int = 4) -> float:
    """x to `digits` significant digits, rounded down (a lower bound must not grow)."""
    return _round(x, digits, math.floor)


def _round(x: float, digits: int, op) -> float:
    if x == 0 or not math.isfinite(x):
        return float(x)
    scale = 10 ** (digits - 1 - math.floor(math.log10(abs(x))))
    return float(op(x * scale) / scale)


def recommended_threshold(offset: float, sigma: float, n_sigma: float) -> float:
    """n_sigma above the level a baseline at rest sees while closing free (a level below rest
    is not credited), rounded up so the robot's own check (offset + 3.3 sigma) passes."""
    return round_up(max(offset, 0.0) + n_sigma * sigma, 5)


def read(path: Path) -> dict:
    """The file as YAML ({} if it does not exist yet); errors name the file."""
    import yaml

    if not path.exists():
        return {}
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ValueError(
            f"output={str(path)!r} is not valid YAML ({e}); expected a calibration "
            "file to update, or a new path"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("robot", {}), dict):
        raise ValueError(
            f"output={str(path)!r} is not a calibration file (no 'robot:' block); expected a "
            "file dsgrasp-calibrate-noise or -alpha wrote, or a new path"
        )
    return data


def flatten(tree: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def nest(values: dict[str, Any]) -> dict:
    out: dict = {}
    for key in CALIBRATED:  # the loader's order
        if key in values:
            *path, name = key.split(".")
            node = out
            for p in path:
                node = node.setdefault(p, {})
            node[name] = values[key]
    return out


def update(
    path: Path,
    *,
    tool: str,
    values: dict[str, Any],
    effort_sign: float,
    measured: dict[str, Any],
    common: dict[str, Any],
) -> list[str]:
    """Merge one tool's measurement into the file at `path` (created if missing).

    `values` are dotted config paths in the frame of `effort_sign`; `measured` becomes the
    file's `measured.<tool>` block, `common` its top-level metadata (robot type, units).
    Returns notes for the user (a flipped sign, a recomputed threshold). Refuses to mix
    effort units.
    """
    import yaml

    data = read(path)
    old_meta = data.get("measured") or {}
    if old_meta.get("effort_units") not in (None, common["effort_units"]):
        raise ValueError(
            f"output={str(path)!r} holds a calibration in {old_meta['effort_units']}, this robot "
            f"reads {common['effort_units']}; expected a new path or a file of this sensor"
        )
    old = flatten(data.get("robot") or {})
    notes = []
    old_sign = old.get("effort_sign")
    if old_sign is not None and float(old_sign) != float(effort_sign):
        flipped = [k for k in SIGNED if k in old and k not in values]
        for key in flipped:
            old[key] = -old[key]
        if flipped:
            notes.append(
                f"effort_sign changes from {old_sign:+g} to {effort_sign:+g}: flipped "
                f"{', '.join(flipped)} already in the file"
            )
        if OFFSET in flipped and SIGMA in old and THRESHOLD not in values:
            n_sigma = float((old_meta.get("noise") or {}).get("n_sigma", MIN_N_SIGMA))
            old[THRESHOLD] = recommended_threshold(old[OFFSET], old[SIGMA], n_sigma)
            notes.append(f"recomputed {THRESHOLD} = {old[THRESHOLD]:g} for the flipped offset")
    merged = {**old, **values, "effort_sign": int(effort_sign)}
    unknown = sorted(set(merged) - set(CALIBRATED))
    if unknown:
        raise ValueError(f"cannot write {', '.join(unknown)}: accepted: {', '.join(CALIBRATED)}")
    meta = {k: v for k, v in old_meta.items() if not isinstance(v, dict)}
    meta.update(common)
    meta["by"] = ", ".join(sorted({*str(old_meta.get("by", "")).split(", "), tool} - {""}))
    blocks = {k: v for k, v in old_meta.items() if isinstance(v, dict)}
    blocks[tool.removeprefix("dsgrasp-calibrate-")] = measured
    out = {"measured": {**meta, **blocks}, "robot": nest(merged)}
    header = (
        "# Effort calibration of one arm (lerobot_dsgrasp/gripper/calibration.py). Name it in\n"
        "# the robot config: --robot.effort_calibration=<this file>. Values under robot: fill\n"
        "# the fields the config leaves at a default; explicit values win. Signed levels are\n"
        "# in the frame of effort_sign. Written by dsgrasp-calibrate-noise / -alpha.\n"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.dump(out, Dumper=_dumper(), sort_keys=False, width=100)
    path.write_text(header + text)
    return notes


def _dumper():
    """A safe YAML dumper writing lists inline and mappings as blocks."""
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    def inline(dumper, value):
        return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=True)

    Dumper.add_representer(list, inline)
    return Dumper


def apply(control, values: dict[str, Any]):
    """A copy of `control` with the calibration's control.* values set (the floor report:
    what a robot whose fields are at their defaults runs once it loads the file)."""
    import dataclasses

    det = {k.split(".")[-1]: v for k, v in values.items() if k.startswith("control.detector.")}
    adm = {k.split(".")[-1]: v for k, v in values.items() if k.startswith("control.admitted.")}
    top = {
        k.split(".", 1)[1]: v
        for k, v in values.items()
        if k.startswith("control.") and k.count(".") == 1
    }
    return dataclasses.replace(
        control,
        detector=dataclasses.replace(control.detector, **det),
        admitted=dataclasses.replace(control.admitted, **adm),
        **top,
    )
