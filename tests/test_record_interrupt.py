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
        # The child must act on SIGINT even when this test runs in a background job, whose
        # children inherit SIGINT ignored.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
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
    # The saved episode is whole: its frames are a run of the robot's own ticks (the sidecar
    # the robot wrote until the interrupt), and the interrupted one's ticks came after it.
    # How many frames a 3 s episode gets depends on the machine's load: not asserted.
    from lerobot_dsgrasp.audit.dataset import load_dataset
    from lerobot_dsgrasp.audit.telemetry import attach_telemetry
    from lerobot_dsgrasp.gripper.sidecar import find_sessions, read_session

    sidecars = tmp_path / "hf" / "dsgrasp_telemetry"
    info, traces = load_dataset(root)
    _, source = attach_telemetry(info, traces, sidecars)
    (match,) = source.matches
    assert match.first_tick <= 1 and match.last_tick - match.first_tick + 1 == ds.num_frames
    (session,) = [read_session(p) for p in find_sessions(sidecars)]
    assert session.complete.sum() > ds.num_frames + 10
