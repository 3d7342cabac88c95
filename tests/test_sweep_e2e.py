"""The `quick` preset end to end through the console entry point, with the real MuJoCo trial."""

from __future__ import annotations

import csv
import json

from lerobot_dsgrasp.cli import sweep as cli


def test_quick_preset_end_to_end_and_resume(tmp_path, capsys):
    out = tmp_path / "quick"
    args = ["--preset=quick", f"--output_dir={out}", "--workers=2", "--show_progress=false"]
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert "sweep done: 3/3 trials on disk (3 run now, 0 resumed)" in text

    with (out / "trials.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["method"] for r in rows] == ["strain", "fixed_low", "fixed_high"]
    assert all(r["k_n_per_m"] == "4000.0" for r in rows)
    table1 = (out / "table1.md").read_text()
    assert "| Method | F at term. | Grasp | Damage |" in table1
    for label in (
        "Proposed (ε = 1.4 %, budget law)",
        "Aggressive (fixed_high)",
        "Gentle (stop on contact)",
    ):
        assert label in table1
    assert "k = 4000" in (out / "table2.md").read_text()
    for png in ["grid_heatmap.png", *(p.name for p in out.glob("trace_*.png"))]:
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert len(list(out.glob("trace_*.png"))) == 2

    # The strain law at 1.4 % on a k = 4000 cube (k_min = 2000) stops well inside the bound;
    # the aggressive baseline grips harder than it.
    by_method = {r["method"]: r for r in rows}
    assert float(by_method["strain"]["strain_at_stop_pct"]) < 1.4
    assert float(by_method["fixed_high"]["grip_force_n"]) > float(
        by_method["strain"]["grip_force_n"]
    )

    before = (out / "trials.jsonl").read_text()
    assert cli.main(args) == 0
    assert "(0 run now, 3 resumed)" in capsys.readouterr().out
    assert (out / "trials.jsonl").read_text() == before

    # Determinism across processes: a serial rerun elsewhere gives the same numbers.
    serial = tmp_path / "serial"
    assert (
        cli.main(
            [
                "--preset=quick",
                f"--output_dir={serial}",
                "--workers=1",
                "--show_progress=false",
                "--n_traces=0",
            ]
        )
        == 0
    )

    def numbers(path):
        rows = [json.loads(line) for line in (path / "trials.jsonl").read_text().splitlines()]
        return sorted(
            (
                r["key"],
                json.dumps({k: v for k, v in r.items() if k not in ("trial_wall_s", "grid_index")}),
            )
            for r in rows
        )

    assert numbers(serial) == numbers(out)


def test_ctrl_c_mid_sweep_keeps_finished_trials_and_resume_skips_them(tmp_path, capsys):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "interrupted"
    args = [
        "--preset=quick",
        "--n_seeds=20",
        f"--output_dir={out}",
        "--workers=2",
        "--n_traces=0",
        "--show_progress=false",
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "lerobot_dsgrasp.cli.sweep", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job may start it with SIGINT ignored; this child must take it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    jsonl = out / "trials.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if jsonl.exists() and len(jsonl.read_text().splitlines()) >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, stdout
    assert "INTERRUPTED" in stdout and "rerun the same command to resume" in stdout
    done_lines = jsonl.read_text().splitlines()
    done = [json.loads(line) for line in done_lines]
    assert 3 <= len(done) < 60
    assert len({r["key"] for r in done}) == len(done)

    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert f"({60 - len(done)} run now, {len(done)} resumed)" in text
    final_lines = jsonl.read_text().splitlines()
    assert final_lines[: len(done)] == done_lines  # appended to, never rewritten
    assert len({json.loads(line)["key"] for line in final_lines}) == 60
