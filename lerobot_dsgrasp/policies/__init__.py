"""LeRobot policy types of this plugin: `dsgrasp_reference`, the grasp script as a policy.

Importing this package registers the config with LeRobot's PreTrainedConfig registry;
LeRobot's factories then find the policy class in the sibling `modeling_*` module and its
processors in `processor_*` by naming convention, so `lerobot-eval --policy.type=
dsgrasp_reference --env.type=dsgrasp_sim` runs it without any training.
"""

from .configuration_dsgrasp_reference import DsgraspReferenceConfig

__all__ = ["DsgraspReferenceConfig"]
