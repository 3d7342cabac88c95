"""A register-level stand-in for the SO-101's bus (LeRobot's `SerialMotorsBus` driving
STS3215 servos), for tests and benchmarks.

It answers `sync_read` by register (Present_Position in LeRobot's normalised units, the
gripper's signed Present_Load, its Present_Current, Present_Temperature and Status byte)
and records every `sync_write`/`write`, with a scripted gripper: the jaw follows its goal
until it meets an object at `contact_pos`; past that the goal squeezes, and the load rises
with the squeeze (a position-mode servo's force grows with its position error). Faults can
be scripted per register.

Used with `unittest.mock.patch(BUS_CLASS)`, the class SOFollower builds, as LeRobot's own
tests mock the bus; see `attach`.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

from lerobot_dsgrasp.gripper.telemetry import MOTORS

# What SOFollower builds its bus from (LeRobot 0.7: `SerialMotorsBus`, on rustypot).
BUS_CLASS = "lerobot.robots.so_follower.so_follower.SerialMotorsBus"


@dataclass
class ScriptedGripper:
    """Object at contact_pos (gripper units; closing lowers the position)."""

    start_pos: float = 36.0
    contact_pos: float | None = 30.0
    baseline_load: float = 4.0
    # load units per gripper unit of goal past contact
    load_per_unit: float = 40.0
    # fraction of the squeeze the jaw actually travels (the rest is servo position error)
    compliance: float = 0.3
    # None: the jaw is at its goal by the next read; else it moves at most this many gripper
    # units per goal write (a slow servo)
    slew_per_write: float | None = None
    # A real Present_Load reading is never perfectly still: a -1/0/+1 unit pattern, so an
    # exact repeat (what a frozen sensor does) only comes from a fault a test injects.
    jitter: float = 1.0
    # Present_Current units (6.5 mA) per load unit: a stall at Max_Torque_Limit 500 draws
    # about 1.25 A (sim/drive.py), 192 units
    current_per_load: float = 0.385
    temperature_c: float = 31.0


@dataclass
class FakeFeetechBus:
    gripper: ScriptedGripper = field(default_factory=ScriptedGripper)
    is_connected: bool = False
    writes: list[tuple[str, str, float]] = field(default_factory=list)
    gripper_goals: list[float] = field(default_factory=list)
    # number of upcoming reads of each register that raise ConnectionError
    fail_next: dict[str, int] = field(default_factory=dict)
    # a value the next Present_Load read returns instead of the plant's
    bad_load: list[float] = field(default_factory=list)
    # the gripper's Status byte (0: no alarm; 0x20 overload, ...), what every read returns
    status: int = 0
    n_reads: int = 0
    n_load_reads: int = 0

    def __post_init__(self) -> None:
        self.pos = dict.fromkeys(MOTORS, 0.0)
        self.pos["gripper"] = self.gripper.start_pos
        self.goal = dict(self.pos)

    # -- the bus API the follower uses ---------------------------------------------------------
    def connect(self, *args, **kwargs) -> None:
        self.is_connected = True

    def disconnect(self, disable_torque: bool = True, *args, **kwargs) -> None:
        if disable_torque:
            self.disable_torque()
        self.is_connected = False

    def sync_read(self, data_name, motors=None, *, normalize=True, num_retry=0):
        self.n_reads += 1
        if self.fail_next.get(data_name, 0) > 0:
            self.fail_next[data_name] -= 1
            raise ConnectionError(f"Failed to sync read '{data_name}' after {num_retry + 1} tries.")
        names = (
            list(MOTORS) if motors is None else ([motors] if isinstance(motors, str) else motors)
        )
        if data_name == "Present_Position":
            return {m: self.pos[m] for m in names}
        if data_name == "Present_Load":
            self.n_load_reads += 1
            if self.bad_load:
                return {"gripper": self.bad_load.pop(0)}
            return {"gripper": self.load()}
        if data_name == "Present_Current":
            return {"gripper": round(self.gripper.current_per_load * abs(self.load()))}
        if data_name == "Present_Temperature":
            return {"gripper": round(self.gripper.temperature_c)}
        if data_name == "Status":
            return {"gripper": self.status}
        raise KeyError(data_name)

    def sync_write(self, data_name, values, *, normalize=True, num_retry=0) -> None:
        if data_name != "Goal_Position":
            return
        self.goal.update(values)
        for m, v in values.items():
            if m != "gripper":
                self.pos[m] = v
        if "gripper" in values:
            self.gripper_goals.append(values["gripper"])
            target = self._jaw_pos(values["gripper"])
            step = self.gripper.slew_per_write
            if step is not None:
                now = self.pos["gripper"]
                target = now + max(-step, min(step, target - now))
            self.pos["gripper"] = target

    def write(self, data_name, motor, value, *, normalize=True, num_retry=0) -> None:
        self.writes.append((data_name, motor, value))

    def disable_torque(self, motors=None, num_retry=0) -> None:
        names = [motors] if isinstance(motors, str) else list(motors or MOTORS)
        for m in names:
            self.write("Torque_Enable", m, 0)

    @contextmanager
    def torque_disabled(self, motors=None):
        # As SerialMotorsBus on a Feetech servo: disabling torque also clears Lock, so EPROM
        # writes stick.
        names = [motors] if isinstance(motors, str) else list(motors or MOTORS)
        for m in names:
            self.write("Torque_Enable", m, 0)
            self.write("Lock", m, 0)
        try:
            yield
        finally:
            for m in names:
                self.write("Torque_Enable", m, 1)
                self.write("Lock", m, 1)

    # -- the scripted gripper ------------------------------------------------------------------
    def squeeze(self) -> float:
        g = self.gripper
        if g.contact_pos is None:
            return 0.0
        return max(0.0, g.contact_pos - self.goal["gripper"])

    def load(self) -> float:
        jitter = self.gripper.jitter * (self.n_load_reads % 3 - 1)
        return self.gripper.baseline_load + self.gripper.load_per_unit * self.squeeze() + jitter

    def _jaw_pos(self, goal: float) -> float:
        g = self.gripper
        if g.contact_pos is None or goal >= g.contact_pos:
            return goal
        return g.contact_pos - g.compliance * (g.contact_pos - goal)


PASS = object()  # a FaultInjector entry that lets one call through


@dataclass(frozen=True)
class BadValue:
    """A read that returns `value` (the whole sync_read result) instead of the bus's."""

    value: object


class FaultInjector:
    """Any bus with LeRobot's sync_read / sync_write, with faults scripted per call.

    `script(op, register, *entries)` queues entries for the next calls of `op` ("read" or
    "write") on `register`: an exception instance is raised, a BadValue is returned (reads),
    PASS lets the call through. Every other attribute is the wrapped bus's.
    """

    def __init__(self, bus):
        self._bus = bus
        self._script: dict[tuple[str, str], list] = {}
        self.injected = 0  # faults raised or returned so far
        self.writes: list[tuple[str, dict]] = []  # the sync_writes that went through

    def script(self, op: str, register: str, *entries) -> None:
        self._script.setdefault((op, register), []).extend(entries)

    def pending(self) -> int:
        return sum(1 for q in self._script.values() for e in q if e is not PASS)

    def _next(self, op: str, register: str):
        queue = self._script.get((op, register))
        if not queue:
            return PASS
        entry = queue.pop(0)
        if entry is not PASS:
            self.injected += 1
        return entry

    def sync_read(self, data_name, motors=None, **kwargs):
        entry = self._next("read", data_name)
        if isinstance(entry, BaseException):
            raise entry
        if isinstance(entry, BadValue):
            return entry.value
        return self._bus.sync_read(data_name, motors, **kwargs)

    def sync_write(self, data_name, values, **kwargs):
        entry = self._next("write", data_name)
        if isinstance(entry, BaseException):
            raise entry
        out = self._bus.sync_write(data_name, values, **kwargs)
        self.writes.append((data_name, dict(values)))
        return out

    def __getattr__(self, name):
        return getattr(self._bus, name)


def attach(mock_bus_cls, fake: FakeFeetechBus):
    """Route a patched bus class's (BUS_CLASS) instance to `fake`; returns the mock instance.

    Call after the robot is constructed (the follower passes its motor table then).
    """
    bus = mock_bus_cls.return_value
    bus.motors = mock_bus_cls.call_args.kwargs["motors"]
    bus.is_connected = False
    bus.is_calibrated = True

    def _connect(*args, **kwargs):
        fake.connect()
        bus.is_connected = True

    def _disconnect(*args, **kwargs):
        fake.disconnect(*args, **kwargs)
        bus.is_connected = False

    bus.connect.side_effect = _connect
    bus.disconnect.side_effect = _disconnect
    bus.sync_read.side_effect = fake.sync_read
    bus.sync_write.side_effect = fake.sync_write
    bus.write.side_effect = fake.write
    bus.torque_disabled.side_effect = fake.torque_disabled
    bus.disable_torque.side_effect = fake.disable_torque
    return bus
