"""Why a grasp stopped short of the law: one code per cause, recorded as a float in telemetry.

Before the contact latch a fault aborts the close (nothing is held yet: the jaw opens back to
where the close started and the gripper refuses to close again until the request has opened).
After the latch it holds the goal where it is: an object is in the jaw, and opening would drop
it. Only the `budget` hold law raises these; the paper's law and the fixed-force baselines keep
the paper's behaviour. A timeout (timeout_ticks closing ticks without a commit) is reported
by every law as `timed_out`, as in the paper, and aborts nothing: the net already stops a
close that never latches, and a slow teleop's approach is not a fault.
"""

from __future__ import annotations

from enum import IntEnum


class FaultCode(IntEnum):
    NONE = 0
    NO_LATCH = 1  # the approach used its whole travel budget without a contact latch
    EFFORT_SIGN = 2  # the effort moved against the squeeze: wrong effort_sign or a mirror
    STUCK_EFFORT = 3  # the effort repeated exactly for stuck_ticks ticks: a frozen reading
    BASELINE_SPREAD = 4  # the warm-up samples spread more than the calibrated noise allows
    BASELINE_LEVEL = 5  # the baseline is outside the calibrated rest level and allowance
    LATCH_GAP = 6  # the latch fired with the jaw wider than any declared object
    START_IN_CONTACT = 7  # the close started with the jaw at or inside the object's size
    REJECTED_SAMPLE = 8  # the sample was missing, NaN or infinite (held, never acted on)
    PUSH_FORCE = 9  # pushing the object used up epsilon with the jaw still wider than it
    HIDDEN_CONTACT = 10  # the jaw lagged its goal by a force no latch has read (tracking cue)

    @property
    def reason(self) -> str:
        return _REASONS[self]


_REASONS = {
    FaultCode.NONE: "no fault",
    FaultCode.NO_LATCH: "no contact latch within the close's travel budget",
    FaultCode.EFFORT_SIGN: (
        "the effort moved against the squeeze (check effort_sign: squeezing must raise it)"
    ),
    FaultCode.STUCK_EFFORT: "the effort reading repeated exactly: a frozen sensor",
    FaultCode.BASELINE_SPREAD: "the warm-up effort spread more than the calibrated noise allows",
    FaultCode.BASELINE_LEVEL: "the effort baseline is outside the calibrated rest level",
    FaultCode.LATCH_GAP: "the contact latch fired with the jaw wider than any declared object",
    FaultCode.START_IN_CONTACT: "the close started with the jaw at or inside the object's size",
    FaultCode.REJECTED_SAMPLE: "a missing, NaN or infinite sample",
    FaultCode.PUSH_FORCE: (
        "pushing the object used up epsilon with the jaw still wider than any declared object"
    ),
    FaultCode.HIDDEN_CONTACT: (
        "the jaw stopped following its goal with no contact latch: a contact the effort "
        "reading does not show"
    ),
}

# Codes that end a close before the latch (after the latch every code holds instead).
ABORTS = frozenset(
    {
        FaultCode.NO_LATCH,
        FaultCode.EFFORT_SIGN,
        FaultCode.STUCK_EFFORT,
        FaultCode.BASELINE_SPREAD,
        FaultCode.BASELINE_LEVEL,
        FaultCode.LATCH_GAP,
        FaultCode.PUSH_FORCE,
        FaultCode.HIDDEN_CONTACT,
    }
)
