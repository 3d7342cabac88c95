"""The audit's `external load` verdict (audit/checks.py): a hold whose windowed r_hat stays above
epsilon by the certificate's noise margin is its own verdict on hardware, in the table, the
JSON and the exit code; in simulation the ground truth still decides. The table's peak r_hat
and the r_hat check's agree."""

import json
import warnings

import pytest

from lerobot_dsgrasp.cli.audit import EXIT_EXTERNAL_LOAD, EXIT_VIOLATION, main
from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.hardware.recorder import DatasetRecorder
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
from lerobot_dsgrasp.studies.arm_load import MOTIONS
from lerobot_dsgrasp.teleop.script import GraspScript, GraspScriptConfig

TWIST = next(m for m in MOTIONS if m.name.startswith("roll wrist_roll"))


def _record(root, telemetry, relief: bool):
    """One grasp whose arm rolls the held cube against the table (a load from outside)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = SO101DsgraspSim(
            SO101DsgraspSimConfig(
                id=f"external_{relief}",
                telemetry_dir=str(telemetry),
                control=ControllerConfig(epsilon_pct=1.5, hold_relief=relief),
            )
        )
    robot.connect()
    rec = DatasetRecorder(root, None, fps=50, task="grasp")
    script = GraspScript(GraspScriptConfig(lift_pose_deg=TWIST.pose()))
    rec.start(robot)
    for t in range(script.config.cycle_ticks + 10):
        obs = robot.get_observation()
        action = script.action(t)
        robot.send_action(action)
        rec.frame(obs, action)
    rec.save()
    rec.close()
    robot.disconnect()
    return root


@pytest.fixture(scope="module")
def twisted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("external")
    return _record(tmp / "off", tmp / "tel", relief=False), tmp / "tel", tmp


def _audit(root, tel, out, *flags):
    code = main([f"--root={root}", f"--telemetry_dir={tel}", f"--output_dir={out}", *flags])
    return code, json.loads((out / "audit.json").read_text())


def test_a_held_twist_is_an_external_load_on_hardware_and_broken_by_the_truth(twisted, capsys):
    root, tel, tmp = twisted
    code, report = _audit(
        root, tel, tmp / "hw", "--settings.hardware_rule=true", "--fail_on_violation=true"
    )
    text = capsys.readouterr()
    (grasp,) = report["grasps"]
    assert code == EXIT_EXTERNAL_LOAD and grasp["verdict"] == "external load"
    assert not grasp["violation"] and report["summary"]["external_load"] == 1
    assert grasp["reasons"][0].startswith("external load: the hold's r_hat over 3 ticks")
    assert "held under an external load" in text.err.splitlines()[-1]
    row = next(line for line in text.out.splitlines() if line.rstrip().endswith("external load"))
    assert row.split()[0] == "0"
    assert "1 external load" in text.out
    # the r_hat check reports the table's peak (one definition from the latch on)
    rose = next(c for c in grasp["checks"] if c["name"] == "r_hat rose")
    assert rose["detail"] == f"r_hat rose to {grasp['peak_r_hat_pct']:.3g} %"
    # in simulation the ground truth decides: the twist held the cube above epsilon
    code, report = _audit(root, tel, tmp / "sim", "--fail_on_violation=true")
    (grasp,) = report["grasps"]
    assert code == EXIT_VIOLATION and grasp["verdict"] == "broken"
    assert any("external load check failed" in n for n in grasp["notes"])


def test_the_same_twist_with_relief_is_held_and_counts_its_acts(twisted, capsys):
    _, tel, tmp = twisted
    root = _record(tmp / "on", tel, relief=True)
    code, report = _audit(root, tel, tmp / "on_audit", "--fail_on_violation=true")
    (grasp,) = report["grasps"]
    assert code == 0 and grasp["verdict"] == "held" and grasp["relief_events"] >= 1
    assert report["summary"]["relief_events"] == grasp["relief_events"]
