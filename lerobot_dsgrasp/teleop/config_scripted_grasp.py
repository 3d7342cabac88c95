"""Config of the scripted grasp teleoperator (`--teleop.type=dsgrasp_scripted`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lerobot.teleoperators.config import TeleoperatorConfig

from lerobot_dsgrasp.control.validation import check_finite, check_types, require_in_range

from .script import (
    ARM,
    PHASES,
    SIM_GRASP_POSE_DEG,
    SIM_LIFT_POSE_DEG,
    GraspScriptConfig,
)

__all__ = [
    "ARM",
    "PHASES",
    "SIM_GRASP_POSE_DEG",
    "SIM_LIFT_POSE_DEG",
    "ScriptedGraspTeleopConfig",
]


@TeleoperatorConfig.register_subclass("dsgrasp_scripted")
@dataclass(kw_only=True)
class ScriptedGraspTeleopConfig(TeleoperatorConfig, GraspScriptConfig):
    """One grasp per episode: record with --dataset.episode_time_s at least the script's
    length at the slowest loop rate you expect (the default 6 s holds the default 3.4 s script
    down to 28 Hz) and --dataset.reset_time_s=0 (or any reset time: the script idles open
    meanwhile). fps: set it to the loop's fps (lerobot-record's --dataset.fps); one
    get_action() call is one tick."""

    # A pause between two get_action() calls, once the grasp is over (open phase or idle
    # tail), restarts the script at its first tick: lerobot-record's pause to save an episode.
    # It must be over this long and over 1.5 times the longest gap between two calls since
    # the script began, so a loaded loop's slow ticks raise the bar with them. Measured
    # (benchmarks/bench_robot.py [5], 2 cores): the longest pause between two ticks inside an
    # episode was 21-36 ms on quiet runs and 79 ms with a 320x240 camera and two busy processes
    # beside it; save_episode took 45-59 ms for a 2 s episode without a camera on a quiet
    # machine (90-100 ms between the calls for a 3.8 s one), 0.35-1.0 s with the camera. A fixed
    # 0.1 s missed the quiet saves. None: never restart.
    restart_after_gap_s: float | None = 0.04
    # During a grasp a pause restarts the script only when it is this long (an episode shorter
    # than the script, saved mid-grasp), with a warning; a shorter one is a slow tick, warned
    # about and ignored.
    restart_mid_grasp_after_s: float = 1.0

    def __post_init__(self) -> None:
        check_types(self)
        if isinstance(self.calibration_dir, str):  # LeRobot's Teleoperator wants a Path
            self.calibration_dir = Path(self.calibration_dir).expanduser()
        self._validate_script()
        if self.restart_after_gap_s is not None:
            require_in_range("restart_after_gap_s", self.restart_after_gap_s, 0.0, 3600.0, "s")
        require_in_range(
            "restart_mid_grasp_after_s", self.restart_mid_grasp_after_s, 0.0, 3600.0, "s"
        )
        check_finite(self)
