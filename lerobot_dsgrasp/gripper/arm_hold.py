"""The arm's hold: while the held object reads a load from outside the jaw, the arm stops.

Hold relief (control/relief.py) opens the jaw against a load the arm puts on the held object.
What it cannot take off is a load that does not go through the moving pad's squeeze: the
object shoved by one pad (a drag), pressed against the fixed pad, or held by the pads'
friction against a press (docs/method.md section 6). Those come from the arm's own goals, and
the robot writes them: so while relief reads the load (`HoldRelief.loaded`: a window of
estimates above epsilon by the certificate's margin, until a whole window's upper bound is
below it) the arm's goals are those of the pose it was measured at when the load was first
read, whatever the policy or the teleoperator asks. A position servo whose goal is where it
stands pushes with nothing but what holds it against gravity, so the press or the drag stops
within the servo's lag.

When the load has eased the arm follows its requests again, but not back into the load: the
direction it was asked to go beyond the stop pose when the load was read (the request less
the measured pose, what the servos were pressing with) becomes a barrier for the rest of the
grasp, and the component of every later request past the stop pose along it is taken off.
Moves across or away from it pass as asked (a lift after a press, a release).

The cost: a reading that is not a squeeze (a stiff object read at k_min, one pad pushing a
loose cube) stops the arm as it stops the jaw's hold, and the barrier may then forbid the
move that was under way (a lift). `arm_hold: false` turns it off; without relief nothing
reads a load and it never acts.
"""

from __future__ import annotations

import math
from collections import deque

from lerobot_dsgrasp.gripper import telemetry as tm

# A request this close to the measured pose (in the joints' units, degrees or LeRobot's
# -100..100) gives no direction to bar: the stop alone acts.
MIN_DIRECTION = 1e-6
# Arm goals kept per grasp to go back to (0.5 s at 50 Hz: longer than relief's window and the
# servo's lag, so the pose before a load building over a few ticks is among them).
HISTORY = 25
# Passes of the barriers' projections per tick (several barriers: alternate projections
# converge onto their intersection's side; three are plenty for a handful of planes).
PASSES = 3


class ArmHold:
    """One per robot (or processor step); `step()` once per action with the arm's goals."""

    def __init__(self, joints: tuple[str, ...], enabled: bool = True):
        self.joints = tuple(joints)
        self.enabled = enabled
        self.reset()

    def reset(self) -> None:
        """A new grasp: no stop, no barrier, no event, no history."""
        self._stop: dict[str, float] | None = None
        self._barriers: list[tuple[dict[str, float], dict[str, float]]] = []
        self._history: deque[tuple[dict[str, float], float | None]] = deque(maxlen=HISTORY)
        self.events = 0

    @property
    def stopped(self) -> bool:
        return self._stop is not None

    def step(
        self,
        goals: dict[str, float],
        *,
        holding: bool,
        loaded: bool,
        reading: float | None = None,
        epsilon: float | None = None,
    ) -> dict[str, float]:
        """The goals to write this tick (joint name -> value; keys other than the arm's
        joints pass as they are). `reading`: this tick's strain estimate, which answers the
        goals written last tick (None: no valid sample); `epsilon`: the bound it is read
        against."""
        if not self.enabled:
            return goals
        if not holding:
            if self._stop is not None or self._barriers or self.events or self._history:
                self.reset()  # the grasp ended: the arm is the requests' again
            return goals
        if self._history and self._history[-1][1] is None:
            self._history[-1] = (self._history[-1][0], reading)
        if loaded:
            if self._stop is None:
                self._begin_stop(goals, epsilon)
            out = goals if self._stop is None else {**goals, **self._stop}
        else:
            self._stop = None
            out = self._barred(goals)
        self._history.append(({j: out[j] for j in self.joints if j in out}, None))
        return out

    def follow(self, gate, goals: dict[str, float]) -> dict[str, float]:
        """`step` with the gate's grasp: holding once the latch fired, loaded while its hold
        relief reads a load (control/relief.py), the reading in relief's units (r_hat k /
        k_lo: the true strain's bound, a stiff object read at its stiffness bound)."""
        holding = gate.holding
        s = gate.ctrl.state
        loaded = holding and bool(getattr(s, "outside_load", False))
        reading = None
        if holding and not gate.sample_fault:
            relief = getattr(gate.ctrl, "relief", None)
            k_lo = getattr(relief, "k_lo", None)
            scale = s.k_used / k_lo if k_lo else 1.0
            reading = float(s.r_hat) * scale
        return self.step(goals, holding=holding, loaded=loaded, reading=reading, epsilon=s.epsilon)

    def _begin_stop(self, goals: dict[str, float], epsilon: float | None) -> None:
        """Back to the goals last written before a reading within epsilon (the newest such,
        else the oldest kept): the arm's pose before the load, with what the servos held it
        against gravity by; the request past them is the direction barred from then on."""
        if not self._history:
            return  # nothing written in this grasp yet: the requests go on (relief acts)
        stop = self._history[0][0]
        for written, reading in reversed(self._history):
            if reading is not None and epsilon is not None and reading <= epsilon:
                stop = written
                break
        if not stop:
            return
        self.events += 1
        self._stop = dict(stop)
        push = {j: goals[j] - stop[j] for j in stop if j in goals}
        norm = math.sqrt(sum(v * v for v in push.values()))
        if norm > MIN_DIRECTION:
            self._barriers.append((dict(stop), {j: v / norm for j, v in push.items()}))

    def _barred(self, goals: dict[str, float]) -> dict[str, float]:
        if not self._barriers:
            return goals
        out = dict(goals)
        for _ in range(PASSES if len(self._barriers) > 1 else 1):
            for pose, u in self._barriers:
                past = sum((out[j] - pose[j]) * u[j] for j in u if j in out)
                if past > 0.0:
                    for j in u:
                        if j in out:
                            out[j] -= past * u[j]
        return out

    def telemetry(self) -> dict[str, float]:
        return {
            tm.ARM_HOLD: 1.0 if self._stop is not None else 0.0,
            tm.ARM_HOLD_EVENTS: float(self.events),
        }
