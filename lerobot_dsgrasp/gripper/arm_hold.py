"""The arm's hold: while the held object reads a load from outside the jaw, the arm backs out.

Hold relief (control/relief.py) opens the jaw against a load the arm puts on the held object.
What it cannot take off is a load that does not go through the moving pad's squeeze: the
object shoved by one pad (a drag), pressed against the fixed pad, held by the pads' friction
against a press, wedged across a jaw it opened (docs/method.md section 6). Those come from
the arm's own goals, and the robot writes them. So from the tick relief reads the load
(`HoldRelief.loaded`: a window of estimates above epsilon by the certificate's margin, until a
whole window's upper bound is below it) the arm retraces its own path since the latch:

- first back to the goals last written before a reading within epsilon (the newest of the
  grasp's goals whose answering estimate, in relief's units, was at most epsilon; a rejected
  sample answers none): the pose before the load, with the offset its servos held the arm
  against gravity by (the measured pose would not do: a position servo whose goal is where it
  stands lets the arm's weight down onto the object);
- then, for as long as the load is still read, one written goal further back a tick, toward
  the pose the grasp latched at, whatever the policy or the teleoperator asks meanwhile.

When the load has eased the arm follows its requests again, but not back into the load: the
direction it was asked to go when the load was first read (the request less the pose it went
back to) becomes a barrier for the rest of the grasp, and the component of every later
request past the pose it backed out to along it is taken off. Moves across or away from it
pass as asked (a lift after a press, a release).

The cost: a reading that is not a squeeze (a stiff object read at k_min, one pad pushing a
loose cube) backs the arm out as it opens the jaw, and the barrier may then forbid the move
that was under way (a lift). `arm_hold: false` turns it off; without relief nothing reads a
load and it never acts. The gripper's goal is never touched here.
"""

from __future__ import annotations

import math

from lerobot_dsgrasp.gripper import telemetry as tm

# A request this close to the pose backed out to (in the joints' units, degrees or LeRobot's
# -100..100) gives no direction to bar: the retrace alone acts.
MIN_DIRECTION = 1e-6
# The grasp's written goals kept to retrace (30 s at 50 Hz; a longer hold keeps its last 30 s).
PATH_TICKS = 1500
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
        """A new grasp: no retrace, no barrier, no event, no path."""
        self._path: list[dict[str, float]] = []  # the arm goals written since the latch
        self._answers: list[float | None] = []  # the estimate that answered each of them
        self._back: int | None = None  # the path's index the arm is held at (None: free)
        self._asked: dict[str, float] = {}  # the request when the load was first read
        self._barriers: list[tuple[dict[str, float], dict[str, float]]] = []
        self.events = 0

    @property
    def stopped(self) -> bool:
        return self._back is not None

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
            if self._path or self._barriers or self.events:
                self.reset()  # the grasp ended: the arm is the requests' again
            return goals
        if self._back is None and self._answers and self._answers[-1] is None:
            self._answers[-1] = reading
        if loaded and self._path:
            if self._back is None:
                self._back = self._before_the_load(epsilon)
                self._asked = dict(goals)
                self.events += 1
            else:
                self._back = max(0, self._back - 1)  # still loaded: one written goal back
            return {**goals, **self._path[self._back]}
        if self._back is not None:
            self._resume()
        out = self._barred(goals)
        if len(self._path) >= PATH_TICKS:
            del self._path[0], self._answers[0]
        self._path.append({j: out[j] for j in self.joints if j in out})
        self._answers.append(None)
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
            k_lo = getattr(getattr(gate.ctrl, "relief", None), "k_lo", None)
            reading = float(s.r_hat) * (s.k_used / k_lo if k_lo else 1.0)
        return self.step(goals, holding=holding, loaded=loaded, reading=reading, epsilon=s.epsilon)

    def _before_the_load(self, epsilon: float | None) -> int:
        """The newest written goals a reading within epsilon answered (else the oldest)."""
        for i in range(len(self._path) - 1, -1, -1):
            r = self._answers[i]
            if r is not None and epsilon is not None and r <= epsilon:
                return i
        return 0

    def _resume(self) -> None:
        """The load eased: forget the path past where the arm backed out to, and bar the way
        the request went into the load from there."""
        back = self._back
        pose = self._path[back]
        del self._path[back + 1 :], self._answers[back + 1 :]
        self._back = None
        push = {j: self._asked[j] - pose[j] for j in pose if j in self._asked}
        norm = math.sqrt(sum(v * v for v in push.values()))
        if norm > MIN_DIRECTION:
            self._barriers.append((dict(pose), {j: v / norm for j, v in push.items()}))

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
            tm.ARM_HOLD: 1.0 if self._back is not None else 0.0,
            tm.ARM_HOLD_EVENTS: float(self.events),
        }
