from .config_so101_dsgrasp import SO101DsgraspConfig
from .so101_dsgrasp import SO101Dsgrasp

__all__ = ["SO101Dsgrasp", "SO101DsgraspConfig"]
