"""`dsgrasp-friction`: the friction study of docs/results.md ("Friction model").

    dsgrasp-friction                         # outputs/friction/friction.md, about a minute
    dsgrasp-friction --quick=true            # one seed a cell (what the tests run)
    dsgrasp-friction --contacts='[paper, realistic]' --n_seeds=4

It measures where a grip of force F slips under a growing load against Coulomb's 2 mu F, and
runs the same trials under each named contact setting (lerobot_dsgrasp.sim.contact).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from lerobot_dsgrasp.studies.friction import FrictionStudyConfig, run


def parse_args(argv: Sequence[str] | None = None) -> FrictionStudyConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    return parse_config(FrictionStudyConfig, argv, "dsgrasp-friction")


def main(argv: Sequence[str] | None = None) -> int:
    try:
        cfg = parse_args(argv)
    except ValueError as err:
        print(f"dsgrasp-friction: error: {err}", file=sys.stderr)
        return 2
    path = run(cfg)
    print(path.read_text())
    print(f"written: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
