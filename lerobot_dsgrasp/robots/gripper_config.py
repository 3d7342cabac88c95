"""Moved to lerobot_dsgrasp.gripper.config; this alias stays for one release."""

from lerobot_dsgrasp.gripper.config import DsgraspGripperConfig, hardware_control_defaults

__all__ = ["DsgraspGripperConfig", "hardware_control_defaults"]
