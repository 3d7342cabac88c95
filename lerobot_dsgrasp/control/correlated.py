"""The latch's tail under AR(1) noise (the admitted model's `ar1_rho`, control/admitted.py).

With iid noise the detector is a Markov chain in its run counter (control/certificate.py).
With AR(1) noise, n_t = rho n_(t-1) + sqrt(1 - rho^2) w_t, it is one in (run counter, the
previous tick's noise): the tail is computed on a grid of that noise (`_Z_STEP` sigma wide
bins over +-_Z_SPAN, each bin's mass carried at its midpoint; the hit at each tick is split at
the threshold exactly from the bin's point), the same way in both phases. The midpoint rule is
not one-sided; against grids 2 and 4 times finer it over-states the tail at the floor's risk
by 1-3 % (rho 0.5, 0.8 and the robot's defaults: the review of issue 19's second round):

- fast phase, per (contact phase, baseline error): from the noise's stationary law, each
  tick splits the noise grid into the mass that hits (the first hit, at that tick, carrying
  its noise value into the slow phase) and the mass that misses (on to the next tick);
- slow phase: after a first hit with deterministic margin u (sigmas) and noise z0, slow
  tick j has margin u + j kappa. On a margin grid kappa apart the survival V_j(u, z0) =
  P(no latch in the next j slow ticks) follows by a backward recursion over j (one matrix
  product a tick), tabulated once; a first hit between grid points interpolates linearly.

The slow window closing on W quiet ticks is not a state of the chain (W is about 90 ticks at
the default close): the close is counted as never latching, and its probability is bounded
apart and added, P(close) <= sum over a >= W of P(misses at ticks a - L + 1 .. a), L = min(W,
12), each from the noise just at the threshold at the first hit (misses are monotone in the
noise path and the path in its start, for rho >= 0: the lowest start the hit allows is the
worst). The baseline error is independent of the ticks' noise in this model; for rho >= 0
they correlate positively (the warm-up's noise persists), which lifts the readings of the
closes whose baseline read high, the late ones, so leaving it out is the safe side.

The floor takes the worst of rho = 0 (the iid chain) and rho_max (`ar1_tails`): the quantile
is non-decreasing in rho in every setting measured (docs/method.md section 1), an observation,
not a theorem. At rho = 0 the transition does not depend on
the previous noise and the tail is the iid chain's (tests/test_control_ar1.py checks it
against certificate._LatchTail).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .gaussian import normal_sf
from .latch_grid import (
    _E_SPAN,
    _MAX_FAST_TICKS,
    _N_E,
    _N_PHASES,
    _PHASES_PER_SLOW_TICK,
    _U_SPAN,
    LatchModel,
)

_Z_SPAN = 6.5  # the previous tick's noise, tabulated over +-6.5 sigma
_Z_STEP = 0.25
_U_LO, _U_HI = -7.0, 8.0  # slow-phase margins tabulated (a hit below -7 sigma: never latches)
_RUN_MISSES = 12  # L: consecutive misses the window-closing bound asks for
_RHO_POINTS = (1.0,)  # fractions of rho_max tried besides 0 (the iid chain; method.md 1)
_MAX_SLOW_GRID = 2500  # margin grid points (kappa apart) the slow table may take
_MISS_MARGIN = 6.0  # L misses all at a margin above 6 sigma: below 1e-16, left out


def _cdf(x):
    return normal_sf(-np.asarray(x, dtype=float))


class _NoiseGrid:
    """The previous tick's noise on bins `_Z_STEP` wide, and one tick's transition."""

    def __init__(self, rho: float):
        g = int(round(2 * _Z_SPAN / _Z_STEP))
        inner = -_Z_SPAN + _Z_STEP * np.arange(1, g)
        self.edges = np.concatenate([[-np.inf], inner, [np.inf]])
        self.z = -_Z_SPAN + _Z_STEP * (np.arange(g) + 0.5)
        self.rho, self.s = rho, math.sqrt(max(1.0 - rho * rho, 1e-12))
        self.cdf = _cdf((self.edges[None, :] - rho * self.z[:, None]) / self.s)
        self.T = np.diff(self.cdf, axis=1)  # T[i, b]: from the midpoint of bin i into bin b

    def split(self, p: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(hit, miss) mass per noise bin after one tick: rows of p are distributions over
        the previous noise's bins, mu the rows' margins (a hit: noise >= -mu)."""
        full = p @ self.T
        miss_total = np.einsum(
            "ri,ri->r", p, _cdf((-mu[:, None] - self.rho * self.z[None, :]) / self.s)
        )
        c = self.cut(mu)
        rows = np.arange(len(c))
        before_c = np.where(c > 0, np.cumsum(full, axis=1)[rows, np.maximum(c - 1, 0)], 0.0)
        miss = np.where(np.arange(len(self.z))[None, :] < c[:, None], full, 0.0)
        miss[rows, c] = np.minimum(np.clip(miss_total - before_c, 0.0, None), full[rows, c])
        return np.clip(full - miss, 0.0, None), miss

    def cut(self, mu: np.ndarray) -> np.ndarray:
        """The bin holding the threshold -mu."""
        return np.clip(np.searchsorted(self.edges, -mu, side="right") - 1, 0, len(self.z) - 1)


@lru_cache(maxsize=2)  # a speed search (control/floor.py) varies v_close, not the slow window
def _slow_phase(kappa: float, n_persist: int, window_ticks: int, rho: float) -> _SlowPhase:
    return _SlowPhase(_NoiseGrid(rho), kappa, n_persist, window_ticks)


class _SlowPhase:
    """After a first hit with margin u (a grid kappa apart) and noise z0: surv[j, u, z0] =
    P(no latch in the next j slow ticks), and closing[u] bounding P(the window closes)."""

    def __init__(self, grid: _NoiseGrid, kappa: float, n_persist: int, window_ticks: int):
        self.grid = grid
        n_u = int(math.ceil((_U_HI - _U_LO) / max(kappa, 1e-9))) + 1
        if n_u > _MAX_SLOW_GRID:
            raise ValueError(
                f"the AR(1) latch tail needs {n_u} slow-phase margin points (the slow window "
                f"gains {kappa:.3g} sigma a tick); accepted: at most {_MAX_SLOW_GRID} (a faster "
                "slow window v_persist_mm_s, or admitted.ar1_rho=0)"
            )
        self.kappa, self.u_grid = kappa, _U_LO + kappa * np.arange(n_u)
        n_j = n_u + 4 * n_persist + 8
        n_b = len(grid.z)
        self.surv = np.zeros((n_j, n_u, n_b), dtype=np.float32)
        self.closing = np.zeros(n_u)
        if n_persist == 1:  # the first hit latches
            return
        # the next tick's margin from grid point i is grid point i + 1 (clamped at the top)
        nxt = np.minimum(np.arange(n_u) + 1, n_u - 1)
        mu = self.u_grid[nxt]
        c = grid.cut(mu)
        above = np.arange(n_b)[None, :] > c[:, None]  # bins wholly above the threshold
        # hit mass into the cut bin from each previous bin: F(upper edge) - F(-mu)
        low = _cdf((-mu[:, None] - grid.rho * grid.z[None, :]) / grid.s)
        part = np.clip(grid.cdf[:, c + 1].T - low, 0.0, None)  # (u, previous bin)
        n_state = n_persist  # runs 1 .. N-1 and "missed since"
        v = np.ones((n_state, n_u, n_b))
        self.surv[0] = 1.0
        idx = np.arange(n_u)
        for j in range(1, n_j):
            nv = v[:, nxt, :]  # the state's value at the next margin
            miss_val = nv[-1]  # any miss: "missed since"
            hit_val = np.zeros_like(nv)  # run r -> r + 1 (N: latched, 0); missed -> run 1
            hit_val[: n_state - 2] = nv[1 : n_state - 1]
            hit_val[-1] = nv[0]
            d = hit_val - miss_val[None]
            y = (miss_val[None] + np.where(above[None], d, 0.0)) @ grid.T.T
            y += part[None] * d[:, idx, c][:, :, None]
            v = np.clip(y, 0.0, 1.0)
            self.surv[j] = v[0]
        if window_ticks < n_j:
            self._closing_bound(window_ticks, n_j)

    def _closing_bound(self, w: int, n_j: int) -> None:
        """closing[i]: an upper bound on P(the slow window closes before the latch) after a
        first hit at margin grid point i (the module docstring)."""
        grid, n_u = self.grid, len(self.u_grid)
        run = min(w, _RUN_MISSES)
        z0 = np.clip(-self.u_grid, -_Z_SPAN, _Z_SPAN)  # the first hit just at the threshold
        total = np.zeros(n_u)
        for a in range(w, n_j):
            t0 = a - run + 1  # the first of the L misses, t0 >= 1 slow ticks after the hit
            rows = np.nonzero(self.u_grid + t0 * self.kappa <= _MISS_MARGIN)[0]
            if rows.size == 0:
                break
            # the law of the noise at tick t0 - 1 given z0 at the hit, then L misses
            r_p = grid.rho ** (t0 - 1)
            sd_p = math.sqrt(max(1.0 - r_p * r_p, 1e-12))
            q = np.diff(_cdf((grid.edges[None, :] - r_p * z0[rows, None]) / sd_p), axis=1)
            for t in range(t0, a + 1):
                _, q = grid.split(q, np.minimum(self.u_grid[rows] + t * self.kappa, _U_HI))
            total[rows] += q.sum(1)
        self.closing = np.minimum(total, 1.0)


class AR1Tail:
    """x -> max over contact phases of P(compression at the latch > x), for AR(1) noise with
    coefficient `rho` (the module docstring)."""

    def __init__(self, m: LatchModel, rho: float):
        self.m = m
        kappa = m.k * m.s_slow / m.sigma_n
        slow = _slow_phase(kappa, m.n_persist, m.window_ticks, rho)
        self.grid, self.u_grid, self.kappa = slow.grid, slow.u_grid, slow.kappa
        self.surv, self.closing = slow.surv, slow.closing
        self._fast_phase(m, m.sigma_n)

    # -- fast phase ---------------------------------------------------------------------------
    def _fast_phase(self, m: LatchModel, sig: float) -> None:
        if m.baseline_se_n > 0.0:
            e = np.linspace(-_E_SPAN, _E_SPAN, _N_E)
            wq = np.exp(-0.5 * e * e)
            e0, w = e * m.baseline_se_n, wq / wq.sum()
        else:
            e0, w = np.zeros(1), np.ones(1)
        n_phases = max(_N_PHASES, int(math.ceil(_PHASES_PER_SLOW_TICK * m.s_fast / m.s_slow)))
        phases = (np.arange(n_phases) + 0.5) / n_phases
        reach = m.threshold_n + m.level_n - m.offset_n + _E_SPAN * m.baseline_se_n
        reach += (_U_SPAN + 1) * sig
        n_fast = min(int(math.ceil(max(reach, 0.0) / (m.k * m.s_fast))) + 3, _MAX_FAST_TICKS)
        ph = np.repeat(np.arange(n_phases), len(e0))
        e_rows = np.tile(e0, n_phases)
        w_rows = np.tile(w, n_phases)
        p = np.tile(np.diff(_cdf(self.grid.edges)), (len(ph), 1))  # stationary, before contact
        rows, d_list, u_list, mass = [], [], [], []
        dropped = np.zeros(n_phases)  # mass too small to carry: counted as never latching
        for t in range(n_fast):
            d = (phases[ph] + t) * m.s_fast
            mu = (m.k * d + m.offset_n - m.threshold_n - m.level_n - e_rows) / sig
            hit, p = self.grid.split(p, mu)
            keep = hit.sum(1) * w_rows > 1e-16
            dropped += np.bincount(ph[~keep], hit[~keep].sum(1) * w_rows[~keep], n_phases)
            rows.append(ph[keep])
            d_list.append(d[keep])
            u_list.append(mu[keep])
            mass.append(hit[keep] * w_rows[keep, None])
            if p.sum(1).max() < 1e-15:
                break
        self.n_phases = n_phases
        mass = np.concatenate(mass)  # (first hits, noise bins)
        u = np.concatenate(u_list)
        pos = (np.clip(u, _U_LO, self.u_grid[-1]) - _U_LO) / self.kappa
        iu = np.minimum(np.floor(pos).astype(int), len(self.u_grid) - 2)
        fu = pos - iu
        close = (1 - fu) * self.closing[iu] + fu * self.closing[iu + 1]
        # flat (first hit, noise bin) pairs that carry mass, for the tail's gathers
        entry, b = np.nonzero(mass > 1e-18)
        dropped += np.bincount(np.concatenate(rows), mass.sum(1), n_phases)
        dropped -= np.bincount(np.concatenate(rows)[entry], mass[entry, b], n_phases)
        self.unhit = np.bincount(ph, p.sum(1) * w_rows, minlength=n_phases) + np.maximum(
            dropped, 0.0
        )
        self.phase = np.concatenate(rows)[entry]
        self.d = np.concatenate(d_list)[entry]
        self.pmass = mass[entry, b]
        self.fu, self.close = fu[entry], close[entry]
        self.below = (u < _U_LO)[entry]  # a first hit this far below the threshold: never latches
        n_b = self.surv.shape[2]
        self.flat = self.surv.reshape(-1)
        self.stride = self.surv.shape[1] * n_b  # one slow tick in the flat table
        self.base = iu[entry] * n_b + b
        self.next_u = n_b

    def __call__(self, x: float) -> float:
        ticks = np.floor(np.minimum((x - self.d) / self.m.s_slow, 2.0**62)).astype(np.int64)
        at = np.clip(ticks, 0, self.surv.shape[0] - 1) * self.stride + self.base
        lo, hi = self.flat[at], self.flat[at + self.next_u]
        v = np.minimum(1.0, lo + self.fu * (hi - lo) + self.close)
        v[(ticks < 0) | self.below] = 1.0
        per_phase = np.bincount(self.phase, self.pmass * v, minlength=self.n_phases)
        return float(min(1.0, (per_phase + self.unhit).max()))


def ar1_tails(m: LatchModel):
    """The AR(1) tails at the grid of rho in (0, m.rho] the floor takes the worst of (with
    the iid chain's at 0, certificate.latch_quantile_m)."""
    return (AR1Tail(m, f * m.rho) for f in _RHO_POINTS)  # one at a time: each holds a table
