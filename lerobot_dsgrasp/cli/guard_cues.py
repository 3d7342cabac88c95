"""`python -m lerobot_dsgrasp.cli.guard_cues`: the guard's cues beyond the effort reading
(docs/method.md section 3; lerobot_dsgrasp/studies/guard_cues.py says what it runs).

    python -m lerobot_dsgrasp.cli.guard_cues                 # 300 closes a row, minutes
    python -m lerobot_dsgrasp.cli.guard_cues --closes=20     # a quick look
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from lerobot_dsgrasp.studies.guard_cues import GuardCuesConfig, run

PROG = "python -m lerobot_dsgrasp.cli.guard_cues"


def main(argv: Sequence[str] | None = None) -> int:
    from lerobot_dsgrasp.cli.parsing import parse_config

    try:
        cfg = parse_config(GuardCuesConfig, argv, PROG)
    except ValueError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    path = run(cfg)
    print(path.read_text())
    print(f"written: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
