"""What the strain controller and the fixed-force baselines share: sample checks, the
detector, the force proxy, and the commit / timeout bookkeeping.

Commit rule (ours; the paper's law has no separate stop test): the close commits at the first
tick from the contact latch on (the latch tick included) whose closing command is at most
commit_speed_fraction * v_close. For the strain law that is r_hat within
commit_speed_fraction * v_close / kp of epsilon (the proportional approach is geometric and
may never reach epsilon exactly); for a fixed-force baseline it is the first tick its stop
predicate holds. A close that has not committed after timeout_ticks closing ticks (warm-up at
rest and rejected samples do not count) reports timed_out; neither event changes the command,
the law stays active.
"""

from __future__ import annotations

import math

from .detector import ContactDetector
from .estimate import force_proxy, strain_estimate
from .spec import GraspSpec
from .state import GraspState, Phase
from .validation import require_in_range, require_int_at_least, require_positive

_isfinite = math.isfinite
# Smallest D taken from the gap at the latch in auto mode: a gap mapping that reads <= 0 there
# (mis-calibrated) must neither divide by zero nor flip the sign of r_hat (a negative r_hat
# would close at full speed); a tiny D only over-estimates r_hat, the safe direction.
MIN_AUTO_DIAMETER_M = 1e-4


class GraspController:
    """Base class; subclasses implement `_law()` returning the closing velocity (m/s)."""

    def __init__(
        self,
        spec: GraspSpec,
        detector: ContactDetector,
        *,
        alpha: float,
        v_close: float,
        control_period_s: float = 0.02,
        commit_speed_fraction: float = 0.05,
        timeout_ticks: int = 500,
        close_during_warmup: bool = True,
        reference_diameter_m: float | None = None,
    ):
        self.spec = spec
        self.detector = detector
        self.alpha = require_positive("alpha", alpha, "effort units per newton")
        self.v_close = require_positive("v_close", v_close, "m/s")
        self.control_period_s = require_positive("control_period_s", control_period_s, "s")
        self.commit_speed_fraction = require_in_range(
            "commit_speed_fraction", commit_speed_fraction, 0.0, 1.0
        )
        self.timeout_ticks = require_int_at_least("timeout_ticks", timeout_ticks, 1)
        self.close_during_warmup = bool(close_during_warmup)
        # D used for r_hat before the latch in auto mode (telemetry only: the law ignores the
        # proxy until the latch) and for the floor check; in fixed-D mode it is D itself.
        if spec.diameter_m is not None:
            self.reference_diameter_m = spec.diameter_m
        elif reference_diameter_m is None:
            raise ValueError(
                "min_diameter_mm is required when diameter_mm is 'auto': the floor check needs "
                "the smallest object size the gripper will see"
            )
        else:
            self.reference_diameter_m = require_positive(
                "min_diameter_m", reference_diameter_m, "m"
            )
        self.state = GraspState()
        self.reset()

    # -- lifecycle ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Re-arm for a new grasp: a new baseline, detector disarmed, nothing latched."""
        self.detector.reset()
        s = self.state
        s.__init__()
        s.epsilon = self.spec.epsilon
        s.diameter_m = self.spec.diameter_m
        s.k_used = self.spec.k_min
        self._diameter = self.reference_diameter_m
        self._on_reset()

    def _on_reset(self) -> None:
        pass

    # -- the tick ----------------------------------------------------------------------------
    def step(self, gap_m: float | None, effort: float | None) -> float:
        """One control tick: jaw gap (m) and effort in; closing velocity (m/s) out.

        A missing, NaN or infinite sample is never acted on: the command is a hold (0.0), the
        detector does not see the sample, and state.fault says why.
        """
        s = self.state
        s.tick += 1
        if gap_m is None or effort is None or not (_isfinite(gap_m) and _isfinite(effort)):
            s.fault = _describe_fault(gap_m, effort)
            s.n_faults += 1
            s.consecutive_faults += 1
            s.command = 0.0
            return 0.0
        s.fault = None
        s.consecutive_faults = 0
        s.gap_m = gap_m
        s.effort = effort
        det = self.detector
        was_latched = det.latched
        det.update(gap_m, effort)

        if det.tick < det.n_warm:  # this sample went into the baseline I0
            s.phase = Phase.WARMUP
            if not self.close_during_warmup:  # at rest: not a closing tick
                s.command = 0.0
                return 0.0
            s.command = self.v_close
            s.closing_ticks += 1
            self._check_timeout()
            return s.command

        s.i0 = det.i0
        f_hat = force_proxy(effort, det.i0, self.alpha)
        s.f_hat = f_hat
        if det.latched and not was_latched:
            s.latched = True
            s.x_c = det.x_c
            s.i_c = det.i_c
            s.f_hat_c = f_hat
            # the controller's tick, like commit_tick (the detector counts valid samples only)
            s.latch_tick = s.tick
            if self.spec.diameter_m is None:
                self._diameter = max(det.x_c, MIN_AUTO_DIAMETER_M)
                s.diameter_m = self._diameter
        self._before_law(gap_m, f_hat)
        s.r_hat = strain_estimate(f_hat, s.k_used, self._diameter)

        command = self._law()
        s.command = command
        if not s.committed:
            s.closing_ticks += 1
            if s.latched and command <= self.commit_speed_fraction * self.v_close:
                s.committed = True
                s.commit_tick = s.tick
            else:
                self._check_timeout()
        if s.committed:
            s.phase = Phase.HOLD
        elif s.latched:
            s.phase = Phase.SQUEEZE
        elif det.run > 0:
            s.phase = Phase.CONFIRMING
        else:
            s.phase = Phase.APPROACH
        return command

    def _check_timeout(self) -> None:
        s = self.state
        if s.closing_ticks >= self.timeout_ticks:
            s.timed_out = True

    def _before_law(self, gap_m: float, f_hat: float) -> None:
        pass

    def _law(self) -> float:
        raise NotImplementedError


def _describe_fault(gap_m: object, effort: object) -> str:
    bad = []
    for name, value in (("gap_m", gap_m), ("effort", effort)):
        if value is None:
            bad.append(f"{name} missing")
        elif not _isfinite(value):
            bad.append(f"{name}={value}")
    return "rejected sample: " + ", ".join(bad) + "; holding"
