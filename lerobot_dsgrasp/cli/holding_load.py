"""`dsgrasp-holding-load`: the holding-load study of docs/results.md ("Holding load").

    dsgrasp-holding-load                      # 9 objects x 3 grippers, 10 s holds, under a minute
    dsgrasp-holding-load --quick=true         # two objects, 2 s holds (what the tests run)
    dsgrasp-holding-load --hold_s=60 --grippers='[dsgrasp, stock]'
    dsgrasp-holding-load --sessions=outputs/holding/telemetry   # recorded sessions (real arm)

It closes the dsgrasp hold and LeRobot's stock so101_follower gripper (its goal driven fully
closed, stalled at Max_Torque_Limit 500) on the same simulated objects and writes the holding
load, current, heat, pad force and strain of each (outputs/holding_load/holding_load.md) and a
figure (holding_load.png). With --sessions it reads recorded telemetry sessions instead
(lerobot_dsgrasp.audit.holding) and writes their holding load to sessions.md.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from lerobot_dsgrasp.studies.holding_load import HoldingLoadConfig, run, summary_lines


def parse_args(argv: Sequence[str] | None = None) -> HoldingLoadConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    return parse_config(HoldingLoadConfig, argv, "dsgrasp-holding-load")


def main(argv: Sequence[str] | None = None) -> int:
    try:
        cfg = parse_args(argv)
    except ValueError as err:
        print(f"dsgrasp-holding-load: error: {err}", file=sys.stderr)
        return 2
    if cfg.sessions is not None:
        return _sessions(cfg)
    table, png, runs = run(cfg)
    for line in summary_lines(runs):
        print(line)
    print(f"written: {table}")
    print(f"written: {png}")
    return 0


def _sessions(cfg: HoldingLoadConfig) -> int:
    from pathlib import Path

    from lerobot_dsgrasp.audit.holding import markdown, summarize

    try:
        rows = summarize(cfg.sessions, cfg.closed_below, cfg.settle_s)
    except FileNotFoundError as err:
        print(f"dsgrasp-holding-load: error: {err}", file=sys.stderr)
        return 2
    text = markdown(rows)
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "sessions.md"
    path.write_text(text)
    print(text, end="")
    print(f"written: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
