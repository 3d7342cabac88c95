"""A teleoperator that plays a grasp script: approach, close, lift, hold, lower, open, repeat.

It lets lerobot-record / lerobot-teleoperate drive the simulated robot with no hardware.
It knows nothing of the robot's state: the script is timed in calls to get_action() (one
per loop tick), arm moves follow minimum-jerk timing between the grasp and lift poses, and
the gripper channel only says open or close; where the jaw stops is the robot's controller.
"""

from __future__ import annotations

import logging
import time

from lerobot.teleoperators.teleoperator import Teleoperator

from lerobot_dsgrasp.sim.trajectory import min_jerk

from .config_scripted_grasp import ARM, PHASES, ScriptedGraspTeleopConfig

logger = logging.getLogger(__name__)


class ScriptedGraspTeleop(Teleoperator):
    config_class = ScriptedGraspTeleopConfig
    name = "dsgrasp_scripted"

    def __init__(self, config: ScriptedGraspTeleopConfig):
        super().__init__(config)
        self.config = config
        self._connected = False
        self.tick = 0
        self._last_call_t: float | None = None
        bounds, start = [], 0
        for phase in PHASES:
            n = config.ticks(phase)
            bounds.append((phase, start, n))
            start += n
        self._phases = [b for b in bounds if b[2] > 0]

    @property
    def action_features(self) -> dict[str, type]:
        return {f"{m}.pos": float for m in (*ARM, "gripper")}

    @property
    def feedback_features(self) -> dict[str, type]:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        self._connected = True
        self.tick = 0
        self._last_call_t = None

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def phase_at(self, tick: int) -> tuple[str, float]:
        """(phase, progress in [0, 1)) of a tick of the script."""
        cfg = self.config
        if tick >= cfg.cycle_ticks:
            tick = tick % cfg.cycle_ticks if cfg.repeat else cfg.cycle_ticks - 1
        for phase, start, n in self._phases:
            if tick < start + n:
                return phase, (tick - start) / n
        raise AssertionError("unreachable: tick inside the cycle")

    def get_action(self) -> dict[str, float]:
        now = time.perf_counter()
        gap = self.config.restart_after_gap_s
        if gap is not None and self._last_call_t is not None and now - self._last_call_t > gap:
            logger.info("%s: %.2f s pause, restarting the script", self, now - self._last_call_t)
            self.tick = 0
        self._last_call_t = now
        phase, progress = self.phase_at(self.tick)
        self.tick += 1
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

    def send_feedback(self, feedback: dict) -> None:
        pass

    def disconnect(self) -> None:
        self._connected = False
