"""One simulated grasp-and-lift trial (paper sections 4.1 and 4.3).

`run_trial(TrialConfig(...)) -> TrialResult` is the unit the sweep is built from. A trial is
deterministic: the same config gives the same result bit for bit (the seed draws the cube
size when `diameter_mm` is None and the effort-noise sequence).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

METHODS = ("strain", "fixed_low", "fixed_high")
EFFORT_PRESETS = ("paper", "feetech")
PAPER_DIAMETERS_MM = (35.0, 40.0, 45.0)


def _require(ok: bool, name: str, value: Any, accepted: str) -> None:
    if not ok:
        raise ValueError(f"TrialConfig.{name}={value!r} is invalid; accepted: {accepted}")


@dataclass
class TrialConfig:
    """Everything that defines one trial. Units are in the field names where not SI."""

    method: str = "strain"
    epsilon_pct: float = 1.5
    k_n_per_m: float = 4000.0
    # None: drawn per seed from PAPER_DIAMETERS_MM (paper 4.1).
    diameter_mm: float | None = None
    seed: int = 0
    effort_preset: str = "paper"
    v_close_mm_s: float = 5.0
    # None disables the slow-persistence refinement (paper 6.3).
    v_persist_mm_s: float | None = None
    record_trace: bool = False
    # None: the Menagerie SO-101 shipped in so101-nexus; else an MJCF of the same arm.
    model_path: str | None = None

    # Controller priors (the operator's k_min and the stiffest object class k_max).
    k_min_n_per_m: float = 2000.0
    k_max_n_per_m: float = 10000.0
    # fixed_high stop, effort units above contact; None = the preset's value
    # (paper: 0.10 A, feetech: 25 load units).
    f_th_effort: float | None = None
    # The paper's eps = 0.3 % row lies below the detection floor on purpose.
    allow_below_floor: bool = True

    # Object and scene.
    cube_mass_kg: float = 0.05
    friction: float = 5.0
    table_friction: float = 0.3

    # Protocol (paper 4.1 / 4.3), in 50 Hz control ticks.
    timeout_ticks: int = 500
    hold_ticks: int = 20
    lift_height_mm: float = 60.0
    lift_ticks: int = 75
    top_hold_ticks: int = 50

    # Metrics (paper 4.3).
    damage_strain_pct: float = 1.5
    damage_ticks: int = 5

    def __post_init__(self) -> None:
        _require(self.method in METHODS, "method", self.method, " | ".join(METHODS))
        _require(
            self.effort_preset in EFFORT_PRESETS,
            "effort_preset",
            self.effort_preset,
            " | ".join(EFFORT_PRESETS),
        )
        _require(
            np.isfinite(self.epsilon_pct) and self.epsilon_pct > 0,
            "epsilon_pct",
            self.epsilon_pct,
            "a finite percentage > 0",
        )
        _require(
            np.isfinite(self.k_n_per_m) and self.k_n_per_m > 0,
            "k_n_per_m",
            self.k_n_per_m,
            "a finite stiffness > 0 N/m",
        )
        if self.diameter_mm is not None:
            _require(
                np.isfinite(self.diameter_mm) and 30.0 <= self.diameter_mm <= 50.0,
                "diameter_mm",
                self.diameter_mm,
                "None (drawn from 35/40/45) or a cube side in [30, 50] mm",
            )
        _require(
            isinstance(self.seed, int | np.integer) and self.seed >= 0,
            "seed",
            self.seed,
            "an integer >= 0",
        )
        _require(
            np.isfinite(self.v_close_mm_s) and 0 < self.v_close_mm_s <= 50,
            "v_close_mm_s",
            self.v_close_mm_s,
            "a closing speed in (0, 50] mm/s",
        )
        if self.v_persist_mm_s is not None:
            _require(
                np.isfinite(self.v_persist_mm_s) and 0 < self.v_persist_mm_s <= self.v_close_mm_s,
                "v_persist_mm_s",
                self.v_persist_mm_s,
                "None or a speed in (0, v_close_mm_s] mm/s",
            )
        for name in ("k_min_n_per_m", "k_max_n_per_m", "cube_mass_kg", "friction"):
            value = getattr(self, name)
            _require(np.isfinite(value) and value > 0, name, value, "a finite value > 0")
        _require(
            self.k_max_n_per_m >= self.k_min_n_per_m,
            "k_max_n_per_m",
            self.k_max_n_per_m,
            f"a stiffness >= k_min_n_per_m={self.k_min_n_per_m}",
        )
        _require(
            np.isfinite(self.table_friction) and self.table_friction >= 0,
            "table_friction",
            self.table_friction,
            "a finite value >= 0",
        )
        if self.f_th_effort is not None:
            _require(
                np.isfinite(self.f_th_effort) and self.f_th_effort >= 0,
                "f_th_effort",
                self.f_th_effort,
                "None or a finite effort >= 0",
            )
        for name in ("timeout_ticks", "lift_ticks", "top_hold_ticks"):
            value = getattr(self, name)
            _require(isinstance(value, int) and value >= 1, name, value, "an integer >= 1")
        _require(
            isinstance(self.hold_ticks, int) and self.hold_ticks >= 10,
            "hold_ticks",
            self.hold_ticks,
            "an integer >= 10 (strain at stop is the median of the last 10)",
        )
        _require(
            np.isfinite(self.lift_height_mm) and 0 < self.lift_height_mm <= 150,
            "lift_height_mm",
            self.lift_height_mm,
            "a lift in (0, 150] mm",
        )
        _require(
            np.isfinite(self.damage_strain_pct) and self.damage_strain_pct > 0,
            "damage_strain_pct",
            self.damage_strain_pct,
            "a percentage > 0",
        )
        _require(
            isinstance(self.damage_ticks, int) and self.damage_ticks >= 1,
            "damage_ticks",
            self.damage_ticks,
            "an integer >= 1",
        )


@dataclass
class TrialResult(TrialConfig):
    """The config's fields plus what the trial measured.

    Strains are percent. Ticks are 50 Hz control ticks counted from the start of closing;
    -1 means "never happened". Values that could not be measured (for example carried strain
    of a trial that timed out before the lift) are NaN.
    """

    cube_diameter_mm: float = float("nan")  # the D actually used (drawn when diameter_mm=None)
    success: bool = False
    strain_at_stop_pct: float = float("nan")
    carried_strain_pct: float = float("nan")
    damage: bool = False
    timeout: bool = False
    grip_force_n: float = float("nan")  # true pad-cube force at the end of closing
    closing_time_s: float = float("nan")
    contact_tick: int = -1
    commit_tick: int = -1
    peak_strain_pct: float = float("nan")
    cube_rise_mm: float = float("nan")
    gripper_rise_mm: float = float("nan")
    gap_change_mm: float = float("nan")
    cube_speed_top_mm_s: float = float("nan")
    n_faults: int = 0
    trace: dict[str, np.ndarray] | None = field(default=None, repr=False)

    def as_row(self) -> dict[str, Any]:
        """All fields but the trace, as plain Python scalars (None stays None)."""
        row: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "trace":
                continue
            value = getattr(self, f.name)
            if isinstance(value, np.generic):
                value = value.item()
            row[f.name] = value
        return row


def run_trial(cfg: TrialConfig) -> TrialResult:
    """Run one grasp-and-lift trial. Not implemented yet (contract only)."""
    raise NotImplementedError("run_trial lands in the next commit; the dataclasses are final")
