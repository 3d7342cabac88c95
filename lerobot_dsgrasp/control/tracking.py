"""A contact cue that does not read the effort: the servo's own position tracking.

The gripper runs its servo in position mode: the controller moves the goal and the servo
drives the jaw after it with a duty proportional to its position error (Feetech STS3215:
duty = P x error / 4 in 0.1 % units per raw tick; LeRobot writes P = 16, 4 units a tick).
Closing free, the goal leads the jaw by what the drive's friction and back-EMF need; pressing
an object, by that plus the object's force over the servo's gain. So the lead measures the
force through the servo, from Present_Position alone:

    F_lead = gain x (lead - free_lead) / alpha,     lead = jaw gap - goal gap

with `free_lead` a bound on the lead of a free close (the drive offset over the gain, its
stiction, the goal's rounding toward open and the encoder's tick, and the close's speed
times the servo's lag). While F_lead stays below it the lead cannot show a force: F_lead
under-reads. A close whose effort reading hides a contact (it saturates low, or breaks every
persistence run) has no latch while F_lead climbs; once it reaches `trip_force_n`, the force
a live reading latches by at k_min with the certificate's confidence (k_min times the
certified floor's latch quantile), the close aborts (HIDDEN_CONTACT) and reopens. Gains in
raw ticks on both sides make the cue blind to the jaw map's slope error.

A stiff servo (the simulation's, or one with a high P) shows a force as a lead too small to
read, so this cue is off unless the gain is declared (`control.tracking.gain_per_tick`);
the geometric net is what stops a hidden contact there (docs/method.md section 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .validation import check_finite, check_types, require_in_range, require_optional

# Feetech STS3215 at LeRobot's P_Coefficient 16: duty units (0.1 %) per raw tick of error.
FEETECH_GAIN_PER_TICK = 4.0
# The drive's static friction over its kinetic one, which the calibrated offset measures: a
# jaw that sticks leads its goal by this much more before it moves.
STICTION_ALLOWANCE = 1.5
# Raw ticks of lead that are not force: the goal rounded toward open on the bus (the
# controller's goal is up to one tick more closed than the servo's). The encoder's tick is
# not: the servo's duty comes from the same Present_Position the controller reads.
QUANTISATION_TICKS = 1.0
# The goal's speed that sets a free close's lead is the largest over this many lags (a
# lead built at v_close decays over a few lags once the close slows).
LAG_SPANS = 3.0


@dataclass
class TrackingConfig:
    """The servo-tracking contact cue (`control.tracking`); off unless gain_per_tick is set."""

    # The servo's duty, in effort units, per raw tick (goal_resolution_mm) of position error;
    # None: no cue. 4 for an STS3215 at LeRobot's P = 16 (the real robot's default).
    gain_per_tick: float | None = None
    # The servo's lag (its first-order time constant): the lead a free close carries from
    # its speed is v_close times this.
    lag_s: float = 0.04
    # A bound on a free close's lead in raw ticks; None: derived (module docstring).
    free_lead_ticks: float | None = None

    def __post_init__(self) -> None:
        check_types(self, TrackingConfig, "tracking.")
        require_optional(
            require_in_range, "tracking.gain_per_tick", self.gain_per_tick, 0.0, 1e6,
            "effort units per raw tick",
        )  # fmt: skip
        require_in_range("tracking.lag_s", self.lag_s, 0.0, 1.0, "s", False)
        require_optional(
            require_in_range, "tracking.free_lead_ticks", self.free_lead_ticks, 0.0, 1e4,
            "raw ticks", False,
        )  # fmt: skip
        check_finite(self, TrackingConfig, "tracking.")

    def check_tick(self, goal_resolution_mm: float) -> None:
        if self.gain_per_tick is not None and goal_resolution_mm <= 0.0:
            raise ValueError(
                f"tracking.gain_per_tick={self.gain_per_tick!r} is invalid with "
                f"goal_resolution_mm={goal_resolution_mm!r}: the gain is per raw tick of "
                "the servo, so goal_resolution_mm must give that tick (> 0, mm at the jaw)"
            )

    def cue(
        self,
        *,
        tick_m: float,
        alpha: float,
        drive_offset: float,
        trip_force_n: float,
        control_period_s: float,
    ) -> TrackingCue | None:
        """The cue the guard checks (None: no gain declared)."""
        if self.gain_per_tick is None:
            return None
        span = max(1, math.ceil(LAG_SPANS * self.lag_s / control_period_s))
        free = self.free_lead_m(tick_m=tick_m, drive_offset=drive_offset)
        gain = self.gain_per_tick / tick_m / alpha
        return TrackingCue(gain, free, trip_force_n, self.lag_s, span)

    def free_lead_m(self, *, tick_m: float, drive_offset: float) -> float:
        """A free close's lead at a still goal (the speed's part is TrackingCue's)."""
        if self.free_lead_ticks is not None:
            return self.free_lead_ticks * tick_m
        ticks = STICTION_ALLOWANCE * max(0.0, drive_offset) / self.gain_per_tick
        return (ticks + QUANTISATION_TICKS) * tick_m


@dataclass(frozen=True)
class TrackingCue:
    """What the guard checks each tick before the latch (SI, effort units)."""

    gain_n_per_m: float  # newtons at the pad per metre of lead (gain / tick / alpha)
    free_lead_m: float  # at a still goal; a moving one adds its speed times lag_s
    trip_force_n: float
    lag_s: float
    speed_ticks: int  # the control ticks the speed is the largest over (LAG_SPANS lags)

    def force(self, lead_m: float, speed_m_s: float) -> float:
        """F_lead: the force the lead shows beyond a free close's (negative: none)."""
        return self.gain_n_per_m * (lead_m - self.free_lead_m - speed_m_s * self.lag_s)

    def trips(self, lead_m: float, speed_m_s: float) -> bool:
        return self.force(lead_m, speed_m_s) >= self.trip_force_n
