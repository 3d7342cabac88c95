"""What a grasp scene is built from: `SceneConfig` (the scene, compiled once) and
`ObjectParams` (the cube of one trial), both validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_in_range,
    require_int_in_range,
)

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
        check_types(self, SceneConfig)
        require_in_range("timestep_s", self.timestep_s, 0.0, 0.1, "s")
        require_in_range("impratio", self.impratio, 0.0, 1e4)
        require_in_range("contact_damping_s", self.contact_damping_s, 0.0, 1.0, "s")
        require_in_range("settle_s", self.settle_s, 0.0, 60.0, "s")
        require_int_in_range("substeps", self.substeps, 1, 1000)
        require_int_in_range("solver_iterations", self.solver_iterations, 1, 10000)
        # the SO-101 reaches about 0.4 m
        require_in_range("grasp_x_m", self.grasp_x_m, 0.0, 0.5, "m")
        require_in_range("grasp_z_m", self.grasp_z_m, -0.5, 0.5, "m")
        require_in_range("pitch_rad", self.pitch_rad, -math.pi, math.pi, "rad")
        check_finite(self, SceneConfig)
        if self.model_path is not None and not Path(self.model_path).is_file():
            raise ValueError(
                f"model_path={self.model_path!r} is not a file: expected an MJCF "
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
        check_types(self, ObjectParams)
        require_in_range("k_n_per_m", self.k_n_per_m, 0.0, 1e6, "N/m")
        require_in_range("diameter_m", self.diameter_m, 0.030, 0.050, "m, a cube side", False)
        require_in_range("mass_kg", self.mass_kg, 0.0, 1.0, "kg")
        require_in_range("friction", self.friction, 0.0, 100.0)
        require_in_range("table_friction", self.table_friction, 0.0, 100.0, "", False)
