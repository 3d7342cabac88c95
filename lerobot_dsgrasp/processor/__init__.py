"""LeRobot processor steps of this plugin: `dsgrasp_gripper`, the grasp controller as a
robot-action step (the same gripper gate the robots run, fed from the observation).

Importing this package registers the step with LeRobot's ProcessorStepRegistry.
"""

from .gripper_step import STEP_NAME, DsgraspGripperStep

__all__ = ["STEP_NAME", "DsgraspGripperStep"]
