"""An analytic jaw-and-object plant for tests, examples and the controller-only demo.

The jaw gap moves at exactly the commanded velocity; the object is Hookean, F = k * delta with
delta = max(0, D - gap); the effort sensor reads I = I_idle + alpha * F + N(0, sigma^2). It is
the plant the paper's guarantee is stated for, with none of the simulator's contact dynamics.

With `clearance_m` the object starts that far from the fixed pad and the moving pad pushes it
across a table whose friction resists with `push_force_n` (infinite: an obstacle, the object
never slides): the pad compresses it until the force reaches push_force_n, then it slides
until it meets the fixed pad. Its strain is counted as delta / D throughout, as if the push's
force went all the way through it (a real push compresses it about half that).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class HookeanPlant:
    k: float  # object stiffness, N/m
    diameter_m: float  # object size D along the grasp axis, m
    alpha: float  # true effort units per newton
    i_idle: float = 0.12  # free-closing effort
    sigma: float = 0.0  # effort noise standard deviation
    gap0_m: float | None = None  # starting gap; default D + 2 mm
    control_period_s: float = 0.02
    seed: int = 0
    clearance_m: float = 0.0  # the object's distance from the fixed pad at the start
    push_force_n: float = float("inf")  # the table friction that resists a push
    gap_m: float = field(init=False)
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.gap_m = self.diameter_m + 2e-3 if self.gap0_m is None else self.gap0_m
        self._rng = np.random.default_rng(self.seed)

    @property
    def compression_m(self) -> float:
        return max(0.0, self.diameter_m + self.clearance_m - self.gap_m)

    @property
    def force(self) -> float:
        return self.k * self.compression_m

    @property
    def true_strain(self) -> float:
        return self.compression_m / self.diameter_m

    def read(self) -> tuple[float, float]:
        """(gap, effort) as the controller would sample them this tick."""
        noise = self._rng.normal(0.0, self.sigma) if self.sigma > 0 else 0.0
        return self.gap_m, self.i_idle + self.alpha * self.force + noise

    def advance(self, closing_velocity: float) -> None:
        self.gap_m = max(0.0, self.gap_m - closing_velocity * self.control_period_s)
        if self.clearance_m > 0.0 and self.force > self.push_force_n:  # it slides
            slid = self.gap_m + self.push_force_n / self.k - self.diameter_m
            self.clearance_m = max(0.0, slid)
