"""Moved to lerobot_dsgrasp.gripper.gate; this alias stays for one release."""

from lerobot_dsgrasp.gripper.gate import (
    ACTION_MODES,
    CONTROLLERS,
    OPEN_STALL_WARN_TICKS,
    GripperFaultError,
    GripperGate,
    build_controller,
    logger,
)

__all__ = [
    "ACTION_MODES",
    "CONTROLLERS",
    "OPEN_STALL_WARN_TICKS",
    "GripperFaultError",
    "GripperGate",
    "build_controller",
    "logger",
]
