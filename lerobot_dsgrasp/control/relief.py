"""Hold relief: the jaw gives way to a load from outside it (budget law, after the commit).

The strain budget bounds what the gripper's own travel does to the object. During a hold the
jaw stands still, so a sustained rise of the strain estimate is something else squeezing the
object: the arm pressing it into the table, dragging it, twisting it against a pad. The budget
law alone only holds (v_release = 0, paper 3.5). With relief, a window of the last
`window_ticks` estimates that is above epsilon with the certificate's own confidence,

    LCB = mean(r_hat) - z sigma_w > epsilon,
    sigma_w = sqrt((f_s sigma)^2 f_AR(N) / N + se^2) / (alpha k D)

(z = the online latch bound's quantile at risk / 2, sigma the calibrated noise raised to the
admitted model's upper bound f_s and f_AR its AR(1) variance factor of a mean of N, se the
baseline's standard error, which does not average out), opens the goal by what the excess
implies through the budget's geometry (`min_window_ticks` m also tests the means of the last
m..N estimates, each against its own sigma_m, with z split over the tests):

    opening = D (UCB + z sigma_w - epsilon) / (1 - e),   UCB = mean(r_hat) + z sigma_w

A jaw wider by delta compresses a Hookean object by delta less, i.e. delta / D less strain, and
for k >= k_min the true strain is at most r_hat (r_hat divides by k_min), so the true excess
is at most UCB - epsilon; one margin more puts the reading's upper bound a margin below
epsilon (a hysteresis against the close-back below); the slope error e only makes the true
opening smaller than the measured one, hence the division. The window then starts afresh (the
next act reads the jaw where this one put it), so a load that keeps growing is followed act by
act. When the window's UCB falls below epsilon the relief closes back by D (epsilon - UCB) /
(1 + e) per window, never past the goal the hold had before the first act (inside the strain
budget by construction). While a relief is in force it alone moves the jaw (the hold law's
25-tick window still holds the relieved readings and would re-close under the load).

The goal never opens wider than the latch anchor x_L plus `max_open_strain` D (6 % by default).
Why an object is not dropped: the relief opens only while the reading shows a squeeze above
epsilon, and only by the excess, so an honest reading keeps the object squeezed at about
epsilon less two margins, and the close-back begins within one window of the load easing.
The cap bounds a reading that is not a squeeze (a gravity torque on the jaw as the wrist
turns, a drift) and does not fall as the jaw opens: it can walk the jaw at most the cap past
the latch. Relief never closes past the hold's own goal, so no sample, good or bad, makes the
jaw close further than the budget law alone would.

What it cannot bound (docs/method.md section 6): a load that reaches the object faster than one
window (an impact: it opens only after it, one window and the servo's lag later), a load that
the moving pad's opening does not take off (the object shoved by one pad, as in a drag, a
wedge wider than the cap, a press whose load along the pads needs a normal force above
epsilon k D: the friction floor, which no opening that keeps the object between the pads
lowers), and an excess inside the noise margin (at k = k_min a true strain up to epsilon +
z sigma_w is not seen with confidence).

A stiff object reads k / k_min times its true strain, and read at k_min it is relieved before
it is at risk, by more than its whole compression: the pads let it go (the realistic preset's
k = 10000 N/m cubes at epsilon 3 %). So the first time a window clears epsilon in a grasp,
relief asks the jaw's own stiffness bound k_close (control/close_stiffness.py: the force
against the jaw's travel, a lower confidence bound) and from then on reads every estimate as
r_hat k / k_lo with k_lo = max(k, min(k_close, k_max)), its margins at k_lo: the true strain
is at most that for any object at least k_lo stiff, so the trigger, the opening and the
close-back keep their meaning; at k = k_min the fit reads below k_min and nothing changes.
What it cannot tell: a load that grew with the close's travel reads as stiffness.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .admitted import ar1_mean_factor
from .validation import require_int_in_range


@dataclass(frozen=True)
class ReliefConfig:
    """What the relief needs, in SI and effort units (built by ControllerConfig)."""

    window_ticks: int  # N: the longest run of estimates a relief test averages
    z: float  # each test's quantile (the online share of the risk over the N tests)
    noise_sigma: float  # calibrated per-tick effort noise, effort units
    baseline_se: float  # standard error of I0, effort units (the admitted model's, inflated)
    alpha: float  # effort units per newton
    slope_error: float  # the jaw map's slope error (the jaw may travel this much less)
    max_open_strain: float  # the goal opens at most this times D past the latch anchor
    sigma_factor: float = 1.0  # the admitted model's sigma upper bound over the calibrated
    ar1_rho: float = 0.0  # the admitted model's AR(1) coefficient (a window mean's variance)
    min_window_ticks: int | None = None  # the shortest run tested besides N (None: N only)
    max_close_back_m: float = math.inf  # the close-back's largest step a tick (v_close dt)

    def __post_init__(self) -> None:
        require_int_in_range("relief_window_ticks", self.window_ticks, 1, 1000)
        if self.min_window_ticks is not None:
            require_int_in_range(
                "relief_min_window_ticks", self.min_window_ticks, 1, self.window_ticks
            )

    @property
    def shortest(self) -> int:
        return self.window_ticks if self.min_window_ticks is None else self.min_window_ticks

    @property
    def n_tests(self) -> int:
        """How many window lengths each tick tests (the risk share is split over them)."""
        return self.window_ticks - self.shortest + 1


class HoldRelief:
    """One instance per controller; `reset()` per grasp, `step()` once per held tick."""

    def __init__(self, cfg: ReliefConfig):
        self.cfg = cfg
        n = cfg.window_ticks
        sigma = cfg.noise_sigma * cfg.sigma_factor
        # effort-units noise of the mean of the last N estimates, AR(1)-correlated at the
        # admitted rho; and of the last m (m = 1..N) with the baseline's error, which does not
        # average out
        self._averaged = math.sqrt(sigma**2 * ar1_mean_factor(n, cfg.ar1_rho) / n)
        self._sigma = [0.0] + [
            math.sqrt(sigma**2 * ar1_mean_factor(m, cfg.ar1_rho) / m + cfg.baseline_se**2)
            for m in range(1, n + 1)
        ]
        self._window = [0.0] * n
        self.reset()

    def reset(self) -> None:
        self._n = 0  # estimates since the grasp's first held tick or the last act
        self.events = 0  # relief acts this grasp
        self.hold_goal: float | None = None  # the goal before the first act of this relief
        self.k_lo: float | None = None  # the stiffness bound relief reads at (N/m)
        self._fit_read = False  # the jaw's fit asked (once per grasp)
        # a load from outside the jaw: set when a window clears epsilon (also at the cap,
        # where the jaw can do no more), cleared when a whole window's UCB is below it; the
        # arm's hold reads it (gripper/arm_hold.py)
        self.loaded = False

    def sigma(self, k: float, diameter_m: float, m: int | None = None) -> float:
        """sigma_m in strain: the noise of the mean of the last m (default N) estimates."""
        m = self.cfg.window_ticks if m is None else m
        return self._sigma[m] / (self.cfg.alpha * k * diameter_m)

    def rise_sigma(self, k: float, diameter_m: float) -> float:
        """In strain, the noise of one window's mean less the window's before it: the
        averaged noise twice (AR(1)-correlated windows only differ less), no baseline error
        (it is in both and cancels)."""
        return math.sqrt(2.0) * self._averaged / (self.cfg.alpha * k * diameter_m)

    def margin(self, k: float, diameter_m: float, m: int | None = None) -> float:
        """z sigma_m in strain: how far the mean of the last m (default N) estimates must
        clear epsilon."""
        return self.cfg.z * self.sigma(k, diameter_m, m)

    def scale(self, k: float) -> float:
        """What an estimate read at k is multiplied by in the bound's units (r_hat k / k_lo,
        the true strain's bound for any object at least k_lo stiff; 1 before k_lo is set)."""
        return 1.0 if self.k_lo is None else k / self.k_lo

    def _last_mean(self, m: int) -> float:
        w, n = self._window, self.cfg.window_ticks
        return sum(w[(self._n - 1 - j) % n] for j in range(m)) / m

    def step(
        self,
        r_hat: float,
        *,
        epsilon: float,
        k: float,
        diameter_m: float,
        goal_gap: float,
        cap_gap: float,
        k_close: Callable[[], float | None] | None = None,
        k_max: float | None = None,
    ) -> float:
        """This tick's estimate in; the goal gap the relief wants: wider (a load), back toward
        the hold's goal (the load eased, never past that goal), or goal_gap itself (no act).
        Never wider than cap_gap. `k_close`: the jaw's own stiffness bound
        (control/close_stiffness.py; None: none), asked once per grasp, when a window first
        clears epsilon at k; `k_max`: the stiffest admitted object (None: no cap on it)."""
        cfg = self.cfg
        n = cfg.window_ticks
        self._window[self._n % n] = r_hat
        self._n += 1
        if self.k_lo is None:
            self.k_lo = k  # the prior until the fit says more
        k_prior = k
        if self.hold_goal is not None and goal_gap <= self.hold_goal:
            self.hold_goal = None  # closed back: this relief is over
        target = goal_gap
        clears = self._clearing(k_prior, epsilon, diameter_m)
        if clears is not None and k_close is not None and not self._fit_read:
            # one look at the fit per grasp (its z holds for one): the close's samples
            # and the hold's own re-closes, up to the first act it could prevent
            self._fit_read = True
            self.k_lo = stiffness_lower_bound(k_close(), k_prior, k_max)
            clears = self._clearing(k_prior, epsilon, diameter_m)
        if clears is not None:
            self.loaded = True
            if goal_gap < cap_gap:
                # the true excess is <= UCB - epsilon; the act opens a margin more, so that
                # the reading's upper bound lands a margin below epsilon (a hysteresis: the
                # close-back below needs UCB < epsilon); the jaw may travel (1 - e) of what
                # is measured
                mean, z_sigma = clears
                excess = mean + 2.0 * z_sigma - epsilon
                opening = diameter_m * excess / (1.0 - cfg.slope_error)
                target = min(cap_gap, goal_gap + opening)
                if self.hold_goal is None:
                    self.hold_goal = goal_gap
        eased = False
        if target == goal_gap and self._n >= n:
            # in the bound's units: r_hat k / k_lo >= the true strain (k_true >= k_lo)
            mean = self.scale(k_prior) * self._last_mean(n)
            z_sigma = self.margin(self.k_lo, diameter_m)
            eased = mean + z_sigma < epsilon
            if eased:
                self.loaded = False
        if eased and self.hold_goal is not None:
            # the load eased: close back by what the room below epsilon allows (a jaw that
            # travels 1 + e of what is measured), never past the hold's own goal
            # and at most v_close a tick: a jaw that steps back onto the object in one tick
            # hits it (a contact's damping force: 3.2 % on a 45 mm k_min cube, docs/method.md
            # section 6), and the certificate covers a close at v_close; reading every tick
            # as the certified close does
            closing = diameter_m * (epsilon - mean - z_sigma) / (1.0 + cfg.slope_error)
            target = max(self.hold_goal, goal_gap - min(closing, cfg.max_close_back_m))
        if target > goal_gap:
            self.events += 1
            self._n = 0  # the next act reads the jaw where this one put it
        return target

    def _clearing(self, k: float, epsilon: float, diameter_m: float):
        """(mean, z sigma) in the bound's units (r_hat k / k_lo) of the longest run of the last
        m estimates since the last act (m from the shortest tested to N; N alone by default)
        whose lower bound clears epsilon, or None: a short run acts on a large excess, a mean
        of N on a small one."""
        scale = self.scale(k)
        for m in range(min(self.cfg.window_ticks, self._n), self.cfg.shortest - 1, -1):
            mean, z_sigma = scale * self._last_mean(m), self.margin(self.k_lo, diameter_m, m)
            if mean - z_sigma > epsilon:
                return mean, z_sigma
        return None

    def opening(self, goal_gap: float | None) -> float:
        """How far the relief holds the goal open beyond the hold's goal (m; 0: none)."""
        if self.hold_goal is None or goal_gap is None:
            return 0.0
        return max(0.0, goal_gap - self.hold_goal)


def stiffness_lower_bound(k_close: float | None, k: float, k_max: float | None = None) -> float:
    """k_lo: the jaw's force-against-travel bound (control/close_stiffness.py; None: none),
    never below k (the prior, k_min) nor above k_max (the class's stiffest; None: no cap)."""
    if k_close is None:
        return k
    if k_max is not None:
        k_close = min(k_close, max(k, k_max))
    return max(k, k_close)
