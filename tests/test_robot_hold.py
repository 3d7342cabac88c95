"""LeRobot 0.7's command hold (`Robot.hold()`, what lerobot-rollout calls on a tick the policy
has no action for), on both robots, through LeRobot's own ThreadSafeRobot: the arm keeps its
goals and the gripper the controller's committed goal. Mid-close the jaw stops where it is and
the close resumes from there (no jump by the ticks it was held); with an object in the jaw the
hold goes on and the object stays held within the bound."""

from __future__ import annotations

from unittest import mock

import pytest
from lerobot.rollout.robot_wrapper import ThreadSafeRobot

from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.robots import (
    SO101Dsgrasp,
    SO101DsgraspConfig,
    SO101DsgraspSim,
    SO101DsgraspSimConfig,
)
from lerobot_dsgrasp.robots.fake_bus import BUS_CLASS, FakeFeetechBus, FaultInjector, attach

HELD_TICKS = 50


@pytest.fixture(params=["real", "sim"])
def robot(request, tmp_path):
    if request.param == "real":
        fake = FaultInjector(FakeFeetechBus())
        with mock.patch(BUS_CLASS) as bus_cls:
            robot = SO101Dsgrasp(
                SO101DsgraspConfig(port="/dev/fake", id="hold", calibration_dir=tmp_path)
            )
            attach(bus_cls, fake)
            robot.connect(calibrate=False)
    else:
        robot = SO101DsgraspSim(SO101DsgraspSimConfig(id="hold"))
        robot.connect()
        fake = FaultInjector(robot.guard.bus)
        robot.guard.bus = fake
    robot.recorded = fake  # every Goal_Position write that went through
    yield robot
    robot.disconnect()


def tick(robot, request: float) -> None:
    obs = robot.get_observation()
    arm = {f"{m}.pos": obs[f"{m}.pos"] for m in tm.MOTORS[:-1]}
    robot.send_action({**arm, "gripper.pos": request})


def close_until(robot, done) -> None:
    for _ in range(600):
        if done(robot.gate):
            return
        tick(robot, 0.0)
    raise AssertionError("the phase was never reached")


def held_writes(robot, wrapper) -> list[dict]:
    start = len(robot.recorded.writes)
    for _ in range(HELD_TICKS):
        robot.get_observation()
        wrapper.hold()
    return [values for _, values in robot.recorded.writes[start:]]


def test_both_robots_declare_command_hold_and_lerobot_picks_it(robot):
    wrapper = ThreadSafeRobot(robot)
    wrapper.configure_hold()
    assert wrapper.supports_hold and wrapper.supports_command_hold
    assert not robot.supports_position_hold and not robot.record_sent_action


def test_a_hold_mid_close_stops_the_jaw_and_the_close_resumes_without_a_jump(robot):
    wrapper = ThreadSafeRobot(robot)
    wrapper.configure_hold()
    close_until(robot, lambda g: g.active and g.ctrl.state.i0 is not None and not g.holding)
    gate = robot.gate
    committed = gate.telemetry()[tm.GRIPPER_GOAL]
    writes = held_writes(robot, wrapper)
    assert writes and all(set(w) == {"gripper"} for w in writes)  # the arm is not rewritten
    assert [w["gripper"] for w in writes] == [committed] * HELD_TICKS
    assert gate.active  # the grasp is still on
    cfg = robot.config.control
    per_tick = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s * gate.units_per_m
    tick(robot, 0.0)
    resumed = robot.recorded.writes[-1][1]["gripper"]
    # one tick's closing step at most (the goal grid's rounding on top), not HELD_TICKS of them
    assert committed - 1.5 * per_tick - 0.05 <= resumed <= committed + 1e-9


def test_a_hold_with_an_object_in_the_jaw_keeps_it_held_within_the_bound(robot):
    wrapper = ThreadSafeRobot(robot)
    wrapper.configure_hold()
    close_until(robot, lambda g: g.holding and g.ctrl.state.committed)
    committed = robot.gate.telemetry()[tm.GRIPPER_GOAL]
    writes = held_writes(robot, wrapper)
    assert all(w["gripper"] >= committed - 1e-9 for w in writes)  # never closer
    assert robot.gate.holding and robot.guard.n_faults == 0
    if isinstance(robot, SO101DsgraspSim):
        eps = robot.config.control.epsilon_pct / 100
        assert robot.telemetry[tm.TRUE_STRAIN] <= eps
