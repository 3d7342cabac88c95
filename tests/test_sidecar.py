"""The telemetry sidecar (gripper/sidecar.py) and its alignment to datasets (audit/telemetry.py)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from lerobot_dsgrasp.audit.dataset import DatasetError, load_dataset
from lerobot_dsgrasp.audit.episode import audit_episode
from lerobot_dsgrasp.audit.telemetry import attach_telemetry
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.sidecar import (
    HAS_ACTION,
    HAS_OBS,
    SidecarWriter,
    default_root,
    find_sessions,
    read_session,
)
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
from lerobot_dsgrasp.teleop.script import GraspScript, GraspScriptConfig

STATE = ["a.pos", "b.pos"]
ACTION = ["a.pos", "b.pos"]


def writer(root, **kw):
    return SidecarWriter(
        root, robot_type="toy", robot_id="t", state_names=STATE, action_names=ACTION, manifest=kw
    )


def test_records_round_trip_exactly_in_float32_with_every_telemetry_key(tmp_path):
    w = writer(tmp_path, config={"x": 1})
    w.observe({"a.pos": 0.1, "b.pos": 1 / 3}, {"gripper.effort": 0.25, "dsgrasp.new_key": 7.0})
    w.act({"a.pos": 2 / 3, "b.pos": math.pi, "ignored.pos": 1.0})
    w.observe({"a.pos": 0.2, "b.pos": 0.3}, {"gripper.effort": 0.5, "dsgrasp.new_key": 8.0})
    w.observe({"a.pos": 0.4, "b.pos": 0.5}, {"gripper.effort": 0.75, "dsgrasp.new_key": 9.0})
    w.act({"a.pos": 1.0})  # b missing: NaN
    w.act({"a.pos": 5.0, "b.pos": 6.0})  # an action without a fresh observation
    w.close()
    s = read_session(w.path)
    assert s.manifest["robot_type"] == "toy" and s.manifest["config"] == {"x": 1}
    assert list(s.tick) == [0, 1, 2, 3]
    assert list(s.flags) == [HAS_OBS | HAS_ACTION, HAS_OBS, HAS_OBS | HAS_ACTION, HAS_ACTION]
    assert list(s.complete) == [True, False, True, False]
    assert s.state[0].tolist() == [np.float32(0.1), np.float32(1 / 3)]
    assert s.action[0].tolist() == [np.float32(2 / 3), np.float32(math.pi)]
    assert s.action[2][0] == 1.0 and math.isnan(s.action[2][1])
    assert s.telemetry["dsgrasp.new_key"][:3].tolist() == [7.0, 8.0, 9.0]  # not hard-coded
    assert math.isnan(s.telemetry["gripper.effort"][3])
    assert np.all(np.diff(s.t) >= 0)


def test_a_new_telemetry_key_mid_session_opens_a_new_file(tmp_path):
    w = writer(tmp_path)
    w.observe({"a.pos": 1.0, "b.pos": 2.0}, {"k1": 1.0})
    w.act({"a.pos": 1.0, "b.pos": 2.0})
    w.observe({"a.pos": 1.0, "b.pos": 2.0}, {"k1": 2.0, "dsgrasp.fault_code": 3.0})
    w.act({"a.pos": 1.0, "b.pos": 2.0})
    w.close()
    assert len(list(w.path.glob("ticks_*.bin"))) == 2
    s = read_session(w.path)
    assert s.telemetry["k1"].tolist() == [1.0, 2.0]
    code = s.telemetry["dsgrasp.fault_code"]
    assert math.isnan(code[0]) and code[1] == 3


def test_a_torn_last_record_is_dropped(tmp_path):
    w = writer(tmp_path)
    for i in range(5):
        w.observe({"a.pos": i, "b.pos": i}, {"k": float(i)})
        w.act({"a.pos": i, "b.pos": i})
    w.close()
    (f,) = w.path.glob("ticks_*.bin")
    f.write_bytes(f.read_bytes()[:-7])
    s = read_session(w.path)
    assert len(s) == 4 and s.torn_bytes > 0


def test_the_default_root_follows_hf_lerobot_home(monkeypatch, tmp_path):
    monkeypatch.setenv("HF_LEROBOT_HOME", str(tmp_path / "home"))
    assert default_root() == tmp_path / "home" / "dsgrasp_telemetry"
    monkeypatch.delenv("HF_LEROBOT_HOME")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    assert default_root() == tmp_path / "hf" / "lerobot" / "dsgrasp_telemetry"


KILLED = textwrap.dedent(
    """
    import os, signal, sys, time
    from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
    robot = SO101DsgraspSim(SO101DsgraspSimConfig(id="kill", telemetry_dir=sys.argv[1]))
    robot.connect()
    obs = robot.get_observation()
    for i in range(int(sys.argv[2])):
        robot.send_action({**{k: obs[k] for k in robot.action_features}, "gripper.pos": 0.0})
        obs = robot.get_observation()
    print("ready", flush=True)
    time.sleep(600)
    """
)


def test_a_sigkilled_session_keeps_every_tick_written(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED, str(tmp_path), "137"],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "HF_HUB_OFFLINE": "1"},
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        os.kill(proc.pid, signal.SIGKILL)  # no disconnect, no close, no atexit
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    (path,) = find_sessions(tmp_path)
    s = read_session(path)
    assert s.complete.sum() == 137 and s.torn_bytes == 0
    assert s.telemetry[tm.ACTIVE][1:137].min() == 1.0  # the close went through the controller


# -- alignment ------------------------------------------------------------------------------
def _dataset(root, robot, frames_per_episode: list[list[tuple[dict, dict]]]):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.feature_utils import build_dataset_frame, hw_to_dataset_features

    obs_ft = {k: v for k, v in robot.observation_features.items() if v is float}
    features = {
        **hw_to_dataset_features(obs_ft, "observation"),
        **hw_to_dataset_features(robot.action_features, "action"),
    }
    ds = LeRobotDataset.create(
        "local/sidecar_test",
        fps=50,
        features=features,
        root=root,
        robot_type=robot.name,
        use_videos=False,
        video_backend="pyav",
    )
    for frames in frames_per_episode:
        for obs, action in frames:
            ds.add_frame(
                {
                    **build_dataset_frame(ds.features, obs, "observation"),
                    **build_dataset_frame(ds.features, action, "action"),
                    "task": "grasp",
                }
            )
        ds.save_episode()
    ds.finalize()


def _record_session(telemetry_dir, seed=0, n_episodes=2):
    """A robot session as lerobot-rollout / lerobot-record run one: a warm-up observation, a
    reset loop between episodes, a re-recorded (discarded) episode, a teardown move of
    actions without observations. Returns the frames that make the dataset."""
    cfg = GraspScriptConfig(close_s=1.2, lift_s=0.4, hold_s=0.2, lower_s=0.3, open_s=0.2)
    script = GraspScript(cfg)
    robot = SO101DsgraspSim(
        SO101DsgraspSimConfig(id="align", seed=seed, telemetry_dir=str(telemetry_dir))
    )
    robot.connect()
    robot.get_observation()  # lerobot-rollout's initial position capture: not a frame

    def loop(n):
        out = []
        for t in range(n):
            obs = robot.get_observation()
            action = script.action(t)
            robot.send_action(action)
            out.append((obs, action))
        return out

    episodes = []
    for ep in range(n_episodes):
        if ep == 1:
            loop(40)  # an episode recorded, then discarded and re-recorded
        episodes.append(loop(cfg.cycle_ticks + 10))
        loop(15)  # the reset loop: ticks, not frames
    pose = {k: v for k, v in episodes[0][0][0].items() if k.endswith(".pos")}
    for _ in range(20):
        robot.send_action(pose)  # the return to the initial position: actions only
    robot.disconnect()
    return robot, episodes


def test_episodes_align_to_their_ticks_and_non_frames_do_not_confuse_it(tmp_path):
    robot, episodes = _record_session(tmp_path / "telemetry")
    _dataset(tmp_path / "ds", robot, episodes)
    info, traces = load_dataset(tmp_path / "ds")
    assert info.state_names == list(tm.motor_features())  # the default: what a policy sees
    traces, source = attach_telemetry(info, traces, tmp_path / "telemetry")
    assert source.kind == "sidecar" and [m.episode for m in source.matches] == [0, 1]
    (path,) = find_sessions(tmp_path / "telemetry")
    s = read_session(path)
    for trace, frames, m in zip(traces, episodes, source.matches, strict=True):
        assert m.last_tick - m.first_tick + 1 == len(frames)
        rows = np.flatnonzero(s.tick == m.first_tick)[0] + np.arange(len(frames))
        np.testing.assert_array_equal(trace.state[tm.STRAIN_HAT], s.telemetry[tm.STRAIN_HAT][rows])
        assert trace.close_dir == -1.0  # the manifest's jaw mapping
        (grasp,) = audit_episode(trace)
        assert grasp.contact_tick is not None and grasp.bound_held and not grasp.damage
        assert grasp.true_peak_pct is not None  # the ground truth, from the sidecar only
    # the discarded take and the reset loops sit between the two episodes' ticks
    assert source.matches[1].first_tick - source.matches[0].last_tick > 15 + 40


def test_an_episode_without_ticks_or_with_two_is_refused_by_name(tmp_path):
    robot, episodes = _record_session(tmp_path / "t1", n_episodes=1)
    _dataset(tmp_path / "ds", robot, episodes)
    info, traces = load_dataset(tmp_path / "ds")
    with pytest.raises(DatasetError, match="no telemetry sidecar"):
        attach_telemetry(info, traces, tmp_path / "empty")
    # the same seed twice: a deterministic simulation records the same ticks again
    _record_session(tmp_path / "t1", n_episodes=1)
    with pytest.raises(DatasetError, match=r"episode 0: its \d+ frames match 2 runs"):
        attach_telemetry(info, traces, tmp_path / "t1")
    one = find_sessions(tmp_path / "t1")[0]
    assert len(attach_telemetry(info, traces, one)[1].matches) == 1  # one session: chosen
    # a session of another seed has no such ticks
    _record_session(tmp_path / "t2", seed=7, n_episodes=1)
    with pytest.raises(DatasetError, match="episode 0: its .* frames .* match no run"):
        attach_telemetry(info, traces, tmp_path / "t2")


def test_telemetry_in_state_still_audits_from_the_state(tmp_path):
    robot = SO101DsgraspSim(
        SO101DsgraspSimConfig(id="old", telemetry_in_state=True, telemetry_sidecar=False)
    )
    assert tm.STRAIN_HAT in robot.observation_features
    assert not set(tm.SIM_KEYS) & set(robot.observation_features)  # never the ground truth
    script = GraspScript(GraspScriptConfig(close_s=1.2, lift_s=0.2, hold_s=0.2, lower_s=0.2))
    robot.connect()
    frames = []
    for t in range(script.config.cycle_ticks):
        obs = robot.get_observation()
        robot.send_action(script.action(t))
        frames.append((obs, script.action(t)))
    robot.disconnect()
    _dataset(tmp_path / "ds", robot, [frames])
    info, traces = load_dataset(tmp_path / "ds")
    traces, source = attach_telemetry(info, traces, tmp_path / "nothing_here")
    assert source.kind == "observation.state" and not source.matches
    (grasp,) = audit_episode(traces[0])
    assert grasp.contact_tick is not None and grasp.true_peak_pct is None


def test_an_observation_no_action_followed_is_written_at_disconnect(tmp_path):
    robot = SO101DsgraspSim(SO101DsgraspSimConfig(id="c", telemetry_dir=str(tmp_path)))
    robot.connect()
    robot.get_observation()
    robot.disconnect()  # the last observation, with no action, is written at close
    (path,) = find_sessions(tmp_path)
    s = read_session(path)
    assert len(s) == 1 and s.flags[0] == HAS_OBS


def test_dsgrasp_attach_writes_a_copy_that_audits_without_its_sidecar(tmp_path, capsys):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_dsgrasp.audit.dataset import TELEMETRY
    from lerobot_dsgrasp.cli.attach import main

    robot, episodes = _record_session(tmp_path / "telemetry")
    _dataset(tmp_path / "ds", robot, episodes)
    out = tmp_path / "copy"
    args = [f"--root={tmp_path / 'ds'}", f"--output_dir={out}"]
    assert main([*args, f"--telemetry_dir={tmp_path / 'telemetry'}"]) == 0
    assert "dsgrasp.telemetry" in capsys.readouterr().out
    copy = LeRobotDataset("local/copy", root=out)
    names = copy.features[TELEMETRY]["names"]
    assert tm.TRUE_STRAIN in names and tm.STRAIN_HAT in names
    # the state is untouched, and no policy reads the telemetry (nor the ground truth in it)
    assert copy.features["observation.state"]["names"] == list(tm.motor_features())
    assert TELEMETRY not in dataset_to_policy_features(copy.features)
    info, traces = load_dataset(out)
    traces, source = attach_telemetry(info, traces, tmp_path / "no_sidecar_here")
    assert source.kind == "dsgrasp.telemetry"
    original, _ = attach_telemetry(*load_dataset(tmp_path / "ds"), tmp_path / "telemetry")
    for a, b in zip(traces, original, strict=True):
        np.testing.assert_allclose(
            a.state[tm.STRAIN_HAT], b.state[tm.STRAIN_HAT].astype(np.float32), rtol=0, atol=0
        )
        (grasp,) = audit_episode(a)
        assert grasp.contact_tick is not None and grasp.true_peak_pct is not None
    assert main([*args, f"--telemetry_dir={tmp_path / 'telemetry'}"]) == 2  # exists: refused
    assert "exists" in capsys.readouterr().err


def test_identical_sessions_are_told_apart_by_the_command_line_that_recorded(tmp_path):
    from lerobot_dsgrasp.audit.telemetry import _recorded_into

    root = tmp_path / "ds"
    ok = {"argv": ["lerobot-record", "--dataset.root=ds"], "cwd": str(tmp_path)}
    other = {"argv": ["lerobot-record", f"--dataset.root={tmp_path / 'other'}"], "cwd": "/"}
    by_repo = {"argv": ["x", "--dataset.repo_id=me/ds"], "hf_lerobot_home": str(tmp_path / "h")}
    assert _recorded_into(ok, root) and not _recorded_into(other, root)
    assert _recorded_into(by_repo, tmp_path / "h" / "me" / "ds")
    assert not _recorded_into({}, root)
