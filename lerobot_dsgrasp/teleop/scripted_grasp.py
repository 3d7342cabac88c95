"""A teleoperator that plays the grasp script (`teleop/script.py`), one tick per get_action().

It lets lerobot-record / lerobot-teleoperate drive the simulated robot with no hardware. It
knows nothing of the robot's state: the script is timed in calls to get_action() (one per
loop tick). After the script it idles open (repeat=false, the default) until a long pause
between two calls, lerobot-record's pause to save an episode, restarts it: one grasp per
episode whatever the loop rate, as long as the episode holds the script's ticks.
"""

from __future__ import annotations

import logging
import time

from lerobot.teleoperators.teleoperator import Teleoperator

from .config_scripted_grasp import ScriptedGraspTeleopConfig
from .script import ACTION_KEYS, GraspScript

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
        if gap is not None and self._last_call_t is not None and now - self._last_call_t > gap:
            self._restart(now - self._last_call_t)
        self._last_call_t = now
        action = self.script.action(self.tick)
        self.tick += 1
        return action

    def _restart(self, pause_s: float) -> None:
        self.n_restarts += 1
        if self.tick > 0 and not self.script.in_tail(self.tick):
            self.n_mid_script_restarts += 1
            phase, _ = self.script.phase_at(self.tick)
            logger.warning(
                "%s: a %.3f s pause between two ticks (restart_after_gap_s=%g) restarted the "
                "script mid-grasp (tick %d of %d, phase %s); if no episode was being saved, "
                "the loop stalled: raise restart_after_gap_s",
                self,
                pause_s,
                self.config.restart_after_gap_s,
                self.tick,
                self.config.cycle_ticks,
                phase,
            )
        else:
            logger.info("%s: %.2f s pause, restarting the script", self, pause_s)
        self.tick = 0

    def send_feedback(self, feedback: dict) -> None:
        pass

    def disconnect(self) -> None:
        self._connected = False
