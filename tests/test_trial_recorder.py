"""dsgrasp-trial's dataset recorder: every finished trial survives a hard kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from lerobot_dsgrasp.audit.dataset import load_dataset

REPO = Path(__file__).resolve().parents[1]
# Two finished trials, then a SIGKILL in the middle of the third (an operator killing the
# process, or the machine losing power while the arm is mid-grasp).
SESSION = """
import os, signal, sys
from lerobot_dsgrasp.hardware.recorder import DatasetRecorder

class Robot:
    name = "fake"
    observation_features = {"gripper.pos": float, "gripper.effort": float}
    action_features = {"gripper.pos": float}

rec = DatasetRecorder(sys.argv[1], "local/kill", fps=50, task="grasp")
for trial in range(3):
    rec.start(Robot())
    for i in range(20):
        rec.frame({"gripper.pos": 40.0 - i, "gripper.effort": 0.1}, {"gripper.pos": 0.0})
    if trial == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    print(rec.save(), flush=True)
"""


def _run(root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_LEROBOT_HOME": str(root.parent / "hf")}
    return subprocess.run(
        [sys.executable, "-c", SESSION, str(root)],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=300,
    )


def test_finished_trials_survive_a_sigkill_and_a_rerun_appends(tmp_path):
    root = tmp_path / "trials"
    out = _run(root)
    assert out.returncode == -signal.SIGKILL, out.stderr[-2000:]
    assert out.stdout.split() == ["0", "1"]
    info, traces = load_dataset(root)
    assert info.total_episodes == 2 and [len(t) for t in traces] == [20, 20]
    # the rerun of the session reopens it and appends after the two durable episodes
    out = _run(root)
    assert out.stdout.split() == ["2", "3"], out.stderr[-2000:]
    info, traces = load_dataset(root)
    assert [t.episode_index for t in traces] == [0, 1, 2, 3]
    assert all(t.state["gripper.pos"][0] == 40.0 for t in traces)
