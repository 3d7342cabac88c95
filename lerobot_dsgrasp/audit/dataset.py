"""Read a local LeRobot dataset back, offline and read-only, as per-episode named columns.

LeRobot stores every float observation of a robot in `observation.state`, with the names of
its components in the feature's `names`. The dsgrasp telemetry (`gripper.effort`, `dsgrasp.*`)
lives there in datasets recorded with `telemetry_in_state: true` (and older ones); by default
it is in the robot's telemetry sidecar, which `audit/telemetry.py` aligns to these episodes.
Reading goes through `LeRobotDataset(repo_id, root=...)` and the numpy view of its parquet
table, so video files are never decoded and nothing is written into `root`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

STATE = "observation.state"
ACTION = "action"
# The telemetry dsgrasp-attach writes into a copy of a dataset: its own feature, outside what
# policies read (LeRobot makes policy inputs of observation.* features only).
TELEMETRY = "dsgrasp.telemetry"
# Beside a dsgrasp-attach copy's metadata: the recording robots' sidecar manifests per episode.
MANIFESTS = "meta/dsgrasp_manifests.json"


class DatasetError(ValueError):
    """The dataset cannot be audited; the message says what is missing or broken."""


@dataclass
class EpisodeTrace:
    """One episode's numeric columns, float64, keyed by the robot's feature names."""

    episode_index: int
    fps: float
    state: dict[str, np.ndarray]
    action: dict[str, np.ndarray] = field(default_factory=dict)
    # -1 when closing lowers gripper.pos, +1 when it raises it: the robot's jaw mapping when a
    # telemetry sidecar gave it (audit/telemetry.py), else None (audit/recorded.py resolves it).
    close_dir: float | None = None
    # The sidecar session manifest of the robot that recorded this episode (its config, jaw
    # mapping, command line), where one was matched or a dsgrasp-attach copy carries it.
    manifest: dict | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(next(iter(self.state.values()))) if self.state else 0

    def has(self, *keys: str) -> bool:
        return all(k in self.state for k in keys)


@dataclass
class DatasetInfo:
    root: Path
    repo_id: str
    robot_type: str | None
    fps: float
    total_episodes: int
    state_names: list[str]
    action_names: list[str]
    # Names of the dsgrasp.telemetry feature (a dsgrasp-attach copy), merged into the traces.
    telemetry_names: list[str] = field(default_factory=list)


def _names(feature: dict, key: str, root: Path) -> list[str]:
    names = feature.get("names")
    if isinstance(names, dict):  # some converters store {"motors": [...]}
        names = next(iter(names.values()), None)
    shape = tuple(feature.get("shape", ()))
    if not isinstance(names, list) or len(shape) != 1 or len(names) != shape[0]:
        raise DatasetError(
            f"{root}: feature {key!r} has no per-component names matching its shape "
            f"(names={names!r}, shape={shape}); the audit needs the names lerobot-record writes"
        )
    return [str(n) for n in names]


def read_info(root: str | Path) -> dict:
    """meta/info.json of the dataset at root, with a clear error when it is not one."""
    root = Path(root).expanduser()
    if not root.exists():
        raise DatasetError(f"dataset root {str(root)!r} does not exist")
    if not root.is_dir():
        raise DatasetError(f"dataset root {str(root)!r} is not a directory")
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise DatasetError(
            f"{root} is not a LeRobot dataset: {info_path.relative_to(root)} is missing "
            "(expected the folder lerobot-record wrote, containing meta/ and data/)"
        )
    try:
        info = json.loads(info_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DatasetError(f"{info_path} is corrupt: {e}") from None
    if not isinstance(info, dict) or "features" not in info or "fps" not in info:
        raise DatasetError(f"{info_path} is corrupt: it lacks 'features' or 'fps'")
    return info


def load_dataset(
    root: str | Path, repo_id: str | None = None, episodes: list[int] | None = None
) -> tuple[DatasetInfo, list[EpisodeTrace]]:
    """All (or the selected) episodes of the local dataset at root.

    repo_id only names the dataset (LeRobot requires one); the default is the folder name.
    The Hub is never contacted (offline mode is forced while the dataset is read).
    """
    root = Path(root).expanduser().resolve()
    info = read_info(root)
    features = info["features"]
    if STATE not in features:
        raise DatasetError(
            f"{root}: no {STATE!r} feature; found {sorted(features)} (the audit reads the "
            "robot's float observations, which lerobot-record stores there)"
        )
    state_names = _names(features[STATE], STATE, root)
    action_names = _names(features[ACTION], ACTION, root) if ACTION in features else []
    telemetry_names = _names(features[TELEMETRY], TELEMETRY, root) if TELEMETRY in features else []
    data_dir = root / "data"
    if not data_dir.is_dir() or not any(data_dir.rglob("*.parquet")):
        raise DatasetError(f"{root}: no episode data (data/**/*.parquet is missing)")
    # LeRobot falls back to downloading from the Hub when local metadata is missing: name
    # the missing file instead.
    for rel, pattern in (("meta/episodes", "*.parquet"), ("meta", "tasks.parquet")):
        if not any((root / rel).glob(f"**/{pattern}")):
            raise DatasetError(
                f"{root}: {rel}/{'**/' if pattern.startswith('*') else ''}{pattern} is missing "
                "(an interrupted recording? lerobot-record writes it when it finalizes)"
            )

    n_episodes = int(info.get("total_episodes", 0))
    if episodes is not None:
        bad = sorted(e for e in episodes if not 0 <= e < n_episodes)
        if bad:
            raise DatasetError(
                f"episodes={bad} are not in the dataset at {root}: expected indices in "
                f"[0, {n_episodes - 1}]"
            )
    os.environ["HF_HUB_OFFLINE"] = "1"
    import huggingface_hub.constants as hub_constants
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    repo_id = repo_id or f"local/{root.name}"
    # huggingface_hub reads HF_HUB_OFFLINE once, at import (lerobot has imported it by now);
    # its request hook asks is_offline_mode(), which returns this module constant.
    was_offline, hub_constants.HF_HUB_OFFLINE = hub_constants.HF_HUB_OFFLINE, True
    try:
        # pyav: the audit never decodes video, and the default backend probe is noisy.
        ds = LeRobotDataset(repo_id, root=root, episodes=episodes, video_backend="pyav")
        table = ds.hf_dataset.with_format("numpy")
        columns = [STATE, "episode_index"] + ([ACTION] if action_names else [])
        columns += [TELEMETRY] if telemetry_names else []
        data = table.select_columns(columns)[:]
    except DatasetError:
        raise
    except Exception as e:  # pyarrow, datasets and lerobot each raise their own types
        raise DatasetError(
            f"{root}: could not read the dataset ({type(e).__name__}: {e}); a data or meta "
            "file is corrupt or incomplete (was the recording finalized?)"
        ) from e
    finally:
        hub_constants.HF_HUB_OFFLINE = was_offline
    state = np.asarray(data[STATE], dtype=np.float64).reshape(-1, len(state_names))
    action = None
    if action_names:
        action = np.asarray(data[ACTION], dtype=np.float64).reshape(-1, len(action_names))
    telemetry = None
    if telemetry_names:
        telemetry = np.asarray(data[TELEMETRY], dtype=np.float64).reshape(-1, len(telemetry_names))
    ep_index = np.asarray(data["episode_index"])
    traces = []
    for ep in np.unique(ep_index):
        rows = ep_index == ep
        attached = {}
        if telemetry is not None:
            attached = {n: telemetry[rows, i] for i, n in enumerate(telemetry_names)}
        traces.append(
            EpisodeTrace(
                episode_index=int(ep),
                fps=float(info["fps"]),
                state={**attached, **{n: state[rows, i] for i, n in enumerate(state_names)}},
                action={}
                if action is None
                else {n: action[rows, i] for i, n in enumerate(action_names)},
            )
        )
    _attach_manifests(root, traces)
    meta = DatasetInfo(
        root=root,
        repo_id=repo_id,
        robot_type=info.get("robot_type"),
        fps=float(info["fps"]),
        total_episodes=int(info.get("total_episodes", len(traces))),
        state_names=state_names,
        action_names=action_names,
        telemetry_names=telemetry_names,
    )
    return meta, traces


def _attach_manifests(root: Path, traces: list[EpisodeTrace]) -> None:
    """A dsgrasp-attach copy's manifests (MANIFESTS): each episode's robot and jaw mapping."""
    path = root / MANIFESTS
    if not path.is_file():
        return
    try:
        saved = json.loads(path.read_text())
        sessions, episodes = saved["sessions"], saved["episodes"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise DatasetError(f"{path} is corrupt: {e}") from None
    for t in traces:
        manifest = sessions.get(episodes.get(str(t.episode_index)))
        if isinstance(manifest, dict):
            t.manifest = manifest
            close_dir = (manifest.get("jaw") or {}).get("close_dir")
            t.close_dir = float(close_dir) if close_dir is not None else None
