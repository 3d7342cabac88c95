"""dsgrasp-certify end to end in a quick form, on the local pool: the floor's parts printed, one
line per study, results.json, summary.md and the corner's plot written, and no run above its
bound. The default counts and the Ray executor run in make test-slow (tests/test_sweep_ray.py)."""

from __future__ import annotations

import json

from lerobot_dsgrasp.cli import certify

QUICK = [
    "--study.corner_runs=40",
    "--study.broad_runs=20",
    "--study.paper_runs=10",
    "--study.fault_seeds=1",
    "--study.push_runs=20",
    "--study.hold_s=1",
    "--study.workers=2",
]


def test_quick_certify_end_to_end(tmp_path, capsys):
    out = tmp_path / "certificate"
    assert certify.main([*QUICK, f"--study.output_dir={out}"]) == 0
    text = capsys.readouterr().out
    # the admitted sensor model first, then the epsilon it ran at and the floor's parts
    assert text.startswith("admitted model: level drift")
    assert "ran at control.epsilon_pct = " in text and "\nat k_min = 2000 N/m, D = " in text
    results = json.loads((out / "results.json").read_text())
    studies = results["studies"]
    assert studies["corner"]["runs"] == 40 and studies["broad"]["runs"] == 20
    assert studies["push"]["runs"] == 20 and studies["corner, paper's law"]["runs"] == 10
    # the certificate's claim on each study of the budget law (the faults against their bound)
    for name in ("corner", "broad", "faults", "push"):
        assert studies[name]["exceed"] == 0 and studies[name]["worst_excess"] < 0, name
        assert f"{name}: {studies[name]['runs']} runs, 0 above the bound" in text
    assert studies["close_time_ratio"] > 0  # budget law over the paper's, same draws
    assert results["study"]["corner_runs"] == 40  # what ran is recorded beside the results
    assert "# Certificate check" in (out / "summary.md").read_text()
    assert (out / "corner.png").read_bytes()[:4] == b"\x89PNG"
    assert f"-> {out}" in text.splitlines()[-1]
