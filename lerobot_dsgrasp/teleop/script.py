"""The grasp script: approach, close, lift, hold, lower, open, then an idle open tail.

Pure (no clock, no lerobot): `GraspScript(config).action(tick)` is the action of one tick of
the script. The scripted teleoperator (`dsgrasp_scripted`) plays it one call of get_action()
per loop tick; the reference policy (`dsgrasp_reference`) one call of select_action() per
step. Arm moves follow minimum-jerk timing between the grasp and lift poses; the gripper
channel only says open or close (or, in epsilon mode, carries the strain bound): where the jaw
stops is the robot's controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot_dsgrasp.control.validation import (
    require_choice,
    require_in_range,
    require_int_in_range,
)
from lerobot_dsgrasp.sim.trajectory import min_jerk

ARM = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
PHASES = ("approach", "close", "lift", "hold", "lower", "open")
ACTION_KEYS = tuple(f"{m}.pos" for m in (*ARM, "gripper"))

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


@dataclass(kw_only=True)
class GraspScriptConfig:
    """The script's timing, poses and gripper encoding (shared by the teleop and the policy)."""

    # The script is timed in ticks of this rate: set it to the loop's fps.
    fps: int = 50
    # Phase durations, seconds: 3.4 s = 170 ticks at 50 Hz. An episode of 6 s holds the whole
    # script down to a loop rate of 170 / 6 = 28.3 Hz (the slowest measured: 30.9 Hz, recording
    # with a 320x240 camera beside two busy processes on 2 cores, benchmarks/bench_robot.py
    # --cpu_load=2), and ends in an idle open tail.
    approach_s: float = 0.2
    close_s: float = 1.3
    lift_s: float = 0.8
    hold_s: float = 0.4
    lower_s: float = 0.4
    open_s: float = 0.3
    # false (default): after one script the gripper stays open at the grasp pose (the idle
    # tail) until a restart; true: the script starts over at once.
    repeat: bool = False
    grasp_pose_deg: dict[str, float] = field(default_factory=lambda: dict(SIM_GRASP_POSE_DEG))
    lift_pose_deg: dict[str, float] = field(default_factory=lambda: dict(SIM_LIFT_POSE_DEG))
    # What the gripper channel carries: "position" requests (open / fully closed; the
    # robot's controller decides where to stop) or "epsilon" bounds in percent (the robot's
    # gripper_action_mode=epsilon), 0 meaning open.
    gripper_mode: str = "position"
    gripper_open: float = 36.0
    gripper_close: float = 0.0
    epsilon_pct: float = 1.5

    def _validate_script(self) -> None:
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
        require_choice("gripper_mode", self.gripper_mode, ("position", "epsilon"))
        require_in_range("gripper_open", self.gripper_open, 0.0, 100.0, "gripper units", False)
        require_in_range("gripper_close", self.gripper_close, 0.0, 100.0, "gripper units", False)
        require_in_range("epsilon_pct", self.epsilon_pct, 0.0, 20.0, "%")

    def ticks(self, phase: str) -> int:
        return round(getattr(self, f"{phase}_s") * self.fps)

    @property
    def cycle_ticks(self) -> int:
        return sum(self.ticks(p) for p in PHASES)

    @property
    def cycle_s(self) -> float:
        return self.cycle_ticks / self.fps


class GraspScript:
    """The action of each tick of the script."""

    def __init__(self, config: GraspScriptConfig):
        self.config = config
        bounds, start = [], 0
        for phase in PHASES:
            n = config.ticks(phase)
            bounds.append((phase, start, n))
            start += n
        self._phases = [b for b in bounds if b[2] > 0]

    def phase_at(self, tick: int) -> tuple[str, float]:
        """(phase, progress in [0, 1)) of a tick of the script; past its end (repeat=false)
        the idle tail is the open phase's last tick."""
        cfg = self.config
        if tick >= cfg.cycle_ticks:
            tick = tick % cfg.cycle_ticks if cfg.repeat else cfg.cycle_ticks - 1
        for phase, start, n in self._phases:
            if tick < start + n:
                return phase, (tick - start) / n
        raise AssertionError("unreachable: tick inside the cycle")

    def in_tail(self, tick: int) -> bool:
        """True once the script is over (repeat=false): the idle open tail."""
        return not self.config.repeat and tick >= self.config.cycle_ticks

    def grasp_over(self, tick: int) -> bool:
        """True from the open phase on (the gripper has let go) and in the idle tail, or before
        the close phase: a restart then cuts no grasp."""
        phase, _ = self.phase_at(tick)
        return phase in ("open", "approach") or self.in_tail(tick)

    def action(self, tick: int) -> dict[str, float]:
        phase, progress = self.phase_at(tick)
        cfg = self.config
        grasp, lift = cfg.grasp_pose_deg, cfg.lift_pose_deg
        if phase == "lift":
            s = min_jerk(progress + 1.0 / cfg.ticks("lift"))
            pose = {j: grasp[j] + s * (lift[j] - grasp[j]) for j in ARM}
        elif phase == "hold":
            pose = lift
        elif phase == "lower":
            s = min_jerk(progress + 1.0 / cfg.ticks("lower"))
            pose = {j: lift[j] + s * (grasp[j] - lift[j]) for j in ARM}
        else:
            pose = grasp
        closing = phase in ("close", "lift", "hold", "lower")
        if cfg.gripper_mode == "epsilon":
            gripper = cfg.epsilon_pct if closing else 0.0
        else:
            gripper = cfg.gripper_close if closing else cfg.gripper_open
        action = {f"{j}.pos": float(pose[j]) for j in ARM}
        action["gripper.pos"] = float(gripper)
        return action
