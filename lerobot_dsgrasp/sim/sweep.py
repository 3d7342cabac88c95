"""Moved to the lerobot_dsgrasp.studies package; this alias stays for one release."""

from lerobot_dsgrasp.studies.config import (
    EPSILON_MAX_PCT,
    REPORTS,
    SweepConfig,
    expand_trials,
    trace_indices,
    validate_sweep,
)
from lerobot_dsgrasp.studies.runner import (
    SweepOutcome,
    TrialFn,
    resolve_workers,
    run_sweep,
    summary_lines,
)
from lerobot_dsgrasp.studies.store import (
    CONFIG_YAML,
    TRACE_DIR,
    TRIALS_CSV,
    TRIALS_JSONL,
    ResultStore,
    code_fingerprint,
    iter_rows,
    trial_key,
)

__all__ = [
    "CONFIG_YAML",
    "EPSILON_MAX_PCT",
    "REPORTS",
    "TRACE_DIR",
    "TRIALS_CSV",
    "TRIALS_JSONL",
    "ResultStore",
    "SweepConfig",
    "SweepOutcome",
    "TrialFn",
    "code_fingerprint",
    "expand_trials",
    "iter_rows",
    "resolve_workers",
    "run_sweep",
    "summary_lines",
    "trace_indices",
    "trial_key",
    "validate_sweep",
]
