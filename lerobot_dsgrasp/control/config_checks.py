"""The checks a ControllerConfig runs when it is parsed (control/config.py's __post_init__).

Each names the field, the value and what is accepted, so a bad YAML or CLI value fails where
the user wrote it. Kept apart from config.py, which says what a config means and builds the
controller from it.
"""

from __future__ import annotations

from .approach import SERVO_ACCEL_MM_S2
from .detector_config import MAX_DIAMETER_MM, MAX_EFFORT, MAX_SPEED_MM_S, MAX_STIFFNESS, SPEED_WHY
from .spec import EPSILON_MAX
from .strain import HOLD_LAWS
from .validation import (
    check_finite,
    check_types,
    require_choice,
    require_in_range,
    require_int_in_range,
    require_optional,
)

METHODS = ("strain", "fixed_low", "fixed_high")
AUTO = "auto"


def check_controller_config(cfg) -> None:  # a ControllerConfig (config.py imports this)
    """Validate (and normalise diameter_mm: a number, or AUTO) a parsed ControllerConfig."""
    check_types(cfg, type(cfg))
    require_choice("method", cfg.method, METHODS)
    require_in_range("epsilon_pct", cfg.epsilon_pct, 0.0, EPSILON_MAX * 100, "%")
    if isinstance(cfg.diameter_mm, str):
        if cfg.diameter_mm.strip().lower() != AUTO:
            try:
                cfg.diameter_mm = float(cfg.diameter_mm)
            except ValueError:
                raise ValueError(
                    f"diameter_mm={cfg.diameter_mm!r} is invalid: expected a size in mm "
                    f"> 0 or 'auto'"
                ) from None
        else:
            cfg.diameter_mm = AUTO
    # the tolerance of a fixed D (auto mode declares min_diameter_mm..max_diameter_mm)
    tol_max, tol_why = MAX_DIAMETER_MM, "mm (unused in auto mode)"
    if cfg.diameter_mm != AUTO:
        require_in_range("diameter_mm", cfg.diameter_mm, 0.0, MAX_DIAMETER_MM, "mm, or 'auto'")
        tol_max = 0.5 * cfg.diameter_mm
        tol_why = f"mm, at most half of diameter_mm={cfg.diameter_mm:g}"
    require_in_range(
        "diameter_tolerance_mm", cfg.diameter_tolerance_mm, 0.0, tol_max, tol_why, False
    )
    require_in_range("min_diameter_mm", cfg.min_diameter_mm, 0.0, MAX_DIAMETER_MM, "mm")
    require_in_range("max_diameter_mm", cfg.max_diameter_mm, 0.0, MAX_DIAMETER_MM, "mm")
    if cfg.max_diameter_mm < cfg.min_diameter_mm:
        raise ValueError(
            f"max_diameter_mm={cfg.max_diameter_mm!r} is invalid: expected >= "
            f"min_diameter_mm ({cfg.min_diameter_mm:g})"
        )
    require_in_range("k_min_n_per_m", cfg.k_min_n_per_m, 0.0, MAX_STIFFNESS, "N/m")
    require_in_range("k_max_n_per_m", cfg.k_max_n_per_m, 0.0, MAX_STIFFNESS, "N/m")
    if cfg.k_max_n_per_m < cfg.k_min_n_per_m:
        raise ValueError(
            f"k_max_n_per_m={cfg.k_max_n_per_m!r} is invalid: expected >= k_min_n_per_m "
            f"({cfg.k_min_n_per_m:g})"
        )
    require_in_range("alpha", cfg.alpha, 0.0, MAX_EFFORT, "effort units per newton")
    require_choice("hold_law", cfg.hold_law, HOLD_LAWS)
    require_in_range("risk", cfg.risk, 0.0, 0.5, "per-grasp probability")
    require_in_range("v_close_mm_s", cfg.v_close_mm_s, 0.0, MAX_SPEED_MM_S, SPEED_WHY)
    require_in_range("v_release_mm_s", cfg.v_release_mm_s, 0.0, MAX_SPEED_MM_S, SPEED_WHY, False)
    if cfg.v_persist_mm_s is not None:
        require_in_range(
            "v_persist_mm_s", cfg.v_persist_mm_s, 0.0, cfg.v_close_mm_s, "mm/s, <= v_close"
        )
    if cfg.method != "strain":
        require_in_range("v_slow_mm_s", cfg.v_slow_mm_s, 0.0, cfg.v_close_mm_s, "mm/s, <= v_close")
    else:
        require_in_range("v_slow_mm_s", cfg.v_slow_mm_s, 0.0, MAX_SPEED_MM_S, SPEED_WHY)
    if cfg.v_push_mm_s is not None:
        require_in_range("v_push_mm_s", cfg.v_push_mm_s, 0.0, MAX_SPEED_MM_S, SPEED_WHY)
    require_in_range("push_drift_sigmas", cfg.push_drift_sigmas, 0.0, 10.0, "sigma", False)
    if cfg.v_approach_mm_s is not None:
        require_in_range(
            "v_approach_mm_s", cfg.v_approach_mm_s, cfg.v_close_mm_s, MAX_SPEED_MM_S,
            f"mm/s, from v_close_mm_s ({cfg.v_close_mm_s:g}); {SPEED_WHY}", False,
        )  # fmt: skip
    require_in_range(
        "approach_accel_mm_s2", cfg.approach_accel_mm_s2, 0.0, SERVO_ACCEL_MM_S2,
        "mm/s^2; the STS3215 as LeRobot sets it brakes the jaw at about that, a plan that "
        "brakes harder leaves the jaw running past its goal",
    )  # fmt: skip
    require_in_range("f_th_effort", cfg.f_th_effort, 0.0, MAX_EFFORT, "effort units", False)
    require_in_range("kp_mm_s_per_pct", cfg.kp_mm_s_per_pct, 0.0, MAX_SPEED_MM_S, "mm/s per %")
    require_in_range("control_period_s", cfg.control_period_s, 0.0, 1.0, "s")
    require_in_range("commit_speed_fraction", cfg.commit_speed_fraction, 0.0, 1.0)
    require_int_in_range("timeout_ticks", cfg.timeout_ticks, 1, 10**6)
    require_in_range("noise_margin_sigma", cfg.noise_margin_sigma, 0.0, 10.0, "sigma", False)
    if cfg.noise_margin_sigma > 0 and cfg.hold_law != "paper":
        raise ValueError(
            f"noise_margin_sigma={cfg.noise_margin_sigma!r} is invalid with hold_law="
            f"{cfg.hold_law!r}: it belongs to hold_law='paper' (the budget law bounds the "
            "strain geometrically); set hold_law: paper or noise_margin_sigma: 0"
        )
    require_int_in_range("hold_window_ticks", cfg.hold_window_ticks, 1, 10000)
    require_in_range("hold_window_z", cfg.hold_window_z, 0.0, 10.0, "sigma", False)
    require_int_in_range("relief_window_ticks", cfg.relief_window_ticks, 1, 1000)
    require_in_range("relief_max_open_pct", cfg.relief_max_open_pct, 0.0, 20.0, "%", False)
    if cfg.relief_min_window_ticks is not None:  # the shortest run tested: 1..N
        n = cfg.relief_window_ticks
        require_int_in_range("relief_min_window_ticks", cfg.relief_min_window_ticks, 1, n)
    require_int_in_range("second_look_ticks", cfg.second_look_ticks, 0, 10000)
    require_in_range("jaw_slope_error", cfg.jaw_slope_error, 0.0, 0.99, "fraction", False)
    require_in_range("goal_resolution_mm", cfg.goal_resolution_mm, 0.0, 10.0, "mm", False)
    require_optional(
        require_in_range, "net_tolerance_mm", cfg.net_tolerance_mm, 0.0, 100.0, "mm", False
    )
    cfg.tracking.check_tick(cfg.goal_resolution_mm)
    lag_ms = cfg.admitted.servo_lag_ms
    if cfg.tracking.gain_per_tick is not None and cfg.tracking.lag_s * 1e3 < lag_ms:
        # the cue's free lead is v_close times its lag: a servo the certificate admits as
        # slower leads its goal by more closing free, and the cue would read that as a force
        raise ValueError(
            f"tracking.lag_s={cfg.tracking.lag_s!r} is invalid with admitted.servo_lag_ms="
            f"{lag_ms!r}: the tracking cue's lag must cover the servo's admitted one; expected "
            f"tracking.lag_s >= {lag_ms / 1e3:g}"
        )
    check_finite(cfg, type(cfg))
