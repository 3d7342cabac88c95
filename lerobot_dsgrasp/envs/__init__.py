"""Gymnasium environments of this plugin, for `lerobot-eval --env.type=dsgrasp_sim`.

Importing this package registers the `dsgrasp_sim` EnvConfig with LeRobot and the gym id
`gym_dsgrasp_sim/GraspLift-v0` (its entry point is `envs.grasp_env.GraspLiftEnv`, imported
only when an env is made: importing this package loads neither mujoco nor the robot).
"""

from .config import GYM_ID, DsgraspSimEnvConfig

__all__ = ["GYM_ID", "DsgraspSimEnvConfig"]
