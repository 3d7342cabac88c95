"""Amplitude-threshold contact detection with warm-up baseline and persistence (paper 3.1)."""

from __future__ import annotations

import math

from .validation import require_int_at_least, require_positive

DEFAULT_N_SIGMA = 3.3


def threshold_from_noise(sigma: float, n_sigma: float = DEFAULT_N_SIGMA) -> float:
    """dI_th placed at n_sigma times the measured free-closing effort noise (paper: 3-4 sigma)."""
    require_positive("sigma", sigma, "effort units")
    require_positive("n_sigma", n_sigma)
    return n_sigma * sigma


class ContactDetector:
    """Latch contact when I - I0 >= dI_th has held for N_persist consecutive ticks.

    I0 is the mean of the first N_warm samples (a single sample would carry its own noise
    into every later comparison; the mean shrinks that by sqrt(N_warm)). Detection is
    disarmed during warm-up. At the latch it records x_c (gap), I_c (effort) and the tick.
    Callers feed only valid samples; the controller decides what an invalid one means.
    """

    __slots__ = (
        "threshold",
        "n_warm",
        "n_persist",
        "tick",
        "i0",
        "run",
        "latched",
        "x_c",
        "i_c",
        "latch_tick",
        "_warm_sum",
        "_warm_sq",
        "_warm_n",
        "sigma",
    )

    def __init__(self, threshold: float, n_warm: int = 10, n_persist: int = 3):
        self.threshold = require_positive("detector.threshold", threshold, "effort units")
        self.n_warm = require_int_at_least("detector.n_warm", n_warm, 1)
        self.n_persist = require_int_at_least("detector.n_persist", n_persist, 1)
        self.reset()

    def reset(self) -> None:
        self.tick = -1
        self.i0: float | None = None
        self.run = 0  # consecutive ticks at or above threshold
        self.latched = False
        self.x_c: float | None = None
        self.i_c: float | None = None
        self.latch_tick: int | None = None
        self._warm_sum = 0.0
        self._warm_sq = 0.0
        self._warm_n = 0
        self.sigma: float | None = None  # sample std of the warm-up efforts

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
            self._warm_sum += effort
            self._warm_sq += effort * effort
            self._warm_n += 1
            if self._warm_n == self.n_warm:
                n = self.n_warm
                self.i0 = self._warm_sum / n
                var = (self._warm_sq - n * self.i0 * self.i0) / (n - 1) if n > 1 else 0.0
                self.sigma = math.sqrt(var) if var > 0.0 else 0.0
            return False
        if self.latched:
            return True
        if effort - self.i0 >= self.threshold:
            self.run += 1
            if self.run >= self.n_persist:
                self.latched = True
                self.x_c = gap_m
                self.i_c = effort
                self.latch_tick = self.tick
        else:
            self.run = 0
        return self.latched
