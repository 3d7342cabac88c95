"""lerobot-eval runs the dsgrasp_sim env and the dsgrasp_reference policy, found by plugin
discovery alone, and each episode's metrics (info["metrics"]) land in eval's own
eval_info.json; each env process prints one summary line at the end."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

BIN = Path(sys.executable).parent


# the strain run is make test's quick form of lerobot-eval; the fixed_high one, the same path
# with the damage the baseline does, runs in the slow tier
@pytest.mark.parametrize(
    ("controller", "damaged"),
    [("strain", False), pytest.param("fixed_high", True, marks=pytest.mark.slow)],
)
def test_lerobot_eval_keeps_each_episodes_metrics_in_eval_info(tmp_path, controller, damaged):
    out = tmp_path / "eval"
    proc = subprocess.run(
        [
            str(BIN / "lerobot-eval"),
            "--policy.type=dsgrasp_reference",
            "--env.type=dsgrasp_sim",
            f"--env.controller={controller}",
            "--eval.n_episodes=2",
            "--eval.batch_size=2",
            f"--output_dir={out}",
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "HF_HUB_OFFLINE": "1"},
        cwd=tmp_path,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    info = json.loads((out / "eval_info.json").read_text())
    (task,) = info["per_task"]
    episodes = task["metrics"]["per_episode"]
    assert sorted(e["seed"] for e in episodes) == [1000, 1001]
    for e in episodes:
        m = e["metrics"]
        assert m["grasp"] == 1.0 and m["damage"] == float(damaged)
        assert e["success"] == (not damaged)
        assert m["epsilon_pct"] == pytest.approx(1.5)
        assert m["fault_code"] == 0.0 and m["peak_true_strain_pct"] > 0
        assert (m["peak_true_strain_pct"] > 1.5) == damaged
    assert info["overall"]["pc_success"] == (0.0 if damaged else 100.0)
    # one summary line per env process (eval's async workers: one each)
    lines = re.findall(
        rf"dsgrasp_sim \({controller}\): (\d+) episodes run, grasp (\d+)/\d+, damage (\d+)/",
        proc.stdout,
    )
    assert lines and [sum(int(x[i]) for x in lines) for i in range(3)] == [2, 2, 2 * damaged]
    # its loop has no fps flag to be told about
    assert "--fps=50" not in proc.stdout + proc.stderr


def test_the_env_does_not_ask_for_a_50_fps_loop():
    from lerobot_dsgrasp.envs.config import DsgraspSimEnvConfig
    from lerobot_dsgrasp.envs.grasp_env import GraspLiftEnv

    env = GraspLiftEnv(DsgraspSimEnvConfig(telemetry_sidecar=False).robot_config())
    try:
        obs, _ = env.reset(seed=1)
        ticks = iter(range(0, 10**6, 100))
        env.robot.loop_rate.clock = lambda: next(ticks) / 1000.0  # a 10 Hz wall clock
        for _ in range(60):  # a recording robot warns after 50 such intervals
            env.step(obs["agent_pos"])
        assert env.robot.loop_rate.warning is None and not env.robot.loop_rate.enabled
    finally:
        env.close()


def test_the_reference_policy_leaves_the_jaw_where_it_is_during_the_approach():
    from lerobot_dsgrasp.policies.configuration_dsgrasp_reference import DsgraspReferenceConfig
    from lerobot_dsgrasp.policies.modeling_dsgrasp_reference import DsgraspReferencePolicy

    cfg = DsgraspReferenceConfig()
    policy = DsgraspReferencePolicy(cfg)
    state = torch.tensor([[0, 0, 0, 0, 0, 31.5], [0, 0, 0, 0, 0, 33.25]])
    policy.reset()
    first = policy.select_action({"observation.state": state})
    assert first[:, 5].tolist() == [31.5, 33.25]  # each env's own jaw, not the wide open
    for _ in range(cfg.ticks("approach")):
        closing = policy.select_action({"observation.state": state})
    assert closing[:, 5].tolist() == [cfg.gripper_close] * 2
    with pytest.raises(NotImplementedError, match="nothing to train"):
        policy.forward({})
