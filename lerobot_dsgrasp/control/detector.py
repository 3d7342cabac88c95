"""Amplitude-threshold contact detection with warm-up baseline and persistence (paper 3.1)."""

from __future__ import annotations

import math

from .validation import require_choice, require_int_at_least, require_positive

DEFAULT_N_SIGMA = 3.3
BASELINES = ("median", "mean")


def threshold_from_noise(sigma: float, n_sigma: float = DEFAULT_N_SIGMA) -> float:
    """dI_th placed at n_sigma times the measured free-closing effort noise (paper: 3-4 sigma)."""
    require_positive("sigma", sigma, "effort units")
    require_positive("n_sigma", n_sigma)
    return n_sigma * sigma


class ContactDetector:
    """Latch contact when I - I0 >= dI_th has held for N_persist consecutive ticks.

    I0 is taken over the first N_warm samples: their mean as in the paper, or (the default
    for the certified controller) their median, which a single spike cannot move. Detection
    is disarmed during warm-up. At the latch it records x_c (gap), I_c (effort) and the tick.
    `crossed` says the signal has crossed the threshold since arming, either way (the slow
    window of the close opens there and stays open until the latch, unless `window_ticks`
    ticks pass without another crossing: a crossing in the air, not a contact). `mirror_run`
    counts consecutive ticks with I - I0 <= -dI_th: a squeeze read with the wrong sign.
    Callers feed only valid samples; the controller decides what an invalid one means.
    """

    __slots__ = (
        "threshold",
        "n_warm",
        "n_persist",
        "baseline",
        "tick",
        "i0",
        "run",
        "run_sum",
        "run_gap0",
        "mirror_run",
        "crossed",
        "window_ticks",
        "quiet",
        "latched",
        "x_c",
        "i_c",
        "latch_tick",
        "sigma",
        "spread",
        "_warm",
    )

    def __init__(
        self,
        threshold: float,
        n_warm: int = 10,
        n_persist: int = 3,
        baseline: str = "mean",
        window_ticks: int = 10**6,
    ):
        self.threshold = require_positive("detector.threshold", threshold, "effort units")
        self.n_warm = require_int_at_least("detector.n_warm", n_warm, 1)
        self.n_persist = require_int_at_least("detector.n_persist", n_persist, 1)
        self.baseline = require_choice("detector.baseline", baseline, BASELINES)
        # the slow window closes again after this many ticks without a crossing
        self.window_ticks = require_int_at_least("detector.slow_window_ticks", window_ticks, 1)
        self.reset()

    def reset(self) -> None:
        self.tick = -1
        self.i0: float | None = None
        self.run = 0  # consecutive ticks at or above threshold
        self.run_sum = 0.0  # their efforts summed (the latch's window mean, for the budget)
        self.run_gap0: float | None = None  # the gap at the run's first tick
        self.mirror_run = 0  # consecutive ticks at or below -threshold
        self.crossed = False
        self.quiet = 0  # ticks since the last crossing, either way
        self.latched = False
        self.x_c: float | None = None
        self.i_c: float | None = None
        self.latch_tick: int | None = None
        self.sigma: float | None = None  # sample std of the warm-up efforts
        self.spread: float | None = None  # the same without the sample farthest from I0
        self._warm: list[float] = []

    def rearm(self) -> None:
        """Back to the approach with the same baseline: nothing latched, the slow window open
        (a latch followed a crossing; it closes again after window_ticks quiet ticks)."""
        self.run, self.run_sum, self.run_gap0, self.mirror_run = 0, 0.0, None, 0
        self.crossed, self.quiet, self.latched = True, 0, False
        self.x_c = self.i_c = self.latch_tick = None

    @property
    def armed(self) -> bool:
        return self.i0 is not None

    @property
    def crossing(self) -> bool:
        """The signal is above threshold but the persistence window has not yet confirmed it."""
        return self.run > 0 and not self.latched

    def update(self, gap_m: float, effort: float) -> bool:
        """Feed one valid sample; returns whether contact is latched."""
        self.tick += 1
        if self.i0 is None:
            self._warm.append(effort)
            if len(self._warm) == self.n_warm:
                self._take_baseline()
            return False
        if self.latched:
            return True
        rise = effort - self.i0
        if rise <= -self.threshold:  # a squeeze read mirrored: slow down as for a crossing
            self.mirror_run += 1
            self.crossed = True
            self.quiet = 0
        else:
            self.mirror_run = 0
        if rise >= self.threshold:
            self.quiet = 0
            if self.run == 0:
                self.run_sum, self.run_gap0 = 0.0, gap_m
            self.run += 1
            self.run_sum += effort
            self.crossed = True
            if self.run >= self.n_persist:
                self.latched = True
                self.x_c = gap_m
                self.i_c = effort
                self.latch_tick = self.tick
        else:
            self.run = 0
            if self.crossed and rise > -self.threshold:
                self.quiet += 1
                if self.quiet >= self.window_ticks:  # a crossing in the air: back to speed
                    self.crossed = False
        return self.latched

    def _take_baseline(self) -> None:
        w = sorted(self._warm)
        n = len(w)
        if self.baseline == "median":
            i0 = w[n // 2] if n % 2 else 0.5 * (w[n // 2 - 1] + w[n // 2])
        else:
            i0 = math.fsum(w) / n
        self.i0 = i0
        self.sigma = _std(w)
        # The spread check must tolerate the one spike the median ignores.
        far = max(w, key=lambda v: abs(v - i0))
        rest = list(w)
        rest.remove(far)
        self.spread = _std(rest)


def _std(values: list[float]) -> float:
    n = len(values)
    if n < 2:
        return 0.0
    mean = math.fsum(values) / n
    var = math.fsum((v - mean) * (v - mean) for v in values) / (n - 1)
    return math.sqrt(var) if math.isfinite(var) else math.inf
