"""The certified floor: the true strain the latch may already have spent, at a stated risk.

The paper's floor (`detection_floor`, paper 6.3) is the noise-free strain spent before the
latch. With effort noise the latch fires later on some grasps: the baseline I0 reads high,
a sample just above the threshold reads low and the crossing waits a tick, a persistence run
is broken and restarts. The certified floor is the (1 - risk) quantile of the true strain at
the latch, at the binding corner of the certificate (k = k_min, the smallest declared D,
the worst contact phase, the calibrated sigma), plus the travel that can follow the latch
sample before the goal is corrected.

How it is computed (no sampling; exact for the model below, the worst contact phase taken
over a grid of 4 phases per slow tick of travel, plus a quarter tick for what lies between):
the detector is a Markov chain.
Contact starts at a phase phi of a fast tick; the approach moves s_fast = v_close dt per tick
until the first threshold crossing, then s_slow = v_slow dt per tick (the slow window stays
open until the latch). Sample t hits when k d_t + b + n_t - e0 >= dI_th (all in force units:
d_t the compression, b the signed free-closing offset, n_t ~ N(0, sigma) the tick's noise,
e0 ~ N(0, se) the baseline estimator's error). Given (phi, e0) the distribution of the first
hit is a product of hit probabilities; after it, the run counter is a small Markov chain whose
law depends only on the standardised margin u = (k d + b - dI_th - e0) / sigma at the first
hit and on the margin gained per slow tick, kappa = k s_slow / sigma. So the slow phase is
tabulated once over a grid of u, and the tail P(d_latch > x) is a sum over phases, baseline
errors and first-hit ticks. Hits before contact are ignored, which can only overstate the
floor (an early crossing slows the approach sooner).

Everything is in metres, newtons and the sensor's effort units; strain is a fraction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .floor_parts import FloorParts
from .gaussian import normal_isf, normal_sf
from .latch_grid import (
    _E_SPAN,
    _MAX_FAST_TICKS,
    _MAX_SLOW_TICKS,
    _N_E,
    _N_PHASES,
    _NEVER_M,
    _PHASES_PER_SLOW_TICK,
    _U_SPAN,
    _U_STEP,
    BASELINE_SE_FACTOR,
    LatchModel,
)


def latch_model(
    *,
    threshold: float,
    noise_sigma: float,
    alpha: float,
    k_min: float,
    v_close: float,
    v_slow: float,
    control_period_s: float,
    n_warm: int,
    n_persist: int,
    baseline: str = "median",
    free_closing_offset: float = 0.0,
    slope_error: float = 0.0,
    window_ticks: int = 10**6,
    admitted=None,
) -> LatchModel:
    """The latch model of a controller configuration (SI inputs, effort in sensor units).

    slope_error is the relative error the jaw map's slope may have: the jaw's true travel per
    commanded metre is up to 1 + slope_error. `admitted` (control/admitted.py, None: the
    ideal sensor) raises sigma to its confidence bound, the baseline's error by the AR(1)
    mean's variance factor, and adds the level shift and the timing travel.
    """
    try:
        factor = BASELINE_SE_FACTOR[baseline]
    except KeyError:
        raise ValueError(
            f"detector.baseline={baseline!r} is invalid: expected one of "
            f"{', '.join(BASELINE_SE_FACTOR)}"
        ) from None
    scale = 1.0 + slope_error
    extra: dict = {}
    if admitted is not None and not admitted.is_ideal:
        sigma_ucb = noise_sigma * admitted.sigma_factor()
        factor *= math.sqrt(admitted.mean_variance_factor(n_warm))
        extra = dict(
            level_n=admitted.level_shift(noise_sigma) / alpha,
            rho=admitted.ar1_rho,
            delay_ticks=admitted.delay_ticks,
            lag_ticks=admitted.servo_lag_ms * 1e-3 / control_period_s,
        )
        noise_sigma = sigma_ucb
    return LatchModel(
        k=float(k_min),
        threshold_n=threshold / alpha,
        sigma_n=noise_sigma / alpha,
        baseline_se_n=factor * noise_sigma / alpha / math.sqrt(n_warm),
        offset_n=free_closing_offset / alpha,
        s_fast=scale * v_close * control_period_s,
        s_slow=scale * v_slow * control_period_s,
        n_persist=int(n_persist),
        travel_scale=scale,
        window_ticks=int(window_ticks),
        **extra,
    )


def noise_free_latch_m(m: LatchModel) -> float:
    """Compression at the latch with no noise and the worst phase: the crossing tick lands a
    whole fast tick past the threshold point, then N_persist - 1 slow ticks."""
    th = m.threshold_n + m.level_n
    return max(0.0, (th - m.offset_n) / m.k) + m.s_fast + (m.n_persist - 1) * m.s_slow


def baseline_only_latch_m(m: LatchModel, risk: float) -> float:
    """As noise_free_latch_m with the baseline error at its (1 - risk) quantile."""
    e0 = normal_isf(risk) * m.baseline_se_n
    th = m.threshold_n + m.level_n
    return max(0.0, (th - m.offset_n + e0) / m.k) + m.s_fast + (m.n_persist - 1) * m.s_slow


@lru_cache(maxsize=4096)  # a design's settings (studies/design.py)
def latch_quantile_m(m: LatchModel, risk: float) -> float:
    """The (1 - risk) quantile of the compression at the latch sample, worst phase (metres),
    with the timing travel of the admitted model (`LatchModel.timing_m`)."""
    if m.sigma_n <= 0.0:
        free = baseline_only_latch_m(m, risk) if m.baseline_se_n > 0 else noise_free_latch_m(m)
        return free + m.timing_m
    q = _tail_quantile(_LatchTail(m), m, risk)
    if m.rho > 0.0:
        from .correlated import ar1_tails  # it uses this module's grids

        for tail in ar1_tails(m):  # the worst over a grid of rho in [0, m.rho]
            q = max(q, _tail_quantile(tail, m, risk))
    # A phase between grid points can do a little worse than the grid's worst (the tail's
    # plateaus are a slow tick wide, sampled 4 times): a quarter slow tick more covers it.
    return q + 0.25 * m.s_slow + m.timing_m


def _tail_quantile(tail, m: LatchModel, risk: float) -> float:
    """The smallest x (to 1 nm) with tail(x) <= risk; inf if past a metre."""
    lo, hi = 0.0, noise_free_latch_m(m) + 20.0 * (m.sigma_n + m.baseline_se_n) / m.k + 4 * m.s_fast
    while tail(hi) > risk:  # the bracket must hold the quantile
        hi *= 2.0
        if hi > _NEVER_M:
            # More than the risk never latches within the tabulated close (the slow window
            # closes on quiet ticks first, or the close is too slow to tabulate): no floor.
            return math.inf
    while hi - lo > 1e-9:  # 1 nm of compression (3e-6 % of a 35 mm object)
        mid = 0.5 * (lo + hi)
        if tail(mid) > risk:
            lo = mid
        else:
            hi = mid
    return hi


class _LatchTail:
    """x -> max over contact phases of P(compression at the latch > x)."""

    def __init__(self, m: LatchModel):
        sig = m.sigma_n
        kappa = m.k * m.s_slow / sig  # margin gained per slow tick, in sigmas
        self.m = m
        # -- slow phase: survival S[u, j] = P(not latched within j slow ticks | margin u) ----
        self.u_grid = np.arange(-_U_SPAN, _U_SPAN + _U_STEP / 2, _U_STEP)
        n_slow = int(math.ceil((2 * _U_SPAN + 8.0) / max(kappa, 1e-6))) + 4 * m.n_persist + 8
        n_slow = min(n_slow, _MAX_SLOW_TICKS)
        self.surv = _slow_survival(
            self.u_grid, kappa, m.n_persist, n_slow, min(m.window_ticks, n_slow)
        )
        # -- fast phase: where the first hit lands and with what probability ---------------
        if m.baseline_se_n > 0.0:
            e = np.linspace(-_E_SPAN, _E_SPAN, _N_E)
            w = np.exp(-0.5 * e * e)
            self.e0 = e * m.baseline_se_n
            self.w = w / w.sum()
        else:
            self.e0, self.w = np.zeros(1), np.ones(1)
        # The tail jumps with the phase (where a slow tick's boundary meets x) and is smooth
        # in between: a grid with _PHASES_PER_SLOW_TICK points a slow tick samples every
        # plateau near its edge, where the worst phase lies (latch_quantile_m adds the rest).
        n_phases = max(_N_PHASES, int(math.ceil(_PHASES_PER_SLOW_TICK * m.s_fast / m.s_slow)))
        phases = (np.arange(n_phases) + 0.5) / n_phases
        reach = m.threshold_n + m.level_n - m.offset_n + _E_SPAN * m.baseline_se_n
        reach += (_U_SPAN + 1) * sig
        n_fast = min(int(math.ceil(max(reach, 0.0) / (m.k * m.s_fast))) + 3, _MAX_FAST_TICKS)
        d = (phases[:, None, None] + np.arange(n_fast)[None, None, :]) * m.s_fast
        u = (m.k * d + m.offset_n - m.threshold_n - m.level_n - self.e0[None, :, None]) / sig
        hit = normal_sf(-u)
        miss_before = np.cumprod(1.0 - hit, axis=2)
        miss_before = np.concatenate([np.ones_like(miss_before[..., :1]), miss_before[..., :-1]], 2)
        self.p_first = miss_before * hit  # (phase, e0, tick)
        # A close too slow to be tabulated: what has not crossed by then counts as past any x.
        self.unhit = np.einsum("pe,e->p", miss_before[..., -1] * (1.0 - hit[..., -1]), self.w)
        self.d_first = np.broadcast_to(d, self.p_first.shape)
        # Flatten to the (phase, e0, tick) entries that carry probability; each weighed by its
        # baseline error's quadrature weight. What is dropped is below 1e-14 in all.
        weight = self.p_first * self.w[None, :, None]
        keep = weight > 1e-16
        self.n_phases = n_phases
        self.phase = np.broadcast_to(np.arange(n_phases)[:, None, None], weight.shape)[keep]
        self.weight = weight[keep]
        self.d = self.d_first[keep]
        u = np.broadcast_to(u, weight.shape)[keep]
        # interpolation weights of each first-hit margin on the u grid
        pos = (np.clip(u, -_U_SPAN, _U_SPAN) + _U_SPAN) / _U_STEP
        self.iu = np.minimum(np.floor(pos).astype(int), len(self.u_grid) - 2)
        self.fu = pos - self.iu

    def __call__(self, x: float) -> float:
        ticks = np.floor(np.minimum((x - self.d) / self.m.s_slow, 2.0**62)).astype(np.int64)
        before = ticks < 0  # the first hit itself is already past x
        j = np.clip(ticks, 0, self.surv.shape[1] - 1)
        s = (1.0 - self.fu) * self.surv[self.iu, j] + self.fu * self.surv[self.iu + 1, j]
        s = np.where(before, 1.0, s)
        per_phase = np.bincount(self.phase, self.weight * s, minlength=self.n_phases)
        return float((per_phase + self.unhit).max())


def _slow_survival(
    u: np.ndarray, kappa: float, n_persist: int, n_slow: int, window_ticks: int
) -> np.ndarray:
    """S[:, j] = P(the run has not reached N_persist within j slow ticks after the first hit).

    The first hit is slow tick 0 with the run at 1; tick j hits with probability
    Phi(u + j kappa) and a miss resets the run. After window_ticks misses in a row the slow
    window closes (what a false crossing in the air needs); that mass is kept as "not
    latched" for ever, which overstates the tail by its tiny probability rather than model
    the fast ticks that would follow.
    """
    surv = np.empty((len(u), n_slow))
    if n_persist == 1:
        surv[:] = 0.0
        return surv
    run = np.zeros((n_persist, len(u)))  # run[r] for r >= 1: P(run == r, not latched)
    closes = window_ticks < n_slow  # else the window stays open: one "missed" state will do
    streak = np.zeros((window_ticks if closes else 2, len(u)))  # streak[m]: m misses in a row
    closed = np.zeros(len(u))
    run[1] = 1.0
    surv[:, 0] = 1.0
    for j in range(1, n_slow):
        h = normal_sf(-(u + j * kappa))
        miss = 1.0 - h
        from_runs = run[1:].sum(0)
        from_streaks = streak[1:].sum(0)
        nxt_run = np.zeros_like(run)
        nxt_run[2:] = run[1:-1] * h  # run[N-1] hit: latched, gone
        nxt_run[1] = from_streaks * h
        nxt_streak = np.zeros_like(streak)
        if not closes:
            nxt_streak[1] = (from_runs + from_streaks) * miss
        elif window_ticks > 1:
            nxt_streak[1] = from_runs * miss
            nxt_streak[2:] = streak[1:-1] * miss
            closed = closed + streak[-1] * miss
        else:
            closed = closed + from_runs * miss
        run, streak = nxt_run, nxt_streak
        surv[:, j] = run[1:].sum(0) + streak[1:].sum(0) + closed
    return surv


@dataclass(frozen=True)
class Certificate:
    """The certified floor of one controller configuration, for any object size D."""

    model: LatchModel
    risk: float  # the latch's share of the per-grasp risk
    goal_resolution_m: float = 0.0

    @property
    def latch_quantile_m(self) -> float:
        """Compression at the latch sample that is exceeded with probability `risk`."""
        return latch_quantile_m(self.model, self.risk)

    @property
    def lag_m(self) -> float:
        """One slow tick: the jaw may still travel it after the latch sample."""
        return self.model.s_slow

    def parts(self, diameter_m: float) -> FloorParts:
        m, d = self.model, diameter_m
        threshold_term = m.threshold_n / (m.k * d)
        offset_term = max(-m.offset_n / (m.k * d), -threshold_term) + 0.0  # no -0.000
        free = noise_free_latch_m(m)
        base = baseline_only_latch_m(m, self.risk) if m.baseline_se_n > 0 else free
        drift = m.level_n / (m.k * d)
        return FloorParts(
            threshold=threshold_term,
            offset=offset_term,
            phase=m.s_fast / d,
            slow_window=(m.n_persist - 1) * m.s_slow / d,
            baseline_noise=(base - free) / d,
            latch_noise=max(0.0, self.latch_quantile_m - m.timing_m - base) / d,
            lag=self.lag_m / d,
            goal_tick=self.goal_resolution_m / d,
            risk=self.risk,
            drift=drift,
            timing=m.timing_m / d,
        )


def certified_floor(
    *,
    threshold: float,
    noise_sigma: float,
    alpha: float,
    k_min: float,
    diameter_m: float,
    v_close: float,
    v_slow: float,
    control_period_s: float,
    n_warm: int,
    n_persist: int,
    risk: float,
    baseline: str = "median",
    free_closing_offset: float = 0.0,
    slope_error: float = 0.0,
    goal_resolution_m: float = 0.0,
    window_ticks: int = 10**6,
) -> FloorParts:
    """The certified floor at the binding corner (k_min, this D, worst phase), in parts.

    risk is the latch's share of the per-grasp risk: the probability that the true strain at
    the latch exceeds `FloorParts.latch`.
    """
    model = latch_model(
        threshold=threshold,
        noise_sigma=noise_sigma,
        alpha=alpha,
        k_min=k_min,
        v_close=v_close,
        v_slow=v_slow,
        control_period_s=control_period_s,
        n_warm=n_warm,
        n_persist=n_persist,
        baseline=baseline,
        free_closing_offset=free_closing_offset,
        slope_error=slope_error,
        window_ticks=window_ticks,
    )
    return Certificate(model, risk, goal_resolution_m).parts(diameter_m)
