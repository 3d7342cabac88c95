"""User-facing configuration of the controller (draccus dataclasses, YAML-able).

Field names carry their unit where it is not SI, as users and the paper speak them; build()
converts to the SI core once. Validation runs in __post_init__, so a bad YAML or CLI value
fails when the config is parsed, naming the field.

Defaults are the certified controller (hold_law `budget`, the slow window, a median baseline)
on the paper's simulated sensor; `paper_law()` gives the paper's own settings, which the
reproduction presets use.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from .admitted import AdmittedModel
from .approach import FastApproach
from .certificate import Certificate, latch_model, normal_isf
from .config_checks import AUTO, check_controller_config
from .controller import GraspController
from .detector_config import (
    DetectorConfig,
    StiffnessFitConfig,
)
from .fixed_force import FixedForceController
from .guard import PUSH_WINDOW_SCALES, CloseGuard, GuardConfig
from .relief import HoldRelief, ReliefConfig
from .second_look import online_risk_share, second_look_for
from .spec import GraspSpec
from .strain import StrainController
from .tracking import TrackingConfig

# The net's allowance for what the jaw map gets wrong besides its slope (mm).
NET_BASE_TOLERANCE_MM = 0.05


@dataclass
class ControllerConfig:
    """Everything a grasp controller needs (see the module docstring for the defaults)."""

    method: str = "strain"  # strain | fixed_low | fixed_high
    epsilon_pct: float = 1.5
    # float, or "auto": take D from the jaw gap at the contact latch (see GraspSpec)
    diameter_mm: float | str = 40.0
    # fixed-D mode: the object is D +- this; the floor, the budget, r_hat and the net take
    # D - tolerance, the latch-gap and push checks D + tolerance. 0 (exact) here, where the
    # analytic plant, the simulation and the studies declare objects they built; the real
    # robot's default is 1 mm (produce measured by hand; docs/method.md section 3)
    diameter_tolerance_mm: float = 0.0
    min_diameter_mm: float = 35.0  # smallest object expected (floor check in auto mode)
    max_diameter_mm: float = 45.0  # largest object expected (latch-gap check in auto mode)
    k_min_n_per_m: float = 2000.0
    k_max_n_per_m: float = 10000.0
    alpha: float = 0.025  # effort units per newton; a lower bound certifies (paper 3.4)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    # "budget" (certified: a strain budget noise cannot ratchet) or the paper's "paper" law
    hold_law: str = "budget"
    # Per-grasp probability that the certificate fails at k_min (split evenly between the
    # latch overshoot and the strain bound at the latch).
    risk: float = 1e-4
    v_close_mm_s: float = 4.0
    v_release_mm_s: float = 0.0
    # Slow window: the speed from the first threshold crossing to the latch (paper 6.3);
    # None: v_close to the latch, as in the paper's main sweep.
    v_persist_mm_s: float | None = 0.2
    v_slow_mm_s: float = 1.0  # fixed-force baselines after the first crossing
    # budget law: a latch wider than any declared object is the moving pad pushing the
    # object across a table; close on at this speed while the strain bound of the push
    # allows (control/guard.py), at most v_close. None: abort such a close (LATCH_GAP).
    v_push_mm_s: float | None = 1.0
    # a drift of the effort level since the baseline that only a push's bound allows for, in
    # noise sigmas, beyond the admitted model's (admitted.drift_sigmas, which the push allows
    # for as the floor and the latch's bound do); 0: the push admits what the model admits
    # (noise averages out over the push's windows, a drift does not; docs/method.md section 4)
    push_drift_sigmas: float = 0.0
    # budget law: the fast free-space approach (docs/method.md section 5): before a crossing,
    # this speed where no declared object can be touched, braking at approach_accel to v_close
    # before the widest. None: v_close all the way (the paper's law and the baselines always
    # do). The impact cap keeps it where a contact met at it cannot strain past epsilon.
    v_approach_mm_s: float | None = None
    approach_accel_mm_s2: float = 1000.0
    approach_impact_cap: bool = True
    f_th_effort: float = 0.10  # fixed_high: F_th * alpha, effort units above contact
    # strain-law gain, mm/s of closing per percent of strain error (below the paper's
    # saturating gain on purpose: docs/method.md, "Gain")
    kp_mm_s_per_pct: float = 2.0
    control_period_s: float = 0.02
    commit_speed_fraction: float = 0.05
    timeout_ticks: int = 500
    close_during_warmup: bool = True  # False on hardware: baseline at rest before motion
    fit: StiffnessFitConfig = field(default_factory=StiffnessFitConfig)
    # paper law only: hold this many warm-up noise sigmas (in r_hat) below epsilon
    noise_margin_sigma: float = 0.0
    # budget law, after the commit: re-close only when the mean r_hat over this many ticks
    # is below epsilon - hold_window_z sigma_r / sqrt(ticks)
    hold_window_ticks: int = 25
    hold_window_z: float = 2.0
    # budget law, held: open the jaw when the mean r_hat over relief_window_ticks is above
    # epsilon by the certificate's noise margin, a load from outside the jaw (control/relief.py)
    hold_relief: bool = True
    relief_window_ticks: int = 3
    relief_max_open_pct: float = 6.0  # widest relief past the latch, percent of D (method.md 6)
    relief_min_window_ticks: int | None = None  # also test the last 1..N estimates (None: N)
    # budget law: after the commit, average this many readings at the still jaw and grant the
    # budget once more from them (control/second_look.py; 0: off, the latch's grant only)
    second_look_ticks: int = 0
    # The jaw map: relative error of its slope (the jaw may travel this much more than
    # measured), the goal's resolution (one raw tick on hardware), and the geometric net's
    # tolerance (None: slope error x D + goal resolution + 0.05 mm).
    jaw_slope_error: float = 0.0
    goal_resolution_mm: float = 0.0
    net_tolerance_mm: float | None = None
    allow_below_floor: bool = False  # True: an epsilon below the floor warns instead of failing
    # budget law: the servo's position tracking as a contact cue that does not read the
    # effort (control/tracking.py); off unless tracking.gain_per_tick is set
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    # the sensor and servo the certificate admits (control/admitted.py; default the paper's
    # ideal sensor, AdmittedModel.servo() issue 19's real servo): the floor, the budget's
    # online bound and the push's bound hold for every one inside it
    admitted: AdmittedModel = field(default_factory=AdmittedModel)

    def __post_init__(self) -> None:
        check_controller_config(self)

    # -- conversions to the SI core ----------------------------------------------------------
    @property
    def epsilon(self) -> float:
        return self.epsilon_pct / 100.0

    @property
    def diameter_m(self) -> float | None:
        """The declared D (fixed-D mode), None in auto mode."""
        return None if self.diameter_mm == AUTO else self.diameter_mm * 1e-3

    @property
    def smallest_diameter_m(self) -> float | None:
        """Fixed-D mode: D less its tolerance, the size everything certified is stated at."""
        d = self.diameter_m
        return None if d is None else d - self.diameter_tolerance_mm * 1e-3

    @property
    def largest_diameter_m(self) -> float:
        """D plus its tolerance (fixed-D mode), max_diameter_mm (auto mode)."""
        d = self.diameter_m
        return self.max_diameter_mm * 1e-3 if d is None else d + self.diameter_tolerance_mm * 1e-3

    @property
    def reference_diameter_m(self) -> float:
        """D less its tolerance in fixed-D mode; the smallest declared D in auto mode (the
        binding corner)."""
        d = self.smallest_diameter_m
        return self.min_diameter_mm * 1e-3 if d is None else d

    @property
    def kp(self) -> float:
        """m/s per unit strain."""
        return self.kp_mm_s_per_pct * 1e-3 * 100.0

    @property
    def v_window_mm_s(self) -> float:
        """The approach speed once the slow window opens."""
        return self.v_close_mm_s if self.v_persist_mm_s is None else self.v_persist_mm_s

    @property
    def slow_window_ticks(self) -> int:
        """Quiet ticks after which the slow window closes (DetectorConfig.slow_window_ticks)."""
        det = self.detector
        if det.slow_window_ticks is not None:
            return det.slow_window_ticks
        rise_per_tick = self.k_min_n_per_m * self.v_window_mm_s * 1e-3 * self.control_period_s
        sigma_n = det.noise_sigma / self.alpha
        return int(math.ceil(6.0 * sigma_n / rise_per_tick)) + det.n_persist

    @property
    def net_tolerance_m(self) -> float:
        if self.net_tolerance_mm is not None:
            return self.net_tolerance_mm * 1e-3
        d = self.largest_diameter_m
        mm = self.jaw_slope_error * d * 1e3 + self.goal_resolution_mm + NET_BASE_TOLERANCE_MM
        return mm * 1e-3

    def spec(self) -> GraspSpec:
        return GraspSpec(self.epsilon, self.smallest_diameter_m, self.k_min_n_per_m)

    def certificate(self) -> Certificate:
        """The certified floor of this configuration (control/certificate.py)."""
        det = self.detector
        model = latch_model(
            threshold=det.threshold,
            noise_sigma=det.noise_sigma,
            alpha=self.alpha,
            k_min=self.k_min_n_per_m,
            v_close=self.v_close_mm_s * 1e-3,
            v_slow=self.v_window_mm_s * 1e-3,
            control_period_s=self.control_period_s,
            n_warm=det.n_warm,
            n_persist=det.n_persist,
            baseline=det.baseline,
            free_closing_offset=self._offset_seen(),
            slope_error=self.jaw_slope_error,
            window_ticks=self.slow_window_ticks,
            admitted=self.admitted,
        )
        return Certificate(model, self.risk / 2.0, self.goal_resolution_mm * 1e-3)

    def _offset_seen(self) -> float:
        """The free-closing offset the detector sees: with the baseline taken while closing
        it is inside I0 already and cancels."""
        return 0.0 if self.close_during_warmup else self.detector.free_closing_offset

    def guard(self, certificate: Certificate) -> CloseGuard:
        det = self.detector
        return CloseGuard(
            GuardConfig(
                noise_sigma=det.noise_sigma,
                stuck_ticks=det.resolved_stuck_ticks,
                # with the baseline taken while closing, I0 sits the offset above the rest
                rest_level=None
                if det.rest_level is None
                else det.rest_level + det.free_closing_offset - self._offset_seen(),
                rest_allowance=det.rest_allowance,
                free_closing_offset=self._offset_seen(),
                baseline_at_rest=not self.close_during_warmup,
                n_warm=det.n_warm,
                alpha=self.alpha,
                k_min=self.k_min_n_per_m,
                baseline_se=certificate.model.baseline_se_n * self.alpha,
                z_online=normal_isf(online_risk_share(self)),
                latch_quantile_m=certificate.latch_quantile_m,
                lag_m=certificate.lag_m,
                goal_resolution_m=certificate.goal_resolution_m,
                slope_error=self.jaw_slope_error,
                net_tolerance_m=self.net_tolerance_m,
                net_diameter_m=self.reference_diameter_m,
                max_latch_gap_m=self.largest_diameter_m,
                push_speed_m_s=None
                if self.v_push_mm_s is None
                else min(self.v_push_mm_s, self.v_close_mm_s) * 1e-3,
                push_window=det.n_persist + 1,
                z_push=normal_isf(online_risk_share(self) / len(PUSH_WINDOW_SCALES)),
                push_drift_sigmas=self.push_drift_sigmas,
                rest_shift=max(0.0, det.free_closing_offset) if self.close_during_warmup else 0.0,
                # trips at the force a live reading latches by at k_min with the
                # certificate's confidence (k_min times the latch quantile)
                tracking=self.tracking.cue(
                    tick_m=self.goal_resolution_mm * 1e-3,
                    alpha=self.alpha,
                    drive_offset=det.free_closing_offset,
                    trip_force_n=self.k_min_n_per_m * certificate.latch_quantile_m,
                    control_period_s=self.control_period_s,
                ),
                **self._admitted_bounds(certificate),
            )
        )

    def fast_approach(self, certificate: Certificate) -> FastApproach | None:
        """The budget law's fast free-space approach (None: v_close all the way)."""
        if self.v_approach_mm_s is None or self.v_approach_mm_s <= self.v_close_mm_s:
            return None
        widest = self.largest_diameter_m  # D + its tolerance, or max_diameter_mm (auto)
        return FastApproach.plan(
            v_fast=self.v_approach_mm_s * 1e-3,
            v_close=self.v_close_mm_s * 1e-3,
            accel=self.approach_accel_mm_s2 * 1e-3,
            widest_m=widest,
            tolerance_m=self.net_tolerance_m,
            certificate=certificate,
            control_period_s=self.control_period_s,
            z=normal_isf(self.risk / 2.0),
            diameter_m=self.reference_diameter_m,
            impact_cap=self.approach_impact_cap,
        )

    def relief(self, certificate: Certificate) -> HoldRelief:
        return HoldRelief(
            ReliefConfig(
                window_ticks=self.relief_window_ticks,
                # the online bound's share, split over the window lengths it tests
                z=normal_isf(online_risk_share(self) / self._relief_tests()),
                noise_sigma=self.detector.noise_sigma,
                baseline_se=certificate.model.baseline_se_n * self.alpha,
                alpha=self.alpha,
                slope_error=self.jaw_slope_error,
                max_open_strain=self.relief_max_open_pct / 100.0,
                sigma_factor=self.admitted.sigma_factor(),
                ar1_rho=self.admitted.ar1_rho,
                min_window_ticks=self.relief_min_window_ticks,
                # the close-back onto the object at most at the speed the certificate covers
                max_close_back_m=self.v_close_mm_s * 1e-3 * self.control_period_s,
            )
        )

    def _relief_tests(self) -> int:
        shortest = self.relief_min_window_ticks
        return 1 if shortest is None else max(1, self.relief_window_ticks - shortest + 1)

    def _admitted_bounds(self, certificate: Certificate) -> dict:
        """The guard's share of the admitted model (GuardConfig's last fields): sigma at its
        confidence bound, a window mean's variance under AR(1), the level's shift below the
        baseline (effort units), a late effort's travel, and a push's lead of the goal over
        a lagging jaw."""
        a, m = self.admitted, certificate.model
        if a.is_ideal:
            return {}
        v_push = self.v_close_mm_s if self.v_push_mm_s is None else self.v_push_mm_s
        return dict(
            bound_sigma=self.detector.noise_sigma * a.sigma_factor(),
            rho=a.ar1_rho,
            level_allowance=a.level_shift(self.detector.noise_sigma),
            timing_m=a.delay_ticks * m.s_fast,
            push_lag_m=m.travel_scale * v_push * 1e-3 * a.servo_lag_ms * 1e-3,
        )

    def _check_threshold_clears_the_moving_level(self) -> None:
        """With the baseline at rest, the effort while closing free sits free_closing_offset
        above it: a threshold closer than 3.3 sigma to that level latches on noise in the air
        (which the budget law then aborts as a latch wider than the object)."""
        det = self.detector
        if self.close_during_warmup or det.free_closing_offset <= 0.0:
            return
        needed = det.free_closing_offset + 3.3 * det.noise_sigma
        if det.threshold < needed:
            margin = (det.threshold - det.free_closing_offset) / det.noise_sigma
            raise ValueError(
                f"detector.threshold={det.threshold:g} is invalid with detector."
                f"free_closing_offset={det.free_closing_offset:g} and a baseline at rest: it is "
                f"{margin:.2g} sigma above the free-closing level, so the jaw would latch on "
                f"noise; expected detector.threshold >= {needed:.3g} (the offset + 3.3 sigma, "
                "what dsgrasp-calibrate-noise writes)"
            )

    def build(self) -> GraspController:
        """The controller this config describes (StrainController or FixedForceController)."""
        common = dict(
            alpha=self.alpha,
            v_close=self.v_close_mm_s * 1e-3,
            control_period_s=self.control_period_s,
            commit_speed_fraction=self.commit_speed_fraction,
            timeout_ticks=self.timeout_ticks,
            close_during_warmup=self.close_during_warmup,
            reference_diameter_m=self.min_diameter_mm * 1e-3,
        )
        detector = self.detector.build(self.slow_window_ticks)
        if self.method == "strain":
            budget = self.hold_law == "budget"
            if budget:
                self._check_threshold_clears_the_moving_level()
            certificate = self.certificate() if budget else None
            return StrainController(
                self.spec(),
                detector,
                kp=self.kp,
                k_max=self.k_max_n_per_m,
                v_release=self.v_release_mm_s * 1e-3,
                v_persist=None if self.v_persist_mm_s is None else self.v_persist_mm_s * 1e-3,
                fit=self.fit.build(),
                noise_margin_sigma=self.noise_margin_sigma,
                allow_below_floor=self.allow_below_floor,
                hold_law=self.hold_law,
                certificate=certificate,
                noise_sigma=self.detector.noise_sigma,
                hold_window_ticks=self.hold_window_ticks,
                hold_window_z=self.hold_window_z,
                guard=self.guard(certificate) if budget else None,
                approach=self.fast_approach(certificate) if budget else None,
                relief=self.relief(certificate) if budget and self.hold_relief else None,
                second_look=second_look_for(self, certificate) if budget else None,
                **common,
            )
        f_th_effort = 0.0 if self.method == "fixed_low" else self.f_th_effort
        return FixedForceController(
            self.spec(),
            detector,
            v_slow=self.v_slow_mm_s * 1e-3,
            f_th=f_th_effort / self.alpha,
            **common,
        )

    @classmethod
    def paper_law(cls, **overrides) -> ControllerConfig:
        """The paper's controller (section 3, simulation preset of 4.1): its law, the mean
        baseline, v_close = 5 mm/s to the latch. What the reproduction presets run."""
        base = cls(
            hold_law="paper",
            v_close_mm_s=5.0,
            v_persist_mm_s=None,
            v_approach_mm_s=None,
            detector=DetectorConfig(baseline="mean"),
            allow_below_floor=overrides.pop("allow_below_floor", False),
        )
        return dataclasses.replace(base, **overrides)
