"""Moved to lerobot_dsgrasp.audit.dataset; this alias stays for one release."""

from lerobot_dsgrasp.audit.dataset import (
    ACTION,
    STATE,
    DatasetError,
    DatasetInfo,
    EpisodeTrace,
    load_dataset,
    read_info,
)

__all__ = [
    "ACTION",
    "STATE",
    "DatasetError",
    "DatasetInfo",
    "EpisodeTrace",
    "load_dataset",
    "read_info",
]
