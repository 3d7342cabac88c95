"""The real robot's default admitted model (issue 19): with nothing declared, so101_dsgrasp
certifies for a real servo (AdmittedModel.servo() with the reading's quantum), a calibration
file's measured model replaces it, and an explicit value wins over both."""

import dataclasses

import pytest

from lerobot_dsgrasp.cli.certify import parse_args
from lerobot_dsgrasp.control.admitted import AdmittedModel
from lerobot_dsgrasp.gripper.config import hardware_control_defaults
from lerobot_dsgrasp.robots import SO101DsgraspConfig


def test_the_robots_default_config_carries_the_real_servo_and_validates():
    cfg = SO101DsgraspConfig(port="/dev/fake")
    c = cfg.control
    assert c.admitted == AdmittedModel.servo(quantum=1.0)
    parts = c.build().floor_parts()  # the floor at D - tolerance = 39 mm under the servo
    assert parts.drift > 0.0 and parts.timing > 0.0
    assert parts.total <= c.epsilon
    # the ideal sensor's floor of the same close is lower: the servo model is what binds
    ideal = dataclasses.replace(c, admitted=AdmittedModel.ideal()).build().floor_parts()
    assert ideal.total < parts.total - 0.005
    assert c.second_look_ticks > 0


def write_calibration(path, admitted: dict) -> None:
    lines = ["measured:", "  by: dsgrasp-calibrate-noise", "  effort_units: load units", "robot:"]
    lines += ["  control:", "    admitted:"]
    lines += [f"      {k}: {v}" for k, v in admitted.items()]
    path.write_text("\n".join(lines) + "\n")


def test_a_calibration_files_measured_model_replaces_the_servo_default(tmp_path):
    path = tmp_path / "cal.yaml"
    measured = dict(drift_sigmas=0.4, ar1_rho=0.1, sigma_samples=2000, quantum=1.0)
    write_calibration(path, measured)
    cfg = SO101DsgraspConfig(port="/dev/fake", effort_calibration=str(path))
    a = cfg.control.admitted
    assert (a.drift_sigmas, a.ar1_rho, a.sigma_samples) == (0.4, 0.1, 2000)
    # what the file does not say stays at the servo default (the lag is not measured)
    assert a.servo_lag_ms == AdmittedModel.servo().servo_lag_ms
    assert a.delay_ticks == AdmittedModel.servo().delay_ticks
    tighter = cfg.control.build().floor
    assert tighter < SO101DsgraspConfig(port="/dev/fake").control.build().floor
    # an explicit value wins over the file
    explicit = dataclasses.replace(
        hardware_control_defaults(), admitted=AdmittedModel.servo(quantum=1.0, drift_sigmas=3.0)
    )
    cfg = SO101DsgraspConfig(
        port="/dev/fake",
        effort_calibration=str(path),
        control=dataclasses.replace(explicit, epsilon_pct=4.0),
    )
    assert cfg.control.admitted.drift_sigmas == 3.0
    assert cfg.control.admitted.ar1_rho == 0.1


@pytest.mark.parametrize(
    "field, explicit, measured",
    [("ar1_rho", 0.3, 0.7), ("drift_sigmas", 1.0, 3.0), ("sigma_samples", 4000, 300)],
)
def test_an_explicit_model_narrower_than_the_calibration_is_refused(
    tmp_path, field, explicit, measured
):
    # the file measured more than the config declares: keeping the declared value would
    # certify this arm for less than it showed, so the config says which bound it needs
    path = tmp_path / "cal.yaml"
    write_calibration(path, {field: measured})
    narrow = AdmittedModel.servo(quantum=1.0, **{field: explicit})
    control = dataclasses.replace(hardware_control_defaults(), admitted=narrow, epsilon_pct=6.0)
    with pytest.raises(ValueError, match=f"control.admitted.{field}={explicit!r} is invalid") as e:
        SO101DsgraspConfig(port="/dev/fake", effort_calibration=str(path), control=control)
    sign = "<=" if field == "sigma_samples" else ">="
    assert f"expected control.admitted.{field} {sign} {measured!r}" in str(e.value)


def test_the_certify_config_of_the_robot_is_its_default_at_the_binding_corner():
    """configs/certify/robot_servo.yaml (docs/results.md's robot rows) is the robot's default
    controller with the declared 40 +- 1 mm as the exact 39 mm its floor binds at."""
    got = parse_args(["--config_path=configs/certify/robot_servo.yaml"]).control
    want = dataclasses.replace(
        hardware_control_defaults(),
        diameter_mm=39.0,
        diameter_tolerance_mm=0.0,
        min_diameter_mm=39.0,
    )
    assert got == want
    assert got.build().floor == pytest.approx(hardware_control_defaults().build().floor)


def test_a_yaml_control_block_keeps_the_robots_own_choices(tmp_path, caplog):
    # a `control:` block decodes from ControllerConfig's class defaults; the real arm's
    # tolerance and second look must survive one that does not name them, and a block that
    # leaves the tracking cue out (null is also how one turns it off) is warned about
    import draccus

    path = tmp_path / "robot.yaml"
    path.write_text("port: /dev/fake\ncontrol:\n  epsilon_pct: 3.5\n")
    with caplog.at_level("WARNING"):
        cfg = draccus.parse(SO101DsgraspConfig, config_path=str(path), args=[])
    defaults = hardware_control_defaults()
    assert cfg.control.epsilon_pct == 3.5
    assert cfg.control.diameter_tolerance_mm == defaults.diameter_tolerance_mm == 1.0
    assert cfg.control.second_look_ticks == defaults.second_look_ticks > 0
    assert cfg.control.tracking.gain_per_tick is None
    assert "hidden-contact cue is off" in caplog.text
    assert "gain_per_tick: 4" in caplog.text
