"""What the robots notice about the loop driving them (issue 11): a loop at another rate than
the control period (LeRobot hands a robot no fps: the wall time between send_action calls is
what it can observe), and a dsgrasp-trial CSV resumed with another config."""

from __future__ import annotations

import itertools

import pytest

from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
from lerobot_dsgrasp.robots.loop_rate import N_INTERVALS, LoopRateMonitor


def clock(period_s: float, pause_every: int | None = None):
    """A fake monotonic clock ticking `period_s` per call (a 5 s pause now and then)."""
    t = itertools.count()

    def now():
        i = next(t)
        pauses = i // pause_every if pause_every else 0
        return i * period_s + 5.0 * pauses

    return now


@pytest.mark.parametrize(
    ("slow_only", "rate_hz", "warns", "needle"),
    [
        (False, 50, False, ""),
        (False, 30, True, "0.6x v_close_mm_s"),
        (False, 100, True, "faster than the certified close"),
        (True, 30, True, "episodes cut across the grasps"),
        (True, 500, False, ""),  # a script stepping the simulation as fast as it can
        (True, 45, False, ""),  # LeRobot's sleep overshoot is within the tolerance
    ],
)
def test_the_rate_is_compared_once_with_the_control_period(slow_only, rate_hz, warns, needle):
    m = LoopRateMonitor(0.02, slow_only=slow_only, clock=clock(1.0 / rate_hz, pause_every=20))
    for _ in range(3 * N_INTERVALS):
        m.tick()
    assert m.checked and (m.warning is not None) == warns
    if warns:
        assert needle in m.warning and "--dataset.fps=50" in m.warning
        assert f"({rate_hz} Hz)" in m.warning


def test_the_simulated_robot_warns_about_a_30_fps_recording(caplog):
    robot = SO101DsgraspSim(SO101DsgraspSimConfig())
    robot.connect()
    robot.loop_rate.clock = clock(1.0 / 30)
    with caplog.at_level("WARNING", logger="lerobot_dsgrasp.robots.loop_rate"):
        for _ in range(N_INTERVALS + 5):
            robot.get_observation()
            robot.send_action({"gripper.pos": 36.0})
    warned = [r.getMessage() for r in caplog.records if "send_action arrives" in r.getMessage()]
    assert len(warned) == 1 and "33.3 ms (30 Hz)" in warned[0]


# -- dsgrasp-trial: a rerun with another config ------------------------------------------------
ARGS = [
    "--robot.type=so101_dsgrasp_sim",
    "--protocol.methods=[strain@2.0]",
    "--protocol.objects=[soft]",
    "--protocol.seeds=[0]",
]


def _with_one_trial(csv_path):
    from lerobot_dsgrasp.hardware.records import TrialRecord, append_record

    rec = TrialRecord(
        *("strain@2.0", "soft", 0, "strain", 2.0, True, 0, False, False),
        *(10, 20, 30, 40.0, 1.2, 20.0, 2.0, 1.9, float("nan"), float("nan")),
        *("simulation", -1, "2026-12-15T00:00:00"),
    )
    append_record(csv_path, rec)


def test_a_rerun_with_a_changed_config_is_refused_naming_what_changed(tmp_path, capsys):
    from lerobot_dsgrasp.cli import trial

    csv_path = tmp_path / "t.csv"
    first = trial.parse_args([*ARGS, f"--csv_path={csv_path}"])
    assert trial.check_provenance(first, csv_path, 0) == []  # a new CSV: its config recorded
    assert (tmp_path / "t.csv.config.json").is_file()
    _with_one_trial(csv_path)
    same = trial.parse_args([*ARGS, f"--csv_path={csv_path}", "--protocol.seeds=[0, 1]"])
    assert trial.check_provenance(same, csv_path, 1) == []  # more seeds: only more trials
    changed = [*ARGS, f"--csv_path={csv_path}", "--robot.control.detector.threshold=0.011"]
    assert trial.main(changed) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "holds 1 trials of another config" in err
    assert "robot.control.detector.threshold: 0.0099 -> 0.011" in err
    resumed = trial.parse_args([*changed, "--on_config_change=resume"])
    (note,) = trial.check_provenance(resumed, csv_path, 1)
    assert "changed config" in note and "detector.threshold" in note


def test_a_csv_without_a_config_record_is_resumed_with_a_warning(tmp_path):
    from lerobot_dsgrasp.cli import trial

    csv_path = tmp_path / "t.csv"
    _with_one_trial(csv_path)
    cfg = trial.parse_args([*ARGS, f"--csv_path={csv_path}"])
    (note,) = trial.check_provenance(cfg, csv_path, 1)
    assert "no record of their config" in note
    assert trial.check_provenance(cfg, csv_path, 1) == []  # recorded now


def test_an_epsilon_mode_robot_is_refused_by_dsgrasp_trial():
    from lerobot_dsgrasp.cli import trial

    with pytest.raises(ValueError, match=r"robot.gripper_action_mode='epsilon' is invalid"):
        trial.parse_args([*ARGS, "--robot.gripper_action_mode=epsilon"])
