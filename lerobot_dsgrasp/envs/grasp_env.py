"""The simulated grasp-and-lift as a gymnasium env (`gym_dsgrasp_sim/GraspLift-v0`).

It drives the `so101_dsgrasp_sim` robot itself (one compiled scene per env, a fresh cube per
episode), so the gripper path is the robot's: every close goes through the GripperGate. See
`envs/config.py` for the episode, the success rule and the per-episode records.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_dsgrasp.control import FaultCode
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import is_damaged, longest_run_above

from .config import TASK_DESCRIPTION

logger = logging.getLogger(__name__)

ACTION_KEYS = tuple(f"{m}.pos" for m in tm.MOTORS)
# lerobot-eval passes this in reset(options=...) for a genuine new rollout (gymnasium's
# autoreset passes nothing); lerobot.envs.utils.NEW_ROLLOUT_OPTION.
NEW_ROLLOUT_OPTION = "lerobot_new_rollout"
FAULT_CODE = tm.FAULT_CODE  # reported by gates that classify faults; else dsgrasp.fault


class GraspLiftEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        robot,
        episode_length: int = 200,
        lift_success_mm: float = 30.0,
        lift_hold_ticks: int = 10,
        damage_strain_pct: float = 1.5,
        damage_ticks: int = 5,
        render_size: tuple[int, int] = (240, 320),
        episodes_file: str | None = None,
        render_mode: str = "rgb_array",
    ):
        super().__init__()
        self.robot_config = robot
        self.episode_length = int(episode_length)
        self._max_episode_steps = self.episode_length  # lerobot-eval reads it via env.call
        self.lift_success_m = lift_success_mm * 1e-3
        self.lift_hold_ticks = int(lift_hold_ticks)
        self.damage_strain = damage_strain_pct / 100.0
        self.damage_ticks = int(damage_ticks)
        self.render_size = tuple(render_size)
        self.episodes_file = Path(episodes_file) if episodes_file else None
        self.render_mode = render_mode
        self.task = TASK_DESCRIPTION
        self.task_description = TASK_DESCRIPTION
        cam = robot.camera_key if robot.camera else None
        self._camera_key = cam
        obs_spaces = {"agent_pos": spaces.Box(-np.inf, np.inf, (6,), np.float32)}
        if cam is not None:
            shape = (robot.camera_height, robot.camera_width, 3)
            obs_spaces["pixels"] = spaces.Dict({cam: spaces.Box(0, 255, shape, np.uint8)})
        self.observation_space = spaces.Dict(obs_spaces)
        low = np.array([-180.0] * 5 + [0.0], np.float32)
        high = np.array([180.0] * 5 + [100.0], np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self.robot = None
        self._render_cam = None
        self._render_failed = False
        self._seed: int | None = None
        self._episodes = 0
        self._log_episode = False
        self._reset_episode_stats()

    # -- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        first = self.robot is None
        if first:
            self._connect()
        if seed is not None:
            self._seed = int(seed)
        elif self._seed is None:
            self._seed = 0
        else:
            self._seed += 1  # an autoreset: the next cube of the same stream
        self.robot.new_episode(self._seed)
        # gymnasium's autoreset (no seed, no options) starts an episode lerobot-eval discards:
        # only genuine rollouts are recorded in the episodes file.
        self._log_episode = (
            first or seed is not None or bool((options or {}).get(NEW_ROLLOUT_OPTION))
        )
        self._reset_episode_stats()
        self._cube_z0 = float(self.robot.scene.object_pos[2])
        obs = self._observe()
        return obs, {"is_success": False}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (6,):
            raise ValueError(f"action has shape {a.shape}; expected (6,): {', '.join(ACTION_KEYS)}")
        self.robot.send_action({k: float(v) for k, v in zip(ACTION_KEYS, a, strict=True)})
        obs = self._observe()
        self._t += 1
        done = self._t >= self.episode_length
        info: dict = {"is_success": False}
        reward = 0.0
        if done:
            record = self._episode_record()
            info.update({k: v for k, v in record.items() if isinstance(v, (bool, int, float))})
            info["is_success"] = record["success"]
            reward = 1.0 if record["success"] else 0.0
            if self._log_episode:
                self._write(record)
                self._log_episode = False
        return obs, reward, False, done, info

    def render(self):
        if self._camera_key is not None and self._last_image is not None:
            return self._last_image
        h, w = self.render_size
        if self._render_cam is None and not self._render_failed:
            from lerobot_dsgrasp.robots.so101_dsgrasp_sim.camera import SimCamera

            cam = SimCamera(w, h, None)
            try:
                cam.connect(self.robot.scene)
                self._render_cam = cam
            except RuntimeError as e:
                self._render_failed = True
                logger.warning("dsgrasp_sim: rendering is off (%s); videos will be blank", e)
        if self._render_cam is None:
            return np.zeros((h, w, 3), np.uint8)
        return self._render_cam.read_latest()

    def close(self):
        if self._render_cam is not None:
            self._render_cam.disconnect()
            self._render_cam = None
        if self.robot is not None and self.robot.is_connected:
            self.robot.disconnect()
        self.robot = None

    # -- internals ---------------------------------------------------------------------------
    def _connect(self) -> None:
        from lerobot_dsgrasp.robots import SO101DsgraspSim

        self.robot = SO101DsgraspSim(self.robot_config)
        # an env step is one control tick whatever the wall clock says (lerobot-eval has no
        # fps flag): the robot's "run the loop at 50 fps" notice does not apply
        self.robot.loop_rate.enabled = False
        self.robot.connect()

    def _reset_episode_stats(self) -> None:
        self._t = 0
        self._true: list[float] = []
        self._rise_run = 0
        self._rise_best = 0
        self._max_rise = 0.0
        self._eps = 0.0
        self._fault_code = 0
        self._n_faults = 0
        self._contact = False
        self._relief = 0  # hold relief acts over the episode's grasps (control/relief.py)
        self._relief_seen = 0
        self._last_image = None

    def _observe(self) -> dict:
        robot = self.robot
        raw = robot.get_observation()
        tel = robot.telemetry
        self._true.append(float(tel[tm.TRUE_STRAIN]))
        self._eps = max(self._eps, float(tel[tm.EPSILON]))
        self._contact |= tel[tm.CONTACT] > 0.5
        acts = int(tel.get(tm.RELIEF_EVENTS, 0.0))  # per grasp: it restarts at each close
        self._relief += max(0, acts - self._relief_seen)
        self._relief_seen = acts
        faulted = tel[tm.FAULT] > 0.5
        self._n_faults += int(faulted)
        code = tel.get(FAULT_CODE)
        if code is not None and self._fault_code == 0 and code != 0 and math.isfinite(code):
            self._fault_code = int(code)
        elif code is None and faulted and self._fault_code == 0:
            self._fault_code = int(FaultCode.REJECTED_SAMPLE)
        rise = float(robot.scene.object_pos[2]) - self._cube_z0
        self._max_rise = max(self._max_rise, rise)
        self._rise_run = self._rise_run + 1 if rise >= self.lift_success_m else 0
        self._rise_best = max(self._rise_best, self._rise_run)
        obs = {"agent_pos": np.array([raw[k] for k in ACTION_KEYS], dtype=np.float32)}
        if self._camera_key is not None:
            self._last_image = raw[self._camera_key]
            obs["pixels"] = {self._camera_key: self._last_image}
        return obs

    def _episode_record(self) -> dict:
        true = np.asarray(self._true)
        damage = bool(is_damaged(true, self.damage_strain, self.damage_ticks))
        grasp = self._rise_best >= self.lift_hold_ticks
        cfg = self.robot.config
        return {
            "seed": self._seed,
            "success": bool(grasp and not damage),
            "grasp": bool(grasp),
            "damage": damage,
            "peak_true_strain_pct": float(true.max()) * 100.0,
            "damage_run_ticks": int(longest_run_above(true, self.damage_strain)),
            "epsilon_pct": self._eps * 100.0,
            "fault_code": int(self._fault_code),
            "n_faults": int(self._n_faults),
            "contact": bool(self._contact),
            "relief_events": int(self._relief),
            "max_cube_rise_mm": self._max_rise * 1e3,
            "controller": cfg.controller,
            "object_k_n_per_m": float(cfg.object_k_n_per_m),
            "object_diameter_mm": float(self.robot.object_diameter_mm),
            "episode_length": self.episode_length,
        }

    def _write(self, record: dict) -> None:
        self._episodes += 1
        if self.episodes_file is None:
            return
        line = {**record, "pid": os.getpid(), "time": time.strftime("%Y-%m-%dT%H:%M:%S")}
        with open(self.episodes_file, "a") as f:  # one short append per episode, any process
            f.write(json.dumps(line) + "\n")
