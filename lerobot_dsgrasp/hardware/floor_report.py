"""The floor a calibrated configuration certifies at each closing speed, and the speed that
certifies the configured epsilon (what dsgrasp-calibrate-noise and -alpha print).

For the budget law (the default) the floor is the certified one of control/certificate.py,
exactly what `ControllerConfig.build().floor_parts()` returns: at k_min, the smallest declared
D, the worst contact phase, the calibrated sigma and offset, the jaw map's slope error and one
goal tick. For the paper's law it is the paper's floor (6.3) at k_min. Beside it, the paper's
formula at k_max, the value the paper reports.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from lerobot_dsgrasp.control import ControllerConfig, FloorParts, check_floor, detection_floor
from lerobot_dsgrasp.control.floor import speeds_for_floor

from .calibration_file import round_down


@dataclass
class FloorRow:
    speed_mm_s: float
    floor_k_min_pct: float  # the floor the controller checks epsilon against (binds at k_min)
    floor_k_max_pct: float  # the paper's formula at its evaluation point, k_max
    epsilon_ok: bool  # the configured epsilon is at or above that floor
    v_persist_mm_s: float | None = None  # the slow window's speed at this v_close
    parts: FloorParts | None = None  # the certified floor's parts (budget law)


def at_speed(control: ControllerConfig, threshold: float, v: float) -> ControllerConfig:
    """`control` closing at v (the slow window no faster than v) with this threshold."""
    vp = None if control.v_persist_mm_s is None else min(control.v_persist_mm_s, v)
    return dataclasses.replace(
        control,
        method="strain",
        v_close_mm_s=v,
        v_persist_mm_s=vp,
        allow_below_floor=True,
        detector=dataclasses.replace(control.detector, threshold=threshold),
    )


def floor_table(control: ControllerConfig, threshold: float, speeds: list[float]) -> list[FloorRow]:
    """The floor with this threshold at each closing speed (see the module docstring)."""
    d = control.reference_diameter_m
    rows = []
    for v in speeds:
        at_v = at_speed(control, threshold, v)
        vp = at_v.v_persist_mm_s
        common = dict(
            threshold=threshold,
            alpha=control.alpha,
            diameter_m=d,
            v_close=v * 1e-3,
            control_period_s=control.control_period_s,
            n_persist=control.detector.n_persist,
            v_persist=None if vp is None else vp * 1e-3,
        )
        parts = None
        if control.hold_law == "budget":
            parts = at_v.certificate().parts(d)
            floor = parts.total
        else:
            floor = detection_floor(k=control.k_min_n_per_m, **common)
        at_max = detection_floor(k=control.k_max_n_per_m, **common)
        rows.append(FloorRow(v, floor * 100, at_max * 100, control.epsilon >= floor, vp, parts))
    return rows


def speeds_for_epsilon(
    control: ControllerConfig, threshold: float, v_max_mm_s: float = 20.0
) -> tuple[float, float | None] | None:
    """The fastest (v_close, v_persist) in mm/s, at most v_max, certifying the configured
    epsilon; None if no speed does (the threshold and baseline terms alone are above it)."""
    if control.hold_law == "budget":
        fast = at_speed(control, threshold, max(v_max_mm_s, control.v_close_mm_s))
        found = speeds_for_floor(
            fast.certificate(), control.epsilon, control.reference_diameter_m,
            control.control_period_s,
        )  # fmt: skip
        if found is None:
            return None
        v_close, v_slow = found[0] * 1e3, found[1] * 1e3
        return v_close, (None if control.v_persist_mm_s is None else v_slow)
    check = check_floor(
        epsilon=control.epsilon,
        threshold=threshold,
        alpha=control.alpha,
        k_min=control.k_min_n_per_m,
        k_max=control.k_max_n_per_m,
        diameter_m=control.reference_diameter_m,
        v_close=control.v_close_mm_s * 1e-3,
        control_period_s=control.control_period_s,
        n_persist=control.detector.n_persist,
    )
    if check.v_close_needed is None:
        return None
    return min(check.v_close_needed * 1e3, v_max_mm_s), None


def speed_for_epsilon(control: ControllerConfig, threshold: float) -> float | None:
    """The fastest closing speed (mm/s) whose floor is at the configured epsilon."""
    found = speeds_for_epsilon(control, threshold)
    return None if found is None else found[0]


def describe(rows: list[FloorRow], control: ControllerConfig, found) -> list[str]:
    """The table and the suggestion as printed lines."""
    law = "certified (budget law)" if control.hold_law == "budget" else "paper's (6.3)"
    d = control.reference_diameter_m * 1e3
    lines = [
        f"{law} floor at k_min={control.k_min_n_per_m:g} N/m, D={d:g} mm, alpha="
        f"{control.alpha:.4g}, threshold={control.detector.threshold:.4g}, sigma="
        f"{control.detector.noise_sigma:.4g}, risk "
        f"{control.risk:g}; the paper's formula at k_max={control.k_max_n_per_m:g} beside it:",
        f"{'v_close':>8} {'v_slow':>7} {'floor k_min':>12} {'paper k_max':>12}  "
        f"epsilon {control.epsilon_pct:g} %",
    ]
    for r in rows:
        slow = "-" if r.v_persist_mm_s is None else f"{r.v_persist_mm_s:g}"
        lines.append(
            f"{r.speed_mm_s:>8g} {slow:>7} {r.floor_k_min_pct:>11.3g}% {r.floor_k_max_pct:>11.3g}%"
            f"  {'certified' if r.epsilon_ok else 'BELOW THE FLOOR'}"
        )
    if found is None:
        lines.append(
            f"No closing speed certifies epsilon={control.epsilon_pct:g} %: the threshold and "
            "baseline terms alone are above it (lower the noise, raise k_min or epsilon)."
        )
    else:
        slow = "" if found[1] is None else f" with v_persist_mm_s={_down(found[1])}"
        lines.append(
            f"Fastest closing certifying epsilon={control.epsilon_pct:g} %: "
            f"v_close_mm_s={_down(found[0])}{slow} (up to 20 mm/s)."
        )
    return lines


def _down(x: float) -> str:
    return f"{round_down(x, 3):g}"
