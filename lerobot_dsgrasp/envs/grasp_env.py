"""The simulated grasp-and-lift as a gymnasium env (`gym_dsgrasp_sim/GraspLift-v0`).

It drives the `so101_dsgrasp_sim` robot itself (one compiled scene per env, a fresh cube per
episode), so the gripper path is the robot's: every close goes through the GripperGate. See
`envs/config.py` for the episode and the success rule. The episode's last step reports
`info["metrics"]` (`METRICS`, all floats, flags as 0/1), which lerobot-eval stores per episode
in eval_info.json. When the last env of a process closes (lerobot-eval closes its envs at the
end of a task), it prints one line summing up the episodes the process ran (eval's own summary
shows pc_success; it prints the per-episode metrics only inside its raw per_task dump). Its
async workers (`--eval.use_async_envs=true`, the default) each print their own line.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_dsgrasp.control import FaultCode
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import is_damaged, longest_run_above

from .config import TASK_DESCRIPTION

logger = logging.getLogger(__name__)

ACTION_KEYS = tuple(f"{m}.pos" for m in tm.MOTORS)
FAULT_CODE = tm.FAULT_CODE  # reported by gates that classify faults; else dsgrasp.fault
# info["metrics"] of an episode's last step, in eval_info.json's per-episode "metrics"
METRICS = (
    "grasp",  # 1: the cube rose lift_success_mm for lift_hold_ticks ticks in a row
    "damage",  # 1: the true strain broke the damage rule
    "peak_true_strain_pct",
    "damage_run_ticks",  # the longest run of ticks above the damage line
    "epsilon_pct",  # the bound the controller held (its largest this episode)
    "fault_code",  # the first non-zero dsgrasp.fault_code of the episode (0: none)
    "n_faults",  # ticks with a rejected sample
    "contact",  # 1: the contact latch fired
    "max_cube_rise_mm",
    "object_diameter_mm",
    "relief_events",  # hold relief acts over the episode's grasps (control/relief.py)
)
# The envs of this process that are connected, and the metrics of the episodes finished by
# those that closed: the summary line waits for the last one (a vector env closes them in turn).
_PROCESS = {"open": 0, "finished": []}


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
        self._blank = None  # the camera's frame when offscreen rendering is unavailable
        self._seed: int | None = None
        self._finished: list[dict[str, float]] = []  # this env's finished episodes' metrics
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
            self._seed += 1  # no seed: the next cube of the same stream
        self.robot.new_episode(self._seed)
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
            metrics = {k: float(record[k]) for k in METRICS}
            info["metrics"] = metrics
            info["is_success"] = record["success"]
            reward = 1.0 if record["success"] else 0.0
            self._finished.append(metrics)
        return obs, reward, False, done, info

    def render(self):
        """The front camera's last frame (lerobot-eval 0.7 takes its videos from the
        observation's image instead)."""
        if self._last_image is not None:
            return self._last_image
        h, w = self.robot_config.camera_height, self.robot_config.camera_width
        return np.zeros((h, w, 3), np.uint8)

    def close(self):
        if self.robot is not None:
            _PROCESS["open"] -= 1
            _PROCESS["finished"].extend(self._finished)
            if _PROCESS["open"] == 0 and _PROCESS["finished"]:
                print(summary_line(_PROCESS["finished"], self.robot_config.controller))
                _PROCESS["finished"] = []
        self._finished = []
        if self.robot is not None and self.robot.is_connected:
            self.robot.disconnect()
        self.robot = None

    # -- internals ---------------------------------------------------------------------------
    def _connect(self) -> None:
        from lerobot_dsgrasp.robots import SO101DsgraspSim

        try:
            robot = SO101DsgraspSim(self.robot_config)
            # an env step is one control tick whatever the wall clock says (lerobot-eval has
            # no fps flag): the robot's "run the loop at 50 fps" notice does not apply
            robot.loop_rate.enabled = False
            robot.connect()
        except RuntimeError as e:
            if not self.robot_config.camera:
                raise
            # No offscreen GL here: the episodes still run, their frames blank.
            logger.warning("dsgrasp_sim: the camera cannot render (%s); its frames are blank", e)
            cfg = self.robot_config
            self._blank = np.zeros((cfg.camera_height, cfg.camera_width, 3), np.uint8)
            robot = SO101DsgraspSim(dataclasses.replace(cfg, camera=False))
            robot.loop_rate.enabled = False
            robot.connect()
        self.robot = robot
        _PROCESS["open"] += 1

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
            self._last_image = raw.get(self._camera_key, self._blank)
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


def summary_line(episodes: list[dict[str, float]], controller: str) -> str:
    """One line for a batch of finished episodes' metrics."""
    n = len(episodes)
    grasp = sum(e["grasp"] > 0.5 for e in episodes)
    damage = sum(e["damage"] > 0.5 for e in episodes)
    faulted = sum(e["fault_code"] != 0 for e in episodes)
    peak = max(e["peak_true_strain_pct"] for e in episodes)
    relief = int(sum(e["relief_events"] for e in episodes))
    return (
        f"dsgrasp_sim ({controller}): {n} episodes run, grasp {grasp}/{n}, damage {damage}/{n}, "
        f"peak true strain {peak:.2f} % (max), fault code set in {faulted}, relief acts {relief}; "
        "per episode: "
        "eval_info.json, per_task[].metrics.per_episode[].metrics"
    )
