"""The paper's simulation sweep (sections 4.1, 5.1, 6.3): many `run_trial` calls over a grid.

`run_sweep(SweepConfig)` expands the grid (`studies.config`), runs the trials missing from
its results folder on the executor the sweep names (`studies.executor`: a local process pool,
or a Ray cluster) in chunks of a few trials, and appends each result to `trials.jsonl` the
moment it arrives back at this process, the only writer (`studies.store`), so an interrupted
sweep resumes where it stopped; then it writes the reports the sweep asks for
(`studies.report`).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lerobot_dsgrasp.sim.trial import TrialResult, run_trial
from lerobot_dsgrasp.sim.trial_config import TrialConfig

from . import report
from .config import SweepConfig, expand_trials, trace_indices
from .executor import Done, Executor, chunk_size, chunked, make_executor, run_chunk
from .report.files import replacing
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
    # what the executor has to say (retries), then what a report prints (e.g. targets)
    notes: list[str] = field(default_factory=list)
    design: bool = False  # trials drawn by a design: a per-stratum digest, not per cell


def _prepare_worker(model_path: str | None) -> None:
    from lerobot_dsgrasp.sim import trial as trial_module

    prepare = getattr(trial_module, "prepare_worker", None)
    if callable(prepare):
        prepare(model_path)  # compile the scene once per worker, before the first trial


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


def sweep_executor(cfg: SweepConfig, n_todo: int) -> Executor:
    """The executor the sweep asked for, sized for the trials it has left to run."""
    setup = (_prepare_worker, (cfg.trial.model_path,))
    if cfg.executor == "local":
        return make_executor(
            "local",
            resolve_workers(cfg.workers, n_todo),
            setup=setup,
            # the pool's server imports these once and forks every worker from itself
            preload=["lerobot_dsgrasp.sim.trial", "lerobot_dsgrasp.studies.runner"],
        )
    return make_executor(
        cfg.executor,
        cfg.workers,
        ray_address=cfg.ray_address,
        setup=setup,
        state_dir=str(cfg.resolved_output_dir()),
    )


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

    store.drop_torn_tail()  # a kill's half line: cut off, so the file is whole rows again
    done = store.load()
    traced = trace_indices(len(trials), cfg.n_traces)
    todo: list[tuple[int, str, TrialConfig]] = []
    for i, (key, tc) in enumerate(zip(keys, trials, strict=True)):
        want_trace = i in traced
        if key in done and not (want_trace and not store.trace_path(key).exists()):
            continue
        if want_trace != tc.record_trace:  # (a replace checks the whole config again)
            tc = dataclasses.replace(tc, record_trace=want_trace)
        todo.append((i, key, tc))
    n_resumed = len(trials) - len(todo)
    fingerprint = code_fingerprint()
    todo_keys = {key for _, key, _ in todo}
    n_stale = sum(
        1 for k in keys if k in done and k not in todo_keys and done[k].get("code") != fingerprint
    )

    failures: list[tuple[str, str]] = []
    notes: list[str] = []
    n_new = workers = 0
    t0 = time.perf_counter()
    interrupted = False
    executor = sweep_executor(cfg, len(todo)) if todo else None
    progress = None

    def accept(d: Done) -> None:
        nonlocal n_new
        if d.error is not None:
            failures.append((d.key, d.error))
            return
        full = _row_for(d.key, d.index, d.row, d.seconds, fingerprint)
        if d.trace is not None:
            store.save_trace(d.key, d.trace)
        store.append(full)
        done[d.key] = full
        n_new += 1
        progress.update(1)

    try:
        if executor is None:
            progress = _progress(cfg, total=len(trials), initial=n_resumed)
        else:
            with executor:  # workers start before tqdm starts its monitor thread
                workers = executor.workers
                progress = _progress(cfg, total=len(trials), initial=n_resumed)
                size = chunk_size(len(todo), workers, cfg.chunk_trials, executor.max_chunk)
                calls = [(trial_fn, c) for c in chunked(todo, size)]
                with store.appending():
                    for _, chunk in executor.imap_unordered(run_chunk, calls):
                        for d in chunk:
                            accept(d)
                notes = executor.notes()
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if progress is not None:
            progress.close()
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
        notes=notes,
        design=cfg.design is not None,
    )
    if interrupted:
        return outcome
    try:
        report.write_csv(rows, out_dir / TRIALS_CSV)
        if write_reports:
            outcome.report_files = report.write_reports(cfg, rows, out_dir, store.trace_dir)
            if "realistic" in cfg.reports and rows:
                from .report.realistic import target_lines
                from .report.writer import joined_rows

                outcome.notes.extend(target_lines([*rows, *joined_rows(cfg)[0]]))
    except KeyboardInterrupt:  # the trials are on disk; a rerun runs none and writes these
        outcome.interrupted = True
        outcome.notes.append("interrupted while writing the reports; no trial was lost")
    return outcome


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

    with replacing(out_dir / CONFIG_YAML) as tmp, tmp.open("w") as f:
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
    if outcome.design:
        from .report.robustness import digest_lines

        lines.extend(digest_lines(outcome.rows))
    else:
        lines.extend(report.digest_lines(outcome.rows))
    lines.extend(outcome.notes)
    lines.append(f"results: {outcome.out_dir}")
    for p in outcome.report_files:
        lines.append(f"  {p.relative_to(outcome.out_dir)}")
    return lines
