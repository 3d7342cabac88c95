"""A contact the effort reading hides, on the real robot's defaults (control/tracking.py).

The plant is sim/servo_plant.py: a position-mode servo with a P loop on raw ticks, the goal
rounded toward open onto them, stiction and a back-EMF lag, its duty read as Present_Load.
With the hardware defaults (a 10 % jaw-slope allowance, the drive offset, 0.115 mm goal
steps) the net is 3.7 mm deep: a reading that hides the contact used to squeeze to the net.
"""

import dataclasses

import pytest

from lerobot_dsgrasp.control import FaultCode
from lerobot_dsgrasp.control.tracking import TrackingConfig
from lerobot_dsgrasp.gripper.config import hardware_control_defaults
from lerobot_dsgrasp.studies.guard_cues import hardware as hw
from lerobot_dsgrasp.studies.guard_cues import live, saturated, zero_every_third
from lerobot_dsgrasp.studies.guard_cues import servo_close as run


@pytest.mark.parametrize("stream", [saturated, zero_every_third], ids=lambda s: s.__name__)
def test_a_hidden_contact_ends_within_half_a_percent_of_epsilon_and_reopens(stream):
    c = hw()
    eps = c.epsilon_pct / 100
    for seed in range(8):
        ctrl, peak = run(c, stream, seed=seed)
        s = ctrl.state
        assert peak <= eps + 0.005, (seed, peak)
        # a latch the noise let through grips below epsilon; else the cue reopened the jaw
        assert s.fault_code in (FaultCode.NONE, FaultCode.HIDDEN_CONTACT), s.fault_code
        if s.fault_code == FaultCode.HIDDEN_CONTACT:
            assert s.aborted and "lagged its goal" in s.fault_detail
        else:
            assert s.committed and peak <= eps
    # without the cue the same close squeezes on toward the net (4.2 % at epsilon 2.99 %, the
    # servo model's floor; twice the target's half a percent past epsilon at least)
    off = hw(tracking=TrackingConfig())
    ctrl, peak = run(off, zero_every_third, seed=0)
    assert ctrl.state.fault_code in (FaultCode.NONE, FaultCode.NO_LATCH) and peak > eps + 0.01


PLANTS = [
    {},
    {"stiction": 1.0},
    {"stiction": 1.5, "damping_n_s_per_m": 20.0},
    {"damping_n_s_per_m": 60.0},
    {"gain_per_tick": 5.0},  # a stiffer loop than declared (P = 20)
    # the jaw map 10 % short: the jaw starts and meets the object 10 % wider than read
    {"friction_n": 12.0 / (25.0 / 0.75), "slope_error": 0.1, "free_mm": 12.0},
]


def _ids(p):
    return ",".join(f"{k}={v:g}" for k, v in p.items())


@pytest.mark.parametrize("plant", PLANTS, ids=_ids)
def test_no_false_trip_on_a_free_close_or_a_live_one(plant):
    c = hw()
    eps = c.epsilon_pct / 100
    plant = dict(plant)
    free_mm = plant.pop("free_mm", 6.0)
    for k, seed in [(2000.0, 0), (2000.0, 1), (4000.0, 2), (10000.0, 3)]:
        ctrl, peak = run(c, live, k=k, seed=seed, free_mm=free_mm, **plant)
        assert ctrl.state.committed and ctrl.state.fault_code == FaultCode.NONE, (k, seed)
        assert peak <= eps
    # no object at all: the close runs free to the net and stops there, not on the cue
    ctrl, _ = run(c, live, k=0.0, free_mm=20.0, **plant)
    assert ctrl.state.fault_code == FaultCode.NO_LATCH


def test_the_cue_needs_the_raw_tick_it_is_counted_in():
    with pytest.raises(ValueError, match="tracking.gain_per_tick=4.0 is invalid") as err:
        dataclasses.replace(hardware_control_defaults(), goal_resolution_mm=0.0)
    assert "goal_resolution_mm" in str(err.value)
    with pytest.raises(ValueError, match=r"tracking.lag_s=-1 is invalid: expected a number in \[0"):
        TrackingConfig(lag_s=-1)


def test_the_cue_lag_must_cover_the_servo_lag_the_certificate_admits():
    from lerobot_dsgrasp.control.admitted import AdmittedModel

    slow = AdmittedModel(servo_lag_ms=60.0)
    with pytest.raises(ValueError, match="tracking.lag_s=0.04 is invalid with admitted") as err:
        dataclasses.replace(hardware_control_defaults(), admitted=slow)
    assert str(err.value).endswith("expected tracking.lag_s >= 0.06")
    cue = TrackingConfig(gain_per_tick=4.0, lag_s=0.06)
    assert dataclasses.replace(hardware_control_defaults(), admitted=slow, tracking=cue)


def test_the_real_robot_refuses_a_p_gain_the_cue_does_not_know(tmp_path):
    from lerobot_dsgrasp.robots.so101_dsgrasp import SO101DsgraspConfig

    ok = SO101DsgraspConfig(port="/dev/fake", calibration_dir=tmp_path)
    assert ok.control.tracking.gain_per_tick == ok.position_p_coefficient / 4 == 4.0
    with pytest.raises(ValueError, match="control.tracking.gain_per_tick=4.0 is invalid") as e:
        SO101DsgraspConfig(port="/dev/fake", calibration_dir=tmp_path, position_p_coefficient=32)
    assert "position_p_coefficient=32" in str(e.value) and "expected 8" in str(e.value)
    cfg = hardware_control_defaults()
    cfg.tracking = TrackingConfig(gain_per_tick=8.0)
    SO101DsgraspConfig(
        port="/dev/fake", calibration_dir=tmp_path, position_p_coefficient=32, control=cfg
    )
