"""Opening a robot's telemetry sidecar (`lerobot_dsgrasp.gripper.sidecar`) at connect.

Both dsgrasp robots call `open_sidecar` when they connect and write one record per tick; the
manifest carries what the audit needs to read the ticks back without the robot: the robot
type and id, the full robot config (the controller's included), the jaw mapping (close
direction, closed position, units per metre), the package versions and the command line.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import sys
from importlib import metadata

from lerobot_dsgrasp.gripper.sidecar import SidecarWriter

logger = logging.getLogger(__name__)


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def encode_config(config) -> dict:
    """The robot config as plain JSON values (draccus, as LeRobot saves configs)."""
    import draccus

    try:
        return draccus.encode(config)
    except Exception:  # a field draccus cannot encode: fall back to a readable dump
        return {f.name: repr(getattr(config, f.name)) for f in dataclasses.fields(config)}


def open_sidecar(robot, jaw: dict, extra: dict | None = None) -> SidecarWriter | None:
    """The session writer of a connected robot, or None when telemetry_sidecar is false."""
    cfg = robot.config
    if not cfg.telemetry_sidecar:
        return None
    state_names = [k for k, v in robot.observation_features.items() if v is float]
    action_names = list(robot.action_features)
    manifest = {
        "config": encode_config(cfg),
        "controller": cfg.controller,
        "gripper_action_mode": cfg.gripper_action_mode,
        "telemetry_in_state": cfg.telemetry_in_state,
        "jaw": jaw,
        "versions": {
            "lerobot_robot_dsgrasp": _version("lerobot_robot_dsgrasp"),
            "lerobot": _version("lerobot"),
            "mujoco": _version("mujoco"),
        },
        "argv": list(sys.argv),
        # where a relative --dataset.root on that command line points, and where LeRobot puts
        # a dataset given only a repo_id: the audit's tie-break between identical sessions
        "cwd": os.getcwd(),
        "hf_lerobot_home": os.environ.get("HF_LEROBOT_HOME"),
        **(extra or {}),
    }
    writer = SidecarWriter(
        cfg.telemetry_dir,
        robot_type=robot.name,
        robot_id=cfg.id,
        state_names=state_names,
        action_names=action_names,
        manifest=manifest,
    )
    logger.info("%s: telemetry sidecar %s", robot, writer.path)
    return writer
