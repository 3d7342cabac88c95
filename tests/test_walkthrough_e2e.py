"""The walk-through of docs/lerobot.md ("A policy, end to end"), command for command.

Record simulated grasps with a camera (lerobot-record), train a tiny ACT on CPU
(lerobot-train), roll it out on so101_dsgrasp_sim (lerobot-rollout), audit the rollout
dataset from the robot's telemetry sidecar (dsgrasp-audit): every grasp went through the
controller. Timings are not asserted (the docs give them, measured); the test checks what each
step produced.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lerobot_dsgrasp.gripper import telemetry as tm

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TASK = "grasp the cube and lift it"
CAMERA = ["--robot.camera=true", "--robot.camera_width=64", "--robot.camera_height=48"]


def record(root: Path) -> list[str]:
    return [
        "lerobot-record",
        "--robot.type=so101_dsgrasp_sim",
        "--robot.id=walkthrough",
        *CAMERA,
        "--teleop.type=dsgrasp_scripted",
        "--dataset.repo_id=local/dsgrasp_walkthrough",
        f"--dataset.root={root}",
        f"--dataset.single_task={TASK}",
        "--dataset.num_episodes=3",
        "--dataset.episode_time_s=6",
        "--dataset.reset_time_s=0",
        "--dataset.fps=50",
        "--dataset.video=false",
        "--dataset.push_to_hub=false",
        "--play_sounds=false",
    ]


def train(dataset: Path, out: Path) -> list[str]:
    return [
        "lerobot-train",
        "--policy.type=act",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--policy.pretrained_backbone_weights=null",
        "--policy.dim_model=64",
        "--policy.n_heads=2",
        "--policy.dim_feedforward=128",
        "--policy.n_encoder_layers=1",
        "--policy.n_decoder_layers=1",
        "--policy.chunk_size=10",
        "--policy.n_action_steps=10",
        "--policy.use_vae=false",
        '--policy.normalization_mapping={"VISUAL": "MEAN_STD", "STATE": "MIN_MAX", '
        '"ACTION": "MIN_MAX"}',
        "--dataset.repo_id=local/dsgrasp_walkthrough",
        f"--dataset.root={dataset}",
        "--dataset.video_backend=pyav",
        "--steps=300",
        "--batch_size=8",
        "--num_workers=0",
        "--save_freq=300",
        "--log_freq=100",
        "--trackio.enable=false",
        f"--output_dir={out}",
    ]


def rollout(policy: Path, root: Path) -> list[str]:
    return [
        "lerobot-rollout",
        "--strategy.type=episodic",
        f"--policy.path={policy}",
        "--device=cpu",
        "--robot.type=so101_dsgrasp_sim",
        "--robot.id=walkthrough",
        *CAMERA,
        "--dataset.repo_id=local/rollout_dsgrasp_walkthrough",
        f"--dataset.root={root}",
        f"--dataset.single_task={TASK}",
        "--dataset.num_episodes=2",
        "--dataset.episode_time_s=6",
        "--dataset.reset_time_s=0",
        "--dataset.fps=50",
        "--fps=50",
        "--dataset.video=false",
        "--dataset.push_to_hub=false",
        "--play_sounds=false",
    ]


def run(cmd: list[str], tmp: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "HF_LEROBOT_HOME": str(tmp / "hf_lerobot"),  # the sidecars' default root is under it
        "OMP_NUM_THREADS": "1",  # docs/lerobot.md: torch's threads fight the loop on 2 cores
    }
    out = subprocess.run(
        [str(BIN / cmd[0]), *cmd[1:]],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=timeout,
    )
    assert out.returncode == 0, f"{cmd[0]} failed:\n{out.stdout[-2000:]}\n{out.stderr[-4000:]}"
    # no FFmpeg for torchcodec on this machine: pyav, and no traceback (README, "Video decoding")
    assert "Traceback" not in out.stdout + out.stderr, f"{cmd[0]}:\n{out.stderr[-4000:]}"
    return out


def test_record_train_rollout_audit(tmp_path):
    from lerobot.datasets import LeRobotDataset

    grasps, model, rolled = tmp_path / "grasps", tmp_path / "train", tmp_path / "rollout"
    run(record(grasps), tmp_path)
    ds = LeRobotDataset("local/dsgrasp_walkthrough", root=grasps)
    assert ds.num_episodes == 3
    assert ds.features["observation.state"]["names"] == list(tm.motor_features())
    assert tuple(ds.features["observation.images.front"]["shape"]) == (48, 64, 3)

    run(train(grasps, model), tmp_path)
    policy = model / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((policy / "config.json").read_text())
    assert config["type"] == "act"
    assert config["input_features"]["observation.state"]["shape"] == [6]  # what rollout gives

    run(rollout(policy, rolled), tmp_path)
    rds = LeRobotDataset("local/rollout_dsgrasp_walkthrough", root=rolled)
    assert rds.num_episodes == 2

    report = tmp_path / "audit"
    out = run(
        ["dsgrasp-audit", f"--root={rolled}", f"--output_dir={report}", "--plots=false"], tmp_path
    )
    assert "telemetry from the sidecar: 2 episode(s) aligned" in out.stdout, out.stdout
    audit = json.loads((report / "audit.json").read_text())
    grasps_ = [g for g in audit["grasps"] if g["grasp"] >= 0]
    assert grasps_, "the policy never closed the gripper: " + out.stdout
    # every grasp went through the controller: it latched contact and committed, at the
    # robot's bound (the verdicts themselves, bound and damage, are the audit's: an undertrained
    # policy may twist a held cube with the arm, docs/lerobot.md)
    assert all(g["epsilon_pct"] == pytest.approx(1.5) for g in grasps_)
    # Each close either latched and committed, or the controller aborted it with a named
    # fault (an undertrained policy may close beside the cube: NO_LATCH, the jaw stopped at the
    # net). Which one a run gets depends on the policy lerobot-train produced from this
    # recording's frames, which vary with the wall-clock loop.
    for g in grasps_:
        latched = g["contact_tick"] is not None and g["commit_tick"] is not None
        # or the policy opened its request again before the latch (nothing squeezed)
        assert latched or (g["aborted"] and g["faults"]) or g["released_before_commit"], g
    assert all(g["true_peak_pct"] is not None for g in grasps_)  # ground truth: sidecar only

    # the rollout's robot session: its warm-up observation and its return to the initial
    # position are ticks that are not frames, and did not confuse the alignment
    from lerobot_dsgrasp.gripper.sidecar import find_sessions, read_session

    sessions = [read_session(p) for p in find_sessions(tmp_path / "hf_lerobot/dsgrasp_telemetry")]
    (rollout_session,) = [s for s in sessions if "lerobot-rollout" in " ".join(s.manifest["argv"])]
    n_complete, n_other = rollout_session.complete.sum(), (~rollout_session.complete).sum()
    # the frames, plus the first tick of each return to the initial position (between the
    # episodes, and at teardown): its observation then its first interpolated action
    assert n_complete == rds.num_frames + 2, (n_complete, rds.num_frames)
    assert n_other >= 50  # the warm-up observation, the returns' actions without observations
    assert np.nanmax(rollout_session.telemetry[tm.ACTIVE]) == 1.0
