"""What the strain controller and the fixed-force baselines share: sample checks, the
detector, the force proxy, the commanded goal, and the commit / timeout bookkeeping.

Commit rule (ours; the paper's law has no separate stop test): the close commits at the first
tick from the contact latch on (the latch tick included) whose closing command is at most
commit_speed_fraction * v_close; a fixed-force baseline commits when its stop predicate
holds. A close that has not committed after timeout_ticks closing ticks (warm-up at rest and
rejected samples and ticks whose close the robot held back do not count) reports timed_out;
neither event changes the command, the law stays active (the budget law's net bounds a close
that never latches).

The approach (paper 3.6 and 6.3): v_close until the first threshold crossing, then the slow
speed until the latch, also when a persistence run breaks (the slow window stays open).

A latch with the jaw wider than any declared object (budget law) is the moving pad pushing
the object across a table: the close goes on, at most at v_push and slower near the bound,
while the push's online strain bound leaves travel, and latches where it does not
(control/push.py, control/guard.py); a push whose level falls away ends and the close
approaches again (slowly while the level reads any force); without v_push it aborts as
before (LATCH_GAP).

The controller integrates its own commands into the goal gap it has asked for (it starts at
the jaw gap of the close's first valid sample, where the robots start the goal), so a closing
limit can be kept by the command alone. With a guard (the budget law, control/guard.py) a
fault before the latch aborts: the close reopens to its start and holds there until reset.
"""

from __future__ import annotations

import math

from .approach import FastApproach, FastApproachPhase
from .detector import ContactDetector
from .estimate import force_proxy, strain_estimate
from .fault_detail import fault_detail
from .faults import FaultCode
from .guard import CloseGuard
from .push import MAX_PUSH_DROPS, PushPhase
from .spec import GraspSpec
from .state import GraspState, Phase
from .validation import require_in_range, require_int_at_least, require_positive

_isfinite = math.isfinite
# Smallest D taken from the gap at the latch in auto mode: a gap mapping that reads <= 0 there
# (mis-calibrated) must neither divide by zero nor flip the sign of r_hat (a negative r_hat
# would close at full speed); a tiny D only over-estimates r_hat, the safe direction.
MIN_AUTO_DIAMETER_M = 1e-4
# Fault codes that describe this tick only (a hold, not an abort): cleared by a good sample.
_PASSING = (FaultCode.REJECTED_SAMPLE, FaultCode.STUCK_EFFORT)
# A mirrored squeeze is confirmed over at least this many ticks (N_persist = 1 would abort
# clean closes on single noise samples).
MIN_MIRROR_TICKS = 3
# Valid gap samples the controller's goal is checked against (their median, so one glitched
# sample moves nothing).
_GAP_WINDOW = 3


class GraspController(PushPhase, FastApproachPhase):
    """Base class; subclasses implement `_law()` returning the closing velocity (m/s)."""

    def __init__(
        self,
        spec: GraspSpec,
        detector: ContactDetector,
        *,
        alpha: float,
        v_close: float,
        v_slow: float | None = None,
        control_period_s: float = 0.02,
        commit_speed_fraction: float = 0.05,
        timeout_ticks: int = 500,
        close_during_warmup: bool = True,
        reference_diameter_m: float | None = None,
        guard: CloseGuard | None = None,
        approach: FastApproach | None = None,
    ):
        self.spec = spec
        self.detector = detector
        self.alpha = require_positive("alpha", alpha, "effort units per newton")
        self.v_close = require_positive("v_close", v_close, "m/s")
        if v_slow is not None:
            require_in_range("v_slow", v_slow, 0.0, v_close, "m/s, at most v_close")
        self.v_slow = v_slow  # speed once the slow window opens; None: v_close to the latch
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
        self.guard = guard
        self.approach = approach  # the fast free-space approach (control/approach.py), or None
        self.state = GraspState()
        self.reset()

    # -- lifecycle ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Re-arm for a new grasp: a new baseline, detector disarmed, nothing latched."""
        self.detector.reset()
        s = self.state
        s.__init__()  # every field back to its default, in place (the state object is shared)
        s.epsilon = self.spec.epsilon
        s.diameter_m = self.spec.diameter_m
        s.k_used = self.spec.k_min
        self._diameter = self.reference_diameter_m
        self._prev_gap: float | None = None
        self._gaps: list[float] = []
        self._held_from_start = False
        self._push_dwell = 0  # ticks a push has stood still to let its bound settle
        self._push_drops = 0  # pushes of this close that ended with their level falling away
        self._wide_dwell = 0  # ticks a wide approach has stood still (control/push.py)
        self._wide_spent = False  # a wide approach's bound ran out: PUSH_FORCE
        self._cross_gap: float | None = None  # goal gap at the last crossing (control/approach.py)
        self._held_m = 0.0  # closing the robot held back of the last command (goal_held_back)
        if self.guard is not None:
            self.guard.reset(self.spec.epsilon)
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
            if self.guard is not None and s.fault_code == FaultCode.NONE:
                s.fault_code = FaultCode.REJECTED_SAMPLE
            s.command = 0.0
            return 0.0
        s.fault = None
        s.consecutive_faults = 0
        if not s.aborted and s.fault_code in _PASSING:  # a hold lasts while its cause does
            s.fault_code = FaultCode.NONE
        self._prev_gap = None if math.isnan(s.gap_m) else s.gap_m  # the last valid sample's
        s.gap_m = gap_m
        s.effort = effort
        if s.aborted or self._held_from_start:
            s.command = 0.0
            return 0.0
        gaps = self._gaps
        gaps.append(gap_m)
        if len(gaps) > _GAP_WINDOW:
            del gaps[0]
        if s.goal_gap_m is None:
            s.goal_gap_m = s.start_gap_m = gap_m
            if self.guard is not None and self.guard.start_in_contact(gap_m):
                return self._start_in_contact()
        else:
            # The goal cannot be more open than the jaw (a jaw lags its goal while closing): a
            # first sample that read the jaw too open must not carry the goal's record with it.
            # (Not while hold relief holds the goal open: the jaw lags an opening goal.)
            jaw = sorted(gaps)[len(gaps) // 2]
            if jaw < s.goal_gap_m and s.relief_m == 0.0:
                s.goal_gap_m = jaw
        det = self.detector
        was_latched = det.latched
        if self.guard is not None and det.armed and not s.latched and s.command == 0.0:
            # the goal stood still: a drive reads its friction offset (guard.cfg.rest_shift)
            # below a baseline taken while closing, so before the latch (the approach, a push)
            # the reading is raised by it: a still jaw reads no mirrored squeeze, and the
            # push's bound reads its force
            effort += self.guard.cfg.rest_shift
        det.update(gap_m, effort)

        if det.tick < det.n_warm:  # this sample went into the baseline I0
            s.phase = Phase.WARMUP
            if self.guard is not None and det.armed:  # the baseline was taken on this tick
                code = self.guard.baseline(det.i0, det.spread)
                if code is not None:
                    return self._fault(code)
            if not self.close_during_warmup:  # at rest: not a closing tick
                s.command = 0.0
                return 0.0
            return self._issue(self.v_close)

        s.i0 = det.i0
        f_hat = force_proxy(effort, det.i0, self.alpha)
        s.f_hat = f_hat
        if self.guard is not None:
            if self.guard.cfg.push_speed_m_s is not None:
                self.guard.observe(gap_m, f_hat, mirrored=effort - det.i0 <= -det.threshold)
            code = self._guard_tick(effort - det.i0)
            if code is not None:
                return self._fault(code)
        new_latch = det.latched and not was_latched
        if new_latch and self._pushes(det.x_c):
            if self._push_drops >= MAX_PUSH_DROPS:  # a push that keeps losing its level
                s.x_c = det.x_c
                return self._fault(FaultCode.LATCH_GAP)
            s.phase = Phase.PUSH
            self._wide_dwell = 0
            if s.push_tick is None:  # the close's first push (a lost contact can start more)
                s.push_tick = s.tick
        if s.phase == Phase.PUSH:
            code = self._push_tick(gap_m, effort, f_hat)
            if code is not None:
                return code
        elif new_latch:
            s.latched = True
            s.x_c = det.x_c
            s.i_c = det.i_c
            s.f_hat_c = f_hat
            # the controller's tick, like commit_tick (the detector counts valid samples only)
            s.latch_tick = s.tick
            # One glitched gap sample must not move D or the budget's anchor the unsafe way:
            # D takes the smaller of the last two gaps, the anchor the larger.
            prev = self._prev_gap if self._prev_gap is not None else det.x_c
            if self.spec.diameter_m is None:
                self._diameter = max(min(det.x_c, prev), MIN_AUTO_DIAMETER_M)
                s.diameter_m = self._diameter
            if self.guard is not None:
                code = self.guard.latch_gap(det.x_c)
                if code is not None:
                    return self._fault(code)
                self.guard.grant(
                    anchor_gap=max(det.x_c, prev),
                    f_hat_mean=force_proxy(det.run_sum / det.run, det.i0, self.alpha),
                    n=det.run,
                    window_travel_m=det.run_gap0 - det.x_c,
                    # auto mode: the gap at the latch is D only for an object resting against
                    # the fixed pad; one pushed, or held off it by friction or an obstacle,
                    # latches wider, and a budget at that D would squeeze it past epsilon
                    diameter_m=self.reference_diameter_m,
                    epsilon=s.epsilon,
                    pushed=s.push_tick is not None,
                )
                s.ucb = self.guard.budget.ucb
                s.budget_m = max(0.0, det.x_c - self.guard.limit())
        self._before_law(gap_m, f_hat)
        s.r_hat = strain_estimate(f_hat, s.k_used, self._diameter)

        command = self._law()
        if self.guard is not None:
            if self._wide_spent:
                return self._fault(FaultCode.PUSH_FORCE)
            limit = self.guard.limit()
            s.limit_gap_m = limit
            reach = (s.goal_gap_m - limit) / self.control_period_s
            if command > reach:
                if not s.latched:  # the approach used its whole travel: no silent squeeze
                    return self._fault(FaultCode.NO_LATCH)
                command = reach  # may be an opening: the goal is pulled back to the limit
        if not s.committed:
            s.closing_ticks += 1
            if s.latched and self._commits(command):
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
        return self._move(command)

    def _issue(self, command: float) -> float:
        """A warm-up tick closing at v_close (counts as closing, may time out)."""
        s = self.state
        s.closing_ticks += 1
        self._check_timeout()
        past_net = self.guard is not None and (
            s.goal_gap_m - command * self.control_period_s <= self.guard.limit()
        )
        if past_net:
            return self._fault(FaultCode.NO_LATCH)
        return self._move(command)

    def _move(self, command: float) -> float:
        s = self.state
        s.command = command
        s.goal_gap_m -= command * self.control_period_s
        return command

    def _guard_tick(self, rise: float) -> FaultCode | None:
        s, det, guard = self.state, self.detector, self.guard
        code = guard.stuck(s.effort)
        if code is not None:
            return code
        if not s.latched:
            if s.phase != Phase.PUSH and s.goal_gap_m is not None:
                jaw = sorted(self._gaps)[len(self._gaps) // 2]  # one glitched gap moves nothing
                code = guard.hidden_contact(jaw - s.goal_gap_m, s.command)
                if code is not None:
                    return code
            if not det.crossed:
                code = guard.first_moving(rise)
                if code is not None:
                    return code
            if det.mirror_run >= max(det.n_persist, MIN_MIRROR_TICKS):
                return FaultCode.EFFORT_SIGN
        return None

    def _fault(self, code: FaultCode) -> float:
        """Before the latch: abort, reopening to the start. After it: hold where the goal is."""
        s = self.state
        s.fault_code = code
        s.fault_detail = fault_detail(code, self.guard, s, self.detector)
        if s.latched and code != FaultCode.LATCH_GAP:
            s.phase = Phase.HOLD if s.committed else Phase.SQUEEZE
            s.command = 0.0
            return 0.0
        s.aborted = True
        s.phase = Phase.ABORTED
        return self._move(-(s.start_gap_m - s.goal_gap_m) / self.control_period_s)

    def _start_in_contact(self) -> float:
        """The jaw is already at or inside the object: treated as in contact, with no travel
        granted (the strain it already holds is unknown), so the goal stays where it is."""
        s = self.state
        s.fault_code = FaultCode.START_IN_CONTACT
        self._held_from_start = True
        s.latched = s.committed = True
        s.x_c = s.start_gap_m
        s.latch_tick = s.commit_tick = s.tick
        s.limit_gap_m = s.start_gap_m
        s.budget_m = 0.0
        s.phase = Phase.HOLD
        s.command = 0.0
        return 0.0

    def goal_held_back(self, by_m: float) -> None:
        """The robot applied `by_m` less closing than commanded (a request that asked for less,
        a clipped goal): the goal the controller keeps track of moves back by that much."""
        s = self.state
        if by_m > 0.0 and s.goal_gap_m is not None:
            s.goal_gap_m += by_m
            self._held_m = by_m  # the fast approach accelerates from the speed applied
            commanded = s.command * self.control_period_s
            if not s.committed and commanded > 0.0 and by_m >= commanded * (1 - 1e-9):
                # nothing of this tick's close reached the jaw: it was not a closing tick
                s.closing_ticks = max(0, s.closing_ticks - 1)
                s.timed_out = s.closing_ticks >= self.timeout_ticks

    def _commits(self, command: float) -> bool:
        return command <= self.commit_speed_fraction * self.v_close

    def _approach_speed(self) -> float:
        """v_close, or the slow speed once the first threshold crossing opened the window; after
        a push whose level fell away, the slow speed (v_push without one) until the next latch
        or until the level reads no force at all: a level that fell under the threshold may be
        an offset, not a lost object, and the latch it delays must not come after a fast
        approach. With the jaw wide the push's bound may let it faster (`_wide_speed`).
        Until a push has begun, the fast approach (if any) plans the speed before the first
        crossing and after one in free space shown to be noise (control/approach.py)."""
        if self._push_drops > 0 and not self.guard.reads_no_force():
            v = self.v_slow if self.v_slow is not None else self.guard.cfg.push_speed_m_s
            return self._wide_speed(v)
        v = self._fast_speed()
        if v is not None:
            return v
        if self.v_slow is not None and self.detector.crossed:
            return self._wide_speed(self.v_slow)
        return self.v_close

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
