"""The detector's and the stiffness fit's configuration (draccus dataclasses, YAML-able),
nested in ControllerConfig as `detector` and `fit`; validated in __post_init__ as config.py's."""

from __future__ import annotations

from dataclasses import dataclass

from .detector import BASELINES, ContactDetector
from .guard import stuck_ticks_for
from .stiffness_fit import StiffnessFit
from .validation import (
    require_choice,
    require_in_range,
    require_int_in_range,
    require_non_negative,
    require_optional,
    require_positive,
)


@dataclass
class DetectorConfig:
    """Contact detection (paper 3.1) and the sensor it reads; effort units are the sensor's."""

    threshold: float = 0.0099  # dI_th: 3.3 sigma of the paper preset's 0.003 A noise
    n_warm: int = 10
    n_persist: int = 3
    # I0 from the warm-up samples: "median" (one spike cannot move it) or the paper's "mean".
    baseline: str = "median"
    # The free-closing effort noise (standard deviation), as dsgrasp-calibrate-noise measures
    # it; the certified floor and the strain budget are stated for this sigma.
    noise_sigma: float = 0.003
    # Free-closing level minus the rest level (signed; hardware, baseline at rest): a reading
    # below rest while closing delays the latch by that much force.
    free_closing_offset: float = 0.0
    # Resolution of the reading (1 for Feetech load units; 0 = continuous): sets stuck_ticks.
    effort_quantum: float = 0.0
    # Exact repeats of the effort that mean a frozen sensor; None: derived from noise_sigma
    # and effort_quantum for a false alarm below 1e-6 per tick.
    stuck_ticks: int | None = None
    # The slow window (from the first threshold crossing to the latch) closes again after
    # this many ticks with no crossing, so a noise crossing in the air does not crawl the rest
    # of the approach. None: the ticks in which the slow close raises the force at k_min by
    # 6 sigma (in contact the force keeps rising, so a window that long and quiet is not a
    # contact); the certified floor counts a window that closes anyway as a failure.
    slow_window_ticks: int | None = None
    # The calibrated rest level and how far from it a baseline may be (both or neither).
    rest_level: float | None = None
    rest_allowance: float | None = None

    def __post_init__(self) -> None:
        require_positive("detector.threshold", self.threshold, "effort units")
        require_int_in_range("detector.n_warm", self.n_warm, 1, 1000)
        require_int_in_range("detector.n_persist", self.n_persist, 1, 100)
        require_choice("detector.baseline", self.baseline, BASELINES)
        require_optional(
            require_int_in_range, "detector.slow_window_ticks", self.slow_window_ticks, 1, 10**6
        )
        require_positive("detector.noise_sigma", self.noise_sigma, "effort units")
        require_in_range(
            "detector.free_closing_offset",
            self.free_closing_offset,
            -1e6,
            1e6,
            "effort units",
        )
        require_non_negative("detector.effort_quantum", self.effort_quantum, "effort units")
        require_optional(require_int_in_range, "detector.stuck_ticks", self.stuck_ticks, 2, 10000)
        require_optional(require_in_range, "detector.rest_level", self.rest_level, -1e6, 1e6)
        require_optional(require_positive, "detector.rest_allowance", self.rest_allowance)
        if (self.rest_level is None) != (self.rest_allowance is None):
            raise ValueError(
                f"detector.rest_level={self.rest_level!r} and detector.rest_allowance="
                f"{self.rest_allowance!r} are invalid: give both (a calibrated rest level and "
                "how far a baseline may be from it) or neither"
            )

    def build(self, window_ticks: int = 10**6) -> ContactDetector:
        return ContactDetector(
            self.threshold, self.n_warm, self.n_persist, self.baseline, window_ticks
        )

    @property
    def resolved_stuck_ticks(self) -> int:
        if self.stuck_ticks is not None:
            return self.stuck_ticks
        return stuck_ticks_for(self.noise_sigma, self.effort_quantum)


@dataclass
class StiffnessFitConfig:
    """Online Hookean fit with acceptance gate (paper 3.2); off by default, as in the paper."""

    enabled: bool = False
    min_samples: int = 5
    min_travel_mm: float = 0.5
    max_rel_se: float = 0.1  # accept when the slope's standard error is <= 10 percent of it

    def __post_init__(self) -> None:
        require_int_in_range("fit.min_samples", self.min_samples, 3, 100000)
        require_positive("fit.min_travel_mm", self.min_travel_mm, "mm")
        require_positive("fit.max_rel_se", self.max_rel_se)

    def build(self) -> StiffnessFit | None:
        if not self.enabled:
            return None
        return StiffnessFit(self.min_samples, self.min_travel_mm * 1e-3, self.max_rel_se)
