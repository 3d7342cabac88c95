"""Config of the real SO-101 follower with the dsgrasp gripper (`--robot.type=so101_dsgrasp`).

It carries every field of LeRobot's SO follower (port, cameras, use_degrees, PID gains,
max_relative_target, num_read_retries, ...), so the same flags work, plus the gripper
controller. Calibration is the inner SOFollower's: `id` and `calibration_dir` point at the
file `lerobot-calibrate --robot.type=so101_follower --robot.id=<id>` wrote, by default
~/.cache/huggingface/lerobot/calibration/robots/so_follower/<id>.json.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.robots.config import RobotConfig
from lerobot.robots.so_follower.config_so_follower import SOFollowerConfig

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_in_range,
    require_int_in_range,
)
from lerobot_dsgrasp.gripper.calibration import check_units
from lerobot_dsgrasp.gripper.config import (
    DsgraspGripperConfig,
    hardware_control_defaults,
    sensor_fields,
)
from lerobot_dsgrasp.gripper.jaw import JawGeometry

# What LeRobot's SOFollower.configure() hard-codes for the gripper.
logger = logging.getLogger(__name__)

LEROBOT_MAX_TORQUE_LIMIT = 500
LEROBOT_PROTECTION_CURRENT = 250
LEROBOT_OVERLOAD_TORQUE = 25
# Present_Load is sign-magnitude with the sign at bit 10: |load| <= 1023 by construction,
# and the servo's own scale tops out at 1000 (0.1 % duty); anything above is a bad read.
MAX_ABS_LOAD = 1000.0
MAX_READ_RETRIES = 10
# max_relative_target: a goal step in the motor's units (degrees, or -100..100 / 0..100)
MAX_STEP_WHY = "a goal step in motor units; 360 degrees is no limit at all"
MOTORS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")


def check_max_relative_target(value) -> None:
    """None, a finite step > 0 for every motor, or one per motor name (LeRobot's semantics:
    the largest goal step away from the present position, in the motor's units)."""
    if value is None:
        return
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(MOTORS))
        if unknown:
            raise ValueError(
                f"max_relative_target={value!r} is invalid: {unknown} are not motors; expected "
                f"keys among {', '.join(MOTORS)}"
            )
        for motor, step in value.items():
            require_in_range(
                f"max_relative_target={value!r}: {motor}", step, 0.0, 360.0, MAX_STEP_WHY
            )
        return
    require_in_range("max_relative_target", value, 0.0, 360.0, MAX_STEP_WHY)


@RobotConfig.register_subclass("so101_dsgrasp")
@dataclass(kw_only=True)
class SO101DsgraspConfig(RobotConfig, SOFollowerConfig, DsgraspGripperConfig):
    control: ControllerConfig = field(default_factory=hardware_control_defaults)
    jaw: JawGeometry = field(default_factory=JawGeometry)
    # +1 if Present_Load rises while the jaw squeezes (the stock SO-101 gripper), -1 if
    # your servo reports squeezing as negative. Check: close on an object with
    # controller=off and watch gripper.effort.
    effort_sign: float = 1.0
    # Gripper protection registers LeRobot hard-codes (EPROM; LeRobot writes its values at
    # every connect, and these right after it where they differ).
    gripper_max_torque_limit: int = LEROBOT_MAX_TORQUE_LIMIT  # 0.1 percent of max torque
    gripper_protection_current: int = LEROBOT_PROTECTION_CURRENT  # 6.5 mA units
    gripper_overload_torque: int = LEROBOT_OVERLOAD_TORQUE  # percent of max torque once overloaded

    def __post_init__(self) -> None:
        check_types(self)  # LeRobot's fields too: a None gain would fail at connect
        if isinstance(self.calibration_dir, str):  # LeRobot's Robot wants a Path
            self.calibration_dir = Path(self.calibration_dir).expanduser()
        super().__post_init__()
        cal = self._resolve_sensor(
            {**sensor_fields(hardware_control_defaults()), "effort_sign": 1.0}
        )
        if cal is not None:
            check_units(cal, "load units", "robot.type", "so101_dsgrasp")
        self._validate_gripper()
        if self.effort_sign not in (1, -1):
            raise ValueError(f"effort_sign={self.effort_sign!r} is invalid: expected 1 or -1")
        require_in_range("gripper_max_torque_limit", self.gripper_max_torque_limit, 0, 1000)
        require_in_range("gripper_protection_current", self.gripper_protection_current, 0, 1000)
        require_in_range("gripper_overload_torque", self.gripper_overload_torque, 0, 100)
        for name in (
            "gripper_max_torque_limit",
            "gripper_protection_current",
            "gripper_overload_torque",
        ):
            require_int_in_range(name, getattr(self, name), 1, 1000)
        for name in ("position_p_coefficient", "position_i_coefficient", "position_d_coefficient"):
            require_int_in_range(name, getattr(self, name), 0, 255)  # one-byte registers
        gain = self.control.tracking.gain_per_tick
        if gain is not None and gain * 4 != self.position_p_coefficient:
            raise ValueError(  # the servo-tracking cue reads the force through P's gain
                f"control.tracking.gain_per_tick={gain!r} is invalid with position_p_coefficient="
                f"{self.position_p_coefficient}: the STS3215's duty is P / 4 load units per raw "
                f"tick of error; expected {self.position_p_coefficient / 4:g} (or null: no cue)"
            )
        if gain is None and self.controller == "strain":
            # a YAML `control:` block that leaves `tracking` out turns the cue off too
            logger.warning(
                "control.tracking.gain_per_tick is null: the hidden-contact cue is off, so a "
                "reading that hides a contact squeezes to the net (docs/method.md section 3); "
                "set control.tracking.gain_per_tick: %g to keep it",
                self.position_p_coefficient / 4,
            )
        # every retry is one more bus round trip inside the same 20 ms control tick
        require_int_in_range("num_read_retries", self.num_read_retries, 0, MAX_READ_RETRIES)
        if not self.port.strip():
            raise ValueError("port='' is invalid: expected the arm's serial port (/dev/ttyACM0)")
        check_max_relative_target(self.max_relative_target)
        check_finite(self)
        # Build once so a bad controller config (epsilon below the floor, kp too high, ...)
        # fails here, at construction, with the field named.
        jaw = self.jaw.resolved(None)
        self.make_gate(
            close_dir=jaw.close_dir, units_per_m=jaw.units_per_m, closed_pos=jaw.closed_pos
        )
