"""LeRobot robot types: `so101_dsgrasp` (real SO-101 follower) and `so101_dsgrasp_sim`.

Importing this package registers both config types with LeRobot's RobotConfig registry;
`make_robot_from_config` then finds each robot class beside its config (name minus Config).
"""

from .so101_dsgrasp import SO101Dsgrasp, SO101DsgraspConfig
from .so101_dsgrasp_sim import SO101DsgraspSim, SO101DsgraspSimConfig

__all__ = ["SO101Dsgrasp", "SO101DsgraspConfig", "SO101DsgraspSim", "SO101DsgraspSimConfig"]
