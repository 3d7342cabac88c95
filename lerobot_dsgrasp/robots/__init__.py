"""LeRobot robot types: `so101_dsgrasp` (real SO-101 follower) and `so101_dsgrasp_sim`.

Importing this package registers both config types with LeRobot's RobotConfig registry;
`make_robot_from_config` then finds each robot class beside its config (name minus Config).
It also routes their config errors through `config_errors`, so a refused value is reported
by its full field path as the last line of any lerobot-* command.
"""

from . import config_errors
from .so101_dsgrasp import SO101Dsgrasp, SO101DsgraspConfig
from .so101_dsgrasp_sim import SO101DsgraspSim, SO101DsgraspSimConfig

config_errors.install()

__all__ = ["SO101Dsgrasp", "SO101DsgraspConfig", "SO101DsgraspSim", "SO101DsgraspSimConfig"]
