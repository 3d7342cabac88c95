"""The second look: one re-grant of the strain budget from readings at the still jaw.

The latch grants its budget from the worst case at the latch (control/budget.py): the softest
object is then held well below epsilon (0.85 % at epsilon 1.4 % at the corner). Once the
close has committed, the jaw stands still and the object's force does not change (a Hookean
object; relaxation only lowers it), so the mean of M readings there bounds the strain now far
more tightly than the latch's few samples did:

    U_look = (mean (I - I0 + rest_shift) / alpha + z_look s + level) / (k_min D)
             + (the jaw's travel over the window + a late reading's) / D,
    s = sqrt(sigma^2 f(M, rho) / M + se^2)

(f the AR(1) mean's variance factor, se the baseline's standard error, which no averaging at
the jaw removes, `level` the admitted model's drift and quantum, `rest_shift` the drive's
friction offset a still jaw loses against a baseline taken while closing). The offline bound
still holds, moved by the travel since the latch: U_off = q_latch / D + (x_L - x) / D. The
budget is granted once more at the jaw's position x from min(U_off, U_look), and the closing
limit becomes the lower (more travel) of the two grants.

The risk: the floor keeps its half (risk / 2, the certified floor is unchanged); the latch's
online bound and the look share the other half (risk / 4 each). The closing limit after the
look fails only if the offline bound, the online one or the look's fails: at most the risk.

Relaxation (viscoelastic produce): at a still jaw the compression, and so the strain, does not
change, but the force relaxes toward the object's long-term stiffness times it. The look
reads F / (k_min D), which bounds the strain as long as F / compression, the stiffness the
object shows at the moment of the look, is at least k_min. So the look is certified for a
k_min that bounds the relaxed (long-term) stiffness of the class; a k_min measured with a
quick squeeze (the instantaneous stiffness) over-states a relaxing object's, the look then
under-reads its strain by their ratio and grants too much travel. The latch's grant is not
affected (it reads the force as the latch makes it), and after the look the limit is
geometric again, so later relaxation changes nothing. The look is off by default
(`second_look_ticks: 0`); docs/method.md section 2 has the measurement.
"""

from __future__ import annotations

import math

from .admitted import ar1_mean_factor
from .gaussian import normal_isf


class SecondLook:
    """Collects the window at the still jaw and re-grants once (`tick`)."""

    def __init__(
        self,
        *,
        ticks: int,
        settle_ticks: int,
        z: float,
        sigma: float,
        rho: float,
        baseline_se: float,
        level: float,
        rest_shift: float,
        alpha: float,
        k_min: float,
        latch_quantile_m: float,
        timing_m: float,
    ):
        self.ticks, self.settle_ticks = int(ticks), int(settle_ticks)
        self.z, self.alpha, self.k_min = z, alpha, k_min
        var = sigma**2 / self.ticks * ar1_mean_factor(self.ticks, rho)
        self.noise = math.sqrt(var + baseline_se**2)
        self.level, self.rest_shift = level, rest_shift
        self.latch_quantile_m, self.timing_m = latch_quantile_m, timing_m
        self.reset()

    def reset(self) -> None:
        self.done = False
        self.ucb: float | None = None  # the look's bound once taken (telemetry)
        self._goal: float | None = None
        self._still = 0
        self._sum = 0.0
        self._widest = -math.inf

    def tick(self, *, goal_gap: float, gap: float, rise: float, diameter_m: float) -> float | None:
        """One committed tick: the goal, the jaw gap and the reading over the baseline. Returns
        the bound U to grant from once the window is full (then never again), else None."""
        if self.done:
            return None
        if goal_gap != self._goal:  # the goal moved: the window starts again once it settles
            self._goal, self._still, self._sum, self._widest = goal_gap, 0, 0.0, -math.inf
            return None
        self._still += 1
        if self._still <= self.settle_ticks:
            return None
        self._sum += rise + self.rest_shift
        self._widest = max(self._widest, gap)
        if self._still < self.settle_ticks + self.ticks:
            return None
        self.done = True
        kd = self.k_min * diameter_m
        force = (self._sum / self.ticks + self.z * self.noise + self.level) / self.alpha
        travel = max(0.0, self._widest - gap) + self.timing_m
        self.ucb = max(0.0, force) / kd + travel / diameter_m
        return self.ucb

    def offline(self, anchor_gap: float, gap: float, diameter_m: float) -> float:
        """The floor's latch quantile moved by the jaw's travel since the latch."""
        return (self.latch_quantile_m + max(0.0, anchor_gap - gap)) / diameter_m


def second_look_for(cfg, certificate) -> SecondLook | None:
    """The look a ControllerConfig asks for (`second_look_ticks`; 0: none), with its share of
    the risk (risk / 4, `online_risk_share`) and the admitted model's allowances."""
    if cfg.second_look_ticks <= 0:
        return None
    a, m, det = cfg.admitted, certificate.model, cfg.detector
    lag_ticks = a.servo_lag_ms * 1e-3 / cfg.control_period_s
    return SecondLook(
        ticks=cfg.second_look_ticks,
        # the last command reaches the jaw a tick later; a late reading and a lagging servo
        # settle within their delay and three time constants
        settle_ticks=2 + a.delay_ticks + math.ceil(3.0 * lag_ticks),
        z=normal_isf(cfg.risk / 4.0),
        sigma=det.noise_sigma * a.sigma_factor(),
        rho=a.ar1_rho,
        baseline_se=m.baseline_se_n * cfg.alpha,
        level=a.level_shift(det.noise_sigma),
        rest_shift=max(0.0, det.free_closing_offset) if cfg.close_during_warmup else 0.0,
        alpha=cfg.alpha,
        k_min=cfg.k_min_n_per_m,
        latch_quantile_m=certificate.latch_quantile_m,
        timing_m=m.timing_m,
    )


def online_risk_share(cfg) -> float:
    """The latch's online bound's share of the per-grasp risk: half, or a quarter when the
    second look takes the other quarter (the floor keeps its half either way)."""
    return cfg.risk / (4.0 if cfg.second_look_ticks > 0 else 2.0)
