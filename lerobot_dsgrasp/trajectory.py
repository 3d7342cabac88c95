"""Moved to lerobot_dsgrasp.sim.trajectory; this alias stays for one release."""

from lerobot_dsgrasp.sim.trajectory import min_jerk

__all__ = ["min_jerk"]
