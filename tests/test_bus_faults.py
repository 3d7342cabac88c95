"""Bus faults never bypass the controller (issue 11): every read and write a robot makes, both
robots, with and without max_relative_target, every exception the port can raise and every
bad value it can return, in each phase (idle, closing, holding an object).

Per injected fault: no gripper goal more closed than the one in force is written on that tick,
the fault is counted, a failed position read is flagged for every joint. Per burst of
max_consecutive_faults faulty ticks: a named error when nothing is held, a held goal with the
gripper's torque on when something is. The real robot runs LeRobot's own SOFollower over the
register-level fake bus (robots/fake_bus.py); the simulated one reads its scene through
SimBus. FaultInjector wraps either bus.
"""

from __future__ import annotations

import dataclasses
import math
from unittest import mock

import pytest
import serial

from lerobot_dsgrasp.control import FaultCode
from lerobot_dsgrasp.control.tracking import TrackingConfig
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.config import hardware_control_defaults
from lerobot_dsgrasp.gripper.gate import GripperFaultError
from lerobot_dsgrasp.robots import (
    SO101Dsgrasp,
    SO101DsgraspConfig,
    SO101DsgraspSim,
    SO101DsgraspSimConfig,
)
from lerobot_dsgrasp.robots.bus_guard import BusFaultError
from lerobot_dsgrasp.robots.fake_bus import (
    BUS_CLASS,
    PASS,
    BadValue,
    FakeFeetechBus,
    FaultInjector,
    ScriptedGripper,
    attach,
)

BUS = BUS_CLASS
MOTORS = tm.MOTORS
N = 4  # max_consecutive_faults of the rigs

EXCEPTIONS = {
    "ConnectionError": lambda: ConnectionError("Failed to sync read after 3 tries"),
    "TimeoutError": lambda: TimeoutError("read timed out"),
    "SerialException": lambda: serial.SerialException("device reports readiness but no data"),
    "OSError": lambda: OSError(5, "Input/output error"),
    "RuntimeError": lambda: RuntimeError("[RxPacketError] Overload error!"),
}
GOOD_ARM = dict.fromkeys(MOTORS[:-1], 0.0)
BAD_VALUES = {
    "Present_Position": {
        "None": None,
        "str": "garbage",
        "missing gripper": dict(GOOD_ARM),
        "gripper None": {**GOOD_ARM, "gripper": None},
        "gripper str": {**GOOD_ARM, "gripper": "30"},
        "gripper NaN": {**GOOD_ARM, "gripper": math.nan},
        "gripper out of range": {**GOOD_ARM, "gripper": 4000.0},
        "joint inf": {**GOOD_ARM, "elbow_flex": math.inf, "gripper": 30.0},
    },
    "Present_Load": {
        "None": None,
        "str": "garbage",
        "missing gripper": {},
        "gripper None": {"gripper": None},
        "gripper str": {"gripper": "12"},
        "gripper NaN": {"gripper": math.nan},
        "gripper out of range": {"gripper": 1500.0},
    },
    # The gripper's Status byte: an alarm bit is a fault (LeRobot 0.7 no longer raises for it)
    "Status": {
        "overload": {"gripper": 0x20},
        "overheat+overcurrent": {"gripper": 0x0C},
        "None": None,
        "missing gripper": {},
        "gripper str": {"gripper": "0"},
        "gripper NaN": {"gripper": math.nan},
        "not a byte": {"gripper": 300},
    },
}


class Rig:
    """A connected robot whose bus is wrapped by a FaultInjector; one tick = observe + act."""

    def __init__(self, kind: str, mrt: float | None, tmp_path, **cfg):
        self.kind = kind
        if kind == "real":
            # The scripted gripper's load is not its position error times the STS3215 gain
            # the real robot declares (load_per_unit, compliance), so the tracking cue would
            # read its squeeze as a hidden contact (HIDDEN_CONTACT, control/tracking.py) once
            # the fault scenarios have walked the jaw onto the object; this file is about the
            # bus, not that cue (tests/test_control_tracking.py), which is off here.
            cfg.setdefault(
                "control",
                dataclasses.replace(hardware_control_defaults(), tracking=TrackingConfig()),
            )
            fake = FakeFeetechBus(gripper=ScriptedGripper())
            self.injector = FaultInjector(fake)
            with mock.patch(BUS) as bus_cls:
                self.robot = SO101Dsgrasp(
                    SO101DsgraspConfig(
                        port="/dev/fake",
                        id="faults",
                        calibration_dir=tmp_path,
                        max_relative_target=mrt,
                        max_consecutive_faults=N,
                        **cfg,
                    )
                )
                attach(bus_cls, self.injector)
                self.robot.connect(calibrate=False)
            self.fake, self.open_request = fake, 40.0
        else:
            self.robot = SO101DsgraspSim(
                SO101DsgraspSimConfig(max_relative_target=mrt, max_consecutive_faults=N, **cfg)
            )
            self.robot.connect()
            self.injector = FaultInjector(self.robot.guard.bus)
            self.robot.guard.bus = self.injector
            self.open_request = 36.0

    def tick(self, request: float) -> tuple[dict, list[float]]:
        start = len(self.injector.writes)
        obs = self.robot.get_observation()
        arm = {f"{m}.pos": obs[f"{m}.pos"] for m in MOTORS[:-1]}  # the arm stays where it is
        self.robot.send_action({**arm, "gripper.pos": request})
        goals = [v["gripper"] for _, v in self.injector.writes[start:] if "gripper" in v]
        return {**obs, **self.robot.telemetry}, goals  # telemetry: the sidecar's columns

    def goal_in_force(self) -> float | None:
        goals = [v["gripper"] for _, v in self.injector.writes if "gripper" in v]
        return goals[-1] if goals else None

    def reach(self, phase: str) -> float:
        """Drive the gripper into `phase`; returns the request that keeps it there."""
        gate = self.robot.gate
        if phase == "idle":
            settled = 0
            for _ in range(300):
                self.tick(self.open_request)
                settled = settled + 1 if not gate.active and not gate._still_opening() else 0
                if settled >= 25:  # the jaw at rest at its open goal
                    break
            return self.open_request
        if phase == "closing" and (gate.holding or not gate.active):
            self.reach("idle")
        for _ in range(600):
            if (phase == "closing" and gate.active and gate.ctrl.state.i0 is not None) or (
                phase == "holding" and gate.holding and gate.ctrl.state.committed
            ):
                return 0.0
            self.tick(0.0)
        raise AssertionError(f"{self.kind}: could not reach {phase}")


def calls(mrt):
    out = [
        ("read", "Present_Position", "observation"),
        ("read", "Present_Load", "observation"),
        ("read", "Status", "observation"),
    ]
    if mrt is not None:
        out.append(("read", "Present_Position", "re-read"))
    out.append(("write", "Goal_Position", "write"))
    return out


def one_tick(where: str, register: str, mrt, fault) -> list:
    """The injector entries that make one tick's `where` call faulty: with max_relative_target
    a tick reads Present_Position twice (the observation, then the re-read)."""
    if register != "Present_Position" or mrt is None:
        return [fault]
    return [PASS, fault] if where == "re-read" else [fault, PASS]


def faults(register: str, op: str):
    yield from ((name, make) for name, make in EXCEPTIONS.items())
    if op == "read":
        for name, value in BAD_VALUES[register].items():
            yield name, (lambda v=value: BadValue(v))


@pytest.fixture(params=["real", "sim"])
def kind(request):
    return request.param


@pytest.mark.parametrize("mrt", [None, 5.0], ids=["mrt_none", "mrt_5"])
@pytest.mark.parametrize("phase", ["idle", "closing", "holding"])
def test_one_faulty_tick_never_closes_is_counted_and_flagged(kind, mrt, phase, tmp_path):
    rig = Rig(kind, mrt, tmp_path)
    robot = rig.robot
    scenarios = 0
    for op, register, where in calls(mrt):
        for name, make in faults(register, op):
            request = rig.reach(phase)
            held_before = robot.gate.holding
            in_force, counted = rig.goal_in_force(), robot.guard.n_faults
            rig.injector.script(op, register, *one_tick(where, register, mrt, make()))
            obs, goals = rig.tick(request)
            label = f"{kind} {phase} {where} {register} {name}"
            assert rig.injector.pending() == 0, label
            # no gripper goal more closed (lower) than the one in force on the faulty tick
            assert all(g >= in_force - 1e-9 for g in goals), (label, in_force, goals)
            assert robot.guard.n_faults == counted + 1, label
            if where == "observation" and register == "Present_Position":
                assert obs[tm.POSITION_STALE] == 1.0 and obs[tm.FAULT] == 1.0, label
                assert set(obs) >= {f"{m}.pos" for m in MOTORS}
            if where == "observation" and register == "Present_Load":
                assert obs[tm.FAULT] == 1.0 and obs[tm.POSITION_STALE] == 0.0, label
            if register == "Status":  # the sample itself was good: kept, the tick still faulty
                assert obs[tm.FAULT] == 0.0 and obs[tm.POSITION_STALE] == 0.0, label
            if held_before:
                assert robot.gate.holding, label  # a fault never lets go of the object
            scenarios += 1
            rig.tick(request)  # a clean tick
    assert scenarios == sum(len(list(faults(r, o))) for o, r, _ in calls(mrt))


def test_a_glitched_re_read_never_moves_the_gripper_toward_closed(kind, tmp_path):
    """LeRobot's own path wrote gripper goal 5.0 while the controller held at 28.67 when the
    re-read inside send_action read 0 (max_relative_target clips around it). A re-read a
    whole step away from this tick's observation is a misread, counted; the goals are clipped
    around the observation instead."""
    rig = Rig(kind, 5.0, tmp_path)
    for phase in ("idle", "holding"):
        request = rig.reach(phase)
        in_force, counted = rig.goal_in_force(), rig.robot.guard.n_faults
        arm = {m: rig.robot.guard.last_positions[m] for m in MOTORS[:-1]}
        for glitch in (0.0, -4.0):
            rig.injector.script(
                "read", "Present_Position", PASS, BadValue({**arm, "gripper": glitch})
            )
            _, goals = rig.tick(request)
            assert goals and all(g >= in_force - 1e-9 for g in goals), (phase, goals)
        assert rig.robot.guard.n_faults == counted + 2


@pytest.mark.parametrize("mrt", [None, 5.0], ids=["mrt_none", "mrt_5"])
@pytest.mark.parametrize("phase", ["idle", "closing"])
def test_faults_in_a_row_end_in_a_named_error_when_nothing_is_held(kind, mrt, phase, tmp_path):
    for op, register, where in calls(mrt):
        for fault in (EXCEPTIONS["TimeoutError"], lambda: BadValue(None)):
            if op == "write" and not isinstance(fault(), BaseException):
                continue
            rig = Rig(kind, mrt, tmp_path)
            request = rig.reach(phase)
            for _ in range(N):
                rig.injector.script(op, register, *one_tick(where, register, mrt, fault()))
            with pytest.raises((BusFaultError, GripperFaultError)) as err:
                for _ in range(N):
                    rig.tick(request)
            assert str(N) in str(err.value), (phase, where, str(err.value))
            assert rig.robot.guard.n_faults >= N - 1


@pytest.mark.parametrize("mrt", [None, 5.0], ids=["mrt_none", "mrt_5"])
def test_with_an_object_held_faults_hold_the_goal_and_never_raise(kind, mrt, tmp_path):
    for op, register, where in calls(mrt):
        rig = Rig(kind, mrt, tmp_path)
        request = rig.reach("holding")
        in_force = rig.goal_in_force()
        for _ in range(3 * N):
            rig.injector.script(op, register, *one_tick(where, register, mrt, ConnectionError("x")))
        for _ in range(3 * N):
            obs, goals = rig.tick(request)
            assert all(g >= in_force - 1e-9 for g in goals), (where, goals)
        assert rig.robot.gate.holding and rig.robot.guard.n_faults >= 3 * N
        if where == "observation" and register != "Status":
            assert obs[tm.FAULT_CODE] == float(FaultCode.REJECTED_SAMPLE)  # held while it lasts
        for _ in range(5):  # the bus comes back: still holding, no jump
            _, goals = rig.tick(request)
        assert rig.robot.gate.holding and rig.robot.guard.consecutive == 0


@pytest.mark.parametrize("phase", ["closing", "holding"])
def test_an_overload_in_the_servo_status_register_is_a_bus_fault(phase, tmp_path):
    """The fake servo raises its overload bit (Status 0x20, as an STS3215 stalled against its
    torque limit reports it) and keeps it: every tick is a counted fault, named, and no gripper
    goal closes further; with nothing held the burst ends in BusFaultError, with an object held
    the goal holds; once the bit clears the ticks are clean."""
    rig = Rig("real", None, tmp_path)
    request = rig.reach(phase)
    in_force, counted = rig.goal_in_force(), rig.robot.guard.n_faults
    rig.fake.status = 0x20
    ticks = 3 * N if phase == "holding" else N - 1
    for _ in range(ticks):
        _, goals = rig.tick(request)
        assert all(g >= in_force - 1e-9 for g in goals), (phase, in_force, goals)
    guard = rig.robot.guard
    assert guard.n_faults == counted + ticks
    assert guard.counts["read Status: gripper alarm overload"] == ticks
    assert "Status 0x20" in guard.last_fault
    if phase == "closing":
        with pytest.raises(BusFaultError, match="overload"):
            rig.tick(request)
        return
    assert rig.robot.gate.holding and rig.robot.telemetry[tm.BUS_FAULTS] == guard.n_faults
    rig.fake.status = 0
    for _ in range(3):
        rig.tick(request)
    assert guard.n_faults == counted + ticks and guard.consecutive == 0
    assert rig.robot.gate.holding


def test_disconnect_keeps_the_gripper_torque_while_it_holds(tmp_path):
    rig = Rig("real", None, tmp_path)
    rig.reach("holding")
    before = len(rig.fake.writes)
    rig.robot.disconnect()
    torque_off = {m for name, m, v in rig.fake.writes[before:] if name == "Torque_Enable" and not v}
    assert torque_off == set(MOTORS[:-1])  # the arm as disable_torque_on_disconnect asks
    rig = Rig("real", None, tmp_path)
    rig.reach("idle")
    before = len(rig.fake.writes)
    rig.robot.disconnect()
    torque_off = {m for name, m, v in rig.fake.writes[before:] if name == "Torque_Enable" and not v}
    assert torque_off == set(MOTORS)  # nothing held: LeRobot's own disconnect


def test_a_position_read_fault_before_any_observation_is_retried_then_named(tmp_path):
    rig = Rig("real", None, tmp_path)
    rig2 = Rig("real", None, tmp_path)
    rig2.injector.script("read", "Present_Position", OSError(5, "EIO"))
    rig2.robot.get_observation()  # retried in place: the second read is good
    obs = rig2.robot.telemetry
    assert obs[tm.POSITION_STALE] == 0.0 and rig2.robot.guard.n_faults == 1
    rig.injector.script("read", "Present_Position", *[OSError(5, "EIO")] * N)
    with pytest.raises(BusFaultError, match=f"no joint position could be read in {N}"):
        rig.robot.get_observation()


def test_a_nan_arm_action_leaves_that_joint_alone(tmp_path):
    rig = Rig("real", None, tmp_path)
    rig.tick(rig.open_request)
    rig.robot.get_observation()
    sent = rig.robot.send_action({"elbow_flex.pos": math.nan, "shoulder_pan.pos": 3.0})
    assert "elbow_flex.pos" not in sent and sent["shoulder_pan.pos"] == 3.0
    assert rig.injector.writes[-1][1] == {"shoulder_pan": 3.0}


def test_controller_off_passes_requests_but_never_a_close_on_a_faulty_tick(kind, tmp_path):
    rig = Rig(kind, None, tmp_path, controller="off")
    rig.reach("idle")
    in_force = rig.goal_in_force()
    rig.injector.script("read", "Present_Load", TimeoutError("x"))
    _, goals = rig.tick(in_force - 5.0)  # a leader closing by 5 units on a faulty tick
    assert goals == [in_force]
    _, goals = rig.tick(in_force - 5.0)  # readable again: the request passes
    assert goals == [pytest.approx(in_force - 5.0, abs=0.02)]


def test_a_per_motor_max_relative_target_clips_only_the_motors_it_names(tmp_path, caplog):
    rig = Rig("real", {"shoulder_pan": 2.0}, tmp_path)
    rig.tick(rig.open_request)
    rig.robot.get_observation()
    sent = rig.robot.send_action({"shoulder_pan.pos": 30.0, "elbow_flex.pos": 30.0})
    assert sent == {"shoulder_pan.pos": 2.0, "elbow_flex.pos": 30.0}
    # a burst of faults is one warning, not one per tick
    with caplog.at_level("WARNING", logger="lerobot_dsgrasp.robots.bus_guard"):
        for _ in range(N - 1):
            rig.injector.script("read", "Present_Load", TimeoutError("x"))
            rig.tick(rig.open_request)
    assert sum("bus fault" in r.getMessage() for r in caplog.records) == 1


@pytest.mark.parametrize("wrong", ["zero", "sign flipped", "+700 in the baseline"])
def test_in_range_wrong_loads_never_squeeze_past_the_bound(wrong, tmp_path):
    """Loads the bus can return that no check can tell from a reading (in range, finite): the
    budget law's geometric cap and the median baseline keep the squeeze within the bound,
    eps * k_min * D * alpha above the rest load (the issue measured 13 % over it, and 122.9
    against 53.3 allowed, on the earlier code)."""
    rig = Rig("real", None, tmp_path)
    fake, cfg = rig.fake, rig.robot.config.control
    allowed = cfg.epsilon_pct / 100 * cfg.k_min_n_per_m * cfg.diameter_mm * 1e-3 * cfg.alpha
    if wrong == "+700 in the baseline":
        rig.tick(0.0)
        rig.injector.script("read", "Present_Load", BadValue({"gripper": fake.load() + 700.0}))
    else:
        rig.reach("holding")
        for _ in range(6):
            value = 0.0 if wrong == "zero" else -fake.load()
            rig.injector.script("read", "Present_Load", BadValue({"gripper": value}))
            rig.tick(0.0)
    for _ in range(400):
        rig.tick(0.0)
    assert rig.robot.gate.holding
    assert fake.load() - fake.gripper.baseline_load <= allowed + 1.0


def test_a_calibration_dir_given_as_text_is_a_path(tmp_path):
    with mock.patch(BUS):
        robot = SO101Dsgrasp(SO101DsgraspConfig(port="/dev/fake", calibration_dir=str(tmp_path)))
    assert robot.calibration_dir == tmp_path
