"""Sensor and servo conditions between the analytic plant and the controller (issue 19).

The plant of studies/certificate.py reads the ideal sensor the certificate was first stated for
(iid Gaussian effort, a stationary level, no delay, a jaw at its goal). A `Condition` puts a
real servo's departures from that between the plant and the controller, from the first tick
of the close on (before the latch as well as in the hold), each at a stated size:

- a level offset: a step after the baseline, a ramp over a tick range, or a drop when the
  slow window opens (a speed-dependent drive friction), in noise sigmas;
- the effort reading `delay_ticks` late (the drive reports the load of an earlier tick);
- a first-order servo lag: the jaw follows its goal with time constant `lag_s`;
- AR(1) noise with coefficient `rho` (same marginal sigma), and a true sigma `sigma_scale`
  times the calibrated one.

The noise is drawn here (the plant is built noise-free), so each condition changes only what
it names. `covers` says in words what a row of the study covers.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from lerobot_dsgrasp.sim.plant import HookeanPlant


@dataclass(frozen=True)
class Condition:
    name: str = "none"
    level_sigmas: float = 0.0  # the level's offset (sigmas, signed)
    level_from: int = -1  # tick where the offset starts (-1: none; "window": see window_drop)
    level_to: int = -1  # tick where a ramp reaches its full size (<= level_from: a step)
    window_drop: bool = False  # the offset steps in when the detector's slow window opens
    delay_ticks: int = 0
    lag_s: float = 0.0
    rho: float = 0.0
    sigma_scale: float = 1.0

    @property
    def covers(self) -> str:
        """What this condition is, in words, for a study's row."""
        parts = []
        if self.window_drop:
            parts.append(f"level {self.level_sigmas:+g} sigma from the slow window's opening")
        elif self.level_from >= 0:
            if self.level_to > self.level_from:
                parts.append(
                    f"level ramps {self.level_sigmas:+g} sigma over ticks "
                    f"{self.level_from}-{self.level_to}"
                )
            else:
                parts.append(f"level steps {self.level_sigmas:+g} sigma at tick {self.level_from}")
        if self.delay_ticks:
            parts.append(f"effort {self.delay_ticks} tick(s) late")
        if self.lag_s:
            parts.append(f"servo first-order lag {self.lag_s * 1e3:g} ms")
        if self.rho:
            parts.append(f"AR(1) rho {self.rho:g}")
        if self.sigma_scale != 1.0:
            parts.append(f"sigma {self.sigma_scale:g}x the calibrated")
        return ", ".join(parts) or "the ideal sensor (iid, stationary, no delay or lag)"

    def admitted_by(self, model) -> bool:
        """Inside the admitted model (control/admitted.py) at this condition's size."""
        return (
            abs(self.level_sigmas) <= model.drift_sigmas
            and self.delay_ticks <= model.delay_ticks
            and self.lag_s * 1e3 <= model.servo_lag_ms
            and self.rho <= model.ar1_rho
            and self.sigma_scale <= model.sigma_factor()
        )

    def level(self, t: int, window_open: bool) -> float:
        """The level's offset at tick t, in sigmas."""
        if self.window_drop:
            return self.level_sigmas if window_open else 0.0
        if self.level_from < 0 or t < self.level_from:
            return 0.0
        if self.level_to <= self.level_from:
            return self.level_sigmas
        return self.level_sigmas * min(
            1.0, (t - self.level_from) / (self.level_to - self.level_from)
        )


class ConditionedSensor:
    """The plant as a controller under `condition` sees and drives it."""

    def __init__(self, plant: HookeanPlant, condition: Condition, sigma: float, seed: int):
        if plant.sigma:
            raise ValueError("ConditionedSensor draws the noise itself: build the plant noise-free")
        self.plant, self.c, self.sigma = plant, condition, sigma
        self._rng = np.random.default_rng([seed, 37])
        self._noise = 0.0
        self._late: deque[float] = deque(maxlen=condition.delay_ticks + 1)
        self._goal = plant.gap_m
        self.t = 0

    def read(self, window_open: bool) -> tuple[float, float]:
        c, p = self.c, self.plant
        gap, clean = p.read()
        s = self.sigma * c.sigma_scale
        w = self._rng.normal(0.0, s)
        # stationary AR(1) with the same marginal sigma: its first value is drawn from it
        self._noise = w if self.t == 0 else c.rho * self._noise + math.sqrt(1 - c.rho**2) * w
        effort = clean + self._noise + c.level(self.t, window_open) * self.sigma
        self._late.append(effort)
        self.t += 1
        return gap, self._late[0]  # the oldest kept: delay_ticks late once the buffer is full

    def advance(self, command: float) -> None:
        p, dt = self.plant, self.plant.control_period_s
        self._goal -= command * dt
        if self.c.lag_s <= 0.0:
            p.advance(command)
            return
        # first-order lag toward the goal over one tick, exactly (the goal held over the tick)
        target = p.gap_m + (self._goal - p.gap_m) * (1.0 - math.exp(-dt / self.c.lag_s))
        p.advance((p.gap_m - target) / dt)


# The issue's table (issue 19), before the latch as well as after it. Ticks count from the
# close's first sample; the baseline is ticks 0-9 (N_warm = 10).
ISSUE_CONDITIONS = (
    Condition("none"),
    Condition("step -1 sigma after the baseline", level_sigmas=-1.0, level_from=10),
    Condition(
        "ramp -2 sigma over warm-up and approach", level_sigmas=-2.0, level_from=0, level_to=40
    ),
    Condition("ramp -2 sigma over ticks 10-20", level_sigmas=-2.0, level_from=10, level_to=20),
    Condition("drop 2 sigma at the slow window", level_sigmas=-2.0, window_drop=True),
    Condition("effort 1 tick late", delay_ticks=1),
    Condition("servo lag 20 ms", lag_s=0.02),
    Condition("AR(1) rho 0.5", rho=0.5),
    Condition("sigma 1.2x", sigma_scale=1.2),
)
