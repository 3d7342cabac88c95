"""Moved to lerobot_dsgrasp.sim.plant; this alias stays for one release."""

from lerobot_dsgrasp.sim.plant import HookeanPlant

__all__ = ["HookeanPlant"]
