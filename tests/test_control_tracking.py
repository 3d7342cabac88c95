"""A contact the effort reading hides, on the real robot's defaults (control/tracking.py).

The plant is sim/servo_plant.py: a position-mode servo with a P loop on raw ticks, the goal
rounded toward open onto them, stiction and a back-EMF lag, its duty read as Present_Load.
With the hardware defaults (a 10 % jaw-slope allowance, the drive offset, 0.115 mm goal
steps) the net is 3.7 mm deep: a reading that hides the contact used to squeeze to the net.
"""

import dataclasses

import numpy as np
import pytest

from lerobot_dsgrasp.control import FaultCode
from lerobot_dsgrasp.control.tracking import TrackingConfig
from lerobot_dsgrasp.gripper.config import hardware_control_defaults
from lerobot_dsgrasp.sim.servo_plant import ServoPlant

D_MM = 35.0
OFFSET = 14.0  # the drive's free-closing offset, load units (the calibration's)


def hw(**kw):
    """The real robot's control defaults, with a calibrated drive offset (and the threshold
    3.3 sigma above it, as dsgrasp-calibrate-noise writes), at epsilon = the floor."""
    c = hardware_control_defaults()
    det = dataclasses.replace(c.detector, free_closing_offset=OFFSET, threshold=OFFSET + 13.2)
    c = dataclasses.replace(c, diameter_mm=D_MM, goal_resolution_mm=0.115, detector=det, **kw)
    return dataclasses.replace(c, epsilon_pct=round(c.build().floor * 100 + 0.005, 3))


def saturated(t, effort, plant, c):
    """The reading's force saturates at 0.3 N (noise on top: it does not freeze)."""
    top = plant.rest_level + OFFSET + 0.3 * c.alpha
    return round(min(plant.rest_level + plant.duty, top) + plant.rng.normal(0.0, plant.sigma))


def zero_every_third(t, effort, plant, c):
    return 0.0 if t > 12 and t % 3 == 2 else effort


def live(t, effort, plant, c):
    return effort


def run(c, stream, *, k=2000.0, seed=0, free_mm=6.0, ticks=2500, **plant_kw):
    d = c.diameter_mm * 1e-3
    rng = np.random.default_rng([seed, 1])
    plant = ServoPlant(
        k=k, diameter_m=d, gap0_m=d + free_mm * 1e-3 + rng.random() * 0.1e-3, seed=seed,
        tick_m=c.goal_resolution_mm * 1e-3, **plant_kw,
    )  # fmt: skip
    ctrl, peak = c.build(), 0.0
    for t in range(ticks):
        gap, effort = plant.read()
        plant.advance(ctrl.step(gap, stream(t, effort, plant, c)))
        peak = max(peak, plant.true_strain)
    return ctrl, peak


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
    # without the cue the same close squeezes on toward the net (4.2 % at epsilon 1.82 %)
    off = hw(tracking=TrackingConfig())
    ctrl, peak = run(off, zero_every_third, seed=0)
    assert ctrl.state.fault_code in (FaultCode.NONE, FaultCode.NO_LATCH) and peak > eps + 0.02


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
