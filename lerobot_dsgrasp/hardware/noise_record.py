"""The noise measurement as the calibration file records it (dsgrasp-calibrate-noise).

The file's format is gripper/calibration.py's; hardware/calibration_file.py merges this
tool's fields with what dsgrasp-calibrate-alpha wrote. Which effort_sign the file carries:
a squeeze (the alpha tool) decides over a free-closing offset, a clear offset over the
robot's current sign (hardware/noise_calibration.py's docstring says why).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from lerobot_dsgrasp.control import DetectorConfig

from . import calibration_file as cf

# `result` below is noise_calibration.NoiseResult; read by its fields only, since
# noise_calibration imports this module (no import cycle, tests/test_layout.py).
TOOL = "dsgrasp-calibrate-noise"


def file_sign(result, existing: dict) -> tuple[float, list[str]]:
    """The effort_sign to write, and why. A squeeze (dsgrasp-calibrate-alpha, in the file
    already) decides over a free-closing offset; a clear offset decides over the robot's
    current sign; with neither the file's (or the robot's) sign stays."""
    meta = existing.get("measured") or {}
    current = (existing.get("robot") or {}).get("effort_sign")
    observed = result.robot_sign * result.sign_observed
    if "alpha" in meta and current is not None:
        notes = []
        if observed and observed != current:
            notes.append(
                f"warning: free closing reads {observed:+g} but the squeeze of "
                f"dsgrasp-calibrate-alpha read effort_sign={current:+g}; kept the squeeze's sign "
                "(free closing on this servo loads against a squeeze: check with a squeeze)"
            )
        return float(current), notes
    if observed:
        return float(observed), []
    return float(current if current is not None else result.robot_sign), []


def write_calibration(path: Path, result, detector: DetectorConfig | None = None) -> list[str]:
    """Update (or create) the calibration file at `path` with this measurement; the full
    measurement goes into <path>.noise.json beside it. Returns notes for the user."""
    path = Path(path)
    sign, notes = file_sign(result, cf.read(path))
    values = result.values(sign / result.robot_sign)
    if detector is not None:
        values["control.detector.n_warm"] = int(detector.n_warm)
        values["control.detector.n_persist"] = int(detector.n_persist)
    measured = {
        "at": result.measured_at,
        "speeds_mm_s": [float(s.speed_mm_s) for s in result.speeds],
        "closings_per_speed": int(result.speeds[0].n_closings),
        "sigma_per_speed": [round(float(s.sigma), 4) for s in result.speeds],
        "offset_per_speed": [round(float(s.offset), 4) for s in result.speeds],
        "sigma_rest": round(float(result.sigma_rest), 4),
        "rest_spread": round(float(result.rest_spread), 4),
        "n_rest_groups": len(result.rest_groups),
        "n_sigma": float(result.n_sigma),
        "offset_se": round(float(result.offset_se), 4),
        "sign": "observed" if result.sign_observed else "not determined (offset within noise)",
        "measured_with_effort_sign": int(result.robot_sign),
    }
    common = {"robot_type": result.robot_type, "effort_units": result.units}
    notes += cf.update(
        path, tool=TOOL, values=values, effort_sign=sign, measured=measured, common=common
    )
    path.with_suffix(".noise.json").write_text(
        json.dumps(dataclasses.asdict(result), indent=2, default=float) + "\n"
    )
    return notes


def load_calibration(path: str | Path) -> DetectorConfig:
    """The detector settings of a calibration file (its robot.control.detector block)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"noise calibration {str(path)!r} is not a file")
    try:
        data = yaml.safe_load(path.read_text())
        return DetectorConfig(**data["robot"]["control"]["detector"])
    except (yaml.YAMLError, KeyError, TypeError) as e:
        raise ValueError(
            f"noise calibration {str(path)!r} is not valid ({type(e).__name__}: {e}); expected "
            "robot.control.detector with threshold, n_warm, n_persist"
        ) from None
