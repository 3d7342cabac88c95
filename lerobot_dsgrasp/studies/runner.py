"""The paper's simulation sweep (sections 4.1, 5.1, 6.3): many `run_trial` calls over a grid.

`run_sweep(SweepConfig)` expands the grid (`studies.config`), runs the trials missing from
its results folder in a process pool and appends each result to `trials.jsonl` the moment it
arrives (`studies.store`), so an interrupted sweep resumes where it stopped; then it writes
the reports the sweep asks for (`studies.report`).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lerobot_dsgrasp.sim.trial import TrialResult, run_trial
from lerobot_dsgrasp.sim.trial_config import TrialConfig

from . import report
from .config import SweepConfig, expand_trials, trace_indices
from .store import CONFIG_YAML, TRIALS_CSV, ResultStore, code_fingerprint, trial_key

TrialFn = Callable[[TrialConfig], TrialResult]


@dataclass
class SweepOutcome:
    out_dir: Path
    rows: list[dict[str, Any]]  # every trial of the grid that is on disk, in grid order
    n_total: int
    n_ran: int
    n_resumed: int
    failures: list[tuple[str, str]]  # (key, error) of trials that raised
    wall_s: float
    workers: int
    interrupted: bool = False
    report_files: list[Path] = field(default_factory=list)
    n_stale: int = 0  # resumed trials computed by other simulation/controller code
    notes: list[str] = field(default_factory=list)  # what a report prints (e.g. targets)


def _worker_init(model_path: str | None) -> None:
    # Ctrl-C goes to the whole process group; only the parent handles it, so a worker never
    # dies half-way through writing nothing useful.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from lerobot_dsgrasp.sim import trial as trial_module

    prepare = getattr(trial_module, "prepare_worker", None)
    if callable(prepare):
        prepare(model_path)  # compile the scene once per worker, before the first trial


def _run_one(trial_fn: TrialFn, key: str, tc: TrialConfig) -> tuple[str, dict, dict | None, float]:
    t0 = time.perf_counter()
    result = trial_fn(tc)
    dt = time.perf_counter() - t0
    return key, result.as_row(), result.trace, dt


def _row_for(
    key: str, index: int, row: dict[str, Any], dt: float, fingerprint: str
) -> dict[str, Any]:
    out = {"key": key, **row, "trial_wall_s": round(dt, 6), "code": fingerprint}
    out.pop("record_trace", None)
    out["grid_index"] = index
    return out


def resolve_workers(requested: int, n_jobs: int) -> int:
    n = requested if requested > 0 else (os.cpu_count() or 1)
    return max(1, min(n, n_jobs))


def run_sweep(
    cfg: SweepConfig,
    trial_fn: TrialFn = run_trial,
    write_reports: bool = True,
) -> SweepOutcome:
    """Run (or resume) a sweep and write its results folder. See the module docstring."""
    trials = expand_trials(cfg)
    keys = [trial_key(t) for t in trials]
    out_dir = cfg.resolved_output_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out_dir)
    if not cfg.resume:
        store.reset()
    _write_config(cfg, out_dir)

    done = store.load()
    traced = trace_indices(len(trials), cfg.n_traces)
    todo: list[tuple[int, str, TrialConfig]] = []
    for i, (key, tc) in enumerate(zip(keys, trials, strict=True)):
        want_trace = i in traced
        if key in done and not (want_trace and not store.trace_path(key).exists()):
            continue
        todo.append((i, key, dataclasses.replace(tc, record_trace=want_trace)))
    n_resumed = len(trials) - len(todo)
    fingerprint = code_fingerprint()
    todo_keys = {key for _, key, _ in todo}
    n_stale = sum(
        1 for k in keys if k in done and k not in todo_keys and done[k].get("code") != fingerprint
    )

    workers = resolve_workers(cfg.workers, len(todo)) if todo else 0
    failures: list[tuple[str, str]] = []
    n_new = 0
    t0 = time.perf_counter()
    interrupted = False
    # Workers start before tqdm starts its monitor thread.
    pool, futures = (
        _start_pool(trial_fn, todo, workers, cfg.trial.model_path) if workers > 1 else (None, {})
    )
    progress = _progress(cfg, total=len(trials), initial=n_resumed)

    def accept(index: int, key: str, row: dict, trace: dict | None, dt: float) -> None:
        nonlocal n_new
        full = _row_for(key, index, row, dt, fingerprint)
        if trace is not None:
            store.save_trace(key, trace)
        store.append(full)
        done[key] = full
        n_new += 1
        progress.update(1)

    try:
        if pool is None:
            for i, key, tc in todo:
                try:
                    result = _run_one(trial_fn, key, tc)
                except Exception as err:  # noqa: BLE001 - one broken trial must not end a sweep
                    failures.append((key, f"{type(err).__name__}: {err}"))
                    continue
                accept(i, *result)
        else:
            for fut in cf.as_completed(futures):
                i, key = futures[fut]
                try:
                    result = fut.result()
                except Exception as err:  # noqa: BLE001
                    failures.append((key, f"{type(err).__name__}: {err}"))
                    continue
                accept(i, *result)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        progress.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    wall = time.perf_counter() - t0

    rows = [done[k] for k in keys if k in done]
    outcome = SweepOutcome(
        out_dir=out_dir,
        rows=rows,
        n_total=len(trials),
        n_ran=n_new,
        n_resumed=n_resumed,
        failures=failures,
        wall_s=wall,
        workers=workers,
        interrupted=interrupted,
        n_stale=n_stale,
    )
    if interrupted:
        return outcome
    report.write_csv(rows, out_dir / TRIALS_CSV)
    if write_reports:
        outcome.report_files = report.write_reports(cfg, rows, out_dir, store.trace_dir)
        if "realistic" in cfg.reports and rows:
            from .report.realistic import target_lines
            from .report.writer import joined_rows

            outcome.notes = target_lines([*rows, *joined_rows(cfg)[0]])
    return outcome


def _start_pool(
    trial_fn: TrialFn,
    todo: list[tuple[int, str, TrialConfig]],
    workers: int,
    model_path: str | None,
) -> tuple[cf.ProcessPoolExecutor, dict[cf.Future, tuple[int, str]]]:
    # forkserver, not fork: a caller may already run threads (torch/OpenMP pools, a notebook's
    # kernel), and forking a threaded process can deadlock the child. Each worker imports the
    # trial module and compiles its scene once (prepare_worker), then keeps it for the sweep.
    ctx = mp.get_context("forkserver")
    # The server imports these once and forks every worker from itself (a no-op if it runs).
    ctx.set_forkserver_preload(["lerobot_dsgrasp.sim.trial", "lerobot_dsgrasp.studies.runner"])
    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(model_path,)
    )
    futures = {pool.submit(_run_one, trial_fn, key, tc): (i, key) for i, key, tc in todo}
    return pool, futures


class _NullProgress:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(cfg: SweepConfig, total: int, initial: int):
    if not cfg.show_progress:
        return _NullProgress()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=f"sweep {cfg.name}", unit="trial")


def _write_config(cfg: SweepConfig, out_dir: Path) -> None:
    import draccus

    with (out_dir / CONFIG_YAML).open("w") as f:
        draccus.dump(cfg, f)


def summary_lines(outcome: SweepOutcome) -> list[str]:
    """A few lines for the terminal: counts, speed, where things are, a per-method digest."""
    lines = []
    state = "INTERRUPTED" if outcome.interrupted else "done"
    rate = outcome.n_ran / outcome.wall_s if outcome.wall_s > 0 and outcome.n_ran else 0.0
    lines.append(
        f"sweep {state}: {len(outcome.rows)}/{outcome.n_total} trials on disk "
        f"({outcome.n_ran} run now, {outcome.n_resumed} resumed) in {outcome.wall_s:.1f} s"
        + (f", {rate:.2f} trials/s on {outcome.workers} worker(s)" if rate else "")
    )
    if outcome.failures:
        key, err = outcome.failures[0]
        lines.append(f"{len(outcome.failures)} trial(s) raised; first ({key}): {err}")
    if outcome.interrupted:
        lines.append("rerun the same command to resume; finished trials are not redone")
    if outcome.n_stale:
        lines.append(
            f"warning: {outcome.n_stale} resumed trial(s) were computed by other simulation or "
            "controller code than this one; rerun with --resume=false to recompute them"
        )
    lines.extend(report.digest_lines(outcome.rows))
    lines.extend(outcome.notes)
    lines.append(f"results: {outcome.out_dir}")
    for p in outcome.report_files:
        lines.append(f"  {p.relative_to(outcome.out_dir)}")
    return lines
