"""The contact detector's and the stiffness fit's config blocks (`control.detector`,
`control.fit`), and the bounds that refuse absurd values with their reason."""

from __future__ import annotations

from dataclasses import dataclass

from .detector import BASELINES, ContactDetector
from .frozen import stuck_ticks_for
from .stiffness_fit import StiffnessFit
from .validation import (
    check_finite,
    check_types,
    require_choice,
    require_in_range,
    require_int_in_range,
    require_optional,
)

# Upper bounds that say what a value means, so an absurd one is refused with the reason:
# the SO-101's jaw opens about 100 mm; a jaw closing faster than 100 mm/s cannot stop within a
# 20 ms tick of contact; stiffer than 1e8 N/m compresses less than the encoder resolves; 1e9
# effort units is far past any sensor's range (Feetech loads top out at 1000; 1e9 is what
# dsgrasp-calibrate-noise sets as a threshold no reading reaches).
MAX_DIAMETER_MM = 150.0
MAX_SPEED_MM_S = 100.0
SPEED_WHY = "mm/s; faster cannot stop within a tick of contact"
MAX_STIFFNESS = 1e8
MAX_EFFORT = 1e9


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
    # Resolution of the reading (1 for Feetech load units; 0 = continuous): sets stuck_ticks
    # (control/frozen.py: a live quantised reading repeats by chance, the more the smaller
    # its noise against the quantum).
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
        check_types(self, DetectorConfig, "detector.")
        require_in_range("detector.threshold", self.threshold, 0.0, MAX_EFFORT, "effort units")
        require_int_in_range("detector.n_warm", self.n_warm, 1, 1000)
        require_int_in_range("detector.n_persist", self.n_persist, 1, 100)
        require_choice("detector.baseline", self.baseline, BASELINES)
        require_optional(
            require_int_in_range, "detector.slow_window_ticks", self.slow_window_ticks, 1, 10**6
        )
        require_in_range("detector.noise_sigma", self.noise_sigma, 0.0, MAX_EFFORT, "effort units")
        require_in_range(
            "detector.free_closing_offset",
            self.free_closing_offset,
            -MAX_EFFORT,
            MAX_EFFORT,
            "effort units",
        )
        require_in_range(
            "detector.effort_quantum", self.effort_quantum, 0.0, MAX_EFFORT, "effort units", False
        )
        require_optional(require_int_in_range, "detector.stuck_ticks", self.stuck_ticks, 2, 10000)
        require_optional(
            require_in_range, "detector.rest_level", self.rest_level, -MAX_EFFORT, MAX_EFFORT
        )
        require_optional(
            require_in_range, "detector.rest_allowance", self.rest_allowance, 0.0, MAX_EFFORT
        )
        if (self.rest_level is None) != (self.rest_allowance is None):
            raise ValueError(
                f"detector.rest_level={self.rest_level!r} and detector.rest_allowance="
                f"{self.rest_allowance!r} are invalid: give both (a calibrated rest level and "
                "how far a baseline may be from it) or neither"
            )
        check_finite(self, DetectorConfig, "detector.")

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
        check_types(self, StiffnessFitConfig, "fit.")
        require_int_in_range("fit.min_samples", self.min_samples, 3, 100000)
        require_in_range("fit.min_travel_mm", self.min_travel_mm, 0.0, MAX_DIAMETER_MM, "mm")
        require_in_range("fit.max_rel_se", self.max_rel_se, 0.0, 10.0)
        check_finite(self, StiffnessFitConfig, "fit.")

    def build(self) -> StiffnessFit | None:
        if not self.enabled:
            return None
        return StiffnessFit(self.min_samples, self.min_travel_mm * 1e-3, self.max_rel_se)
