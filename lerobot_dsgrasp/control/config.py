"""User-facing configuration of the controller (draccus dataclasses, YAML-able).

Field names carry their unit where it is not SI, as users and the paper speak them; build()
converts to the SI core once. Validation runs in __post_init__, so a bad YAML or CLI value
fails when the config is parsed, naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .controller import GraspController
from .detector import ContactDetector
from .fixed_force import FixedForceController
from .spec import EPSILON_MAX, GraspSpec
from .stiffness_fit import StiffnessFit
from .strain import StrainController
from .validation import (
    require_choice,
    require_in_range,
    require_int_at_least,
    require_non_negative,
    require_positive,
)

METHODS = ("strain", "fixed_low", "fixed_high")
AUTO = "auto"


@dataclass
class DetectorConfig:
    """Contact detection (paper 3.1); effort units are the sensor's own."""

    threshold: float = 0.0099  # dI_th: 3.3 sigma of the paper preset's 0.003 A noise
    n_warm: int = 10
    n_persist: int = 3

    def __post_init__(self) -> None:
        require_positive("detector.threshold", self.threshold, "effort units")
        require_int_at_least("detector.n_warm", self.n_warm, 1)
        require_int_at_least("detector.n_persist", self.n_persist, 1)

    def build(self) -> ContactDetector:
        return ContactDetector(self.threshold, self.n_warm, self.n_persist)


@dataclass
class StiffnessFitConfig:
    """Online Hookean fit with acceptance gate (paper 3.2); off by default, as in the paper."""

    enabled: bool = False
    min_samples: int = 5
    min_travel_mm: float = 0.5
    max_rel_se: float = 0.1  # accept when the slope's standard error is <= 10 percent of it

    def __post_init__(self) -> None:
        require_int_at_least("fit.min_samples", self.min_samples, 2)
        require_positive("fit.min_travel_mm", self.min_travel_mm, "mm")
        require_positive("fit.max_rel_se", self.max_rel_se)

    def build(self) -> StiffnessFit | None:
        if not self.enabled:
            return None
        return StiffnessFit(self.min_samples, self.min_travel_mm * 1e-3, self.max_rel_se)


@dataclass
class ControllerConfig:
    """Everything a grasp controller needs; defaults are the paper's simulation preset."""

    method: str = "strain"  # strain | fixed_low | fixed_high
    epsilon_pct: float = 1.5
    # float, or "auto": take D from the jaw gap at the contact latch (see GraspSpec)
    diameter_mm: float | str = 40.0
    min_diameter_mm: float = 35.0  # smallest object expected; sets the floor check in auto mode
    k_min_n_per_m: float = 2000.0
    k_max_n_per_m: float = 10000.0
    alpha: float = 0.025  # effort units per newton
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    v_close_mm_s: float = 5.0
    v_release_mm_s: float = 0.0
    v_persist_mm_s: float | None = None  # slow-persistence refinement (paper 6.3); None = off
    v_slow_mm_s: float = 1.0  # fixed-force baselines after the first crossing
    f_th_effort: float = 0.10  # fixed_high: F_th * alpha, effort units above contact
    # strain-law gain, mm/s of closing per percent of strain error; low enough that effort noise
    # ratchets the hold little (docs/method.md, "noise ratchet")
    kp_mm_s_per_pct: float = 2.0
    control_period_s: float = 0.02
    commit_speed_fraction: float = 0.05
    timeout_ticks: int = 500
    close_during_warmup: bool = True  # False on hardware: baseline at rest before motion
    fit: StiffnessFitConfig = field(default_factory=StiffnessFitConfig)
    # hold this many warm-up noise sigmas (in r_hat) below epsilon; 0 = the paper's law
    noise_margin_sigma: float = 0.0
    allow_below_floor: bool = False  # True: an epsilon below the floor warns instead of failing

    def __post_init__(self) -> None:
        require_choice("method", self.method, METHODS)
        require_in_range("epsilon_pct", self.epsilon_pct, 0.0, EPSILON_MAX * 100, "%")
        if isinstance(self.diameter_mm, str):
            if self.diameter_mm.strip().lower() != AUTO:
                try:
                    self.diameter_mm = float(self.diameter_mm)
                except ValueError:
                    raise ValueError(
                        f"diameter_mm={self.diameter_mm!r} is invalid: expected a size in mm "
                        f"> 0 or 'auto'"
                    ) from None
            else:
                self.diameter_mm = AUTO
        if self.diameter_mm != AUTO:
            require_positive("diameter_mm", self.diameter_mm, "mm, or 'auto'")
        require_positive("min_diameter_mm", self.min_diameter_mm, "mm")
        require_positive("k_min_n_per_m", self.k_min_n_per_m, "N/m")
        require_positive("k_max_n_per_m", self.k_max_n_per_m, "N/m")
        if self.k_max_n_per_m < self.k_min_n_per_m:
            raise ValueError(
                f"k_max_n_per_m={self.k_max_n_per_m!r} is invalid: expected >= k_min_n_per_m "
                f"({self.k_min_n_per_m:g})"
            )
        require_positive("alpha", self.alpha, "effort units per newton")
        require_positive("v_close_mm_s", self.v_close_mm_s, "mm/s")
        require_non_negative("v_release_mm_s", self.v_release_mm_s, "mm/s")
        if self.v_persist_mm_s is not None:
            require_in_range(
                "v_persist_mm_s", self.v_persist_mm_s, 0.0, self.v_close_mm_s, "mm/s, <= v_close"
            )
        if self.method != "strain":
            require_in_range(
                "v_slow_mm_s", self.v_slow_mm_s, 0.0, self.v_close_mm_s, "mm/s, <= v_close"
            )
        require_non_negative("f_th_effort", self.f_th_effort, "effort units")
        require_positive("kp_mm_s_per_pct", self.kp_mm_s_per_pct, "mm/s per %")
        require_positive("control_period_s", self.control_period_s, "s")
        require_in_range("commit_speed_fraction", self.commit_speed_fraction, 0.0, 1.0)
        require_int_at_least("timeout_ticks", self.timeout_ticks, 1)
        require_non_negative("noise_margin_sigma", self.noise_margin_sigma)

    # -- conversions to the SI core ----------------------------------------------------------
    @property
    def epsilon(self) -> float:
        return self.epsilon_pct / 100.0

    @property
    def diameter_m(self) -> float | None:
        return None if self.diameter_mm == AUTO else self.diameter_mm * 1e-3

    @property
    def kp(self) -> float:
        """m/s per unit strain."""
        return self.kp_mm_s_per_pct * 1e-3 * 100.0

    def spec(self) -> GraspSpec:
        return GraspSpec(self.epsilon, self.diameter_m, self.k_min_n_per_m)

    def build(self) -> GraspController:
        """The controller this config describes (StrainController or FixedForceController)."""
        common = dict(
            alpha=self.alpha,
            v_close=self.v_close_mm_s * 1e-3,
            control_period_s=self.control_period_s,
            commit_speed_fraction=self.commit_speed_fraction,
            timeout_ticks=self.timeout_ticks,
            close_during_warmup=self.close_during_warmup,
            reference_diameter_m=self.min_diameter_mm * 1e-3,
        )
        detector = self.detector.build()
        if self.method == "strain":
            return StrainController(
                self.spec(),
                detector,
                kp=self.kp,
                k_max=self.k_max_n_per_m,
                v_release=self.v_release_mm_s * 1e-3,
                v_persist=None if self.v_persist_mm_s is None else self.v_persist_mm_s * 1e-3,
                fit=self.fit.build(),
                noise_margin_sigma=self.noise_margin_sigma,
                allow_below_floor=self.allow_below_floor,
                **common,
            )
        f_th_effort = 0.0 if self.method == "fixed_low" else self.f_th_effort
        return FixedForceController(
            self.spec(),
            detector,
            v_slow=self.v_slow_mm_s * 1e-3,
            f_th=f_th_effort / self.alpha,
            **common,
        )
