"""Cost of the realistic preset per simulated second, against the paper preset (issue 10 target:
at most 1.5x).

    .venv/bin/python benchmarks/bench_realistic.py                   # a sample, one process
    .venv/bin/python benchmarks/bench_realistic.py --from_dirs \\
        outputs/sweep/paper outputs/sweep/realistic outputs/sweep/realistic_paper_law

The sample runs both presets' grids in the same process, one worker, interleaved seed by seed
so load from other jobs falls on both alike. --from_dirs reads finished sweeps instead: every
trial row carries its wall time (`trial_wall_s`, measured in the worker around run_trial) and
its simulated time (`sim_time_s`); the first folder is the reference (the paper preset), the
others are pooled (the realistic preset under its laws). The realistic trial simulates more
(the push, a faster lift, the shake) and its contact settings differ (impratio 50, Newton at
1e-10); cost per simulated second compares the two at equal simulated time. Nothing is
asserted: the figures depend on the machine and its load, printed beside them.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from machine import describe

from lerobot_dsgrasp.cli.sweep import parse_args
from lerobot_dsgrasp.sim.trial import run_trial
from lerobot_dsgrasp.studies.config import expand_trials
from lerobot_dsgrasp.studies.store import iter_rows


def load() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"


def from_dirs(dirs: list[str]) -> None:
    costs = []
    for group in (dirs[:1], dirs[1:]):
        wall = sim = 0.0
        n = 0
        for d in group:
            for r in iter_rows(Path(d)):
                if r.get("sim_time_s") is None:
                    raise SystemExit(f"{d}: rows without sim_time_s; rerun that sweep")
                wall += float(r["trial_wall_s"])
                sim += float(r["sim_time_s"])
                n += 1
        costs.append(wall / sim)
        print(
            f"{', '.join(group)}: {n} trials, {sim:.0f} s simulated in {wall:.0f} s of trial "
            f"wall time: {1e3 * wall / sim:.2f} ms per simulated second"
        )
    ratio = costs[1] / costs[0]
    print(f"realistic / paper cost per simulated second: {ratio:.2f}x (target <= 1.5x)")


def sample(n_seeds: int) -> None:
    grids = {}
    for preset in ("paper", "realistic"):
        cfg, _ = parse_args([f"--preset={preset}", f"--n_seeds={n_seeds}"])
        grids[preset] = expand_trials(cfg)
    totals = {p: [0.0, 0.0, 0] for p in grids}
    run_trial(dataclasses.replace(grids["paper"][0]))  # compile both scenes first
    run_trial(dataclasses.replace(grids["realistic"][0]))
    longest = max(len(g) for g in grids.values())
    for i in range(longest):
        for preset, trials in grids.items():
            if i < len(trials):
                t0 = time.perf_counter()
                r = run_trial(trials[i])
                totals[preset][0] += time.perf_counter() - t0
                totals[preset][1] += r.sim_time_s
                totals[preset][2] += 1
    for preset, (wall, sim, n) in totals.items():
        print(
            f"{preset}: {n} trials, {sim:.0f} s simulated in {wall:.1f} s: "
            f"{1e3 * wall / sim:.2f} ms per simulated second"
        )
    ratio = (totals["realistic"][0] / totals["realistic"][1]) / (
        totals["paper"][0] / totals["paper"][1]
    )
    print(f"realistic / paper cost per simulated second: {ratio:.2f}x (target <= 1.5x)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n_seeds", type=int, default=1)
    ap.add_argument("--from_dirs", nargs="+", default=None)
    args = ap.parse_args()
    print(describe(), "| load", load())
    if args.from_dirs:
        if len(args.from_dirs) < 2:
            raise SystemExit("--from_dirs needs the paper folder and at least one more")
        from_dirs(args.from_dirs)
    else:
        sample(args.n_seeds)


if __name__ == "__main__":
    main()
