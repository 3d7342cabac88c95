"""Moved to lerobot_dsgrasp.gripper.jaw; this alias stays for one release."""

from lerobot_dsgrasp.gripper.jaw import (
    DEFAULT_GAP_MM_PER_RAD,
    DEFAULT_RAD_PER_UNIT,
    ENCODER_TICKS_PER_TURN,
    JawGeometry,
    ResolvedJaw,
)

__all__ = [
    "DEFAULT_GAP_MM_PER_RAD",
    "DEFAULT_RAD_PER_UNIT",
    "ENCODER_TICKS_PER_TURN",
    "JawGeometry",
    "ResolvedJaw",
]
