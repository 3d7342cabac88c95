"""The fast free-space approach of the budget law's close (docs/method.md section 5).

While the goal is wider than every declared object could reach (the largest declared D, the
net's tolerance, the certified lag and the servo's overshoot allowance: `slow_gap_m`) the jaw
travels at up to v_fast; it accelerates and brakes at most `accel` per second, and brakes so
that it is at v_close by the time its goal reaches `slow_gap_m`. From there on the close is
the one the certified floor assumes (v_close to the first threshold crossing, the slow window
to the latch). The detector runs throughout: a crossing during the fast part hands the speed
to the slow window's logic (`GraspController._approach_speed`), so what is met there (an object
larger than declared, off-centre, held off the fixed pad by an obstacle) is met by the guard
(a push, or an abort).

What the guard cannot undo is the impact: the travel of the tick in which the contact force
first clears the threshold. With the impact cap (the default) the free-space speed is at most
the one at which that travel, on top of the compression the first crossing can need at the
risk, strains an object of the smallest declared D at k_min no further than epsilon:

    v_top = (epsilon D_min - c_hit) / ((1 + e) dt),
    c_hit = (dI_th / alpha - offset + z(risk / 2) sqrt(sigma^2 + se^2) / alpha) / k_min
            + lag + goal tick,

so every contact the certificate covers at v_close stays covered (an object held off the fixed
pad, larger than declared, or off-centre: its strain is the same compression over a D at least
D_min). Without it the approach runs at v_fast wherever no declared object resting on the
fixed pad can be touched, and a contact met there can be strained past epsilon before the
guard aborts it.

Pure arithmetic on the goal gap: the goal is what the controller commands, and the jaw lags it
while closing (the safe side); the servo's overshoot past a braking goal is in the margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .certificate import Certificate

# The STS3215's own limits as LeRobot configures it (Acceleration = Maximum_Acceleration = 254,
# in units of 100 encoder steps/s^2, 4096 steps a turn; about 45 rpm unloaded) at the SO-101
# jaw's 69 mm/rad: it brakes at about 2.7 m/s^2 and runs at about 325 mm/s. A plan that brakes
# harder than the servo can would leave the jaw running past its goal.
SERVO_ACCEL_MM_S2 = 2700.0
# A crossing in free space is taken as noise once the goal has travelled, with no crossing
# since, as far as raises a k_min object's force by this many noise sigmas (the rule that
# derives the slow window's length in ticks, DetectorConfig.slow_window_ticks, in travel).
QUIET_SIGMAS = 6.0
# The jaw may run ahead of a goal that has just braked by up to this many control ticks of
# the fast speed (a position servo that tracks a moving goal with a lag unwinds it when the
# goal slows; Menagerie's STS3215 class lags kv / kp = 2.7 ms, a tenth of a 20 ms tick).
SERVO_OVERSHOOT_TICKS = 1.0


@dataclass(frozen=True)
class FastApproach:
    """The speed plan of the approach before the first threshold crossing (SI units)."""

    v_fast: float  # m/s, the free-space speed asked for
    v_close: float  # m/s, the certified close speed it brakes to
    accel: float  # m/s^2, the largest change of the goal's speed per second
    slow_gap_m: float  # at or below this goal gap the approach is at v_close
    control_period_s: float
    quiet_travel_m: float  # travel without a crossing after which a free-space one was noise
    # the impact cap (None: none): the compression c_hit, the D it is strained over, and the
    # true travel per commanded metre
    hit_m: float | None = None
    diameter_m: float = 0.0
    travel_scale: float = 1.0

    @classmethod
    def plan(
        cls,
        *,
        v_fast: float,
        v_close: float,
        accel: float,
        widest_m: float,
        tolerance_m: float,
        certificate: Certificate,
        control_period_s: float,
        z: float,
        diameter_m: float,
        impact_cap: bool = True,
    ) -> FastApproach:
        """The plan for a close whose widest declared object is `widest_m` wide, on the
        certificate's latch model (z = z(risk / 2)), the smallest declared D `diameter_m`."""
        model, lag_m = certificate.model, certificate.lag_m
        overshoot = SERVO_OVERSHOOT_TICKS * v_fast * control_period_s
        noise = z * math.hypot(model.sigma_n, model.baseline_se_n)
        # the admitted model's level drift reads like a higher threshold (control/admitted.py)
        hit = max(0.0, model.threshold_n + model.level_n - model.offset_n + noise) / model.k
        hit += lag_m + certificate.goal_resolution_m
        return cls(
            v_fast=v_fast,
            v_close=v_close,
            accel=accel,
            slow_gap_m=widest_m + tolerance_m + lag_m + overshoot,
            control_period_s=control_period_s,
            quiet_travel_m=QUIET_SIGMAS * model.sigma_n / model.k,
            hit_m=hit if impact_cap else None,
            diameter_m=diameter_m,
            # a late reading or a lagging servo lets a fast tick's travel run on before the
            # crossing is seen: 1 + delay + lag ticks at the fast speed
            travel_scale=model.travel_scale * (1 + model.delay_ticks + model.lag_ticks),
        )

    def top_speed(self, epsilon: float) -> float:
        """The free-space speed at this epsilon: v_fast, or less under the impact cap."""
        if self.hit_m is None:
            return self.v_fast
        room = epsilon * self.diameter_m - self.hit_m
        return min(self.v_fast, max(0.0, room) / (self.travel_scale * self.control_period_s))

    def speed(self, goal_gap_m: float, last_command: float, epsilon: float) -> float:
        """This tick's speed at goal gap `goal_gap_m`, the last tick's command `last_command`.

        Braking is planned in whole ticks of `accel * dt` each: at v_close + m a dt the goal
        needs m v_close dt + a dt^2 m (m + 1) / 2 of room above `slow_gap_m` to get back to
        v_close (this tick's travel included), so the largest m that room allows bounds the
        speed, and after this tick's move the room left still allows m - 1 (a speed between
        two steps is covered by the step above it). Never below v_close: the fast approach
        only ever adds speed where no declared object can be touched.
        """
        v_close, dt = self.v_close, self.control_period_s
        room = goal_gap_m - self.slow_gap_m
        top = self.top_speed(epsilon)
        if room <= v_close * dt or top <= v_close:
            return v_close
        step = self.accel * dt
        # the largest m with m v_close dt + step dt m (m + 1) / 2 <= room
        a, b = 0.5 * step * dt, (v_close + 0.5 * step) * dt
        m = math.floor((-b + math.sqrt(b * b + 4.0 * a * room)) / (2.0 * a))
        v = min(top, v_close + m * step, max(last_command, v_close) + step)
        return max(v, v_close)


class FastApproachPhase:
    """GraspController's fast approach: the plan's speed before the first crossing, and again
    after a crossing in free space that the travel since has shown to be noise."""

    def _fast_speed(self) -> float | None:
        """This tick's fast-approach speed, or None where the close's own rules apply (no
        plan, a push has begun, a crossing in progress or within reach of a declared object).

        A crossing with the goal above `slow_gap_m` cannot be a declared object resting on the
        fixed pad (one held off it goes on rising as the jaw closes); it
        slows the close (the slow window, the wide approach's bound: a contact met there is
        the guard's) until the goal has travelled `quiet_travel_m` with no crossing since, and
        then the plan resumes, also below `slow_gap_m` until the next crossing, which the
        detector sees as a first one (its run and quiet count start afresh). A crossing at or
        below `slow_gap_m` leaves the detector's slow window in charge, as the certified
        floor assumes."""
        plan, s, det = self.approach, self.state, self.detector
        if plan is None or s.push_tick is not None or plan.top_speed(s.epsilon) <= plan.v_close:
            return None  # no fast part at this epsilon: the close as before, tick for tick
        if det.crossed:
            if det.quiet == 0:  # a crossing this tick, either way, or a run going on
                self._cross_gap = s.goal_gap_m
                return None
            cross = self._cross_gap
            if cross is None or cross <= plan.slow_gap_m or det.quiet < det.n_persist:
                return None
            if cross - s.goal_gap_m < plan.quiet_travel_m:
                return None
        # the speed the goal last moved at: the command, less what the robot held back of it
        applied = s.command - self._held_m / plan.control_period_s
        self._held_m = 0.0
        return plan.speed(s.goal_gap_m, applied, s.epsilon)
