"""Every bus read and write a dsgrasp robot makes, guarded: faults are caught, counted, never
let a closing gripper goal through on their tick, and after `max_consecutive_faults` faulty
ticks in a row end in `BusFaultError`, unless an object is in the jaw, which then holds.

A tick (get_observation, then send_action) reads Present_Position (all joints), the
gripper's Present_Load and its Status register, with `max_relative_target` reads
Present_Position again just before the write (as LeRobot's SOFollower does), and writes
Goal_Position. Any of them can fail: the port raises (`PORT_ERRORS`: ConnectionError,
TimeoutError, serial.SerialException, any OSError, and the RuntimeError of a motor that refuses
the instruction) or returns a value that is not a reading (None, a string, a missing motor, NaN,
out of range). Then:

- a failed position read: the observation repeats the last good joint positions, flagged
  `dsgrasp.position_stale` = 1 for every joint, and the gripper sample is rejected (the gate
  holds; `dsgrasp.fault` = 1); before any good read there is nothing to repeat, so the read is
  retried up to max_consecutive_faults times, then BusFaultError;
- a failed effort read: the gripper sample is rejected (the gate holds);
- a failed re-read, or one a whole max_relative_target step away from this tick's
  observation (no joint moves that far in the milliseconds between them: a misread, which
  would drag the goal toward it): the goals are clipped around this tick's observation instead
  (joints without a fresh position are left out of the write), and the gripper gets no goal
  more closed than the one in force;
- a failed write: nothing is known to have reached the servos; the gate takes back this
  tick's goal (`GripperGate.hold_back`), so the next tick continues from the goal in force;
- an alarm in the gripper's Status register (overload, overheat, overcurrent, voltage, angle
  sensor): the tick is faulty like the others. LeRobot 0.7's `SerialMotorsBus` no longer raises
  for the alarm bits a Feetech reply carries (LeRobot 0.6 raised a RuntimeError, which landed
  here as a failed read), so the guard reads them from the register itself: one more round
  trip per tick, one byte. The arm joints' alarms are not read (SOFollower reads none either).

On a faulty tick the gripper goal written is never more closed than the goal in force.
`max_relative_target` never clips the gripper closed, and while the controller owns the
gripper (a grasp) it does not clip it at all: the controller bounds the goal's speed itself,
and a goal clipped toward a misread position would open or close the jaw on the misreading.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable
from numbers import Real
from typing import Any

from lerobot_dsgrasp.gripper.gate import GripperFaultError, GripperGate

logger = logging.getLogger(__name__)

# ConnectionError (SerialMotorsBus: the bus did not answer), TimeoutError and
# serial.SerialException (an IOError) are all OSErrors; SerialMotorsBus raises RuntimeError for
# a motor that refuses the instruction.
PORT_ERRORS = (OSError, RuntimeError)
GRIPPER = "gripper"
# The STS3215's Status register (address 65, one byte, read-only; rustypot's `status`): a bit
# per alarm the servo has raised, the bits of a Feetech reply's error byte (the SCServo SDK's
# ERRBIT_*). Bit 4 is unused.
STATUS_REGISTER = "Status"
STATUS_ALARMS = {
    0x01: "voltage",
    0x02: "angle",
    0x04: "overheat",
    0x08: "overcurrent",
    0x20: "overload",
}
_FAILED = object()  # a read that raised (already counted)


class BusFaultError(ConnectionError):
    """The bus failed max_consecutive_faults ticks in a row with nothing in the jaw."""


class BusGuard:
    """The tick's bus I/O for one robot; `bus` has LeRobot's sync_read / sync_write."""

    def __init__(
        self,
        bus: Any,
        motors: tuple[str, ...],
        gate: GripperGate,
        *,
        max_consecutive_faults: int,
        num_retry: int = 0,
        max_relative_target: float | dict[str, float] | None = None,
        plausible: Callable[[str, float], bool],
        max_abs_effort: float,
    ):
        self.bus = bus
        self.motors = motors
        self.gate = gate
        self.max_consecutive_faults = max_consecutive_faults
        self.num_retry = num_retry
        self.max_relative_target = max_relative_target
        self.plausible = plausible
        self.max_abs_effort = max_abs_effort
        self.counts: Counter[str] = Counter()  # "read Present_Load: TimeoutError" -> n
        self.consecutive = 0  # faulty ticks in a row
        self.tick_faulty = False
        self.last_fault = ""
        self.last_positions: dict[str, float] | None = None
        self.fresh: dict[str, float] | None = None  # this tick's good positions
        self.positions_stale = False
        self._holding_warned = False
        self._was_holding = False

    @property
    def n_faults(self) -> int:
        return sum(self.counts.values())

    def record(self, where: str, why: str) -> None:
        # the first fault of a burst is a warning; the rest of it is in the counts
        first = self.consecutive == 0 and not self.tick_faulty
        self.counts[f"{where}: {why.split(':')[0]}"] += 1
        self.tick_faulty = True
        self.last_fault = f"{where}: {why}"
        logger.log(logging.WARNING if first else logging.DEBUG, "bus fault (%s): %s", where, why)

    # -- reads -----------------------------------------------------------------------------
    def _read(self, register: str, motors) -> Any:
        try:
            return self.bus.sync_read(register, motors, num_retry=self.num_retry)
        except PORT_ERRORS as e:
            self.record(f"read {register}", f"{type(e).__name__}: {e}")
            return _FAILED

    def read_positions(self, register: str = "Present_Position") -> dict[str, float] | None:
        values = self._read(register, list(self.motors))
        if values is _FAILED:
            return None
        checked = self._positions(values)
        if isinstance(checked, str):
            self.record(f"read {register}", checked)
            return None
        return checked

    def _positions(self, values: Any) -> dict[str, float] | str:
        if not isinstance(values, dict):
            return f"not a reading per motor: {values!r}"
        out = {}
        for m in self.motors:
            if m not in values:
                return f"no value for {m}"
            v = values[m]
            if not _number(v) or not math.isfinite(v) or not self.plausible(m, float(v)):
                return f"implausible {m} position {v!r}"
            out[m] = float(v)
        return out

    def read_effort(self) -> float | None:
        values = self._read("Present_Load", GRIPPER)
        if values is _FAILED:
            return None
        v = values.get(GRIPPER) if isinstance(values, dict) else None
        if not _number(v) or not math.isfinite(v) or abs(v) > self.max_abs_effort:
            self.record("read Present_Load", f"implausible gripper load {v!r}")
            return None
        return float(v)

    def read_status(self) -> int | None:
        """The gripper's Status register; an alarm bit in it is a fault of this tick (None:
        unreadable, also a fault)."""
        values = self._read(STATUS_REGISTER, GRIPPER)
        if values is _FAILED:
            return None
        v = values.get(GRIPPER) if isinstance(values, dict) else None
        if not _number(v) or not 0 <= v <= 0xFF or v != int(v):
            self.record(f"read {STATUS_REGISTER}", f"not a status byte: {v!r}")
            return None
        status = int(v)
        alarms = [name for bit, name in STATUS_ALARMS.items() if status & bit]
        if alarms:
            self.record(
                f"read {STATUS_REGISTER}",
                f"gripper alarm {'+'.join(alarms)}: Status 0x{status:02x}",
            )
        return status

    def observe_positions(self) -> dict[str, float]:
        """This tick's joint positions, or the last good ones flagged stale."""
        self.begin_tick()
        positions = self.read_positions()
        while positions is None and self.last_positions is None:
            # nothing to repeat yet: retry, each attempt a fault
            if self.n_faults >= self.max_consecutive_faults:
                raise BusFaultError(
                    f"no joint position could be read in {self.n_faults} attempts (max_"
                    f"consecutive_faults={self.max_consecutive_faults}); last: {self.last_fault}"
                )
            positions = self.read_positions()
        self.fresh = positions
        self.positions_stale = positions is None
        if positions is not None:
            self.last_positions = positions
        return dict(self.last_positions)

    # -- the write -------------------------------------------------------------------------
    def command(self, request: float | None) -> float | None:
        """The gate's goal for this tick's request; a GripperFaultError it raises ends the
        tick (counted)."""
        try:
            return self.gate.command(request)
        except GripperFaultError:
            self.abandon_tick()
            raise

    def write_goals(self, goals: dict[str, float]) -> dict[str, float]:
        """Write Goal_Position (motor units); returns what was written ({} if the write
        failed). The gripper's goal, if any, is the gate's for this tick."""
        goals = dict(goals)
        if self.max_relative_target is not None and goals:
            goals = self._clip(goals)
        if GRIPPER in goals and self.tick_faulty and self._closes(goals[GRIPPER]):
            del goals[GRIPPER]  # never a closing goal on a faulty tick
            self.gate.hold_back()
        written = {}
        if goals:
            try:
                self.bus.sync_write("Goal_Position", goals)
                written = goals
            except PORT_ERRORS as e:
                self.record("write Goal_Position", f"{type(e).__name__}: {e}")
                self.gate.hold_back()
        if GRIPPER in written:
            self.gate.note_sent(float(written[GRIPPER]))
        self.end_tick()
        return written

    def hold(self) -> dict[str, float]:
        """LeRobot's command hold for this tick (`Robot.hold()`, no action): the arm's goals
        stay as last written (the servos keep them), the gripper gets the gate's
        `hold_goal()`, guarded as any write. Returns what was written."""
        goal = self.gate.hold_goal()
        return self.write_goals({} if goal is None else {GRIPPER: goal})

    def _closes(self, goal: float) -> bool:
        in_force = self.gate.goal_in_force
        if in_force is None:
            return True  # nothing in force: any goal may close the jaw
        return self.gate.close_dir * (goal - in_force) > 1e-9

    def _clip(self, goals: dict[str, float]) -> dict[str, float]:
        """LeRobot's max_relative_target around the re-read position (or this tick's, if the
        re-read fails); a motor without a position is left out of the write."""
        present = self.read_positions()
        if present is not None and self.fresh is not None:
            jumped = [
                m
                for m in goals
                if self._max_step(m) is not None
                and abs(present[m] - self.fresh[m]) > self._max_step(m)
            ]
            if jumped:  # moved more than a whole step since the observation: a misread
                m = jumped[0]
                self.record(
                    "read Present_Position",
                    f"re-read {m}={present[m]:.4g} is {present[m] - self.fresh[m]:+.4g} from "
                    f"this tick's {self.fresh[m]:.4g}, more than max_relative_target",
                )
                present = None
        reference = present if present is not None else self.fresh
        out = {}
        for m, goal in goals.items():
            step = self._max_step(m)
            if m == GRIPPER and self.gate.active:
                out[m] = goal  # the controller bounds its own speed
                continue
            if step is None:
                out[m] = goal
                continue
            if reference is None:
                continue
            clipped = min(max(goal, reference[m] - step), reference[m] + step)
            if m == GRIPPER and self.gate.close_dir * (clipped - goal) > 0:
                clipped = goal  # clipping never closes the jaw past its request
            out[m] = clipped
        return out

    def _max_step(self, motor: str) -> float | None:
        mrt = self.max_relative_target
        if isinstance(mrt, dict):
            return mrt.get(motor)
        return float(mrt)

    # -- ticks -----------------------------------------------------------------------------
    def begin_tick(self) -> None:
        if self.tick_faulty:  # the last tick ended without a send_action
            self.end_tick()

    def abandon_tick(self) -> None:
        """The tick ended in an error of its own (the gate's GripperFaultError): count it,
        raise nothing more."""
        self.consecutive = self.consecutive + 1 if self.tick_faulty else 0
        self.tick_faulty = False
        holding = self.gate.holding
        if self._was_holding and not holding and self.consecutive:
            self.consecutive = 1  # the object is out (an open request): count afresh
        self._was_holding = holding

    def end_tick(self) -> None:
        self.abandon_tick()
        if self.consecutive < self.max_consecutive_faults:
            self._holding_warned = False
            return
        if self.gate.holding:
            if not self._holding_warned:
                self._holding_warned = True
                logger.warning(
                    "bus faults on %d ticks in a row with an object in the jaw: the gripper "
                    "holds its goal with torque on and the robot keeps going (last: %s)",
                    self.consecutive,
                    self.last_fault,
                )
            return
        raise BusFaultError(
            f"bus faults on {self.consecutive} ticks in a row (max_consecutive_faults="
            f"{self.max_consecutive_faults}), nothing in the jaw; last: {self.last_fault}; "
            f"counted so far: {dict(self.counts)}"
        )


def _number(v: Any) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool)
