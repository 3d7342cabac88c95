"""`dsgrasp-audit`: what a recorded dataset's gripper did, grasp by grasp.

- `dataset`: read a local LeRobot dataset back, offline, as per-episode named columns;
- `telemetry`: align each episode to the robot's telemetry sidecar (or read it from the state);
- `episode`: the per-grasp audit from the controller's own telemetry (`GraspAudit`);
- `whatif`: re-estimate a recorded grasp under other controller settings (open loop);
- `replay`: replay any SO-101 dataset onto the simulated arm, controller off and on;
- `report`: tables, JSON and plots of the audits.

The names below are `episode`'s, importable from here as from the module
`lerobot_dsgrasp.audit` this package replaced.
"""

from .episode import (
    POS,
    REQUIRED_KEYS,
    AuditSettings,
    GraspAudit,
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
    "POS",
    "REQUIRED_KEYS",
    "AuditSettings",
    "GraspAudit",
    "audit_episode",
    "audit_grasp",
    "close_direction",
    "closing_ticks",
    "grasp_segments",
    "missing_keys",
    "require_telemetry",
    "warmup_at_rest",
]
