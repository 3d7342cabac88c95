"""The latch's tail under AR(1) noise (the admitted model's `ar1_rho`, control/admitted.py).

With iid noise the detector is a Markov chain in its run counter (control/certificate.py).
With AR(1) noise, n_t = rho n_(t-1) + sqrt(1 - rho^2) w_t, it is one in (run counter, the
previous tick's noise): the tail is computed exactly on a grid of that noise (`_Z_STEP`
sigma wide bins over +-_Z_SPAN, each bin's mass carried at its midpoint; the hit at each tick
is split at the threshold exactly from the bin's point), the same way in both phases:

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

`worst_ar1_tail` takes the worst over a grid of rho in [0, rho_max] (docs/method.md section 1
says why the grid suffices). At rho = 0 the transition does not depend on the previous noise
and the tail is the iid chain's (tests/test_control_admitted.py checks it against
certificate._LatchTail).
"""

from __future__ import annotations

import math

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


class AR1Tail:
    """x -> max over contact phases of P(compression at the latch > x), for AR(1) noise with
    coefficient `rho` (the module docstring)."""

    def __init__(self, m: LatchModel, rho: float):
        self.m = m
        sig = m.sigma_n
        s = math.sqrt(max(1.0 - rho * rho, 1e-12))
        # -- the noise grid: bins and the transition from each bin's midpoint -----------------
        g = int(round(2 * _Z_SPAN / _Z_STEP))
        inner = -_Z_SPAN + _Z_STEP * np.arange(1, g)
        self.edges = np.concatenate([[-np.inf], inner, [np.inf]])
        self.z = -_Z_SPAN + _Z_STEP * (np.arange(g) + 0.5)
        self.rho, self.s = rho, s
        cdf = _cdf((self.edges[None, :] - rho * self.z[:, None]) / s)
        self.T = np.diff(cdf, axis=1)  # T[i, b]: from the midpoint of bin i into bin b
        self.cdf = cdf
        self._slow_table(m)
        self._fast_phase(m, sig)

    # -- shared: one tick's split of a noise distribution at margin mu (sigmas) ----------------
    def _split(self, p: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(hit, miss) mass per noise bin after one tick: rows of p are distributions over
        the previous noise's bins, mu the rows' margins (a hit: noise >= -mu)."""
        full = p @ self.T
        miss_total = np.einsum(
            "ri,ri->r", p, _cdf((-mu[:, None] - self.rho * self.z[None, :]) / self.s)
        )
        c = np.clip(np.searchsorted(self.edges, -mu, side="right") - 1, 0, len(self.z) - 1)
        below = np.cumsum(full, axis=1)
        before_c = np.where(c > 0, below[np.arange(len(c)), np.maximum(c - 1, 0)], 0.0)
        cols = np.arange(len(self.z))[None, :]
        miss = np.where(cols < c[:, None], full, 0.0)
        at_c = np.clip(miss_total - before_c, 0.0, None)
        miss[np.arange(len(c)), c] = np.minimum(at_c, full[np.arange(len(c)), c])
        return np.clip(full - miss, 0.0, None), miss

    # -- slow phase ---------------------------------------------------------------------------
    def _slow_table(self, m: LatchModel) -> None:
        kappa = m.k * m.s_slow / m.sigma_n
        n_u = int(math.ceil((_U_HI - _U_LO) / max(kappa, 1e-9))) + 1
        if n_u > _MAX_SLOW_GRID:
            raise ValueError(
                f"the AR(1) latch tail needs {n_u} slow-phase margin points (a slow window of "
                f"{m.s_slow * 1e6:.3g} um a tick against sigma {m.sigma_n:.3g} N); accepted: at "
                f"most {_MAX_SLOW_GRID} (a faster slow window, or admitted.ar1_rho=0)"
            )
        self.kappa, self.u_grid = kappa, _U_LO + kappa * np.arange(n_u)
        n_j = n_u + 4 * m.n_persist + 8
        n_b = len(self.z)
        self.surv = np.zeros((n_j, n_u, n_b), dtype=np.float32)
        self.closing = np.zeros(n_u)
        if m.n_persist == 1:  # the first hit latches
            return
        # the next tick's margin from grid point i is grid point i + 1 (clamped at the top)
        nxt = np.minimum(np.arange(n_u) + 1, n_u - 1)
        mu = self.u_grid[nxt]
        c = np.clip(np.searchsorted(self.edges, -mu, side="right") - 1, 0, n_b - 1)
        above = np.arange(n_b)[None, :] > c[:, None]  # bins wholly above the threshold
        # hit mass into the cut bin from each previous bin: F(upper edge) - F(-mu)
        up = self.cdf[:, c + 1].T  # (u, i)
        part = np.clip(up - _cdf((-mu[:, None] - self.rho * self.z[None, :]) / self.s), 0, None)
        n_state = m.n_persist  # runs 1 .. N-1 and "missed since"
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
            y = (miss_val[None] + np.where(above[None], d, 0.0)) @ self.T.T
            y += part[None] * d[:, idx, c][:, :, None]
            v = np.clip(y, 0.0, 1.0)
            self.surv[j] = v[0]
        self._closing_bound(m)

    def _closing_bound(self, m: LatchModel) -> None:
        """closing[i]: an upper bound on P(the slow window closes before the latch) after a
        first hit at margin grid point i (the module docstring)."""
        w = m.window_ticks
        n_u = len(self.u_grid)
        n_j = self.surv.shape[0]
        if w >= n_j:
            return  # it cannot close within the tabulated close
        run = min(w, _RUN_MISSES)
        z0 = np.clip(-self.u_grid, -_Z_SPAN, _Z_SPAN)  # the first hit just at the threshold
        total = np.zeros(n_u)
        for a in range(w, n_j):
            t0 = a - run + 1  # the first of the L misses, t0 >= 1 slow ticks after the hit
            start = self.u_grid + t0 * self.kappa
            rows = np.nonzero(start <= _MISS_MARGIN)[0]
            if rows.size == 0:
                break
            # the law of the noise at tick t0 - 1 given z0 at the hit, then L misses
            r_p = self.rho ** (t0 - 1)
            sd_p = math.sqrt(max(1.0 - r_p * r_p, 1e-12))
            cdf = _cdf((self.edges[None, :] - r_p * z0[rows, None]) / sd_p)
            q = np.diff(cdf, axis=1)
            for t in range(t0, a + 1):
                _, q = self._split(q, np.minimum(self.u_grid[rows] + t * self.kappa, _U_HI))
            total[rows] += q.sum(1)
        self.closing = np.minimum(total, 1.0)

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
        p = np.tile(np.diff(_cdf(self.edges)), (len(ph), 1))  # stationary, before contact
        rows, ticks, d_list, u_list, mass = [], [], [], [], []
        for t in range(n_fast):
            d = (phases[ph] + t) * m.s_fast
            mu = (m.k * d + m.offset_n - m.threshold_n - m.level_n - e_rows) / sig
            hit, p = self._split(p, mu)
            keep = hit.sum(1) * w_rows > 1e-16
            rows.append(ph[keep])
            d_list.append(d[keep])
            u_list.append(mu[keep])
            mass.append(hit[keep] * w_rows[keep, None])
            ticks.append(np.full(keep.sum(), t))
            if p.sum(1).max() < 1e-15:
                break
        self.n_phases = n_phases
        self.unhit = np.bincount(ph, p.sum(1) * w_rows, minlength=n_phases)
        self.phase = np.concatenate(rows)
        self.d = np.concatenate(d_list)
        self.mass = np.concatenate(mass)  # (entries, noise bins)
        u = np.concatenate(u_list)
        pos = (np.clip(u, _U_LO, self.u_grid[-1]) - _U_LO) / self.kappa
        self.iu = np.minimum(np.floor(pos).astype(int), len(self.u_grid) - 2)
        self.fu = pos - self.iu
        self.below = u < _U_LO  # a first hit this far below the threshold: never latches
        self.close = (1 - self.fu) * self.closing[self.iu] + self.fu * self.closing[self.iu + 1]

    def __call__(self, x: float) -> float:
        ticks = np.floor(np.minimum((x - self.d) / self.m.s_slow, 2.0**62)).astype(np.int64)
        j = np.clip(ticks, 0, self.surv.shape[0] - 1)
        lo = self.surv[j, self.iu]
        hi = self.surv[j, self.iu + 1]
        v = (1.0 - self.fu)[:, None] * lo + self.fu[:, None] * hi
        v = np.minimum(1.0, v + self.close[:, None])
        v[ticks < 0] = 1.0
        v[self.below] = 1.0
        per_entry = np.einsum("eb,eb->e", self.mass, v)
        per_phase = np.bincount(self.phase, per_entry, minlength=self.n_phases)
        return float(min(1.0, (per_phase + self.unhit).max()))


def ar1_tails(m: LatchModel):
    """The AR(1) tails at the grid of rho in (0, m.rho] the floor takes the worst of (with
    the iid chain's at 0, certificate.latch_quantile_m)."""
    return (AR1Tail(m, f * m.rho) for f in _RHO_POINTS)  # one at a time: each holds a table
