"""The close's own stiffness reading: a lower bound of k from the force against the jaw's travel.

Hold relief (control/relief.py) bounds the true strain by r_hat = F / (k_min D), which reads a
stiff object k / k_min times its true strain: the realistic preset's k = 10000 N/m cubes,
pushed across the table onto the fixed pad, commit at r_hat 4-5 % with a true strain of
0.8 % (docs/method.md section 6). The close already measured what tells them apart: while
both pads compress the object, the force rises k times the jaw's travel. When relief asks
(once per grasp) this fits F_hat = a + k delta with an intercept (control/stiffness_fit.py)
over two windows of the close's samples, each the last `window` at which the jaw had
travelled further than ever before (by 2 um at least: a still or creeping jaw adds nothing,
its samples carry no slope):

- all of them: the rise and what came just before it (a push's or the free close's flat
  force, which only flattens the fit);
- those above the detector's threshold: the rise alone where the close sped toward the
  object (the analytic plant's 4 mm/s close leaves one sample of rise among the last 20),
  with the risk that a noise crossing far back in the travel flattens it instead.

Both windows also take the hold's samples that the jaw was commanded closed into (the hold
law's re-closes, each a little travel with its force rise) without pushing the close's out:
a close too short to pass the bound can pass it with them. A hold sample the jaw was not
commanded into (the arm's load pressing the jaw closed) is left out: its force is not the
jaw's travel's.

Each fit's lower confidence bound k_hat - z se(k_hat), at half the risk (the larger of the two
is then a bound at the whole), over the jaw map's slope upper bound 1 + e (a jaw that
travelled more than measured compressed the object more per newton), is the stiffness relief
may assume; se takes the effort noise's AR(1) factor.

Why it errs soft: the samples before both pads carry the object have a flat force, and the
ones left out below the threshold are the low ones at the low-travel end: either flattens the
fit; a short or noisy window has a large se (the sim robot's short close of a k = 4000 N/m
cube on a frictionless table passes no bound). What it assumes: during the close the force
proxy rises only by the compression (no outside load then, no drift of the effort level as
fast as the squeeze). A load that grows with the travel (the arm pressing while the jaw
closes) reads as stiffness; docs/method.md section 6 states it among what relief cannot bound.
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
HELD_SAMPLES = 200  # the hold's re-closes kept beside the close's window (a bound on memory)


class CloseStiffness:
    """Feed every sample of the close with `add`, the hold's with `add_held`; `lower_bound`
    when relief asks."""

    __slots__ = ("window", "min_samples", "_all", "_above", "_held", "_lowest", "_lowest_above")

    def __init__(self, window: int = CLOSE_FIT_WINDOW, min_samples: int = CLOSE_FIT_MIN_SAMPLES):
        self.window = window
        self.min_samples = min_samples
        self._all: deque[tuple[float, float]] = deque(maxlen=window)
        self._above: deque[tuple[float, float]] = deque(maxlen=window)
        self._held: deque[tuple[float, float]] = deque(maxlen=HELD_SAMPLES)
        self.reset()

    def reset(self) -> None:
        self._all.clear()
        self._above.clear()
        self._held.clear()
        self._lowest = self._lowest_above = math.inf

    def add(self, gap_m: float, f_hat: float, above_threshold: bool) -> None:
        if gap_m < self._lowest - CLOSE_FIT_MIN_STEP_M:  # further than at any sample before
            self._lowest = gap_m
            self._all.append((gap_m, f_hat))
        if above_threshold and gap_m < self._lowest_above - CLOSE_FIT_MIN_STEP_M:
            self._lowest_above = gap_m
            self._above.append((gap_m, f_hat))

    def add_held(self, gap_m: float, f_hat: float) -> None:
        """A sample of the hold the jaw was commanded closed into (the hold law's re-close):
        added to both windows without pushing the close's samples out."""
        if gap_m < min(self._lowest, self._lowest_above) - CLOSE_FIT_MIN_STEP_M:
            self._lowest = self._lowest_above = gap_m
            self._held.append((gap_m, f_hat))

    def lower_bound(self, z: float, slope_error: float = 0.0, rho: float = 0.0) -> float | None:
        """The larger of the two windows' k_hat - z se over (1 + e), N/m (z: each window's,
        at half the risk); None where neither has enough samples and a slope.
        rho: the effort noise's AR(1) coefficient; a slope fitted to samples taken in order
        has its variance raised about (1 + rho) / (1 - rho) by it."""
        z_ar = z * math.sqrt((1.0 + rho) / (1.0 - rho))
        held = list(self._held)
        windows = (list(self._all) + held, list(self._above) + held)
        bounds = [b for b in (self._fit(w, z_ar) for w in windows) if b]
        return max(bounds) / (1.0 + slope_error) if bounds else None

    def _fit(self, samples: list[tuple[float, float]], z: float) -> float | None:
        if len(samples) < self.min_samples:
            return None
        top = samples[0][0]
        fit = StiffnessFit(self.min_samples, 0.0, float("inf"))
        for gap, f in samples:
            fit.update(top, gap, f)
        k = fit.lower_bound(z)
        return k if k is not None and k > 0.0 else None
