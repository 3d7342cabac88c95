"""Hold relief: the jaw gives way to a load from outside it (budget law, after the commit).

The strain budget bounds what the gripper's own travel does to the object. During a hold the
jaw stands still, so a sustained rise of the strain estimate is something else squeezing the
object: the arm pressing it into the table, dragging it, twisting it against a pad. The budget
law alone only holds (v_release = 0, paper 3.5). With relief, a window of the last
`window_ticks` estimates that is above epsilon with the certificate's own confidence,

    LCB = mean(r_hat) - z sigma_w > epsilon,   sigma_w = sqrt(sigma^2 / N + se^2) / (alpha k D)

(z = the online latch bound's quantile at risk / 2, sigma the calibrated noise, se the
baseline's standard error, which does not average out), opens the goal by what the excess
implies through the budget's geometry:

    opening = D (UCB - epsilon) / (1 - e),   UCB = mean(r_hat) + z sigma_w

A jaw wider by delta compresses a Hookean object by delta less, i.e. delta / D less strain, and
for k >= k_min the true strain is at most r_hat (r_hat divides by k_min), so the true excess
is at most UCB - epsilon; the slope error e only makes the true opening smaller than the
measured one, hence the division. The window then starts afresh (the next act reads the jaw
where this one put it), so a load that keeps growing is followed act by act.

The goal never opens wider than the latch anchor x_L (the larger of the last two gap samples
at the latch, the budget's own anchor): there the contact detector had confirmed the squeeze
for N_persist ticks, so the object is still held with the force the latch found, and a wider
jaw could drop it. What a relief opened, the hold law closes back once the load is gone (its
windowed mean below epsilon - hold_window_z sigma_r / sqrt(M)), never past the budget's limit:
relief only ever opens, so no sample, good or bad, makes it close the jaw further.

What it cannot bound (docs/method.md section 5): a load that reaches the object faster than one
window (an impact; it opens only after it), a load on the fixed pad side that the moving pad's
opening does not take off (the object pressed against the fixed pad by the arm: the cap at x_L
leaves the press as it is), and excess below the noise margin (a true strain up to epsilon +
2 z sigma_w at k = k_min goes unseen). A stiff object whose r_hat over-reads its true strain
(k > k_min) is relieved though it is not at risk: the cost is a jaw back at x_L at most, where
the budget law holds every object whose latch bound left it no budget anyway.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .validation import require_int_in_range


@dataclass(frozen=True)
class ReliefConfig:
    """What the relief needs, in SI and effort units (built by ControllerConfig)."""

    window_ticks: int  # N: estimates averaged before a relief acts
    z: float  # the certificate's online quantile (risk / 2)
    noise_sigma: float  # calibrated per-tick effort noise, effort units
    baseline_se: float  # standard error of I0, effort units
    alpha: float  # effort units per newton
    slope_error: float  # the jaw map's slope error (the jaw may travel this much less)
    max_open_strain: float  # the goal opens at most this times D past the latch anchor

    def __post_init__(self) -> None:
        require_int_in_range("relief_window_ticks", self.window_ticks, 1, 1000)


class HoldRelief:
    """One instance per controller; `reset()` per grasp, `step()` once per held tick."""

    def __init__(self, cfg: ReliefConfig):
        self.cfg = cfg
        n = cfg.window_ticks
        # effort-units noise of the window's mean: averaged noise plus the baseline's error
        self._sigma_w = math.sqrt(cfg.noise_sigma**2 / n + cfg.baseline_se**2)
        self._window = [0.0] * n
        self.reset()

    def reset(self) -> None:
        self._n = 0
        self._sum = 0.0
        self.events = 0  # relief acts this grasp
        self.hold_goal: float | None = None  # the goal before the first act of this relief

    def margin(self, k: float, diameter_m: float) -> float:
        """z sigma_w in strain: how far the window's mean must clear epsilon."""
        return self.cfg.z * self._sigma_w / (self.cfg.alpha * k * diameter_m)

    def step(
        self,
        r_hat: float,
        *,
        epsilon: float,
        k: float,
        diameter_m: float,
        goal_gap: float,
        cap_gap: float,
    ) -> float:
        """This tick's estimate in; the goal gap the relief wants: wider (a load), back toward
        the hold's goal (the load eased, never past that goal), or goal_gap itself (no act).
        Never wider than cap_gap."""
        cfg, w = self.cfg, self._window
        n = cfg.window_ticks
        w[self._n % n] = r_hat
        self._n += 1
        if self.hold_goal is not None and goal_gap <= self.hold_goal:
            self.hold_goal = None  # closed back: this relief is over
        if self._n < n:
            return goal_gap
        mean = sum(w) / n
        z_sigma = self.margin(k, diameter_m)
        if mean - z_sigma > epsilon and goal_gap < cap_gap:
            # true excess <= UCB - epsilon; the jaw may travel (1 - e) of what is measured
            opening = diameter_m * (mean + z_sigma - epsilon) / (1.0 - cfg.slope_error)
            target = min(cap_gap, goal_gap + opening)
            if self.hold_goal is None:
                self.hold_goal = goal_gap
        elif self.hold_goal is not None and mean + z_sigma < epsilon:
            # the load eased: close back by what the room below epsilon allows (a jaw that
            # travels 1 + e of what is measured), never past the hold's own goal
            closing = diameter_m * (epsilon - mean - z_sigma) / (1.0 + cfg.slope_error)
            target = max(self.hold_goal, goal_gap - closing)
        else:
            return goal_gap
        self.events += target > goal_gap
        self._n = 0  # the next act reads the jaw where this one put it
        return target

    def opening(self, goal_gap: float | None) -> float:
        """How far the relief holds the goal open beyond the hold's goal (m; 0: none)."""
        if self.hold_goal is None or goal_gap is None:
            return 0.0
        return max(0.0, goal_gap - self.hold_goal)
