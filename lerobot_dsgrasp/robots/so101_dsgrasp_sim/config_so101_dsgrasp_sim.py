"""Config of the simulated SO-101 (`--robot.type=so101_dsgrasp_sim`): the MuJoCo grasp scene
of lerobot_dsgrasp.sim behind the same observation/action interface as the real robot.

Each grasp gets a fresh cube: on every release (an open request ending a grasp) the scene is
reset with a new object drawn from these parameters and the next per-grasp seed, so a
multi-episode recording is a series of independent grasps. Run it at 50 Hz
(`--dataset.fps=50`): one action advances the physics by one 20 ms control tick.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

from lerobot.robots.config import RobotConfig

from lerobot_dsgrasp.control.validation import (
    below_floor_message,
    check_finite,
    check_types,
    require_choice,
    require_in_range,
    require_int_at_least,
    require_int_in_range,
)
from lerobot_dsgrasp.gripper.calibration import check_units
from lerobot_dsgrasp.gripper.config import DsgraspGripperConfig
from lerobot_dsgrasp.gripper.gate import build_controller
from lerobot_dsgrasp.sim.contact import CONTACT_SETTINGS
from lerobot_dsgrasp.sim.effort import get_preset

from ..so101_dsgrasp.config_so101_dsgrasp import check_max_relative_target

OBJECT_SHAPES = ("cube", "bar")

EFFORT_PRESETS = ("paper", "feetech")
# Drawn per grasp when object_diameter_mm is None (paper 4.1).
PAPER_DIAMETERS_MM = (35.0, 40.0, 45.0)
# Gripper position (0-100 over the joint range) just past the parallel pad opening, where the
# scene always makes contact: 36 opens a few mm wider than any cube it spawns.
SIM_OPEN_POS = 36.0
FEETECH_GOAL_TICK_MM = 0.115


@RobotConfig.register_subclass("so101_dsgrasp_sim")
@dataclass(kw_only=True)
class SO101DsgraspSimConfig(RobotConfig, DsgraspGripperConfig):
    open_pos: float = SIM_OPEN_POS
    # -- the object, respawned per grasp --
    object_k_n_per_m: float = 4000.0
    object_diameter_mm: float | None = 40.0  # None: drawn per grasp from 35 / 40 / 45 mm
    object_mass_kg: float = 0.05
    object_friction: float = 5.0
    table_friction: float = 0.0  # the scene's default: see lerobot_dsgrasp.sim.scene
    # "cube", or "bar": a D x object_length_mm x D box across the jaws (None: 1.6 D)
    object_shape: str = "cube"
    object_length_mm: float | None = None
    # The respawned object starts this far from the fixed pad (plus 20 um), so the moving pad
    # pushes it that far across the table first; must stay below respawn_opening_mm.
    object_push_mm: float = 0.0
    # Friction settings of the scene by name (lerobot_dsgrasp.sim.contact): "paper" (the
    # reproduction's) or "realistic" (MuJoCo's slip guidance; docs/results.md).
    contact: str = "paper"
    # Seed of the first grasp; grasp i uses the pair (seed, i): effort noise and drawn size.
    seed: int = 0
    # Effort model: "paper" (amperes, sigma 0.003 A) matches the default `control`;
    # "feetech" (Present_Load units) needs control.alpha / detector.threshold to match.
    effort_preset: str = "paper"
    # Give the controller each cube's true D, as the paper's trials do; false keeps
    # control.diameter_mm (a deliberate mismatch, or "auto").
    match_controller_diameter: bool = True
    # A respawned cube sits between jaws this much wider than it.
    respawn_opening_mm: float = 2.0
    # None: the Menagerie SO-101 shipped with this package; else an MJCF of the same arm.
    model_path: str | None = None
    # Sleep so the simulation never runs ahead of the wall clock (lerobot-record and
    # lerobot-teleoperate pace their loops already; this is for plain scripts).
    realtime: bool = False
    # Open MuJoCo's passive viewer (needs a display).
    viewer: bool = False
    # Add a rendered RGB image to the observation. Rendering is offscreen: MUJOCO_GL=egl is
    # chosen by itself where Mesa's EGL is installed (else osmesa); set MUJOCO_GL to override.
    camera: bool = False
    camera_key: str = "front"
    camera_width: int = 128
    camera_height: int = 96
    camera_name: str | None = None  # a camera of the model; None: a free camera on the grasp
    # What the camera draws. Shadows and multisampling (MSAA samples) cost render time; the
    # arm's visual meshes (348 k triangles) cost tens of ms a frame without a GPU, so by default
    # its collision primitives stand in for them (see benchmarks/bench_robot.py).
    camera_shadows: bool = False
    camera_meshes: bool = False
    camera_samples: int = 0
    # As the so101_follower field: clip each goal to this step around the present position
    # (degrees for the arm, 0-100 units for the gripper); the gripper is never clipped closed.
    max_relative_target: float | dict[str, float] | None = None

    def __post_init__(self) -> None:
        check_types(self)
        if isinstance(self.calibration_dir, str):  # LeRobot's Robot wants a Path
            self.calibration_dir = Path(self.calibration_dir).expanduser()
        super().__post_init__()
        require_choice("effort_preset", self.effort_preset, EFFORT_PRESETS)
        cal = self._resolve_sensor(
            _preset_sensor(self.effort_preset, not self.control.close_during_warmup)
        )
        require_choice("effort_preset", self.effort_preset, EFFORT_PRESETS)  # maybe calibrated
        preset = get_preset(self.effort_preset)
        if cal is not None:
            check_units(cal, preset.units, "effort_preset", self.effort_preset)
        self._validate_gripper()
        self._check_sensor_matches(preset)
        # MuJoCo's soft contact is stable to about 1e6 N/m at the scene's 2 ms step
        require_in_range("object_k_n_per_m", self.object_k_n_per_m, 0.0, 1e6, "N/m")
        if self.guarantee_warning():
            warnings.warn(self.guarantee_warning(), stacklevel=2)
        if self.object_diameter_mm is not None:
            require_in_range("object_diameter_mm", self.object_diameter_mm, 30.0, 50.0, "mm", False)
        require_in_range("object_mass_kg", self.object_mass_kg, 0.0, 1.0, "kg")
        require_in_range("object_friction", self.object_friction, 0.0, 100.0)
        require_in_range("table_friction", self.table_friction, 0.0, 100.0, "", False)
        require_int_at_least("seed", self.seed, 0)
        require_choice("object_shape", self.object_shape, OBJECT_SHAPES)
        if self.object_length_mm is not None:
            require_in_range("object_length_mm", self.object_length_mm, 30.0, 150.0, "mm", False)
        require_in_range("respawn_opening_mm", self.respawn_opening_mm, 0.0, 30.0, "mm")
        require_in_range("object_push_mm", self.object_push_mm, 0.0, 30.0, "mm", False)
        if self.object_push_mm >= self.respawn_opening_mm:
            raise ValueError(
                f"object_push_mm={self.object_push_mm!r} is invalid: expected below "
                f"respawn_opening_mm ({self.respawn_opening_mm:g} mm), so the object fits"
            )
        require_choice("contact", self.contact, tuple(CONTACT_SETTINGS))
        # the renderer's offscreen buffer is MuJoCo's default 640 x 480
        require_int_in_range("camera_width", self.camera_width, 8, 640)
        require_int_in_range("camera_height", self.camera_height, 8, 480)
        require_int_in_range("camera_samples", self.camera_samples, 0, 16)
        if not self.camera_key.strip():
            raise ValueError("camera_key='' is invalid: expected a name for the image feature")
        check_max_relative_target(self.max_relative_target)
        if self.model_path is not None and not Path(self.model_path).expanduser().is_file():
            raise ValueError(
                f"model_path={self.model_path!r} is not a file: expected an MJCF of the SO-101, "
                "or null for the Menagerie model shipped with this package"
            )
        check_finite(self)
        if self.control.control_period_s != 0.02:
            raise ValueError(
                f"control.control_period_s={self.control.control_period_s!r} is invalid for "
                "the simulation: expected 0.02 (one 50 Hz tick = 10 physics steps of 2 ms)"
            )
        if self.match_controller_diameter and len(self.object_diameters_mm) > 1:
            self._check_floor_over_sizes()
        self.make_gate(close_dir=-1.0, units_per_m=1.0 / 1.4e-3, closed_pos=0.0)
        if self.match_controller_diameter:
            # Each cube gets a controller with its own D: check every size now, not at the
            # respawn that would draw it.
            for d in self.object_diameters_mm:
                try:
                    build_controller(
                        dataclasses.replace(self.control, diameter_mm=d), self.controller
                    )
                except ValueError as e:
                    raise type(e)(f"control.{e} (for the {d:g} mm cube)") from None

    def _check_floor_over_sizes(self) -> None:
        """Every drawn size gets its own controller: one refusal names the floor of all of
        them (the smallest cube's binds), not one size per round trip."""
        c = self.control
        if self.controller not in ("strain",) or c.hold_law != "budget" or c.allow_below_floor:
            return
        floors = {}
        for d in self.object_diameters_mm:
            sized = dataclasses.replace(c, diameter_mm=d, allow_below_floor=True)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                floors[d] = sized.build().floor * 100.0
        if c.epsilon_pct < max(floors.values()):
            raise ValueError(below_floor_message("control.epsilon_pct", c.epsilon_pct, floors))

    def _check_sensor_matches(self, preset) -> None:
        """The controller must be told the simulated sensor's units: a noise sigma off by the
        preset's scale (amperes vs load units) would make every grasp abort or latch on
        noise."""
        sigma = self.control.detector.noise_sigma
        if not preset.sigma / 5.0 <= sigma <= preset.sigma * 5.0:
            raise ValueError(
                f"control.detector.noise_sigma={sigma:g} is invalid for effort_preset="
                f"{self.effort_preset!r} ({preset.units}, noise sigma {preset.sigma:g}): "
                f"expected a value within 5x of {preset.sigma:g}; set the control block's "
                "sensor fields (noise_sigma, threshold, alpha) for this sensor, or name an "
                "effort_calibration measured on it"
            )

    def guarantee_warning(self) -> str | None:
        """Why the controller's guarantee does not cover the simulated object, or None: it
        holds for objects at least k_min stiff (a softer one compresses further for the same
        force estimate). The audit warns about the same recording (audit/recorded.py)."""
        k, k_min = self.object_k_n_per_m, self.control.k_min_n_per_m
        if self.controller == "off" or k >= k_min:
            return None
        return (
            f"object_k_n_per_m={k:g} is below control.k_min_n_per_m={k_min:g}: the guarantee "
            f"(true strain <= epsilon for every object with k >= k_min) does not cover this "
            f"object; set control.k_min_n_per_m <= {k:g} (the certified floor rises with it) "
            "to cover it"
        )

    @property
    def object_diameters_mm(self) -> tuple[float, ...]:
        if self.object_diameter_mm is None:
            return PAPER_DIAMETERS_MM
        return (float(self.object_diameter_mm),)

    @property
    def control_period_s(self) -> float:
        return self.control.control_period_s


def _preset_sensor(name: str, baseline_at_rest: bool = False) -> dict[str, float]:
    """The simulated sensor's own numbers, for the controller fields left at a default.

    With the baseline taken at rest (close_during_warmup false, as on hardware) the reading
    while closing free sits the drive's closing offset above it: the detector is told that
    offset and its threshold clears it by 3.3 sigma, as dsgrasp-calibrate-noise would write
    (28 units for the feetech preset's +14 and sigma 4)."""
    p = get_preset(name)
    offset = p.closing_offset if baseline_at_rest else 0.0
    threshold = p.threshold
    if offset > 0.0:
        threshold = max(threshold, float(math.ceil(offset + 3.3 * p.sigma)))
    return {
        "control.detector.free_closing_offset": offset,
        "control.alpha": p.alpha,
        "control.f_th_effort": p.f_th_effort,
        "control.detector.threshold": threshold,
        "control.detector.noise_sigma": p.sigma,
        "control.detector.effort_quantum": p.quantum,
        # the feetech preset truncates the goal to a raw tick as LeRobot's bus does:
        # 1.534 mrad at the jaw's ~75 mm/rad near a 35-45 mm opening
        "control.goal_resolution_mm": FEETECH_GOAL_TICK_MM if name == "feetech" else 0.0,
    }
