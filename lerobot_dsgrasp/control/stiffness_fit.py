"""Online Hookean stiffness fit through the origin (paper 3.2 and 6.7), off by default.

k_hat = sum(F_hat * delta) / sum(delta^2),  delta = max(0, x_c - x)

A damage-free stop leaves little post-contact travel, so the slope is rarely identifiable;
the acceptance gate refuses an estimate until the travel spread and the slope's standard error
make it trustworthy. The paper disables the fit for every reported result; so do we.
"""

from __future__ import annotations

import math


class StiffnessFit:
    __slots__ = ("min_samples", "min_travel_m", "max_rel_se", "_sfd", "_sdd", "_sff", "_n", "_dmax")

    def __init__(self, min_samples: int, min_travel_m: float, max_rel_se: float):
        self.min_samples = min_samples
        self.min_travel_m = min_travel_m
        self.max_rel_se = max_rel_se
        self.reset()

    def reset(self) -> None:
        self._sfd = self._sdd = self._sff = 0.0
        self._n = 0
        self._dmax = 0.0

    def update(self, x_c: float, gap_m: float, f_hat: float) -> None:
        delta = x_c - gap_m
        if delta <= 0.0:
            return
        self._sfd += f_hat * delta
        self._sdd += delta * delta
        self._sff += f_hat * f_hat
        self._n += 1
        if delta > self._dmax:
            self._dmax = delta

    @property
    def k_hat(self) -> float | None:
        """The least-squares slope, or None before any post-contact travel."""
        return self._sfd / self._sdd if self._sdd > 0.0 else None

    def accepted(self) -> float | None:
        """k_hat if it passes the acceptance gate, else None."""
        k = self.k_hat
        if k is None or k <= 0.0 or self._n < self.min_samples or self._dmax < self.min_travel_m:
            return None
        residual = max(0.0, self._sff - k * self._sfd)
        se = math.sqrt(residual / (self._n - 1) / self._sdd)
        return k if se <= self.max_rel_se * k else None
