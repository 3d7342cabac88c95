"""The push phase of the budget law's close (docs/method.md section 4): a latch wider than any
declared object is the moving pad pushing the object across a table (or an obstacle).

A mixin of GraspController: the close goes on, at most at v_push and slower near the push's
strain bound (control/guard.py), stands still where it would crawl, and latches where the
bound runs out (or aborts, PUSH_FORCE, with the jaw still wider than any declared object); a
push whose level falls away ends and the close approaches again.
"""

from __future__ import annotations

from .estimate import strain_estimate
from .faults import FaultCode
from .state import Phase

# A push closes by at most PUSH_STEP of the travel its bound leaves per tick; slower than
# PUSH_SLOWEST v_push it stands still (its bound's longest window at rest), then ends (a
# latch, or PUSH_FORCE) if that left it no faster.
PUSH_STEP = 0.5
PUSH_SLOWEST = 0.125
# Pushes whose level fell away (each followed by an approach) before a wide latch aborts
# (LATCH_GAP): an approach closes unbounded by a push's strain bound until it latches.
MAX_PUSH_DROPS = 10


class PushPhase:
    """GraspController's push: its state, guard, detector and goal bookkeeping."""

    def _pushes(self, x_c: float) -> bool:
        """A latch this wide starts a push (a guard with a push speed), not a latch."""
        g = self.guard
        return g is not None and g.cfg.push_speed_m_s is not None and g.latch_gap(x_c) is not None

    def _wide_speed(self, v_slow: float) -> float:
        """The slow approach's speed while the goal is within a persistence run's travel at
        v_push (and the lag) of the widest declared object; wider, the approach moves as a push
        would: at up to v_push, at most PUSH_STEP of the travel the push's bound over its own
        samples leaves a tick, standing still where that would crawl (and on a reading far
        below its level) and, if its longest window then leaves it no faster, ending in
        PUSH_FORCE (`_wide_spent`). So a push too light to latch (its reading flickers about
        the threshold and keeps the slow window open) moves as one that latched, readings
        that keep breaking the persistence run cannot squeeze an object held off the fixed pad
        past epsilon, and a latch at the fixed pad follows the slow approach the certified
        floor assumes. A reading mirrored past the threshold is no force reading: it stands
        still too (and the mirror check confirms a mirrored sensor)."""
        g = self.guard
        v_push = None if g is None else g.cfg.push_speed_m_s
        if v_push is None or v_push <= v_slow:
            return v_slow
        s, dt = self.state, self.control_period_s
        margin = (self.detector.n_persist + 1) * v_push * dt + g.cfg.lag_m
        if s.goal_gap_m - margin <= g.cfg.max_latch_gap_m + g.cfg.net_tolerance_m:
            return v_slow
        if g.approach_low:
            return 0.0
        d = self.reference_diameter_m
        u = g.approach_ucb(s.gap_m, d)
        v = min(v_push, PUSH_STEP * g.push_travel(u, d, s.epsilon) / dt)
        if v >= PUSH_SLOWEST * v_push:
            self._wide_dwell = 0
            return v
        self._wide_dwell += 1
        if self._wide_dwell > g.push_dwell_ticks():
            s.ucb = u
            self._wide_spent = True
        return 0.0

    def _push_tick(self, gap_m: float, effort: float, f_hat: float) -> float | None:
        """Close on at up to the push speed while this tick's strain bound leaves travel; on
        the tick it leaves too little, latch here with that bound (or abort, PUSH_FORCE, if
        the jaw is still wider than any declared object). None: latched, the law goes on."""
        s, guard = self.state, self.guard
        # D where the push may end: the object's in fixed-D mode, the smallest declared one in
        # auto mode (the gap at a push's latch is no measure of the object)
        d = self.reference_diameter_m
        s.ucb = guard.push(gap_m, d)
        if guard.push_dropped():  # contact lost (or a reading that failed low): approach again
            guard.end_push()
            self._push_dwell = 0
            self._push_drops += 1
            self.detector.rearm()
            s.phase = Phase.APPROACH
            s.ucb = None
            return None
        s.r_hat = strain_estimate(f_hat, s.k_used, d)
        dt = self.control_period_s
        v_push = guard.cfg.push_speed_m_s
        # at most PUSH_STEP of the travel left per tick: a push near its bound slows down, and
        # where it would crawl it stands still until its longest window holds only samples at
        # rest (guard.push: their travel is nil and their noise averaged), then decides
        v = min(v_push, PUSH_STEP * guard.push_travel(s.ucb, d, s.epsilon) / dt)
        if guard.reads_low:  # a reading far below the push's level never closes the jaw
            s.closing_ticks += 1
            self._check_timeout()
            return self._move(0.0)
        if v < PUSH_SLOWEST * v_push and self._push_dwell < guard.push_dwell_ticks():
            self._push_dwell += 1
            s.closing_ticks += 1
            self._check_timeout()
            return self._move(0.0)
        if v >= PUSH_SLOWEST * v_push:
            self._push_dwell = 0
            limit = guard.limit()
            s.limit_gap_m = limit
            if s.goal_gap_m - v * dt < limit:
                return self._fault(FaultCode.NO_LATCH)
            s.closing_ticks += 1
            self._check_timeout()
            return self._move(v)
        if guard.latch_gap(gap_m) is not None:
            return self._fault(FaultCode.PUSH_FORCE)
        s.phase = Phase.SQUEEZE
        s.latched = True
        s.x_c, s.i_c, s.f_hat_c, s.latch_tick = gap_m, effort, f_hat, s.tick
        prev = self._prev_gap if self._prev_gap is not None else gap_m
        self._diameter = d
        s.diameter_m = d
        guard.grant_push(anchor_gap=max(gap_m, prev), ucb=s.ucb, diameter_m=d, epsilon=s.epsilon)
        s.budget_m = max(0.0, gap_m - guard.limit())
        return None
