"""`dsgrasp-audit`: what a recorded dataset's gripper did, grasp by grasp.

- `dataset`: read a local LeRobot dataset back, offline, as per-episode named columns;
- `telemetry`: align each episode to the robot's telemetry sidecar (or read it from the state);
- `recorded`: what the recording says about its robot (jaw mapping, controller, object);
- `episode`: the per-grasp audit from the controller's own telemetry (`GraspAudit`), and
  `checks`: each grasp's checks and its verdict (held / broken / external load / no grasp);
- `sessions`: sidecar sessions without a dataset (lerobot-eval, lerobot-teleoperate) as traces;
- `whatif`: re-estimate a recorded grasp under other controller settings (open loop);
- `replay`: replay any SO-101 dataset onto the simulated arm, controller off and on;
- `report`: tables, JSON and plots of the audits.

The names below are `episode`'s, importable from here as from the module
`lerobot_dsgrasp.audit` this package replaced.
"""

from .episode import (
    BROKEN,
    HELD,
    NO_GRASP,
    POS,
    REQUIRED_KEYS,
    AuditSettings,
    GraspAudit,
    audit_dataset,
    audit_episode,
    audit_grasp,
    close_direction,
    closing_ticks,
    grasp_segments,
    missing_keys,
    require_telemetry,
    warmup_at_rest,
)

__all__ = [
    "BROKEN",
    "HELD",
    "NO_GRASP",
    "POS",
    "REQUIRED_KEYS",
    "AuditSettings",
    "GraspAudit",
    "audit_dataset",
    "audit_episode",
    "audit_grasp",
    "close_direction",
    "closing_ticks",
    "grasp_segments",
    "missing_keys",
    "require_telemetry",
    "warmup_at_rest",
]
