"""The paper's simulation sweep (sections 4.1, 5.1, 6.3): many `run_trial` calls over a grid.

A sweep is a `SweepConfig` (draccus dataclass; presets in `configs/sweep/*.yaml`). It expands
into one `TrialConfig` per grid point, checks every one of them before the first trial runs,
runs the missing ones in a process pool and appends each result to `trials.jsonl` the moment
it arrives, so an interrupted sweep resumes where it stopped. Trials are identified by a hash
of their full `TrialConfig` (minus `record_trace`, which does not change the numbers), so a
resumed sweep redoes nothing and a changed grid only runs the new points.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import hashlib
import itertools
import json
import math
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_dsgrasp.control import EPSILON_MAX
from lerobot_dsgrasp.sim.trial import TrialResult, run_trial
from lerobot_dsgrasp.sim.trial_config import METHODS, TrialConfig

REPORTS = ("table1", "table2", "heatmap", "floor", "bound", "traces", "comparison")
TRIALS_JSONL = "trials.jsonl"
TRIALS_CSV = "trials.csv"
TRACE_DIR = "traces"
CONFIG_YAML = "sweep_config.yaml"
EPSILON_MAX_PCT = 100.0 * EPSILON_MAX  # the control core refuses larger bounds

TrialFn = Callable[[TrialConfig], TrialResult]


@dataclass
class SweepConfig:
    """A grid of trials and what to report about it.

    The grid is the product methods x epsilon_pct x k_n_per_m x v_close_mm_s x v_persist_mm_s
    x seeds, except that the fixed-force baselines ignore epsilon and the slow-persistence
    refinement (paper 3.7), so they run once per (k, v_close, seed) with `trial.epsilon_pct`.
    Every other trial field (effort preset, lift, model path, cube mass, ...) comes from `trial`.
    """

    name: str = "quick"
    # Results folder; None = outputs/sweep/<name> under the current directory.
    output_dir: str | None = None
    methods: list[str] = field(default_factory=lambda: ["strain", "fixed_low", "fixed_high"])
    epsilon_pct: list[float] = field(default_factory=lambda: [0.7, 1.5])
    k_n_per_m: list[float] = field(default_factory=lambda: [4000.0])
    v_close_mm_s: list[float] = field(default_factory=lambda: [5.0])
    # null in the list = refinement off for that series.
    v_persist_mm_s: list[float | None] = field(default_factory=lambda: [None])
    n_seeds: int = 2
    seed_start: int = 0
    # 0 = one worker per core; 1 = run in this process (no pool).
    workers: int = 0
    # False: ignore trials already on disk and start the folder afresh.
    resume: bool = True
    # Number of trials (spread evenly over the grid) whose per-tick trace is saved and plotted.
    n_traces: int = 0
    reports: list[str] = field(default_factory=lambda: ["table1", "table2", "heatmap"])
    # Stiffness of the paper's Table 1 headline rows.
    headline_k_n_per_m: float = 4000.0
    show_progress: bool = True
    trial: TrialConfig = field(default_factory=TrialConfig)

    def resolved_output_dir(self) -> Path:
        return Path(self.output_dir) if self.output_dir else Path("outputs") / "sweep" / self.name


def _bad(field_name: str, value: Any, accepted: str) -> ValueError:
    return ValueError(f"SweepConfig.{field_name}={value!r} is invalid; accepted: {accepted}")


def _finite_positive(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and x > 0


def _check_list(name: str, values: Any, ok: Callable[[Any], bool], accepted: str) -> None:
    if not isinstance(values, list | tuple) or len(values) == 0:
        raise _bad(name, values, f"a non-empty list of {accepted}")
    for v in values:
        if not ok(v):
            raise _bad(name, values, f"a non-empty list of {accepted} (bad item {v!r})")
    if len(set(values)) != len(values):
        raise _bad(name, values, f"a list of distinct {accepted} (duplicates would run twice)")


def validate_sweep(cfg: SweepConfig) -> None:
    """Check the sweep's own fields; raises ValueError naming field, value and what is accepted."""
    if not isinstance(cfg.name, str) or not cfg.name or "/" in cfg.name:
        raise _bad("name", cfg.name, "a non-empty name without '/'")
    _check_list("methods", cfg.methods, lambda m: m in METHODS, " | ".join(METHODS))
    if "strain" in cfg.methods:
        _check_list(
            "epsilon_pct",
            cfg.epsilon_pct,
            lambda e: _finite_positive(e) and e <= EPSILON_MAX_PCT,
            f"strain bounds in (0, {EPSILON_MAX_PCT:g}] %",
        )
    _check_list("k_n_per_m", cfg.k_n_per_m, _finite_positive, "finite stiffnesses > 0 N/m")
    _check_list("v_close_mm_s", cfg.v_close_mm_s, _finite_positive, "finite speeds > 0 mm/s")
    _check_list(
        "v_persist_mm_s",
        cfg.v_persist_mm_s,
        lambda v: v is None or _finite_positive(v),
        "null (refinement off) or finite speeds > 0 mm/s",
    )
    for name, low in (("n_seeds", 1), ("seed_start", 0), ("workers", 0), ("n_traces", 0)):
        value = getattr(cfg, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise _bad(name, value, f"an integer >= {low}")
    if not isinstance(cfg.reports, list | tuple) or any(r not in REPORTS for r in cfg.reports):
        raise _bad("reports", cfg.reports, "a list drawn from " + " | ".join(REPORTS))
    if not _finite_positive(cfg.headline_k_n_per_m):
        raise _bad("headline_k_n_per_m", cfg.headline_k_n_per_m, "a finite stiffness > 0 N/m")
    if not isinstance(cfg.trial, TrialConfig):
        raise _bad("trial", cfg.trial, "a TrialConfig")
    _check_output_dir(cfg.resolved_output_dir())


def _check_output_dir(path: Path) -> None:
    if path.exists() and not path.is_dir():
        raise _bad("output_dir", str(path), "a directory path (this is an existing file)")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise _bad("output_dir", str(path), f"a path under a directory ({probe} is a file)")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise _bad("output_dir", str(path), f"a writable location ({probe} is not writable)")


def expand_trials(cfg: SweepConfig) -> list[TrialConfig]:
    """Every trial of the grid, in a stable order (method, eps, k, v_close, v_persist, seed).

    Building each TrialConfig runs its own validation, so a bad value anywhere in the grid
    fails here, before any trial starts, with the grid field that produced it.
    """
    validate_sweep(cfg)
    seeds = range(cfg.seed_start, cfg.seed_start + cfg.n_seeds)
    trials: list[TrialConfig] = []
    for method in cfg.methods:
        if method == "strain":
            eps_values: Sequence[float] = cfg.epsilon_pct
            persist_values: Sequence[float | None] = cfg.v_persist_mm_s
        else:
            eps_values, persist_values = [cfg.trial.epsilon_pct], [None]
        for eps, k, v, vp, seed in itertools.product(
            eps_values, cfg.k_n_per_m, cfg.v_close_mm_s, persist_values, seeds
        ):
            overrides = dict(
                method=method,
                epsilon_pct=float(eps),
                k_n_per_m=float(k),
                v_close_mm_s=float(v),
                v_persist_mm_s=None if vp is None else float(vp),
                seed=int(seed),
                record_trace=False,
            )
            try:
                trials.append(dataclasses.replace(cfg.trial, **overrides))
            except ValueError as err:
                point = ", ".join(f"{k_}={v_!r}" for k_, v_ in overrides.items())
                raise ValueError(f"sweep '{cfg.name}' grid point ({point}): {err}") from err
    return trials


def trial_key(tc: TrialConfig) -> str:
    """A stable id of a trial's configuration (record_trace excluded: it changes no number)."""
    d = dataclasses.asdict(tc)
    d.pop("record_trace", None)
    blob = json.dumps(d, sort_keys=True, default=repr)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def trace_indices(n_trials: int, n_traces: int) -> set[int]:
    """Grid positions whose traces are recorded: spread evenly so several methods show up."""
    if n_traces <= 0 or n_trials == 0:
        return set()
    return {int(i) for i in np.linspace(0, n_trials - 1, min(n_traces, n_trials)).round()}


class ResultStore:
    """Append-only JSONL of finished trials; tolerant of a torn last line from a hard kill."""

    def __init__(self, out_dir: Path):
        self.out_dir = out_dir
        self.path = out_dir / TRIALS_JSONL
        self.trace_dir = out_dir / TRACE_DIR
        self._torn_tail = False

    def load(self) -> dict[str, dict[str, Any]]:
        rows: dict[str, dict[str, Any]] = {}
        if not self.path.exists():
            return rows
        text = self.path.read_text()
        # a kill mid-write leaves no final newline; the next append must not extend that line
        self._torn_tail = bool(text) and not text.endswith("\n")
        for line in text.splitlines():
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a kill; that trial simply runs again
            rows[row["key"]] = row
        return rows

    def append(self, row: dict[str, Any]) -> None:
        # One line per trial, handed to the OS at once: a killed or interrupted sweep keeps
        # every finished trial. No fsync: it guards only against power loss and costs ~4 ms a
        # trial here, which a 2000-trial sweep would feel.
        lead = "\n" if self._torn_tail else ""
        with self.path.open("a") as f:
            f.write(lead + json.dumps(row) + "\n")
        self._torn_tail = False

    def trace_path(self, key: str) -> Path:
        return self.trace_dir / f"{key}.npz"

    def save_trace(self, key: str, trace: dict[str, np.ndarray]) -> None:
        self.trace_dir.mkdir(parents=True, exist_ok=True)
        tmp = self.trace_dir / f"{key}.tmp.npz"
        np.savez_compressed(tmp, **{k: np.asarray(v) for k, v in trace.items()})
        tmp.replace(self.trace_path(key))

    def reset(self) -> None:
        self.path.unlink(missing_ok=True)
        if self.trace_dir.exists():
            for p in self.trace_dir.glob("*.npz"):
                p.unlink()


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


# The sweep's own modules do not change a trial's numbers, so editing them keeps results fresh;
# nor does the analytic plant (no trial runs it).
_NOT_PHYSICS = {"sweep.py", "report.py", "paper_reference.py", "plant.py"}


def code_fingerprint() -> str:
    """Hash of the simulation and control source that decides a trial's numbers.

    Stored with every trial; a resumed sweep counts the trials on disk that another version
    of that code computed, so an upgrade never mixes results silently.
    """
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha1()
    for sub in ("sim", "control"):
        for path in sorted((root / sub).glob("*.py")):
            if sub == "sim" and path.name in _NOT_PHYSICS:
                continue
            h.update(path.name.encode())
            h.update(path.read_bytes())  # sim/trajectory.py among them: the lift's timing
    return h.hexdigest()[:12]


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
    from lerobot_dsgrasp.sim import report

    report.write_csv(rows, out_dir / TRIALS_CSV)
    if write_reports:
        outcome.report_files = report.write_reports(cfg, rows, out_dir, store.trace_dir)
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
    ctx.set_forkserver_preload(["lerobot_dsgrasp.sim.trial", "lerobot_dsgrasp.sim.sweep"])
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
    from lerobot_dsgrasp.sim import report

    lines.extend(report.digest_lines(outcome.rows))
    lines.append(f"results: {outcome.out_dir}")
    for p in outcome.report_files:
        lines.append(f"  {p.relative_to(outcome.out_dir)}")
    return lines


def iter_rows(path: Path) -> Iterable[dict[str, Any]]:
    """Rows of a results folder's JSONL (for notebooks and the benchmark)."""
    return ResultStore(path).load().values()
