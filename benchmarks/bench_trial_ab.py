"""The trial's own Python around mj_step, in one process, for two checkouts in turn (issue 22).

    .venv/bin/python benchmarks/bench_trial_ab.py --a=/tmp/before --b=. --repeats=6

Each run is a fresh process with the checkout first on its PYTHONPATH (no checkout: this
venv's own install) that runs the paper preset's first `--n_seeds` seeds (40 trials a seed)
through `bench_sweep.timed_trial`, the same mj_step timer the sweep benchmark uses, after one
trial to compile the scene. It prints the trial factor (time in run_trial / its mj_step time)
and the Python per trial; the runs alternate A B A B ..., so a load that comes and goes falls
on both, and the medians end it. No pool, no JSONL: only the trial loop and its timer. Nothing
is asserted: the figures depend on the machine and its load, printed with them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def child(n_seeds: int) -> None:
    sys.path.insert(0, str(HERE))
    import bench_sweep

    from lerobot_dsgrasp.cli.sweep import parse_args
    from lerobot_dsgrasp.sim import trial
    from lerobot_dsgrasp.studies.config import expand_trials

    cfg, _ = parse_args(["--preset=paper", f"--n_seeds={n_seeds}", "--output_dir=/tmp/unused"])
    trials = expand_trials(cfg)
    trial.prepare_worker()
    bench_sweep.timed_trial(trials[0])
    total = physics = 0.0
    for tc in trials:
        t0 = time.perf_counter()
        timed = bench_sweep.timed_trial(tc)
        total += time.perf_counter() - t0
        physics += timed.seconds
    print(f"{len(trials)} {total} {physics} {trial.__file__}")


def once(python: str, checkout: str, n_seeds: int) -> tuple[float, float, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if checkout:
        env["PYTHONPATH"] = str(Path(checkout).resolve())
    cmd = [python, __file__, "--child", f"--n_seeds={n_seeds}"]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
    n, total, physics, where = out.stdout.split()
    return float(total) / float(physics), (float(total) - float(physics)) / int(n), where


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", default="", help="the before's checkout ('' = the venv's install)")
    ap.add_argument("--b", default="", help="the after's checkout")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--repeats", type=int, default=6)
    ap.add_argument("--n_seeds", type=int, default=5)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.n_seeds)
        return
    if args.repeats < 1:
        raise SystemExit(f"--repeats={args.repeats} is invalid: expected 1 or more")
    sys.path.insert(0, str(HERE))
    from machine import describe

    print(f"machine: {describe()}")
    runs: dict[str, list[tuple[float, float]]] = {"A": [], "B": []}
    for i in range(args.repeats):
        for name, checkout in (("A", args.a), ("B", args.b)):
            load = Path("/proc/loadavg").read_text().split()[0]
            factor, python_s, where = once(args.python, checkout, args.n_seeds)
            runs[name].append((factor, python_s))
            print(
                f"run {i + 1} {name}: trial factor {factor:.3f}x, Python {python_s * 1e3:.2f} ms "
                f"a trial (load {load}; {Path(where).parent.parent.parent})"
            )
    for name, rs in runs.items():
        print(
            f"median {name}: trial factor {statistics.median(r[0] for r in rs):.3f}x, Python "
            f"{statistics.median(r[1] for r in rs) * 1e3:.2f} ms a trial"
        )
    lower = sum(b[0] < a[0] for a, b in zip(runs["A"], runs["B"], strict=True))
    print(f"B's trial factor below A's in {lower} of {args.repeats} pairs")


if __name__ == "__main__":
    main()
