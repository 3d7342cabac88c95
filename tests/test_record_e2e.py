"""End to end through LeRobot's own CLIs: lerobot-record of the simulated robot (as a
subprocess, flags and --config_path) with the defaults (observation.state = the six joint
positions, the telemetry in the robot's sidecar), the dataset read back offline and aligned
to its sidecar, dsgrasp-audit on it, lerobot-replay."""

from __future__ import annotations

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
REPO_ID = "local/dsgrasp_e2e"
# A shortened grasp script (3.3 s) so the test records quickly; same phases as the default.
SHORT_SCRIPT = [
    "--teleop.close_s=1.4",
    "--teleop.lift_s=0.5",
    "--teleop.hold_s=0.4",
    "--teleop.lower_s=0.4",
    "--teleop.open_s=0.4",
]
EPISODE_S = "3.8"  # the 3.3 s script and an idle tail, down to a 43 Hz loop


def _env(tmp: Path) -> dict[str, str]:
    return {**os.environ, "HF_HUB_OFFLINE": "1", "HF_LEROBOT_HOME": str(tmp / "hf_lerobot")}


def _sidecars(tmp: Path) -> Path:
    """Where the robots of these recordings wrote their sidecars: the default root under the
    HF_LEROBOT_HOME the subprocesses got."""
    return tmp / "hf_lerobot" / "dsgrasp_telemetry"


def _record(args: list[str], tmp: Path) -> subprocess.CompletedProcess:
    out = subprocess.run(
        [str(BIN / "lerobot-record"), *args],
        capture_output=True,
        text=True,
        env=_env(tmp),
        cwd=REPO,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    # this machine has no FFmpeg for torchcodec: LeRobot falls back to pyav without a traceback
    assert "Traceback" not in out.stdout + out.stderr, out.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rec")
    root = tmp / "dataset"
    _record(
        [
            "--robot.type=so101_dsgrasp_sim",
            "--robot.id=e2e",
            "--robot.object_diameter_mm=40",
            "--teleop.type=dsgrasp_scripted",
            *SHORT_SCRIPT,
            f"--dataset.repo_id={REPO_ID}",
            f"--dataset.root={root}",
            "--dataset.num_episodes=2",
            f"--dataset.episode_time_s={EPISODE_S}",
            "--dataset.reset_time_s=0",
            "--dataset.fps=50",
            "--dataset.video=false",
            "--dataset.push_to_hub=false",
            "--dataset.single_task=grasp the cube",
            "--play_sounds=false",
        ],
        tmp,
    )
    return tmp, root


def _load(root):
    from lerobot.datasets import LeRobotDataset

    return LeRobotDataset(REPO_ID, root=root)


def _episodes(root, sidecars: Path):
    """Per episode: (state and telemetry columns aligned from the sidecar, action array)."""
    from lerobot_dsgrasp.audit.dataset import load_dataset
    from lerobot_dsgrasp.audit.telemetry import attach_telemetry

    info, traces = load_dataset(root)
    traces, source = attach_telemetry(info, traces, sidecars)
    assert source.kind == "sidecar"
    return [(t.state, np.stack([t.action[n] for n in info.action_names], axis=1)) for t in traces]


def test_recorded_dataset_holds_what_a_policy_sees_and_the_sidecar_the_rest(recorded):
    from lerobot_dsgrasp.gripper.sidecar import find_sessions, read_session

    tmp, root = recorded
    ds = _load(root)
    assert ds.num_episodes == 2 and ds.fps == 50
    assert ds.meta.robot_type == "so101_dsgrasp_sim"
    # the state a policy trains on: so101_follower's six joint positions, nothing else
    assert ds.features["observation.state"]["names"] == list(tm.motor_features())
    assert ds.features["action"]["names"][-1] == "gripper.pos"
    (session,) = [read_session(p) for p in find_sessions(_sidecars(tmp))]
    m = session.manifest
    assert m["robot_type"] == "so101_dsgrasp_sim" and m["robot_id"] == "e2e"
    assert m["config"]["control"]["epsilon_pct"] == 1.5 and m["jaw"]["close_dir"] == -1.0
    for key in (*tm.CONTROLLER_KEYS, *tm.SIM_KEYS):
        assert key in session.telemetry
    assert session.complete.sum() >= ds.num_frames


def test_each_episode_is_one_bounded_grasp(recorded):
    tmp, root = recorded
    eps, k_min, k = 0.015, 2000.0, 4000.0
    for state, action in _episodes(root, _sidecars(tmp)):
        contact = state[tm.CONTACT] > 0
        assert contact.any() and not contact[0]  # a fresh grasp, not the last one's hold
        hold = state[tm.PHASE] == 4.0
        assert hold.any()
        # the gripper channel of `action` is the teleop's request, not the controller's goal
        assert set(np.unique(action[:, -1])) == {0.0, 36.0}
        first_hold = np.argmax(hold)
        at_stop = state[tm.TRUE_STRAIN][first_hold : first_hold + 10]
        # eps * k_min / k = 0.75 %; the detection floor at k = 4000, D = 40 mm is 0.998 %
        assert 0.0 < at_stop.max() <= max(eps * k_min / k, 0.00998) * 1.1
        assert state[tm.STRAIN_HAT][hold].max() < 2 * eps


def test_record_from_the_sim_yaml(recorded):
    tmp, _ = recorded
    root = tmp / "from_yaml"
    _record(
        [
            f"--config_path={REPO / 'configs/record_so101_dsgrasp_sim.yaml'}",
            f"--dataset.root={root}",
            # its own sidecar folder: with the same seed and cube this recording's first
            # episode could equal the flags recording's, which the audit would refuse as
            # ambiguous
            f"--robot.telemetry_dir={tmp / 'yaml_sidecars'}",
            "--dataset.num_episodes=1",
            f"--dataset.episode_time_s={EPISODE_S}",
            *SHORT_SCRIPT,
        ],
        tmp,
    )
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset("local/dsgrasp_sim", root=root)
    assert ds.num_episodes == 1
    ((state, _),) = _episodes(root, tmp / "yaml_sidecars")
    assert (state[tm.CONTACT] > 0).any()


def test_dsgrasp_audit_reads_a_default_recording_from_its_sidecar(recorded, tmp_path):
    tmp, root = recorded
    out = subprocess.run(
        [
            str(BIN / "dsgrasp-audit"),
            f"--root={root}",
            f"--output_dir={tmp_path / 'audit'}",
            "--plots=false",
        ],
        capture_output=True,
        text=True,
        env=_env(tmp),  # the default root under this HF_LEROBOT_HOME: no flag needed
        timeout=300,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "telemetry from the sidecar: 2 episode(s) aligned" in out.stdout
    # the ground truth, from the sidecar only: both grasps stayed under epsilon, so both held
    # (in simulation the verdict is the ground truth: tests/test_audit_verdicts.py)
    assert "2 grasp(s) in 2 episode(s): 2 held, 0 broken" in out.stdout
    assert "0 damaged, true strain above epsilon in 0" in out.stdout


def test_real_robot_yaml_parses_into_a_record_config():
    import draccus
    from lerobot.scripts.lerobot_record import RecordConfig

    import lerobot_robot_dsgrasp  # noqa: F401

    cfg = draccus.parse(
        RecordConfig, config_path=str(REPO / "configs/record_so101_dsgrasp.yaml"), args=[]
    )
    from lerobot.teleoperators.so_leader import SOLeaderTeleopConfig

    assert cfg.robot.type == "so101_dsgrasp"
    assert isinstance(cfg.teleop, SOLeaderTeleopConfig)  # registered as so100/so101_leader
    assert cfg.robot.control.close_during_warmup is False
    assert cfg.robot.control.detector.threshold == 20.0


def test_replay_onto_the_sim_robot_reproduces_the_recording(recorded, monkeypatch, tmp_path):
    """Episode 0 started from a fresh scene; replaying its actions onto a fresh sim robot with
    the same seed must reproduce the recorded states (the simulation is deterministic)."""
    import lerobot.scripts.lerobot_replay as replay_script
    from lerobot.scripts.lerobot_replay import DatasetReplayConfig, ReplayConfig

    from lerobot_dsgrasp.robots import SO101DsgraspSimConfig

    tmp, root = recorded
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    seen: list[dict] = []
    make = replay_script.make_robot_from_config

    def capture(cfg):
        robot = make(cfg)
        get = robot.get_observation

        def observe():
            obs = get()
            seen.append({**robot.telemetry, **obs})
            return obs

        robot.get_observation = observe
        return robot

    monkeypatch.setattr(replay_script, "make_robot_from_config", capture)
    replay_script.replay(
        ReplayConfig(
            robot=SO101DsgraspSimConfig(
                id="e2e", object_diameter_mm=40.0, telemetry_dir=str(tmp_path / "replay")
            ),
            dataset=DatasetReplayConfig(repo_id=REPO_ID, episode=0, root=str(root), fps=50),
            play_sounds=False,
        )
    )
    (state, _), _ = _episodes(root, _sidecars(tmp))
    assert len(seen) == len(state[tm.CONTACT])
    for key in ("gripper.pos", tm.CONTACT, tm.PHASE, tm.TRUE_STRAIN):
        replayed = np.array([o[key] for o in seen], dtype=np.float32)
        np.testing.assert_allclose(replayed, state[key], rtol=1e-5, atol=1e-6, err_msg=key)


def test_teleoperate_drives_the_sim_robot(monkeypatch):
    import lerobot.scripts.lerobot_teleoperate as teleop_script
    from lerobot.scripts.lerobot_teleoperate import TeleoperateConfig

    from lerobot_dsgrasp.robots import SO101DsgraspSimConfig
    from lerobot_dsgrasp.teleop import ScriptedGraspTeleopConfig

    robots = []
    make = teleop_script.make_robot_from_config

    def capture(cfg):
        robots.append(make(cfg))
        return robots[-1]

    monkeypatch.setattr(teleop_script, "make_robot_from_config", capture)
    teleop_script.teleoperate(
        TeleoperateConfig(
            teleop=ScriptedGraspTeleopConfig(restart_after_gap_s=None),
            robot=SO101DsgraspSimConfig(id="tele", telemetry_sidecar=False),
            fps=50,
            teleop_time_s=1.2,
        )
    )
    (robot,) = robots
    # the script's close phase started within the 1.2 s: the controller took the gripper
    assert robot.gate.n_grasps == 1 and robot.gate.ctrl.state.tick > 5
