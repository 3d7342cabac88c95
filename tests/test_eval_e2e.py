"""lerobot-eval runs the dsgrasp_sim env and the dsgrasp_reference policy, found by plugin
discovery alone, and the per-episode records land beside eval's own output."""

from __future__ import annotations

import json
import os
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
def test_lerobot_eval_writes_the_episode_records_beside_its_own(tmp_path, controller, damaged):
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
    rows = [json.loads(line) for line in (out / "dsgrasp_episodes.jsonl").read_text().splitlines()]
    assert sorted(r["seed"] for r in rows) == [1000, 1001]  # the genuine rollouts only
    for r in rows:
        assert r["grasp"] and r["damage"] == damaged and r["success"] == (not damaged)
        assert r["controller"] == controller and r["epsilon_pct"] == pytest.approx(1.5)
        assert r["fault_code"] == 0 and r["peak_true_strain_pct"] > 0
    assert info["overall"]["pc_success"] == (0.0 if damaged else 100.0)
    # eval ends with the env's one-line summary; its loop has no fps flag to be told about
    last = proc.stdout.strip().splitlines()[-1]
    assert last.startswith(f"dsgrasp_sim: 2 episode(s): grasp 2/2, damage {2 if damaged else 0}/2")
    assert "--fps=50" not in proc.stdout + proc.stderr


def test_the_summary_line_counts_this_runs_episodes(tmp_path):
    from lerobot_dsgrasp.envs.config import _read_records, episodes_summary

    path = tmp_path / "e.jsonl"
    old = {"grasp": True, "damage": True, "peak_true_strain_pct": 9.0, "epsilon_pct": 1.5}
    new = [
        {"grasp": True, "damage": False, "peak_true_strain_pct": 1.2, "epsilon_pct": 1.5,
         "relief_events": 3},
        {"grasp": False, "damage": True, "peak_true_strain_pct": 2.5, "epsilon_pct": 1.5},
    ]  # fmt: skip
    path.write_text("".join(json.dumps(r) + "\n" for r in [old, *new]))
    line = episodes_summary(_read_records(path, 1), path)  # an earlier run's line left out
    assert line == (
        f"dsgrasp_sim: 2 episode(s): grasp 1/2, damage 1/2, peak true strain 2.50 % (epsilon "
        f"1.50 %), relief acts 3 (records: {path})"
    )
    assert episodes_summary([], path).startswith("dsgrasp_sim: no episode finished")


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
