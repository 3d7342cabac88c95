"""An interrupted lerobot-record keeps every episode already saved (Ctrl-C mid-episode)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
REPO_ID = "local/dsgrasp_interrupt"
EPISODE_S = 3.0
FPS = 50


def test_ctrl_c_mid_episode_keeps_saved_episodes(tmp_path):
    root = tmp_path / "dataset"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_LEROBOT_HOME": str(tmp_path / "hf")}
    proc = subprocess.Popen(
        [
            str(BIN / "lerobot-record"),
            "--robot.type=so101_dsgrasp_sim",
            "--robot.id=interrupt",
            "--robot.object_diameter_mm=40",
            "--teleop.type=dsgrasp_scripted",
            f"--dataset.repo_id={REPO_ID}",
            f"--dataset.root={root}",
            "--dataset.num_episodes=5",
            f"--dataset.episode_time_s={EPISODE_S}",
            "--dataset.reset_time_s=0",
            f"--dataset.fps={FPS}",
            "--dataset.video=false",
            "--dataset.push_to_hub=false",
            "--dataset.single_task=grasp the cube",
            "--play_sounds=false",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=REPO,
    )
    log = []
    deadline = time.monotonic() + 300
    try:
        # lerobot-record announces each episode; the second announcement means the first
        # was saved. Interrupt half way through the second.
        for line in proc.stderr:
            log.append(line)
            if "Recording episode 1" in line:
                time.sleep(EPISODE_S / 2)
                proc.send_signal(signal.SIGINT)
                break
            assert time.monotonic() < deadline, "".join(log[-30:])
        log.extend(proc.stderr)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset(REPO_ID, root=root)
    assert ds.num_episodes == 1, "".join(log[-30:])
    # the saved episode is whole: lerobot-record stops it by wall clock, so a loaded machine
    # records a few frames fewer (its loop overruns), never a cut one
    assert 0.85 * EPISODE_S * FPS <= ds.num_frames <= EPISODE_S * FPS + 2
