"""The simulated robot type: LeRobot interface, grasps through the controller, respawn."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from lerobot.robots import make_robot_from_config
from lerobot.teleoperators import make_teleoperator_from_config

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig, detection_floor
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
from lerobot_dsgrasp.teleop import ScriptedGraspTeleopConfig


def run_cycles(robot, teleop, n_ticks):
    """(observation merged with the same tick's telemetry, sent action, cube height) per tick."""
    rows = []
    for _ in range(n_ticks):
        obs = robot.get_observation()
        obs = {**robot.telemetry, **obs}
        sent = robot.send_action(teleop.get_action())
        rows.append((obs, sent, robot.scene.object_pos[2]))
    return rows


@pytest.fixture(scope="module")
def grasp_run():
    """Two scripted grasps on the simulated robot (k = 4000 N/m, D drawn per grasp)."""
    robot = make_robot_from_config(
        SO101DsgraspSimConfig(id="t", object_diameter_mm=None, object_k_n_per_m=4000.0, seed=3)
    )
    teleop = make_teleoperator_from_config(
        ScriptedGraspTeleopConfig(restart_after_gap_s=None, repeat=True)
    )
    robot.connect()
    teleop.connect()
    rows = run_cycles(robot, teleop, 2 * teleop.config.cycle_ticks)
    yield robot, teleop, rows
    robot.disconnect()


def test_factory_and_features_while_disconnected():
    robot = make_robot_from_config(SO101DsgraspSimConfig(id="x"))
    assert isinstance(robot, SO101DsgraspSim) and not robot.is_connected
    # the default state is what so101_follower records: the six joint positions
    assert robot.observation_features == tm.motor_features()
    assert set(robot.action_features) == {f"{m}.pos" for m in tm.MOTORS}
    in_state = make_robot_from_config(SO101DsgraspSimConfig(id="x", telemetry_in_state=True))
    feats = in_state.observation_features
    for key in (*tm.CONTROLLER_KEYS, "gripper.pos", "wrist_roll.pos"):
        assert feats[key] is float
    # the simulation's ground truth never reaches a policy, in any mode
    assert not set(tm.SIM_KEYS) & set(feats)


def test_each_grasp_closes_to_contact_holds_within_the_bound_and_lifts(grasp_run):
    robot, teleop, rows = grasp_run
    cfg = robot.config.control
    n = teleop.config.cycle_ticks
    for cycle in range(2):
        part = rows[cycle * n : (cycle + 1) * n]
        hold = [r for r in part if teleop.phase_at(part.index(r) + cycle * n)[0] == "hold"]
        obs = [r[0] for r in part]
        assert any(o[tm.CONTACT] == 1.0 for o in obs), f"grasp {cycle}: no contact"
        assert all(o[tm.PHASE] == 4.0 for o in (r[0] for r in hold)), "not holding at the top"
        # carried: the cube rose with the gripper (60 mm lift)
        z_start = part[0][2]
        assert min(r[2] for r in hold) - z_start > 0.05
        # certified bound: true strain <= max(eps k_min / k, detection floor at k)
        d = robot.config.object_diameters_mm
        floor = max(
            detection_floor(
                threshold=cfg.detector.threshold,
                alpha=cfg.alpha,
                k=robot.config.object_k_n_per_m,
                diameter_m=di * 1e-3,
                v_close=cfg.v_close_mm_s * 1e-3,
                control_period_s=cfg.control_period_s,
                n_persist=cfg.detector.n_persist,
            )
            for di in d
        )
        bound = max(
            cfg.epsilon_pct / 100 * cfg.k_min_n_per_m / robot.config.object_k_n_per_m, floor
        )
        at_stop = [o[tm.TRUE_STRAIN] for o in obs if o[tm.PHASE] == 4.0][:10]
        assert max(at_stop) <= bound * 1.1
        assert max(at_stop) > 0.0


def test_a_release_respawns_a_fresh_cube_with_its_own_size(grasp_run):
    robot, teleop, rows = grasp_run
    assert robot.n_objects == 3  # connect + one per release
    # the controller is given each cube's D (as the paper's trials are)
    assert robot.gate.ctrl.spec.diameter_m == pytest.approx(robot.object_diameter_mm * 1e-3)
    assert robot.object_diameter_mm in (35.0, 40.0, 45.0)


def test_sent_action_is_what_the_scene_got(grasp_run):
    robot, _, rows = grasp_run
    obs, sent, _ = rows[-1]
    assert set(sent) == set(robot.action_features)
    assert sent["gripper.pos"] == pytest.approx(robot._units(robot.scene.gripper_goal_q))


def test_same_seed_same_recording():
    def telemetry(seed):
        robot = make_robot_from_config(SO101DsgraspSimConfig(id="d", seed=seed))
        teleop = make_teleoperator_from_config(ScriptedGraspTeleopConfig(restart_after_gap_s=None))
        robot.connect()
        teleop.connect()
        rows = run_cycles(robot, teleop, 90)
        robot.disconnect()
        return [r[0][tm.EFFORT] for r in rows]

    assert telemetry(5) == telemetry(5)
    assert telemetry(5) != telemetry(6)


def test_nan_request_holds_and_telemetry_can_be_left_out():
    robot = make_robot_from_config(SO101DsgraspSimConfig(id="n", telemetry_in_state=False))
    robot.connect()
    obs = robot.get_observation()
    assert set(obs) == set(robot.observation_features)
    assert all(k.endswith(".pos") for k in obs)
    first = robot.send_action({**obs, "gripper.pos": 36.0})["gripper.pos"]
    robot.get_observation()
    held = robot.send_action({**obs, "gripper.pos": math.nan})["gripper.pos"]
    assert held == first
    robot.disconnect()


def test_epsilon_mode_grasps_with_the_requested_bound():
    robot = make_robot_from_config(
        SO101DsgraspSimConfig(id="e", gripper_action_mode="epsilon", object_k_n_per_m=2000.0)
    )
    teleop = make_teleoperator_from_config(
        ScriptedGraspTeleopConfig(gripper_mode="epsilon", epsilon_pct=1.6, restart_after_gap_s=None)
    )
    robot.connect()
    teleop.connect()
    rows = run_cycles(robot, teleop, 100)
    robot.disconnect()
    last = rows[-1][0]
    assert last[tm.EPSILON] == pytest.approx(0.016)
    assert last[tm.CONTACT] == 1.0
    assert 0.005 < last[tm.TRUE_STRAIN] <= 0.016 * 1.1  # k = k_min: the bound is tight


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("object_diameter_mm", 80.0),
        ("object_k_n_per_m", -1.0),
        ("effort_preset", "pressure"),
        ("seed", -2),
        ("controller", "max"),
    ],
)
def test_invalid_sim_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        SO101DsgraspSimConfig(**{field: value})


@pytest.mark.parametrize("diameter_mm", [35.0, 45.0])
def test_a_spawned_cube_rests_on_the_table(diameter_mm):
    robot = make_robot_from_config(SO101DsgraspSimConfig(id="r", object_diameter_mm=diameter_mm))
    robot.connect()
    obs = robot.get_observation()
    z = []
    for _ in range(15):
        robot.get_observation()
        robot.send_action(obs)  # hold the spawn pose, jaws open
        z.append(robot.scene.object_pos[2])
    robot.disconnect()
    assert max(z) - min(z) < 0.5e-3


def test_every_cube_size_is_checked_against_the_floor():
    # 1.3 % is above the floor for a 40 mm cube but below it for a 35 mm one
    SO101DsgraspSimConfig(control=ControllerConfig(epsilon_pct=1.3))
    # one refusal names the floor over every drawn size, the binding one last (issue 20)
    with pytest.raises(ValueError, match=r"over the declared sizes 35-45 mm .*>= 1\.4 \(the"):
        SO101DsgraspSimConfig(control=ControllerConfig(epsilon_pct=1.3), object_diameter_mm=None)


CAMERA_BEFORE_CONNECT = """
import json, sys
from lerobot.robots import make_robot_from_config
from lerobot_dsgrasp.robots import SO101DsgraspSimConfig
robot = make_robot_from_config(SO101DsgraspSimConfig(id="c", camera=True, camera_key="wrist"))
print(json.dumps({
    "cameras": sorted(robot.cameras),
    "images": sorted(k for k, v in robot.observation_features.items() if isinstance(v, tuple)),
    "mujoco": "mujoco" in sys.modules,
}))
"""


def test_camera_is_counted_before_connect_without_importing_mujoco():
    # lerobot-record sizes its image writer threads by len(robot.cameras) before connect();
    # an empty dict there records camera=true without any writer thread.
    out = subprocess.run(
        [sys.executable, "-c", CAMERA_BEFORE_CONNECT],
        capture_output=True,
        text=True,
        check=True,
        cwd="/",
    )
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert seen == {"cameras": ["wrist"], "images": ["wrist"], "mujoco": False}


def test_no_camera_without_camera_true():
    robot = make_robot_from_config(SO101DsgraspSimConfig(id="c"))
    assert robot.cameras == {}


def test_rendered_camera_feature():
    robot = make_robot_from_config(SO101DsgraspSimConfig(id="c", camera=True, camera_width=64))
    assert robot.observation_features["front"] == (96, 64, 3)
    try:
        robot.connect()
    except RuntimeError as e:
        assert "MUJOCO_GL" in str(e)  # the error says how to get a GL backend
        pytest.skip(f"no OpenGL backend on this machine: {e}")
    img = robot.get_observation()["front"]
    assert img.shape == (96, 64, 3) and img.dtype.name == "uint8"
    robot.disconnect()


def test_the_realistic_scene_options_reach_the_simulated_robot():
    """contact, object shape and push distance as robot config fields; the Feetech-like
    effort reads integers with the drive's closing offset."""
    cfg = SO101DsgraspSimConfig(
        id="r",
        effort_preset="feetech",
        contact="realistic",
        object_shape="bar",
        object_push_mm=1.0,
        respawn_opening_mm=4.0,
        control=ControllerConfig(
            epsilon_pct=2.0, diameter_mm=40.0, alpha=33.333333, f_th_effort=25.0,
            detector=DetectorConfig(threshold=20.0),
        ),
    )  # fmt: skip
    robot = make_robot_from_config(cfg)
    robot.connect()
    try:
        scene = robot.scene
        assert scene.config.contact == "realistic" and scene.model.opt.impratio == 50.0
        size = scene.model.geom_size[scene.model.geom("dsgrasp_cube").id]
        assert size[1] == pytest.approx(0.032)  # a 40 mm bar is 64 mm long
        off_centre = scene.object_pos - scene.grasp_center_pos
        assert abs(off_centre[1]) > 0.0009  # 1 mm from the fixed pad, not against it
        efforts = []
        for _ in range(15):
            obs = robot.get_observation()
            efforts.append(robot.telemetry["gripper.effort"])
            action = {k: float(obs[k]) for k in robot.action_features}
            action["gripper.pos"] = 0.0
            robot.send_action(action)
        assert all(e == round(e) for e in efforts)
        # closing free (the pad is still millimetres from the bar): the drive's +14 units on
        # the rest level of 30
        assert 39.0 < sum(efforts[5:]) / len(efforts[5:]) < 49.0
    finally:
        robot.disconnect()


@pytest.mark.parametrize(
    ("field", "value"),
    [("contact", "soft"), ("object_shape", "ball"), ("object_push_mm", 5.0)],
)
def test_realistic_robot_fields_name_themselves(field, value):
    with pytest.raises(ValueError, match=field):
        SO101DsgraspSimConfig(id="x", **{field: value})
