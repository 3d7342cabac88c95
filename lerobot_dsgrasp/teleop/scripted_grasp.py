"""A teleoperator that plays the grasp script (`teleop/script.py`), one tick per get_action().

It lets lerobot-record / lerobot-teleoperate drive the simulated robot with no hardware. It
knows nothing of the robot's state: the script is timed in calls to get_action() (one per
loop tick). After the script it idles open (repeat=false, the default) until a pause between
two calls, lerobot-record's pause to save an episode, restarts it: one grasp per episode
whatever the loop rate, as long as the episode holds the script's ticks. A pause during a
grasp (a slow tick) does not restart it unless it is very long; both are logged as warnings.
"""

from __future__ import annotations

import logging
import time

from lerobot.teleoperators.teleoperator import Teleoperator

from .config_scripted_grasp import ScriptedGraspTeleopConfig
from .script import ACTION_KEYS, GraspScript

# A pause restarts the script only when it is this many times the longest tick gap so far.
SAVE_OVER_TICK = 1.5
logger = logging.getLogger(__name__)


class ScriptedGraspTeleop(Teleoperator):
    config_class = ScriptedGraspTeleopConfig
    name = "dsgrasp_scripted"

    def __init__(self, config: ScriptedGraspTeleopConfig):
        super().__init__(config)
        self.config = config
        self.script = GraspScript(config)
        self._connected = False
        self.tick = 0
        self.n_restarts = 0
        self.n_mid_script_restarts = 0
        self._last_call_t: float | None = None
        self._longest_tick_s = 0.0  # the longest gap between two calls since the script began

    @property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_KEYS, float)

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
        self._longest_tick_s = 0.0

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def phase_at(self, tick: int) -> tuple[str, float]:
        """(phase, progress in [0, 1)) of a tick of the script."""
        return self.script.phase_at(tick)

    def get_action(self) -> dict[str, float]:
        now = time.perf_counter()
        gap = self.config.restart_after_gap_s
        if gap is not None and self._last_call_t is not None:
            interval = now - self._last_call_t
            # a save's pause stands out against this loop's own ticks: half as long again as
            # the longest seen since the script began, and never shorter than
            # restart_after_gap_s (config_scripted_grasp.py has the measured numbers)
            if interval > max(gap, SAVE_OVER_TICK * self._longest_tick_s):
                self._on_pause(interval)
            else:
                self._longest_tick_s = max(self._longest_tick_s, interval)
        self._last_call_t = now
        action = self.script.action(self.tick)
        self.tick += 1
        return action

    def _on_pause(self, pause_s: float) -> None:
        cfg = self.config
        if self.script.grasp_over(self.tick):
            logger.info("%s: %.2f s pause, restarting the script", self, pause_s)
            self.n_restarts += 1
            self.tick = 0
            self._longest_tick_s = 0.0
            return
        phase, _ = self.script.phase_at(self.tick)
        where = f"tick {self.tick} of {cfg.cycle_ticks}, phase {phase}"
        if pause_s > cfg.restart_mid_grasp_after_s:
            logger.warning(
                "%s: a %.2f s pause mid-grasp (%s) restarted the script: was an episode saved "
                "before the script ended? An episode must hold the script's %d ticks at the "
                "loop's rate: lengthen --dataset.episode_time_s",
                self,
                pause_s,
                where,
                cfg.cycle_ticks,
            )
            self.n_restarts += 1
            self.n_mid_script_restarts += 1
            self.tick = 0
            self._longest_tick_s = 0.0
        else:
            logger.warning(
                "%s: a %.3f s pause between two ticks mid-grasp (%s); the script goes on (it "
                "restarts mid-grasp only after %g s: restart_mid_grasp_after_s). If "
                "lerobot-record saved an episode here, the episode is shorter than the "
                "script's %d ticks at the loop's rate: lengthen --dataset.episode_time_s",
                self,
                pause_s,
                where,
                cfg.restart_mid_grasp_after_s,
                cfg.cycle_ticks,
            )

    def send_feedback(self, feedback: dict) -> None:
        pass

    def disconnect(self) -> None:
        self._connected = False
