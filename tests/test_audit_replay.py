"""Replay audit: a plain so101_follower dataset (no effort channel) replayed onto the sim."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lerobot_dsgrasp.audit.dataset import load_dataset
from lerobot_dsgrasp.audit.replay import ReplayConfig, replay_dataset, resample, sustained
from lerobot_dsgrasp.cli.audit import main
from lerobot_dsgrasp.gripper import telemetry as tm


def follower_dataset(root, fps, episodes):
    """What lerobot-record writes for a plain so101_follower: positions only."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.feature_utils import hw_to_dataset_features

    pos = tm.motor_features()
    features = {
        **hw_to_dataset_features(pos, "observation"),
        **hw_to_dataset_features(pos, "action"),
    }
    ds = LeRobotDataset.create(
        "local/follower",
        fps=fps,
        features=features,
        root=root,
        robot_type="so101_follower",
        use_videos=False,
        video_backend="pyav",
    )
    for gripper in episodes:
        for g in gripper:
            v = np.array([0, -30, 60, 30, 90, g], dtype=np.float32)
            ds.add_frame({"observation.state": v, "action": v, "task": "pick"})
        ds.save_episode()
    ds.finalize()
    return root


def squeeze(fps, hold_s=2.0):
    """Open, then a teleoperator's 'close all the way' held for hold_s, then open."""
    return np.r_[
        np.full(int(0.3 * fps), 36.0),
        np.full(int(hold_s * fps), 0.0),
        np.full(int(0.3 * fps), 36.0),
    ]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("replay") / "follower"
    return follower_dataset(root, 30, [squeeze(30), np.full(40, 36.0)])


def test_helpers():
    assert sustained(np.array([0, 5, 5, 5, 5, 5, 9, 0.0]), 5) == 5.0
    assert np.isnan(sustained(np.zeros(3), 5))
    idx = resample(30, 30.0)  # 1 s at 30 fps -> 50 ticks of 20 ms
    assert len(idx) == 50 and idx[0] == 0 and idx[-1] == 29
    assert np.all(np.diff(idx) >= 0)
    with pytest.raises(ValueError, match="replay.controller"):
        ReplayConfig(controller="off")


def test_controller_prevents_the_damage_the_recording_would_cause(dataset):
    _, traces = load_dataset(dataset)
    cfg = ReplayConfig(k_n_per_m=4000.0, diameter_mm=40.0)
    crush, idle = replay_dataset(traces, cfg)
    assert crush.n_ticks == pytest.approx(crush.n_frames * 50 / 30, abs=1)
    # commanded fully shut, the servo's force crushes the cube; the strain law holds it
    assert crush.off.damage and crush.off.sustained_pct > 5.0
    assert not crush.on.damage and crush.on.peak_pct < cfg.damage_strain_pct
    assert crush.on.n_grasps >= 1
    # epsilon * k_min / k plus the detection floor, far below the recorded squeeze
    assert crush.on.sustained_pct < cfg.control.epsilon_pct
    assert not idle.off.damage and idle.off.peak_pct < 0.1  # never closed: no contact


def test_cli_side_by_side(dataset, tmp_path, capsys):
    out = tmp_path / "r"
    code = main(
        [
            f"--root={dataset}",
            f"--output_dir={out}",
            "--replay.enabled=true",
            "--replay.k_n_per_m=4000",
            "--fail_on_violation=true",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    assert "off damage" in text and "on damage" in text
    assert "damage in 1/2 episodes with the requests unbounded, 0/2 with the controller on" in text
    assert "the bound broken in 0/2 with the controller on" in text
    report = json.loads((out / "replay.json").read_text())
    assert report["summary"] == {"damaged_off": 1, "damaged_on": 0, "broken_on": 0, "episodes": 2}
    assert (out / "replay_episode_0000.png").is_file()
    # the legend says what each run is (the dataset was not recorded with a controller)
    assert "controller on: bound held" in report["titles"]["0"]
    # a controller that cannot save the cube fails the pipeline
    assert (
        main(
            [
                f"--root={dataset}",
                f"--output_dir={out}",
                "--replay.enabled=true",
                "--replay.controller=fixed_high",
                "--replay.k_n_per_m=2000",
                "--replay.control.f_th_effort=0.5",
                "--plots=false",
                "--episodes=[0]",
                "--fail_on_violation=true",
            ]
        )
        == 1
    )
