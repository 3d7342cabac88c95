"""MuJoCo simulation of the SO-101 grasp-and-lift (paper section 4.1).

`GraspScene` is the scene both the trial runner and the simulated LeRobot robot drive;
`run_trial` is one grasp-and-lift trial of the paper's study.
"""

from lerobot_dsgrasp.sim.scene import GraspScene, ObjectParams, SceneConfig
from lerobot_dsgrasp.sim.trial import TrialConfig, TrialResult, run_trial

__all__ = ["GraspScene", "ObjectParams", "SceneConfig", "TrialConfig", "TrialResult", "run_trial"]
