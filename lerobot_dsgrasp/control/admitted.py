"""The sensor and servo model the certificate admits (docs/method.md section 1, issue 19).

The certified floor, the strain budget's online bound and the push's bound hold for every
sensor and servo inside this model, each departure at up to its stated size:

- the effort level drifts from where the baseline found it by up to `drift_sigmas` noise
  sigmas, either way, at any time (before the latch as after it): a level below the baseline
  delays the latch like a higher threshold, so the floor takes the threshold plus the drift;
  a level above it only latches earlier;
- the reading is quantised to `quantum` effort units: a reading and the baseline each err by
  up to half of it, so the level shift grows by one quantum;
- the effort reading is up to `delay_ticks` ticks late: the force the latch sees is that of
  the jaw a tick earlier, and the jaw moved on at the approach speed meanwhile (the floor adds
  `delay_ticks` fast ticks of travel, the latch's online bound too);
- the servo follows its goal with a first-order lag of up to `servo_lag_ms`: at the approach
  speed the jaw trails the goal by v tau, and when the slow window opens it catches up, so the
  jaw travels up to (v_close - v_slow) tau more than the goal after the first crossing;
- the noise is AR(1) with a coefficient up to `ar1_rho` (the same marginal sigma): the warm-up
  mean's and every window mean's variance grows by the factor `mean_variance_factor`, and
  the latch chain, Markov in (run counter, the previous tick's noise), is computed on a grid
  of that noise (control/correlated.py), the worst of rho = 0 and rho_max;
- sigma is the calibrated one raised to its upper confidence bound from the calibration's
  `sigma_samples` (at `sigma_confidence`); None: sigma is exact (a simulated sensor).

`AdmittedModel.ideal()` is the paper's sensor (iid Gaussian, a stationary level, no delay, an
exact servo), the model the certificate was first stated for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .gaussian import normal_isf
from .validation import check_finite, check_types, require_in_range, require_int_in_range


@dataclass
class AdmittedModel:
    """What `dsgrasp-certify` prints as "the admitted model" (see the module docstring)."""

    drift_sigmas: float = 0.0
    delay_ticks: int = 0
    servo_lag_ms: float = 0.0
    ar1_rho: float = 0.0
    sigma_samples: int | None = None
    sigma_confidence: float = 0.999
    quantum: float = 0.0

    def __post_init__(self) -> None:
        check_types(self, AdmittedModel, "admitted.")
        require_in_range("admitted.drift_sigmas", self.drift_sigmas, 0.0, 10.0, "sigma", False)
        require_int_in_range("admitted.delay_ticks", self.delay_ticks, 0, 10)
        require_in_range("admitted.servo_lag_ms", self.servo_lag_ms, 0.0, 500.0, "ms", False)
        require_in_range("admitted.ar1_rho", self.ar1_rho, 0.0, 0.95, "AR(1) coefficient", False)
        if self.sigma_samples is not None:
            require_int_in_range("admitted.sigma_samples", self.sigma_samples, 10, 10**9)
        require_in_range(
            "admitted.sigma_confidence", self.sigma_confidence, 0.5, 0.999999, "probability"
        )
        require_in_range("admitted.quantum", self.quantum, 0.0, 1.0, "effort units", False)
        check_finite(self, AdmittedModel, "admitted.")

    @classmethod
    def ideal(cls) -> AdmittedModel:
        """The paper's sensor: nothing admitted beyond iid Gaussian noise of a known sigma (the
        field defaults, what ControllerConfig assumes unless told otherwise)."""
        return cls()

    @classmethod
    def servo(cls, **overrides) -> AdmittedModel:
        """Issue 19's model of a real servo: a level drift of +-2 sigma since the baseline at
        any time, the effort a tick late, a 20 ms first-order lag, AR(1) rho 0.5, and sigma
        at its 0.999 upper bound from a 160-sample calibration (x1.205, which covers the
        issue's 1.2x)."""
        base = dict(drift_sigmas=2.0, delay_ticks=1, servo_lag_ms=20.0, ar1_rho=0.5)
        return cls(**{**base, "sigma_samples": 160, **overrides})

    @property
    def is_ideal(self) -> bool:
        return self == AdmittedModel.ideal()

    def sigma_factor(self) -> float:
        """The calibrated sigma's upper confidence bound over the calibrated sigma.

        sigma_true <= s sqrt(nu / chi2_lower(nu)) at the stated confidence, nu = n - 1, with
        Wilson-Hilferty's chi-square quantile (as the guard's spread check uses)."""
        if self.sigma_samples is None:
            return 1.0
        require_int_in_range("admitted.sigma_samples", self.sigma_samples, 10, 10**9)
        nu = self.sigma_samples - 1
        z = normal_isf(1.0 - self.sigma_confidence)
        h = 2.0 / (9.0 * nu)
        chi2_lower = nu * max(1.0 - h - z * math.sqrt(h), 1e-3) ** 3
        return math.sqrt(nu / chi2_lower)

    def mean_variance_factor(self, n: int) -> float:
        """Var(mean of n AR(1) samples) / (sigma^2 / n) at the admitted rho (`ar1_mean_factor`)."""
        return ar1_mean_factor(n, self.ar1_rho)

    def level_shift(self, sigma: float) -> float:
        """Effort units the level may sit below the baseline: the drift and one quantum."""
        return self.drift_sigmas * sigma * self.sigma_factor() + self.quantum

    def describe(self) -> str:
        sig = (
            "sigma exact (declared)"
            if self.sigma_samples is None
            else f"sigma at its {self.sigma_confidence:g} upper bound from {self.sigma_samples} "
            f"samples (x{self.sigma_factor():.3f})"
        )
        return (
            f"admitted model: level drift +-{self.drift_sigmas:g} sigma since the baseline at "
            f"any time, effort up to {self.delay_ticks} tick(s) late, servo first-order lag up "
            f"to {self.servo_lag_ms:g} ms, AR(1) rho up to {self.ar1_rho:g}, {sig}, quantum "
            f"{self.quantum:g}"
        )

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def ar1_mean_factor(n: int, rho: float) -> float:
    """Var(mean of n AR(1) samples) / (sigma^2 / n): 1 + 2 sum_k (1 - k/n) rho^k, increasing
    in rho >= 0 (exact for the mean; for the median it over-states, (2/pi) arcsin(r) <= r)."""
    return 1.0 + 2.0 * sum((1.0 - k / n) * rho**k for k in range(1, max(1, int(n))))
