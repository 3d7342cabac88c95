"""dsgrasp-calibrate-noise on the simulated robot: free closings recover the modelled noise."""

from __future__ import annotations

import dataclasses
import json
import warnings

import pytest

from lerobot_dsgrasp.control import ControllerConfig, detection_floor
from lerobot_dsgrasp.hardware.noise_calibration import (
    NoiseProcedure,
    floor_table,
    load_calibration,
    measure,
    probe_control,
    write_calibration,
)
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
from lerobot_dsgrasp.sim.effort import FEETECH, PAPER


def sim_factory(**robot_kw):
    base = SO101DsgraspSimConfig(id="noise", **robot_kw)

    def make(speed_mm_s):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rc = dataclasses.replace(
                base, controller="strain", control=probe_control(base.control, speed_mm_s)
            )
            robot = SO101DsgraspSim(rc)
            robot.connect()
        return robot

    return make


PROC = dict(n_closings=4, open_request=55.0, stop_gap_mm=45.0, pace=False)


@pytest.mark.parametrize("preset", [PAPER, FEETECH], ids=lambda p: p.name)
def test_recovers_the_configured_sigma_within_20_percent(preset):
    kw = {"effort_preset": preset.name}
    if preset is FEETECH:  # the robot config must pass its floor check in load units
        kw["control"] = ControllerConfig(epsilon_pct=2.0, alpha=25 / 0.75, f_th_effort=25.0)
        kw["control"].detector.threshold = 20.0
    result = measure(sim_factory(**kw), NoiseProcedure(speeds_mm_s=[5.0, 10.0], **PROC))
    assert result.sigma == pytest.approx(preset.sigma, rel=0.20)
    for s in result.speeds:
        assert s.sigma == pytest.approx(preset.sigma, rel=0.20)
        assert s.baseline == pytest.approx(preset.idle, abs=preset.sigma)
        # the drive's friction while closing: none on the paper's signal, +14 load units on
        # the Feetech-like one (sim/effort.py)
        assert abs(s.offset - preset.closing_offset) < preset.sigma
        assert s.n_samples > 100
    assert result.threshold == pytest.approx(3.3 * result.sigma)


def test_floor_table_is_the_paper_formula_at_both_ends():
    control = ControllerConfig.paper_law()
    rows = floor_table(control, threshold=0.0099, speeds=[2.0, 5.0])
    for row in rows:
        common = dict(
            threshold=0.0099,
            alpha=0.025,
            diameter_m=0.04,
            v_close=row.speed_mm_s * 1e-3,
            control_period_s=0.02,
            n_persist=3,
        )
        assert row.floor_k_min_pct == pytest.approx(detection_floor(k=2000, **common) * 100)
        assert row.floor_k_max_pct == pytest.approx(detection_floor(k=10000, **common) * 100)
    assert [r.epsilon_ok for r in rows] == [True, True]  # 1.245 % < 1.5 % at 5 mm/s
    low = dataclasses.replace(control, epsilon_pct=1.0)
    assert not floor_table(low, 0.0099, [5.0])[0].epsilon_ok


def test_calibration_file_loads_into_robot_configs(tmp_path):
    from lerobot_dsgrasp.cli.trial import parse_args

    result = measure(sim_factory(), NoiseProcedure(speeds_mm_s=[5.0], **PROC))
    path = tmp_path / "noise.yaml"
    write_calibration(path, result, ControllerConfig().detector)
    det = load_calibration(path)
    assert det.threshold == pytest.approx(result.threshold, rel=1e-5)
    assert (det.n_warm, det.n_persist) == (10, 3)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["sigma"] == pytest.approx(result.sigma)
    cfg = parse_args([f"--config_path={path}", "--robot.type=so101_dsgrasp_sim"])
    assert cfg.robot.control.detector.threshold == pytest.approx(result.threshold, rel=1e-5)
    with pytest.raises(ValueError, match="not a file"):
        load_calibration(tmp_path / "missing.yaml")


def test_bad_procedure_and_unreachable_stop_are_explained():
    with pytest.raises(ValueError, match="n_closings"):
        NoiseProcedure(n_closings=1)
    with pytest.raises(ValueError, match="speeds_mm_s"):
        NoiseProcedure(speeds_mm_s=[])
    with pytest.raises(RuntimeError, match="moving samples"):
        measure(sim_factory(), NoiseProcedure(speeds_mm_s=[5.0], **{**PROC, "stop_gap_mm": 70}))


def test_cli_prints_threshold_and_floor_and_writes_file(tmp_path, capsys):
    from lerobot_dsgrasp.cli.calibrate_noise import main

    out = tmp_path / "noise.yaml"
    code = main(
        [
            "--robot.type=so101_dsgrasp_sim",
            "--procedure.open_request=55",
            "--procedure.stop_gap_mm=45",
            "--procedure.pace=false",
            "--procedure.n_closings=3",
            "--procedure.speeds_mm_s=[5, 10]",
            f"--output={out}",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert "recommended detector.threshold = 3.3 sigma" in text
    assert "BELOW THE FLOOR" in text and "certified" in text  # 10 mm/s breaks eps = 1.5 %
    assert out.is_file() and "threshold:" in out.read_text()
    assert main(["--robot.type=so101_dsgrasp_sim", "--procedure.n_closings=0"]) == 2


def test_hardware_robot_on_a_fake_bus(tmp_path):
    """so101_dsgrasp on the register-level fake bus, whose load never varies: refused."""
    from unittest import mock

    from lerobot_dsgrasp.robots import SO101DsgraspConfig
    from lerobot_dsgrasp.robots.fake_bus import FakeFeetechBus, ScriptedGripper, attach

    base = SO101DsgraspConfig(port="/dev/fake", id="n", calibration_dir=tmp_path)
    fakes = []

    def make(speed_mm_s):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rc = dataclasses.replace(base, control=probe_control(base.control, speed_mm_s))
        fakes.append(FakeFeetechBus(gripper=ScriptedGripper(contact_pos=None, jitter=0.0)))
        with mock.patch("lerobot.robots.so_follower.so_follower.FeetechMotorsBus") as bus:
            from lerobot.robots.utils import make_robot_from_config

            robot = make_robot_from_config(rc)
            attach(bus, fakes[-1])
            robot.connect(calibrate=False)
        return robot

    proc = NoiseProcedure(
        n_closings=2, speeds_mm_s=[10.0], open_request=50.0, stop_gap_mm=10.0, pace=False
    )
    with pytest.raises(RuntimeError, match="did not vary"):
        measure(make, proc)
    goals = fakes[0].gripper_goals
    assert max(goals) == pytest.approx(50.0) and min(goals) < 10.0  # opened, then closed


def test_a_blocked_jaw_is_opened_and_explained(tmp_path):
    """Something between the jaws: the probe cannot latch, so it must not keep squeezing."""
    from unittest import mock

    from lerobot_dsgrasp.robots import SO101DsgraspConfig
    from lerobot_dsgrasp.robots.fake_bus import FakeFeetechBus, ScriptedGripper, attach

    base = SO101DsgraspConfig(port="/dev/fake", id="n", calibration_dir=tmp_path)
    rigid = ScriptedGripper(start_pos=36.0, contact_pos=30.0, compliance=0.0, load_per_unit=5.0)
    fake = FakeFeetechBus(gripper=rigid)

    def make(speed_mm_s):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rc = dataclasses.replace(base, control=probe_control(base.control, speed_mm_s))
        with mock.patch("lerobot.robots.so_follower.so_follower.FeetechMotorsBus") as bus:
            from lerobot.robots.utils import make_robot_from_config

            robot = make_robot_from_config(rc)
            attach(bus, fake)
            robot.connect(calibrate=False)
        return robot

    proc = NoiseProcedure(
        n_closings=2, speeds_mm_s=[5.0], open_request=50.0, stop_gap_mm=5.0, pace=False
    )
    with pytest.raises(RuntimeError, match="stopped closing"):
        measure(make, proc)
    goals = fake.gripper_goals
    # stopped within stall_ticks of the jaw meeting the object at 30 (the goal at most
    # stall_ticks * v dt past it), then opened
    assert min(goals) > 30.0 - (proc.stall_ticks + 5) * 0.1 / (fake_m_per_unit(base) * 1e3)
    assert goals[-1] == 50.0
    assert len(goals) < proc.max_ticks / 2


def fake_m_per_unit(cfg) -> float:
    return cfg.jaw.resolved(None).m_per_unit


def test_reconnecting_per_speed_keeps_the_arm_powered():
    from lerobot_dsgrasp.cli.calibrate_noise import probe_robot_config
    from lerobot_dsgrasp.robots import SO101DsgraspConfig

    rc = probe_robot_config(SO101DsgraspConfig(port="/dev/fake"), 2.0)
    assert rc.disable_torque_on_disconnect is False  # a limp arm would drop between speeds
    assert rc.control.v_close_mm_s == 2.0 and rc.controller == "strain"
    sim = probe_robot_config(SO101DsgraspSimConfig(), 5.0)  # no such field: left alone
    assert sim.control.v_close_mm_s == 5.0


def test_each_closing_is_one_grasp_started_at_rest():
    # The reopening after a closing must not read as a close request (a grasp started on a
    # jaw in motion would take its baseline there, not at rest).
    from lerobot.robots.utils import make_robot_from_config

    from lerobot_dsgrasp.cli.calibrate_noise import parse_args, probe_robot_config

    cfg = parse_args(
        [
            "--config_path=configs/trial/noise_sim.yaml",
            "--procedure.n_closings=3",
            "--procedure.speeds_mm_s=[2.0]",
        ]
    )
    starts = []  # the request of every tick on which a grasp started

    def make(speed_mm_s):
        robot = make_robot_from_config(probe_robot_config(cfg.robot, speed_mm_s))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot.connect()
        send = robot.send_action

        def watched(action):
            n = robot.gate.n_grasps
            sent = send(action)
            if robot.gate.n_grasps != n:
                starts.append(action["gripper.pos"])
            return sent

        robot.send_action = watched
        return robot

    measure(make, cfg.procedure)
    assert starts == [0.0] * 3  # started by the close request, never by the reopening
