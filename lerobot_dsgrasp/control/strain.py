"""The epsilon-bounded close-or-hold law (paper 3.5).

a = clip(kp * (epsilon - r_hat), -v_release, v_close), full v_close before the contact latch.
"""

from __future__ import annotations

import warnings

from .controller import GraspController
from .detector import ContactDetector
from .estimate import strain_estimate
from .floor import FloorCheck, FloorError, check_floor
from .spec import EPSILON_MAX, GraspSpec
from .stiffness_fit import StiffnessFit
from .validation import require_in_range, require_non_negative, require_positive


class StrainController(GraspController):
    """Close until the strain estimate r_hat reaches epsilon, then hold.

    Before the latch the force proxy is ignored (free-closing friction must not taper the
    close). After it a single proportional law acts, with no dead-band and, by default,
    v_release = 0 (close-or-hold): a drop of r_hat during a lift re-closes the jaw, an
    overshoot is clipped to a hold rather than answered by opening.

    Optional slow-persistence refinement (paper 6.3): v_persist replaces v_close between the
    first threshold crossing and the latch, cutting the floor's persistence term.

    Optional noise margin (beyond the paper): with noise_margin_sigma = z > 0 the law holds at
    r_hat = epsilon - z * sigma_r, where sigma_r = sigma_I / (alpha k D) is the warm-up's
    effort noise seen in r_hat. A close-or-hold law ratchets shut on negative noise excursions
    and never reopens, so without a margin the softest object's true strain creeps a few
    sigma_r above epsilon over a hold (docs/method.md, "noise ratchet"); z = 0 is the paper.

    The guarantee needs one tick of the law not to overshoot: kp * dt <= D (with r_hat < eps
    before the tick, the true strain after it is at most eps * max(k_min / k, kp * dt / D)).
    """

    def __init__(
        self,
        spec: GraspSpec,
        detector: ContactDetector,
        *,
        alpha: float,
        v_close: float,
        kp: float,
        k_max: float | None = None,
        v_release: float = 0.0,
        v_persist: float | None = None,
        fit: StiffnessFit | None = None,
        noise_margin_sigma: float = 0.0,
        allow_below_floor: bool = False,
        **common,
    ):
        self.kp = require_positive("kp", kp, "m/s per unit strain")
        self.noise_margin_sigma = require_non_negative("noise_margin_sigma", noise_margin_sigma)
        self.k_max = spec.k_min if k_max is None else require_positive("k_max", k_max, "N/m")
        if self.k_max < spec.k_min:
            raise ValueError(
                f"k_max={self.k_max:g} N/m is invalid: expected k_max >= k_min ({spec.k_min:g} N/m)"
            )
        self.v_release = require_non_negative("v_release", v_release, "m/s")
        if v_persist is not None:
            require_in_range("v_persist", v_persist, 0.0, v_close, "m/s, at most v_close")
        self.v_persist = v_persist
        self.fit = fit
        self.allow_below_floor = bool(allow_below_floor)
        super().__init__(spec, detector, alpha=alpha, v_close=v_close, **common)
        d = self.reference_diameter_m
        if self.kp * self.control_period_s > d:
            raise ValueError(
                f"kp_mm_s_per_pct={self.kp * 10:g} (kp={self.kp:g} m/s per unit strain) is "
                f"invalid: one tick of the law could overshoot epsilon; expected "
                f"kp <= D / control_period_s = {d / self.control_period_s:g} m/s "
                f"(kp_mm_s_per_pct <= {10 * d / self.control_period_s:g})"
            )
        self._check_floor(spec.epsilon)

    # -- the certified range -----------------------------------------------------------------
    def floor_check(self, epsilon: float) -> FloorCheck:
        det = self.detector
        return check_floor(
            epsilon=epsilon,
            threshold=det.threshold,
            alpha=self.alpha,
            k_min=self.spec.k_min,
            k_max=self.k_max,
            diameter_m=self.reference_diameter_m,
            v_close=self.v_close,
            control_period_s=self.control_period_s,
            n_persist=det.n_persist,
            v_persist=self.v_persist,
        )

    @property
    def certified_epsilon_range(self) -> tuple[float, float]:
        """Every epsilon in this range is above the floor over [k_min, k_max] (fractions)."""
        return self.floor_check(EPSILON_MAX).floor, EPSILON_MAX

    def _check_floor(self, epsilon: float) -> None:
        check = self.floor_check(epsilon)
        if epsilon < check.floor:
            message = check.message(epsilon, self.v_close)
            if not self.allow_below_floor:
                raise FloorError(message)
            warnings.warn(message, stacklevel=3)

    def set_epsilon(self, epsilon: float) -> None:
        """Change the bound (between grasps or within one), checked like the constructor."""
        require_in_range("epsilon", epsilon, 0.0, EPSILON_MAX, "fraction")
        self._check_floor(epsilon)
        self.spec = GraspSpec(epsilon, self.spec.diameter_m, self.spec.k_min)
        self.state.epsilon = epsilon

    # -- the law -----------------------------------------------------------------------------
    def _on_reset(self) -> None:
        if self.fit is not None:
            self.fit.reset()

    def _before_law(self, gap_m: float, f_hat: float) -> None:
        if self.fit is None or not self.state.latched:
            return
        self.fit.update(self.state.x_c, gap_m, f_hat)
        k_hat = self.fit.accepted()
        if k_hat is not None:
            # Clamped to the class range: an estimate below k_min would not be more
            # conservative than the prior, and one above k_max is the noise the gate missed.
            self.state.k_used = min(max(k_hat, self.spec.k_min), self.k_max)

    def _law(self) -> float:
        s = self.state
        if not s.latched:
            if self.v_persist is not None and self.detector.run > 0:
                return self.v_persist
            return self.v_close
        target = s.epsilon
        if self.noise_margin_sigma > 0.0:
            noise_force = self.noise_margin_sigma * self.detector.sigma / self.alpha
            s.noise_margin = strain_estimate(noise_force, s.k_used, self._diameter)
            target -= s.noise_margin
        a = self.kp * (target - s.r_hat)
        if a > self.v_close:
            return self.v_close
        if a < -self.v_release:
            return -self.v_release
        return a
