"""Discovery shim. LeRobot's register_third_party_plugins() imports every installed
distribution whose name starts with `lerobot_robot_` as a module of that name; importing the
robots, the teleoperator, the processor step, the environment and the policy here registers
their types (so101_dsgrasp, so101_dsgrasp_sim, dsgrasp_scripted, dsgrasp_gripper, the env
dsgrasp_sim, the policy dsgrasp_reference) with no extra flags. Nothing here imports mujoco."""

import lerobot_dsgrasp.envs  # noqa: F401
import lerobot_dsgrasp.policies  # noqa: F401
import lerobot_dsgrasp.processor  # noqa: F401
import lerobot_dsgrasp.robots  # noqa: F401  (it picks the headless GL backend)
import lerobot_dsgrasp.teleop  # noqa: F401
