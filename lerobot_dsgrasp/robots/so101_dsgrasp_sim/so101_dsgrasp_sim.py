"""The simulated SO-101 with the epsilon-bounded gripper, as a LeRobot Robot.

Units are LeRobot's: arm joints in degrees (the model's joint angles; the zero of a real
arm's calibration is elsewhere, so real datasets replay with an offset), gripper 0-100 over
the model's gripper joint range (0 = the closed end). `get_observation` reads the scene;
`send_action` sets the goals and advances the physics one 20 ms control tick.

The scene is read and written through `SimBus`, which answers the registers the real arm's
bus does (Present_Position in these units, the gripper's Present_Load as the simulated
effort, its Present_Current as the drive's modelled current (sim/drive.py), its Status
register (no alarm is modelled: always 0), Goal_Position), so the same `BusGuard`
(robots/bus_guard.py) guards every read and write, and a test can inject bus faults into the
simulated arm as into the real one.
"""

from __future__ import annotations

import logging
import math
import time
from functools import cached_property

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.gate import GripperFaultError, GripperGate
from lerobot_dsgrasp.gripper.jaw import ENCODER_TICKS_PER_TURN
from lerobot_dsgrasp.sim import drive

from ..bus_guard import BusGuard
from ..holding_reads import HoldingReads
from ..loop_rate import LoopRateMonitor
from ..sidecar_session import open_sidecar
from .camera import SimCamera, choose_gl_backend
from .config_so101_dsgrasp_sim import SO101DsgraspSimConfig
from .sim_bus import ARM, GRIPPER, GRIPPER_POS, SimBus

choose_gl_backend()  # before anything imports mujoco: EGL offscreen where available

logger = logging.getLogger(__name__)

# A simulated effort beyond these is no reading (Feetech loads top out at 1000 units; the
# paper preset's motor current at a few amperes).
MAX_ABS_EFFORT = {"feetech": 1000.0, "paper": 10.0}


class SO101DsgraspSim(Robot):
    config_class = SO101DsgraspSimConfig
    name = "so101_dsgrasp_sim"
    # As the real robot (so101_dsgrasp.py): hold() below, the request recorded.
    supports_command_hold = True
    supports_position_hold = False
    record_sent_action = False

    def __init__(self, config: SO101DsgraspSimConfig):
        super().__init__(config)
        self.config = config
        self.scene = None
        self.cameras: dict[str, SimCamera] = {}
        if config.camera:
            self.cameras[config.camera_key] = SimCamera(
                config.camera_width,
                config.camera_height,
                config.camera_name,
                shadows=config.camera_shadows,
                meshes=config.camera_meshes,
                samples=config.camera_samples,
            )
        self._viewer = None
        # Placeholder slope until connect() reads the model's jaw; recomputed every tick.
        self.gate: GripperGate = config.make_gate(
            close_dir=-1.0, units_per_m=1.0 / 1.4e-3, closed_pos=0.0
        )
        self._ticks_per_unit: float | None = None  # the bus's goal grid (feetech preset)
        self.n_objects = 0  # cubes spawned so far
        self._releases_seen = 0
        self._next_tick_t: float | None = None
        self._sidecar = None
        self.bus = SimBus(self)
        self.guard = self._make_guard()
        self.holding = HoldingReads(self.guard)
        self.arm_hold = config.make_arm_hold(ARM)
        self.loop_rate = LoopRateMonitor(config.control_period_s, slow_only=True)

    def _make_guard(self) -> BusGuard:
        cfg = self.config
        return BusGuard(
            self.bus,
            tm.MOTORS,
            self.gate,
            max_consecutive_faults=cfg.max_consecutive_faults,
            max_relative_target=cfg.max_relative_target,
            plausible=lambda m, v: -5.0 <= v <= 105.0 if m == GRIPPER else abs(v) <= 200.0,
            max_abs_effort=MAX_ABS_EFFORT[cfg.effort_preset],
        )

    # -- features ----------------------------------------------------------------------------
    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        features: dict[str, type | tuple] = dict(tm.motor_features())
        if self.config.telemetry_in_state:
            features.update(tm.state_telemetry_features())  # never the ground truth
        if self.config.camera:
            cfg = self.config
            features[cfg.camera_key] = (cfg.camera_height, cfg.camera_width, 3)
        return features

    @cached_property
    def action_features(self) -> dict[str, type]:
        return tm.motor_features()

    # -- lifecycle ---------------------------------------------------------------------------
    @property
    def is_connected(self) -> bool:
        return self.scene is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        pass  # the model's joint ranges are its calibration

    def configure(self) -> None:
        pass

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        from lerobot_dsgrasp.sim.scene import GraspScene
        from lerobot_dsgrasp.sim.scene_config import SceneConfig

        cfg = self.config
        self.scene = scene = GraspScene(SceneConfig(model_path=cfg.model_path, contact=cfg.contact))
        m = scene.model
        lo, hi = m.jnt_range[m.joint("gripper").id]
        self._q_lo, self._q_span = float(lo), float(hi - lo)
        self._ticks_per_unit = None
        if cfg.effort_preset == "feetech":
            self._ticks_per_unit = self._q_span / 100.0 * ENCODER_TICKS_PER_TURN / (2 * math.pi)
            self.gate.goal_grid = (self._ticks_per_unit, 0.0)
        self.n_objects = 0
        self._releases_seen = self.gate.n_releases
        self.guard = self._make_guard()
        self._gripper_act = drive.gripper_actuator(scene)
        self._full_torque_nm = drive.full_torque_nm(scene, self._gripper_act)
        # read every tick (no round trip to save); the probe drops Present_Temperature
        self.holding = HoldingReads(
            self.guard, {"Present_Current": (1, 0), "Present_Temperature": (50, 0)}
        )
        self.loop_rate.reset()
        self._spawn()
        self.holding.probe()
        try:
            for cam in self.cameras.values():
                cam.connect(scene)
        except RuntimeError:
            self.scene = None  # not connected: a retry with a GL backend starts afresh
            raise
        if cfg.viewer:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(m, scene.data)
        self._next_tick_t = None
        self._sidecar = open_sidecar(
            self,
            jaw={
                "close_dir": -1.0,
                "closed_pos": 0.0,
                "units_per_m": self.gate.units_per_m,
                "note": "a hinge: units_per_m is recomputed every tick at the goal's opening",
            },
            extra={"scene": str(scene.model_path)},
        )
        logger.info("%s connected (MuJoCo scene %s)", self, scene.model_path)
        if cfg.guarantee_warning():
            logger.warning("%s: %s", self, cfg.guarantee_warning())

    @check_if_not_connected
    def disconnect(self) -> None:
        if self._sidecar is not None:
            self._sidecar.close()
            self._sidecar = None
        for cam in self.cameras.values():
            cam.disconnect()
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self.scene = None

    # -- objects -----------------------------------------------------------------------------
    def _spawn(self) -> None:
        """A fresh object between the open jaws, arm at the grasp pose (scene.reset)."""
        from lerobot_dsgrasp.sim.draws import START_CLEARANCE_M
        from lerobot_dsgrasp.sim.scene_config import ObjectParams

        cfg = self.config
        seed = int(np.random.SeedSequence([cfg.seed, self.n_objects]).generate_state(1)[0])
        sizes = cfg.object_diameters_mm
        diameter_mm = sizes[np.random.default_rng(seed).integers(len(sizes))]
        obj = ObjectParams(
            k_n_per_m=cfg.object_k_n_per_m,
            diameter_m=diameter_mm * 1e-3,
            mass_kg=cfg.object_mass_kg,
            friction=cfg.object_friction,
            table_friction=cfg.table_friction,
            shape=cfg.object_shape,
            length_m=None if cfg.object_length_mm is None else cfg.object_length_mm * 1e-3,
            start_clearance_m=START_CLEARANCE_M + cfg.object_push_mm * 1e-3,
        )
        self.scene.reset(
            obj,
            seed=seed,
            effort_preset=cfg.effort_preset,
            opening_m=max(cfg.respawn_opening_mm, 0.1) * 1e-3,
        )
        if cfg.match_controller_diameter and not self.gate.active:
            import dataclasses

            self.gate.replace_controller(
                dataclasses.replace(cfg.control, diameter_mm=float(diameter_mm))
            )
        self.n_objects += 1
        self.object_diameter_mm = float(diameter_mm)

    def _as_the_bus_writes(self, goal: float) -> float:
        """With the Feetech-like preset, the goal as LeRobot's bus writes it: truncated to a
        whole raw tick (4096 per turn over the joint range), toward the closed end."""
        if self._ticks_per_unit is None:
            return goal
        return math.floor(goal * self._ticks_per_unit) / self._ticks_per_unit

    # -- unit conversions --------------------------------------------------------------------
    def _units(self, q: float) -> float:
        return 100.0 * (q - self._q_lo) / self._q_span

    def _q(self, units: float) -> float:
        return self._q_lo + units / 100.0 * self._q_span

    # -- the tick ----------------------------------------------------------------------------
    @check_if_not_connected
    def get_observation(self) -> dict:
        scene = self.scene
        positions = self.guard.observe_positions()  # the last good ones if this read failed
        obs = {f"{m}.pos": v for m, v in positions.items()}
        fresh = not self.guard.positions_stale
        effort = self.guard.read_effort()
        torque = self.drive_torque_nm()
        self.holding.tick(drive.load_units(torque, self._full_torque_nm))  # the drive's load
        self.guard.read_status()
        # The jaw is a hinge: its gap-per-unit changes with the opening, so the velocity
        # command is converted at the slope where the goal now is.
        slope_m_per_rad = scene.jaw.slope(scene.gripper_goal_q)
        self.gate.units_per_m = 100.0 / self._q_span / max(slope_m_per_rad, 1e-4)
        try:
            self.gate.observe(
                positions[GRIPPER] if fresh else None, scene.gap_m if fresh else None, effort
            )
        except GripperFaultError:
            self.guard.abandon_tick()
            raise
        telemetry = self.telemetry
        if self.config.telemetry_in_state:
            for key in tm.state_telemetry_features():
                obs[key] = telemetry[key]
        if self._sidecar is not None:
            self._sidecar.observe(obs, telemetry)
        for key, cam in self.cameras.items():
            obs[key] = cam.read_latest()
        return obs

    @check_if_not_connected
    def send_action(self, action: dict) -> dict:
        if self._sidecar is not None:
            self._sidecar.act(action)
        self.loop_rate.tick()
        goals = {}
        for name in ARM:
            value = action.get(f"{name}.pos")
            if value is not None and math.isfinite(float(value)):
                goals[name] = float(value)
        if GRIPPER_POS in action:
            value = action[GRIPPER_POS]
            gripper_goal = self.guard.command(None if value is None else float(value))
            if self.gate.n_releases != self._releases_seen:
                # A release ends the grasp: the next one gets a fresh cube.
                self._releases_seen = self.gate.n_releases
                self._spawn()
            if gripper_goal is not None:
                goals[GRIPPER] = gripper_goal
        goals = self.arm_hold.follow(self.gate, goals)
        written = self.guard.write_goals(goals)
        self.arm_hold.note_written(written)
        self._advance()
        sent = {f"{name}.pos": math.degrees(self.scene.arm_goal[i]) for i, name in enumerate(ARM)}
        if GRIPPER in written:
            sent[GRIPPER_POS] = self._as_the_bus_writes(written[GRIPPER])
        return sent

    @check_if_not_connected
    def hold(self) -> None:
        """LeRobot's command hold: no action this tick. The arm keeps its goals and the gripper
        the controller's committed goal (BusGuard.hold); the world goes on for the tick, as it
        does for a real arm that holds."""
        self.loop_rate.tick()
        self.guard.hold()
        self._advance()

    def _advance(self) -> None:
        """One 20 ms control tick of physics, paced to real time if asked."""
        self.scene.step()
        if self._viewer is not None:
            self._viewer.sync()
        if self.config.realtime:
            self._pace()

    def drive_torque_nm(self) -> float:
        """The gripper drive's modelled torque now (sim/drive.py), squeezing positive."""
        return drive.drive_torque_nm(self.scene, self._gripper_act)

    def _pace(self) -> None:
        period = self.config.control_period_s
        now = time.perf_counter()
        if self._next_tick_t is None or now > self._next_tick_t + period:
            self._next_tick_t = now  # first tick, or we fell behind: do not try to catch up
        else:
            time.sleep(max(0.0, self._next_tick_t - now))
        self._next_tick_t += period

    def new_episode(self, seed: int | None = None) -> None:
        """Start afresh without reconnecting (the scene stays compiled): forget the grasp in
        progress, open the jaw and spawn a fresh cube at the arm's grasp pose; with a seed,
        cube i from now on uses the pair (seed, i), as after a connect with that seed."""
        if seed is not None:
            self.config.seed = int(seed)
            self.n_objects = 0
        self.gate.reset()
        self.arm_hold.reset()
        self._releases_seen = self.gate.n_releases
        self._spawn()
        # The goal now in force is the respawn opening, as after a connect.
        self.gate.note_sent(self._units(self.scene.gripper_goal_q))

    @property
    def telemetry(self) -> dict[str, float]:
        """Controller telemetry plus the simulator's ground truth (the sidecar's columns; the
        ground truth never goes into the observation)."""
        out = self.gate.telemetry()
        out[tm.POSITION_STALE] = 1.0 if self.guard.positions_stale else 0.0
        out[tm.BUS_FAULTS] = float(self.guard.n_faults)
        out.update(self.holding.telemetry())
        out.update(self.arm_hold.telemetry())
        if self.scene is not None:
            out[tm.TRUE_STRAIN] = float(self.scene.true_strain)
            out[tm.TRUE_FORCE] = float(self.scene.force_n)
        return out
