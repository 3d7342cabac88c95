"""What defines one simulated trial (paper sections 4.1 and 4.3): `TrialConfig` and its checks.

Building a `TrialConfig` validates every field and the controller it implies (at the
strictest cube a seed may draw), so a sweep fails on a bad grid point before any trial runs.
Nothing here imports MuJoCo: `sim.trial.run_trial` runs a config on the scene.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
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

from .contact import CONTACT_SETTINGS
from .effort import get_preset

CONTROL_PERIOD_S = 0.02
METHODS = ("strain", "fixed_low", "fixed_high")
EFFORT_PRESETS = ("paper", "feetech")
PAPER_DIAMETERS_MM = (35.0, 40.0, 45.0)
MAX_K = 1e6  # N/m: MuJoCo's soft contact is stable to about this at the scene's 2 ms step
MAX_TICKS = 100_000  # a phase of 2000 s at 50 Hz
OBJECT_FAMILIES = ("cube", "bar", "mixed")  # mixed: cube or bar, half each, per seed
# Accepted bounds of each range field (unit in the name).
RANGE_BOUNDS: dict[str, tuple[float, float]] = {
    "diameter_range_mm": (30.0, 50.0),
    "density_range_kg_m3": (50.0, 3000.0),
    "friction_range": (0.05, 10.0),
    "table_friction_range": (0.0, 2.0),
    "opening_range_mm": (0.5, 30.0),
    "lift_accel_range_m_s2": (0.01, 20.0),
    "bar_aspect_range": (1.0, 3.0),
}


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
    # None: the Menagerie SO-101 vendored in sim/assets/; else an MJCF of the same arm.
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
    # budget law: push on after a latch wider than the object (the control core's v_push);
    # False: abort such a close (LATCH_GAP), the behaviour before the push-through
    push_through: bool = True
    # budget law: the effort drift a push's bound allows for, sigmas (None: the control core's)
    push_drift_sigmas: float | None = None
    # the budget law's fast free-space approach (control.v_approach_mm_s); None: off
    v_approach_mm_s: float | None = None
    approach_impact_cap: bool = True  # control.approach_impact_cap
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

    # Realism (docs/results.md, realistic section): every default keeps the paper preset's
    # scene; configs/sweep/realistic.yaml turns them on. Ranges are [low, high], drawn
    # uniformly per seed (sim/draws.py), the same object and lift for every controller.
    contact: str = "paper"  # friction settings by name, sim/contact.py CONTACT_SETTINGS
    object_shape: str = "cube"  # cube | bar (a D x 1.6 D x D box across the jaws) | mixed
    bar_aspect_range: list[float] | None = None  # a bar's length / D (None: 1.6)
    diameter_range_mm: list[float] | None = None  # None: diameter_mm (or the paper's three)
    density_range_kg_m3: list[float] | None = None  # mass = density x volume (None: cube_mass_kg)
    friction_range: list[float] | None = None  # pad-object friction (None: friction)
    table_friction_range: list[float] | None = None  # None: table_friction
    opening_range_mm: list[float] | None = None  # jaws this much wider than D (None: opening_mm)
    # The object anywhere between the jaws (leaving the warm-up's free closing), so the moving
    # pad pushes it across the table first; False: 20 um off the fixed pad (the paper preset).
    random_start: bool = False
    lift_accel_range_m_s2: list[float] | None = None  # lift's peak acceleration (None: lift_ticks)
    shake_cycles: int = 0  # cycles of wrist_flex at the top, before the top hold (0: none)
    shake_amplitude_deg: float = 6.0
    shake_frequency_hz: float = 2.0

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
                "or null for the Menagerie model shipped with this package"
            )
        for name in ("noise_scale", "told_sigma_factor", "told_alpha_factor"):
            require_in_range(name, getattr(self, name), 0.1, 10.0, "a factor", False)
        _check_realism(self)
        check_finite(self, TrialConfig)
        # The controller's own checks (v_slow <= v_close, kp against one-tick overshoot, the
        # floor when allow_below_floor is off) at the strictest cube a seed may draw, so a
        # sweep fails before its first trial instead of in every one of them.
        if self.diameter_range_mm is not None:
            strictest = float(self.diameter_range_mm[0])
        else:
            strictest = min(PAPER_DIAMETERS_MM) if self.diameter_mm is None else self.diameter_mm
        try:
            build_controller(self, strictest)
        except ValueError as err:
            raise err from None  # names its field (epsilon_pct=... is below the floor)


def _require(ok: bool, name: str, value: Any, accepted: str) -> None:
    if not ok:
        raise ValueError(f"{name}={value!r} is invalid: expected {accepted}")


def check_range(name: str, value: Any) -> None:
    """A [low, high] pair inside the field's bounds, or None."""
    if value is None:
        return
    lo_ok, hi_ok = RANGE_BOUNDS[name]
    ok = (
        isinstance(value, list | tuple)
        and len(value) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        and all(math.isfinite(v) for v in value)
        and lo_ok <= value[0] <= value[1] <= hi_ok
    )
    if not ok:
        raise ValueError(
            f"{name}={value!r} is invalid: expected null or [low, high] with "
            f"{lo_ok:g} <= low <= high <= {hi_ok:g}"
        )


def _check_realism(self: TrialConfig) -> None:
    """The realism fields' checks (the paper preset leaves them at their defaults)."""
    _require(
        self.contact in CONTACT_SETTINGS, "contact", self.contact, " | ".join(CONTACT_SETTINGS)
    )
    _require(
        self.object_shape in OBJECT_FAMILIES,
        "object_shape",
        self.object_shape,
        " | ".join(OBJECT_FAMILIES),
    )
    for name in RANGE_BOUNDS:
        check_range(name, getattr(self, name))
    _require(isinstance(self.random_start, bool), "random_start", self.random_start, "a bool")
    _require(
        isinstance(self.shake_cycles, int) and 0 <= self.shake_cycles <= 20,
        "shake_cycles",
        self.shake_cycles,
        "an integer in [0, 20]",
    )
    _require(
        np.isfinite(self.shake_amplitude_deg) and 0 < self.shake_amplitude_deg <= 45,
        "shake_amplitude_deg",
        self.shake_amplitude_deg,
        "an angle in (0, 45] degrees",
    )
    _require(
        np.isfinite(self.shake_frequency_hz) and 0 < self.shake_frequency_hz <= 10,
        "shake_frequency_hz",
        self.shake_frequency_hz,
        "a frequency in (0, 10] Hz",
    )


@functools.lru_cache(maxsize=4096)  # a generator costs ~0.3 ms; a sweep asks per trial
def draw_diameter_mm(seed: int) -> float:
    """The cube side a seed draws from PAPER_DIAMETERS_MM (same for every k, eps and method)."""
    rng = np.random.default_rng([int(seed), _STREAM_DIAMETER])
    return PAPER_DIAMETERS_MM[int(rng.integers(len(PAPER_DIAMETERS_MM)))]


# Seed streams: the cube size (here) and the effort noise (sim.trial) draw independently.
_STREAM_DIAMETER = 0


# The TrialConfig fields the controller is built from. `_controller_config` sees these alone
# (a field it reads and this list lacks fails loudly, not from a stale cache).
_CONTROLLER_FIELDS = (
    "effort_preset", "kp_mm_s_per_pct", "v_slow_mm_s", "told_alpha_factor", "noise_scale",
    "told_sigma_factor", "method", "epsilon_pct", "k_min_n_per_m", "k_max_n_per_m", "baseline",
    "hold_law", "risk", "v_close_mm_s", "v_persist_mm_s", "f_th_effort", "timeout_ticks",
    "allow_below_floor", "noise_margin_sigma", "push_through", "push_drift_sigmas",
    "v_approach_mm_s", "approach_impact_cap",
)  # fmt: skip


# Checking a ControllerConfig costs about 0.2 ms, as much as 6 ticks of a trial, and a grid
# repeats each one for every seed. A cached config is only read: build() makes a new
# controller from it every time.
@functools.lru_cache(maxsize=1024)
def _controller_config(
    key: tuple[tuple[str, Any, type], ...], diameter_mm: float
) -> ControllerConfig:
    cfg = SimpleNamespace(**{name: value for name, value, _ in key})
    preset = get_preset(cfg.effort_preset)
    overrides: dict[str, Any] = {}
    if cfg.kp_mm_s_per_pct is not None:
        overrides["kp_mm_s_per_pct"] = cfg.kp_mm_s_per_pct
    if cfg.v_slow_mm_s is not None:
        overrides["v_slow_mm_s"] = cfg.v_slow_mm_s
    if not cfg.push_through:
        overrides["v_push_mm_s"] = None
    if cfg.push_drift_sigmas is not None:
        overrides["push_drift_sigmas"] = cfg.push_drift_sigmas
    if cfg.v_approach_mm_s is not None:
        overrides["v_approach_mm_s"] = cfg.v_approach_mm_s
        overrides["approach_impact_cap"] = cfg.approach_impact_cap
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
            # the drive's friction offset while closing: inside a baseline taken while closing,
            # so a still jaw reads that much lower (the push's bound raises its samples there)
            free_closing_offset=preset.closing_offset,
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
    return ccfg


def build_controller(cfg: TrialConfig, diameter_mm: float) -> GraspController:
    """The control core's controller for this trial, unchanged, fed the trial's D."""
    # with each value's type: 1 == 1.0 == True must not share an entry
    key = tuple((name, v, type(v)) for name in _CONTROLLER_FIELDS for v in (getattr(cfg, name),))
    ccfg = _controller_config(key, diameter_mm)
    with warnings.catch_warnings():
        # below-floor epsilons are the point of some sweep rows; the result records it
        warnings.simplefilter("ignore")
        return ccfg.build()
