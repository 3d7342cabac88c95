"""The reference policy: the grasp script, one tick per select_action() call.

One difference from the teleoperator: during the approach the gripper request is the jaw's own
observed position (`observation.state`'s gripper.pos), so the jaw stays where the env spawned it
(2 mm wider than the cube) instead of opening wide first, and the close starts from there as the
paper's trials start it (and as the matching `dsgrasp-sweep` cell does). A long free close would
give effort noise more ticks to open the controller's slow window early.
"""

from __future__ import annotations

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from lerobot_dsgrasp.teleop.script import ACTION_KEYS, GraspScript

from .configuration_dsgrasp_reference import NAME, DsgraspReferenceConfig

GRIPPER = ACTION_KEYS.index("gripper.pos")  # the env's state and action share this order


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
        phase, _ = self.script.phase_at(self.tick)
        act = self.script.action(self.tick)
        self.tick += 1
        row = torch.tensor([act[k] for k in ACTION_KEYS], dtype=torch.float32)
        out = row.expand(self._batch_size(batch), -1).clone()
        state = batch.get(OBS_STATE)
        if phase == "approach" and self.tick <= self.config.cycle_ticks and state is not None:
            out[:, GRIPPER] = state[:, GRIPPER].to(out.dtype).cpu()  # leave the jaw where it is
        return out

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
