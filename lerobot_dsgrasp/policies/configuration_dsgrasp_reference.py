"""Config of the reference policy (`--policy.type=dsgrasp_reference`).

The scripted grasp (`lerobot_dsgrasp.teleop.script`) as a LeRobot policy: open loop, one
script tick per select_action() call since reset(), the same actions the `dsgrasp_scripted`
teleoperator sends. It has no weights; it exists so lerobot-eval can measure the controller
(grasp, damage) with a known, repeatable policy.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import FeatureType, PolicyFeature, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_dsgrasp.teleop.script import ACTION_KEYS, GraspScriptConfig

NAME = "dsgrasp_reference"


@PreTrainedConfig.register_subclass(NAME)
@dataclass(kw_only=True)
class DsgraspReferenceConfig(PreTrainedConfig, GraspScriptConfig):
    device: str | None = "cpu"
    push_to_hub: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        self._validate_script()
        # What it reads and sends, declared as a checkpoint declares them: lerobot-eval (0.7)
        # checks a policy's features against the env before it builds the policy.
        n = len(ACTION_KEYS)
        if not self.input_features:
            self.input_features = {OBS_STATE: PolicyFeature(FeatureType.STATE, (n,))}
        if not self.output_features:
            self.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (n,))}

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig()  # nothing to train; LeRobot's factories ask for one

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        action = self.action_feature
        if action is not None and tuple(action.shape) != (len(ACTION_KEYS),):
            raise ValueError(
                f"{NAME}: the action feature has shape {tuple(action.shape)}; expected "
                f"({len(ACTION_KEYS)},): {', '.join(ACTION_KEYS)}"
            )
