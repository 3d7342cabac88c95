"""LeRobot teleoperator types of this plugin: `dsgrasp_scripted`."""

from .config_scripted_grasp import ScriptedGraspTeleopConfig
from .scripted_grasp import ScriptedGraspTeleop

__all__ = ["ScriptedGraspTeleop", "ScriptedGraspTeleopConfig"]
