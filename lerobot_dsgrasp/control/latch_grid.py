"""The latch model's key and the grids the floor is tabulated on (control/certificate.py).

Its own module so that both the independent-noise tail (certificate.py) and the correlated
one (correlated.py) can read them without importing each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Standard error of the baseline estimator per sigma / sqrt(N_warm). The median's is the
# asymptotic sqrt(pi / 2) = 1.2533, which over-states it for small N (for N = 10 the exact
# value is about 1.18): the conservative side.
BASELINE_SE_FACTOR = {"mean": 1.0, "median": math.sqrt(math.pi / 2.0)}

_N_PHASES = 24  # contact phases tried (at least); the floor is the worst of them
_PHASES_PER_SLOW_TICK = 4
_E_SPAN = 7.0  # baseline errors integrated over +-7 standard errors
_N_E = 57
_U_SPAN = 9.0  # standardised first-hit margins tabulated over +-9
_U_STEP = 0.02
_MAX_FAST_TICKS = 3000
_MAX_SLOW_TICKS = 20000
_NEVER_M = 1.0  # a latch quantile past a metre of compression means it never latches


@dataclass(frozen=True)
class LatchModel:
    """What the latch depends on, in force units and metres (one hashable key for the cache)."""

    k: float  # N/m, the binding stiffness k_min
    threshold_n: float  # dI_th / alpha
    sigma_n: float  # per-tick effort noise / alpha
    baseline_se_n: float  # standard error of I0 / alpha
    offset_n: float  # signed free-closing offset / alpha
    s_fast: float  # true jaw travel per fast tick, m
    s_slow: float  # true jaw travel per slow tick, m
    n_persist: int
    travel_scale: float = 1.0  # true travel per commanded metre (1 + the slope's error)
    window_ticks: int = 10**6  # ticks without a crossing after which the slow window closes
    # the admitted model (control/admitted.py)
    level_n: float = 0.0  # how far below the baseline the level may sit, newtons
    rho: float = 0.0  # AR(1) coefficient up to which the noise may be correlated
    delay_ticks: int = 0  # the effort reading's delay
    lag_ticks: float = 0.0  # the servo's first-order time constant, in ticks

    @property
    def timing_m(self) -> float:
        """True travel a late effort and a lagging servo add to the latch's compression: the
        jaw moves on at the approach speed while the reading is late, and catches up its
        goal's lead ((s_fast - s_slow) tau) once the slow window opens."""
        return self.delay_ticks * self.s_fast + self.lag_ticks * (self.s_fast - self.s_slow)
