"""The realistic scene (issue 10): Coulomb friction that holds and slips where it should, no
chatter at the top, drawn objects and lifts, outcome reasons and margins, the Feetech-like
effort signal. Behaviour only; the figures are in docs/results.md."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from lerobot_dsgrasp.sim import draws
from lerobot_dsgrasp.sim.contact import CONTACT_SETTINGS
from lerobot_dsgrasp.sim.effort import FEETECH, PAPER, EffortModel
from lerobot_dsgrasp.sim.friction_probe import slip_threshold
from lerobot_dsgrasp.sim.metrics import GRAVITY_M_S2, OUTCOMES, classify_outcome, friction_margin
from lerobot_dsgrasp.sim.motion import lift_peak_accel_m_s2, lift_ticks_for_accel, shake_offsets
from lerobot_dsgrasp.sim.scene_config import ObjectParams
from lerobot_dsgrasp.sim.trial import get_scene, run_trial
from lerobot_dsgrasp.sim.trial_config import TrialConfig
from lerobot_dsgrasp.studies.config import repo_preset_trial

# configs/sweep/realistic.yaml's trial block, without the shake (kept short)
BASE = dataclasses.replace(repo_preset_trial("realistic"), shake_cycles=0)


def realistic(**kw) -> TrialConfig:
    return dataclasses.replace(BASE, **kw)


@pytest.fixture(scope="module")
def scene():
    return get_scene(None, "realistic")


@pytest.mark.parametrize(("friction", "grip_force_n"), [(0.5, 1.5), (0.8, 0.6), (1.2, 1.5)])
def test_slip_threshold_is_coulomb_within_20_percent(scene, friction, grip_force_n):
    """A grip of force F slips at a load 2 mu F (+-20 %) and holds below it."""
    t = slip_threshold(scene, friction=friction, grip_force_n=grip_force_n)
    assert grip_force_n <= t.grip_force_n <= 2 * grip_force_n
    assert math.isfinite(t.load_at_slip_n), "never slipped at twice the Coulomb load"
    assert 0.8 <= t.ratio <= 1.2, t


def test_at_pad_friction_half_both_settings_hold_a_squeezed_object_still():
    """The realistic settings keep a squeezed object at pad friction 0.5 still at the top. On
    MuJoCo 3.x the paper's impratio 200 let it vibrate there (8-15 mm/s, lost); MuJoCo 4.2
    holds it still as well (0.036 mm/s), so both are asserted (docs/results.md, MuJoCo 4)."""
    cfg = TrialConfig(method="fixed_high", k_n_per_m=4000.0, seed=0, friction=0.5)
    paper = run_trial(cfg)
    realistic = run_trial(dataclasses.replace(cfg, contact="realistic"))
    assert realistic.success and realistic.cube_speed_top_mm_s < 1.0
    assert paper.success and paper.cube_speed_top_mm_s < 1.0


@pytest.mark.parametrize("method", ["strain", "fixed_high"])
@pytest.mark.parametrize("friction", [0.5, 1.2])
def test_a_held_object_is_still_at_the_top_when_its_margin_is_three(method, friction):
    """No chatter: under 1 mm/s at the end of the top hold, shake included."""
    for seed in range(2):
        r = run_trial(
            realistic(
                method=method,
                epsilon_pct=1.4,
                k_n_per_m=4000.0,
                seed=seed,
                friction_range=[friction, friction],
                shake_cycles=2,
            )
        )
        if r.outcome == "held" and r.grip_margin >= 3:
            assert r.cube_speed_top_mm_s < 1.0, r.as_row()


def test_draws_are_the_same_object_and_lift_for_every_controller():
    rows = [
        run_trial(realistic(method=m, epsilon_pct=e, k_n_per_m=k, seed=5))
        for m, e, k in (
            ("strain", 1.4, 2000.0),
            ("fixed_low", 1.4, 8000.0),
            ("strain", 3.0, 4000.0),
        )
    ]
    keys = (
        "cube_diameter_mm", "object_family", "object_mass_kg", "pad_friction",
        "table_friction_used", "opening_used_mm", "push_mm", "lift_peak_accel_m_s2",
        "bound_margin",
    )  # fmt: skip
    first = {k: getattr(rows[0], k) for k in keys}
    for r in rows[1:]:
        assert {k: getattr(r, k) for k in keys} == first


def test_draws_respect_their_ranges_and_mass_follows_size_and_density():
    cfg = BASE
    families = set()
    for seed in range(40):
        d = draws.draw(
            dataclasses.replace(cfg, seed=seed),
            diameter_mm=40.0,
            auto_opening_m=0.002,
            warmup_travel_m=0.0012,
            lift_ticks_for_accel=lambda a: lift_ticks_for_accel(0.06, a, 0.02),
        )
        families.add(d.shape)
        assert 35.0 <= d.diameter_mm <= 45.0
        assert 0.5 <= d.friction <= 1.2 and 0.3 <= d.table_friction <= 0.8
        assert 3e-3 <= d.opening_m <= 10e-3
        # the moving pad meets the object only after the warm-up's free closing
        assert d.opening_m - d.start_clearance_m >= 0.0012 - 1e-12
        volume = draws.object_volume_m3(d.shape, d.diameter_mm * 1e-3, d.length_mm * 1e-3)
        assert 300.0 <= d.mass_kg / volume <= 1100.0
        peak = lift_peak_accel_m_s2(0.06, d.lift_ticks * 0.02)
        assert peak <= 3.0 + 1e-9 and peak >= 0.4
    assert families == {"cube", "bar"}


def test_the_paper_preset_draws_what_it_always_drew():
    r = run_trial(
        TrialConfig(seed=3, k_n_per_m=4000.0, hold_ticks=10, lift_ticks=5, top_hold_ticks=5)
    )
    assert (r.object_family, r.object_mass_kg, r.pad_friction, r.table_friction_used) == (
        "cube",
        0.05,
        5.0,
        0.0,
    )
    assert r.push_mm == 0.0 and r.shake_peak_accel_m_s2 == 0.0
    assert CONTACT_SETTINGS[r.contact].impratio == 200.0


def test_margins_follow_their_formula_and_the_bound_margin_ignores_epsilon():
    a, b = (run_trial(realistic(method="strain", epsilon_pct=e, seed=2)) for e in (1.4, 2.5))
    for r in (a, b):
        expected = friction_margin(
            r.pad_friction, r.hold_force_n, r.object_mass_kg, r.lift_peak_accel_m_s2
        )
        assert r.grip_margin == pytest.approx(expected)
        bound_force = 0.014 * r.k_min_n_per_m * r.cube_diameter_mm * 1e-3
        assert r.bound_margin == pytest.approx(
            2
            * r.pad_friction
            * bound_force
            / (r.object_mass_kg * (GRAVITY_M_S2 + r.lift_peak_accel_m_s2))
        )
    assert a.bound_margin == b.bound_margin
    assert 0.0 < a.arm_torque_peak_frac < 1.0  # the STS3215 range carries this load


def test_a_slippery_heavy_object_slips_during_the_lift_and_says_so():
    r = run_trial(
        TrialConfig(
            method="fixed_low", contact="realistic", k_n_per_m=4000.0, seed=1, diameter_mm=40.0,
            friction=0.3, cube_mass_kg=0.2, lift_ticks=20,
        )
    )  # fmt: skip
    assert not r.success and r.outcome == "slipped_lift"
    assert r.grip_margin < 1.0 and r.slip_lift_mm > r.slip_tolerance_mm


def test_a_close_that_never_meets_the_object_says_never_latched():
    r = run_trial(
        TrialConfig(
            method="fixed_low", contact="realistic", k_n_per_m=4000.0, seed=1, opening_mm=10.0,
            timeout_ticks=20, hold_ticks=10,
        )
    )  # fmt: skip
    assert r.outcome == "never_latched" and r.contact_tick == -1 and r.timeout


def test_outcome_reasons_come_in_their_order():
    ok = dict(
        success=False, aborted=False, latched=True, timed_out=False, gripped=True,
        slip_lift_m=0.0, slip_shake_m=0.0, rise_ok=True, slip_tolerance_m=0.005,
    )  # fmt: skip
    cases = {
        "held": dict(success=True),
        "aborted": dict(aborted=True, latched=False),
        "never_latched": dict(latched=False),
        "timed_out": dict(timed_out=True),
        "not_gripped": dict(gripped=False),
        "slipped_lift": dict(slip_lift_m=0.01),
        "dropped_shake": dict(slip_shake_m=0.01),
        "not_still": {},
    }
    assert set(cases) == set(OUTCOMES)
    for outcome, change in cases.items():
        assert classify_outcome(**{**ok, **change}) == outcome
    assert classify_outcome(**{**ok, "rise_ok": False}) == "slipped_lift"


def test_the_push_is_measured():
    rows = [run_trial(realistic(method="fixed_low", seed=s)) for s in range(4)]
    for r in rows:
        assert r.push_mm >= 0.0 and r.push_force_peak_n >= 0.0
        if r.fixed_contact_tick >= 0 and r.contact_tick >= 0:
            assert r.latched_during_push == (r.contact_tick < r.fixed_contact_tick)
    assert any(r.push_mm > 0.5 for r in rows)


def test_the_bar_is_hookean_along_the_grasp_axis(scene):
    scene.reset(ObjectParams(k_n_per_m=4000.0, diameter_m=0.04, shape="bar"), seed=0)
    assert scene.model.geom_size[scene.model.geom("dsgrasp_cube").id][1] == pytest.approx(0.032)
    scene.set_gripper_goal(scene.q_from_gap(0.04 - 0.0006))
    for _ in range(100):
        scene.step()
    delta = 0.04 - scene.gap_m
    assert scene.force_n / delta == pytest.approx(4000.0, rel=0.03)


def test_contact_settings_reach_the_model(scene):
    opt = scene.model.opt
    s = CONTACT_SETTINGS["realistic"]
    assert (opt.impratio, opt.noslip_iterations, opt.tolerance) == (
        s.impratio,
        s.noslip_iterations,
        s.solver_tolerance,
    )
    assert opt.cone == 1  # elliptic


def test_lift_and_shake_profiles():
    ticks = lift_ticks_for_accel(0.06, 3.0, 0.02)
    assert lift_peak_accel_m_s2(0.06, ticks * 0.02) <= 3.0
    assert lift_peak_accel_m_s2(0.06, (ticks - 1) * 0.02) > 3.0
    assert lift_peak_accel_m_s2(0.06, 1.5) == pytest.approx(0.154, abs=1e-3)  # paper preset
    shake = shake_offsets(3, 0.1, 2.0, 0.02)
    assert len(shake) == 75 and abs(shake[-1]) < 1e-12 and np.abs(shake).max() <= 0.1


def test_feetech_effort_offsets_follow_the_goal_and_stay_integers():
    rng = np.random.default_rng(0)
    model = EffortModel(FEETECH, rng)
    rest = np.array([model.sample(0.0) for _ in range(3000)])
    closing = np.array([model.sample(0.0, closing_speed_m_s=0.004) for _ in range(3000)])
    opening = np.array([model.sample(0.0, closing_speed_m_s=-0.004) for _ in range(3000)])
    for r in (rest, closing, opening):
        assert np.all(r == np.round(r))
        assert 3.0 <= r.std() <= 5.0  # the paper's +-3 to 5 units
    assert closing.mean() - rest.mean() == pytest.approx(14.0, abs=0.5)
    assert opening.mean() - rest.mean() == pytest.approx(-18.0, abs=0.5)
    bias = EffortModel(FEETECH, np.random.default_rng(1)).sample(0.0, bias_torque_nm=0.01)
    plain = EffortModel(FEETECH, np.random.default_rng(1)).sample(0.0)
    assert bias - plain == pytest.approx(round(0.01 * FEETECH.load_per_nm), abs=1)


def test_the_paper_effort_model_ignores_the_drive():
    a = EffortModel(PAPER, np.random.default_rng(4))
    b = EffortModel(PAPER, np.random.default_rng(4))
    assert a.sample(1.0, closing_speed_m_s=0.005, bias_torque_nm=0.1) == b.sample(1.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("contact", "soft"),
        ("object_shape", "sphere"),
        ("friction_range", [1.2, 0.5]),
        ("density_range_kg_m3", [300.0]),
        ("lift_accel_range_m_s2", [0.0, 3.0]),
        ("shake_cycles", -1),
        ("shake_frequency_hz", 0.0),
    ],
)
def test_realism_fields_are_checked_by_name(field, value):
    with pytest.raises(ValueError, match="^" + re.escape(f"{field}={value!r} is invalid")):
        TrialConfig(**{field: value})
