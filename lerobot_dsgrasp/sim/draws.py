"""What a seed draws for one trial of the realistic preset: the object (family, size, mass,
pad and table friction), where it starts between the jaws, and how fast it is lifted.

Each quantity comes from a range field of `TrialConfig`; a range left at None keeps the fixed
value (the paper preset's), so the paper preset draws exactly what it drew before. The draws
use their own seed stream, independent of the effort noise and of the paper's size draw, and
do not depend on k, epsilon or the method: the same seed is the same object and the same lift
for every controller, which is what makes the laws comparable trial by trial.

Pure numpy; no MuJoCo. Sources of the ranges are in docs/results.md (realistic section).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .trial_config import TrialConfig

BAR_ASPECT = 1.6  # a bar's length / D when bar_aspect_range is None
START_CLEARANCE_M = 20e-6  # the paper preset's start: 20 um off the fixed pad
_STREAM_REALISM = 2  # 0: the paper's size draw, 1: the effort noise


@dataclass(frozen=True)
class TrialDraw:
    """One trial's object and motion (units in the names; mass in kg)."""

    diameter_mm: float
    shape: str  # cube | bar
    length_mm: float  # across the jaws (= D for a cube)
    mass_kg: float
    friction: float  # pad-object
    table_friction: float
    opening_m: float  # how much wider than the object the jaws start
    start_clearance_m: float  # object to fixed pad at the start (the push distance)
    lift_ticks: int


def object_volume_m3(shape: str, diameter_m: float, length_m: float) -> float:
    return diameter_m * diameter_m * (length_m if shape == "bar" else diameter_m)


def draw(
    cfg: TrialConfig,
    *,
    diameter_mm: float,
    auto_opening_m: float,
    warmup_travel_m: float,
    lift_ticks_for_accel: Callable[[float], int],
) -> TrialDraw:
    """The draw of `cfg.seed`.

    diameter_mm: the paper's per-seed draw or the fixed D (used when `diameter_range_mm` is
    None); auto_opening_m: the opening when `opening_mm` is None; warmup_travel_m: the free
    closing the controller needs before it can detect contact (a random start leaves at least
    this much); lift_ticks_for_accel: peak acceleration -> lift ticks (sim/motion.py).
    """
    rng = np.random.default_rng([int(cfg.seed), _STREAM_REALISM])

    def uniform(bounds: list[float] | None, fixed: float) -> float:
        # one draw per quantity whether or not it is used, so a new range never shifts others
        u = float(rng.random())
        if bounds is None:
            return float(fixed)
        return float(bounds[0] + u * (bounds[1] - bounds[0]))

    d_mm = uniform(cfg.diameter_range_mm, diameter_mm)
    bar = float(rng.random()) < 0.5 if cfg.object_shape == "mixed" else cfg.object_shape == "bar"
    aspect = uniform(cfg.bar_aspect_range, BAR_ASPECT)
    length_mm = d_mm * aspect if bar else d_mm
    density = uniform(cfg.density_range_kg_m3, 0.0)
    shape = "bar" if bar else "cube"
    if cfg.density_range_kg_m3 is None:
        mass = cfg.cube_mass_kg
    else:
        mass = density * object_volume_m3(shape, d_mm * 1e-3, length_mm * 1e-3)
    friction = uniform(cfg.friction_range, cfg.friction)
    table_friction = uniform(cfg.table_friction_range, cfg.table_friction)
    u_open = float(rng.random())
    if cfg.opening_range_mm is not None:
        lo, hi = cfg.opening_range_mm
        opening = (lo + u_open * (hi - lo)) * 1e-3
    else:
        opening = auto_opening_m if cfg.opening_mm is None else cfg.opening_mm * 1e-3
    u_start = float(rng.random())
    clearance = START_CLEARANCE_M
    if cfg.random_start:
        # anywhere in the free travel that leaves the warm-up before the moving pad arrives
        clearance += u_start * max(0.0, opening - warmup_travel_m - START_CLEARANCE_M)
    accel = uniform(cfg.lift_accel_range_m_s2, 0.0)
    ticks = cfg.lift_ticks if cfg.lift_accel_range_m_s2 is None else lift_ticks_for_accel(accel)
    return TrialDraw(
        diameter_mm=d_mm,
        shape=shape,
        length_mm=length_mm,
        mass_kg=float(mass),
        friction=friction,
        table_friction=table_friction,
        opening_m=opening,
        start_clearance_m=clearance,
        lift_ticks=int(ticks),
    )
