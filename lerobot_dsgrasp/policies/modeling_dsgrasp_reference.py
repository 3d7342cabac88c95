"""The reference policy: the grasp script, one tick per select_action() call."""

from __future__ import annotations

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from lerobot_dsgrasp.teleop.script import ACTION_KEYS, GraspScript

from .configuration_dsgrasp_reference import NAME, DsgraspReferenceConfig


class DsgraspReferencePolicy(PreTrainedPolicy):
    config_class = DsgraspReferenceConfig
    name = NAME

    def __init__(self, config: DsgraspReferenceConfig, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.script = GraspScript(config)
        self.tick = 0

    def get_optim_params(self) -> list:
        return []

    def reset(self) -> None:
        """A new episode: the script starts over."""
        self.tick = 0

    @staticmethod
    def _batch_size(batch: dict) -> int:
        for value in batch.values():
            if isinstance(value, Tensor) and value.ndim >= 1:
                return int(value.shape[0])
        return 1

    def _action(self, batch: dict) -> Tensor:
        act = self.script.action(self.tick)
        self.tick += 1
        row = torch.tensor([act[k] for k in ACTION_KEYS], dtype=torch.float32)
        return row.expand(self._batch_size(batch), -1).clone()

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """(batch, 6) joint targets: the script's next tick, the same for every env."""
        return self._action(batch)

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        return self._action(batch).unsqueeze(1)

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict | None]:
        raise NotImplementedError(
            f"{NAME} is a script with no parameters: there is nothing to train. Evaluate it with "
            "lerobot-eval --policy.type=dsgrasp_reference --env.type=dsgrasp_sim"
        )
