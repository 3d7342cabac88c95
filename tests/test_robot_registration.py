"""Plugin discovery through the installed distribution, LeRobot's factories, YAML round trip."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from dataclasses import dataclass

import draccus
import pytest
from lerobot.robots import RobotConfig, make_robot_from_config

import lerobot_robot_dsgrasp  # noqa: F401  (what discovery imports)
from lerobot_dsgrasp.robots import (
    SO101Dsgrasp,
    SO101DsgraspConfig,
    SO101DsgraspSim,
    SO101DsgraspSimConfig,
)

DISCOVERY = """
import json, sys
from lerobot.utils.import_utils import register_third_party_plugins
register_third_party_plugins()
from lerobot.robots import RobotConfig
from lerobot.teleoperators import TeleoperatorConfig
print(json.dumps({
    "robots": sorted(RobotConfig.get_known_choices()),
    "teleops": sorted(TeleoperatorConfig.get_known_choices()),
}))
"""


def test_types_register_through_plugin_discovery_alone():
    # A fresh interpreter that imports nothing of ours: only LeRobot's discovery runs.
    out = subprocess.run(
        [sys.executable, "-c", DISCOVERY], capture_output=True, text=True, check=True, cwd="/"
    )
    known = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"so101_dsgrasp", "so101_dsgrasp_sim"} <= set(known["robots"])
    assert "dsgrasp_scripted" in known["teleops"]


def test_discovery_keeps_mujoco_out_until_the_sim_connects():
    code = DISCOVERY + "print('mujoco' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd="/"
    )
    assert out.stdout.strip().splitlines()[-1] == "False"


def test_make_robot_from_config_builds_the_hardware_robot(tmp_path):
    robot = make_robot_from_config(
        SO101DsgraspConfig(port="/dev/none", id="x", calibration_dir=tmp_path)
    )
    assert isinstance(robot, SO101Dsgrasp)
    assert robot.name == "so101_dsgrasp"
    assert not robot.is_connected
    # the default state is so101_follower's: the six joint positions, as a policy expects
    assert set(robot.observation_features) == set(robot.action_features)
    assert set(robot.action_features) == {
        f"{m}.pos"
        for m in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
    } | {"gripper.pos"}


def test_make_robot_from_config_builds_the_sim_robot():
    robot = make_robot_from_config(SO101DsgraspSimConfig(id="s"))
    assert isinstance(robot, SO101DsgraspSim) and robot.name == "so101_dsgrasp_sim"
    assert "dsgrasp.true_strain" not in robot.observation_features


@dataclass
class _Holder:
    robot: RobotConfig


def test_yaml_round_trip_keeps_every_field():
    cfg = SO101DsgraspConfig(port="/dev/x", id="a", controller="fixed_high", effort_sign=-1.0)
    cfg.control.detector.threshold = 18.0
    text = io.StringIO()
    draccus.dump(_Holder(robot=cfg), text)
    assert "type: so101_dsgrasp" in text.getvalue()
    text.seek(0)
    back = draccus.load(_Holder, text).robot
    assert back == cfg
    assert back.control.method == "fixed_high"


def test_sim_yaml_round_trip():
    cfg = SO101DsgraspSimConfig(object_diameter_mm=None, seed=4, gripper_action_mode="epsilon")
    text = io.StringIO()
    draccus.dump(_Holder(robot=cfg), text)
    text.seek(0)
    assert draccus.load(_Holder, text).robot == cfg


def test_yaml_with_an_invalid_field_is_refused(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("robot:\n  type: so101_dsgrasp\n  port: /dev/x\n  controller: gentle\n")
    with pytest.raises(Exception) as info:
        draccus.parse(_Holder, config_path=str(path), args=[])
    # our error, named from the root of the config (robots/config_errors.py): a DecodingError,
    # which LeRobot's parser prints as its one `error:` line
    assert str(info.value).startswith("robot.controller='gentle' is invalid: expected one of")
    assert isinstance(info.value, draccus.utils.DecodingError)


def test_controller_off_as_the_docs_spell_it_on_the_command_line_is_off():
    # draccus decodes `off` as YAML 1.1's false; the docs' `--robot.controller=off` must still
    # mean the pass-through, not an error about 'False'
    cfg = draccus.parse(
        _Holder, args=["--robot.type=so101_dsgrasp_sim", "--robot.controller=off"]
    ).robot
    assert cfg.controller == "off"
