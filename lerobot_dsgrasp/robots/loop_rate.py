"""Notice a loop that does not run at the controller's rate.

LeRobot 0.7 hands a robot no dataset fps: what the robot can observe is the wall time between
send_action calls. The controller moves the gripper goal by v * control_period_s per call, so
on the real arm a loop at another rate closes at another speed (faster than the certified
close if the loop runs faster); the simulation advances one control period per call, so a
dataset recorded at another fps stamps each frame with the wrong time and its episodes cut
across the grasps. After the first N_INTERVALS calls (pauses over PAUSE_S, e.g. lerobot-record
saving an episode, left out) the median interval is compared with the period, once per
connect, and a mismatch over TOLERANCE is logged as a warning that says what to change.
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Callable

logger = logging.getLogger(__name__)

N_INTERVALS = 50
TOLERANCE = 0.25
PAUSE_S = 1.0


class LoopRateMonitor:
    def __init__(
        self,
        period_s: float,
        *,
        slow_only: bool,
        clock: Callable[[], float] = time.monotonic,
    ):
        """`slow_only`: only a loop slower than the period is a mismatch (the simulation: a
        script that steps it as fast as it can is fine)."""
        self.period_s = period_s
        self.slow_only = slow_only
        self.clock = clock
        # off for a caller that steps ticks rather than wall time (lerobot-eval's env, which
        # has no fps flag to set): its rate is no mismatch
        self.enabled = True
        self.reset()

    def reset(self) -> None:
        self._last: float | None = None
        self._intervals: list[float] = []
        self.checked = False
        self.warning: str | None = None

    def tick(self) -> None:
        if self.checked or not self.enabled:
            return
        now = self.clock()
        if self._last is not None and now - self._last < PAUSE_S:
            self._intervals.append(now - self._last)
        self._last = now
        if len(self._intervals) >= N_INTERVALS:
            self.checked = True
            self._check(statistics.median(self._intervals))

    def _check(self, median_s: float) -> None:
        ratio = self.period_s / median_s if median_s > 0 else float("inf")
        slow = ratio < 1.0 - TOLERANCE
        fast = ratio > 1.0 + TOLERANCE
        if not slow and not (fast and not self.slow_only):
            return
        rate, wanted = 1.0 / median_s, 1.0 / self.period_s
        if self.slow_only:
            effect = (
                f"each call advances the simulation one {self.period_s * 1e3:.0f} ms tick, so a "
                f"dataset at {rate:.0f} fps stamps {self.period_s * 1e3:.0f} ms of physics as "
                f"{median_s * 1e3:.0f} ms and its episodes cut across the grasps"
            )
        else:
            effect = (
                f"the gripper goal moves v * control_period_s per call, so the jaw closes at "
                f"{ratio:.2g}x v_close_mm_s"
                + (" (faster than the certified close)" if fast else "")
            )
        self.warning = (
            f"send_action arrives every {median_s * 1e3:.1f} ms ({rate:.0f} Hz) but "
            f"control.control_period_s={self.period_s:g} ({wanted:.0f} Hz): {effect}; run the "
            f"loop at {wanted:.0f} fps (--dataset.fps={wanted:.0f} / --fps={wanted:.0f})"
        )
        logger.warning(self.warning)
