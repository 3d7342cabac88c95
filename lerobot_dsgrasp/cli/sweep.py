"""`dsgrasp-sweep`: run the paper's simulation sweep (or any grid) and write its results folder.

    dsgrasp-sweep --preset=paper                        # configs/sweep/paper.yaml
    dsgrasp-sweep --preset=quick --workers=1 --n_seeds=3
    dsgrasp-sweep --config_path=my_sweep.yaml --trial.effort_preset=feetech
    dsgrasp-sweep --preset=floor --dry_run              # count and check the trials, run none
    dsgrasp-sweep --list_presets

Every field of `SweepConfig` (and of its nested `trial: TrialConfig`) can be overridden with
dotted flags, lists in YAML syntax: `--k_n_per_m="[2000, 4000]"`. Rerunning a command resumes
its results folder; `--resume=false` starts it afresh. The grid sets trial.method,
epsilon_pct, k_n_per_m, v_close_mm_s, v_persist_mm_s, seed and record_trace of every trial;
the other trial.* fields apply to all of them (trial.epsilon_pct only labels the baselines).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import lerobot_dsgrasp

# The repository's presets (an editable install), then ./configs/sweep for a user's own.
PRESET_DIRS = (
    Path(lerobot_dsgrasp.__file__).resolve().parent.parent / "configs" / "sweep",
    Path("configs") / "sweep",
)


def _preset_files() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for d in PRESET_DIRS:
        for p in sorted(d.glob("*.yaml")):
            found.setdefault(p.stem, p)
    return found


def available_presets() -> list[str]:
    return sorted(_preset_files())


def preset_path(name: str) -> Path:
    path = _preset_files().get(name)
    if path is None:
        where = ", ".join(str(d) for d in PRESET_DIRS)
        raise ValueError(
            f"preset={name!r} is unknown; accepted: {' | '.join(available_presets()) or '(none)'}"
            f" (YAML files in {where})"
        )
    return path


def _pop_flag(args: list[str], name: str, takes_value: bool) -> str | bool | None:
    """Remove `--name=value` / `--name value` (or a bare `--name`) from args."""
    for i, a in enumerate(args):
        if a == f"--{name}":
            if not takes_value:
                del args[i]
                return True
            if i + 1 >= len(args):
                raise ValueError(f"--{name} needs a value")
            value = args[i + 1]
            del args[i : i + 2]
            return value
        if a.startswith(f"--{name}="):
            del args[i]
            value = a.split("=", 1)[1]
            return value if takes_value else value.lower() not in ("0", "false", "no")
    return None


def parse_args(argv: Sequence[str] | None = None):
    """argv -> (SweepConfig, dry_run). Raises ValueError on a bad preset or config."""
    import draccus
    from draccus.utils import ParsingError

    from lerobot_dsgrasp.cli.parsing import config_error_message, config_errors
    from lerobot_dsgrasp.studies.config import SweepConfig

    args = list(sys.argv[1:] if argv is None else argv)
    preset = _pop_flag(args, "preset", takes_value=True)
    dry_run = bool(_pop_flag(args, "dry_run", takes_value=False))
    config_path = None
    if preset is not None:
        if any(a == "--config_path" or a.startswith("--config_path=") for a in args):
            raise ValueError("give either --preset or --config_path, not both")
        config_path = preset_path(str(preset))
    else:
        given = _pop_flag(args, "config_path", takes_value=True)
        if given is not None:
            config_path = Path(str(given))
            if not config_path.is_file():
                raise ValueError(
                    f"config_path={str(config_path)!r} is not a file: expected a YAML config"
                )
    config_errors.install()
    try:
        cfg = draccus.parse(SweepConfig, config_path=config_path, args=args, prog="dsgrasp-sweep")
    except ParsingError as err:
        # The trial's own checks (TrialConfig.__post_init__) surface here as decoding errors.
        raise ValueError(config_error_message(err)) from err
    return cfg, dry_run


RESUME_HINT = "rerun the same command to resume; finished trials are not redone"


def main(argv: Sequence[str] | None = None) -> int:
    """The entry point: exit 0, 1 (a trial raised), 2 (a bad config) or 130 (interrupted, at
    any point: imports, the trials, the reports; always with the resume hint, no traceback)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print(f"dsgrasp-sweep: interrupted; {RESUME_HINT}", file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if "-h" in args or "--help" in args:
        print(__doc__.strip() + "\n\npresets: " + ", ".join(available_presets()) + "\n")
    if "--list_presets" in args:
        for name, path in sorted(_preset_files().items()):
            print(f"{name:<8} {path}")
        return 0
    from lerobot_dsgrasp.studies.config import expand_trials
    from lerobot_dsgrasp.studies.runner import run_sweep, summary_lines

    try:
        cfg, dry_run = parse_args(args)
        trials = expand_trials(cfg)
    except ValueError as err:
        print(f"dsgrasp-sweep: error: {err}", file=sys.stderr)
        return 2
    if dry_run:
        methods = {m: sum(t.method == m for t in trials) for m in cfg.methods}
        print(f"sweep {cfg.name}: {len(trials)} trials ({methods}) -> {cfg.resolved_output_dir()}")
        return 0
    outcome = run_sweep(cfg)
    print("\n".join(summary_lines(outcome)))
    if outcome.interrupted:
        return 130
    return 1 if outcome.failures else 0


if __name__ == "__main__":
    sys.exit(main())
