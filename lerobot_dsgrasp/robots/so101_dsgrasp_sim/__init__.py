from .config_so101_dsgrasp_sim import SO101DsgraspSimConfig
from .so101_dsgrasp_sim import SO101DsgraspSim

__all__ = ["SO101DsgraspSim", "SO101DsgraspSimConfig"]
