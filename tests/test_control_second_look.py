"""The hold's second look (control/second_look.py): one re-grant from readings at the still
jaw, at the same per-grasp risk, on the analytic plant through the real controller."""

import dataclasses

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig
from lerobot_dsgrasp.control.admitted import AdmittedModel
from lerobot_dsgrasp.studies import certificate as cs
from lerobot_dsgrasp.studies.conditions import ISSUE_CONDITIONS, Condition


def corner_holds(base: ControllerConfig, n: int, hold_ticks: int = 150, condition=None):
    runs = cs.corner_runs(base, n, hold_ticks)
    if condition is not None:
        runs = [dataclasses.replace(r, condition=condition) for r in runs]
    outcomes = cs.run_all(base, runs)
    final = np.array([o.final for o in outcomes if not o.aborted])
    peak = max(o.peak - r.epsilon for r, o in zip(runs, outcomes, strict=True))
    return runs[0].epsilon, final, peak


def test_the_look_is_off_by_default_and_its_share_of_the_risk_leaves_the_floor_alone():
    plain = ControllerConfig(diameter_mm=35.0, epsilon_pct=3.0)
    look = dataclasses.replace(plain, second_look_ticks=50)
    assert plain.build().second_look is None
    assert look.build().floor == plain.build().floor  # the floor keeps its half of the risk
    z = [c.guard(c.certificate()).cfg.z_online for c in (plain, look)]
    assert z[1] > z[0]  # the online bound takes risk / 4 with the look


def test_the_look_brings_the_corners_hold_near_epsilon_and_never_above():
    base = ControllerConfig(diameter_mm=35.0, epsilon_pct=3.0, second_look_ticks=50)
    eps, final, peak = corner_holds(base, 300)
    assert peak <= 0.0
    # the median baseline's error (1.25 sigma / sqrt 10) does not average out at the jaw: the
    # hold settles about 0.30 % below epsilon (0.55 % without the look)
    assert eps - 0.0032 < final.mean() < eps - 0.0025
    _, before, _ = corner_holds(dataclasses.replace(base, second_look_ticks=0), 300)
    assert final.mean() > before.mean() + 0.002


def test_with_a_40_sample_mean_baseline_the_hold_is_within_0_30_pct_of_epsilon():
    det = DetectorConfig(n_warm=40, baseline="mean")
    base = ControllerConfig(diameter_mm=35.0, epsilon_pct=3.0, second_look_ticks=50, detector=det)
    eps, final, peak = corner_holds(base, 300)
    assert peak <= 0.0 and final.mean() > eps - 0.0030


LOOK_DRIFT = Condition("ramp -2 sigma over the look", level_sigmas=-2.0, level_from=40, level_to=90)


@pytest.mark.parametrize("condition", [*ISSUE_CONDITIONS, LOOK_DRIFT], ids=lambda c: c.name)
def test_under_the_servo_model_no_admitted_condition_takes_the_look_past_epsilon(condition):
    base = ControllerConfig(
        diameter_mm=35.0, epsilon_pct=3.0, second_look_ticks=50, admitted=AdmittedModel.servo()
    )
    _, final, peak = corner_holds(base, 120, 120, condition)
    assert peak <= 0.0 and final.size > 100
