"""The effort calibration file a robot config names (`effort_calibration: <path>`).

dsgrasp-calibrate-noise and dsgrasp-calibrate-alpha write one YAML file per arm:

    measured:                  # what, where, in which units (not config fields)
      by: dsgrasp-calibrate-noise
      robot_type: so101_dsgrasp
      effort_units: load units
      ...
    robot:                     # fields of the robot config, by their config path
      effort_sign: 1
      control:
        alpha: 30.1            # a lower bound (dsgrasp-calibrate-alpha)
        detector:
          noise_sigma: 4.1
          threshold: 27.7
          free_closing_offset: 14.2
          rest_level: 1.0
          rest_allowance: 12.0
          effort_quantum: 1.0

A field takes the calibrated value only where the robot config still has a default
(`resolve_sensor_fields`): whatever the YAML or the command line set explicitly wins (an
explicit value equal to a default cannot be told from it, and is taken as the default). The
robot config logs what it took and what it kept.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Any

from lerobot_dsgrasp.control.admitted import AdmittedModel

logger = logging.getLogger(__name__)

# The admitted sensor and servo model (control/admitted.py) as dsgrasp-calibrate-noise
# measures it (hardware/noise_model.py); the confidence of sigma's bound is the config's.
ADMITTED_FIELDS = tuple(
    f"control.admitted.{f.name}"
    for f in dataclasses.fields(AdmittedModel)
    if f.name != "sigma_confidence"
)

# The fields a calibration may set, by their path in a dsgrasp robot config.
CALIBRATED = (
    "effort_sign",
    "effort_preset",
    "control.alpha",
    "control.detector.noise_sigma",
    "control.detector.threshold",
    "control.detector.free_closing_offset",
    "control.detector.rest_level",
    "control.detector.rest_allowance",
    "control.detector.effort_quantum",
    "control.detector.n_warm",
    "control.detector.n_persist",
    *ADMITTED_FIELDS,
)


@dataclasses.dataclass(frozen=True)
class EffortCalibration:
    path: str
    values: dict[str, Any]  # dotted config path -> value
    measured: dict[str, Any]


def load_effort_calibration(path: str | Path) -> EffortCalibration:
    """Read a calibration file; errors name the file and what was expected."""
    import yaml

    given = str(path)
    path = Path(path).expanduser()
    if not given.strip() or not path.is_file():
        raise ValueError(
            f"effort_calibration={given!r} is invalid: no such file; expected the YAML that "
            "dsgrasp-calibrate-noise or dsgrasp-calibrate-alpha wrote, or null"
        )
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ValueError(f"effort_calibration={str(path)!r} is not valid YAML: {e}") from None
    robot = data.get("robot") if isinstance(data, dict) else None
    if not isinstance(robot, dict):
        raise ValueError(
            f"effort_calibration={str(path)!r} is invalid: expected a 'robot:' block as "
            "dsgrasp-calibrate-noise writes it"
        )
    values = dict(_flatten(robot))
    unknown = sorted(set(values) - set(CALIBRATED))
    if unknown:
        raise ValueError(
            f"effort_calibration={str(path)!r} sets {', '.join(unknown)}, which a calibration "
            f"may not; accepted: {', '.join(CALIBRATED)}"
        )
    measured = data.get("measured") or {}
    return EffortCalibration(str(path), values, measured if isinstance(measured, dict) else {})


def resolve_sensor_fields(
    config: Any, sensor_defaults: dict[str, Any], cal: EffortCalibration | None
) -> None:
    """Fill the sensor fields the config still has at a default, in place.

    A field counts as unset when it equals ControllerConfig's class default (what draccus
    gives a field a YAML `control:` block leaves out) or this robot's sensor default. It
    then takes the calibration's value if the file has one, else the robot's sensor
    default (the real arm's Feetech units, the simulated preset's). Explicit values win.
    """
    from lerobot_dsgrasp.control import ControllerConfig

    class_defaults = ControllerConfig()
    values = {} if cal is None else cal.values
    taken, kept = [], []
    for key in dict.fromkeys([*sensor_defaults, *values]):
        parts = key.split(".")
        owner, ref = config, class_defaults
        for i, name in enumerate(parts[:-1]):
            owner = getattr(owner, name)
            if i > 0:  # parts[0] is "control" itself
                ref = getattr(ref, name)
        name = parts[-1]
        if not hasattr(owner, name):
            continue  # a field this robot does not have (effort_sign on the simulated arm)
        current = getattr(owner, name)
        unset = {sensor_defaults.get(key, _MISSING)}
        if parts[0] == "control":
            unset.add(getattr(ref, name))
        else:
            unset.add(_field_default(config, name))
        if key in values:
            if current in unset:
                setattr(owner, name, values[key])
                taken.append(f"{key}={values[key]!r}")
            elif current != values[key]:
                if key in ADMITTED_FIELDS and _admits_less(name, current, values[key]):
                    raise ValueError(
                        f"{key}={current!r} is invalid with effort_calibration={cal.path!r}: "
                        f"the arm measured {values[key]!r}, and the certificate must admit at "
                        f"least what was measured; expected {_at_least(name, values[key])} (or "
                        "leave the field out)"
                    )
                kept.append(f"{key}={current!r} (calibration: {values[key]!r})")
        elif current in unset and current != sensor_defaults[key]:
            setattr(owner, name, sensor_defaults[key])
    # The nested configs changed: validate them again with their new values.
    config.control.detector.__post_init__()
    config.control.__post_init__()
    if cal is not None:
        logger.info(
            "effort calibration %s: took %s%s",
            cal.path,
            ", ".join(taken) or "nothing",
            f"; kept the explicit {', '.join(kept)}" if kept else "",
        )


_MISSING = object()


def _admits_less(name: str, explicit: Any, measured: Any) -> bool:
    """Does an explicit admitted-model value cover less than the calibration measured? More
    drift, delay, lag, correlation or quantum admits more; for sigma_samples fewer samples
    do (a wider bound on sigma), and None (sigma exact) admits the least."""
    if name == "sigma_samples":
        return measured is not None and (explicit is None or explicit > measured)
    return explicit < measured


def _at_least(name: str, measured: Any) -> str:
    if name == "sigma_samples":
        return f"control.admitted.sigma_samples <= {measured!r}"
    return f"control.admitted.{name} >= {measured!r}"


def check_units(cal: EffortCalibration, units: str, field: str, value: str) -> None:
    """A calibration measured in other units than the robot's sensor cannot be applied."""
    measured = cal.measured.get("effort_units")
    if measured is not None and measured != units:
        raise ValueError(
            f"{field}={value!r} is invalid with effort_calibration={cal.path!r}: the "
            f"calibration was measured in {measured}, this sensor reads {units}; use the "
            f"matching {field} or calibrate again"
        )


def _field_default(config: Any, name: str) -> Any:
    for f in dataclasses.fields(config):
        if f.name == name:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
    return _MISSING


def _flatten(tree: dict, prefix: str = ""):
    for key, value in tree.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, path + ".")
        else:
            yield path, value
