"""The contact-detection strain floor (paper 6.3) and the spec check built on it.

eps_floor(k) = (dI_th / alpha) / (k D) + (v_close + (N_persist - 1) v_persist) dt / D

The first term is the compression the object has taken when its force first clears the
threshold; the second is the jaw travel from the tick before that crossing to the latch. With
no slow-persistence refinement v_persist = v_close and the second term is the paper's
N_persist v dt / D.

Which end of [k_min, k_max] binds: in true strain the threshold term falls as 1/k, so it binds
at k_min, and the persistence term is the same for every k (it is jaw travel over D). The paper
evaluates the floor at k_max; that is the *smallest* floor over the range, and a certified
bound needs the largest, so this module evaluates at k_min (and at the smallest D). At k_max
the same travel shows up instead in the estimate: r_hat at the latch is
eps_floor(k_max) * k_max / k_min, which is why stiff objects stop "detection-dominated" above
epsilon in r_hat while their true strain stays far below it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .certificate import Certificate
from .gaussian import normal_isf


class FloorError(ValueError):
    """The requested epsilon is below the detection floor of the configured stiffness range."""


def detection_floor(
    *,
    threshold: float,
    alpha: float,
    k: float,
    diameter_m: float,
    v_close: float,
    control_period_s: float,
    n_persist: int,
    v_persist: float | None = None,
) -> float:
    """Noise-free upper bound on the true strain spent before the latch fires, a fraction."""
    v_p = v_close if v_persist is None else v_persist
    threshold_term = (threshold / alpha) / (k * diameter_m)
    persistence_term = (v_close + (n_persist - 1) * v_p) * control_period_s / diameter_m
    return threshold_term + persistence_term


@dataclass(frozen=True)
class FloorCheck:
    """The floor over a stiffness range and what would reach a requested epsilon."""

    floor: float  # max over [k_min, k_max] (it sits at k_min, see the module docstring)
    floor_at_k_max: float  # the paper's evaluation point, reported for comparison
    v_close_needed: float | None  # closing speed (m/s) whose floor equals epsilon; None: none can

    def message(self, epsilon: float, v_close: float) -> str:
        text = (
            f"epsilon_pct={epsilon * 100:.3g} is below the contact-detection floor "
            f"{self.floor * 100:.3g} % at v_close_mm_s={v_close * 1e3:.3g} over the configured "
            f"stiffness range (the floor binds at k_min; paper section 6.3): expected "
            f"epsilon_pct >= {self.floor * 100:.3g}"
        )
        needed = None if self.v_close_needed is None else self.v_close_needed * 1e3
        if needed is None or needed < 0.5:  # slower than 0.5 mm/s is no practical close
            return text + (
                "; no practical closing speed reaches it: the threshold term alone is too large,"
                " so lower detector.threshold, raise alpha's accuracy or k_min, or set "
                "allow_below_floor=true to run anyway"
            )
        return text + (
            f"; or a closing speed of v_close_mm_s<={needed:.3g} (or the "
            "slow-persistence refinement v_persist_mm_s) would reach it, or set "
            "allow_below_floor=true to run anyway"
        )


def check_floor(
    *,
    epsilon: float,
    threshold: float,
    alpha: float,
    k_min: float,
    k_max: float,
    diameter_m: float,
    v_close: float,
    control_period_s: float,
    n_persist: int,
    v_persist: float | None = None,
) -> FloorCheck:
    """Evaluate the floor over [k_min, k_max] and solve for the closing speed reaching epsilon."""
    common = dict(
        threshold=threshold,
        alpha=alpha,
        diameter_m=diameter_m,
        v_close=v_close,
        control_period_s=control_period_s,
        n_persist=n_persist,
        v_persist=v_persist,
    )
    at_min = detection_floor(k=k_min, **common)
    at_max = detection_floor(k=k_max, **common)
    floor = max(at_min, at_max)
    # Solve eps = a + (v + (N-1) v_p) dt / D for v, keeping v_p as configured (or = v).
    budget = epsilon * diameter_m - threshold / (alpha * k_min)
    if v_persist is None:
        v_needed = budget / (n_persist * control_period_s)
    else:
        v_needed = budget / control_period_s - (n_persist - 1) * v_persist
    return FloorCheck(
        floor=floor,
        floor_at_k_max=at_max,
        v_close_needed=v_needed if v_needed > 0 and math.isfinite(v_needed) else None,
    )


MIN_SUGGESTED_SPEED_M_S = 0.05e-3  # the slowest slow window a floor refusal suggests
SPEED_FLOOR_SLACK = 1e-4  # strain: how far below epsilon a suggested speed's floor may sit


def speeds_for_floor(
    certificate: Certificate, epsilon: float, diameter_m: float, control_period_s: float
) -> tuple[float, float] | None:
    """(v_close, v_slow) in m/s whose certified floor at D is epsilon, or None if none is.

    First with the slow window's speed kept and only v_close lowered (down to it); if that is
    not enough, both lowered together. Regula falsi on the exact floor (each step one DP).
    """
    m = certificate.model
    scale = m.s_fast / m.s_slow if m.s_slow > 0 else 1.0
    # However slow the close, the latch cannot come before the threshold clears the baseline
    # error: if that alone is above epsilon no speed helps (and the DP would be long).
    static = max(0.0, m.threshold_n - m.offset_n + normal_isf(certificate.risk) * m.baseline_se_n)
    if static / (m.k * diameter_m) > epsilon:
        return None

    def floor_at(s_fast: float, s_slow: float) -> float:
        # one DP a point (seconds under a correlated admitted model); a point asked again is
        # certificate.latch_quantile_m's cache
        # The slow window's quiet spell is ticks of slow travel (ControllerConfig.
        # slow_window_ticks): a slower window waits proportionally longer.
        window = max(m.window_ticks, int(math.ceil(m.window_ticks * m.s_slow / s_slow)))
        model = dataclasses.replace(m, s_fast=s_fast, s_slow=s_slow, window_ticks=window)
        return dataclasses.replace(certificate, model=model).parts(diameter_m).total

    per = m.travel_scale * control_period_s  # commanded speed (m/s) -> true travel per tick

    def solve(make, lo: float = 0.05, hi: float = 1.0) -> float | None:
        """The t in [lo, hi] where the floor (increasing in t) meets epsilon: regula falsi
        (Illinois), since the floor is nearly linear in the speed; a few DPs suffice."""
        f_lo, f_hi = floor_at(*make(lo)) - epsilon, floor_at(*make(hi)) - epsilon
        if f_lo > 0.0:
            return None
        if f_hi <= 0.0:
            return hi
        if f_lo >= -SPEED_FLOOR_SLACK:
            return lo
        side = 0
        for _ in range(8):
            t = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            f_t = floor_at(*make(t)) - epsilon
            if f_t > 0.0:
                hi, f_hi = t, f_t
                if side == 1:
                    f_lo *= 0.5
                side = 1
            else:
                lo, f_lo = t, f_t
                if side == -1:
                    f_hi *= 0.5
                side = -1
            # a speed whose floor is within SPEED_FLOOR_SLACK below epsilon is the answer: a
            # closer one is not worth another DP (a user rounds the suggestion anyway)
            if hi - lo < 1e-3 or -SPEED_FLOOR_SLACK <= f_lo <= 0.0:
                break
        return lo

    def along(t: float) -> tuple[float, float]:  # v_close lowered toward the slow window's
        return m.s_slow + t * (m.s_fast - m.s_slow), m.s_slow

    # Down from the current speed by halves before trying the slowest close: each point is a
    # cheaper DP than that one (which tabulates the most fast ticks), and the first whose floor
    # is below epsilon brackets the answer with the point above it.
    hi, f = 1.0, None
    for t in (0.5, 0.25, 0.125, 0.0625, 0.0):
        if floor_at(*along(t)) <= epsilon:
            f = solve(along, t, hi)
            break
        hi = t
    if f is not None:
        s_fast, s_slow = along(f)
    else:
        # A slow window below MIN_SUGGESTED_SPEED takes minutes to close 5 mm (no use as
        # advice), and its DP grows as 1 / speed: the search stops there.
        lo = max(0.05, MIN_SUGGESTED_SPEED_M_S * per / m.s_slow)
        f = solve(lambda t: (t * m.s_slow * scale, t * m.s_slow), lo) if lo < 1.0 else None
        if f is None:
            return None
        s_fast, s_slow = f * m.s_slow * scale, f * m.s_slow
    # back from true travel per tick to commanded speed
    return s_fast / per, s_slow / per
