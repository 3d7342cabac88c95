"""Record dsgrasp-trial sessions as a LeRobot dataset, one episode per trial.

Frames are what lerobot-record would store for the same loop (the observation of a tick and
the action sent in answer to it), so `dsgrasp-audit` reads a trial session like any
recording. A rerun of the session appends to the same dataset.

Each finished trial is made durable before the next starts: its episode is saved, then the
dataset is finalized (LeRobot keeps its data and episode-metadata parquet files open, and a
parquet file without its footer, as a kill leaves it, is unreadable; `metadata_buffer_size=1`
alone would flush the metadata rows but not write the footers) and reopened with
`LeRobotDataset.resume` for the next trial. A SIGKILL then loses only the trial in progress.
"""

from __future__ import annotations

from pathlib import Path

from lerobot_dsgrasp.audit.dataset import read_info


class DatasetRecorder:
    def __init__(self, root: str | Path, repo_id: str | None, fps: int, task: str):
        self.root = Path(root).expanduser()
        self.repo_id = repo_id or f"local/{self.root.name}"
        self.fps, self.task = int(fps), task
        self.ds = None
        self._pending = False

    def _open(self, robot) -> None:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
        from lerobot.utils.feature_utils import hw_to_dataset_features

        if (self.root / "meta" / "info.json").is_file():
            read_info(self.root)  # a clear error if it is not a dataset
            self.ds = LeRobotDataset.resume(self.repo_id, root=self.root, video_backend="pyav")
            return
        obs_ft = {k: v for k, v in robot.observation_features.items() if v is float}
        features = {
            **hw_to_dataset_features(obs_ft, "observation"),
            **hw_to_dataset_features(robot.action_features, "action"),
        }
        self.ds = LeRobotDataset.create(
            self.repo_id,
            fps=self.fps,
            features=features,
            root=self.root,
            robot_type=getattr(robot, "name", None),
            use_videos=False,
            video_backend="pyav",
        )

    def start(self, robot) -> None:
        """Before each trial; the first call creates (or reopens) the dataset."""
        if self.ds is None:
            self._open(robot)

    def frame(self, obs: dict, action: dict) -> None:
        from lerobot.utils.feature_utils import build_dataset_frame

        f = {
            **build_dataset_frame(self.ds.features, obs, "observation"),
            **build_dataset_frame(self.ds.features, action, "action"),
            "task": self.task,
        }
        self.ds.add_frame(f)
        self._pending = True

    def save(self) -> int:
        """Save the trial's episode and make it durable; returns its episode index."""
        index = self.ds.meta.total_episodes
        self.ds.save_episode()
        self._pending = False
        self.ds.finalize()
        self.ds = None  # the next start() resumes the dataset
        return index

    def discard(self) -> None:
        if self.ds is not None and self._pending:
            self.ds.clear_episode_buffer()
            self._pending = False

    def close(self) -> None:
        if self.ds is not None:
            self.ds.finalize()
            self.ds = None
