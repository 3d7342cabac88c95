"""`dsgrasp-plan`: which epsilon and closing speed are safe for your objects and sensor?

    dsgrasp-plan --k_min_n_per_m=1500 --k_max_n_per_m=3000 --diameter_mm="[30, 50]" \\
        --sigma=4 --effort_preset=feetech --damage_strain_pct=2.5
    dsgrasp-plan ... --n_trials=2000 --executor=ray --ray_address=auto

Runs the robustness design (configs/sweep/robustness.yaml) over your declared ranges on the
executor you choose (its results folder resumes), prints the safe epsilon / closing-speed
cells, and writes the recommended settings as a robot config YAML under --output_dir
(default outputs/plan/<name>/). Any PlanConfig field is a flag.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

INTERRUPTED = "dsgrasp-plan: interrupted; rerun the same command to resume"


def main(argv: Sequence[str] | None = None) -> int:
    """Exit 0 (a safe cell found), 1 (none), 2 (a bad config), 130 (interrupted, at any point,
    with the resume hint and no traceback)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print(INTERRUPTED, file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    from lerobot_dsgrasp.cli.parsing import parse_config
    from lerobot_dsgrasp.cli.sweep import parse_args as parse_sweep
    from lerobot_dsgrasp.studies.config import expand_trials
    from lerobot_dsgrasp.studies.plan import (
        PlanConfig,
        plan,
        summary_lines,
        sweep_args,
        validate_plan,
    )

    args = list(sys.argv[1:] if argv is None else argv)
    if "-h" in args or "--help" in args:
        print(__doc__.strip() + "\n")
    try:
        cfg = parse_config(PlanConfig, args, "dsgrasp-plan")
        validate_plan(cfg)
        sweep_cfg, _ = parse_sweep(sweep_args(cfg))
        expand_trials(sweep_cfg)  # every bad range fails here, before any trial
    except ValueError as err:
        print(f"dsgrasp-plan: error: {err}", file=sys.stderr)
        return 2
    result = plan(cfg, lambda a: parse_sweep(a)[0])
    if result.outcome.interrupted:
        print(INTERRUPTED, file=sys.stderr)
        return 130
    print("\n".join(summary_lines(result)))
    return 0 if result.recommended is not None else 1


if __name__ == "__main__":
    sys.exit(main())
