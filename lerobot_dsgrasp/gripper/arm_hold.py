"""The arm's hold: while the held object reads a load from outside the jaw, the arm backs out.

Hold relief (control/relief.py) opens the jaw against a load the arm puts on the held object.
What it cannot take off is a load that does not go through the moving pad's squeeze: the
object shoved by one pad (a drag), pressed against the fixed pad, held by the pads' friction
against a press, wedged across a jaw it opened (docs/method.md section 6). Those come from
the arm's own goals, and the robot writes them. So from the tick a load is read until it is
read no more, the arm retraces the goals written since the latch. A load is read while relief
reads one (`HoldRelief.loaded`: a window of estimates above epsilon by the certificate's
margin, until a whole window's upper bound is below it) or while the mean of the last
`window` estimates (relief's window, in relief's units) is above epsilon itself: going back a
few ticks lets nothing go, so the arm acts on the reading's point estimate where the jaw waits
for confidence (an excess inside relief's margin, which no window clears in time at k_min,
would otherwise stay). Two more readings of the same window (`_read`): its mean above epsilon
and risen from the window before by Z_RISE sigmas of that rise (a load arriving inside those
2 sigma), and, the jaw and the arm still, a collapse of every estimate to under half the hold's
level: the object shoved into the fixed pad, which the servo's effort never feels, so the
moving pad leaving it is all the reading shows (docs/method.md section 6). The retrace:

- first back to the goals last written before a reading within epsilon (the newest of them
  whose answering estimate, in relief's units, was at most epsilon; a rejected sample answers
  none; the latch's own goals if none did): the pose before the load, with the offset its
  servos held the arm against gravity by (the measured pose would not do: a position servo
  whose goal is where it stands lets the arm's weight down onto the object);
- then, while the load is still read, one written goal further back a tick, at most
  `RETRACE_TICKS` past that pose, and there it stays while the load lasts, whatever the
  policy or the teleoperator asks meanwhile;
- a load still read `RELEASE_TICKS` after the arm began backing out (rejected samples count)
  is not one the backing out lowers (a reading that does not fall as the jaw opens: a drift,
  a torque on the jaw, a wedge): the arm is the requests' again, and the next retrace waits
  for this load to clear. A tick with a rejected sample (or no fresh one) holds the retrace
  where it is and starts none.

When the load has eased the arm follows its requests again, but not back into it: each joint
that carried a share of the push (the goals that would have been written less the pose before
the load, when the load was first read) may not go past that pose in that joint's direction,
for the rest of the grasp if relief itself read the load or it outlasted the window it was
read over, or it was a collapse, else for `UNCONFIRMED_BAR_TICKS` (the arm's lower trigger
also fires on noise at a hold near epsilon), after which it eases the way it barred at
EASE_PER_TICK, so a request held past it comes back in slowly, not in one step. Other
joints, and every joint's move away from the load, pass as asked (a lift after a press, a
release).

The cost: a reading that is not a squeeze (a stiff object read at k_min, one pad pushing a
loose cube) backs the arm out as it opens the jaw, and the barrier may then forbid the move
that was under way (a lift). `arm_hold: false` turns it off; without relief nothing reads a
load and it never acts. The gripper's goal is never touched here.
"""

from __future__ import annotations

import math

from lerobot_dsgrasp.control.state import Phase
from lerobot_dsgrasp.gripper import telemetry as tm

# The arm's own trigger: the mean of relief's window above epsilon by this many of its sigmas
# (relief's own z is 3.89 at the default risk). Lower acts sooner on a press inside relief's
# margin; the scripted grasp's hold sits 0.05-0.3 % below epsilon in r_hat at k_min, and at 0
# noise stopped 2 of its 3 probed lifts, at 1 it started one hold; 2 is the least that left
# them alone (docs/method.md section 6 has the rows).
Z_ARM = 2.0
# A barrier the arm's own trigger set (relief did not read the load, and it did not outlast the
# window) lasts this long after the retrace (1 s at 50 Hz): at a hold sitting near epsilon that
# trigger also fires on noise (10 times in a 20 s hold of one 35 mm cube), and such a barrier
# for the rest of the grasp would bar a teleoperator's lift.
UNCONFIRMED_BAR_TICKS = 50
# A lapsed barrier eases, not lifts: it moves the way it barred by this much a tick (the joints'
# units: 5 deg/s at 50 Hz in the simulation) until a request no longer meets it. Dropped at
# once, a policy's or script's request held past it stepped the arm back into the load in one
# tick (the wrist roll of docs/method.md section 6 met the cube again at 5.8 %); eased, a press
# resumed builds slower than the arm's trigger reads it.
EASE_PER_TICK = 0.1
# The estimates the arm's collapse test reads, in relief's windows: the hold's level is the
# highest window mean of all but the last, so a collapse spread over two windows is still one.
HISTORY_WINDOWS = 4
# The arm's rise test: the window's mean above epsilon and above the window's before it by
# this many sigmas of that difference (control/relief.py `rise_sigma`). A hold sits still, so
# a reading that jumps while the jaw does not is a load arriving; at k_min a press arriving
# inside the 2 sigma above epsilon kept the true strain above it a tick past the damage rule.
Z_RISE = 3.0
# A push smaller than this (in the joints' units, degrees or LeRobot's -100..100) gives no
# direction to bar: the retrace alone acts.
MIN_DIRECTION = 1e-6
# A joint whose share of the push's unit direction is at least this is barred past the pose
# before the load (a joint that barely moved into the load stays free).
BAR_SHARE = 0.25
# The grasp's written goals kept to retrace (30 s at 50 Hz; a longer hold keeps its last 30 s).
PATH_TICKS = 1500
# How far the retrace goes past the pose before the load (0.3 s of written goals at 50 Hz:
# past relief's window and the servo's lag, so the pose a load built over is undone).
RETRACE_TICKS = 15
# A load still read this long after the arm began backing out is not the arm's: the retrace's
# 15 ticks and 10 more, relief's window and the servo's lag twice over (0.5 s at 50 Hz). Held
# at 50, a cube wedged across the opened jaw (the walk-through's policy, docs/method.md
# section 6) stayed squeezed while the arm waited; the policy's own next moves freed it.
RELEASE_TICKS = RETRACE_TICKS + 10


class ArmHold:
    """One per robot (or processor step); `step()` once per action with the arm's goals."""

    def __init__(
        self, joints: tuple[str, ...], enabled: bool = True, window: int = 3, z: float = Z_ARM
    ):
        self.joints = tuple(joints)
        self.enabled = enabled
        self.window = window  # the estimates whose mean above epsilon is a load (relief's N)
        self.z = z  # how many of that mean's sigmas it must clear epsilon by
        self.sigma: float | None = None  # that mean's sigma (relief's, in its units)
        self.rise_sigma: float | None = None  # that mean less the window's before (None: off)
        self.reset()

    def reset(self) -> None:
        """A new grasp: no retrace, no barrier, no event, no path."""
        self._path: list[dict[str, float]] = []  # the arm goals in force, tick by tick
        self._answers: list[float | None] = []  # the estimate that answered each of them
        self._back: int | None = None  # the path's index the arm is held at (None: free)
        self._floor = 0  # the retrace goes no further back than this index
        self._ticks = 0  # ticks since the arm began backing out
        self._released = False  # a load the backing out did not lower: wait for it to clear
        self._recorded = False  # this tick's goals were appended to the path
        self._recent: list[float] = []  # the last HISTORY_WINDOWS `window`s of valid estimates
        self._scale: float | None = None  # the units of `_recent` (relief's scale)
        self._held = 0  # valid estimates in a row with the jaw held still (the rise test)
        self._quiet = 0  # valid estimates in a row with the jaw at its hold and the arm free
        # a collapse is read: half the hold's level before it (the readings' floor), kept
        # while the arm backs out
        self._band: float | None = None
        # (joint, pose, upward, the tick it expires or None): no goal past pose that way
        self._bars: list[tuple[str, float, bool, int | None]] = []
        self._pending: list[tuple[str, float, bool]] = []  # this retrace's barrier
        self._confirmed = False  # relief read this retrace's load, or it outlasted its window
        self._clock = 0  # held ticks in this grasp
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
        fault: bool = False,
        jaw_still: bool = True,
        jaw_held: bool = True,
    ) -> dict[str, float]:
        """The goals to write this tick (joint name -> value; keys other than the arm's
        joints pass as they are). `reading`: this tick's strain estimate, which answers the
        goals written last tick (None: no valid sample); `epsilon`: the bound it is read
        against; `fault`: no fresh valid sample this tick (`loaded` is then last tick's);
        `jaw_still`: relief holds the jaw at the hold's goal (an opening lowers the reading:
        the collapse test reads only estimates since the last); `jaw_held`: that, committed,
        and the hold law commanding nothing (the rise test reads only estimates since the
        jaw last moved, which would otherwise read its own squeeze as a load arriving)."""
        self._recorded = False
        if not self.enabled:
            return goals
        if not holding:
            if self._path or self._bars or self.events or self._recent or self._clock:
                self.reset()  # the grasp ended: the arm is the requests' again
            return goals
        self._clock += 1
        valid = reading is not None and math.isfinite(reading) and not fault
        if self._back is None and self._answers and self._answers[-1] is None:
            self._answers[-1] = reading if valid else None
        confirmed = loaded  # relief's own reading of a load, at its confidence
        if self._back is None:
            self._band = None  # a collapse is read afresh while the arm is free
        # the estimates in a row since the jaw (and the arm) last moved; the one read on the
        # tick it moved came before the move and is not one of them
        free = valid and self._back is None
        self._quiet = self._quiet + 1 if free and jaw_still else 0
        self._held = self._held + 1 if free and jaw_held else 0
        if valid and epsilon is not None:
            loaded = self._read(reading, epsilon) or loaded
            confirmed = confirmed or self._band is not None  # a collapse is no blip of noise
        if not loaded and not fault:
            self._released = False
        if self._back is not None:
            self._ticks += 1  # rejected samples count: a fault never holds the arm for good
            # a load that outlasts the window it was read over, the arm backing out, is no
            # blip of noise
            lasting = loaded and not fault and self._ticks > self.window
            self._confirmed = self._confirmed or confirmed or lasting
            if self._ticks >= RELEASE_TICKS:
                self._released = True
            elif loaded or fault:
                if not fault:
                    self._back = max(self._floor, self._back - 1)  # still loaded: further
                return self._barred({**goals, **self._path[self._back]}, requested=False)
            self._resume()
        elif loaded and not fault and not self._released and self._path:
            self._start(goals, epsilon)
            self._confirmed = confirmed
            return self._barred({**goals, **self._path[self._back]}, requested=False)
        return self._record(self._barred(goals))

    def _read(self, reading: float, epsilon: float) -> bool:
        """The arm's own tests of this estimate's window: its mean above epsilon by z sigma;
        above epsilon and risen from the window before it by Z_RISE sigmas of that rise; or
        (the jaw and the arm still for two windows at least) collapsed: every estimate under
        half the hold's level (the highest window mean of the still estimates before it,
        HISTORY_WINDOWS windows at most), the means
        Z_RISE sigmas apart. A hold whose reading collapses while nothing of the gripper's
        moved has the moving pad off the object: the arm shoves it into the fixed pad, which
        the servo's effort never feels (or it is slipping out), and the arm's going back puts
        it between the pads again. A collapse is read for the whole retrace (RETRACE_TICKS
        past the pose before it), and on until the window's mean is back at that level, less
        the Z_RISE sigmas."""
        n = self.window
        self._recent = [*self._recent, reading][-HISTORY_WINDOWS * n :]
        if len(self._recent) < n:
            return False
        now = self._recent[-n:]
        mean = sum(now) / n
        if mean > epsilon + self.z * (self.sigma or 0.0):
            return True
        if self._back is not None and self._band is not None:
            # the fixed pad's load is never read, so a reading back is no sign it is gone: the
            # whole retrace, and on while the moving pad is not back on the object as before
            recovered = mean >= 2.0 * self._band - Z_RISE * (self.rise_sigma or 0.0)
            return self._back > self._floor or not recovered
        quiet = min(self._quiet, len(self._recent))  # the estimates nothing of ours moved
        if self.rise_sigma is None or quiet < 2 * n:
            return False
        if mean > epsilon:
            if self._held < 2 * n:
                return False
            before = sum(self._recent[-2 * n : -n]) / n
            return mean - before > Z_RISE * self.rise_sigma
        past = self._recent[-quiet:-n]
        level = max(sum(past[i : i + n]) / n for i in range(len(past) - n + 1))
        if max(now) < level / 2 and level - mean > Z_RISE * self.rise_sigma:
            self._band = level / 2
            return True
        return False

    def follow(self, gate, goals: dict[str, float], observed: bool = True) -> dict[str, float]:
        """`step` with the gate's grasp: holding once the latch fired, loaded while its hold
        relief reads a load (control/relief.py), the reading in relief's units (r_hat k /
        k_lo: the true strain's bound, a stiff object read at its stiffness bound), the
        window relief's. `observed`: the gate saw a sample this tick (False: all is stale)."""
        holding = gate.holding
        s = gate.ctrl.state
        relief = getattr(gate.ctrl, "relief", None)
        fault = bool(gate.sample_fault) or not observed
        loaded = holding and relief is not None and bool(s.outside_load)
        reading = None
        if holding and relief is not None and not fault:  # no relief: nothing reads a load
            self.window, self.sigma = relief.cfg.window_ticks, gate.ctrl.relief_sigma()
            self.rise_sigma = gate.ctrl.relief_rise_sigma()
            scale = relief.scale(s.k_used)
            if scale != self._scale:  # relief read its stiffness bound: other units from here
                # (the tests need 2 windows of `_recent` again; `_held` counts ticks of a
                # still jaw, which no unit changes)
                self._recent, self._scale = [], scale
            reading = float(s.r_hat) * scale
        still = not getattr(s, "relief_m", 0.0)
        # committed, and the hold law moving the jaw no more than relief
        held = still and getattr(s, "phase", Phase.HOLD) == Phase.HOLD
        return self.step(
            goals,
            holding=holding,
            loaded=loaded,
            reading=reading,
            epsilon=s.epsilon,
            fault=fault,
            jaw_still=still,
            jaw_held=held and not getattr(s, "command", 0.0),
        )

    def note_written(self, written: dict[str, float]) -> None:
        """What the bus took this tick (after max_relative_target; {} on a failed write): the
        path keeps the goals in force on the arm, not the requests."""
        if not self._recorded:
            return  # retracing, or nothing recorded this tick
        self._recorded = False
        sent = {j: float(v) for j, v in written.items() if j in self.joints and math.isfinite(v)}
        if sent:  # a joint not written keeps the goal it had
            before = self._path[-2] if len(self._path) > 1 else {}
            self._path[-1] = {**before, **sent}
        else:
            del self._path[-1], self._answers[-1]  # nothing reached the arm this tick

    def _record(self, out: dict[str, float]) -> dict[str, float]:
        goals = {j: float(out[j]) for j in self.joints if j in out}
        goals = {j: v for j, v in goals.items() if math.isfinite(v)}
        if goals:
            if len(self._path) >= PATH_TICKS:
                del self._path[0], self._answers[0]
            # a joint this action left out keeps the goal it had
            self._path.append({**(self._path[-1] if self._path else {}), **goals})
            self._answers.append(None)
            self._recorded = True
        return out

    def _start(self, goals: dict[str, float], epsilon: float | None) -> None:
        """Back to the newest written goals a reading within epsilon answered (and, after a
        collapse, not under its floor; else the oldest kept, the latch's); the push from there
        is what the barrier will bar: what
        would have been written (the request barred), and what was written since."""
        i0 = 0
        for i in range(len(self._path) - 1, -1, -1):
            r = self._answers[i]
            within = r is not None and epsilon is not None and r <= epsilon
            if within and (self._band is None or r >= self._band):
                i0 = i
                break
        self.events += 1
        self._back, self._floor, self._ticks = i0, max(0, i0 - RETRACE_TICKS), 0
        pose, last, asked = self._path[i0], self._path[-1], self._barred(goals)
        push = {j: asked[j] - pose[j] for j in pose if j in asked and math.isfinite(asked[j])}
        norm = math.sqrt(sum(v * v for v in push.values()))
        if norm <= MIN_DIRECTION:  # the request asks nothing past the pose: what was written
            push = {j: last[j] - pose[j] for j in pose if j in last}
            norm = math.sqrt(sum(v * v for v in push.values()))
        self._pending = [
            (j, pose[j], v > 0.0)
            for j, v in push.items()
            if norm > MIN_DIRECTION and abs(v) >= BAR_SHARE * norm
        ]

    def _resume(self) -> None:
        """The load eased (or was let be): forget the path past where the arm backed out to,
        and bar the way in: for the grasp if the load was confirmed, else for
        UNCONFIRMED_BAR_TICKS (the arm's own, lower trigger also fires on noise at a hold near
        epsilon, and a barrier set by noise would bar a teleoperator's lift for good)."""
        back = self._back
        del self._path[back + 1 :], self._answers[back + 1 :]
        self._back = None
        expires = None if self._confirmed else self._clock + UNCONFIRMED_BAR_TICKS
        self._bars += [(*bar, expires) for bar in self._pending]
        self._pending, self._confirmed = [], False  # (`_band` clears on the next free tick)

    def _barred(self, goals: dict[str, float], requested: bool = True) -> dict[str, float]:
        """`goals` clamped to the barriers; `requested`: they are the requests (a lapsed
        barrier a request no longer meets is dropped), not a retraced pose."""
        now, kept, bounds = self._clock, [], {}
        for bar in self._bars:
            joint, at, upward, expires = bar
            if expires is not None and expires <= now:  # lapsed: easing the way it barred
                at += (1.0 if upward else -1.0) * EASE_PER_TICK * (now - expires)
                v = goals.get(joint)
                # a request that leaves the joint out keeps it (the next one may step in)
                met = v is None or not math.isfinite(v) or (v > at if upward else v < at)
                if requested and not met:
                    continue
            kept.append(bar)
            lo, hi = bounds.get(joint, (-math.inf, math.inf))
            # one that would cross a bound set the other way is not added (the first keeps its
            # side)
            if upward and at >= lo:
                hi = min(hi, at)
            elif not upward and at <= hi:
                lo = max(lo, at)
            bounds[joint] = (lo, hi)
        self._bars = kept
        out = dict(goals)
        for j, (lo, hi) in bounds.items():
            v = out.get(j)
            if v is not None and math.isfinite(v):
                out[j] = min(max(v, lo), hi)  # not past the pose before a load, that way
        return out

    def telemetry(self) -> dict[str, float]:
        return {
            tm.ARM_HOLD: 1.0 if self._back is not None else 0.0,
            tm.ARM_HOLD_EVENTS: float(self.events),
        }
