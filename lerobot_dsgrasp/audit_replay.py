"""Moved to lerobot_dsgrasp.audit.replay; this alias stays for one release."""

from lerobot_dsgrasp.audit.replay import (
    GRIPPER_POS,
    SIM_FPS,
    ReplayConfig,
    ReplayResult,
    RunOutcome,
    plot_replay,
    replay_dataset,
    replay_episode,
    replay_table,
    resample,
    run_replay_audit,
    sustained,
)

__all__ = [
    "GRIPPER_POS",
    "SIM_FPS",
    "ReplayConfig",
    "ReplayResult",
    "RunOutcome",
    "plot_replay",
    "replay_dataset",
    "replay_episode",
    "replay_table",
    "resample",
    "run_replay_audit",
    "sustained",
]
