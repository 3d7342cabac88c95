"""Gripper position (LeRobot's 0-100 units) to jaw gap, and back for velocity commands.

The STS3215 gripper reports an encoder angle, normalised by LeRobot to 0-100 over the range
recorded at calibration. The controller needs the jaw gap in metres, and its closing velocity
(m/s) has to become a goal-position increment. A rotating jaw's tip gap is not linear in the
angle over its whole travel, but over the few millimetres of a grasp it is; so the mapping is a
local linearisation around the grasp opening:

    gap_mm = gap_mm_per_rad * rad_per_unit * |pos - closed_pos|

- `closed_pos`: the gripper position at which the jaw faces touch (0 on a stock LeRobot
  SO-101 calibration, where the gripper closes toward 0).
- `rad_per_unit`: joint radians per gripper unit. None takes it from the calibration file's
  encoder range (range_max - range_min ticks over 100 units, 4096 ticks per turn); without a
  calibration it falls back to the SO-101 joint range of the Menagerie model (1.9199 rad).
- `gap_mm_per_rad`: tip-gap slope. 69 mm/rad is the slope of the SO-101 jaw measured in the
  MuJoCo scene around q = 0.33 rad (lerobot_dsgrasp.sim), i.e. near a 35-45 mm opening.

Only the slope matters for the strain law (it sets how far the goal moves per tick); the
offset matters for telemetry and for `diameter_mm: auto`, where a gap that over-reads the
true gap would make r_hat under-estimate: calibrate `closed_pos` before using auto.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lerobot_dsgrasp.control.validation import check_finite, check_types, require_in_range

ENCODER_TICKS_PER_TURN = 4096
# Menagerie SO-101 gripper joint range [-0.1745, 1.7453] rad, spread over 0-100 units.
DEFAULT_RAD_PER_UNIT = (1.7453 + 0.1745) / 100.0
DEFAULT_GAP_MM_PER_RAD = 69.0


@dataclass
class JawGeometry:
    """Linearised jaw-gap mapping; see the module docstring for the meaning of each field."""

    closed_pos: float = 0.0
    rad_per_unit: float | None = None
    gap_mm_per_rad: float = DEFAULT_GAP_MM_PER_RAD

    def __post_init__(self) -> None:
        check_types(self, JawGeometry, "jaw.")
        require_in_range("jaw.closed_pos", self.closed_pos, 0.0, 100.0, "gripper units", False)
        if self.rad_per_unit is not None:
            # 100 units span the encoder's range: more than 0.1 rad per unit is > 1.6 turns
            require_in_range("jaw.rad_per_unit", self.rad_per_unit, 0.0, 0.1, "rad per unit")
        require_in_range("jaw.gap_mm_per_rad", self.gap_mm_per_rad, 0.0, 1000.0, "mm/rad")
        check_finite(self, JawGeometry, "jaw.")

    @property
    def close_dir(self) -> float:
        """-1 when closing lowers the position (closed end at 0), +1 when it raises it."""
        return -1.0 if self.closed_pos < 50.0 else 1.0

    def resolved(self, encoder_span_ticks: int | None) -> ResolvedJaw:
        """Fix rad_per_unit, from the calibration's encoder span when not configured."""
        if self.rad_per_unit is not None:
            rpu = self.rad_per_unit
        elif encoder_span_ticks:
            rpu = encoder_span_ticks * 2.0 * math.pi / ENCODER_TICKS_PER_TURN / 100.0
        else:
            rpu = DEFAULT_RAD_PER_UNIT
        return ResolvedJaw(self.closed_pos, self.close_dir, self.gap_mm_per_rad * 1e-3 * rpu)


@dataclass(frozen=True)
class ResolvedJaw:
    closed_pos: float
    close_dir: float
    m_per_unit: float

    @property
    def units_per_m(self) -> float:
        return 1.0 / self.m_per_unit

    def gap_m(self, pos: float) -> float:
        return abs(pos - self.closed_pos) * self.m_per_unit
