"""The real SO-101 follower with the epsilon-bounded gripper.

Composes LeRobot's SOFollower (so its calibration files, bus handling, cameras and arm
commands are LeRobot's own) and adds, per tick, one extra bus round trip: the gripper's
signed Present_Load. The gripper goal of every action goes through the GripperGate.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from functools import cached_property

from lerobot.robots.robot import Robot
from lerobot.robots.so_follower.config_so_follower import SOFollowerConfig, SOFollowerRobotConfig
from lerobot.robots.so_follower.so_follower import SOFollower
from lerobot.utils.decorators import check_if_not_connected

from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.gate import GripperGate

from .config_so101_dsgrasp import (
    LEROBOT_MAX_TORQUE_LIMIT,
    LEROBOT_OVERLOAD_TORQUE,
    LEROBOT_PROTECTION_CURRENT,
    MAX_ABS_LOAD,
    SO101DsgraspConfig,
)

logger = logging.getLogger(__name__)

GRIPPER = "gripper"
GRIPPER_POS = "gripper.pos"
# LeRobot's 0-100 range is clamped at the calibration limits; a reading well outside is noise.
POS_PLAUSIBLE = (-5.0, 105.0)


class SO101Dsgrasp(Robot):
    config_class = SO101DsgraspConfig
    name = "so101_dsgrasp"

    def __init__(self, config: SO101DsgraspConfig):
        self.config = config
        arm_fields = {f.name: getattr(config, f.name) for f in dataclasses.fields(SOFollowerConfig)}
        self.arm = SOFollower(
            SOFollowerRobotConfig(
                id=config.id, calibration_dir=config.calibration_dir, **arm_fields
            )
        )
        # Share the inner follower's calibration location (robots/so_follower/<id>.json)
        # instead of creating an empty robots/so101_dsgrasp/ one.
        super().__init__(dataclasses.replace(config, calibration_dir=self.arm.calibration_dir))
        self.calibration = self.arm.calibration
        self.cameras = self.arm.cameras
        self.gate = self._make_gate()
        self._last_obs: dict | None = None

    def _make_gate(self) -> GripperGate:
        cal = self.arm.calibration.get(GRIPPER)
        span = abs(cal.range_max - cal.range_min) if cal is not None else None
        self.jaw = self.config.jaw.resolved(span)
        gate = self.config.make_gate(
            close_dir=self.jaw.close_dir,
            units_per_m=self.jaw.units_per_m,
            closed_pos=self.jaw.closed_pos,
        )
        if cal is not None and cal.range_max != cal.range_min:
            # LeRobot writes int(goal / 100 * (max - min) + min) (RANGE_0_100, drive mode
            # mirrors it): the gate rounds every goal toward open on that grid first.
            a = (cal.range_max - cal.range_min) / 100.0
            gate.goal_grid = (
                (-a, float(cal.range_max)) if cal.drive_mode else (a, float(cal.range_min))
            )
        return gate

    # -- features ----------------------------------------------------------------------------
    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        features = dict(self.arm.observation_features)
        if self.config.telemetry_in_state:
            features.update(tm.telemetry_features(sim=False))
        return features

    @cached_property
    def action_features(self) -> dict[str, type]:
        return self.arm.action_features

    # -- lifecycle (delegated to the follower) -----------------------------------------------
    @property
    def is_connected(self) -> bool:
        return self.arm.is_connected

    @property
    def is_calibrated(self) -> bool:
        return self.arm.is_calibrated

    def connect(self, calibrate: bool = True) -> None:
        self.arm.connect(calibrate=calibrate)  # runs SOFollower.configure() as well
        self._write_gripper_protection()
        # A calibration run during connect changes the encoder span the jaw mapping uses.
        self.calibration = self.arm.calibration
        self.gate = self._make_gate()
        self._last_obs = None

    def calibrate(self) -> None:
        self.arm.calibrate()
        self.calibration = self.arm.calibration

    def configure(self) -> None:
        self.arm.configure()
        self._write_gripper_protection()

    def setup_motors(self) -> None:
        self.arm.setup_motors()

    def _write_gripper_protection(self) -> None:
        """Write the protection registers that differ from what SOFollower.configure() just
        wrote. They are EPROM registers: torque_disabled() also clears the servo's Lock, as
        LeRobot's configure does; registers equal to LeRobot's are not rewritten (EPROM wear,
        and the gripper goes limp while its torque is off)."""
        bus, cfg = self.arm.bus, self.config
        wanted = {
            "Max_Torque_Limit": (cfg.gripper_max_torque_limit, LEROBOT_MAX_TORQUE_LIMIT),
            "Protection_Current": (cfg.gripper_protection_current, LEROBOT_PROTECTION_CURRENT),
            "Overload_Torque": (cfg.gripper_overload_torque, LEROBOT_OVERLOAD_TORQUE),
        }
        changed = {name: value for name, (value, lerobot) in wanted.items() if value != lerobot}
        if not changed:
            return
        with bus.torque_disabled(GRIPPER):
            for name, value in changed.items():
                bus.write(name, GRIPPER, value)

    @check_if_not_connected
    def disconnect(self) -> None:
        self.arm.disconnect()

    # -- the tick ----------------------------------------------------------------------------
    @check_if_not_connected
    def get_observation(self) -> dict:
        try:
            obs = self.arm.get_observation()
        except ConnectionError:
            # Outside a grasp a dead bus is LeRobot's problem as usual; during one the jaw
            # holds and the gate counts the fault (and raises once there are too many).
            if not self.gate.active or self._last_obs is None:
                raise
            logger.warning("%s: position read failed during a grasp; holding the gripper", self)
            obs = None
        pos = self._plausible_pos(obs[GRIPPER_POS]) if obs is not None else None
        effort = self._read_effort()
        gap = self.jaw.gap_m(pos) if pos is not None else None
        self.gate.observe(pos, gap, effort)
        if obs is None:
            obs = dict(self._last_obs)
        self._last_obs = obs
        if self.config.telemetry_in_state:
            obs = {**obs, **self.gate.telemetry()}
        return obs

    def _read_effort(self) -> float | None:
        try:
            load = self.arm.bus.sync_read(
                "Present_Load", GRIPPER, num_retry=self.config.num_read_retries
            )[GRIPPER]
        except ConnectionError as e:
            logger.warning("%s: Present_Load read failed: %s", self, e)
            return None
        load = float(load)
        if not math.isfinite(load) or abs(load) > MAX_ABS_LOAD:
            logger.warning("%s: implausible Present_Load %r rejected", self, load)
            return None
        return self.config.effort_sign * load

    @staticmethod
    def _plausible_pos(pos: float) -> float | None:
        pos = float(pos)
        lo, hi = POS_PLAUSIBLE
        return pos if math.isfinite(pos) and lo <= pos <= hi else None

    @check_if_not_connected
    def send_action(self, action: dict) -> dict:
        action = dict(action)
        if GRIPPER_POS in action:
            goal = self.gate.command(_as_float(action[GRIPPER_POS]))
            if goal is None:
                del action[GRIPPER_POS]  # nothing safe to send yet: leave the servo's goal
            else:
                action[GRIPPER_POS] = goal
        sent = self.arm.send_action(action)
        if GRIPPER_POS in sent:
            self.gate.note_sent(float(sent[GRIPPER_POS]))
        return sent

    @property
    def telemetry(self) -> dict[str, float]:
        """The controller's latest telemetry, also when telemetry_in_state is false."""
        return self.gate.telemetry()


def _as_float(value) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None
