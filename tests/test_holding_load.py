"""The gripper's holding load (issue 21 item 5): its telemetry on both robots
(robots/holding_reads.py) and the study beside the stock gripper (studies/holding_load.py)."""

from __future__ import annotations

import math
from unittest import mock

import numpy as np
import pytest

from lerobot_dsgrasp.cli import holding_load as cli
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.sidecar import find_sessions, read_session
from lerobot_dsgrasp.robots import (
    SO101Dsgrasp,
    SO101DsgraspConfig,
    SO101DsgraspSim,
    SO101DsgraspSimConfig,
)
from lerobot_dsgrasp.robots.fake_bus import (
    BUS_CLASS,
    FakeFeetechBus,
    FaultInjector,
    ScriptedGripper,
    attach,
)
from lerobot_dsgrasp.robots.holding_reads import (
    CURRENT_PERIOD_TICKS,
    CURRENT_UNIT_A,
    TEMPERATURE_PERIOD_TICKS,
)
from lerobot_dsgrasp.sim import drive
from lerobot_dsgrasp.studies.holding_load import (
    DSGRASP,
    STOCK,
    HoldingLoadConfig,
    run,
    run_hold,
)

BUS = BUS_CLASS
ARM = dict.fromkeys((f"{m}.pos" for m in tm.MOTORS[:-1]), 0.0)


class NoTemperatureBus(FakeFeetechBus):
    """A servo model whose table has no Present_Temperature (the bus raises KeyError)."""

    def sync_read(self, data_name, motors=None, **kwargs):
        if data_name == "Present_Temperature":
            raise KeyError(f"Address for '{data_name}' not found")
        return super().sync_read(data_name, motors, **kwargs)


class DeadTemperatureBus(FakeFeetechBus):
    """A bus that wraps the missing register's error in a ConnectionError (lerobot 0.7 wraps
    rustypot's RuntimeError so): every Present_Temperature read fails."""

    def sync_read(self, data_name, motors=None, **kwargs):
        if data_name == "Present_Temperature":
            raise ConnectionError("Failed to sync read 'Present_Temperature'")
        return super().sync_read(data_name, motors, **kwargs)


def real_robot(tmp_path, fake):
    injector = FaultInjector(fake)
    with mock.patch(BUS) as bus_cls:
        robot = SO101Dsgrasp(
            SO101DsgraspConfig(
                port="/dev/fake",
                id="hold",
                calibration_dir=tmp_path,
                telemetry_dir=str(tmp_path / "telemetry"),
            )
        )
        attach(bus_cls, injector)
        robot.connect(calibrate=False)
    return robot, injector


def ticks(robot, n: int, request: float) -> list[dict]:
    out = []
    for _ in range(n):
        obs = robot.get_observation()
        out.append(dict(robot.telemetry))
        arm = {k: obs[k] for k in ARM}  # the arm stays where it is
        robot.send_action({**arm, "gripper.pos": request})
    return out


def test_real_robot_reads_current_and_temperature_on_their_own_ticks_into_the_sidecar(tmp_path):
    fake = FakeFeetechBus(gripper=ScriptedGripper())
    robot, _ = real_robot(tmp_path, fake)
    probe_reads = robot.holding.n_reads
    assert robot.holding.offered == ("Present_Current", "Present_Temperature")
    n_ticks = 150
    reads_before = fake.n_reads
    tel = ticks(robot, n_ticks, 0.0)  # closes onto the scripted object and holds
    robot.disconnect()
    extra = robot.holding.n_reads - probe_reads
    per_tick = (fake.n_reads - reads_before - extra) / n_ticks
    assert per_tick == 3.0  # Present_Position, Present_Load and Status, as before
    assert extra == n_ticks // CURRENT_PERIOD_TICKS + n_ticks // TEMPERATURE_PERIOD_TICKS
    # a current read lands on tick 5, 15, ...: the value changes only there
    current = np.array([t[tm.GRIPPER_CURRENT] for t in tel])
    changed = np.flatnonzero(np.diff(current) != 0) + 1
    assert set(changed % CURRENT_PERIOD_TICKS) <= {CURRENT_PERIOD_TICKS // 2}
    # what the servo reported at the last read: 6.5 mA units of the squeeze's load
    last_load = tel[-1][tm.GRIPPER_LOAD]
    assert last_load > fake.gripper.baseline_load + 5  # it squeezes the scripted object
    assert current[-1] == pytest.approx(
        round(fake.gripper.current_per_load * last_load) * CURRENT_UNIT_A, abs=2 * CURRENT_UNIT_A
    )
    assert tel[-1][tm.GRIPPER_TEMPERATURE] == 31.0
    (path,) = find_sessions(tmp_path / "telemetry")
    session = read_session(path)
    for key in tm.HOLDING_KEYS:
        assert key in session.telemetry
    assert np.nanmax(session.telemetry[tm.GRIPPER_LOAD]) == pytest.approx(
        max(t[tm.GRIPPER_LOAD] for t in tel)
    )


def test_a_bus_without_temperature_drops_its_key_and_a_failed_read_is_a_counted_fault(tmp_path):
    fake = NoTemperatureBus(gripper=ScriptedGripper())
    robot, injector = real_robot(tmp_path, fake)
    assert robot.holding.offered == ("Present_Current",)
    tel = ticks(robot, CURRENT_PERIOD_TICKS, 40.0)
    assert tm.GRIPPER_TEMPERATURE not in tel[-1]
    good = tel[-1][tm.GRIPPER_CURRENT]
    assert math.isfinite(good)
    faults = robot.guard.n_faults
    injector.script("read", "Present_Current", TimeoutError("no answer"))
    tel = ticks(robot, CURRENT_PERIOD_TICKS, 40.0)
    assert robot.guard.n_faults == faults + 1
    assert "read Present_Current: TimeoutError" in robot.guard.counts
    assert tel[-1][tm.GRIPPER_CURRENT] == good  # the last good reading stays
    robot.disconnect()


def test_sim_robot_reports_its_drive_load_and_current_and_no_temperature():
    robot = SO101DsgraspSim(SO101DsgraspSimConfig(telemetry_sidecar=False))
    robot.connect()
    ticks(robot, 250, 0.0)  # close under the controller and hold
    assert robot.gate.holding
    robot.get_observation()
    last = robot.telemetry  # read at this observation, from the scene as it is now
    assert tm.GRIPPER_TEMPERATURE not in last
    torque = robot.drive_torque_nm()
    assert last[tm.GRIPPER_LOAD] == pytest.approx(
        drive.load_units(torque, drive.full_torque_nm(robot.scene))
    )
    assert last[tm.GRIPPER_CURRENT] == pytest.approx(drive.current_a(torque))
    # a gentle hold: a small fraction of LeRobot's 50 % cap, and the torque is the squeeze's
    assert 0 < last[tm.GRIPPER_LOAD] < 100
    assert torque == pytest.approx(last[tm.TRUE_FORCE] * 0.075, rel=0.3)
    robot.disconnect()


def test_torque_limit_caps_the_stock_stall_and_restores_the_model():
    from lerobot_dsgrasp.sim.trial import get_scene

    scene = get_scene()
    before = drive.full_torque_nm(scene)
    cfg = HoldingLoadConfig(quick=True, progress=False)
    stock = run_hold(cfg, STOCK, 40.0, 2000.0)
    assert drive.full_torque_nm(scene) == before
    # stalled at the cap: 500 load units, 1.47 N m, for the whole hold
    assert stock.load[stock.hold_start :] == pytest.approx(500.0, abs=1.0)
    with (
        pytest.raises(ValueError, match="max_torque_limit=0 is invalid"),
        drive.torque_limit(scene, 0),
    ):
        pass


def test_dsgrasp_hold_needs_far_less_effort_than_the_stalled_stock_gripper(tmp_path):
    cfg = HoldingLoadConfig(
        quick=True, grippers=[DSGRASP, STOCK], output_dir=str(tmp_path), progress=False
    )
    table, png, runs = run(cfg)
    by = {(r.gripper, r.k_n_per_m): r.summary() for r in runs}
    for k in (2000.0, 10000.0):
        ours, stock = by[(DSGRASP, k)], by[(STOCK, k)]
        assert ours["committed"]
        assert ours["load_mean"] < 0.2 * stock["load_mean"], (k, ours, stock)
        assert ours["load_peak"] < 0.2 * stock["load_peak"], (k, ours, stock)
        assert ours["current_mean_a"] < 0.2 * stock["current_mean_a"]
        assert ours["force_mean_n"] < 0.2 * stock["force_mean_n"]
        # the strain bound held; the stock stall crushed the soft object far past it
        assert ours["strain_peak_pct"] < cfg.epsilon_pct
        assert stock["strain_peak_pct"] > 3 * cfg.epsilon_pct
    assert png.stat().st_size > 10_000
    assert "| 40 | 2000 | stock |" in table.read_text()


def test_cli_bad_value_is_one_line_naming_the_field(capsys):
    assert cli.main(["--hold_s=0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("dsgrasp-holding-load: error: hold_s=0")


def test_recorded_sessions_summarise_each_hold(tmp_path):
    from lerobot_dsgrasp.audit.holding import summarize

    fake = FakeFeetechBus(gripper=ScriptedGripper())
    robot, _ = real_robot(tmp_path, fake)
    ticks(robot, 20, 40.0)  # open, before the hold
    tel = ticks(robot, 150, 0.0)  # the request closed: close, then hold
    fake.gripper.temperature_c = 34.0  # the servo warmed up
    tel += ticks(robot, 150, 0.0)
    ticks(robot, 20, 40.0)  # released
    robot.disconnect()
    (row,) = summarize(tmp_path / "telemetry", closed_below=5.0, settle_s=0.0)  # unpaced
    assert row["controller"] == "strain"
    # 300 closed ticks less the settle; the loop runs unpaced, so the time is the wall's
    assert 0 < row["hold_s"] < 300 * 0.02
    assert row["temp_start_c"] == 31.0 and row["temp_end_c"] == 34.0
    held = [t[tm.GRIPPER_LOAD] for t in tel]  # what the sidecar got, tick by tick
    assert row["load_peak"] == pytest.approx(max(held))
    assert row["load_mean"] == pytest.approx(np.mean(held))
    current = [t[tm.GRIPPER_CURRENT] for t in tel]
    assert row["current_mean_a"] == pytest.approx(np.nanmean(current))
    assert row["bus_faults"] == 0.0


def test_a_session_without_a_hold_says_so_and_a_missing_folder_is_a_clear_error(tmp_path, capsys):
    from lerobot_dsgrasp.audit.holding import summarize

    robot = SO101DsgraspSim(SO101DsgraspSimConfig(telemetry_dir=str(tmp_path / "telemetry")))
    robot.connect()
    ticks(robot, 30, 36.0)  # open the whole session
    robot.disconnect()
    (row,) = summarize(tmp_path / "telemetry")
    assert "no request at or below 5" in row["note"]
    assert cli.main([f"--sessions={tmp_path / 'nothing'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("dsgrasp-holding-load: error: sessions=") and "no telemetry" in err


def test_a_register_that_never_answers_at_connect_is_dropped_not_a_fault_every_second(tmp_path):
    robot, _ = real_robot(tmp_path, DeadTemperatureBus(gripper=ScriptedGripper()))
    assert robot.holding.offered == ("Present_Current",)
    ticks(robot, 2 * TEMPERATURE_PERIOD_TICKS, 40.0)
    assert robot.guard.n_faults == 0
    assert tm.GRIPPER_TEMPERATURE not in robot.telemetry
    robot.disconnect()
