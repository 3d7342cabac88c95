"""Sweep throughput against raw MuJoCo physics, in one run (issue 3 and issue 13 targets).

    .venv/bin/python benchmarks/bench_sweep.py                 # paper preset, 4 seeds (160 trials)
    .venv/bin/python benchmarks/bench_sweep.py --n_seeds=50    # the full paper preset (2000)
    .venv/bin/python benchmarks/bench_sweep.py --workers=1 --n_seeds=1
    .venv/bin/python benchmarks/bench_sweep.py --n_seeds=50 --executor=ray     # on a 2-CPU head
    .venv/bin/python benchmarks/bench_sweep.py --n_seeds=50 --executor=both    # local, then ray
    .venv/bin/python benchmarks/bench_sweep.py --preset=robustness --design_trials=1000

`--executor=ray` without `--ray_address` starts a local head with `--workers` CPUs first
(studies.ray_cluster, the same as `dsgrasp-sweep --executor=ray`) and times the sweep alone on
it (connecting, its workers' start and scene compile included; the head's own start is
printed apart). `both` runs the local pool and then Ray on the same grid and prints Ray's
throughput per core over the local pool's (target >= 0.9x).

One sweep, as users run it (process pool, results written, progress off), with
`mujoco.mj_step` wrapped by a timer inside every worker, so the same run gives
- wall time, trials/s/core and the projection to the full 2000-trial paper preset
  (target < 3 min on 2 cores);
- the time spent inside mj_step alone for exactly the steps the sweep made, under the same
  load: "physics alone" on the sweep's cores is that time / workers (target: sweep wall time
  within 1.2x of it), split into the trial's own Python work around mj_step (controller,
  scene I/O, metrics) and the executor's overhead (workers' start, pool, pickling, JSONL:
  wall x workers / the sum of trial times, target <= 1.05x).
A design preset (robustness) also prints its full form's projected wall time on N cores:
the preset's own n_trials x the measured time per trial and core / N, plus the time the driver
takes to draw and check the full form's trials (measured once, with --measure_draw, or
--draw_s from an earlier run; `dsgrasp-sweep --preset=robustness --dry_run` is that draw).
The per-trial figure at 1000 trials still pays each worker's first latch models of the
settings it meets, so it is the upper end for the full form (docs/scaling.md).
The timer costs a Python call and two perf_counter calls per mj_step (about 0.3 us against
10-20 us): its cost is measured after the run and printed with the wall it would leave. Nothing
is asserted: numbers depend on the machine and on what else runs on it, so the load average is
printed too.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from machine import describe

from lerobot_dsgrasp.cli.sweep import parse_args
from lerobot_dsgrasp.sim import trial as trial_module
from lerobot_dsgrasp.studies.runner import run_sweep

PAPER_TRIALS = 2000


def load() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"


def _timed(real, acc: list):
    """`real` wrapped to add its time and steps to acc = [seconds, steps]. A plain function
    with its clock and accumulators bound as defaults: the sweep makes about 1 160 mj_step
    calls a trial, and a bound method with attribute updates cost about twice as much per
    call (which the wall carries and a user's sweep does not)."""

    def step(m, d, nstep=1, _real=real, _clock=time.perf_counter, _acc=acc):
        t0 = _clock()
        _real(m, d, nstep)
        _acc[0] += _clock() - t0
        _acc[1] += nstep

    return step


class _TimedStep:
    """Stand-in for mujoco.mj_step (`step`) that adds up the time spent inside the real one."""

    def __init__(self):
        self.acc = [0.0, 0]  # seconds inside mj_step, steps
        self.step = _timed(mujoco.mj_step, self.acc)

    @property
    def seconds(self) -> float:
        return self.acc[0]

    @property
    def calls(self) -> int:
        return self.acc[1]

    @staticmethod
    def overhead_s(n: int = 20000) -> float:
        """What one timed call costs beyond the call it times, from `n` calls of a C no-op
        with and without the timer (the wall carries it; a user's sweep does not)."""
        spent = []
        for fn in (_timed(slice, [0.0, 0]), slice):
            t0 = time.perf_counter()
            for _ in range(n):
                fn(None, None, 1)
            spent.append(time.perf_counter() - t0)
        return max(0.0, (spent[0] - spent[1]) / n)


# One per process: each sweep worker imports this module afresh (forkserver) and installs
# its own copy on its first trial.
TIMER = _TimedStep()


class _Timed:
    """A TrialResult whose row also carries the mj_step time and calls of its trial."""

    def __init__(self, result, seconds: float, calls: int):
        self.result, self.trace = result, result.trace
        self.seconds, self.calls = seconds, calls

    def as_row(self) -> dict:
        return {**self.result.as_row(), "physics_s": self.seconds, "physics_calls": self.calls}


def timed_trial(cfg):
    if mujoco.mj_step is not TIMER.step:
        # the scene calls mujoco.mj_step by attribute, so this sees all
        mujoco.mj_step = TIMER.step
    s0, c0 = TIMER.seconds, TIMER.calls
    result = trial_module.run_trial(cfg)
    return _Timed(result, TIMER.seconds - s0, TIMER.calls - c0)


def run(args, executor: str, address: str) -> tuple:
    with tempfile.TemporaryDirectory() as tmp:
        cfg, _ = parse_args(
            [
                f"--preset={args.preset}",
                f"--n_seeds={args.n_seeds}",
                f"--workers={args.workers}",
                f"--executor={executor}",
                f"--ray_address={address}",
                f"--output_dir={tmp}/out",
                "--resume=false",
                "--show_progress=false",
                "--n_traces=0",
                "--reports=[]",
                *([f"--design.n_trials={args.design_trials}"] if args.design_trials else []),
            ]
        )
        outcome = run_sweep(cfg, trial_fn=timed_trial, write_reports=False)
    if outcome.failures:
        print(f"warning: {len(outcome.failures)} trials raised: {outcome.failures[0][1]}")
    return outcome


def report(args, executor: str, outcome) -> float:
    rows = outcome.rows
    n, w, wall = len(rows), outcome.workers, outcome.wall_s
    per_trial = [r["trial_wall_s"] for r in rows]
    in_workers = sum(per_trial)
    print(
        f"1. sweep ({executor}): preset {args.preset}, {n} trials, {w} workers, wall {wall:.2f} s "
        f"(includes starting the workers and each compiling its scene once)"
    )
    print(
        f"   throughput {n / wall:.2f} trials/s = {n / wall / w:.2f} trials/s/core; "
        f"per trial median {statistics.median(per_trial) * 1e3:.0f} ms "
        f"(p90 {np.percentile(per_trial, 90) * 1e3:.0f} ms) inside the workers"
    )
    print(
        f"   projected full paper preset ({PAPER_TRIALS} trials) on {w} workers: "
        f"{PAPER_TRIALS / (n / wall):.0f} s (target < 180 s)"
    )
    print(
        f"   executor overhead: wall x workers / sum of trial times = "
        f"{wall * w / in_workers:.3f}x (target <= 1.05x)"
    )
    phys = sum(r["physics_s"] for r in rows)
    calls = sum(r["physics_calls"] for r in rows)
    alone = phys / w
    print(
        f"2. physics: {calls} mj_step calls ({calls / n:.0f} per trial, the scene's settling "
        f"included), {phys / calls * 1e6:.1f} us each, {phys:.2f} s in total"
    )
    print(
        f"   physics alone over {w} cores: {alone:.2f} s; "
        f"sweep wall / physics alone = {wall / alone:.3f}x (target <= 1.2x)"
    )
    print(
        f"   = trial Python around mj_step {in_workers / phys:.3f}x (time inside the "
        f"workers / its mj_step time) x executor overhead {wall * w / in_workers:.3f}x"
    )
    timer = TIMER.overhead_s() * calls / w  # measured here, in the driver, after the sweep
    print(
        f"   the mj_step timer's own cost, {timer / calls * w * 1e6:.2f} us a call: about "
        f"{timer:.2f} s of the wall; without it the wall / physics alone would be about "
        f"{(wall - timer) / alone:.3f}x"
    )
    print(f"   load average after: {load()}")
    return n / wall / w


def project_full_form(args, outcome) -> None:
    """A design preset: the full form (the preset's own n_trials) on N cores, from this run's
    time per trial and core, plus the driver's draw of the full form."""
    cfg, _ = parse_args([f"--preset={args.preset}"])
    if cfg.design is None:
        return
    full = cfg.design.n_trials
    per_trial_core = outcome.wall_s * outcome.workers / max(1, len(outcome.rows))
    draw_s = args.draw_s
    if args.measure_draw:
        from lerobot_dsgrasp.studies.config import expand_trials

        t0 = time.perf_counter()
        expand_trials(cfg)
        draw_s = time.perf_counter() - t0
    print(
        f"4. full form of {args.preset}: {full} trials; {per_trial_core * 1e3:.1f} ms per trial "
        f"and core here; the driver's draw {draw_s:.1f} s"
        + (" (measured now)" if args.measure_draw else " (--draw_s)")
    )
    for n in sorted({outcome.workers, 1, 8, 32, 128}):
        wall = draw_s + full * per_trial_core / n
        print(f"   on {n:>3} cores: {wall:8.0f} s = {wall / 3600:5.2f} h")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--n_seeds", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--executor", choices=("local", "ray", "both"), default="local")
    ap.add_argument("--ray_address", default="", help="a running cluster; '' starts a head")
    ap.add_argument(
        "--design_trials", type=int, default=0, help="a design preset's n_trials (robustness)"
    )
    ap.add_argument(
        "--measure_draw", action="store_true", help="time drawing the full form (a design)"
    )
    ap.add_argument("--draw_s", type=float, default=0.0, help="the full form's draw, seconds")
    args = ap.parse_args()

    print(f"machine: {describe()}, mujoco {mujoco.__version__}, numpy {np.__version__}")
    print(f"load average before: {load()}")
    per_core = {}
    if args.executor in ("local", "both"):
        outcome = run(args, "local", "")
        per_core["local"] = report(args, "local", outcome)
        project_full_form(args, outcome)
    if args.executor in ("ray", "both"):
        from lerobot_dsgrasp.studies.ray_cluster import start_local_cluster

        cluster, address = None, args.ray_address
        if not address:
            t0 = time.perf_counter()
            cluster = start_local_cluster(args.workers)
            address = cluster.address
            print(
                f"ray: a local head with {args.workers} CPUs started in "
                f"{time.perf_counter() - t0:.1f} s at {address} (not in the sweep's wall)"
            )
        try:
            per_core["ray"] = report(args, "ray", run(args, "ray", address))
        finally:
            if cluster is not None:
                cluster.stop()
    if len(per_core) == 2:
        print(
            f"3. ray / local throughput per core = {per_core['ray'] / per_core['local']:.3f}x "
            "(target >= 0.9x)"
        )


if __name__ == "__main__":
    main()
