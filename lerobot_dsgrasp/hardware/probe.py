"""What the calibration tools share: a probe close through the robot's own gripper gate.

A calibration closes the gripper the way a grasp does (the robot's velocity-to-goal
conversion, its goal rounding, its bus), but with a detector that cannot latch: the tool
watches the effort itself and ends each closing with an open request. The probe's controller
is far below any certified floor on purpose; `quiet_probe` keeps the controller's floor
warning for it from being printed at all (it is expected, and it would land in the middle of
a progress bar).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
import warnings

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.gripper import telemetry as tm

GRIPPER_POS = "gripper.pos"
ARM = tm.MOTORS[:-1]
UNREACHABLE = 1e9  # effort units: a detector threshold no reading reaches
MOTION_MM = 0.05  # the jaw has started closing once the gap shrank by this much
# The controller's warning for an epsilon below its floor (control/strain.py, floor.py).
FLOOR_WARNING = r"epsilon_pct=.* is below the (contact-detection|certified) floor"


@contextlib.contextmanager
def quiet_probe():
    """Silence the floor warning of the probe's unreachable detector, and nothing else."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=FLOOR_WARNING, category=UserWarning)
        yield


def probe_control(control: ControllerConfig, speed_mm_s: float) -> ControllerConfig:
    """The robot's controller config for one probe closing: no latch, baseline at rest, and
    the paper's law (a measurement, not a grasp: the budget law's guard would abort a close
    that cannot latch, which is the whole point here; the procedure stops it itself)."""
    with quiet_probe():
        return dataclasses.replace(
            control,
            method="strain",
            hold_law="paper",
            noise_margin_sigma=0.0,
            v_close_mm_s=speed_mm_s,
            v_persist_mm_s=None,
            allow_below_floor=True,
            close_during_warmup=False,
            timeout_ticks=10**6,
            detector=dataclasses.replace(control.detector, threshold=UNREACHABLE),
        )


def probe_robot_config(base, speed_mm_s: float, index: int = 0):
    """The robot config of the probe closings at one speed (a reconnect per speed).

    `index` numbers the reconnects: the simulated arm's seed moves on with it, so each
    speed sees fresh noise rather than the same sequence again.
    """
    changes = {}
    if hasattr(base, "disable_torque_on_disconnect"):
        # Reconnecting for the next speed must not leave the arm limp in between.
        changes["disable_torque_on_disconnect"] = False
    if hasattr(base, "seed") and index:
        changes["seed"] = int(base.seed) + 1000 * index
    with quiet_probe():
        return dataclasses.replace(
            base,
            controller="strain",
            telemetry_in_state=True,
            control=probe_control(base.control, speed_mm_s),
            **changes,
        )


def connect_probe(base, speed_mm_s: float, index: int = 0):
    """A connected robot whose gate runs the probe at `speed_mm_s`."""
    from lerobot.robots.utils import make_robot_from_config

    with quiet_probe():
        robot = make_robot_from_config(probe_robot_config(base, speed_mm_s, index))
        robot.connect()
    return robot


def robot_sign(config) -> float:
    """The effort_sign the robot multiplies its reading by (1 where it has none)."""
    return float(getattr(config, "effort_sign", 1.0))


def effort_units(config) -> str:
    """The units of gripper.effort on this robot, as the calibration file records them."""
    preset = getattr(config, "effort_preset", None)
    if preset is None:
        return "load units"  # so101_dsgrasp reads Feetech Present_Load
    from lerobot_dsgrasp.sim.effort import get_preset

    return get_preset(preset).units


def robot_flags(config) -> str:
    """The command-line flags that name this robot (what a hint must repeat)."""
    flags = [f"--robot.type={config.type}"]
    for name in ("port", "id"):
        value = getattr(config, name, None)
        if value is not None:
            flags.append(f"--robot.{name}={value}")
    preset = getattr(config, "effort_preset", None)
    if preset is not None:
        flags.append(f"--robot.effort_preset={preset}")
    return " ".join(flags)


def observe(robot) -> dict:
    """The observation with the controller telemetry of the same tick: in the observation
    with telemetry_in_state (as the probe connects), else from robot.telemetry (the dsgrasp
    robots report it there whatever the state holds)."""
    obs = robot.get_observation()
    return {**getattr(robot, "telemetry", {}), **obs}


class Ticker:
    """One control tick: observe, send the gripper request (the arm held), pace if asked."""

    def __init__(self, robot, pace: bool):
        self.robot = robot
        self.pace = pace
        self.period = float(robot.config.control.control_period_s)
        self._next: float | None = None
        obs = observe(robot)
        self.arm = {j: float(obs[f"{j}.pos"]) for j in ARM}
        self.obs = obs

    def __call__(self, gripper: float, arm: dict | None = None) -> dict:
        if self.pace:
            now = time.perf_counter()
            if self._next is not None and now < self._next:
                time.sleep(self._next - now)
            self._next = max(now, self._next or now) + self.period
        obs = observe(self.robot)
        arm = self.arm if arm is None else arm
        self.robot.send_action({**{f"{j}.pos": v for j, v in arm.items()}, GRIPPER_POS: gripper})
        self.obs = obs
        return obs

    @property
    def goal(self) -> float:
        """The gripper goal in force (the jaw may still be on its way there)."""
        return float(self.obs.get(tm.GRIPPER_GOAL, self.obs[GRIPPER_POS]))

    def ramp_gripper(self, target: float, units_per_tick: float) -> dict:
        """Move the request to `target` along a ramp from the goal in force.

        A servo overshooting a stepped open goal by more than the gate's dead-band reads as a
        close request and would start a grasp; and a ramp starting from where the jaw is (on
        its way to the goal) would be close requests behind that goal.
        """
        pos = self.goal
        obs = self.obs
        while abs(target - pos) > 1e-9:
            pos += float(np.clip(target - pos, -units_per_tick, units_per_tick))
            obs = self(pos)
        return obs

    def ramp_arm(self, target: dict, ticks: int, gripper: float) -> dict:
        """Move the held arm to `target` (joint -> degrees) linearly over `ticks`."""
        start = dict(self.arm)
        obs = self.obs
        for i in range(1, ticks + 1):
            f = i / ticks
            self.arm = {j: start[j] + f * (target.get(j, start[j]) - start[j]) for j in start}
            obs = self(gripper)
        return obs

    def reopen(self, open_pos: float) -> None:
        """An open request passes straight through the gate and ends the probe's grasp."""
        for _ in range(3):
            self(open_pos)


@contextlib.contextmanager
def reopened_on_interrupt(robot, open_pos: float, pace: bool):
    """Ctrl-C during a probe closing opens the jaw before it propagates: the probe cannot
    latch, and the arm keeps its torque between speeds, so it would hold whatever squeeze
    the interrupt caught."""
    try:
        yield
    except KeyboardInterrupt:
        Ticker(robot, pace).reopen(open_pos)
        raise


def closed_request(config) -> float:
    """The request that asks for the closed end (the gate never closes past a request)."""
    return float(getattr(getattr(config, "jaw", None), "closed_pos", 0.0))


def open_request(config, requested: float | None) -> float:
    return float(requested) if requested is not None else float(getattr(config, "open_pos", 50.0))
