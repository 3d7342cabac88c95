"""Config of the scripted grasp teleoperator (`--teleop.type=dsgrasp_scripted`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot.teleoperators.config import TeleoperatorConfig

from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_choice,
    require_in_range,
    require_int_in_range,
)

ARM = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
PHASES = ("approach", "close", "lift", "hold", "lower", "open")

# The simulated scene's grasp pose (lerobot_dsgrasp.sim.scene: grasp centre at x = 0.24 m,
# z = 0.045 m, pitch -0.6 rad) and the same pose raised 60 mm, in degrees; a test keeps them
# equal to what the scene solves.
SIM_GRASP_POSE_DEG = {
    "shoulder_pan": 0.0,
    "shoulder_lift": -36.754,
    "elbow_flex": 59.781,
    "wrist_flex": 32.596,
    "wrist_roll": 92.789,
}
SIM_LIFT_POSE_DEG = {
    "shoulder_pan": 0.0,
    "shoulder_lift": -41.058,
    "elbow_flex": 36.591,
    "wrist_flex": 60.090,
    "wrist_roll": 92.789,
}


@TeleoperatorConfig.register_subclass("dsgrasp_scripted")
@dataclass(kw_only=True)
class ScriptedGraspTeleopConfig(TeleoperatorConfig):
    # The script is timed in ticks of this rate: set it to the loop's fps (lerobot-record's
    # --dataset.fps); one get_action() call is one tick.
    fps: int = 50
    # Phase durations, seconds. One cycle = one grasp; record with
    # --dataset.episode_time_s=<cycle_s> and --dataset.reset_time_s=0 for a grasp per episode.
    approach_s: float = 0.2
    close_s: float = 1.6
    lift_s: float = 1.0
    hold_s: float = 1.0
    lower_s: float = 1.0
    # The open phase also pads the cycle: a loop running a few % under its fps cuts this
    # dwell at the end of an episode, not the grasp.
    open_s: float = 0.7
    repeat: bool = True  # false: after one cycle keep sending the final (open) command
    # A pause this long between two get_action() calls restarts the script at its first tick.
    # lerobot-record pauses to save each episode (save_episode 108-466 ms, while the longest
    # tick inside an episode was 24 ms: benchmarks/bench_robot.py on the 2-core dev machine),
    # so each episode starts a fresh grasp even when the loop ran a few ticks short of its
    # fps. None: never restart (then episodes drift against the cycle).
    restart_after_gap_s: float | None = 0.06
    grasp_pose_deg: dict[str, float] = field(default_factory=lambda: dict(SIM_GRASP_POSE_DEG))
    lift_pose_deg: dict[str, float] = field(default_factory=lambda: dict(SIM_LIFT_POSE_DEG))
    # What the gripper channel carries: "position" requests (open / fully closed; the
    # robot's controller decides where to stop) or "epsilon" bounds in percent (the robot's
    # gripper_action_mode=epsilon), 0 meaning open.
    gripper_mode: str = "position"
    gripper_open: float = 36.0
    gripper_close: float = 0.0
    epsilon_pct: float = 1.5

    def __post_init__(self) -> None:
        check_types(self)
        if isinstance(self.calibration_dir, str):  # LeRobot's Teleoperator wants a Path
            self.calibration_dir = Path(self.calibration_dir).expanduser()
        require_int_in_range("fps", self.fps, 1, 1000)
        for phase in PHASES:
            require_in_range(f"{phase}_s", getattr(self, f"{phase}_s"), 0.0, 3600.0, "s", False)
        if self.cycle_ticks < 1:
            raise ValueError(
                f"close_s={self.close_s!r} is invalid with the other phase durations: they add "
                f"up to less than one tick at fps={self.fps}; expected a cycle of >= 1 tick"
            )
        for name in ("grasp_pose_deg", "lift_pose_deg"):
            pose = getattr(self, name)
            if set(pose) != set(ARM):
                raise ValueError(
                    f"{name}={pose!r} is invalid: expected one angle (deg) for each of "
                    + ", ".join(ARM)
                )
            for joint, angle in pose.items():
                require_in_range(f"{name}.{joint}", angle, -360.0, 360.0, "degrees", False)
        if self.restart_after_gap_s is not None:
            require_in_range("restart_after_gap_s", self.restart_after_gap_s, 0.0, 3600.0, "s")
        require_choice("gripper_mode", self.gripper_mode, ("position", "epsilon"))
        require_in_range("gripper_open", self.gripper_open, 0.0, 100.0, "gripper units", False)
        require_in_range("gripper_close", self.gripper_close, 0.0, 100.0, "gripper units", False)
        require_in_range("epsilon_pct", self.epsilon_pct, 0.0, 20.0, "%")
        check_finite(self)

    def ticks(self, phase: str) -> int:
        return round(getattr(self, f"{phase}_s") * self.fps)

    @property
    def cycle_ticks(self) -> int:
        return sum(self.ticks(p) for p in PHASES)

    @property
    def cycle_s(self) -> float:
        return self.cycle_ticks / self.fps
