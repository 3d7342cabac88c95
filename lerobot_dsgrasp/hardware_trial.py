"""Moved to the lerobot_dsgrasp.hardware package; this alias stays for one release."""

from lerobot_dsgrasp.hardware.protocol import (
    ARM,
    CONTROLLERS,
    GRIPPER_POS,
    PAPER_METHODS,
    SCORE_HELP,
    ConsoleOperator,
    LiftWaypoint,
    Method,
    Operator,
    ProtocolConfig,
    TrialAborted,
    damage_score_from_strain,
    parse_score,
)
from lerobot_dsgrasp.hardware.records import (
    TrialRecord,
    append_record,
    done_keys,
    read_records,
    summary_rows,
    table3,
)
from lerobot_dsgrasp.hardware.runner import TrialRobot, TrialRunner
from lerobot_dsgrasp.hardware.session import SessionOutcome, cell_robot_config, run_session

__all__ = [
    "ARM",
    "CONTROLLERS",
    "GRIPPER_POS",
    "PAPER_METHODS",
    "SCORE_HELP",
    "ConsoleOperator",
    "LiftWaypoint",
    "Method",
    "Operator",
    "ProtocolConfig",
    "SessionOutcome",
    "TrialAborted",
    "TrialRecord",
    "TrialRobot",
    "TrialRunner",
    "append_record",
    "cell_robot_config",
    "damage_score_from_strain",
    "done_keys",
    "parse_score",
    "read_records",
    "run_session",
    "summary_rows",
    "table3",
]
