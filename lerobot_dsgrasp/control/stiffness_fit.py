"""Online Hookean stiffness fit (paper 3.2 and 6.7), off by default, with an intercept.

The paper's estimator is the slope through the origin from x_c,
k_hat = sum(F_hat delta) / sum(delta^2) with delta = max(0, x_c - x). The latch fires with the
object already compressed (the threshold term and the persistence travel), so F_hat at
delta = 0 is not 0 and the through-origin slope reads high: k = 3000 N/m read 3609 and the
grasp ended at 6.1 % against a bound of 3.3 %. Here the fit has an intercept,
F_hat = a + k delta, and what it hands the controller is a lower confidence bound
k_hat - z se(k_hat), so noise in a short fit errs soft (the safe side). The acceptance gate
refuses an estimate until the travel spread and the slope's standard error allow one; a
damage-free stop rarely passes it, which is why the paper disables the fit, and so do we.
"""

from __future__ import annotations

import math

LOWER_BOUND_Z = 3.0  # one-sided, about 1e-3 of reading stiffer than the object


class StiffnessFit:
    __slots__ = (
        "min_samples",
        "min_travel_m",
        "max_rel_se",
        "_n",
        "_sd",
        "_sf",
        "_sdd",
        "_sdf",
        "_sff",
        "_dmax",
    )

    def __init__(self, min_samples: int, min_travel_m: float, max_rel_se: float):
        self.min_samples = max(3, min_samples)  # an intercept and a slope need 3 for a residual
        self.min_travel_m = min_travel_m
        self.max_rel_se = max_rel_se
        self.reset()

    def reset(self) -> None:
        self._n = 0
        self._sd = self._sf = self._sdd = self._sdf = self._sff = 0.0
        self._dmax = 0.0

    def update(self, x_c: float, gap_m: float, f_hat: float) -> None:
        delta = x_c - gap_m
        if delta < 0.0:  # more open than at the latch: off the compression curve
            return
        self._n += 1
        self._sd += delta
        self._sf += f_hat
        self._sdd += delta * delta
        self._sdf += delta * f_hat
        self._sff += f_hat * f_hat
        self._dmax = max(self._dmax, delta)

    def _slope(self) -> tuple[float, float] | None:
        """(k_hat, its standard error), or None while the travel has no spread."""
        n = self._n
        if n < 3:
            return None
        sxx = self._sdd - self._sd * self._sd / n
        if sxx <= 0.0:
            return None
        sxy = self._sdf - self._sd * self._sf / n
        syy = self._sff - self._sf * self._sf / n
        k = sxy / sxx
        residual = max(0.0, syy - k * sxy)
        return k, math.sqrt(residual / (n - 2) / sxx)

    @property
    def k_hat(self) -> float | None:
        """The least-squares slope, or None before the travel has any spread."""
        fit = self._slope()
        return None if fit is None else fit[0]

    def lower_bound(self, z: float) -> float | None:
        """k_hat - z se(k_hat) with no gate beyond the fit's own (None: no spread yet)."""
        fit = self._slope()
        return None if fit is None else fit[0] - z * fit[1]

    def accepted(self) -> float | None:
        """The slope's lower confidence bound if the fit passes the gate, else None."""
        fit = self._slope()
        if fit is None or self._n < self.min_samples or self._dmax < self.min_travel_m:
            return None
        k, se = fit
        if k <= 0.0 or se > self.max_rel_se * k:
            return None
        return k - LOWER_BOUND_Z * se
