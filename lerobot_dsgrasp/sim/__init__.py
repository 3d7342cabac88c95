"""MuJoCo simulation of the SO-101 grasp-and-lift (paper section 4.1)."""

from lerobot_dsgrasp.sim.trial import TrialConfig, TrialResult, run_trial

__all__ = ["TrialConfig", "TrialResult", "run_trial"]
