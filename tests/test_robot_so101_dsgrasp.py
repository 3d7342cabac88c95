"""The real-robot type against a mocked SerialMotorsBus (no hardware): what goal positions
reach the bus for a scripted contact, an open, and read faults."""

from __future__ import annotations

import json
from unittest import mock

import pytest

from lerobot_dsgrasp.gripper.gate import GripperFaultError
from lerobot_dsgrasp.robots import SO101Dsgrasp, SO101DsgraspConfig
from lerobot_dsgrasp.robots.fake_bus import BUS_CLASS, FakeFeetechBus, ScriptedGripper, attach

BUS = BUS_CLASS
ARM = {f"{m}.pos": 0.0 for m in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex")}
ARM["wrist_roll.pos"] = 0.0


def action(gripper: float) -> dict[str, float]:
    return {**ARM, "gripper.pos": gripper}


@pytest.fixture
def rig(tmp_path):
    """A connected robot on a fake bus; yields (robot, fake, mock bus instance)."""

    def make(gripper: ScriptedGripper | None = None, **cfg):
        # These tests read the telemetry off the observation (the in-state layout).
        cfg.setdefault("telemetry_in_state", True)
        cfg.setdefault("telemetry_dir", str(tmp_path / "telemetry"))
        fake = FakeFeetechBus(gripper=gripper or ScriptedGripper())
        with mock.patch(BUS) as bus_cls:
            robot = SO101Dsgrasp(
                SO101DsgraspConfig(port="/dev/fake", id="t", calibration_dir=tmp_path, **cfg)
            )
            bus = attach(bus_cls, fake)
            robot.connect(calibrate=False)
        return robot, fake, bus

    return make


def run(robot, request: float, ticks: int) -> list[dict]:
    observations = []
    for _ in range(ticks):
        observations.append(robot.get_observation())
        robot.send_action(action(request))
    return observations


def test_full_speed_to_contact_then_hold_at_the_bound(rig):
    robot, fake, _ = rig()
    cfg = robot.config.control
    per_tick = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s * robot.jaw.units_per_m
    obs = run(robot, 0.0, 300)
    goals = fake.gripper_goals
    # Baseline at rest: the first N_warm goals hold the jaw where it is.
    n_warm = cfg.detector.n_warm
    assert goals[:n_warm] == [pytest.approx(36.0)] * n_warm
    # Then full closing speed, realised as a goal step per tick, until the load clears the
    # contact threshold (the persistence ticks still close at full speed).
    steps = [a - b for a, b in zip(goals[n_warm - 1 :], goals[n_warm:], strict=False)]
    # v_close until the first threshold crossing (CONFIRMING), then the slow window
    crossed = next(i for i, o in enumerate(obs) if o["dsgrasp.phase"] >= 2.0)
    free = steps[: crossed - n_warm - 1]
    assert len(free) > 50
    assert free == [pytest.approx(per_tick, rel=1e-9)] * len(free)
    slow = per_tick * cfg.v_persist_mm_s / cfg.v_close_mm_s
    latch = next(i for i, o in enumerate(obs) if o["dsgrasp.contact"] == 1.0)
    assert steps[crossed - n_warm : latch - n_warm - 1] == [pytest.approx(slow, rel=1e-9)] * (
        latch - crossed - 1
    )
    assert goals[latch] < 30.0  # it really closed onto the object
    # Hold: the goal stops moving within the budget granted at the latch, r_hat under eps.
    eps = cfg.epsilon_pct / 100
    last = obs[-1]
    assert last["dsgrasp.phase"] == 4.0 and last["dsgrasp.fault_code"] == 0.0
    assert max(o["dsgrasp.strain_hat"] for o in obs) <= eps
    assert abs(goals[-1] - goals[-20]) < 1e-3
    travel_mm = (goals[latch] - min(goals[latch:])) * robot.jaw.m_per_unit * 1e3
    assert travel_mm <= last["dsgrasp.budget_mm"] + 1e-9
    # The load the fake servo reports at the hold is within what epsilon allows:
    # eps * k_min * D * alpha above the baseline (one unit of jitter aside).
    allowed = eps * cfg.k_min_n_per_m * cfg.diameter_mm * 1e-3 * cfg.alpha
    assert fake.load() - fake.gripper.baseline_load <= allowed + 1.0


def test_open_passes_through_and_rearms(rig):
    robot, fake, _ = rig()
    run(robot, 0.0, 200)
    assert robot.gate.active
    robot.get_observation()
    sent = robot.send_action(action(60.0))
    assert sent["gripper.pos"] == 60.0
    assert fake.gripper_goals[-1] == 60.0
    assert not robot.gate.active
    # Re-armed: the next close starts with a fresh baseline at rest.
    obs = run(robot, 0.0, 5)
    assert fake.gripper_goals[-5:] == [pytest.approx(60.0)] * 5
    assert robot.telemetry["dsgrasp.phase"] == 0.0 and robot.telemetry["dsgrasp.contact"] == 0.0
    assert obs[-1]["dsgrasp.active"] == 1.0


def test_request_is_an_upper_bound_on_closure(rig):
    robot, fake, _ = rig(ScriptedGripper(contact_pos=None))
    run(robot, 45.0, 400)
    assert min(fake.gripper_goals) == pytest.approx(45.0)


def test_no_further_close_on_effort_faults_then_a_clear_error(rig):
    robot, fake, _ = rig(max_consecutive_faults=4)
    run(robot, 0.0, 40)  # warm-up done, closing at full speed
    before = fake.gripper_goals[-1]
    fake.fail_next["Present_Load"] = 3
    run(robot, 0.0, 3)
    assert fake.gripper_goals[-3:] == [before] * 3
    assert robot.telemetry["dsgrasp.fault"] == 1.0
    run(robot, 0.0, 1)  # a good sample resumes the close
    assert fake.gripper_goals[-1] < before
    held = fake.gripper_goals[-1]
    fake.fail_next["Present_Load"] = 10
    with pytest.raises(GripperFaultError, match="4 consecutive ticks"):
        run(robot, 0.0, 10)
    assert max(fake.gripper_goals[-3:]) == min(fake.gripper_goals[-3:]) == held


def test_implausible_load_and_position_reads_hold(rig):
    robot, fake, _ = rig()
    run(robot, 0.0, 40)
    before = fake.gripper_goals[-1]
    fake.bad_load.extend([1500.0, float("nan")])
    run(robot, 0.0, 2)
    assert fake.gripper_goals[-2:] == [before] * 2
    fake.fail_next["Present_Position"] = 2
    obs = run(robot, 0.0, 2)
    assert fake.gripper_goals[-2:] == [before] * 2
    assert all(o["dsgrasp.fault"] == 1.0 for o in obs)


def test_position_read_failure_outside_a_grasp_is_raised(rig):
    robot, fake, _ = rig()
    fake.fail_next["Present_Position"] = 5
    with pytest.raises(ConnectionError):
        robot.get_observation()


PROTECTION = ("Max_Torque_Limit", "Protection_Current", "Overload_Torque")


def _gripper_writes(fake) -> list[tuple[str, float]]:
    return [(n, v) for n, m, v in fake.writes if m == "gripper"]


def _unlocked_when_written(writes: list[tuple[str, float]], name: str) -> list[bool]:
    """For each write of `name`: was the gripper's torque off and its Lock cleared then?"""
    torque, lock, out = 1, 1, []
    for n, v in writes:
        if n == "Torque_Enable":
            torque = v
        elif n == "Lock":
            lock = v
        elif n == name:
            out.append(torque == 0 and lock == 0)
    return out


def test_protection_registers_are_config_fields(rig):
    robot, fake, _ = rig()
    writes = _gripper_writes(fake)
    # LeRobot's configure() writes its values; the defaults are those, so nothing is
    # rewritten (each register written once, EPROM unlocked).
    for name, value in zip(PROTECTION, (500, 250, 25), strict=True):
        assert [v for n, v in writes if n == name] == [value]
        assert _unlocked_when_written(writes, name) == [True]
    robot, fake, _ = rig(
        gripper_max_torque_limit=300, gripper_protection_current=120, gripper_overload_torque=15
    )
    writes = _gripper_writes(fake)
    for name, value in zip(PROTECTION, (300, 120, 15), strict=True):
        # LeRobot's configure() first, ours after, both with torque off and Lock cleared
        assert [v for n, v in writes if n == name][-1] == value
        assert all(_unlocked_when_written(writes, name))
    assert writes[-2:] == [("Torque_Enable", 1), ("Lock", 1)]  # torque back on, locked


def test_only_changed_protection_registers_are_rewritten(rig):
    _, fake, _ = rig(gripper_overload_torque=15)
    writes = _gripper_writes(fake)
    assert [n for n, _ in writes].count("Max_Torque_Limit") == 1
    assert [v for n, v in writes if n == "Overload_Torque"] == [25, 15]


def test_controller_off_passes_through_but_reports_the_estimate(rig):
    robot, fake, _ = rig(controller="off")
    # a leader closing from 35 to 10 units, slowly enough that the shadow's baseline (n_warm
    # samples) is taken before the contact at 30
    n = 5 * (robot.config.control.detector.n_warm + 4)
    requests = [35.0 - 25.0 * i / n for i in range(n + 1)]
    obs = [o for r in requests for o in run(robot, r, 1)]
    assert fake.gripper_goals == pytest.approx(requests)
    assert obs[-1]["dsgrasp.strain_hat"] > 0.0  # the shadow estimator saw the squeeze


def test_epsilon_mode_every_request_is_certified(rig, caplog):
    robot, fake, _ = rig(gripper_action_mode="epsilon")
    lo, hi = robot.gate.epsilon_range
    run(robot, 0.01, 3)  # below epsilon_open_below_pct: open
    assert fake.gripper_goals[-1] == robot.config.open_pos
    obs = run(robot, 0.2, 5)  # below the floor: raised to it
    assert obs[-1]["dsgrasp.epsilon"] == pytest.approx(lo)
    obs = run(robot, 10.0, 2)  # above epsilon_max_pct: clipped to it
    assert obs[-1]["dsgrasp.epsilon"] == pytest.approx(robot.config.epsilon_max_pct / 100)
    # A position (a leader's 36, a teleop in position mode) is no strain bound: held, and said
    held = fake.gripper_goals[-1]
    with caplog.at_level("WARNING", logger="lerobot_dsgrasp.gripper.gate"):
        run(robot, 36.0, 3)
    assert fake.gripper_goals[-3:] == [held] * 3
    assert sum("no strain bound" in r.getMessage() for r in caplog.records) == 1


def test_telemetry_can_be_left_out_of_the_state(rig):
    robot, _, _ = rig(telemetry_in_state=False)
    obs = robot.get_observation()
    assert set(obs) == set(robot.observation_features)
    assert all(k.endswith(".pos") for k in obs)


def test_existing_so_follower_calibration_is_reused(tmp_path):
    cal = {
        m: {"id": i + 1, "drive_mode": 0, "homing_offset": 0, "range_min": 1000, "range_max": 3048}
        for i, m in enumerate(
            ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper"]
        )
    }
    (tmp_path / "follower1.json").write_text(json.dumps(cal))
    with mock.patch(BUS) as bus_cls:
        robot = SO101Dsgrasp(
            SO101DsgraspConfig(port="/dev/fake", id="follower1", calibration_dir=tmp_path)
        )
    assert bus_cls.call_args.kwargs["calibration"]["gripper"].range_max == 3048
    # 2048 ticks = half a turn over 100 units -> pi/100 rad per unit, 69 mm/rad
    assert robot.jaw.m_per_unit == pytest.approx(0.069 * 3.141592653589793 / 100)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("controller", "gentle"),
        ("gripper_action_mode", "velocity"),
        ("effort_sign", 0.5),
        ("gripper_max_torque_limit", 5000),
        ("gripper_overload_torque", 0),
        ("max_consecutive_faults", 0),
        ("open_pos", 140.0),
    ],
)
def test_invalid_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        SO101DsgraspConfig(port="/dev/fake", **{field: value})


def test_epsilon_below_the_floor_fails_at_construction():
    from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig

    control = ControllerConfig(epsilon_pct=0.5, alpha=33.3, detector=DetectorConfig(threshold=20.0))
    with pytest.raises(ValueError, match="control.epsilon_pct"):
        SO101DsgraspConfig(port="/dev/fake", control=control)


def test_epsilon_mode_needs_the_strain_controller():
    with pytest.raises(ValueError, match="gripper_action_mode"):
        SO101DsgraspConfig(port="/dev/fake", gripper_action_mode="epsilon", controller="fixed_low")


def test_a_slowly_closing_leader_cannot_creep_the_jaw_shut(rig):
    # A leader closing 0.3 units a tick (15 units/s) never outruns the controller: every
    # request is a close, so the goal moves at most v_close per tick.
    robot, fake, _ = rig(ScriptedGripper(contact_pos=None))
    cfg = robot.config.control
    per_tick = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s * robot.jaw.units_per_m
    request = 36.0
    for _ in range(60):
        request -= 0.3
        robot.get_observation()
        robot.send_action(action(request))
    steps = [a - b for a, b in zip(fake.gripper_goals, fake.gripper_goals[1:], strict=False)]
    assert max(steps) <= per_tick * (1 + 1e-9)
    assert fake.gripper_goals[-1] > request + 1.0  # well behind the leader


def test_first_tick_with_a_failed_effort_read_leaves_the_gripper_alone(rig):
    robot, fake, _ = rig()
    fake.fail_next["Present_Load"] = 1
    robot.get_observation()
    robot.send_action(action(0.0))
    assert fake.gripper_goals == []  # the gripper was left out of the goal write
    assert fake.goal["shoulder_pan"] == 0.0  # the arm was still commanded


def test_a_gate_that_never_sensed_the_jaw_sends_nothing():
    gate = SO101DsgraspConfig(port="/dev/fake").make_gate(
        close_dir=-1.0, units_per_m=755.0, closed_pos=0.0
    )
    gate.observe(None, None, None)
    assert gate.command(0.0) is None and gate.command(60.0) is None


def test_close_request_on_a_rejected_sample_holds(rig):
    robot, fake, _ = rig()
    robot.get_observation()
    robot.send_action(action(40.0))  # open: pass through
    fake.fail_next["Present_Load"] = 1
    robot.get_observation()
    robot.send_action(action(0.0))
    assert fake.gripper_goals[-1] == 40.0 and not robot.gate.active


def test_a_close_inside_the_dead_band_is_held_not_passed(rig):
    robot, fake, _ = rig()
    run(robot, 37.0, 3)  # open a little: passes through
    assert fake.gripper_goals[-1] == 37.0
    run(robot, 36.5, 3)  # 0.5 more closed than the jaw, inside the 1.0 dead-band
    assert fake.gripper_goals[-1] == 37.0 and not robot.gate.active
    run(robot, 35.5, 1)  # clear of the dead-band: the controller takes over (warm-up hold)
    assert robot.gate.active and fake.gripper_goals[-1] == pytest.approx(37.0)


def test_a_jaw_resting_short_of_its_goal_does_not_start_a_grasp():
    gate = SO101DsgraspConfig(port="/dev/fake").make_gate(
        close_dir=-1.0, units_per_m=755.0, closed_pos=0.0
    )
    gate.note_sent(36.0)
    for _ in range(5):  # the servo settles 2.5 units short of the goal it was sent
        gate.observe(38.5, 0.043, 4.0)
        assert gate.command(36.0) == 36.0
    assert not gate.active and gate.n_grasps == 0
    gate.observe(38.5, 0.043, 4.0)
    gate.command(30.0)  # a request beyond the goal in force is a grasp
    assert gate.active


def test_a_close_refused_on_faults_becomes_an_error(rig):
    robot, fake, _ = rig(max_consecutive_faults=3)
    run(robot, 40.0, 2)  # open: passes through
    fake.fail_next["Present_Load"] = 10
    run(robot, 0.0, 2)  # a close on rejected samples is held...
    assert fake.gripper_goals[-1] == 40.0 and not robot.gate.active
    with pytest.raises(GripperFaultError, match="grasp was not started"):
        run(robot, 0.0, 5)  # ...and once there are too many, a clear error
    assert fake.gripper_goals[-1] == 40.0
    fake.fail_next["Present_Load"] = 0
    run(robot, 0.0, 2)  # readable again: the grasp starts
    assert robot.gate.active


def test_a_quick_reclose_waits_for_the_jaw_to_open_before_rearming(rig):
    """Release, then close again at once: the new baseline must not be taken on a jaw still
    squeezing the object (r_hat would under-read by that load and the squeeze would double)."""
    robot, fake, _ = rig(ScriptedGripper(slew_per_write=0.5))
    run(robot, 0.0, 300)
    assert robot.gate.ctrl.state.committed
    squeezed = fake.pos["gripper"]
    assert fake.load() > fake.gripper.baseline_load + 5  # holding the object
    run(robot, 40.0, 1)  # release: passes through
    assert not robot.gate.active and fake.gripper_goals[-1] == 40.0
    obs = run(robot, 0.0, 60)  # re-close at once
    started = next(i for i, o in enumerate(obs) if o["dsgrasp.active"] == 1.0)
    assert started > 1 and all(g == 40.0 for g in fake.gripper_goals[-60:][: started - 1])
    # the grasp started from the open jaw: its baseline is the free load, not the squeeze
    assert obs[started - 1]["gripper.pos"] > 39.0 > squeezed
    assert robot.gate.ctrl.state.i0 == pytest.approx(fake.gripper.baseline_load)


def test_a_jaw_that_never_reaches_the_open_goal_is_reported_once(rig, caplog):
    robot, fake, _ = rig()
    run(robot, 0.0, 300)
    assert robot.gate.ctrl.state.committed
    squeezed = fake.pos["gripper"]
    fake.gripper.slew_per_write = 0.0  # the jaw is stuck where it squeezed
    run(robot, 40.0, 1)  # release
    with caplog.at_level("WARNING", logger="lerobot_dsgrasp.gripper.gate"):
        run(robot, 0.0, 100)  # the close is refused every tick: the jaw is not at 40
    assert not robot.gate.active and set(fake.gripper_goals[-100:]) == {40.0}
    warnings = [r.getMessage() for r in caplog.records if "close refused" in r.getMessage()]
    assert len(warnings) == 1
    assert "open goal 40.00" in warnings[0] and "open_deadband=1.00" in warnings[0]
    assert f"position {squeezed:.2f}" in warnings[0]


def test_a_slow_jaw_that_gets_to_the_open_goal_is_not_reported(rig, caplog):
    robot, fake, _ = rig(ScriptedGripper(slew_per_write=1.0))
    run(robot, 0.0, 300)
    run(robot, 40.0, 1)
    with caplog.at_level("WARNING", logger="lerobot_dsgrasp.gripper.gate"):
        obs = run(robot, 0.0, 60)
    assert any(o["dsgrasp.active"] == 1.0 for o in obs)
    assert not [r for r in caplog.records if "close refused" in r.getMessage()]
