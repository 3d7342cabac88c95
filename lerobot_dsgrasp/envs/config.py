"""`--env.type=dsgrasp_sim`: the simulated grasp-and-lift as a LeRobot EnvConfig.

Each episode: a fresh cube (k, D drawn from 35 / 40 / 45 mm by the episode's seed) between
the open jaws of the simulated SO-101 at its grasp pose; the policy sends the six joint
targets (`<motor>.pos`, degrees, gripper 0-100) every 20 ms tick and every gripper close goes
through the robot's controller, exactly as on `so101_dsgrasp_sim`. Success is "lifted and not
damaged": the cube rose `lift_success_mm` above where it spawned for `lift_hold_ticks` ticks,
and the true strain never broke the paper's damage rule (> 1.5 % for >= 5 ticks).

The policy sees `observation.state` (the six joint positions) and, with `camera: true`,
`observation.images.front`; never the ground truth. Per episode, the env's final info holds
grasp, damage, peak true strain, the bound and the fault code, and the same record is
appended as one JSON line to `episodes_file`, by default `dsgrasp_episodes.jsonl` beside
lerobot-eval's own output (its eval_info.json keeps only reward, success and seed).

The defaults are what the controller's certificate covers: k = 4000 N/m >= k_min = 2000 N/m,
epsilon 1.5 % above the certified floor of every cube size at the default close (1.39 % at
35 mm: v_close 4 mm/s, a 0.2 mm/s slow window).
"""

from __future__ import annotations

import atexit
import inspect
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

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

TASK = "GraspLift-v0"
GYM_ID = f"gym_dsgrasp_sim/{TASK}"
EPISODES_FILE = "dsgrasp_episodes.jsonl"
TASK_DESCRIPTION = "grasp the cube and lift it"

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
    object_k_n_per_m: float = 4000.0
    object_diameter_mm: float | None = None  # None: drawn per episode from 35 / 40 / 45 mm
    object_mass_kg: float = 0.05
    object_friction: float = 5.0
    # Success: the cube rose this far above its spawn height, for this many ticks in a row.
    lift_success_mm: float = 30.0
    lift_hold_ticks: int = 10
    damage_strain_pct: float = 1.5
    damage_ticks: int = 5
    # An image observation (observation.images.front) for policies that need one.
    camera: bool = False
    camera_width: int = 128
    camera_height: int = 96
    # lerobot-eval renders videos of the first episodes: this view, whatever `camera` is.
    render_width: int = 320
    render_height: int = 240
    # The per-episode JSON lines; None: dsgrasp_episodes.jsonl beside lerobot-eval's output
    # (its --output_dir), else outputs/dsgrasp_eval/<time>/.
    episodes_file: str | None = None
    # The robot's telemetry sidecar, per env (off: eval's episodes are summarised above).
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
            "render_size": (self.render_height, self.render_width),
            "episodes_file": self.episodes_file,
        }

    def robot_config(self):
        from lerobot_dsgrasp.robots import SO101DsgraspSimConfig

        return SO101DsgraspSimConfig(
            id="dsgrasp_env",
            controller=self.controller,
            control=self.control,
            object_k_n_per_m=self.object_k_n_per_m,
            object_diameter_mm=self.object_diameter_mm,
            object_mass_kg=self.object_mass_kg,
            object_friction=self.object_friction,
            camera=self.camera,
            camera_width=self.camera_width,
            camera_height=self.camera_height,
            telemetry_sidecar=self.telemetry_sidecar,
        )

    def resolved_episodes_file(self) -> Path:
        if self.episodes_file:
            return Path(self.episodes_file).expanduser()
        out = _caller_output_dir(self)
        if out is None:
            out = Path("outputs/dsgrasp_eval") / time.strftime("%Y%m%d_%H%M%S")
        return Path(out) / EPISODES_FILE

    def create_envs(self, n_envs: int, use_async_envs: bool = False):
        path = self.resolved_episodes_file()
        path.parent.mkdir(parents=True, exist_ok=True)
        self.episodes_file = str(path)
        print(f"dsgrasp_sim: per-episode records go to {path}")
        start, path = _count_lines(path), path.resolve()  # eval may change directory
        # the last line lerobot-eval prints: this run's episodes, from the records every env
        # (any process) appended; independent of what eval's own info keeps
        atexit.register(lambda: print(episodes_summary(_read_records(path, start), path)))
        return super().create_envs(n_envs=n_envs, use_async_envs=use_async_envs)


def episodes_summary(records: list[dict], path: Path) -> str:
    """One line: grasps, damage, the peak true strain, relief acts, over the run's episodes."""
    if not records:
        return f"dsgrasp_sim: no episode finished (records: {path})"
    n = len(records)
    peak = max(float(r.get("peak_true_strain_pct", 0.0)) for r in records)
    eps = max(float(r.get("epsilon_pct", 0.0)) for r in records)
    return (
        f"dsgrasp_sim: {n} episode(s): grasp {sum(bool(r.get('grasp')) for r in records)}/{n}, "
        f"damage {sum(bool(r.get('damage')) for r in records)}/{n}, peak true strain "
        f"{peak:.2f} % (epsilon {eps:.2f} %), relief acts "
        f"{sum(int(r.get('relief_events', 0)) for r in records)} (records: {path})"
    )


def _count_lines(path: Path) -> int:
    return sum(1 for _ in open(path)) if path.exists() else 0


def _read_records(path: Path, skip: int) -> list[dict]:
    if not path.exists():
        return []
    with open(path) as f:
        lines = f.readlines()[skip:]
    return [json.loads(line) for line in lines if line.strip()]


def _caller_output_dir(env_cfg: EnvConfig) -> Path | None:
    """The output_dir of the pipeline config (lerobot-eval's EvalPipelineConfig, or
    lerobot-train's) that holds this env config, found on the call stack: the side file then
    lands beside eval_info.json without a second flag."""
    frame = inspect.currentframe()
    while frame is not None:
        cfg = frame.f_locals.get("cfg")
        if getattr(cfg, "env", None) is env_cfg and getattr(cfg, "output_dir", None):
            return Path(cfg.output_dir)
        frame = frame.f_back
    return None
