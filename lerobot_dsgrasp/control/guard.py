"""The budget law's guard: no silent squeeze, and no sample that looks valid can buy travel.

The base controller calls the guard at fixed points of a close; each check returns a
FaultCode (or None) and the controller acts on it: before the latch an abort (open back to
where the close started, refuse to go on), after it a hold.

- the baseline: its spread against the calibrated noise (a spike the median ignored is
  allowed, a ramp or a disturbed warm-up is not), its level against the calibrated rest level;
- the first moving ticks: with a baseline taken at rest and a calibrated free-closing offset,
  the effort must move the calibrated way once the jaw moves (a wrong effort_sign shows here
  before any contact);
- every armed tick: an effort that repeats exactly for stuck_ticks ticks is frozen; a squeeze
  read with the wrong sign (I - I0 <= -dI_th for N_persist ticks) is a mirror contact;
- the latch: it must fire with the jaw no wider than the largest declared object; it grants
  the strain budget (control/budget.py). A latch wider than that is the moving pad pushing
  the object across a table (or an obstacle): with a push speed the close goes on, at most
  at it, while the push's online strain bound (the smallest over windows of 4-32 ticks, with
  the admitted drift) leaves travel, and the latch is taken where it does not (wider than any
  object still: an abort, PUSH_FORCE); a push whose level falls away ends, and the close
  approaches again; without a push speed it aborts (LATCH_GAP);
- every command: the goal never closes past the closing limit (the net before the latch,
  the budget after it); an approach that reaches the net without a latch aborts.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .admitted import ar1_mean_factor
from .budget import StrainBudget, Travel, net_gap_m
from .faults import FaultCode
from .frozen import FALSE_ALARM
from .gaussian import chi_ratio_isf, normal_isf
from .tracking import TrackingCue

# Free-closing ticks averaged by the effort-sign check on the first moving ticks.
SIGN_CHECK_TICKS = 5
# A push's bound is the smallest of its windows' bounds: push_window ticks and 2, 4 and 8
# times that (a slow push averages its noise over more ticks at little travel); each window
# leaves out its lowest eighth (at least one sample), and the windows share z by Bonferroni.
PUSH_WINDOW_SCALES = (1, 2, 4, 8)
# A push's level within this many of its standard errors of the baseline reads no force: it
# ends the push, and after a push ended it lets the approach speed up again.
RELEASE_Z = 2.0


def spread_limit_factor(n_warm: int) -> float:
    """Largest warm-up spread, in calibrated sigmas, that noise alone reaches at FALSE_ALARM.

    The spread is the sample standard deviation without the sample farthest from I0 (so one
    spike passes): N_warm - 1 samples, taken as N_warm - 2 degrees of freedom (dropping the
    extreme only lowers it). Wilson-Hilferty's chi-square quantile.
    """
    return chi_ratio_isf(max(1, n_warm - 2), FALSE_ALARM)


@dataclass
class GuardConfig:
    """What the guard needs, in SI and effort units (built by ControllerConfig)."""

    noise_sigma: float
    stuck_ticks: int
    rest_level: float | None
    rest_allowance: float | None
    free_closing_offset: float
    baseline_at_rest: bool
    n_warm: int
    alpha: float
    k_min: float
    baseline_se: float  # standard error of I0, effort units
    z_online: float  # quantile of the online latch bound
    latch_quantile_m: float  # the certified floor's latch quantile, compression in metres
    lag_m: float
    goal_resolution_m: float
    slope_error: float
    net_tolerance_m: float
    net_diameter_m: float  # D in fixed-D mode, the smallest declared D in auto mode
    max_latch_gap_m: float  # D in fixed-D mode, the largest declared D in auto mode
    # after a latch wider than max_latch_gap_m (a push): close on at this speed (m/s) while
    # the strain bound allows; None: abort (LATCH_GAP)
    push_speed_m_s: float | None = None
    push_window: int = 4  # ticks of the push's shortest window (N_persist + 1, the lowest dropped)
    z_push: float | None = None  # the windows' quantile (None: z_online, one window)
    # the effort level's drift since the baseline the push's bound allows for (sigmas): noise
    # averages out over a window, a drift does not, and a push's readings buy travel tick by
    # tick (a latch's budget, granted once, is not moved by later readings)
    push_drift_sigmas: float = 0.0
    # effort units a reading at rest falls below a baseline taken while closing (the drive's
    # free-closing friction offset, gone when the goal stands still); 0 with the baseline at
    # rest, where a moving jaw reads high instead
    rest_shift: float = 0.0
    # the servo-tracking contact cue before the latch (control/tracking.py); None: off
    tracking: TrackingCue | None = None
    # the admitted model (control/admitted.py, ControllerConfig._admitted_bounds)
    bound_sigma: float | None = None  # None: noise_sigma
    rho: float = 0.0
    level_allowance: float = 0.0
    timing_m: float = 0.0
    push_lag_m: float = 0.0


class CloseGuard:
    def __init__(self, cfg: GuardConfig):
        self.cfg = cfg
        self.spread_limit = spread_limit_factor(cfg.n_warm) * cfg.noise_sigma
        self.sigma_tot = math.hypot(cfg.noise_sigma, cfg.baseline_se)
        self.bound_sigma = cfg.noise_sigma if cfg.bound_sigma is None else cfg.bound_sigma
        self.budget: StrainBudget | None = None
        self.reset(float("nan"))

    def reset(self, epsilon: float) -> None:
        self._last_effort: float | None = None
        self._repeats = 0
        self._sign_sum = 0.0
        self._sign_n = 0
        self._push: deque[tuple[float, float]] = deque(maxlen=self.cfg.push_window)
        # the push's samples from its latch's window on (emptied when a push ends: a pad that
        # lost its object meets it again in another place, where old samples say nothing)
        self._hist: deque[tuple[float, float]] = deque(
            maxlen=self.cfg.push_window * PUSH_WINDOW_SCALES[-1]
        )
        self._push_ref: float | None = None  # the push's level on its first tick
        self._level = (0.0, 1.0)  # this tick's push level and its error (push_level)
        self._low = False  # this tick's sample read far below the push's level
        # the approach's samples (emptied when a push starts or ends), for the bound a wide
        # approach moves by (`approach_ucb`), with its short window's level as of the last tick
        self._approach: deque[tuple[float, float]] = deque(maxlen=self._hist.maxlen)
        self._approach_level: tuple[float, float] | None = None
        self.approach_low = False  # this tick's sample read far below the approach's level
        self.lead_m = self.lead_speed = 0.0  # the jaw's lag behind its goal, the goal's speed
        self._speeds: deque[float] = deque(
            maxlen=self.cfg.tracking.speed_ticks if self.cfg.tracking is not None else 1
        )
        self.budget = StrainBudget(net_gap=self.net_gap(epsilon)) if epsilon == epsilon else None

    def net_gap(self, epsilon: float) -> float:
        c = self.cfg
        return net_gap_m(
            epsilon=epsilon, diameter_m=c.net_diameter_m, tolerance_m=c.net_tolerance_m
        )

    # -- checks ------------------------------------------------------------------------------
    def start_in_contact(self, gap_m: float) -> bool:
        return gap_m <= self.cfg.net_diameter_m + self.cfg.net_tolerance_m

    def baseline(self, i0: float, spread: float) -> FaultCode | None:
        c = self.cfg
        if not (spread <= self.spread_limit):  # also catches a NaN or infinite spread
            return FaultCode.BASELINE_SPREAD
        rest = c.rest_level is not None and c.rest_allowance is not None
        if rest and abs(i0 - c.rest_level) > c.rest_allowance:
            return FaultCode.BASELINE_LEVEL
        return None

    def stuck(self, effort: float) -> FaultCode | None:
        if effort == self._last_effort:
            self._repeats += 1
        else:
            self._repeats = 1
            self._last_effort = effort
        return FaultCode.STUCK_EFFORT if self._repeats >= self.cfg.stuck_ticks else None

    def first_moving(self, rise: float) -> FaultCode | None:
        """The effort's free-closing offset must show with its calibrated sign."""
        c = self.cfg
        b = c.free_closing_offset
        # Only meaningful when the baseline was taken at rest and the offset is well above
        # the noise of a SIGN_CHECK_TICKS mean.
        if not c.baseline_at_rest or abs(b) < 3.0 * c.noise_sigma / math.sqrt(SIGN_CHECK_TICKS):
            return None
        if self._sign_n >= SIGN_CHECK_TICKS:
            return None
        self._sign_sum += rise
        self._sign_n += 1
        if self._sign_n == SIGN_CHECK_TICKS:
            mean = self._sign_sum / SIGN_CHECK_TICKS
            if mean * math.copysign(1.0, b) < -0.5 * abs(b):
                return FaultCode.EFFORT_SIGN
        return None

    def hidden_contact(self, lead_m: float, speed_m_s: float) -> FaultCode | None:
        """Before the latch: the jaw lags its goal by a force a live reading latches by
        (control/tracking.py); `lead_m` is the jaw gap less the goal gap, `speed_m_s` the
        goal's closing speed over the last tick."""
        cue = self.cfg.tracking
        if cue is None:
            return None
        self._speeds.append(max(0.0, speed_m_s))
        self.lead_m, self.lead_speed = lead_m, max(self._speeds)
        return FaultCode.HIDDEN_CONTACT if cue.trips(lead_m, self.lead_speed) else None

    def latch_gap(self, x_c: float) -> FaultCode | None:
        c = self.cfg
        return FaultCode.LATCH_GAP if x_c > c.max_latch_gap_m + c.net_tolerance_m else None

    def observe(self, gap_m: float, f_hat: float, mirrored: bool = False) -> None:
        """An armed tick's sample, kept for a push's bound (its window starts with the run
        that latched) or the approach's (the controller has raised a sample taken with the
        goal still by `rest_shift`). `mirrored`: it read past the threshold below the
        baseline, no force reading (the approach leaves it out)."""
        self._push.append((gap_m, f_hat))
        self._low = self._push_ref is not None and self._reads_low(f_hat, self._level)
        if self._push_ref is not None and not self._low:
            self._hist.append((gap_m, f_hat))
        elif self._push_ref is None:  # the approach: its samples are kept as a push keeps its
            level = self._approach_level
            self.approach_low = mirrored or (level is not None and self._reads_low(f_hat, level))
            if not self.approach_low:
                self._approach.append((gap_m, f_hat))
            self._approach_level = self.push_level()

    def _reads_low(self, f_hat: float, level: tuple[float, float]) -> bool:
        """A sample further below the push's level (as of the last tick) than noise reaches
        once in 1e6: the push's windows leave it out, so bad readings spaced wider than the
        shortest window cannot add up in the longer ones, and the push does not close on the
        tick it arrives (`reads_low`). A genuine sample left out only raises the bound. (With
        the level under about 5.5 sigma / alpha no reading is that far below it: the force
        proxy is clipped at 0.)"""
        level, se = level
        low = normal_isf(FALSE_ALARM) * self.cfg.noise_sigma * math.sqrt(1.0 + se * se)
        return f_hat < level - low / self.cfg.alpha

    @property
    def reads_low(self) -> bool:
        """This tick's sample read far below the push's level (`_reads_low`)."""
        return self._low

    def push(self, gap_m: float, diameter_m: float) -> float:
        """One tick of a push: the smallest online strain bound U over its windows.

        Each sample i bounds the strain now by its own force and the travel since it,
        (f_i + offset) / (k_min D) + (x_i - x) / D: a Hookean object's strain follows the force
        through it whether that comes from a push or a squeeze, and closing by (x_i - x) adds
        at most that over D. A window's bound is the mean of its samples' bounds, less the
        lowest eighth of them (at least one: a reading that fails low, however low, is left
        out), plus the noise allowance of that many samples and the admitted drift. A short
        window reads a fast push with little travel in it; a long one averages the noise of a
        slow push. A later, larger bound is never undone by the travel it allowed. The
        controller moves by at most half the travel it leaves (`push_travel`) per tick.
        """
        self._level = self.push_level()
        if self._push_ref is None:
            self._push_ref = self._level[0]
            self._hist.extend(self._push)
            self._approach.clear()
        return self._windows_ucb(list(self._hist), gap_m, diameter_m)

    def approach_ucb(self, gap_m: float, diameter_m: float) -> float:
        """The push's bound (`push`) over the approach's samples, those that read far below
        its level left out: a push too light to latch (its reading flickers about the
        threshold) is bounded like one that latched (the controller's `_wide_speed`)."""
        h = list(self._approach)
        return self._windows_ucb(h, gap_m, diameter_m) if h else math.inf

    def _windows_ucb(self, h: list[tuple[float, float]], gap_m: float, d: float) -> float:
        # a push whose latch came on a short run (or that left samples out) starts with fewer
        # samples than its shortest window: all of them are that window then
        lengths = [n for n in self._push_lengths() if n <= len(h)] or [len(h)]
        return min(self._window_ucb(h[-n:], gap_m, d) for n in lengths)

    def push_dwell_ticks(self) -> int:
        """Ticks a push stands still before it decides: its longest window (none with one)."""
        return self._push_lengths()[-1] if self.cfg.z_push is not None else 0

    def _push_lengths(self) -> tuple[int, ...]:
        w = self.cfg.push_window
        return tuple(w * m for m in PUSH_WINDOW_SCALES) if self.cfg.z_push is not None else (w,)

    def _window_ucb(self, window: list[tuple[float, float]], gap_m: float, d: float) -> float:
        c = self.cfg
        kd = c.k_min * d
        offset = self._offset_n()
        bounds = sorted((f + offset) / kd + max(0.0, x - gap_m) / d for x, f in window)
        del bounds[: max(1, len(bounds) // 8) if len(bounds) > 1 else 0]
        n = len(bounds)
        z = c.z_online if c.z_push is None else c.z_push
        sigma = self._mean_sigma(n)
        drift = max(c.push_drift_sigmas * c.noise_sigma, c.level_allowance)
        return sum(bounds) / n + (z * sigma + drift) / c.alpha / kd + c.timing_m / d

    def _mean_sigma(self, n: int) -> float:
        """The standard error of a mean of n readings against the baseline, effort units."""
        c = self.cfg
        var = self.bound_sigma**2 / n * ar1_mean_factor(n, c.rho)
        return math.sqrt(var + c.baseline_se**2)

    def push_level(self) -> tuple[float, float]:
        """The push's force level: the mean of its shortest window without its lowest and its
        highest sample (with at least 3), and that mean's standard error in sigmas (taken as
        1 / sqrt(n - 1) of the n samples, above the trimmed mean's: 0.546 for 4). One sample
        that reads far off, low or high, moves it by the window's own spread only: a spike on
        the push's first tick cannot set a reference the next ticks then read as a drop."""
        forces = sorted(f for _, f in self._push)
        if len(forces) < 3:
            return sum(forces) / len(forces), 1.0 / math.sqrt(len(forces))
        del forces[0], forces[-1]
        return sum(forces) / len(forces), 1.0 / math.sqrt(len(forces) + 1)

    def push_dropped(self) -> bool:
        """The push's level (as `push` took it this tick) read clearly below where the push
        began: the pad lost the object (it slid or tumbled ahead), or the reading failed low (a
        sign flip, a reset), or reads no force at all (a reading that failed to the baseline
        looks the same as a pad that lost its object); either way this is no longer a
        push the bound can follow, and the close goes back to its approach (at the slow
        window's speed), where the detector's checks (the mirrored sign among them) apply
        again."""
        if self._push_ref is None:
            return False
        c = self.cfg
        level, se = self._level
        fell = normal_isf(FALSE_ALARM) * c.noise_sigma * se * math.sqrt(2.0)
        # or it reads no force at all (a reading that failed to the baseline; a light push
        # that reads as little only approaches again, slowly)
        return level < self._push_ref - fell / c.alpha or self.reads_no_force()

    def reads_no_force(self) -> bool:
        """The shortest window's level is within RELEASE_Z of its standard errors of the
        baseline: the pad touches nothing (after a push whose level fell away, the approach
        may speed up again)."""
        level, se = self.push_level()
        return level < RELEASE_Z * self.cfg.noise_sigma * se / self.cfg.alpha

    def end_push(self) -> None:
        self._push_ref = None
        self._hist.clear()
        self._approach_level = None

    def push_travel(self, ucb: float, diameter_m: float, epsilon: float) -> float:
        travel = self._travel(diameter_m).budget_m(epsilon, ucb)
        return max(0.0, travel - self.cfg.push_lag_m / (1.0 + self.cfg.slope_error))

    def grant_push(self, *, anchor_gap: float, ucb: float, diameter_m: float, epsilon: float):
        """The latch at the end of a push: the budget from the push's own bound (the floor's
        latch quantile assumes a close that met the object at rest, which a push did not)."""
        self.budget.grant(anchor_gap, ucb, epsilon, self._travel(diameter_m))

    # -- the budget --------------------------------------------------------------------------
    def _offset_n(self) -> float:
        return max(0.0, -self.cfg.free_closing_offset) / self.cfg.alpha

    def _travel(self, diameter_m: float) -> Travel:
        c = self.cfg
        return Travel(diameter_m, c.lag_m, c.goal_resolution_m, c.slope_error)

    def latch_ucb(
        self, *, f_hat_mean: float, n: int, window_travel_m: float, diameter_m: float
    ) -> float:
        """U at the latch: the true strain there is at most this (control/budget.py).

        f_hat_mean is the force proxy averaged over the n samples of the persistence window
        (all of them crossings, so if anything it reads high), window_travel_m how far the jaw
        closed from the first of them to the latch.
        """
        online = self.online_ucb(
            f_hat_mean=f_hat_mean, n=n, window_travel_m=window_travel_m, diameter_m=diameter_m
        )
        return min(online, self.cfg.latch_quantile_m / diameter_m)

    def online_ucb(
        self, *, f_hat_mean: float, n: int, window_travel_m: float, diameter_m: float
    ) -> float:
        c = self.cfg
        sigma = self._mean_sigma(n)
        level = (c.z_online * sigma + c.level_allowance) / c.alpha
        return (f_hat_mean + level + self._offset_n()) / (c.k_min * diameter_m) + (
            max(0.0, window_travel_m) + c.timing_m
        ) / diameter_m

    def grant(
        self, *, anchor_gap: float, diameter_m: float, epsilon: float, pushed: bool, **window
    ) -> None:
        """The budget at a latch. After a push in this close (it ended when the level fell
        away, and the close approached again) the floor's latch quantile, which assumes a close
        that met an object at rest, does not apply, and the drift the push allowed for still
        may have happened: the online bound with the drift allowance."""
        if pushed:
            c = self.cfg
            u = self.online_ucb(diameter_m=diameter_m, **window)
            drift = max(0.0, c.push_drift_sigmas * c.noise_sigma - c.level_allowance)
            u += drift / c.alpha / (c.k_min * diameter_m)
        else:
            u = self.latch_ucb(diameter_m=diameter_m, **window)
        self.budget.grant(anchor_gap, u, epsilon, self._travel(diameter_m))

    def regrant(self, *, anchor_gap: float, ucb: float, diameter_m: float, epsilon: float):
        self.budget.grant(anchor_gap, ucb, epsilon, self._travel(diameter_m))

    def set_epsilon(self, epsilon: float, latched: bool) -> None:
        """Before the latch nothing is spent: the net follows epsilon either way. After it a
        smaller epsilon raises the net and cuts the budget, a larger one gives none back."""
        if latched:
            self.budget.shrink(epsilon, self.net_gap(epsilon))
        else:
            self.budget.net_gap = self.net_gap(epsilon)

    def limit(self) -> float:
        return self.budget.closing_limit()
