"""Cost of the realistic preset per simulated second, against the paper preset (issue 10 target:
at most 1.5x).

    .venv/bin/python benchmarks/bench_realistic.py                   # a sample, one process
    .venv/bin/python benchmarks/bench_realistic.py --n_seeds=60 --workers=2   # both presets
    .venv/bin/python benchmarks/bench_realistic.py --from_dirs \\
        outputs/sweep/paper outputs/sweep/realistic outputs/sweep/realistic_paper_law

The sample runs both presets' grids (their first n_seeds seeds) interleaved trial by trial in
each worker (seeds split between the workers), so load from other jobs falls on both alike;
--n_seeds=60 is the realistic preset in full (2700 trials) beside 2400 paper-preset trials.
--from_dirs reads finished sweeps instead: every trial row carries its wall time
(`trial_wall_s`, measured in the worker around run_trial) and its simulated time
(`sim_time_s`); the first folder is the reference (the paper preset), the others are pooled
(the realistic preset under its laws); sweeps run at different times see different load. The
realistic trial simulates more (the push, a faster lift, the shake) and its contact settings
differ (impratio 50, Newton at 1e-10); cost per simulated second compares the two at equal
simulated time. Nothing is
asserted: the figures depend on the machine and its load, printed beside them.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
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


def _interleaved(args: tuple[int, int, int]) -> dict[str, list[float]]:
    n_seeds, worker, workers = args
    grids = {}
    for preset in ("paper", "realistic"):
        cfg, _ = parse_args([f"--preset={preset}", f"--n_seeds={n_seeds}"])
        grids[preset] = [t for t in expand_trials(cfg) if t.seed % workers == worker]
    for trials in grids.values():  # compile both scenes before timing
        run_trial(dataclasses.replace(trials[0], hold_ticks=10, lift_ticks=2, top_hold_ticks=5))
    totals = {p: [0.0, 0.0, 0.0] for p in grids}
    for i in range(max(len(g) for g in grids.values())):
        for preset, trials in grids.items():
            if i < len(trials):
                t0 = time.perf_counter()
                r = run_trial(trials[i])
                totals[preset][0] += time.perf_counter() - t0
                totals[preset][1] += r.sim_time_s
                totals[preset][2] += 1
    return totals


def sample(n_seeds: int, workers: int) -> None:
    jobs = [(n_seeds, w, workers) for w in range(workers)]
    if workers == 1:
        parts = [_interleaved(jobs[0])]
    else:
        ctx = mp.get_context("forkserver")
        with ctx.Pool(workers) as pool:
            parts = pool.map(_interleaved, jobs)
    totals = {p: [sum(part[p][i] for part in parts) for i in range(3)] for p in parts[0]}
    for preset, (wall, sim, n) in totals.items():
        print(
            f"{preset}: {n:.0f} trials, {sim:.0f} s simulated in {wall:.1f} s of trial wall time: "
            f"{1e3 * wall / sim:.2f} ms per simulated second"
        )
    ratio = (totals["realistic"][0] / totals["realistic"][1]) / (
        totals["paper"][0] / totals["paper"][1]
    )
    print(f"realistic / paper cost per simulated second: {ratio:.2f}x (target <= 1.5x)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n_seeds", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--from_dirs", nargs="+", default=None)
    args = ap.parse_args()
    print(describe(), "| load", load())
    if args.from_dirs:
        if len(args.from_dirs) < 2:
            raise SystemExit("--from_dirs needs the paper folder and at least one more")
        from_dirs(args.from_dirs)
    else:
        sample(args.n_seeds, args.workers)


if __name__ == "__main__":
    main()
