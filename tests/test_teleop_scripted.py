"""The scripted grasp teleoperator."""

from __future__ import annotations

import math

import pytest
from lerobot.teleoperators import make_teleoperator_from_config

from lerobot_dsgrasp.teleop import ScriptedGraspTeleop, ScriptedGraspTeleopConfig
from lerobot_dsgrasp.teleop.config_scripted_grasp import (
    ARM,
    SIM_GRASP_POSE_DEG,
    SIM_LIFT_POSE_DEG,
)


def actions(cfg: ScriptedGraspTeleopConfig, n: int) -> list[dict[str, float]]:
    teleop = make_teleoperator_from_config(cfg)
    teleop.connect()
    return [teleop.get_action() for _ in range(n)]


def test_factory_builds_it():
    teleop = make_teleoperator_from_config(ScriptedGraspTeleopConfig())
    assert isinstance(teleop, ScriptedGraspTeleop)
    assert set(teleop.action_features) == {f"{j}.pos" for j in (*ARM, "gripper")}


def test_one_cycle_follows_the_script():
    cfg = ScriptedGraspTeleopConfig(
        approach_s=0.1, close_s=0.2, lift_s=0.2, hold_s=0.1, lower_s=0.2, open_s=0.1
    )
    acts = actions(cfg, cfg.cycle_ticks)
    assert cfg.cycle_ticks == 45
    phases = [ScriptedGraspTeleop(cfg).phase_at(t)[0] for t in range(cfg.cycle_ticks)]
    grip = [a["gripper.pos"] for a in acts]
    for phase, g in zip(phases, grip, strict=True):
        expected = cfg.gripper_open if phase in ("approach", "open") else cfg.gripper_close
        assert g == expected, phase
    lift_end = phases.index("hold") - 1
    for j in ARM:
        assert acts[0][f"{j}.pos"] == cfg.grasp_pose_deg[j]
        # the lift and the lowering end exactly on their poses
        assert acts[lift_end][f"{j}.pos"] == pytest.approx(cfg.lift_pose_deg[j])
        assert acts[phases.index("open") - 1][f"{j}.pos"] == pytest.approx(cfg.grasp_pose_deg[j])
    # minimum-jerk timing: the elbow moves one way only during the lift
    lift = [a["elbow_flex.pos"] for a, p in zip(acts, phases, strict=True) if p == "lift"]
    assert all(b <= a for a, b in zip(lift, lift[1:], strict=False))


def test_single_shot_by_default_then_an_idle_open_tail_and_repeat_on_request():
    once = ScriptedGraspTeleopConfig(restart_after_gap_s=None)
    tail = actions(once, once.cycle_ticks + 30)[once.cycle_ticks - 1 :]
    assert all(a == tail[0] for a in tail) and tail[0]["gripper.pos"] == once.gripper_open
    assert all(tail[0][f"{j}.pos"] == once.grasp_pose_deg[j] for j in ARM)
    cfg = ScriptedGraspTeleopConfig(repeat=True, restart_after_gap_s=None)
    acts = actions(cfg, 2 * cfg.cycle_ticks)
    assert acts[: cfg.cycle_ticks] == acts[cfg.cycle_ticks :]


def test_the_default_script_fits_a_default_episode_at_the_slowest_rate_measured():
    # docs/lerobot.md records with --dataset.episode_time_s=6: the whole script and an idle
    # open tail must fit in the ticks the slowest measured loop (30.9 Hz, a camera and two busy
    # processes on 2 cores) gets through in that time.
    cfg = ScriptedGraspTeleopConfig()
    assert cfg.cycle_ticks < 30.9 * 6
    assert cfg.gripper_open > cfg.gripper_close


def test_epsilon_mode_sends_the_bound():
    cfg = ScriptedGraspTeleopConfig(gripper_mode="epsilon", epsilon_pct=0.9)
    grip = {a["gripper.pos"] for a in actions(cfg, cfg.cycle_ticks)}
    assert grip == {0.0, 0.9}


def test_default_poses_are_the_scenes():
    from lerobot_dsgrasp.sim.scene import GraspScene

    scene = GraspScene()
    grasp = [math.degrees(q) for q in scene.grasp_pose]
    top = [math.degrees(q) for q in scene.lift_path(0.06, 50)[-1]]
    for i, j in enumerate(ARM):
        assert SIM_GRASP_POSE_DEG[j] == pytest.approx(grasp[i], abs=0.01)
        assert SIM_LIFT_POSE_DEG[j] == pytest.approx(top[i], abs=0.01)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"lift_s": -1.0}, "lift_s"),
        ({"grasp_pose_deg": {"shoulder_pan": 0.0}}, "grasp_pose_deg"),
        ({"gripper_mode": "torque"}, "gripper_mode"),
        ({"fps": 0}, "fps"),
    ],
)
def test_invalid_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ScriptedGraspTeleopConfig(**kwargs)


def test_a_pause_restarts_the_script(monkeypatch):
    import lerobot_dsgrasp.teleop.scripted_grasp as mod

    clock = iter([0.0, 0.02, 0.04, 1.0, 1.02])
    monkeypatch.setattr(mod.time, "perf_counter", lambda: next(clock))
    teleop = make_teleoperator_from_config(ScriptedGraspTeleopConfig(restart_after_gap_s=0.25))
    teleop.connect()
    for _ in range(3):
        teleop.get_action()
    assert teleop.tick == 3
    teleop.get_action()  # 0.96 s after the previous call: an episode was being saved
    assert teleop.tick == 1


def _clocked(monkeypatch, times):
    import lerobot_dsgrasp.teleop.scripted_grasp as mod

    clock = iter(times)
    monkeypatch.setattr(mod.time, "perf_counter", lambda: next(clock))
    teleop = make_teleoperator_from_config(ScriptedGraspTeleopConfig())
    teleop.connect()
    return teleop


def test_a_slow_tick_mid_grasp_does_not_restart_but_warns(monkeypatch, caplog):
    cfg = ScriptedGraspTeleopConfig()
    mid = cfg.ticks("approach") + 20  # inside the close phase
    times = [0.02 * i for i in range(mid)] + [0.02 * mid + 0.5, 0.02 * mid + 0.52]
    teleop = _clocked(monkeypatch, times)
    with caplog.at_level("WARNING"):
        for _ in range(len(times)):
            teleop.get_action()
    assert teleop.tick == mid + 2 and teleop.n_restarts == 0
    assert "mid-grasp" in caplog.text and "goes on" in caplog.text


def test_a_very_long_pause_mid_grasp_restarts_with_a_warning(monkeypatch, caplog):
    cfg = ScriptedGraspTeleopConfig()
    mid = cfg.ticks("approach") + 20
    times = [0.02 * i for i in range(mid)] + [0.02 * mid + 2.0]
    teleop = _clocked(monkeypatch, times)
    with caplog.at_level("WARNING"):
        for _ in range(len(times)):
            teleop.get_action()
    assert teleop.tick == 1 and teleop.n_mid_script_restarts == 1
    assert "restarted the script" in caplog.text and "episode_time_s" in caplog.text


@pytest.mark.parametrize(
    "rate_hz, slow_s, save_s",
    [
        (50.0, 0.036, 0.09),  # a quiet machine, no camera: short saves, short slow ticks
        (31.0, 0.080, 0.13),  # under load: slow ticks of 80 ms, a save not much longer
        (31.0, 0.080, 0.35),  # with a camera: its save takes 0.35-1 s
    ],
)
def test_one_grasp_per_episode_under_lerobot_records_timing(monkeypatch, rate_hz, slow_s, save_s):
    """lerobot-record's loop, timed as measured (benchmarks/bench_robot.py [5]): episodes of
    6 s at the loop's rate, a slow tick now and then, the save's pause between episodes."""
    cfg = ScriptedGraspTeleopConfig()
    times, t, per_episode = [], 0.0, []
    for _ in range(4):
        n = int(6.0 * rate_hz)
        per_episode.append(n)
        for i in range(n):
            t += slow_s if i % 37 == 5 else 1.0 / rate_hz
            times.append(t)
        t += save_s
    teleop = _clocked(monkeypatch, times)
    grips = [teleop.get_action()["gripper.pos"] for _ in range(len(times))]
    start = 0
    for n in per_episode:
        ep = grips[start : start + n]
        closes = sum(1 for a, b in zip(ep, ep[1:], strict=False) if a > b)
        assert ep[0] == cfg.gripper_open and closes == 1, (rate_hz, start)
        assert ep[-1] == cfg.gripper_open  # the episode ends in the idle open tail
        start += n
