"""The strain budget of the `budget` hold law, and the geometric net under every close.

A strain bound U at a jaw position x (the true strain there is at most U, except with a
stated probability) lets the goal close to

    x - B,   B = D (epsilon - U) - lag - goal_tick,  over the slope's upper bound 1 + e

and no further: the travel adds at most B / D of strain, so for any object at least k_min
stiff the true strain stays <= epsilon by geometry alone, whatever the effort samples say.
Noise cannot ratchet past it, a drifting or frozen reading cannot squeeze past it.

The bound is granted once, at the contact latch, where U is the smaller of

- online: the mean force proxy over the persistence window plus z sigma_tot (the ticks' noise
  averaged over the window, with the baseline estimator's standard error, which does not
  average out), over k_min D, plus the strain the window's own travel added;
- offline: the latch quantile of the certified floor (control/certificate.py), the number
  the config check compares epsilon with, valid for every k >= k_min (a stiffer object
  latches with less compression).

Each is wrong with a stated probability and the two risks add, which is why the controller
splits its per-grasp risk between the floor and this bound. Later force readings never
extend it: at a still jaw the true strain does not change, but the reading can drift (the
gripper's gravity torque as the wrist turns, temperature) and real produce relaxes, and either
would read as room to close further.

Stiff objects latch with r_hat well above their true strain (the persistence travel buys
them force fast), so their bounds are often above epsilon: the budget is zero and they are
held where the latch found them, which for them is far below epsilon in true strain.

The geometric net holds whatever the effort says: the goal never closes below
D (1 - epsilon) - tolerance in fixed-D mode (the smallest declared size in auto mode).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Travel:
    """What turns a strain bound into closing travel (metres, fractions)."""

    diameter_m: float
    lag_m: float
    goal_resolution_m: float
    slope_error: float

    def budget_m(self, epsilon: float, ucb: float) -> float:
        """B in measured gap units: true travel D (eps - U) less what follows unasked, over
        the slope's upper bound (a jaw whose map under-reads its travel moves more)."""
        true_travel = self.diameter_m * (epsilon - ucb) - self.lag_m - self.goal_resolution_m
        return max(0.0, true_travel) / (1.0 + self.slope_error)


@dataclass
class StrainBudget:
    """The closing limits of one close, in the controller's gap units (metres)."""

    net_gap: float  # the goal never goes below this gap (the geometric net)
    limit_gap: float | None = None  # from the latch on: x_L - B (the net, if that is higher)
    anchor: tuple[float, float] | None = None  # (x_L, U) as granted at the latch
    travel: Travel | None = None

    def closing_limit(self) -> float:
        return self.net_gap if self.limit_gap is None else max(self.limit_gap, self.net_gap)

    def grant(self, x: float, ucb: float, epsilon: float, travel: Travel) -> None:
        """The latch's strain bound U at jaw position x: the goal may close to x - B."""
        self.anchor, self.travel = (x, ucb), travel
        self.limit_gap = x - travel.budget_m(epsilon, ucb)

    def shrink(self, epsilon: float, net_gap: float) -> None:
        """A live epsilon change after the latch: a smaller one raises the net and the limit,
        a larger one never lowers either (it cannot buy back travel granted for a smaller
        bound)."""
        self.net_gap = max(self.net_gap, net_gap)
        if self.anchor is not None:
            x, u = self.anchor
            self.limit_gap = max(self.limit_gap, x - self.travel.budget_m(epsilon, u))

    @property
    def ucb(self) -> float | None:
        return None if self.anchor is None else self.anchor[1]


def net_gap_m(*, epsilon: float, diameter_m: float, tolerance_m: float) -> float:
    """The gap below which no goal goes: D (1 - epsilon) less the jaw map's tolerance."""
    return diameter_m * (1.0 - epsilon) - tolerance_m
