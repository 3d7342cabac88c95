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

import math
from dataclasses import dataclass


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
            f"stiffness range (the floor binds at k_min; paper section 6.3)"
        )
        if self.v_close_needed is None:
            return text + (
                "; no closing speed reaches it: the threshold term alone exceeds epsilon, so "
                "lower detector.threshold, raise alpha's accuracy or k_min, or raise epsilon"
            )
        return text + (
            f"; a closing speed of v_close_mm_s<={self.v_close_needed * 1e3:.3g} (or the "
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
