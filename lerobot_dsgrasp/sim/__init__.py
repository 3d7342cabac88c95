"""MuJoCo simulation of the SO-101 grasp-and-lift (paper section 4.1), and the analytic plant.

`GraspScene` is the scene both the trial runner and the simulated LeRobot robot drive;
`run_trial` is one grasp-and-lift trial of the paper's study. `plant.HookeanPlant` is the
analytic jaw-and-object plant (pure numpy) and `trajectory.min_jerk` the lift's timing.

The names below are imported on first use, so `lerobot_dsgrasp.sim.plant`,
`.trajectory`, `.metrics` or `.trial_config` load without MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lerobot_dsgrasp.sim.scene import GraspScene
    from lerobot_dsgrasp.sim.scene_config import ObjectParams, SceneConfig
    from lerobot_dsgrasp.sim.trial import TrialResult, run_trial
    from lerobot_dsgrasp.sim.trial_config import TrialConfig

_HOME = {
    "GraspScene": "scene",
    "ObjectParams": "scene_config",
    "SceneConfig": "scene_config",
    "TrialConfig": "trial_config",
    "TrialResult": "trial",
    "run_trial": "trial",
}

__all__ = ["GraspScene", "ObjectParams", "SceneConfig", "TrialConfig", "TrialResult", "run_trial"]


def __getattr__(name: str):
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{home}"), name)
