"""The close's own stiffness reading: a lower bound of k from the force against the jaw's travel.

Hold relief (control/relief.py) bounds the true strain by r_hat = F / (k_min D), which reads a
stiff object k / k_min times its true strain: the realistic preset's k = 10000 N/m cubes,
pushed across the table onto the fixed pad, commit at r_hat 4-5 % with a true strain of
0.8 % (docs/method.md section 6). The close already measured what tells them apart: while
both pads compress the object, the force rises k times the jaw's travel. This keeps the last
`window` samples of the close above the detector's threshold at which the jaw had travelled
further than ever before (by 2 um at least: a still or creeping jaw adds nothing, its samples
carry no slope), and at the commit fits F_hat = a + k delta with an intercept
(control/stiffness_fit.py) over them. Its lower confidence bound k_hat - z se(k_hat), over
the jaw map's slope upper bound 1 + e (a jaw that travelled more than measured compressed the
object more per newton), is the stiffness relief may assume.

Why it errs soft: samples before both pads carry the object (the moving pad sliding it across
the table) have a flat force, so a window that reaches into them fits a smaller slope; the
samples left out below the threshold are the low ones at the low-travel end, which only
flattens it too; a short or noisy window has a large se (at the relief's z, with the effort's
AR(1) factor: the sim robot's short close of a k = 4000 N/m cube passes no bound at all).
What it assumes: during the close the force proxy rises only by the compression (no outside
load then, no drift of the effort level as fast as the squeeze). A load that grows with the
travel (the arm pressing while the jaw closes) reads as stiffness; docs/method.md section 6
states it among what relief cannot bound.
"""

from __future__ import annotations

import math
from collections import deque

from .stiffness_fit import StiffnessFit

CLOSE_FIT_WINDOW = 20  # samples of new travel: a stiff object's rise from contact to rest
CLOSE_FIT_MIN_SAMPLES = 6  # an intercept, a slope and a residual with some spread
# A sample enters only this much past the last one: a jaw creeping under a force it no longer
# raises would otherwise fill the window with samples of no spread and push out the rise.
CLOSE_FIT_MIN_STEP_M = 2e-6


class CloseStiffness:
    """Feed every sample of the close with `add`; `lower_bound` at the commit."""

    __slots__ = ("window", "min_samples", "_samples", "_lowest")

    def __init__(self, window: int = CLOSE_FIT_WINDOW, min_samples: int = CLOSE_FIT_MIN_SAMPLES):
        self.window = window
        self.min_samples = min_samples
        self._samples: deque[tuple[float, float]] = deque(maxlen=window)
        self._lowest = float("inf")

    def reset(self) -> None:
        self._samples.clear()
        self._lowest = float("inf")

    def add(self, gap_m: float, f_hat: float) -> None:
        if gap_m < self._lowest - CLOSE_FIT_MIN_STEP_M:  # further than at any sample before
            self._lowest = gap_m
            self._samples.append((gap_m, f_hat))

    def lower_bound(self, z: float, slope_error: float = 0.0, rho: float = 0.0) -> float | None:
        """The fit's k_hat - z se over (1 + e), N/m; None with too few samples or no slope.
        rho: the effort noise's AR(1) coefficient; a slope fitted to samples taken in order
        has its variance raised about (1 + rho) / (1 - rho) by it."""
        if len(self._samples) < self.min_samples:
            return None
        top = self._samples[0][0]
        fit = StiffnessFit(self.min_samples, 0.0, float("inf"))
        for gap, f in self._samples:
            fit.update(top, gap, f)
        k = fit.lower_bound(z * math.sqrt((1.0 + rho) / (1.0 - rho)))
        return None if k is None or k <= 0.0 else k / (1.0 + slope_error)
