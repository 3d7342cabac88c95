"""The real SO-101 follower with the epsilon-bounded gripper.

Composes LeRobot's SOFollower (so its calibration files, bus (LeRobot's `SerialMotorsBus`, on
rustypot), connect/configure, cameras and disconnect are LeRobot's own) and adds, per tick, two
extra bus round trips: the gripper's signed Present_Load and its Status register (the servo's
alarms: overload and the rest), and on 6 ticks in 50 one more (Present_Current or
Present_Temperature, for the sidecar's holding load: robots/holding_reads.py). The gripper goal
of every action goes through the GripperGate. The tick's reads and writes are the ones
SOFollower makes (Present_Position, with max_relative_target again before the write,
Goal_Position), made here through `BusGuard` (robots/bus_guard.py) so that no fault of one of
them escapes, goes uncounted, or lets a closing gripper goal through; max_relative_target is
applied here too (the inner follower gets None), and never clips the gripper closed.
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
from lerobot_dsgrasp.gripper.gate import GripperFaultError, GripperGate

from ..bus_guard import PORT_ERRORS, BusGuard
from ..holding_reads import HoldingReads
from ..loop_rate import LoopRateMonitor
from ..sidecar_session import open_sidecar
from .config_so101_dsgrasp import (
    LEROBOT_MAX_TORQUE_LIMIT,
    LEROBOT_OVERLOAD_TORQUE,
    LEROBOT_PROTECTION_CURRENT,
    MAX_ABS_LOAD,
    MOTORS,
    SO101DsgraspConfig,
)

logger = logging.getLogger(__name__)

GRIPPER = "gripper"
GRIPPER_POS = "gripper.pos"
ARM = tuple(m for m in MOTORS if m != GRIPPER)
# LeRobot's 0-100 range is clamped at the calibration limits; a reading well outside is noise.
POS_PLAUSIBLE = (-5.0, 105.0)


class SO101Dsgrasp(Robot):
    config_class = SO101DsgraspConfig
    name = "so101_dsgrasp"
    # lerobot-rollout's hold (the policy has no action yet) is `hold()` below, not LeRobot's
    # position hold, which would resend the last action through the gripper's controller as a
    # fresh request.
    supports_command_hold = True
    supports_position_hold = False
    # The dataset's action stays the teleoperator's (or policy's) request, not the goal the
    # controller allowed: the audit replays the request through the controller and through
    # none; the allowed goal is in the telemetry (dsgrasp.gripper_goal). docs/lerobot.md.
    record_sent_action = False

    def __init__(self, config: SO101DsgraspConfig):
        self.config = config
        arm_fields = {f.name: getattr(config, f.name) for f in dataclasses.fields(SOFollowerConfig)}
        arm_fields["max_relative_target"] = None  # applied by BusGuard, gripper-aware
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
        self.loop_rate = LoopRateMonitor(config.control.control_period_s, slow_only=False)
        self._sidecar = None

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
        cfg = self.config
        arm_limit = 200.0 if cfg.use_degrees else 105.0  # degrees within +-180, or -100..100
        self.guard = BusGuard(
            self.arm.bus,
            MOTORS,
            gate,
            max_consecutive_faults=cfg.max_consecutive_faults,
            num_retry=cfg.num_read_retries,
            max_relative_target=cfg.max_relative_target,
            plausible=lambda m, v: (
                POS_PLAUSIBLE[0] <= v <= POS_PLAUSIBLE[1] if m == GRIPPER else abs(v) <= arm_limit
            ),
            max_abs_effort=MAX_ABS_LOAD,
        )
        self.holding = HoldingReads(self.guard)  # current 5 Hz, temperature 1 Hz
        self.arm_hold = cfg.make_arm_hold(ARM)
        return gate

    # -- features ----------------------------------------------------------------------------
    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        features = dict(self.arm.observation_features)
        if self.config.telemetry_in_state:
            features.update(tm.state_telemetry_features())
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
        self.holding.probe()  # which of Present_Current / _Temperature this bus offers
        self.loop_rate.reset()
        jaw = self.jaw
        self._sidecar = open_sidecar(
            self,
            jaw={
                "close_dir": jaw.close_dir,
                "closed_pos": jaw.closed_pos,
                "units_per_m": jaw.units_per_m,
                "m_per_unit": jaw.m_per_unit,
            },
        )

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
        """LeRobot's disconnect, except that a gripper holding an object keeps its torque
        (disable_torque_on_disconnect then applies to the other joints only): turning it off
        would drop the object. Send an open request first to release it."""
        if self._sidecar is not None:
            self._sidecar.close()
            self._sidecar = None
        if not (self.gate.holding and self.config.disable_torque_on_disconnect):
            self.arm.disconnect()
            return
        arm = [m for m in self.arm.bus.motors if m != GRIPPER]
        logger.warning(
            "%s disconnects with an object in the jaw: the gripper keeps its torque and its "
            "goal %s (the other joints go limp as disable_torque_on_disconnect asks); open it "
            "with any lerobot command, or power the arm off, to release the object",
            self,
            self.gate.goal_in_force,
        )
        try:
            self.arm.bus.disable_torque(arm, num_retry=5)
        except PORT_ERRORS as e:
            logger.warning("%s: could not turn the arm's torque off: %s", self, e)
        self.arm.bus.disconnect(disable_torque=False)
        for cam in self.arm.cameras.values():
            cam.disconnect()

    # -- the tick ----------------------------------------------------------------------------
    @check_if_not_connected
    def get_observation(self) -> dict:
        positions = self.guard.observe_positions()  # the last good ones if this read failed
        obs = {f"{m}.pos": v for m, v in positions.items()}
        pos = None if self.guard.positions_stale else positions[GRIPPER]
        effort = self.guard.read_effort()
        self.holding.tick(effort)  # |Present_Load|, and current / temperature when due
        if effort is not None:
            effort *= self.config.effort_sign
        self.guard.read_status()  # an alarm makes the tick faulty: no closing goal on it
        gap = self.jaw.gap_m(pos) if pos is not None else None
        try:
            self.gate.observe(pos, gap, effort)
        except GripperFaultError:
            self.guard.abandon_tick()
            raise
        obs.update(self._read_cameras())
        telemetry = self.telemetry
        if self.config.telemetry_in_state:
            obs.update({k: telemetry[k] for k in tm.state_telemetry_features()})
        if self._sidecar is not None:
            self._sidecar.observe(obs, telemetry)
        return obs

    def _read_cameras(self) -> dict:
        """As SOFollower.get_observation reads them (its bus read is BusGuard's here)."""
        out = {}
        for key, cam in self.arm.cameras.items():
            if getattr(cam, "use_rgb", True):
                out[key] = cam.read_latest()
            if getattr(cam, "use_depth", False):
                out[f"{key}_depth"] = cam.read_latest_depth()
        return out

    @check_if_not_connected
    def send_action(self, action: dict) -> dict:
        if self._sidecar is not None:
            self._sidecar.act(action)
        self.loop_rate.tick()
        goals = {}
        for key, value in action.items():
            motor = key.removesuffix(".pos")
            if motor == GRIPPER or motor not in MOTORS:
                continue
            v = _as_float(value)
            if v is None or not math.isfinite(v):
                # LeRobot's normalisation turns NaN into a joint limit: leave that joint's goal
                logger.warning(
                    "%s: %s=%r is not a goal; that joint keeps its goal", self, key, value
                )
                continue
            goals[motor] = v
        if GRIPPER_POS in action:
            goal = self.guard.command(_as_float(action[GRIPPER_POS]))
            if goal is not None:  # None: nothing safe to send yet, the servo keeps its goal
                goals[GRIPPER] = goal
        goals = self.arm_hold.follow(self.gate, goals)
        written = self.guard.write_goals(goals)
        self.arm_hold.note_written(written)
        return {f"{m}.pos": v for m, v in written.items()}

    @check_if_not_connected
    def hold(self) -> None:
        """LeRobot's command hold: no action this tick. The arm keeps its goals and the gripper
        the controller's committed goal (never closer; BusGuard.hold)."""
        self.loop_rate.tick()
        self.guard.hold()

    @property
    def telemetry(self) -> dict[str, float]:
        """The controller's latest telemetry, also when telemetry_in_state is false."""
        return {
            **self.gate.telemetry(),
            tm.POSITION_STALE: 1.0 if self.guard.positions_stale else 0.0,
            tm.BUS_FAULTS: float(self.guard.n_faults),
            **self.holding.telemetry(),
            **self.arm_hold.telemetry(),
        }


def _as_float(value) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None
