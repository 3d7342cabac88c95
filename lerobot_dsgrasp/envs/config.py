"""`--env.type=dsgrasp_sim`: the simulated grasp-and-lift as a LeRobot EnvConfig.

Each episode: a fresh cube (k, D drawn from 35 / 40 / 45 mm by the episode's seed) between
the open jaws of the simulated SO-101 at its grasp pose; the policy sends the six joint
targets (`<motor>.pos`, degrees, gripper 0-100) every 20 ms tick and every gripper close goes
through the robot's controller, exactly as on `so101_dsgrasp_sim`. Success is "lifted and not
damaged": the cube rose `lift_success_mm` above where it spawned for `lift_hold_ticks` ticks,
and the true strain never broke the paper's damage rule (> 1.5 % for >= 5 ticks).

The policy sees `observation.state` (the six joint positions) and `observation.images.front`
(the robot's simulated camera; `camera: false` leaves it out, but lerobot-eval 0.7 takes its
videos from that image and refuses an env without one); never the ground truth. LeRobot
builds the envs from `sim_settings()` (a gymnasium env, absolute joint targets: control mode
"position"). Per episode, the final step's `info["metrics"]` holds grasp, damage, peak true
strain, the bound
and the fault code (envs/grasp_env.py `METRICS`), which lerobot-eval keeps per episode in its
eval_info.json.

The defaults are what the controller's certificate covers: k = 4000 N/m >= k_min = 2000 N/m,
epsilon 1.5 % above the certified floor of every cube size at the default close (1.39 % at
35 mm: v_close 4 mm/s, a 0.2 mm/s slow window).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.validation import (
    require_choice,
    require_in_range,
    require_int_at_least,
    require_positive,
)
from lerobot_dsgrasp.gripper.gate import CONTROLLERS
from lerobot_dsgrasp.gripper.telemetry import MOTORS

TASK = "GraspLift-v0"
GYM_ID = f"gym_dsgrasp_sim/{TASK}"
TASK_DESCRIPTION = "grasp the cube and lift it"
# observation.state and the action: the robot's six joint targets, in its units
JOINT_NAMES = tuple(f"{m}.pos" for m in MOTORS)

if GYM_ID not in gym.registry:
    gym.register(id=GYM_ID, entry_point="lerobot_dsgrasp.envs.grasp_env:GraspLiftEnv")


@EnvConfig.register_subclass("dsgrasp_sim")
@dataclass
class DsgraspSimEnvConfig(EnvConfig):
    task: str | None = TASK
    fps: int = 50
    # 4 s at 50 Hz: the reference script (3.4 s) and an idle open tail.
    episode_length: int = 200
    # Who owns the gripper, and its settings (the simulation preset, amperes).
    controller: str = "strain"
    control: ControllerConfig = field(default_factory=ControllerConfig)
    # The robot's arm hold (gripper/arm_hold.py): the arm goes back while relief reads a load.
    arm_hold: bool = True
    object_k_n_per_m: float = 4000.0
    object_diameter_mm: float | None = None  # None: drawn per episode from 35 / 40 / 45 mm
    object_mass_kg: float = 0.05
    object_friction: float = 5.0
    # Success: the cube rose this far above its spawn height, for this many ticks in a row.
    lift_success_mm: float = 30.0
    lift_hold_ticks: int = 10
    damage_strain_pct: float = 1.5
    damage_ticks: int = 5
    # The image observation (observation.images.front): lerobot-eval's videos are made of it.
    camera: bool = True
    camera_width: int = 128
    camera_height: int = 96
    # The robot's telemetry sidecar, per env (off: eval_info.json has each episode's metrics).
    telemetry_sidecar: bool = False
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        require_int_at_least("episode_length", self.episode_length, 1)
        require_choice("controller", self.controller, CONTROLLERS)
        require_positive("object_k_n_per_m", self.object_k_n_per_m, "N/m")
        if self.object_diameter_mm is not None:
            require_in_range("object_diameter_mm", self.object_diameter_mm, 30.0, 50.0, "mm", False)
        require_positive("lift_success_mm", self.lift_success_mm, "mm")
        require_int_at_least("lift_hold_ticks", self.lift_hold_ticks, 1)
        require_positive("damage_strain_pct", self.damage_strain_pct, "%")
        require_int_at_least("damage_ticks", self.damage_ticks, 1)
        if self.fps != 50:
            raise ValueError(
                f"fps={self.fps!r} is invalid: expected 50 (one step is one 20 ms control tick)"
            )
        if not self.features:
            self.features = {
                ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(6,)),
                "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(6,)),
            }
            if self.camera:
                self.features["pixels/front"] = PolicyFeature(
                    type=FeatureType.VISUAL, shape=(self.camera_height, self.camera_width, 3)
                )
        if not self.features_map:
            self.features_map = {
                ACTION: ACTION,
                "agent_pos": OBS_STATE,
                "pixels/front": f"{OBS_IMAGES}.front",
            }
        # Build the robot config now: a bad field fails here, named.
        self.robot_config()

    @property
    def gym_kwargs(self) -> dict:
        return {
            "robot": self.robot_config(),
            "episode_length": self.episode_length,
            "lift_success_mm": self.lift_success_mm,
            "lift_hold_ticks": self.lift_hold_ticks,
            "damage_strain_pct": self.damage_strain_pct,
            "damage_ticks": self.damage_ticks,
        }

    def sim_settings(self) -> dict[str, Any]:
        """LeRobot's gymnasium settings (gym_id, gym_kwargs) with this env's control: absolute
        joint targets (`<motor>.pos`, the robot's units), not the default "delta"."""
        return {
            **super().sim_settings(),
            "control_mode": "position",
            "semantics": f"{self.type}-position-v1",
            "state_names": JOINT_NAMES,
            "action_names": JOINT_NAMES,
            "robot_type": "so101_dsgrasp_sim",
        }

    def robot_config(self):
        from lerobot_dsgrasp.robots import SO101DsgraspSimConfig

        return SO101DsgraspSimConfig(
            id="dsgrasp_env",
            controller=self.controller,
            control=self.control,
            arm_hold=self.arm_hold,
            object_k_n_per_m=self.object_k_n_per_m,
            object_diameter_mm=self.object_diameter_mm,
            object_mass_kg=self.object_mass_kg,
            object_friction=self.object_friction,
            camera=self.camera,
            camera_width=self.camera_width,
            camera_height=self.camera_height,
            telemetry_sidecar=self.telemetry_sidecar,
        )
