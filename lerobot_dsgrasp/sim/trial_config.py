"""What defines one simulated trial (paper sections 4.1 and 4.3): `TrialConfig` and its checks.

Building a `TrialConfig` validates every field and the controller it implies (at the
strictest cube a seed may draw), so a sweep fails on a bad grid point before any trial runs.
Nothing here imports MuJoCo: `sim.trial.run_trial` runs a config on the scene.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_dsgrasp.control import (
    EPSILON_MAX,
    HOLD_LAWS,
    ControllerConfig,
    DetectorConfig,
    GraspController,
)
from lerobot_dsgrasp.control.detector import BASELINES
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_choice,
    require_in_range,
    require_int_at_least,
    require_int_in_range,
    require_optional,
)

from .effort import get_preset

CONTROL_PERIOD_S = 0.02
METHODS = ("strain", "fixed_low", "fixed_high")
EFFORT_PRESETS = ("paper", "feetech")
PAPER_DIAMETERS_MM = (35.0, 40.0, 45.0)
MAX_K = 1e6  # N/m: MuJoCo's soft contact is stable to about this at the scene's 2 ms step
MAX_TICKS = 100_000  # a phase of 2000 s at 50 Hz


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

    def __post_init__(self) -> None:
        check_types(self, TrialConfig)
        require_choice("method", self.method, METHODS)
        require_choice("hold_law", self.hold_law, HOLD_LAWS)
        require_choice("baseline", self.baseline, BASELINES)
        require_in_range("risk", self.risk, 0.0, 0.5, "a per-grasp probability")
        require_choice("effort_preset", self.effort_preset, EFFORT_PRESETS)
        require_in_range("epsilon_pct", self.epsilon_pct, 0.0, EPSILON_MAX * 100, "%")
        require_in_range("k_n_per_m", self.k_n_per_m, 0.0, MAX_K, "N/m")
        if self.diameter_mm is not None:
            require_in_range(
                "diameter_mm", self.diameter_mm, 30.0, 50.0, "mm, or null: 35/40/45 drawn", False
            )
        require_int_at_least("seed", self.seed, 0)
        require_in_range("v_close_mm_s", self.v_close_mm_s, 0.0, 50.0, "mm/s")
        if self.v_persist_mm_s is not None:
            require_in_range(
                "v_persist_mm_s", self.v_persist_mm_s, 0.0, self.v_close_mm_s, "mm/s, <= v_close"
            )
        require_in_range("k_min_n_per_m", self.k_min_n_per_m, 0.0, MAX_K, "N/m")
        require_in_range("k_max_n_per_m", self.k_max_n_per_m, 0.0, MAX_K, "N/m")
        if self.k_max_n_per_m < self.k_min_n_per_m:
            raise ValueError(
                f"k_max_n_per_m={self.k_max_n_per_m!r} is invalid: expected a stiffness >= "
                f"k_min_n_per_m={self.k_min_n_per_m!r}"
            )
        require_in_range("cube_mass_kg", self.cube_mass_kg, 0.0, 1.0, "kg")
        require_in_range("friction", self.friction, 0.0, 100.0)
        require_in_range("table_friction", self.table_friction, 0.0, 100.0, "", False)
        require_in_range("slip_tolerance_mm", self.slip_tolerance_mm, 0.0, 1000.0, "mm")
        require_in_range("settled_speed_mm_s", self.settled_speed_mm_s, 0.0, 1000.0, "mm/s")
        require_in_range("noise_margin_sigma", self.noise_margin_sigma, 0.0, 10.0, "sigma", False)
        require_optional(
            require_in_range, "kp_mm_s_per_pct", self.kp_mm_s_per_pct, 0.0, 100.0, "mm/s per %"
        )
        require_optional(require_in_range, "v_slow_mm_s", self.v_slow_mm_s, 0.0, 50.0, "mm/s")
        require_optional(
            require_in_range, "opening_mm", self.opening_mm, 0.0, 30.0, "mm of free travel"
        )
        require_optional(
            require_in_range, "f_th_effort", self.f_th_effort, 0.0, 1e6, "effort units", False
        )
        for name in ("timeout_ticks", "lift_ticks", "top_hold_ticks"):
            require_int_in_range(name, getattr(self, name), 1, MAX_TICKS)
        # strain at stop is the median of the last 10 hold ticks
        require_int_in_range("hold_ticks", self.hold_ticks, 10, MAX_TICKS)
        require_in_range("lift_height_mm", self.lift_height_mm, 0.0, 150.0, "mm")
        require_in_range("damage_strain_pct", self.damage_strain_pct, 0.0, 100.0, "%")
        require_int_in_range("damage_ticks", self.damage_ticks, 1, MAX_TICKS)
        if self.model_path is not None and not Path(self.model_path).expanduser().is_file():
            raise ValueError(
                f"model_path={self.model_path!r} is not a file: expected an MJCF of the SO-101, "
                "or null for the Menagerie model of so101-nexus"
            )
        check_finite(self, TrialConfig)
        # The controller's own checks (v_slow <= v_close, kp against one-tick overshoot, the
        # floor when allow_below_floor is off) at the strictest cube a seed may draw, so a
        # sweep fails before its first trial instead of in every one of them.
        try:
            build_controller(
                self, min(PAPER_DIAMETERS_MM) if self.diameter_mm is None else self.diameter_mm
            )
        except ValueError as err:
            raise err from None  # names its field (epsilon_pct=... is below the floor)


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
    ccfg = ControllerConfig(
        method=cfg.method,
        epsilon_pct=cfg.epsilon_pct,
        diameter_mm=diameter_mm,
        k_min_n_per_m=cfg.k_min_n_per_m,
        k_max_n_per_m=cfg.k_max_n_per_m,
        alpha=preset.alpha,
        detector=DetectorConfig(
            threshold=preset.threshold,
            n_warm=10,
            n_persist=3,
            baseline=cfg.baseline,
            noise_sigma=preset.sigma,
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
