"""`dsgrasp-trial`: the paper's hardware protocol (section 4.2) on your SO-101 or in simulation.

    dsgrasp-trial --config_path=configs/trial/sim.yaml              # whole protocol, simulated
    dsgrasp-trial --config_path=configs/trial/hardware.yaml \\
        --robot.port=/dev/ttyACM0 --robot.id=my_follower              # the real arm, with prompts
    dsgrasp-trial --config_path=... --protocol.methods='[strain@1.3, fixed_low]' \\
        --protocol.seeds='[0, 1]'

Each finished trial is appended to --csv_path at once; rerunning the same command resumes
(trials already in the CSV are skipped). --dataset_root also records every trial as an
episode of a LeRobot dataset, which `dsgrasp-audit --root=...` reads back.
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.robots.config import RobotConfig

import lerobot_dsgrasp.robots  # noqa: F401  (registers the robot types)
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    leading_field,
    prefixed,
    require_choice,
)
from lerobot_dsgrasp.hardware.protocol import ProtocolConfig

CONFIG_CHANGE = ("refuse", "resume")


@dataclass
class TrialCLIConfig:
    robot: RobotConfig
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    # Robot config fields per object label, applied to every trial with that object
    # (simulation: {soft: {object_k_n_per_m: 2000}, ...}; hardware: usually none).
    object_overrides: dict[str, dict[str, float]] = field(default_factory=dict)
    csv_path: str = "dsgrasp_trials/trials.csv"
    dataset_root: str | None = None  # also record each trial as a LeRobot episode
    dataset_repo_id: str | None = None
    # The paper runs epsilon = 0.7 and 1.3 percent below the certified detection floor of its
    # hardware settings; true runs them with a warning, false refuses them.
    allow_below_floor: bool = True
    # A rerun with a csv_path that holds trials of another config: "refuse" (the default)
    # names what changed; "resume" runs the missing trials anyway, beside the old ones.
    on_config_change: str = "refuse"

    def __post_init__(self) -> None:
        check_types(self, TrialCLIConfig)
        require_choice("on_config_change", self.on_config_change, CONFIG_CHANGE)
        if not self.csv_path.strip():
            raise ValueError("csv_path='' is invalid: expected the trial CSV's path")
        mode = getattr(self.robot, "gripper_action_mode", "position")
        if mode != "position":
            raise ValueError(
                f"robot.gripper_action_mode={mode!r} is invalid for dsgrasp-trial: the protocol "
                f"sends gripper positions (close_request={self.protocol.close_request:g}), which "
                "an epsilon-mode robot reads as strain bounds; expected 'position' (the methods "
                "list sets each trial's epsilon)"
            )
        check_finite(self, TrialCLIConfig)


def parse_args(argv: Sequence[str] | None = None) -> TrialCLIConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    return parse_config(TrialCLIConfig, argv, "dsgrasp-trial")


def check_cells(cfg: TrialCLIConfig) -> list[str]:
    """Build every cell's robot config (and so validate it) before the arm moves; returns the
    warnings to print, one per method. Errors name the field as typed (robot.*)."""
    from lerobot_dsgrasp.hardware.session import cell_robot_config

    lines = []
    for m in cfg.protocol.parsed_methods:
        for label in cfg.protocol.objects:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    cell_robot_config(
                        cfg.robot,
                        m,
                        label,
                        cfg.protocol.seeds[0],
                        cfg.object_overrides,
                        cfg.allow_below_floor,
                    )
                except ValueError as err:
                    raise _cell_error(cfg, err, f"method {m.label}, object {label}") from None
            for w in caught[:1]:
                if label == cfg.protocol.objects[0]:
                    lines.append(f"warning ({m.label}): {w.message}")
    return lines


def check_provenance(cfg: TrialCLIConfig, csv_path: Path, n_rows: int) -> list[str]:
    """The trials already in the CSV must have run with this config (hardware/provenance.py):
    refused (ValueError naming what changed) or, with on_config_change=resume, a warning.
    Records the config for a new CSV, or for one without a record."""
    import draccus

    from lerobot_dsgrasp.hardware import provenance

    config = provenance.fingerprint(draccus.encode(cfg))
    old = provenance.read_record(csv_path)
    if old is None:
        if n_rows:
            note = (
                f"warning: {csv_path} holds {n_rows} trials but no record of their config "
                f"({provenance.record_path(csv_path).name}); they are resumed as if it were "
                "this one, which is recorded now"
            )
            provenance.write_record(csv_path, config)
            return [note]
        provenance.write_record(csv_path, config)
        return []
    changes = provenance.compare(old, config)
    if not changes or not n_rows:
        if changes:
            provenance.write_record(csv_path, config)  # an empty CSV: nothing to mix
        return []
    listed = "; ".join(changes[:8]) + (f"; and {len(changes) - 8} more" if len(changes) > 8 else "")
    if cfg.on_config_change == "refuse":
        raise ValueError(
            f"csv_path={str(csv_path)!r} holds {n_rows} trials of another config ({listed}): "
            "expected the config they ran with; rerun with it, choose another --csv_path, or "
            "--on_config_change=resume to add trials of this config beside them"
        )
    return [
        f"warning: resuming {csv_path} ({n_rows} trials) with a changed config: {listed}; "
        "its table mixes both"
    ]


def _cell_error(cfg: TrialCLIConfig, err: ValueError, cell: str) -> ValueError:
    """A robot field's refusal names it robot.<field>; the others are top-level fields."""
    field = leading_field(str(err)) or ""
    robot_fields = {f.name for f in dataclasses.fields(cfg.robot)}
    if field.split(".")[0] in robot_fields:
        err = prefixed(err, "robot")
    return ValueError(f"{err} ({cell})")


def main(argv: Sequence[str] | None = None) -> int:
    from lerobot.robots.utils import make_robot_from_config

    from lerobot_dsgrasp.hardware.protocol import ConsoleOperator
    from lerobot_dsgrasp.hardware.recorder import DatasetRecorder
    from lerobot_dsgrasp.hardware.records import read_records, table3
    from lerobot_dsgrasp.hardware.session import cell_robot_config, run_session

    try:
        cfg = parse_args(argv)
        for line in check_cells(cfg):
            print(line, file=sys.stderr)
        rows = read_records(Path(cfg.csv_path).expanduser())  # a CSV that cannot be resumed
        for line in check_provenance(cfg, Path(cfg.csv_path).expanduser(), len(rows)):
            print(line, file=sys.stderr)
    except ValueError as err:
        print(f"dsgrasp-trial: error: {err}", file=sys.stderr)
        return 2

    # Printed once per method above; robots rebuild their controller per object and per trial.
    warnings.filterwarnings("ignore", message=".*below the contact-detection floor")
    state = {"robot": None, "config": None}

    def make_robot(method, label, seed):
        rc = cell_robot_config(
            cfg.robot, method, label, seed, cfg.object_overrides, cfg.allow_below_floor
        )
        if state["config"] != rc:
            if state["robot"] is not None:
                state["robot"].disconnect()
            robot = make_robot_from_config(rc)
            robot.connect()
            state["robot"], state["config"] = robot, rc
        return state["robot"]

    recorder = None
    if cfg.dataset_root:
        fps = round(1.0 / cfg.robot.control.control_period_s)
        recorder = DatasetRecorder(
            cfg.dataset_root, cfg.dataset_repo_id, fps, task="dsgrasp-trial grasp and lift"
        )
    csv_path = Path(cfg.csv_path).expanduser()
    try:
        outcome = run_session(cfg.protocol, csv_path, make_robot, ConsoleOperator(), recorder)
    finally:
        if recorder is not None:
            recorder.close()
        if state["robot"] is not None and state["robot"].is_connected:
            state["robot"].disconnect()
    p = cfg.protocol
    print(table3(outcome.rows, [m.label for m in p.parsed_methods], p.objects))
    print(
        f"{len(outcome.ran)} trials run, {outcome.skipped} resumed from {csv_path}"
        + (f"; dataset {cfg.dataset_root}" if cfg.dataset_root else "")
    )
    return 130 if outcome.interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
