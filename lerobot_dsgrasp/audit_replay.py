"""Replay audit: a dataset's recorded gripper commands replayed onto so101_dsgrasp_sim.

Any SO-101 dataset (also a plain so101_follower one, without effort telemetry) has an
`action` column of joint goals. Replayed onto the simulated arm holding a chosen object
(k, D), once with the controller off (the commands as recorded) and once on, the simulation's
ground truth says what strain each would have caused.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_dsgrasp.control.validation import require_positive


@dataclass
class ReplayConfig:
    enabled: bool = False
    k_n_per_m: float = 2000.0  # the object's stiffness (a ripe tomato is soft)
    diameter_mm: float = 40.0
    controller: str = "strain"  # the "on" run's controller (strain | fixed_low | fixed_high)

    def __post_init__(self) -> None:
        require_positive("replay.k_n_per_m", self.k_n_per_m, "N/m")
        require_positive("replay.diameter_mm", self.diameter_mm, "mm")


def run_replay_audit(cfg) -> int:
    from lerobot_dsgrasp.audit_dataset import DatasetError

    raise DatasetError("the replay audit needs the so101_dsgrasp_sim robot, not available yet")
