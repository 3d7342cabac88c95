"""The epsilon-bounded close-or-hold law (paper 3.5) and its certified successor.

Before the contact latch both laws close at v_close, then (once the first threshold crossing
opens the slow window) at v_persist. After it:

- `paper`: a = clip(kp (epsilon - r_hat), -v_release, v_close) every tick, with no dead-band,
  exactly as the paper states it. Effort noise ratchets it: every negative excursion closes a
  little and nothing reopens, so on the softest object the true strain creeps above epsilon
  over a hold (docs/method.md). The optional noise_margin_sigma only slows that down.
- `budget` (the default): the same law until the commit, then a law on the mean r_hat of the
  last M ticks, which re-closes only when that mean is below epsilon - z sigma_r / sqrt(M);
  and at every tick the goal's closing travel since the latch is capped by the strain budget
  of control/budget.py, so the certificate follows from geometry, not from each sample. Its
  guard (control/guard.py) aborts a close that cannot latch safely.
"""

from __future__ import annotations

import functools
import math
import warnings

from .certificate import Certificate, FloorParts
from .close_stiffness import CloseStiffness
from .controller import GraspController
from .detector import ContactDetector
from .estimate import strain_estimate
from .floor import FloorCheck, FloorError, check_floor, speeds_for_floor
from .gaussian import normal_isf, normal_sf
from .relief import HoldRelief
from .spec import EPSILON_MAX, GraspSpec
from .state import Phase
from .stiffness_fit import StiffnessFit
from .validation import (
    require_choice,
    require_in_range,
    require_int_at_least,
    require_non_negative,
    require_positive,
    round_up,
)

HOLD_LAWS = ("budget", "paper")


class StrainController(GraspController):
    """Close until the strain estimate r_hat reaches epsilon, then hold (see module docstring).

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
        hold_law: str = "paper",
        certificate: Certificate | None = None,
        noise_sigma: float | None = None,
        hold_window_ticks: int = 10,
        hold_window_z: float = 2.0,
        relief: HoldRelief | None = None,
        second_look=None,
        **common,
    ):
        self.kp = require_positive("kp", kp, "m/s per unit strain")
        self.hold_law = require_choice("hold_law", hold_law, HOLD_LAWS)
        if noise_margin_sigma and hold_law != "paper":
            raise ValueError(
                f"noise_margin_sigma={noise_margin_sigma!r} belongs to hold_law='paper'; the "
                "budget law bounds the strain geometrically (set hold_law: paper to use it)"
            )
        self.noise_margin_sigma = float(noise_margin_sigma)
        self.k_max = spec.k_min if k_max is None else require_positive("k_max", k_max, "N/m")
        if self.k_max < spec.k_min:
            raise ValueError(
                f"k_max={self.k_max:g} N/m is invalid: expected k_max >= k_min ({spec.k_min:g} N/m)"
            )
        self.v_release = require_non_negative("v_release", v_release, "m/s")
        self.fit = fit
        self.allow_below_floor = bool(allow_below_floor)
        if hold_law == "budget" and (certificate is None or noise_sigma is None):
            raise ValueError("hold_law='budget' needs a certificate and the calibrated noise_sigma")
        self.certificate = certificate
        self.noise_sigma = noise_sigma
        self.hold_window_ticks = require_int_at_least("hold_window_ticks", hold_window_ticks, 1)
        self.hold_window_z = float(hold_window_z)
        self._window = [0.0] * self.hold_window_ticks
        if relief is not None and hold_law != "budget":
            raise ValueError("hold relief belongs to hold_law='budget' (it opens from its anchor)")
        self.relief = relief
        self._close_fit = CloseStiffness() if relief is not None else None
        self._closed_into = False  # the last command closed the jaw (the next sample's travel)
        self.second_look = second_look  # control/second_look.py: one re-grant in the hold
        super().__init__(spec, detector, alpha=alpha, v_close=v_close, v_slow=v_persist, **common)
        self.v_persist = v_persist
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
        """The paper's floor (6.3) over [k_min, k_max], and the speed that would reach epsilon."""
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

    def floor_parts(self) -> FloorParts | None:
        """The certified floor at this controller's smallest D (budget law; None otherwise)."""
        if self.certificate is None:
            return None
        return self.certificate.parts(self.reference_diameter_m)

    @functools.cached_property
    def floor(self) -> float:
        """The floor epsilon is checked against: certified (budget law) or the paper's. It
        does not depend on epsilon, so it is computed once (set_epsilon runs in the tick)."""
        parts = self.floor_parts()
        if parts is not None:
            return parts.total
        return self.floor_check(EPSILON_MAX).floor

    @property
    def certified_epsilon_range(self) -> tuple[float, float]:
        """Every epsilon in this range is at or above the floor (fractions)."""
        return self.floor, EPSILON_MAX

    def _check_floor(self, epsilon: float) -> None:
        floor = self.floor
        if epsilon >= floor:
            return
        if self.certificate is not None:
            # A refusal suggests speeds (a search over DPs, up to seconds); a run allowed
            # below the floor only says so (studies build thousands of such controllers).
            message = _certified_message(
                epsilon,
                self.certificate,
                self.reference_diameter_m,
                self.control_period_s,
                suggest=not self.allow_below_floor,
            )
        else:
            message = self.floor_check(epsilon).message(epsilon, self.v_close)
        if not self.allow_below_floor:
            raise FloorError(message)
        warnings.warn(message, stacklevel=3)

    def set_epsilon(self, epsilon: float) -> None:
        """Change the bound (between grasps or within one), checked like the constructor.

        Under the budget law a change within a grasp can only shrink what is left of the
        budget: a larger epsilon never buys travel granted at the latch for a smaller one.
        """
        require_in_range("epsilon", epsilon, 0.0, EPSILON_MAX, "fraction")
        self._check_floor(epsilon)
        self.spec = GraspSpec(epsilon, self.spec.diameter_m, self.spec.k_min)
        self.state.epsilon = epsilon
        if self.guard is not None:
            self.guard.set_epsilon(epsilon, self.state.latched)
            if self.state.latched:
                self.state.budget_m = self._granted()

    # -- the law -----------------------------------------------------------------------------
    def _on_reset(self) -> None:
        if self.second_look is not None:
            self.second_look.reset()
        if self.fit is not None:
            self.fit.reset()
        self._window_n = 0
        self._window_sum = 0.0
        self._window[:] = [0.0] * self.hold_window_ticks
        if self.relief is not None:
            self.relief.reset()
            self._close_fit.reset()
        self._closed_into = False
        self._latch_anchor_gap: float | None = None  # x_L, kept when a second look re-grants

    def _granted(self) -> float:
        """Closing travel the budget allows from the latch position (gap units)."""
        return max(0.0, self.state.x_c - self.guard.limit())

    def _look_again(self) -> None:
        """The hold's second look (control/second_look.py): once its window at the still jaw
        is full, the budget is granted again at the jaw from min(offline, look) and the
        closing limit becomes the lower of the two grants."""
        s, look, guard = self.state, self.second_look, self.guard
        rise = s.effort - s.i0
        u = look.tick(goal_gap=s.goal_gap_m, gap=s.gap_m, rise=rise, diameter_m=self._diameter)
        if u is None or guard is None or guard.budget.anchor is None:
            return
        anchor = guard.budget.anchor[0]
        if self._latch_anchor_gap is None:
            self._latch_anchor_gap = anchor  # relief's cap stays at x_L (method.md section 6)
        x = max(s.gap_m, self._prev_gap if self._prev_gap is not None else s.gap_m)
        if s.push_tick is None:  # the floor's quantile assumes a close that met it at rest
            u = min(u, look.offline(anchor, x, self._diameter))
        before = guard.limit()
        guard.regrant(anchor_gap=x, ucb=u, diameter_m=self._diameter, epsilon=s.epsilon)
        if guard.limit() > before:  # the look read more than the latch's bound: keep that
            guard.budget.limit_gap = before
        s.ucb = u
        s.budget_m = self._granted()

    def _before_law(self, gap_m: float, f_hat: float) -> None:
        if self.fit is None or not self.state.latched:
            return
        self.fit.update(self.state.x_c, gap_m, f_hat)
        k_lower = self.fit.accepted()
        if k_lower is not None:
            # Clamped to the class range: a bound below k_min would not be more conservative
            # than the prior, and one above k_max is the noise the gate missed.
            self.state.k_used = min(max(k_lower, self.spec.k_min), self.k_max)

    def _law(self) -> float:
        s = self.state
        if not s.latched:
            return self._approach_speed()
        target = s.epsilon
        r = s.r_hat
        if self.hold_law == "paper":
            if self.noise_margin_sigma > 0.0:
                noise_force = self.noise_margin_sigma * self.detector.sigma / self.alpha
                s.noise_margin = strain_estimate(noise_force, s.k_used, self._diameter)
                target -= s.noise_margin
        elif s.committed:
            if self.second_look is not None:
                self._look_again()
            # Held: act on the mean of the last M samples, and only when it is clearly low.
            m = self.hold_window_ticks
            i = self._window_n % m
            self._window_sum += r - self._window[i]
            self._window[i] = r
            self._window_n += 1
            relief = self._relieve(r)
            if relief is not None:  # a load from outside the jaw: relief moves it alone
                return relief
            if self._window_n < m:
                return 0.0
            r = self._window_sum / m
            s.r_hat_mean = r
            sigma_r = strain_estimate(self.noise_sigma / self.alpha, s.k_used, self._diameter)
            s.noise_margin = self.hold_window_z * sigma_r / math.sqrt(m)
            if r >= target - s.noise_margin:
                if r > target and self.v_release > 0.0:  # opening only above epsilon itself
                    return max(self.kp * (target - r), -self.v_release)
                return 0.0
            target -= s.noise_margin
        a = self.kp * (target - r)
        if a > self.v_close:
            return self.v_close
        if a < -self.v_release:
            return -self.v_release
        return a

    def _relieve(self, r: float) -> float | None:
        """Hold relief's command this held tick, None while no relief is in force (the hold
        law then acts as without it). While one is, only the relief moves the jaw: the hold
        law's window still holds the relieved, low readings and would re-close under the load."""
        s, relief = self.state, self.relief
        if relief is None:
            return None
        goal = s.goal_gap_m
        target = relief.step(
            r,
            epsilon=s.epsilon,
            k=s.k_used,
            diameter_m=self._diameter,
            goal_gap=goal,
            cap_gap=(self._latch_anchor_gap or self.guard.budget.anchor[0])
            + relief.cfg.max_open_strain * self._diameter,
            k_close=self.close_stiffness,
            k_max=self.k_max,
        )
        s.relief_events = relief.events
        s.outside_load = relief.loaded
        s.relief_m = relief.opening(target)
        if relief.hold_goal is None:
            return None
        return -(target - goal) / self.control_period_s

    def step(self, gap_m: float | None, effort: float | None) -> float:
        command = super().step(gap_m, effort)
        s = self.state
        # the force against the jaw's travel (the close, and the hold's samples the jaw was
        # commanded closed into), for relief's stiffness bound: valid samples after the
        # warm-up (a rejected one leaves s.gap_m and s.f_hat stale), none while a relief holds
        # the jaw open
        fit = self._close_fit
        if fit is not None and s.fault is None and s.phase != Phase.WARMUP:
            if not s.committed:
                fit.add(s.gap_m, s.f_hat, s.f_hat * self.alpha > self.detector.threshold)
            elif self._closed_into and s.relief_m == 0.0:
                fit.add_held(s.gap_m, s.f_hat)
            self._closed_into = command > 0.0  # the next sample is the jaw's own travel
        return command

    def relief_sigma(self) -> float | None:
        """One standard deviation of relief's window mean, in its units (at k_lo; None: no
        relief): the arm's hold reads its own trigger against it (gripper/arm_hold.py)."""
        if self.relief is None:
            return None
        return self.relief.sigma(self.relief.k_lo or self.state.k_used, self._diameter)

    def relief_rise_sigma(self) -> float | None:
        """One standard deviation of relief's window mean less the window's before it, in its
        units (None: no relief): the arm's hold's rise test (gripper/arm_hold.py)."""
        if self.relief is None:
            return None
        return self.relief.rise_sigma(self.relief.k_lo or self.state.k_used, self._diameter)

    def close_stiffness(self) -> float | None:
        """The jaw's force-against-travel lower bound of k so far (N/m; None: none yet),
        control/close_stiffness.py; hold relief asks it once per grasp."""
        cfg = self.relief.cfg
        z = normal_isf(float(normal_sf(cfg.z)) / 2.0)  # two windows: half the risk each
        return self._close_fit.lower_bound(z, cfg.slope_error, cfg.ar1_rho)


# A close slower than this is no practical hint (a 10 mm approach would take 20 s).
MIN_PRACTICAL_V_CLOSE_MM_S = 0.5


def _certified_message(
    epsilon: float,
    certificate: Certificate,
    diameter_m: float,
    control_period_s: float,
    suggest: bool = True,
) -> str:
    parts = certificate.parts(diameter_m)
    if not math.isfinite(parts.total):
        return (
            f"epsilon_pct={epsilon * 100:.3g} cannot be certified: with these settings more "
            f"than the risk {certificate.risk:.1e} of closes never latch (the slow window "
            f"closes after {certificate.model.window_ticks} quiet ticks, before the contact "
            "is confirmed, or the close is too slow to tabulate); leave "
            "detector.slow_window_ticks unset (derived from the speeds) or raise it, or set "
            "allow_below_floor=true to run uncertified"
        )
    floor_pct = parts.total * 100
    text = (
        f"epsilon_pct={epsilon * 100:.3g} is below the certified floor {floor_pct:.3g} % for "
        f"D = {diameter_m * 1e3:.3g} mm at k_min ({parts.describe()}): expected epsilon_pct >= "
        f"{round_up(floor_pct)}"
    )
    if not suggest:
        return f"{text}; running uncertified (allow_below_floor=true)"
    speeds = speeds_for_floor(certificate, epsilon, diameter_m, control_period_s)
    if speeds is None or speeds[0] * 1e3 < MIN_PRACTICAL_V_CLOSE_MM_S:
        slower = "" if speeds is None else f" (only v_close_mm_s<={_down(speeds[0] * 1e3)} would)"
        hint = (
            f"no practical closing speed reaches it{slower}: the threshold and baseline terms "
            "alone are too large, so calibrate a smaller detector.noise_sigma and threshold, "
            "raise detector.n_warm or k_min_n_per_m"
        )
    else:
        hint = (
            f"or v_close_mm_s<={_down(speeds[0] * 1e3)} with v_persist_mm_s<="
            f"{_down(speeds[1] * 1e3)} would reach it"
        )
    return f"{text}; {hint}, or set allow_below_floor=true to run uncertified"


def _down(x: float) -> str:
    """x to 3 significant digits, rounded toward zero (a speed limit must not round up)."""
    digits = 2 - math.floor(math.log10(abs(x))) if x else 0
    return f"{math.floor(x * 10**digits) / 10**digits:g}"
