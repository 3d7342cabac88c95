"""The grasp controller a gate runs for a robot config's `controller`, and the goal on the
bus's raw grid (both plain Python on the control core)."""

from __future__ import annotations

import dataclasses
import math
import warnings

from lerobot_dsgrasp.control import ControllerConfig, GraspController


def build_controller(control: ControllerConfig, controller: str) -> GraspController:
    """The controller for `controller` (the robot config's choice), from the embedded config.

    `off` still runs a strain controller, as an observer: its command is ignored, so the
    telemetry shows what the strain estimate would have been. It may sit below the floor.
    """
    if controller == "off":
        # the paper's estimator (its law, its mean baseline): an observer never aborts, and
        # nothing it does reaches the jaw
        shadow = dataclasses.replace(
            control,
            method="strain",
            hold_law="paper",
            detector=dataclasses.replace(control.detector, baseline="mean"),
            allow_below_floor=True,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return shadow.build()
    return dataclasses.replace(control, method=controller).build()


def toward_open(goal: float, grid: tuple[float, float], close_dir: float) -> float:
    """The goal on the bus's raw grid (raw = a * goal + b), rounded toward open, nudged so
    that the bus's own int() lands on that tick and not the one below."""
    a, b = grid
    raw = a * goal + b
    up = a * -close_dir > 0.0  # does opening raise the raw value?
    tick = math.ceil(raw - 1e-9) if up else math.floor(raw + 1e-9)
    # int() truncates toward zero: aim a hair on the far side of the tick from zero
    return (tick + math.copysign(1e-6, tick) - b) / a if tick else (1e-6 - b) / a
