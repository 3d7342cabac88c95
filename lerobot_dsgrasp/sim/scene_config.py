"""What a grasp scene is built from: `SceneConfig` (the scene, compiled once) and
`ObjectParams` (the object of one trial), both validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_choice,
    require_in_range,
    require_int_in_range,
)

from .contact import CONTACT_SETTINGS, ContactSettings
from .draws import START_CLEARANCE_M
from .pads import FIXED_PAD, MOVING_PAD, PadSpec

ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
GRIPPER_JOINT = "gripper"
JOINTS = (*ARM_JOINTS, GRIPPER_JOINT)


@dataclass
class SceneConfig:
    """The scene; per-object quantities live in ObjectParams instead."""

    model_path: str | None = None  # None: the vendored Menagerie SO-101
    timestep_s: float = 0.002
    substeps: int = 10  # physics steps per control tick (50 Hz)
    # Friction settings by name (sim/contact.py CONTACT_SETTINGS): "paper" is the reproduction's
    # (impratio 200, a stiff friction reference); "realistic" follows MuJoCo's slip guidance.
    contact: str = "paper"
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
        require_choice("contact", self.contact, tuple(CONTACT_SETTINGS))
        require_in_range("timestep_s", self.timestep_s, 0.0, 0.1, "s")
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

    @property
    def contact_settings(self) -> ContactSettings:
        return CONTACT_SETTINGS[self.contact]

    @property
    def key(self) -> tuple:
        """What makes two configs compile to the same scene (a cache key)."""
        return tuple(getattr(self, f) for f in self.__dataclass_fields__)


OBJECT_SHAPES = ("cube", "bar")


@dataclass
class ObjectParams:
    """The object of one trial, SI units.

    `diameter_m` is its size along the grasp axis (D, the size the strain is relative to).
    A "cube" is D on every side; a "bar" is a box D x length_m x D lying on the table with its
    long side across the jaws (horizontal, perpendicular to the squeeze): Hookean along the
    grasp axis like the cube, and calibrated the same way (sim/contact.py).
    `start_clearance_m` is the gap between the object and the fixed pad at the start; a gap
    larger than the paper's 20 um means the moving pad pushes the object across the table
    before it reaches the fixed pad.
    """

    k_n_per_m: float
    diameter_m: float
    mass_kg: float = 0.05
    friction: float = 5.0
    table_friction: float = 0.0
    shape: str = "cube"
    length_m: float | None = None  # bar only: its long side (None: 1.6 D)
    start_clearance_m: float = START_CLEARANCE_M

    @property
    def size_m(self) -> tuple[float, float, float]:
        """Full extent (grasp axis, across the jaws, vertical)."""
        d = self.diameter_m
        if self.shape == "bar":
            return (d, self.length_m if self.length_m is not None else 1.6 * d, d)
        return (d, d, d)

    def __post_init__(self) -> None:
        check_types(self, ObjectParams)
        require_in_range("k_n_per_m", self.k_n_per_m, 0.0, 1e6, "N/m")
        require_in_range("diameter_m", self.diameter_m, 0.030, 0.050, "m, a cube side", False)
        require_in_range("mass_kg", self.mass_kg, 0.0, 1.0, "kg")
        require_in_range("friction", self.friction, 0.0, 100.0)
        require_in_range("table_friction", self.table_friction, 0.0, 100.0, "", False)
        require_in_range("start_clearance_m", self.start_clearance_m, 0.0, 0.03, "m", False)
        if self.shape not in OBJECT_SHAPES:
            raise ValueError(
                f"shape={self.shape!r} is invalid: expected one of " + ", ".join(OBJECT_SHAPES)
            )
        if self.length_m is not None and not (
            math.isfinite(self.length_m) and self.diameter_m <= self.length_m <= 0.15
        ):
            raise ValueError(
                f"length_m={self.length_m!r} is invalid: expected null or a length in "
                f"[diameter_m={self.diameter_m!r}, 0.15] m"
            )
