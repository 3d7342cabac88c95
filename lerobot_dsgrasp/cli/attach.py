"""`dsgrasp-attach`: a copy of a dataset with its telemetry as a feature of its own.

    dsgrasp-attach --root=DATA --output_dir=DATA_with_telemetry
    dsgrasp-attach --root=DATA --output_dir=OUT --telemetry_dir=DIR   # the robot's telemetry_dir

The robot's telemetry sidecar is aligned to the dataset's episodes (as dsgrasp-audit does) and
written, one float32 column per key, into the feature `dsgrasp.telemetry` of a new dataset at
--output_dir (LeRobot's dataset tools; the source is never written to). observation.state is
unchanged, and no policy reads the new feature (LeRobot feeds policies observation.* features),
so the copy trains exactly like the original and audits without its sidecar. Exit codes: 0 done,
2 bad input (no sidecar match, existing output, not a dataset).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass
class AttachConfig:
    root: str = ""  # the dataset folder (holding meta/ and data/)
    output_dir: str = ""  # the copy's folder; must not exist
    repo_id: str | None = None  # only names the dataset; default local/<folder name>
    # The robot's telemetry_dir (a root of sessions or one session folder); None: the default.
    telemetry_dir: str | None = None


def main(argv: Sequence[str] | None = None) -> int:
    import draccus
    from draccus.utils import ParsingError

    from lerobot_dsgrasp.audit.dataset import DatasetError
    from lerobot_dsgrasp.cli.parsing import config_error_message

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = draccus.parse(AttachConfig, args=args, prog="dsgrasp-attach")
        for name in ("root", "output_dir"):
            if not getattr(cfg, name):
                raise ValueError(f"--{name} is required")
    except (ParsingError, ValueError) as err:
        msg = config_error_message(err) if isinstance(err, ParsingError) else str(err)
        print(f"dsgrasp-attach: error: {msg}", file=sys.stderr)
        return 2
    from lerobot_dsgrasp.audit.telemetry import attach_to_copy

    try:
        out, keys, source = attach_to_copy(cfg.root, cfg.output_dir, cfg.repo_id, cfg.telemetry_dir)
    except DatasetError as err:
        print(f"dsgrasp-attach: error: {err}", file=sys.stderr)
        return 2
    print(f"{source.describe()}")
    print(
        f"wrote {out} with the feature dsgrasp.telemetry ({len(keys)} columns: {', '.join(keys)})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
