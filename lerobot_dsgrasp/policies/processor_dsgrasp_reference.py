"""Pre/post processors of the reference policy: batching and device only (no statistics)."""

from __future__ import annotations

from lerobot.processor import (
    AddBatchDimensionProcessorStep,
    DeviceProcessorStep,
    RenameObservationsProcessorStep,
)
from lerobot.processor.factory import make_policy_processor_pipelines

from .configuration_dsgrasp_reference import DsgraspReferenceConfig


def make_dsgrasp_reference_pre_post_processors(config: DsgraspReferenceConfig, dataset_stats=None):
    return make_policy_processor_pipelines(
        input_steps=[
            RenameObservationsProcessorStep(rename_map={}),
            AddBatchDimensionProcessorStep(),
            DeviceProcessorStep(device=config.device),
        ],
        output_steps=[DeviceProcessorStep(device="cpu")],
    )
