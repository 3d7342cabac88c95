"""The robustness design (studies/design.py), its report, the miscalibration fields of a
trial, the trial keys they leave alone, the quick form end to end, and dsgrasp-plan."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math

import pytest
import yaml

from lerobot_dsgrasp.cli import plan as plan_cli
from lerobot_dsgrasp.cli import sweep as sweep_cli
from lerobot_dsgrasp.cli.sweep import parse_args
from lerobot_dsgrasp.sim.trial_config import TrialConfig, build_controller
from lerobot_dsgrasp.studies.config import SweepConfig, expand_trials
from lerobot_dsgrasp.studies.design import DesignConfig, draw_trials, stratum_of, stratum_sizes
from lerobot_dsgrasp.studies.report.robustness import (
    by_stratum,
    interval,
    robustness_markdown,
    robustness_png,
    safe_region,
)
from lerobot_dsgrasp.studies.store import trial_key

# Few settings of the latch model (speed, noise, told factors), so drawing is quick.
NARROW = dict(v_close_mm_s=[4.0, 4.0], noise_scale=[1.0, 1.0], told_sigma_factor=[0.5, 1.0])
BASE = TrialConfig(k_min_n_per_m=2000.0, k_max_n_per_m=2400.0, hold_law="budget")


def test_presets_keep_their_trial_keys():
    """New TrialConfig fields at their defaults change no key: results folders still resume."""
    expected = {
        "paper": "968c7e94b514791f",
        "floor": "664bafc311bd0817",
        "bound": "4457f8216bf8c7cc",
        # the quick preset's slow window moved to the certified close's 0.2 mm/s (cert);
        # at its old 0.25 mm/s its keys are the ones folders on disk have
        "quick": "16cac0aa2ab42e03",
        "quick --v_persist_mm_s=[0.25]": "4432bbc051b52ad8",
    }
    for preset, digest in expected.items():
        name, *extra = preset.split()
        cfg, _ = parse_args([f"--preset={name}", *extra])
        keys = "".join(trial_key(t) for t in expand_trials(cfg))
        assert hashlib.sha1(keys.encode()).hexdigest()[:16] == digest, preset
    moved = dataclasses.replace(BASE, told_alpha_factor=1.5)
    assert trial_key(moved) != trial_key(BASE)


def test_miscalibration_changes_what_the_controller_is_told_only():
    told = build_controller(BASE, 40.0)
    wrong = build_controller(
        dataclasses.replace(BASE, told_alpha_factor=2.0, told_sigma_factor=0.5, noise_scale=2.0),
        40.0,
    )
    assert wrong.alpha == pytest.approx(2 * told.alpha)
    assert wrong.detector.threshold == pytest.approx(2 * told.detector.threshold)
    quieter = build_controller(dataclasses.replace(BASE, told_sigma_factor=0.5), 40.0)
    assert quieter.floor < told.floor  # it believes the sensor quieter than it is


@pytest.mark.parametrize("name", ["noise_scale", "told_sigma_factor", "told_alpha_factor"])
@pytest.mark.parametrize("value", [0.0, 20.0, float("nan")])
def test_miscalibration_fields_are_checked(name, value):
    with pytest.raises(
        ValueError, match=rf"^{name}=.* is invalid: expected a number in \[0.1, 10\]"
    ):
        dataclasses.replace(BASE, **{name: value})


def test_a_smaller_design_is_a_prefix_and_every_trial_is_certified():
    small = draw_trials(DesignConfig(n_trials=20, **NARROW), BASE)
    large = draw_trials(DesignConfig(n_trials=40, **NARROW), BASE)
    assert {trial_key(t) for t in small} <= {trial_key(t) for t in large}
    sizes = stratum_sizes(DesignConfig(n_trials=40))
    assert sizes == {"corner": 12, "broad": 20, "miscalibration": 8}
    assert [sum(stratum_of(t.seed) == s for t in large) for s in sizes] == list(sizes.values())
    for t in large:
        floor = 100 * build_controller(dataclasses.replace(t, allow_below_floor=True), 35).floor
        assert not t.allow_below_floor
        if stratum_of(t.seed) == "corner":
            assert t.diameter_mm == 35.0 and t.k_n_per_m <= 2100
            floor = 100 * build_controller(t, t.diameter_mm).floor
            assert floor <= t.epsilon_pct < floor + 0.0011
        if stratum_of(t.seed) == "broad":
            assert 1.0 <= t.told_alpha_factor <= t.k_n_per_m / 2000 + 1e-9
    assert draw_trials(DesignConfig(n_trials=20, **NARROW), BASE) == small  # seeded
    other = draw_trials(DesignConfig(n_trials=20, seed=1, sampler="random", **NARROW), BASE)
    assert {trial_key(t) for t in other}.isdisjoint({trial_key(t) for t in small})


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("sampler", "sobol", "halton | random"),
        ("diameter_mm", [25.0, 60.0], "30 <= low <= high <= 50"),
        ("corner_share", 0.9, r"\[0, 1 - miscalibration_share\] = \[0, 0.8\]"),
        ("n_trials", 0, "an integer >= 1"),
        ("object_shape", "sphere", "cube | bar | mixed"),
    ],
)
def test_bad_design_fields_name_field_value_and_accepted(field, value, needle):
    kw = {"miscalibration_share": 0.2, field: value}
    with pytest.raises(ValueError, match=rf"design\.{field}=.*{needle}"):
        draw_trials(DesignConfig(**kw), BASE)


def test_a_design_draws_strain_trials_only(tmp_path):
    with pytest.raises(ValueError, match=r"^methods=.*\[strain\] with a design"):
        SweepConfig(output_dir=str(tmp_path), design=DesignConfig(n_trials=4))
    with pytest.raises(ValueError, match=r"design.n_trials=2000000 is invalid"):
        SweepConfig(methods=["strain"], design=DesignConfig(n_trials=2_000_000))


def rows_for(trials, peak=lambda t: t.epsilon_pct - 0.1, damage=False, success=True):
    return [
        {
            **dataclasses.asdict(t),
            "peak_strain_pct": peak(t),
            "damage": damage,
            "success": success,
            "certified_floor_pct": t.epsilon_pct - 0.05,
        }
        for t in trials
    ]


def test_the_object_family_is_drawn_and_reported_apart():
    trials = draw_trials(DesignConfig(n_trials=20, object_shape="mixed", **NARROW), BASE)
    assert {t.object_shape for t in trials} == {"mixed"}
    # the same trials otherwise: only the family moved
    cubes = draw_trials(DesignConfig(n_trials=20, **NARROW), BASE)
    assert [dataclasses.replace(t, object_shape="cube") for t in trials] == cubes
    rows = rows_for(trials)
    for i, r in enumerate(rows):  # what the trial drew: every other one a 1.6 D bar
        r["cube_diameter_mm"] = 40.0
        r["object_length_mm"] = 64.0 if i % 2 else 40.0
    text = robustness_markdown(rows, 1e-4)
    assert "## By object family (certified strata)" in text
    assert "| bar |" in text and "| cube |" in text
    assert "By object family" not in robustness_markdown(rows_for(cubes), 1e-4)


def test_report_counts_rates_intervals_and_the_safe_region(tmp_path):
    trials = draw_trials(DesignConfig(n_trials=40, **NARROW), BASE)
    hit = {trials[0].seed}
    rows = rows_for(trials, peak=lambda t: t.epsilon_pct + (0.2 if t.seed in hit else -0.1))
    strata = by_stratum(rows)
    name = stratum_of(trials[0].seed)
    assert strata[name]["exceed"] == 1 and strata[name]["worst_excess_pct"] == pytest.approx(0.2)
    lo, hi = interval(1, strata[name]["n"])
    assert strata[name]["ci"] == (lo, hi) and 0 < lo < 1 / strata[name]["n"] < hi
    assert interval(0, 29958)[1] < 1.3e-4 and interval(0, 10)[0] == 0.0
    text = robustness_markdown(rows, 1e-4)
    assert "| certified (corner + broad) |" in text and "no: too few" in text
    assert "## Miscalibration (outside the certificate)" in text
    region = safe_region(rows)
    assert sum(c["n"] for c in region) == sum(
        stratum_of(t.seed) != "miscalibration" for t in trials
    )
    # safe: nothing exceeded, epsilon below the damage strain (BASE's 1.5 %), 3 trials or more
    assert all(
        c["safe"]
        == (c["exceed"] == 0 and c["epsilon_pct"][0] < c["damage_strain_pct"] and c["n"] >= 3)
        for c in region
    )
    # a cell of one or two clean trials is never called safe; three of them are
    clean = next(c for c in region if c["safe"])
    row = next(
        r
        for r in rows
        if stratum_of(r["seed"]) != "miscalibration"
        and r["v_close_mm_s"] == clean["v_close_mm_s"]
        and clean["epsilon_pct"][0] <= r["epsilon_pct"] < clean["epsilon_pct"][1]
    )
    assert not any(c["safe"] for c in safe_region([row])) and not any(
        c["safe"] for c in safe_region([row, row])
    )
    three = safe_region([row, row, row])
    assert three and all(c["safe"] for c in three)
    assert any(c["exceed"] == 0 and not c["safe"] for c in region)  # above 1.5 %
    assert not any(c["safe"] for c in safe_region(rows_for(trials, success=False)))
    png = robustness_png(rows, tmp_path / "r.png")
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_quick_form_end_to_end(tmp_path, capsys):
    out = tmp_path / "robustness"
    args = [
        "--preset=robustness",
        "--design.n_trials=200",
        f"--output_dir={out}",
        "--workers=2",
        "--show_progress=false",
    ]
    assert sweep_cli.main(args) == 0
    text = capsys.readouterr().out
    assert "sweep done: 200/200 trials on disk" in text
    assert "certified (corner + broad)" in text
    rows = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    strata = by_stratum(rows)
    assert [strata[s]["n"] for s in ("corner", "broad", "miscalibration")] == [60, 100, 40]
    # the certificate's claim, on the quick form's 160 certified grasps
    assert strata["certified (corner + broad)"]["exceed"] == 0, robustness_markdown(rows, 1e-4)
    assert all(
        r["epsilon_pct"] >= r["certified_floor_pct"] - 1e-9
        for r in rows
        if stratum_of(r["seed"]) != "miscalibration"
    )
    assert (out / "robustness.png").read_bytes()[:4] == b"\x89PNG"
    assert "resolves the risk" in (out / "robustness.md").read_text()


def test_plan_never_recommends_an_epsilon_above_the_damage_strain():
    from lerobot_dsgrasp.studies.plan import recommend

    def cell(v, e0):
        return {"v_close_mm_s": v, "epsilon_pct": (e0, e0 + 0.25), "n": 5, "safe": True}

    region = [cell(5.0, 2.75), cell(3.0, 2.25), cell(3.0, 1.0)]
    floors = {5.0: 2.99, 3.0: 2.2}.__getitem__  # percent at the smallest D
    fastest = recommend(region, floors)
    assert (fastest["v_close_mm_s"], fastest["epsilon_pct_recommended"]) == (5.0, 2.99)
    # damage at 2.5 %: 5 mm/s has no certified epsilon below it, 3 mm/s has
    capped = recommend(region, floors, damage_pct=2.5)
    assert (capped["v_close_mm_s"], capped["epsilon_pct_recommended"]) == (3.0, 2.375)
    assert recommend(region, floors, damage_pct=2.3)["epsilon_pct_recommended"] == 2.3
    assert recommend(region, floors, damage_pct=2.1) is None


@pytest.mark.slow
def test_plan_recommends_and_writes_a_robot_config(tmp_path, capsys):
    from lerobot_dsgrasp.control import ControllerConfig
    from lerobot_dsgrasp.gripper.config import hardware_control_defaults

    out = tmp_path / "plan"
    args = [
        "--k_min_n_per_m=1500",
        "--k_max_n_per_m=3000",
        "--diameter_mm=[30, 50]",
        "--sigma=4",
        "--effort_preset=feetech",
        # the real robot admits a real servo by default: its floor at k_min 1500, D 30 - 1 mm
        # is 4.29 % at 3 mm/s (docs/method.md section 1)
        "--damage_strain_pct=6",
        "--epsilon_max_pct=6",
        "--v_close_mm_s=[3, 4]",
        "--n_trials=60",  # cells between that floor and 6 % need their 3 trials each
        "--workers=2",
        f"--output_dir={out}",
    ]
    assert plan_cli.main(args) == 0
    text = capsys.readouterr().out
    assert "recommended: v_close_mm_s=" in text
    written = yaml.safe_load(next(out.glob("*_plan.yaml")).read_text())
    control = written["robot"]["control"]
    assert written["robot"]["type"] == "so101_dsgrasp"
    assert control["k_min_n_per_m"] == 1500 and control["min_diameter_mm"] == 30
    assert control["epsilon_pct"] <= 6.0  # never above the declared damage strain
    # the robot's own controller takes it: epsilon at or above its certified floor
    hw = hardware_control_defaults()
    detector = dataclasses.replace(hw.detector, **control.pop("detector"))
    built = dataclasses.replace(hw, detector=detector, **control).build()
    assert isinstance(hw, ControllerConfig) and not math.isnan(built.floor)

    assert plan_cli.main(["--diameter_mm=[25, 60]"]) == 2
    assert "PlanConfig.diameter_mm=[25.0, 60.0] is invalid" in capsys.readouterr().err
