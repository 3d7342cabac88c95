"""A sweep's grid and what to report about it (`SweepConfig`, presets in
`configs/sweep/*.yaml`), its checks, and its expansion into one `TrialConfig` per grid point.

Every trial of the grid is built (and so checked) before the first one runs, so a bad value
anywhere fails at once with the grid field that produced it. Nothing here runs a trial or
writes a report: `studies.runner` does.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_dsgrasp.control import EPSILON_MAX, HOLD_LAWS
from lerobot_dsgrasp.control.validation import check_finite, check_types, leading_field, rooted
from lerobot_dsgrasp.sim.trial_config import MAX_K, METHODS, TrialConfig

from .design import DesignConfig, draw_trials, validate_design
from .executor import check_executor

REPORTS = (
    "table1", "table2", "heatmap", "floor", "bound", "traces", "comparison", "realistic",
    "robustness"
)  # fmt: skip
EPSILON_MAX_PCT = 100.0 * EPSILON_MAX  # the control core refuses larger bounds
# expand_trials holds one TrialConfig per trial in memory, and a trial is about a second of
# one core: a million is days of compute already.
MAX_TRIALS = 1_000_000
MAX_V_CLOSE = 50.0  # mm/s, TrialConfig's bound
MAX_SEEDS = 100_000
MAX_WORKERS = 1024
# The grid axes expand_trials sets on each trial, by the sweep field that lists them.
GRID_FIELDS = {
    "method": "methods",
    "hold_law": "hold_law",
    "epsilon_pct": "epsilon_pct",
    "k_n_per_m": "k_n_per_m",
    "v_close_mm_s": "v_close_mm_s",
    "v_persist_mm_s": "v_persist_mm_s",
    "seed": "seed_start",
}


@dataclass
class SweepConfig:
    """A grid of trials and what to report about it.

    The grid is the product methods x hold_law x epsilon_pct x k_n_per_m x v_close_mm_s x
    v_persist_mm_s x seeds, except that the fixed-force baselines ignore the hold law, epsilon
    and the slow window (paper 3.7), so they run once per (k, v_close, seed) with
    `trial.epsilon_pct`.
    Every other trial field (effort preset, lift, model path, cube mass, ...) comes from `trial`.
    """

    name: str = "quick"
    # Results folder; None = outputs/sweep/<name> under the current directory.
    output_dir: str | None = None
    methods: list[str] = field(default_factory=lambda: ["strain", "fixed_low", "fixed_high"])
    epsilon_pct: list[float] = field(default_factory=lambda: [0.7, 1.5])
    k_n_per_m: list[float] = field(default_factory=lambda: [4000.0])
    # The strain law's hold laws: "budget" (certified, the default) and/or the paper's "paper".
    hold_law: list[str] = field(default_factory=lambda: ["budget"])
    v_close_mm_s: list[float] = field(default_factory=lambda: [4.0])
    # The slow window's speed; null in the list = v_close to the latch for that series.
    v_persist_mm_s: list[float | None] = field(default_factory=lambda: [0.2])
    n_seeds: int = 2
    seed_start: int = 0
    # 0 = one worker per core (local) or every CPU of the cluster (ray); 1 = local: run in this
    # process (no pool).
    workers: int = 0
    # Where the trials run: "local" (a process pool here) or "ray" (a Ray cluster: pip install
    # -e '.[cluster]'); ray_address: "" starts a local cluster on demand (torn down after),
    # "auto" or host:port joins a running one. Neither changes a trial's numbers.
    executor: str = "local"
    ray_address: str = ""
    # Trials per task handed to a worker; 0 = a few, chosen from the trials and workers.
    chunk_trials: int = 0
    # False: ignore trials already on disk and start the folder afresh.
    resume: bool = True
    # Number of trials (spread evenly over the grid) whose per-tick trace is saved and plotted.
    n_traces: int = 0
    reports: list[str] = field(default_factory=lambda: ["table1", "table2", "heatmap"])
    # Stiffness of the paper's Table 1 headline rows.
    headline_k_n_per_m: float = 4000.0
    show_progress: bool = True
    # Other results folders whose trials join this sweep's "realistic" report (the same
    # trials under another law, e.g. outputs/sweep/realistic_paper_law); missing ones are
    # skipped with a note in the report.
    join_dirs: list[str] = field(default_factory=list)
    trial: TrialConfig = field(default_factory=TrialConfig)
    # Trials drawn from continuous ranges instead of the grid above (studies.design; the
    # robustness preset): the grid's lists are then not used, methods must be [strain].
    design: DesignConfig | None = None

    def __post_init__(self) -> None:
        check_types(self, SweepConfig)
        validate_sweep(self, check_output_dir=False)
        check_finite(self, SweepConfig)

    def resolved_output_dir(self) -> Path:
        return Path(self.output_dir) if self.output_dir else Path("outputs") / "sweep" / self.name

    def n_trials(self) -> int:
        """The size of the grid, or of the design (expand_trials' length)."""
        if self.design is not None:
            return self.design.n_trials
        seeds = self.n_seeds
        n = 0
        for method in self.methods:
            if method == "strain":
                n += len(self.hold_law) * len(self.epsilon_pct) * len(self.v_persist_mm_s)
            else:
                n += 1
        return n * len(self.k_n_per_m) * len(self.v_close_mm_s) * seeds


def _bad(field_name: str, value: Any, accepted: str) -> ValueError:
    return ValueError(f"{field_name}={value!r} is invalid; accepted: {accepted}")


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


def validate_sweep(cfg: SweepConfig, check_output_dir: bool = True) -> None:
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
    if "strain" in cfg.methods:
        _check_list("hold_law", cfg.hold_law, lambda h: h in HOLD_LAWS, " | ".join(HOLD_LAWS))
    _check_list(
        "k_n_per_m",
        cfg.k_n_per_m,
        lambda k: _finite_positive(k) and k <= MAX_K,
        f"finite stiffnesses in (0, {MAX_K:g}] N/m",
    )
    _check_list(
        "v_close_mm_s",
        cfg.v_close_mm_s,
        lambda v: _finite_positive(v) and v <= MAX_V_CLOSE,
        f"speeds in (0, {MAX_V_CLOSE:g}] mm/s",
    )
    _check_list(
        "v_persist_mm_s",
        cfg.v_persist_mm_s,
        lambda v: v is None or (_finite_positive(v) and v <= MAX_V_CLOSE),
        f"null (refinement off) or speeds in (0, {MAX_V_CLOSE:g}] mm/s",
    )
    check_executor("SweepConfig.", cfg.executor, cfg.ray_address)
    for name, low, high in (
        ("n_seeds", 1, MAX_SEEDS),
        ("seed_start", 0, None),
        ("workers", 0, MAX_WORKERS),
        ("n_traces", 0, MAX_SEEDS),
        ("chunk_trials", 0, MAX_SEEDS),
    ):
        value = getattr(cfg, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise _bad(name, value, f"an integer >= {low}")
        if high is not None and value > high:
            raise _bad(name, value, f"an integer in [{low}, {high}]")
    if not isinstance(cfg.reports, list | tuple) or any(r not in REPORTS for r in cfg.reports):
        raise _bad("reports", cfg.reports, "a list drawn from " + " | ".join(REPORTS))
    if not _finite_positive(cfg.headline_k_n_per_m) or cfg.headline_k_n_per_m > MAX_K:
        raise _bad(
            "headline_k_n_per_m", cfg.headline_k_n_per_m, f"a stiffness in (0, {MAX_K:g}] N/m"
        )
    if not isinstance(cfg.join_dirs, list | tuple) or not all(
        isinstance(d, str) and d for d in cfg.join_dirs
    ):
        raise _bad("join_dirs", cfg.join_dirs, "a list of results folder paths")
    if not isinstance(cfg.trial, TrialConfig):
        raise _bad("trial", cfg.trial, "a TrialConfig")
    if cfg.design is not None:
        if list(cfg.methods) != ["strain"]:
            raise _bad("methods", cfg.methods, "[strain] with a design (it draws strain trials)")
        validate_design(cfg.design, cfg.trial)
    n = cfg.n_trials()
    if n > MAX_TRIALS:
        raise _bad(
            "n_seeds" if cfg.design is None else "design.n_trials",
            cfg.n_seeds if cfg.design is None else n,
            f"a grid of at most {MAX_TRIALS:,} trials (this one has {n:,}: each is about a "
            "second of one core, and expand_trials holds them all in memory)",
        )
    if check_output_dir:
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
    """Every trial of the grid, in a stable order (method, law, eps, k, v_close, v_persist,
    seed).

    Building each TrialConfig runs its own validation, so a bad value anywhere in the grid
    fails here, before any trial starts, with the grid field that produced it.
    """
    validate_sweep(cfg)
    if cfg.design is not None:
        try:
            return draw_trials(cfg.design, cfg.trial)
        except ValueError as err:
            raise ValueError(f"sweep '{cfg.name}' {err}") from err
    seeds = range(cfg.seed_start, cfg.seed_start + cfg.n_seeds)
    trials: list[TrialConfig] = []
    for method in cfg.methods:
        if method == "strain":
            eps_values: Sequence[float] = cfg.epsilon_pct
            persist_values: Sequence[float | None] = cfg.v_persist_mm_s
            laws: Sequence[str] = cfg.hold_law
        else:
            eps_values, persist_values = [cfg.trial.epsilon_pct], [None]
            laws = [cfg.trial.hold_law]
        for law, eps, k, v, vp, seed in itertools.product(
            laws, eps_values, cfg.k_n_per_m, cfg.v_close_mm_s, persist_values, seeds
        ):
            overrides = dict(
                method=method,
                hold_law=law,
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
                raise _grid_error(cfg, overrides, err) from err
    return trials


def _grid_error(cfg: SweepConfig, overrides: dict, err: ValueError) -> ValueError:
    """A trial the grid produced was refused: name the field as the user sets it, the grid's
    list (epsilon_pct, ...) for an axis, trial.<field> for everything else."""
    message = str(err)
    field = leading_field(message)
    if field is not None and field in GRID_FIELDS:
        message = GRID_FIELDS[field] + message[len(field) :]
    else:
        message = rooted(message, ["trial"])
    point = ", ".join(f"{k}={v!r}" for k, v in overrides.items())
    return ValueError(f"{message} (sweep '{cfg.name}' grid point {point})")


REPO_PRESETS = Path(__file__).resolve().parents[2] / "configs" / "sweep"


def repo_preset_trial(name: str) -> TrialConfig:
    """The `trial` block of the repository's preset configs/sweep/<name>.yaml (the studies
    and tests that run that preset's scene without its grid)."""
    import draccus

    path = REPO_PRESETS / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"preset={name!r} is invalid; accepted: a YAML in {REPO_PRESETS}")
    return draccus.parse(SweepConfig, config_path=path, args=[]).trial


def trace_indices(n_trials: int, n_traces: int) -> set[int]:
    """Grid positions whose traces are recorded: spread evenly so several methods show up."""
    if n_traces <= 0 or n_trials == 0:
        return set()
    return {int(i) for i in np.linspace(0, n_trials - 1, min(n_traces, n_trials)).round()}
