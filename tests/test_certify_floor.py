"""dsgrasp-certify below the floor is not a pass; one refusal names the floor over every size."""

import json

import pytest

from lerobot_dsgrasp.cli.certify import main
from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.validation import below_floor_message
from lerobot_dsgrasp.robots import SO101DsgraspSimConfig

NO_RUNS = [
    "--study.corner_runs=0",
    "--study.broad_runs=0",
    "--study.push_runs=0",
    "--study.paper_runs=0",
    "--study.workers=1",
]


def test_below_the_floor_is_refused_with_the_floor_in_the_last_line(tmp_path, capsys):
    code = main(["--control.epsilon_pct=0.5", f"--study.output_dir={tmp_path}", *NO_RUNS])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1  # no warnings before it
    assert err[-1].startswith("dsgrasp-certify: error: control.epsilon_pct=0.5 is below the")
    assert "expected control.epsilon_pct >= 1.4 (the floor at D = 35 mm)" in err[-1]
    assert not (tmp_path / "summary.md").exists()


def test_allowed_below_the_floor_says_uncertified_once_and_a_rerun_leaves_no_stale_file(
    tmp_path, capsys
):
    (tmp_path / "corner.png").write_bytes(b"an older run's figure")
    args = [
        "--control.epsilon_pct=0.5",
        "--control.allow_below_floor=true",
        "--study.fault_seeds=1",
    ]
    code = main([*args, f"--study.output_dir={tmp_path}", *NO_RUNS])
    out = capsys.readouterr()
    assert code == 0 and "running uncertified" not in out.err
    assert out.out.count("uncertified") == 1
    summary = (tmp_path / "summary.md").read_text()
    assert summary.count("uncertified") == 1 and "ran at control.epsilon_pct = 0.5 %" in summary
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["epsilon_pct"] == 0.5 and results["control"]["allow_below_floor"] is True
    assert not (tmp_path / "corner.png").exists()  # no corner runs: no figure, not the old one


def test_one_refusal_names_the_floor_over_every_drawn_size():
    with pytest.raises(ValueError) as e:
        SO101DsgraspSimConfig(
            id="x",
            object_diameter_mm=None,
            telemetry_sidecar=False,
            control=ControllerConfig(epsilon_pct=1.3),
        )
    text = str(e.value)
    assert "over the declared sizes 35-45 mm" in text and ">= 1.4 (the floor at D = 35 mm)" in text
    # the value it names is accepted for every size: one round trip
    SO101DsgraspSimConfig(
        id="x",
        object_diameter_mm=None,
        telemetry_sidecar=False,
        control=ControllerConfig(epsilon_pct=1.4),
    )
    one = below_floor_message("epsilon_pct", 1.0, {40.0: 1.219})
    assert one == (
        "epsilon_pct=1 is below the certified floor at D = 40 mm: expected epsilon_pct >= 1.22 "
        "(the floor at D = 40 mm), or set allow_below_floor=true to run uncertified"
    )


def test_the_risk_is_printed_with_its_halves_named():
    parts = ControllerConfig(diameter_mm=35.0, epsilon_pct=3.0).build().floor_parts()
    assert "at risk 5e-05, the latch's half of the per-grasp risk 1e-04" in parts.describe()
