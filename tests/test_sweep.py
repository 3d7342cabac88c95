"""The sweep machinery (grid, validation, resume, pool, CLI) against a fake trial function."""

from __future__ import annotations

import dataclasses
import json
import zlib

import numpy as np
import pytest

from lerobot_dsgrasp.cli import sweep as cli
from lerobot_dsgrasp.sim.trial import TrialResult
from lerobot_dsgrasp.sim.trial_config import TrialConfig
from lerobot_dsgrasp.studies import runner, store
from lerobot_dsgrasp.studies.config import SweepConfig, expand_trials
from lerobot_dsgrasp.studies.runner import run_sweep
from lerobot_dsgrasp.studies.store import trial_key


def fake_trial(cfg: TrialConfig) -> TrialResult:
    """Deterministic stand-in for run_trial: a result that depends on every grid field."""
    h = zlib.crc32(json.dumps(dataclasses.asdict(cfg), sort_keys=True, default=repr).encode())
    rng = np.random.default_rng(h)
    strain = min(cfg.epsilon_pct, 0.4 + 0.1 * cfg.v_close_mm_s) * 2000.0 / cfg.k_n_per_m
    if cfg.method == "fixed_high":
        strain = 3.0
    trace = None
    if cfg.record_trace:
        t = np.arange(30)
        trace = {"tick": t, "true_strain": strain / 100 * t / 29, "gap_mm": 40 - t * 0.1}
    fields = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(TrialConfig)}
    return TrialResult(
        **fields,
        cube_diameter_mm=40.0,
        success=bool(rng.random() < 0.8),
        strain_at_stop_pct=float(strain + rng.normal(0, 0.01)),
        carried_strain_pct=float(strain),
        damage=strain > 1.5,
        timeout=False,
        grip_force_n=float(strain / 100 * cfg.k_n_per_m * 0.04),
        closing_time_s=1.0,
        contact_tick=40,
        commit_tick=50,
        peak_strain_pct=float(strain * 1.1),
        trace=trace,
    )


CALLS: list[TrialConfig] = []


def counting_trial(cfg: TrialConfig) -> TrialResult:
    CALLS.append(cfg)
    return fake_trial(cfg)


class Interrupt:
    """Raises KeyboardInterrupt on the (n+1)-th call, as a Ctrl-C half-way would."""

    def __init__(self, n: int):
        self.n, self.calls = n, 0

    def __call__(self, cfg: TrialConfig) -> TrialResult:
        if self.calls >= self.n:
            raise KeyboardInterrupt
        self.calls += 1
        return fake_trial(cfg)


def broken_trial(cfg: TrialConfig) -> TrialResult:
    if cfg.seed == 1:
        raise RuntimeError("simulated instability")
    return fake_trial(cfg)


def small(tmp_path, **kw) -> SweepConfig:
    base = dict(
        name="t",
        output_dir=str(tmp_path / "out"),
        methods=["strain", "fixed_low", "fixed_high"],
        epsilon_pct=[0.7, 1.4],
        k_n_per_m=[2000.0, 4000.0],
        n_seeds=3,
        workers=1,
        show_progress=False,
        reports=["table1", "table2", "heatmap"],
    )
    base.update(kw)
    return SweepConfig(**base)


def test_paper_preset_grid_is_the_papers():
    cfg, _ = cli.parse_args(["--preset=paper"])
    trials = expand_trials(cfg)
    assert len(trials) == 2000
    by_method = {
        m: [t for t in trials if t.method == m] for m in ("strain", "fixed_low", "fixed_high")
    }
    assert [len(v) for v in by_method.values()] == [1500, 250, 250]
    assert {t.epsilon_pct for t in by_method["strain"]} == {0.3, 0.7, 1.3, 1.4, 1.5, 2.0}
    assert {t.k_n_per_m for t in trials} == {2000.0, 4000.0, 6000.0, 8000.0, 10000.0}
    assert {t.seed for t in trials} == set(range(50))
    assert all(t.allow_below_floor for t in trials)
    assert len({trial_key(t) for t in trials}) == 2000


def test_floor_and_bound_presets():
    floor, _ = cli.parse_args(["--preset=floor"])
    trials = expand_trials(floor)
    assert {t.v_persist_mm_s for t in trials} == {None, 1.0}
    assert {t.k_n_per_m for t in trials} == {10000.0}
    assert {t.epsilon_pct for t in trials} == {0.7}
    assert len(trials) == len(floor.v_close_mm_s) * 2 * 10
    bound, _ = cli.parse_args(["--preset=bound"])
    assert all(t.v_persist_mm_s is not None for t in expand_trials(bound))


def test_cli_overrides_any_field_dotted():
    cfg, dry = cli.parse_args(
        [
            "--preset=quick",
            "--n_seeds=4",
            "--k_n_per_m=[6000]",
            "--trial.cube_mass_kg=0.1",
            "--trial.effort_preset=feetech",
            "--dry_run",
        ]
    )
    assert dry and cfg.n_seeds == 4 and cfg.k_n_per_m == [6000.0]
    assert all(t.effort_preset == "feetech" and t.cube_mass_kg == 0.1 for t in expand_trials(cfg))


def test_baselines_ignore_epsilon_and_persistence(tmp_path):
    cfg = small(tmp_path, v_persist_mm_s=[None, 1.0])
    trials = expand_trials(cfg)
    base = [t for t in trials if t.method != "strain"]
    assert len(base) == 2 * 2 * 3  # 2 baselines x 2 k x 3 seeds, once each
    assert {t.v_persist_mm_s for t in base} == {None}
    assert len([t for t in trials if t.method == "strain"]) == 2 * 2 * 2 * 3


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("methods", ["strain", "fixed_mid"], "fixed_mid"),
        ("methods", [], "non-empty"),
        ("epsilon_pct", [0.7, 0.0], "0.0"),
        ("epsilon_pct", [-1.0], "-1.0"),
        ("epsilon_pct", [float("nan")], "nan"),
        ("epsilon_pct", [25.0], "(0, 20]"),
        ("k_n_per_m", [], "non-empty"),
        ("k_n_per_m", [4000.0, 4000.0], "distinct"),
        ("v_close_mm_s", [0.0], "speeds in (0, 50]"),
        ("v_persist_mm_s", [-1.0], "null"),
        ("n_seeds", 0, ">= 1"),
        ("seed_start", -1, ">= 0"),
        ("workers", -2, ">= 0"),
        ("reports", ["tabel1"], "table1"),
        ("name", "", "non-empty"),
    ],
)
def test_bad_sweep_fields_name_field_value_and_accepted(tmp_path, field, value, needle):
    with pytest.raises(ValueError) as exc:
        run_sweep(small(tmp_path, **{field: value}), trial_fn=counting_trial)
    msg = str(exc.value)
    assert msg.startswith(f"{field}=") and needle in msg
    assert "accepted" in msg or "expected" in msg
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def test_bad_output_dir(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        with pytest.raises(ValueError, match="^output_dir="):
            run_sweep(small(tmp_path, output_dir=str(out)), trial_fn=counting_trial)


def test_grid_point_rejected_by_trial_config_names_the_point(tmp_path):
    # v_persist above the slowest v_close is refused by TrialConfig itself.
    cfg = small(tmp_path, v_close_mm_s=[1.0, 5.0], v_persist_mm_s=[2.0])
    CALLS.clear()
    with pytest.raises(ValueError, match=r"^v_persist_mm_s=2\.0 is invalid.*grid point"):
        run_sweep(cfg, trial_fn=counting_trial)
    assert CALLS == []


@pytest.mark.parametrize(
    ("trial", "needle"),
    [
        (dict(v_slow_mm_s=10.0), r"^trial\.v_slow_mm_s=10\.0"),  # > v_close, baselines
        (dict(allow_below_floor=False), r"^epsilon_pct=0\.7 is below the .*floor"),
    ],
)
def test_grid_point_the_controller_would_refuse_fails_before_any_trial(tmp_path, trial, needle):
    cfg = small(tmp_path, trial=TrialConfig(**trial))
    CALLS.clear()
    with pytest.raises(ValueError, match=needle):
        run_sweep(cfg, trial_fn=counting_trial)
    assert CALLS == []


def test_unknown_preset_and_bad_values_on_the_cli(capsys):
    assert cli.main(["--preset=nope"]) == 2
    err = capsys.readouterr().err
    assert "preset='nope'" in err and "paper" in err and "quick" in err
    assert cli.main(["--preset=quick", "--trial.effort_preset=ampere", "--dry_run"]) == 2
    err = capsys.readouterr().err
    assert "trial.effort_preset='ampere'" in err and "feetech" in err
    assert cli.main(["--preset=quick", "--n_seeds=0", "--dry_run"]) == 2
    assert "n_seeds=0" in capsys.readouterr().err


def test_resume_redoes_nothing_after_an_interrupt(tmp_path):
    cfg = small(tmp_path)
    n_total = len(expand_trials(cfg))
    stopper = Interrupt(5)
    first = run_sweep(cfg, trial_fn=stopper)
    assert first.interrupted and len(first.rows) == 5
    lines = (tmp_path / "out" / "trials.jsonl").read_text().splitlines()
    done_keys = {json.loads(line)["key"] for line in lines}
    assert len(done_keys) == 5

    CALLS.clear()
    second = run_sweep(cfg, trial_fn=counting_trial)
    assert not second.interrupted
    assert second.n_resumed == 5 and second.n_ran == n_total - 5
    assert len(CALLS) == n_total - 5
    assert not done_keys & {trial_key(c) for c in CALLS}
    assert len(second.rows) == n_total

    CALLS.clear()
    third = run_sweep(cfg, trial_fn=counting_trial)
    assert CALLS == [] and third.n_resumed == n_total
    # Grid order, not completion order, and identical to a run without interruption.
    fresh = run_sweep(
        dataclasses.replace(cfg, output_dir=str(tmp_path / "fresh")), trial_fn=fake_trial
    )

    def strip(rows):  # json: NaN == NaN there, unlike in a dict comparison
        return [json.dumps({k: v for k, v in r.items() if k != "trial_wall_s"}) for r in rows]

    assert strip(second.rows) == strip(fresh.rows)


def test_torn_last_line_is_rerun_not_fatal(tmp_path):
    cfg = small(tmp_path, methods=["strain"], epsilon_pct=[1.4], k_n_per_m=[4000.0])
    run_sweep(cfg, trial_fn=fake_trial)
    path = tmp_path / "out" / "trials.jsonl"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:20])  # a kill mid-write
    CALLS.clear()
    out = run_sweep(cfg, trial_fn=counting_trial)
    assert len(CALLS) == 1 and len(out.rows) == 3
    # the fragment is gone and the rerun trial went onto a line of its own
    text = path.read_text()
    assert text.endswith("\n") and len(text.splitlines()) == 3
    assert sorted(json.loads(line)["key"] for line in text.splitlines()) == sorted(
        json.loads(line)["key"] for line in lines
    )  # every line a whole row (json.loads raises on the fragment)
    CALLS.clear()
    again = run_sweep(cfg, trial_fn=counting_trial)
    assert CALLS == [] and again.n_resumed == 3


def test_a_whole_last_row_without_its_newline_is_kept(tmp_path):
    cfg = small(tmp_path, methods=["strain"], epsilon_pct=[1.4], k_n_per_m=[4000.0])
    run_sweep(cfg, trial_fn=fake_trial)
    path = tmp_path / "out" / "trials.jsonl"
    before = path.read_text()
    path.write_text(before.rstrip("\n"))  # killed between the row and its newline
    CALLS.clear()
    assert run_sweep(cfg, trial_fn=counting_trial).n_resumed == 3
    assert CALLS == [] and path.read_text() == before


def test_changed_grid_runs_only_new_points_and_reports_only_the_grid(tmp_path):
    run_sweep(small(tmp_path, n_seeds=2), trial_fn=fake_trial)
    CALLS.clear()
    out = run_sweep(small(tmp_path, n_seeds=3), trial_fn=counting_trial)
    assert {c.seed for c in CALLS} == {2}
    smaller = run_sweep(small(tmp_path, n_seeds=1), trial_fn=counting_trial)
    assert {r["seed"] for r in smaller.rows} == {0} and len(out.rows) > len(smaller.rows)


def test_resume_false_starts_afresh(tmp_path):
    cfg = small(tmp_path, methods=["fixed_low"], k_n_per_m=[4000.0], n_seeds=2)
    run_sweep(cfg, trial_fn=fake_trial)
    CALLS.clear()
    run_sweep(dataclasses.replace(cfg, resume=False), trial_fn=counting_trial)
    assert len(CALLS) == 2
    assert len((tmp_path / "out" / "trials.jsonl").read_text().splitlines()) == 2


def test_a_failing_trial_is_reported_and_not_stored(tmp_path):
    cfg = small(tmp_path, methods=["fixed_low"], k_n_per_m=[4000.0], n_seeds=3)
    out = run_sweep(cfg, trial_fn=broken_trial)
    assert len(out.failures) == 1 and "simulated instability" in out.failures[0][1]
    assert {r["seed"] for r in out.rows} == {0, 2}
    CALLS.clear()
    run_sweep(cfg, trial_fn=counting_trial)
    assert [c.seed for c in CALLS] == [1]  # retried on resume


def test_process_pool_matches_in_process_and_writes_files(tmp_path):
    cfg = small(tmp_path, workers=2, n_traces=3, reports=["table1", "table2", "heatmap", "traces"])
    pooled = run_sweep(cfg, trial_fn=fake_trial)
    serial = run_sweep(
        dataclasses.replace(cfg, workers=1, output_dir=str(tmp_path / "s")), trial_fn=fake_trial
    )
    assert pooled.workers == 2 and serial.workers == 1
    key = lambda rows: [(r["key"], r["strain_at_stop_pct"], r["success"]) for r in rows]  # noqa: E731
    assert key(pooled.rows) == key(serial.rows)
    out = tmp_path / "out"
    for name in (
        "trials.csv",
        "table1.md",
        "table2.md",
        "grid_heatmap.png",
        "details.md",
        "sweep_config.yaml",
    ):
        assert (out / name).is_file(), name
    assert len(list((out / "traces").glob("*.npz"))) == 3
    assert len(list(out.glob("trace_*.png"))) == 3
    csv_lines = (out / "trials.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(pooled.rows) and csv_lines[0].startswith("key,")


def test_saved_config_reloads_to_the_same_grid(tmp_path):
    import draccus

    cfg = small(tmp_path, v_persist_mm_s=[None, 0.5])
    run_sweep(cfg, trial_fn=fake_trial)
    again = draccus.parse(SweepConfig, config_path=tmp_path / "out" / "sweep_config.yaml", args=[])
    assert [trial_key(t) for t in expand_trials(again)] == [
        trial_key(t) for t in expand_trials(cfg)
    ]


def test_summary_names_counts_and_folder(tmp_path):
    out = run_sweep(small(tmp_path), trial_fn=fake_trial)
    text = "\n".join(runner.summary_lines(out))
    assert f"{out.n_total}/{out.n_total} trials" in text
    assert "Proposed (ε = 0.7 %, budget law)" in text and str(tmp_path / "out") in text


def test_resumed_trials_from_other_code_are_flagged(tmp_path, monkeypatch):
    cfg = small(tmp_path, methods=["fixed_low"], k_n_per_m=[4000.0], n_seeds=2)
    first = run_sweep(cfg, trial_fn=fake_trial)
    assert first.n_stale == 0 and all(r["code"] == store.code_fingerprint() for r in first.rows)
    assert run_sweep(cfg, trial_fn=fake_trial).n_stale == 0
    monkeypatch.setattr(runner, "code_fingerprint", lambda: "another")
    again = run_sweep(cfg, trial_fn=counting_trial)
    assert again.n_stale == 2
    assert "--resume=false" in "\n".join(runner.summary_lines(again))
