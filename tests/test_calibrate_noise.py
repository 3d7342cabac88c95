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
from lerobot_dsgrasp.hardware.probe import quiet_probe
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
    # 3.3 sigma above the free-closing level, rounded up
    top = max(max(s.offset for s in result.speeds), 0.0)
    assert result.threshold == pytest.approx(top + 3.3 * result.sigma, rel=1e-3)
    assert result.threshold >= top + 3.3 * result.sigma
    # the Feetech-like drive's +14 closing offset is well clear of the noise: it shows the
    # squeeze's sign; the paper's signal has no motion term, so its offset sets none
    assert result.sign_observed == (1 if preset.closing_offset > 0 else 0)
    assert result.quantum == (1.0 if preset is FEETECH else 0.0)
    assert result.rest_level == pytest.approx(preset.idle, abs=preset.sigma)
    assert result.units == preset.units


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
    """Measured on the simulated arm in load units: it loads into so101_dsgrasp_sim with
    the feetech preset and into so101_dsgrasp, and is refused, naming the units, with the
    paper preset (issue #11: a load-unit threshold on amperes gave a 691 % floor)."""
    from lerobot_dsgrasp.gripper.calibration import load_effort_calibration
    from lerobot_dsgrasp.robots import SO101DsgraspConfig

    kw = {"effort_preset": "feetech", "control": ControllerConfig(epsilon_pct=2.0)}
    kw["control"].close_during_warmup = False
    result = measure(sim_factory(**kw), NoiseProcedure(speeds_mm_s=[5.0], **PROC))
    path = tmp_path / "cal.yaml"
    write_calibration(path, result, ControllerConfig().detector)
    cal = load_effort_calibration(path)
    assert cal.measured["effort_units"] == "load units"
    assert cal.measured["by"] == "dsgrasp-calibrate-noise"
    v = cal.values
    assert v["effort_sign"] == 1  # the +14 closing offset reads positive: the sign stays
    assert v["control.detector.noise_sigma"] == pytest.approx(result.sigma, rel=1e-3)
    assert v["control.detector.noise_sigma"] >= result.sigma  # rounded up
    assert (
        v["control.detector.threshold"]
        >= v["control.detector.free_closing_offset"] + 3.3 * (v["control.detector.noise_sigma"])
    )
    assert v["control.detector.rest_level"] == pytest.approx(FEETECH.idle, abs=1.5)
    assert 5.0 < v["control.detector.rest_allowance"] < 20.0
    assert v["control.detector.effort_quantum"] == 1.0
    assert (v["control.detector.n_warm"], v["control.detector.n_persist"]) == (10, 3)
    det = load_calibration(path)
    assert det.threshold == v["control.detector.threshold"]
    meta = json.loads(path.with_suffix(".noise.json").read_text())
    assert meta["sigma"] == pytest.approx(result.sigma)

    # the file's threshold clears the free-closing offset for a baseline at rest, as measured
    sim = SO101DsgraspSimConfig(
        effort_preset="feetech",
        effort_calibration=str(path),
        control=ControllerConfig(epsilon_pct=2.0, close_during_warmup=False),
    )
    hw = SO101DsgraspConfig(port="/dev/fake", effort_calibration=str(path))
    for cfg in (sim, hw):
        d = cfg.control.detector
        assert d.threshold == v["control.detector.threshold"]
        assert d.noise_sigma == v["control.detector.noise_sigma"]
        assert d.rest_level == v["control.detector.rest_level"]
        assert d.rest_allowance == v["control.detector.rest_allowance"]
    assert hw.effort_sign == 1
    with pytest.raises(ValueError, match="measured in load units, this sensor reads A"):
        SO101DsgraspSimConfig(effort_calibration=str(path))
    with pytest.raises(ValueError, match="not a file"):
        load_calibration(tmp_path / "missing.yaml")


def test_the_probe_never_warns_about_its_own_floor():
    """Issue #11: 'floor 3.75e+07 %' three times into the progress bar."""
    from lerobot_dsgrasp.cli.calibrate_noise import parse_args
    from lerobot_dsgrasp.hardware.probe import connect_probe

    cfg = parse_args(["--config_path=configs/trial/noise_sim.yaml"])
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        robots = []

        def make(v):
            robots.append(connect_probe(cfg.robot, v, len(robots)))
            return robots[-1]

        proc = dataclasses.replace(cfg.procedure, n_closings=2, speeds_mm_s=[5.0, 10.0])
        measure(make, proc)
    assert not [w for w in seen if "floor" in str(w.message)]


def test_a_clearly_negative_free_closing_offset_flips_the_sign(tmp_path):
    """Free closing loads the motor as a squeeze does: a servo whose free closing reads
    below rest reports squeezing as negative. The file flips effort_sign and stores every
    signed level in the flipped frame, so the robot loading it sees a positive offset."""
    from lerobot_dsgrasp.hardware.noise_calibration import NoiseResult, SpeedStats
    from lerobot_dsgrasp.robots import SO101DsgraspConfig

    speeds = [
        SpeedStats(2.0, 5, 900, 3.5, 2.0, -3.0, -12.0, 0.5, [-12.0, -11.5, -12.5, -12.2, -11.8]),
        SpeedStats(5.0, 5, 400, 4.0, 2.0, -3.0, -15.0, 0.5, [-15.0, -14.5, -15.5, -15.2, -14.8]),
    ]
    offsets = [o for s in speeds for o in s.offsets]
    result = NoiseResult(
        speeds=speeds, sigma=4.0, threshold=0.0, n_sigma=3.3, robot_type="so101_dsgrasp",
        measured_at="now", sigma_rest=2.0, rest_level=-3.0, rest_spread=1.0,
        rest_allowance=4.1, rest_groups=[-3.0] * 10, offset_mean=sum(offsets) / 10,
        offset_se=0.4, sign_observed=-1, robot_sign=1.0, quantum=1.0, units="load units",
    )  # fmt: skip
    path = tmp_path / "cal.yaml"
    write_calibration(path, result)
    cfg = SO101DsgraspConfig(port="/dev/fake", effort_calibration=str(path))
    det = cfg.control.detector
    assert cfg.effort_sign == -1
    assert det.free_closing_offset == pytest.approx(12.0)  # the smallest, flipped positive
    assert det.threshold == pytest.approx(15.0 + 3.3 * 4.0)  # clears the largest
    assert det.rest_level == pytest.approx(3.0)
    cfg.control.build()  # the budget law's own check: threshold >= offset + 3.3 sigma


def test_rest_levels_over_extra_poses():
    kw = {"effort_preset": "feetech", "control": ControllerConfig(epsilon_pct=2.0)}
    proc = NoiseProcedure(
        speeds_mm_s=[10.0], poses=[{"shoulder_lift": -2.0}, {"wrist_roll": 3.0}],
        pose_ticks=20, **PROC,
    )  # fmt: skip
    result = measure(sim_factory(**kw), proc)
    assert len(result.rest_groups) == PROC["n_closings"] + 2
    assert result.rest_level == pytest.approx(FEETECH.idle, abs=1.5)
    se = 1.2533 * result.sigma_rest / 10**0.5
    assert result.rest_allowance == pytest.approx(result.rest_spread + 4.89 * se, rel=1e-3)
    with pytest.raises(ValueError, match="poses"):
        NoiseProcedure(poses=[{"elbow": 5.0}])


def test_bad_procedure_and_unreachable_stop_are_explained():
    with pytest.raises(ValueError, match="n_closings"):
        NoiseProcedure(n_closings=1)
    with pytest.raises(ValueError, match="speeds_mm_s"):
        NoiseProcedure(speeds_mm_s=[])
    with pytest.raises(ValueError, match="n_sigma=3.0 is invalid"):
        NoiseProcedure(n_sigma=3.0)  # the robot refuses a threshold below 3.3 sigma
    with pytest.raises(RuntimeError, match="moving samples"):
        measure(sim_factory(), NoiseProcedure(speeds_mm_s=[5.0], **{**PROC, "stop_gap_mm": 70}))


def test_cli_prints_threshold_and_floor_and_writes_file(tmp_path, capsys, monkeypatch):
    from lerobot_dsgrasp.cli.calibrate_noise import main, parse_args

    monkeypatch.chdir(tmp_path)  # the default output goes under ./outputs, not the repo root
    code = main(
        [
            "--robot.type=so101_dsgrasp_sim",
            "--procedure.open_request=55",
            "--procedure.stop_gap_mm=45",
            "--procedure.pace=false",
            "--procedure.n_closings=3",
            "--procedure.speeds_mm_s=[5, 10]",
        ]
    )
    captured = capsys.readouterr()
    text = captured.out
    assert code == 0
    assert "floor" not in captured.err and "Warning" not in captured.err  # issue #11
    assert "detector.threshold = max(offset, 0) + 3.3 sigma" in text
    assert "certified (budget law) floor at k_min=2000" in text
    assert "BELOW THE FLOOR" in text and "certified" in text  # 10 mm/s breaks eps = 1.5 %
    assert "Fastest closing certifying epsilon=1.5 %: v_close_mm_s=" in text
    out = tmp_path / "outputs" / "calibration" / "so101_dsgrasp_sim.yaml"
    assert out.is_file() and "threshold:" in out.read_text()
    assert out.with_suffix(".noise.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["outputs"]
    # the printed hint is a command line that works
    hint = next(line for line in text.splitlines() if line.startswith("use it: "))
    flags = hint.removeprefix("use it: ").split()
    assert f"--robot.effort_calibration={out.relative_to(tmp_path)}" in flags
    cfg = parse_args(flags)
    assert cfg.robot.control.detector.noise_sigma == pytest.approx(0.003, rel=0.2)  # amperes
    assert "note:" not in text
    assert main(["--robot.type=so101_dsgrasp_sim", "--procedure.n_closings=0"]) == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert "n_closings=0 is invalid" in last


def test_hardware_robot_on_a_fake_bus(tmp_path):
    """so101_dsgrasp on the register-level fake bus, its load frozen: refused."""
    from unittest import mock

    from lerobot_dsgrasp.robots import SO101DsgraspConfig
    from lerobot_dsgrasp.robots.fake_bus import (
        BUS_CLASS,
        FakeFeetechBus,
        ScriptedGripper,
        attach,
    )

    base = SO101DsgraspConfig(port="/dev/fake", id="n", calibration_dir=tmp_path)
    fakes = []

    def make(speed_mm_s):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rc = dataclasses.replace(base, control=probe_control(base.control, speed_mm_s))
        fakes.append(FakeFeetechBus(gripper=ScriptedGripper(contact_pos=None, jitter=0.0)))
        with mock.patch(BUS_CLASS) as bus:
            from lerobot.robots.utils import make_robot_from_config

            with quiet_probe():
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
    from lerobot_dsgrasp.robots.fake_bus import (
        BUS_CLASS,
        FakeFeetechBus,
        ScriptedGripper,
        attach,
    )

    base = SO101DsgraspConfig(port="/dev/fake", id="n", calibration_dir=tmp_path)
    rigid = ScriptedGripper(start_pos=36.0, contact_pos=30.0, compliance=0.0, load_per_unit=5.0)
    fake = FakeFeetechBus(gripper=rigid)

    def make(speed_mm_s):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rc = dataclasses.replace(base, control=probe_control(base.control, speed_mm_s))
        with mock.patch(BUS_CLASS) as bus:
            from lerobot.robots.utils import make_robot_from_config

            with quiet_probe():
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
        with quiet_probe():
            robot = make_robot_from_config(probe_robot_config(cfg.robot, speed_mm_s))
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
