"""What the gripper gate tells the user, once per occurrence (a mixin of GripperGate, which
owns the state these read): a close refused because the jaw never reached its open goal, an
object held through a burst of faults, a request that is no strain bound in epsilon mode."""

from __future__ import annotations

import logging

from lerobot_dsgrasp.control import EPSILON_MAX, FaultCode

# Close requests refused in a row because the jaw has not reached the open goal, after which
# a warning says why the gripper does not close (a slow jaw gets there in a few ticks; one
# blocked by an object or a misplaced open_pos never does).
OPEN_STALL_WARN_TICKS = 25

logger = logging.getLogger("lerobot_dsgrasp.gripper.gate")


class GateNotices:
    def _refuse_while_opening(self) -> None:
        self._open_stall_ticks += 1
        if self._open_stall_ticks > OPEN_STALL_WARN_TICKS and not self._open_stall_warned:
            self._open_stall_warned = True
            logger.warning(
                "gripper close refused for %d ticks: the jaw at position %.2f has not reached "
                "the open goal %.2f within open_deadband=%.2f (gripper units), and a grasp "
                "only starts from a jaw at its open goal (its effort baseline must be taken "
                "at rest). Is the jaw blocked, or open_pos beyond what it can reach? Lower "
                "the open request/open_pos or widen open_deadband.",
                self._open_stall_ticks,
                self._pos,
                self._last_sent,
                self.open_deadband,
            )
        return None

    def _warn_holding(self) -> None:
        if not self._holding_warned:
            self._holding_warned = True
            logger.warning(
                "gripper unreadable for %d ticks with an object in the jaw: holding goal %s "
                "with torque on (fault_code %d) until the samples come back or the request "
                "opens",
                self.consecutive_faults,
                self._last_sent,
                int(FaultCode.REJECTED_SAMPLE),
            )

    def _not_a_bound(self, request_pct: float) -> None:
        """A request above any strain bound (20 %) is not one: most likely a position (a
        leader arm, or a teleop in position mode, whose open reads as a wide bound). Held,
        and said once."""
        if not self._mode_warned:
            self._mode_warned = True
            logger.warning(
                "gripper.pos=%.3g is no strain bound (gripper_action_mode='epsilon' reads it as "
                "percent; the largest bound is %g %%): held. Is the teleop or policy sending "
                "positions? Use --robot.gripper_action_mode=position with a position teleop, "
                "or --teleop.gripper_mode=epsilon with dsgrasp_scripted",
                request_pct,
                EPSILON_MAX * 100.0,
            )
        return None
