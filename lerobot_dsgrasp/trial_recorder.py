"""Moved to lerobot_dsgrasp.hardware.recorder; this alias stays for one release."""

from lerobot_dsgrasp.hardware.recorder import DatasetRecorder

__all__ = ["DatasetRecorder"]
