"""The gym package of `--env.type=dsgrasp_sim`, by LeRobot's convention: an env config's gym id
is `gym_<type>/<task>`, and LeRobot imports `gym_<type>` to register it in a process that has
not (an env worker process of lerobot-eval). Importing it registers
`gym_dsgrasp_sim/GraspLift-v0` (lerobot_dsgrasp/envs/config.py); nothing else lives here."""

import lerobot_dsgrasp.envs  # noqa: F401
