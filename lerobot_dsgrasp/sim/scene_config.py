"""What a grasp scene is built from: `SceneConfig` (the scene, compiled once) and
`ObjectParams` (the cube of one trial), both validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from .pads import FIXED_PAD, MOVING_PAD, PadSpec

ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
GRIPPER_JOINT = "gripper"
JOINTS = (*ARM_JOINTS, GRIPPER_JOINT)


@dataclass
class SceneConfig:
    """The scene; per-object quantities live in ObjectParams instead."""

    model_path: str | None = None  # None: Menagerie SO-101 from so101-nexus
    timestep_s: float = 0.002
    substeps: int = 10  # physics steps per control tick (50 Hz)
    impratio: float = 200.0  # friction creep of a squeezed cube scales with 1 / impratio
    solver_iterations: int = 50
    # Where the cube sits: grasp centre in the arm's vertical plane and the gripper's pitch.
    grasp_x_m: float = 0.24
    grasp_z_m: float = 0.045
    pitch_rad: float = -0.6
    fixed_pad: PadSpec = FIXED_PAD
    moving_pad: PadSpec = MOVING_PAD
    contact_damping_s: float = 0.001
    arm_collisions: bool = False  # the stock arm geometry never meets the cube either way
    settle_s: float = 0.3  # arm settles under gravity before the cube is placed

    def __post_init__(self) -> None:
        for name in ("timestep_s", "impratio", "contact_damping_s", "settle_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"SceneConfig.{name}={value!r} is invalid; expected > 0")
        for name in ("substeps", "solver_iterations"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"SceneConfig.{name}={value!r} is invalid; expected int >= 1")
        if self.model_path is not None and not Path(self.model_path).is_file():
            raise ValueError(
                f"SceneConfig.model_path={self.model_path!r} is not a file; expected an MJCF "
                "of the SO-101 (joints " + ", ".join(JOINTS) + "), or None for Menagerie's"
            )

    @property
    def control_period_s(self) -> float:
        return self.timestep_s * self.substeps


@dataclass
class ObjectParams:
    """The cube of one trial, SI units."""

    k_n_per_m: float
    diameter_m: float
    mass_kg: float = 0.05
    friction: float = 5.0
    table_friction: float = 0.0

    def __post_init__(self) -> None:
        checks = {
            "k_n_per_m": self.k_n_per_m > 0,
            "diameter_m": 0.030 <= self.diameter_m <= 0.050,
            "mass_kg": 0.0 < self.mass_kg <= 1.0,
            "friction": self.friction > 0,
            "table_friction": self.table_friction >= 0,
        }
        accepted = {
            "k_n_per_m": "> 0 N/m",
            "diameter_m": "a cube side in [0.030, 0.050] m",
            "mass_kg": "(0, 1] kg",
            "friction": "> 0",
            "table_friction": ">= 0",
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(
                    f"ObjectParams.{name}={value!r} is invalid; accepted: {accepted[name]}"
                )
