"""dsgrasp-calibrate-alpha: a squeeze on a reference of known stiffness gives a lower bound on
alpha. Rehearsed on the simulated arm, whose cube stiffness and effort alpha are known."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.hardware.alpha_calibration import (
    AlphaProcedure,
    Reference,
    SqueezeClosing,
    fit_closing,
    measure,
)
from lerobot_dsgrasp.hardware.alpha_fit import alpha_bound, student_t_isf
from lerobot_dsgrasp.hardware.alpha_record import write_alpha
from lerobot_dsgrasp.hardware.probe import connect_probe, quiet_probe
from lerobot_dsgrasp.robots import SO101DsgraspConfig, SO101DsgraspSimConfig
from lerobot_dsgrasp.sim.effort import FEETECH

K_CUBE = 2000.0  # N/m, the simulated reference
# The rehearsal's stated margin: with a reference known to +-5 % and an exact jaw map, the
# bound sits within 10 % below the preset's alpha (measured: 6.3 %, docs/hardware.md).
MARGIN = 0.10
PROC = dict(n_closings=8, speed_mm_s=0.5, open_request=35.5, pace=False)


def eps_2() -> ControllerConfig:
    # The feetech sim writes the goal on the bus's raw-tick grid: one tick (0.29 %) more floor.
    # The baseline at rest, as the calibration file's threshold (offset + 3.3 sigma) assumes.
    return ControllerConfig(epsilon_pct=2.0, close_during_warmup=False)


def sim_robot(speed_mm_s: float = PROC["speed_mm_s"], **kw):
    control = ControllerConfig(epsilon_pct=2.0)
    control.close_during_warmup = False
    base = SO101DsgraspSimConfig(
        id="alpha", effort_preset="feetech", object_k_n_per_m=K_CUBE, object_diameter_mm=40.0,
        control=control, **kw,
    )  # fmt: skip
    return connect_probe(base, speed_mm_s)


def run(k_declared=K_CUBE, u=0.05, **proc):
    robot = sim_robot()
    try:
        ref = Reference(kind="block", k_n_per_m=k_declared, rel_uncertainty=u, size_mm=40.0)
        return measure(robot, ref, AlphaProcedure(**{**PROC, **proc}))
    finally:
        robot.disconnect()


@pytest.fixture(scope="module")
def rehearsal():
    return run()


def test_the_bound_is_below_the_true_alpha_and_within_the_margin(rehearsal):
    b = rehearsal.bound
    assert b.alpha_lower < FEETECH.alpha  # never an over-estimate
    assert b.alpha_lower > (1.0 - MARGIN) * FEETECH.alpha
    assert b.alpha_hat == pytest.approx(FEETECH.alpha, rel=0.02)  # the point estimate
    assert rehearsal.sign == 1 and rehearsal.effort_sign == 1
    for c in rehearsal.closings:
        assert c.stop == "max_force_n"
        assert c.contact_gap_mm < 40.0 < c.gap_mm[0]  # detected after the faces met the cube
        assert c.fit.x_hi <= c.contact_gap_mm - 0.3  # the start transient is skipped
        assert c.nonlinearity < 0.15
    # the parts multiply up to the bound
    f = b.factors
    expected = b.alpha_hat * f["statistical"] * f["reference"] * f["jaw"]
    assert b.alpha_lower == pytest.approx(expected)


def test_a_reference_declared_20_percent_stiff_gives_a_lower_alpha(rehearsal):
    high = run(k_declared=1.2 * K_CUBE)
    assert high.bound.alpha_lower < rehearsal.bound.alpha_lower
    assert high.bound.alpha_lower == pytest.approx(rehearsal.bound.alpha_lower / 1.2, rel=1e-9)


def test_every_uncertainty_only_lowers_the_bound():
    common = dict(slopes=[66.0, 67.0, 66.5], ses=[0.8, 0.9, 0.7], k_ref=2000.0, confidence=0.999)
    base = alpha_bound(rel_uncertainty=0.0, jaw_slope_error=0.0, **common)
    ref = alpha_bound(rel_uncertainty=0.1, jaw_slope_error=0.0, **common)
    jaw = alpha_bound(rel_uncertainty=0.0, jaw_slope_error=0.1, **common)
    assert base.alpha_lower > ref.alpha_lower and base.alpha_lower > jaw.alpha_lower
    assert base.alpha_lower < base.alpha_hat == pytest.approx(1e3 * 66.5 / 2000.0)
    assert ref.alpha_lower == pytest.approx(base.alpha_lower / 1.1)
    # the scatter between closings counts when it is larger than each fit's own error
    spread = alpha_bound(
        slopes=[60.0, 67.0, 73.0], ses=[0.1] * 3, k_ref=2000.0, confidence=0.999,
        rel_uncertainty=0.0, jaw_slope_error=0.0,
    )  # fmt: skip
    assert spread.margin == pytest.approx(spread.t * np.std([60, 67, 73], ddof=1) / math.sqrt(3))
    lax = alpha_bound(rel_uncertainty=0.0, jaw_slope_error=0.0, **{**common, "confidence": 0.9})
    assert lax.alpha_lower > base.alpha_lower


def test_student_t_quantiles():
    assert student_t_isf(0.001, 4) == pytest.approx(7.1732, abs=1e-4)
    assert student_t_isf(0.025, 10) == pytest.approx(2.2281, abs=1e-4)
    assert student_t_isf(0.05, 1) == pytest.approx(6.3138, abs=1e-4)
    assert student_t_isf(0.001, 1000) == pytest.approx(3.0984, abs=1e-3)


def test_a_bent_load_curve_is_refused():
    x = np.linspace(40.0, 36.0, 400)
    y = 30.0 + 50.0 * (40.0 - x) ** 2  # stiffening: not one slope
    c = SqueezeClosing(x, y, 30.0, 1.0, 20, float(x[20]), "max_force_n")
    with pytest.raises(RuntimeError, match="not linear"):
        fit_closing(c, AlphaProcedure())
    line = SqueezeClosing(x, 30.0 + 50.0 * (40.0 - x), 30.0, 1.0, 20, float(x[20]), "x")
    fitted = fit_closing(line, AlphaProcedure())
    assert fitted.squeeze_slope == pytest.approx(50.0) and fitted.sign == 1


def test_writes_into_the_noise_file_in_place_and_it_loads(rehearsal, tmp_path):
    from lerobot_dsgrasp.gripper.calibration import load_effort_calibration
    from lerobot_dsgrasp.hardware.noise_calibration import NoiseProcedure, write_calibration
    from lerobot_dsgrasp.hardware.noise_calibration import measure as measure_noise

    def make(v):
        return sim_robot(v)

    noise = measure_noise(
        make, NoiseProcedure(n_closings=2, open_request=55.0, stop_gap_mm=45.0, pace=False)
    )
    path = tmp_path / "cal.yaml"
    write_calibration(path, noise)
    before = load_effort_calibration(path).values
    write_alpha(path, rehearsal)
    cal = load_effort_calibration(path)
    assert cal.values["control.alpha"] <= rehearsal.bound.alpha_lower  # rounded down
    assert cal.values["control.alpha"] == pytest.approx(rehearsal.bound.alpha_lower, rel=1e-3)
    assert {k: v for k, v in cal.values.items() if k != "control.alpha"} == before
    assert set(cal.measured) >= {"noise", "alpha", "effort_units", "robot_type", "by"}
    assert cal.measured["alpha"]["reference"]["k_n_per_m"] == K_CUBE
    raw = json.loads(path.with_suffix(".alpha.json").read_text())
    assert len(raw["closings"]) == PROC["n_closings"]
    sim = SO101DsgraspSimConfig(
        effort_preset="feetech", effort_calibration=str(path), control=eps_2()
    )
    hw = SO101DsgraspConfig(port="/dev/fake", effort_calibration=str(path))
    assert sim.control.alpha == hw.control.alpha == cal.values["control.alpha"]
    assert hw.effort_sign == 1


def fake_hardware(tmp_path, load_per_unit: float, contact_pos: float | None = 30.0):
    """so101_dsgrasp on the register-level fake bus, a rigid-ish reference at contact_pos."""
    from unittest import mock

    from lerobot.robots.utils import make_robot_from_config

    from lerobot_dsgrasp.hardware.probe import probe_robot_config
    from lerobot_dsgrasp.robots.fake_bus import (
        BUS_CLASS,
        FakeFeetechBus,
        ScriptedGripper,
        attach,
    )

    base = SO101DsgraspConfig(port="/dev/fake", id="a", calibration_dir=tmp_path)
    gripper = ScriptedGripper(
        start_pos=33.0, contact_pos=contact_pos, compliance=0.5, load_per_unit=load_per_unit
    )
    fake = FakeFeetechBus(gripper=gripper)
    patch = mock.patch(BUS_CLASS)
    with patch as bus, quiet_probe():
        robot = make_robot_from_config(probe_robot_config(base, 0.5))
        attach(bus, fake)
        robot.connect(calibrate=False)
    return robot, fake


def test_a_squeeze_read_negative_flips_the_sign_and_the_noise_levels(tmp_path):
    """The fake servo reports squeezing as negative: effort_sign -1 is written, and the
    levels a noise run stored in the +1 frame are flipped with it."""
    from lerobot_dsgrasp.gripper.calibration import load_effort_calibration
    from lerobot_dsgrasp.hardware import calibration_file as cf

    path = tmp_path / "cal.yaml"
    noise = {
        "control.detector.noise_sigma": 4.0,
        "control.detector.threshold": 13.2,
        "control.detector.free_closing_offset": -2.0,
        "control.detector.rest_level": 5.0,
        "control.detector.rest_allowance": 8.0,
        "control.detector.effort_quantum": 1.0,
    }
    common = {"robot_type": "so101_dsgrasp", "effort_units": "load units"}
    cf.update(path, tool="dsgrasp-calibrate-noise", values=noise, effort_sign=1.0,
              measured={"n_sigma": 3.3}, common=common)  # fmt: skip
    robot, fake = fake_hardware(tmp_path, load_per_unit=-10.0)
    ref = Reference(kind="spring", k_n_per_m=1000.0, rel_uncertainty=0.1)
    proc = AlphaProcedure(n_closings=3, open_request=33.0, max_force_n=2.0, pace=False)
    result = measure(robot, ref, proc)
    notes = write_alpha(path, result)
    assert result.sign == -1 and result.effort_sign == -1
    assert any("flipped" in n for n in notes)
    v = load_effort_calibration(path).values
    assert v["effort_sign"] == -1
    assert v["control.detector.free_closing_offset"] == 2.0
    assert v["control.detector.rest_level"] == -5.0
    assert v["control.detector.threshold"] == pytest.approx(2.0 + 3.3 * 4.0)
    # the fake's slope: load_per_unit / compliance per gripper unit of jaw, per mm of gap
    mm_per_unit = SO101DsgraspConfig(port="x").jaw.resolved(None).m_per_unit * 1e3
    slope = 10.0 / 0.5 / mm_per_unit
    assert result.bound.slope == pytest.approx(slope, rel=0.01)
    assert v["control.alpha"] < 1e3 * slope / (1000.0 * 1.1 * 1.1)  # u and the jaw's 10 %
    # stopped at max_force_n (2 N at the configured alpha, 10 load units per goal unit past
    # the contact), then opened
    past = 2.0 * robot.config.control.alpha / 10.0
    assert 30.0 - past - 0.5 < min(fake.gripper_goals) < 30.0 - past + 0.5
    assert fake.gripper_goals[-1] == 33.0


def test_no_reference_between_the_jaws_is_explained(tmp_path):
    robot, fake = fake_hardware(tmp_path, load_per_unit=10.0, contact_pos=None)
    ref = Reference(k_n_per_m=1000.0, rel_uncertainty=0.1)
    proc = AlphaProcedure(n_closings=2, open_request=5.0, speed_mm_s=5.0, pace=False)
    with pytest.raises(RuntimeError, match="no contact"):
        measure(robot, ref, proc)
    assert fake.gripper_goals[-1] == 5.0  # opened again


def test_bad_input_is_named_on_the_last_line(capsys):
    from lerobot_dsgrasp.cli.calibrate_alpha import main

    cases = {
        "--reference.k_n_per_m=1000": "reference.rel_uncertainty=None is invalid",
        "--reference.rel_uncertainty=0.1": "reference.k_n_per_m=None is invalid",
    }
    for arg, message in cases.items():
        assert main(["--robot.type=so101_dsgrasp_sim", arg]) == 2
        last = capsys.readouterr().err.strip().splitlines()[-1]
        assert message in last and "expected" in last
    assert main(["--robot.type=so101_dsgrasp_sim", "--reference.rel_uncertainty=0.9"]) == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert "reference.rel_uncertainty=0.9 is invalid: expected" in last
    assert main(["--robot.type=so101_dsgrasp_sim", "--procedure.speed_mm_s=9"]) == 2
    assert "procedure.speed_mm_s=9" in capsys.readouterr().err.strip().splitlines()[-1]


def test_cli_on_the_simulated_arm(tmp_path, capsys):
    from lerobot_dsgrasp.cli.calibrate_alpha import main, parse_args

    out = tmp_path / "cal.yaml"
    argv = [
        "--config_path=configs/trial/alpha_sim.yaml", "--procedure.n_closings=3",
        "--procedure.confidence=0.99",
        f"--output={out}",
    ]  # fmt: skip
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "floor" not in captured.err
    text = captured.out
    assert "alpha_lower = alpha_hat x" in text and "effort_sign = +1" in text
    assert "certified (budget law) floor" in text
    hint = next(line for line in text.splitlines() if line.startswith("use it: "))
    cfg = parse_args([*hint.removeprefix("use it: ").split(), "--reference.k_n_per_m=1000",
                      "--reference.rel_uncertainty=0.1"])  # fmt: skip
    assert cfg.robot.control.alpha < FEETECH.alpha


def test_help():
    bin_dir = Path(sys.executable).parent
    out = subprocess.run(
        [bin_dir / "dsgrasp-calibrate-alpha", "--help"], capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert "reference.k_n_per_m" in out.stdout


def test_the_sim_config_parses():
    from lerobot_dsgrasp.cli.calibrate_alpha import parse_args

    cfg = parse_args(["--config_path=configs/trial/alpha_sim.yaml"])
    assert cfg.reference.k_n_per_m == cfg.robot.object_k_n_per_m
    assert dataclasses.asdict(cfg.procedure)["speed_mm_s"] == 0.5


def test_ctrl_c_mid_squeeze_opens_the_jaw(tmp_path):
    """The probe cannot latch and the arm keeps its torque: an interrupt must not leave the
    reference squeezed."""
    robot, fake = fake_hardware(tmp_path, load_per_unit=10.0)
    send, pressed = robot.send_action, []

    def interrupted(action):
        if fake.squeeze() > 0.5 and not pressed:  # half a gripper unit into the reference
            pressed.append(True)
            raise KeyboardInterrupt
        return send(action)

    robot.send_action = interrupted
    ref = Reference(k_n_per_m=1000.0, rel_uncertainty=0.1)
    proc = AlphaProcedure(n_closings=2, open_request=33.0, pace=False)
    with pytest.raises(KeyboardInterrupt):
        measure(robot, ref, proc)
    assert pressed and fake.squeeze() == 0.0 and fake.gripper_goals[-1] == 33.0
