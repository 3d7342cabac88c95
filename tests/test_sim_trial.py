"""One simulated grasp-and-lift trial end to end (paper 4.1 / 4.3), on the real SO-101 model."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

from lerobot_dsgrasp.sim.trial import TrialResult, run_trial
from lerobot_dsgrasp.sim.trial_config import PAPER_DIAMETERS_MM, TrialConfig, draw_diameter_mm

SHORT = dict(lift_ticks=40, top_hold_ticks=25, lift_height_mm=40.0)
# The paper's controller (its law, the mean baseline, v_close to the latch at 5 mm/s)
PAPER_LAW = dict(hold_law="paper", baseline="mean", v_close_mm_s=5.0, v_persist_mm_s=None)


@pytest.mark.parametrize("method", ["strain", "fixed_low", "fixed_high"])
def test_each_controller_grasps_and_lifts_a_k6000_cube(method: str) -> None:
    r = run_trial(TrialConfig(method=method, epsilon_pct=1.4, k_n_per_m=6000.0, seed=2, **SHORT))
    assert r.success, r.as_row()
    assert not r.timeout
    assert 0 <= r.contact_tick <= r.commit_tick < 100
    assert r.cube_rise_mm > 0.9 * r.gripper_rise_mm
    assert r.gripper_rise_mm == pytest.approx(40.0, abs=2.0)
    assert r.grip_force_n > 0.3
    assert r.strain_at_stop_pct > 0


def test_methods_order_as_the_paper_says_at_k6000() -> None:
    """fixed_high squeezes well past the strain controller; fixed_low stops gentlest."""
    rows = {
        m: run_trial(TrialConfig(method=m, epsilon_pct=1.4, k_n_per_m=6000.0, seed=2, **SHORT))
        for m in ("strain", "fixed_low", "fixed_high")
    }
    assert rows["fixed_low"].strain_at_stop_pct < rows["strain"].strain_at_stop_pct
    assert rows["strain"].strain_at_stop_pct <= 1.4
    assert rows["fixed_high"].grip_force_n > 2 * rows["strain"].grip_force_n
    assert rows["fixed_high"].damage and not rows["strain"].damage


def test_same_config_same_result_bit_for_bit() -> None:
    cfg = TrialConfig(epsilon_pct=1.5, k_n_per_m=4000.0, seed=7, record_trace=True, **SHORT)
    a = run_trial(cfg)
    run_trial(dataclasses.replace(cfg, k_n_per_m=9000.0, seed=3))  # scene state in between
    b = run_trial(cfg)
    assert _nan_equal(a.as_row(), b.as_row())
    for key, arr in a.trace.items():
        assert np.array_equal(arr, b.trace[key], equal_nan=True), key


def _nan_equal(x: dict, y: dict) -> bool:
    return x.keys() == y.keys() and all(
        (isinstance(v, float) and np.isnan(v) and np.isnan(y[k])) or v == y[k] for k, v in x.items()
    )


def test_seed_changes_noise_and_draws_size_independently_of_k() -> None:
    sizes = {draw_diameter_mm(s) for s in range(30)}
    assert sizes == set(PAPER_DIAMETERS_MM)
    a = run_trial(TrialConfig(k_n_per_m=4000.0, seed=1, record_trace=True, **SHORT))
    b = run_trial(TrialConfig(k_n_per_m=8000.0, seed=1, record_trace=True, **SHORT))
    assert a.cube_diameter_mm == b.cube_diameter_mm == draw_diameter_mm(1)
    c = run_trial(
        TrialConfig(k_n_per_m=4000.0, seed=2, diameter_mm=a.cube_diameter_mm, record_trace=True)
    )
    n = 10
    assert not np.array_equal(a.trace["effort"][:n], c.trace["effort"][:n])


def test_trace_covers_every_tick_and_segments_in_order() -> None:
    cfg = TrialConfig(k_n_per_m=6000.0, seed=0, record_trace=True, **SHORT)
    r = run_trial(cfg)
    tr = r.trace
    n = r.commit_tick + 1 + cfg.hold_ticks + cfg.lift_ticks + cfg.top_hold_ticks
    assert all(len(v) == n for v in tr.values())
    assert np.all(np.diff(tr["segment"]) >= 0)
    np.testing.assert_allclose(tr["r_hook"], tr["force_n"] / (6000.0 * r.cube_diameter_mm * 1e-3))
    # the controller saw the moving pad's force through the effort model
    assert tr["effort"][tr["segment"] == 1].mean() > tr["effort"][:10].mean()


def test_below_floor_epsilon_is_allowed_and_flagged() -> None:
    r = run_trial(TrialConfig(epsilon_pct=0.3, k_n_per_m=10000.0, seed=0, **SHORT, **PAPER_LAW))
    assert r.below_floor
    assert r.strain_at_stop_pct > 0.3  # the floor, not epsilon, sets the stop
    assert r.floor_pct > 0.3
    # the budget law: so far below its certified floor that the latch cannot come within the
    # net (D (1 - eps) less its tolerance): the close aborts rather than squeeze past it
    b = run_trial(TrialConfig(epsilon_pct=0.3, k_n_per_m=2000.0, seed=0, **SHORT))
    assert b.below_floor and b.certified_floor_pct > 1.0
    assert b.aborted and b.fault_code == 1 and b.peak_strain_pct < 0.3 + 0.05 / 35 * 100


def test_soft_cube_under_fixed_high_is_damaged() -> None:
    r = run_trial(TrialConfig(method="fixed_high", k_n_per_m=2000.0, seed=0, **SHORT))
    assert r.damage
    assert r.peak_strain_pct > 1.5


def test_timeout_is_reported() -> None:
    # a stop threshold (50 A above contact) no squeeze reaches: latches, never commits
    r = run_trial(
        TrialConfig(method="fixed_high", f_th_effort=50.0, timeout_ticks=60, seed=0, **SHORT)
    )
    assert r.timeout
    assert r.commit_tick == -1
    assert r.closing_time_s == pytest.approx(60 * 0.02)


def test_timeout_before_contact_stays_a_timeout_when_the_hold_commits() -> None:
    # 15 closing ticks end before the pads reach the cube; the paper's law, still active in
    # the hold, then latches and commits. The close itself timed out and must be reported so.
    r = run_trial(TrialConfig(k_n_per_m=6000.0, seed=0, timeout_ticks=15, **SHORT, **PAPER_LAW))
    assert r.timeout
    assert r.commit_tick == -1
    assert r.contact_tick > 15  # contact happened, after the close had timed out
    assert r.closing_time_s == pytest.approx(15 * 0.02)


def test_the_budget_law_reports_a_timeout_before_contact_and_stays_within_its_net() -> None:
    r = run_trial(TrialConfig(k_n_per_m=6000.0, seed=0, timeout_ticks=15, **SHORT))
    assert r.timeout and not r.aborted and r.fault_code == 0
    assert r.peak_strain_pct <= 1.5 + 0.05 / 35 * 100


def test_result_row_is_flat_scalars() -> None:
    r = run_trial(TrialConfig(k_n_per_m=6000.0, seed=0, **SHORT))
    row = r.as_row()
    assert "trace" not in row
    assert {f.name for f in dataclasses.fields(TrialConfig)} <= row.keys()
    assert all(v is None or isinstance(v, bool | int | float | str) for v in row.values())
    assert isinstance(r, TrialResult)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("method", "soft"),
        ("k_n_per_m", 0.0),
        ("diameter_mm", 80.0),
        ("effort_preset", "x"),
        ("kp_mm_s_per_pct", 50.0),  # the controller's one-tick overshoot check
    ],
)
def test_bad_config_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        TrialConfig(**{field: value})


def test_controller_checks_run_when_the_config_is_built() -> None:
    with pytest.raises(ValueError, match=r"^v_slow_mm_s=8"):
        TrialConfig(method="fixed_low", v_slow_mm_s=8.0)
    # the floor is checked at the smallest cube a seed may draw (35 mm): the paper's law's
    # is 1.42 % at 5 mm/s, the certified one of the default close 1.39 %
    with pytest.raises(ValueError, match=r"^epsilon_pct=1\.4 is below"):
        TrialConfig(epsilon_pct=1.4, allow_below_floor=False, **PAPER_LAW)
    TrialConfig(epsilon_pct=1.4, diameter_mm=40.0, allow_below_floor=False, **PAPER_LAW)
    with pytest.raises(ValueError, match=r"^epsilon_pct=1\.3 is below the certified"):
        TrialConfig(epsilon_pct=1.3, allow_below_floor=False)
    TrialConfig(epsilon_pct=1.4, allow_below_floor=False)
    TrialConfig(epsilon_pct=1.3, diameter_mm=40.0, allow_below_floor=False)  # floor 1.22 %


def test_model_path_points_at_another_mjcf_of_the_arm(tmp_path) -> None:
    from lerobot_dsgrasp.sim.model_edit import menagerie_so101_path

    # a copy of the arm elsewhere on disk: the override loads that file, not the vendored one
    copy = tmp_path / "so101"
    shutil.copytree(menagerie_so101_path().parent, copy)
    cfg = TrialConfig(k_n_per_m=6000.0, seed=0, **SHORT)
    explicit = run_trial(dataclasses.replace(cfg, model_path=str(copy / "so101.xml")))
    default = run_trial(cfg)
    assert explicit.strain_at_stop_pct == default.strain_at_stop_pct
    with pytest.raises(ValueError, match="model_path"):
        run_trial(dataclasses.replace(cfg, model_path="/no/such/so101.xml"))


def test_both_pads_carry_the_squeeze_on_the_default_table() -> None:
    """DESIGN.md 8 point (1): with the cube against the fixed pad on a frictionless table the
    moving pad (what the effort sees) carries what the object feels."""
    r = run_trial(TrialConfig(k_n_per_m=2000.0, seed=4, record_trace=True, **SHORT))
    tr = r.trace
    loaded = tr["force_n"] > 0.3
    rel = np.abs(tr["force_fixed_n"] - tr["force_moving_n"])[loaded] / tr["force_n"][loaded]
    assert np.median(rel) < 0.01
