"""How many exact repeats betray a frozen effort reading (the guard's STUCK_EFFORT).

A live reading of a steady signal repeats by chance when the sensor quantises it: Feetech
Present_Load is a whole number of 0.1 % duty units, an STS3215's Present_Current one of
6.5 mA. With Gaussian noise sigma and quantum q, a signal sitting at s reads q j with
probability p_j = P((j - 1/2) q <= s + n < (j + 1/2) q), and n readings in a row agree with
probability sum_j p_j^n: the chance a live signal looks frozen for n ticks ending at a given
tick. `stuck_ticks_for` is the smallest n for which that stays below FALSE_ALARM at the worst
level s (a level at the centre of a quantum repeats most). The rule of thumb it replaces,
p_equal ~ q / (2 sqrt(pi) sigma) capped at 0.5 with independent agreements, holds only for
sigma >> q: at sigma = 0.46 q (3 mA of noise on 6.5 mA steps) two readings agree with
probability 0.56 and its 21 repeats came by chance once in 1000 ticks (43 are needed); at
sigma = q, 12 repeats once in 1e5 (15 are needed). At the Feetech defaults (sigma 4 units,
q 1) both give 7. Noise correlated from tick to tick (AR(1)) repeats more often than this
iid model says; a calibrated correlation is not used here.
"""

from __future__ import annotations

import functools
import math

# Per-tick false-alarm rate the stuck-sensor and spread checks are set for.
FALSE_ALARM = 1e-6
# Repeats an analogue reading (quantum 0) needs: it never repeats by chance, and a single
# repeat is what a reading one bus cycle stale looks like.
ANALOGUE_STUCK_TICKS = 3
# Past this many repeats (a noise far below the quantum: a live reading that sits still for
# minutes) the detector cannot tell frozen from still; the count is capped here (200 s at
# 50 Hz), and the docs say the check is then effectively off.
MAX_STUCK_TICKS = 10000
# Levels within one quantum the worst case is searched over (the sum is periodic in s).
_LEVELS = 64


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def repeat_probability(n: int, noise_sigma: float, quantum: float) -> float:
    """P(n successive readings of a steady signal are equal), worst level within a quantum."""
    if quantum <= 0.0:
        return 0.0
    r = noise_sigma / quantum
    span = int(math.ceil(9.0 * r)) + 1
    worst = 0.0
    for i in range(_LEVELS // 2 + 1):  # symmetric about the centre of a quantum
        s = i / _LEVELS
        total = 0.0
        for j in range(-span, span + 1):
            p = _phi((j + 0.5 - s) / r) - _phi((j - 0.5 - s) / r)
            total += p**n
        worst = max(worst, total)
    return worst


@functools.lru_cache(maxsize=256)
def stuck_ticks_for(noise_sigma: float, quantum: float) -> int:
    """The smallest run of exact repeats a live reading makes with probability <= FALSE_ALARM
    (ANALOGUE_STUCK_TICKS for an analogue one; at most MAX_STUCK_TICKS)."""
    if quantum <= 0.0:
        return ANALOGUE_STUCK_TICKS
    lo, hi = 2, 2
    while repeat_probability(hi, noise_sigma, quantum) > FALSE_ALARM:
        if hi >= MAX_STUCK_TICKS:
            return MAX_STUCK_TICKS
        lo, hi = hi, min(2 * hi, MAX_STUCK_TICKS)
    while lo < hi:  # the probability falls with n: bisect for the first n below the rate
        mid = (lo + hi) // 2
        if repeat_probability(mid, noise_sigma, quantum) > FALSE_ALARM:
            lo = mid + 1
        else:
            hi = mid
    return max(ANALOGUE_STUCK_TICKS, hi)
