"""Sweep throughput against raw MuJoCo physics, in one run (issue 3 targets).

    .venv/bin/python benchmarks/bench_sweep.py                 # paper preset, 4 seeds (160 trials)
    .venv/bin/python benchmarks/bench_sweep.py --n_seeds=50    # the full paper preset (2000)
    .venv/bin/python benchmarks/bench_sweep.py --workers=1 --n_seeds=1

Prints the machine, the sweep's wall time, trials/s/core, the projection to the full 2000-trial
paper preset, and the ratio of the sweep's wall time to raw `mj_step` time of the same number
of physics steps spread over the same number of cores (target: <= 1.5x; the full preset in
under 3 min on 2 cores). Nothing is asserted: numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from lerobot_dsgrasp.cli.sweep import parse_args
from lerobot_dsgrasp.sim import trial as trial_module
from lerobot_dsgrasp.sim.sweep import expand_trials, run_sweep

PAPER_TRIALS = 2000


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{os.cpu_count()} cores (nproc), {cpu}, Python {platform.python_version()}, "
            f"mujoco {mujoco.__version__}, numpy {np.__version__}")


def physics_steps(row: dict) -> tuple[int, bool]:
    """mj_step calls of one trial: the trial's own count, else the protocol's tick count."""
    if row.get("n_physics_steps") is not None:
        return int(row["n_physics_steps"]), True
    substeps = int(getattr(trial_module, "SUBSTEPS", 10))
    warm = int(getattr(trial_module, "WARMUP_TICKS", 10))
    closing = row.get("closing_time_s")
    closing_ticks = int(round(closing * 50)) if closing == closing and closing else 0
    ticks = warm + closing_ticks + row["hold_ticks"] + row["lift_ticks"] + row["top_hold_ticks"]
    return ticks * substeps, False


def scene_for_timing(cfg) -> tuple[mujoco.MjModel, mujoco.MjData, str]:
    """The trial's own scene (arm, pads, cube) if the trial module can build it alone."""
    for name in ("build_scene", "build_model"):
        fn = getattr(trial_module, name, None)
        if callable(fn):
            built = fn(cfg)
            model = getattr(built, "model", None) or (built[0] if isinstance(built, tuple)
                                                      else built)
            data = getattr(built, "data", None) or (built[1] if isinstance(built, tuple)
                                                    else mujoco.MjData(model))
            return model, data, f"trial.{name}(cfg)"
    raise RuntimeError("lerobot_dsgrasp.sim.trial exposes no build_scene/build_model")


def time_mj_step(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> float:
    """Seconds per mj_step, best of 3 runs of n steps from the scene's start state."""
    best = float("inf")
    start = mujoco.MjData(model)
    mujoco.mj_copyData(start, model, data)
    for _ in range(3):
        mujoco.mj_copyData(data, model, start)
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(model, data)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--n_seeds", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--step_samples", type=int, default=5000)
    args = ap.parse_args()

    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as tmp:
        cfg, _ = parse_args([f"--preset={args.preset}", f"--n_seeds={args.n_seeds}",
                             f"--workers={args.workers}", f"--output_dir={tmp}/out",
                             "--resume=false", "--show_progress=false", "--n_traces=0",
                             "--reports=[]"])
        trials = expand_trials(cfg)
        outcome = run_sweep(cfg, write_reports=False)
    if outcome.failures:
        print(f"warning: {len(outcome.failures)} trials raised: {outcome.failures[0][1]}")
    rows = outcome.rows
    n, w, wall = len(rows), outcome.workers, outcome.wall_s
    steps = [physics_steps(r) for r in rows]
    total_steps = sum(s for s, _ in steps)
    counted = all(c for _, c in steps)
    per_trial = [r["trial_wall_s"] for r in rows]

    model, data, source = scene_for_timing(trials[len(trials) // 2])
    t_step = time_mj_step(model, data, args.step_samples)
    physics_alone = total_steps * t_step / w
    in_trial_physics = [r.get("physics_time_s") for r in rows]

    print(f"sweep: preset {args.preset}, {n} of {len(trials)} trials, {w} workers, "
          f"wall {wall:.2f} s")
    print(f"  throughput {n / wall:.2f} trials/s = {n / wall / w:.2f} trials/s/core; "
          f"per trial median {statistics.median(per_trial) * 1e3:.0f} ms "
          f"(p90 {np.percentile(per_trial, 90) * 1e3:.0f} ms) inside the worker")
    print(f"  projected full paper preset ({PAPER_TRIALS} trials) on {w} workers: "
          f"{PAPER_TRIALS / (n / wall):.0f} s (target < 180 s)")
    print(f"physics: {total_steps} mj_step calls "
          f"({'counted by the trial' if counted else 'estimated from the protocol ticks'}), "
          f"{total_steps / n:.0f} per trial; raw mj_step {t_step * 1e6:.1f} us on {source}")
    print(f"  physics alone over {w} cores: {physics_alone:.2f} s; "
          f"sweep / physics = {wall / physics_alone:.2f}x (target <= 1.5x)")
    if all(v is not None for v in in_trial_physics):
        inside = sum(in_trial_physics)
        print(f"  mj_step time measured inside the trials: {inside:.2f} s CPU, "
              f"sweep wall x workers / that = {wall * w / inside:.2f}x")


if __name__ == "__main__":
    main()
