"""Discovery shim. LeRobot's register_third_party_plugins() imports every installed
distribution whose name starts with `lerobot_robot_` as a module of that name; importing the
robots, the teleoperator and the processor step here registers their types (so101_dsgrasp,
so101_dsgrasp_sim, dsgrasp_scripted, dsgrasp_gripper) with no extra flags."""

import lerobot_dsgrasp.processor  # noqa: F401
import lerobot_dsgrasp.robots  # noqa: F401
import lerobot_dsgrasp.teleop  # noqa: F401
