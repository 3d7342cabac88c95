"""The latch's tail under correlated noise (the admitted model's AR(1), control/admitted.py).

control/certificate.py computes the tail exactly for iid noise (a Markov chain in the run
counter); with AR(1) noise it calls `CorrelatedTail`, a bound that needs no independence
between the ticks (see the class).
"""

from __future__ import annotations

import math

import numpy as np

from .gaussian import normal_sf
from .latch_grid import (
    _E_SPAN,
    _MAX_FAST_TICKS,
    _MAX_SLOW_TICKS,
    _N_E,
    _N_PHASES,
    _PHASES_PER_SLOW_TICK,
    _U_SPAN,
    _U_STEP,
    LatchModel,
)

_RHO_GRID = 8  # correlations tried in [0, rho]: each union term is bounded at its worst


class CorrelatedTail:
    """x -> an upper bound on max over phases of P(compression at the latch > x), for AR(1)
    noise with any coefficient in [0, m.rho] (control/admitted.py).

    The run counter is no longer a Markov chain by itself, so the tail is bounded rather than
    computed. The first hit at fast tick t: P(first hit at t and no latch by x) is at most
    P(a miss at t - 1), and at most P(a hit at t) times the chance of no latch from a hit
    that only just cleared the threshold (the noise process is stochastically increasing in
    its start for rho >= 0, and the latch comes no later for higher readings). From that
    start, slow tick i misses with probability Phi(-(u + i kappa - rho^i u) / sqrt(1 -
    rho^(2i))); no latch by slow tick j needs a miss among its last N_persist ticks (a union
    over them, any dependence), and a slow window that closed on W quiet ticks needs a miss at
    a multiple of W (every W-run holds one). The baseline error is taken as independent of the
    ticks' noise (its correlation with the first ticks after the warm-up is left out).
    """

    def __init__(self, m: LatchModel):
        sig = m.sigma_n
        self.m = m
        kappa = m.k * m.s_slow / sig
        self.u_grid = np.arange(-_U_SPAN, _U_SPAN + _U_STEP / 2, _U_STEP)
        n_slow = int(math.ceil((2 * _U_SPAN + 8.0) / max(kappa, 1e-6))) + 4 * m.n_persist + 8
        n_slow = min(n_slow, _MAX_SLOW_TICKS)
        i = np.arange(n_slow)
        u = self.u_grid[:, None]
        miss = np.zeros((len(self.u_grid), n_slow))
        for rho in np.linspace(0.0, m.rho, _RHO_GRID):
            r_i = rho ** i[1:]
            sd = np.sqrt(np.maximum(1.0 - r_i * r_i, 1e-12))
            miss[:, 1:] = np.maximum(miss[:, 1:], normal_sf((u + i[1:] * kappa - r_i * u) / sd))
        csum = np.concatenate([np.zeros((len(self.u_grid), 1)), np.cumsum(miss, 1)], 1)
        lo = np.maximum(1, i - m.n_persist + 1)  # the last N_persist ticks up to j, after tick 0
        union = csum[:, i + 1] - csum[:, lo]
        w = min(m.window_ticks, n_slow)
        closing = np.zeros_like(miss)
        closing[:, w::w] = miss[:, w::w]
        union += np.cumsum(closing, 1)
        union[:, : m.n_persist - 1] = 1.0
        self.surv = np.minimum(1.0, union)
        # -- fast phase: the first hit's tick and margin, per phase and baseline error -----------
        if m.baseline_se_n > 0.0:
            e = np.linspace(-_E_SPAN, _E_SPAN, _N_E)
            wq = np.exp(-0.5 * e * e)
            e0, self.w = e * m.baseline_se_n, wq / wq.sum()
        else:
            e0, self.w = np.zeros(1), np.ones(1)
        n_phases = max(_N_PHASES, int(math.ceil(_PHASES_PER_SLOW_TICK * m.s_fast / m.s_slow)))
        phases = (np.arange(n_phases) + 0.5) / n_phases
        reach = m.threshold_n + m.level_n - m.offset_n + _E_SPAN * m.baseline_se_n
        reach += (_U_SPAN + 1) * sig
        n_fast = min(int(math.ceil(max(reach, 0.0) / (m.k * m.s_fast))) + 3, _MAX_FAST_TICKS)
        d = (phases[:, None, None] + np.arange(n_fast)[None, None, :]) * m.s_fast
        uf = (m.k * d + m.offset_n - m.threshold_n - m.level_n - e0[None, :, None]) / sig
        hit = normal_sf(-uf)
        missed_before = np.concatenate([np.ones_like(hit[..., :1]), 1.0 - hit[..., :-1]], 2)
        self.cap = np.minimum(missed_before, 1.0)  # P(a miss at t - 1), the first hit's bound
        self.hit = hit
        self.unhit = np.einsum("pe,e->p", 1.0 - hit[..., -1], self.w)
        self.d = np.broadcast_to(d, hit.shape)
        pos = (np.clip(uf, -_U_SPAN, _U_SPAN) + _U_SPAN) / _U_STEP
        # the survival bound falls with the margin: the grid point below is the safe side
        self.iu = np.minimum(np.floor(pos).astype(int), len(self.u_grid) - 1)

    def __call__(self, x: float) -> float:
        ticks = np.floor(np.minimum((x - self.d) / self.m.s_slow, 2.0**62)).astype(np.int64)
        j = np.clip(ticks, 0, self.surv.shape[1] - 1)
        s = np.where(ticks < 0, 1.0, self.surv[self.iu, j])
        term = np.minimum(self.cap, self.hit * s)
        per_phase = np.einsum("pet,e->p", term, self.w)
        return float(min(1.0, (per_phase + self.unhit).max()))
