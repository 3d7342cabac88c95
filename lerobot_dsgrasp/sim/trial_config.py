"""What defines one simulated trial (paper sections 4.1 and 4.3): `TrialConfig` and its checks.

Building a `TrialConfig` validates every field and the controller it implies (at the
strictest cube a seed may draw), so a sweep fails on a bad grid point before any trial runs.
Nothing here imports MuJoCo: `sim.trial.run_trial` runs a config on the scene.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from lerobot_dsgrasp.control import HOLD_LAWS, ControllerConfig, DetectorConfig, GraspController
from lerobot_dsgrasp.control.detector import BASELINES

from .effort import get_preset

CONTROL_PERIOD_S = 0.02
METHODS = ("strain", "fixed_low", "fixed_high")
EFFORT_PRESETS = ("paper", "feetech")
PAPER_DIAMETERS_MM = (35.0, 40.0, 45.0)


def _is_number(value: Any) -> bool:
    return (
        isinstance(value, int | float | np.number)
        and not isinstance(value, bool)
        and bool(np.isfinite(value))
    )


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
    # The close (ControllerConfig's defaults): v_close to the first threshold crossing, then
    # v_persist to the latch; None runs v_close to the latch (the paper's main sweep).
    v_close_mm_s: float = 4.0
    v_persist_mm_s: float | None = 0.2
    # "budget" (the certified hold law) or the paper's "paper"; the baseline estimator of
    # the detector ("median", or the paper's "mean"); the certificate's per-grasp risk.
    hold_law: str = "budget"
    baseline: str = "median"
    risk: float = 1e-4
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
    # None: the control core's defaults (ControllerConfig).
    kp_mm_s_per_pct: float | None = None
    v_slow_mm_s: float | None = None
    # hold_law paper only: hold this many warm-up noise sigmas below epsilon
    noise_margin_sigma: float = 0.0

    # Object and scene.
    cube_mass_kg: float = 0.05
    friction: float = 5.0
    table_friction: float = 0.0  # see GraspScene: a frictionless support, both pads equal

    # Protocol (paper 4.1 / 4.3), in 50 Hz control ticks.
    # Free jaw travel before contact; None: enough for the warm-up plus 10 ticks at v_close.
    opening_mm: float | None = None
    timeout_ticks: int = 500
    hold_ticks: int = 20
    lift_height_mm: float = 60.0
    lift_ticks: int = 75
    top_hold_ticks: int = 50

    # Metrics (paper 4.3).
    damage_strain_pct: float = 1.5
    damage_ticks: int = 5
    slip_tolerance_mm: float = 5.0
    settled_speed_mm_s: float = 5.0

    # The sensor against what the controller is told (1.0 each: told the truth, the preset's).
    # The sensor's true noise is the preset's sigma x noise_scale, its contact threshold at
    # the same multiple of sigma (as a calibration sets it). The controller is told a noise
    # of the true sigma x told_sigma_factor (< 1: the sensor is noisier than it thinks, so its
    # floor and hold net are too small) and divides by alpha x told_alpha_factor while the
    # plant keeps the preset's alpha (> 1: forces read low; the certificate allows up to
    # k / k_min, paper 3.4).
    noise_scale: float = 1.0
    told_sigma_factor: float = 1.0
    told_alpha_factor: float = 1.0

    def __post_init__(self) -> None:
        _require(self.method in METHODS, "method", self.method, " | ".join(METHODS))
        _require(self.hold_law in HOLD_LAWS, "hold_law", self.hold_law, " | ".join(HOLD_LAWS))
        _require(self.baseline in BASELINES, "baseline", self.baseline, " | ".join(BASELINES))
        _require(
            _is_number(self.risk) and 0 < self.risk <= 0.5,
            "risk",
            self.risk,
            "a probability in (0, 0.5]",
        )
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
        for name in (
            "k_min_n_per_m",
            "k_max_n_per_m",
            "cube_mass_kg",
            "friction",
            "slip_tolerance_mm",
            "settled_speed_mm_s",
        ):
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
        _require(
            np.isfinite(self.noise_margin_sigma) and self.noise_margin_sigma >= 0,
            "noise_margin_sigma",
            self.noise_margin_sigma,
            "a finite value >= 0",
        )
        for name in ("kp_mm_s_per_pct", "v_slow_mm_s"):
            value = getattr(self, name)
            if value is not None:
                _require(np.isfinite(value) and value > 0, name, value, "None or a value > 0")
        if self.opening_mm is not None:
            _require(
                np.isfinite(self.opening_mm) and 0 < self.opening_mm <= 30,
                "opening_mm",
                self.opening_mm,
                "None or a free travel in (0, 30] mm",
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
        for name in ("noise_scale", "told_sigma_factor", "told_alpha_factor"):
            value = getattr(self, name)
            _require(
                _is_number(value) and 0.1 <= value <= 10.0, name, value, "a factor in [0.1, 10]"
            )
        # The controller's own checks (v_slow <= v_close, kp against one-tick overshoot, the
        # floor when allow_below_floor is off) at the strictest cube a seed may draw, so a
        # sweep fails before its first trial instead of in every one of them.
        try:
            build_controller(
                self, min(PAPER_DIAMETERS_MM) if self.diameter_mm is None else self.diameter_mm
            )
        except ValueError as err:
            raise ValueError(f"TrialConfig.{err}") from None


@functools.lru_cache(maxsize=4096)  # a generator costs ~0.3 ms; a sweep asks per trial
def draw_diameter_mm(seed: int) -> float:
    """The cube side a seed draws from PAPER_DIAMETERS_MM (same for every k, eps and method)."""
    rng = np.random.default_rng([int(seed), _STREAM_DIAMETER])
    return PAPER_DIAMETERS_MM[int(rng.integers(len(PAPER_DIAMETERS_MM)))]


# Seed streams: the cube size (here) and the effort noise (sim.trial) draw independently.
_STREAM_DIAMETER = 0


def build_controller(cfg: TrialConfig, diameter_mm: float) -> GraspController:
    """The control core's controller for this trial, unchanged, fed the trial's D."""
    preset = get_preset(cfg.effort_preset)
    overrides: dict[str, Any] = {}
    if cfg.kp_mm_s_per_pct is not None:
        overrides["kp_mm_s_per_pct"] = cfg.kp_mm_s_per_pct
    if cfg.v_slow_mm_s is not None:
        overrides["v_slow_mm_s"] = cfg.v_slow_mm_s
    alpha, threshold, sigma = preset.alpha, preset.threshold, preset.sigma
    if cfg.told_alpha_factor != 1.0:
        alpha = alpha * cfg.told_alpha_factor
    if cfg.noise_scale != 1.0:
        threshold, sigma = threshold * cfg.noise_scale, sigma * cfg.noise_scale
    if cfg.told_sigma_factor != 1.0:
        sigma = sigma * cfg.told_sigma_factor
    ccfg = ControllerConfig(
        method=cfg.method,
        epsilon_pct=cfg.epsilon_pct,
        diameter_mm=diameter_mm,
        k_min_n_per_m=cfg.k_min_n_per_m,
        k_max_n_per_m=cfg.k_max_n_per_m,
        alpha=alpha,
        detector=DetectorConfig(
            threshold=threshold,
            n_warm=10,
            n_persist=3,
            baseline=cfg.baseline,
            noise_sigma=sigma,
            effort_quantum=preset.quantum,
        ),
        hold_law=cfg.hold_law,
        risk=cfg.risk,
        v_close_mm_s=cfg.v_close_mm_s,
        v_persist_mm_s=cfg.v_persist_mm_s,
        f_th_effort=preset.f_th_effort if cfg.f_th_effort is None else cfg.f_th_effort,
        control_period_s=CONTROL_PERIOD_S,
        timeout_ticks=cfg.timeout_ticks,
        close_during_warmup=True,  # sim: baseline during early free closing (paper 3.1)
        allow_below_floor=cfg.allow_below_floor,
        noise_margin_sigma=cfg.noise_margin_sigma,
        **overrides,
    )
    with warnings.catch_warnings():
        # below-floor epsilons are the point of some sweep rows; the result records it
        warnings.simplefilter("ignore")
        return ccfg.build()
