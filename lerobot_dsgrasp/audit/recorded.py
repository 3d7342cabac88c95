"""What a recording says about the robot that made it, from its telemetry sidecar's manifest.

The audit's verdicts rest on facts the data cannot be trusted to show by itself: which way the
jaw closes (does closing lower or raise `gripper.pos`), which controller and hold law ran, the
controller's settings (k_min, the noise sigma, the calibrated rest level, the goal's
resolution) and, in simulation, the object's true stiffness. The robot records every one of
them in the manifest of its sidecar session (`robots/sidecar_session.py`: `jaw.close_dir`,
`config`); the alignment hands each episode its session's manifest (`audit/telemetry.py`), and
a `dsgrasp-attach` copy keeps it. Where no manifest is known, the audit says what it assumed.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.config_checks import METHODS
from lerobot_dsgrasp.gripper import telemetry as tm

from .dataset import DatasetError, EpisodeTrace

POS = "gripper.pos"
SIM_ROBOT = "so101_dsgrasp_sim"
STOCK_CLOSE_DIR = -1.0  # a stock SO-101 calibration: the gripper closes toward 0
CLOSE_DIRS = (-1.0, 1.0)

FROM_MANIFEST = "the robot's recorded jaw mapping (sidecar manifest)"
FROM_FLAG = "--close_dir"
FROM_SIM = "the simulated robot's jaw (closing lowers gripper.pos)"
FROM_DATA = (
    "read off the grasps' frames (gripper.pos against dsgrasp.gap_mm): no jaw mapping was "
    "recorded; pass --close_dir to set it"
)
ASSUMED = (
    "assumed -1 (a stock SO-101: closing lowers gripper.pos): no jaw mapping was recorded and "
    "the frames do not show it; pass --close_dir to set it"
)


@dataclass
class RecordedRobot:
    """The robot behind one episode, as far as its recording says (None: not recorded)."""

    robot_type: str | None = None
    controller: str | None = None  # strain | fixed_low | fixed_high | off
    control: ControllerConfig | None = None
    object_k_n_per_m: float | None = None  # the simulated object's stiffness
    session: str | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def law(self) -> str:
        """budget (the certified controller) | paper | fixed | off | unknown."""
        if self.controller == "off":
            return "off"
        if self.controller in ("fixed_low", "fixed_high"):
            return "fixed"
        if self.controller == "strain" and self.control is not None:
            return self.control.hold_law
        return "unknown"

    def outside_guarantee(self) -> str | None:
        """Why the certificate does not cover the simulated object, or None."""
        if self.object_k_n_per_m is None or self.control is None:
            return None
        k, k_min = self.object_k_n_per_m, self.control.k_min_n_per_m
        if k >= k_min:
            return None
        return (
            f"the simulated object's k = object_k_n_per_m = {k:g} N/m is below the "
            f"controller's k_min_n_per_m = {k_min:g} N/m: the guarantee (true strain <= "
            "epsilon for every k >= k_min) does not cover it"
        )


def recorded_robot(trace: EpisodeTrace, robot_type: str | None = None) -> RecordedRobot:
    """What the episode's manifest says; an empty RecordedRobot without one."""
    manifest = trace.manifest or {}
    config = manifest.get("config") if isinstance(manifest.get("config"), dict) else {}
    robot = RecordedRobot(
        robot_type=manifest.get("robot_type") or robot_type,
        controller=manifest.get("controller") or config.get("controller"),
        session=manifest.get("session"),
    )
    k = config.get("object_k_n_per_m")
    if isinstance(k, int | float) and not isinstance(k, bool):
        robot.object_k_n_per_m = float(k)
    control = config.get("control")
    if isinstance(control, dict):
        robot.control = decode_control(control, robot.controller, robot.notes)
    return robot


def decode_control(
    control: dict, controller: str | None, notes: list[str]
) -> ControllerConfig | None:
    """The recorded `control:` section as a ControllerConfig (method = the controller run)."""
    import draccus

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cfg = draccus.decode(ControllerConfig, control)
    except Exception as e:  # an older or foreign manifest: audit without its settings
        notes.append(f"the manifest's controller settings could not be read ({e})")
        return None
    if controller in METHODS and cfg.method != controller:
        import dataclasses

        cfg = dataclasses.replace(cfg, method=controller)
    return cfg


def resolve_close_dir(
    trace: EpisodeTrace, robot_type: str | None = None, override: float | None = None
) -> tuple[float, str]:
    """(close direction, where it came from): the recorded jaw mapping, never the data when
    the mapping is known; else --close_dir, the simulated robot's fixed jaw, the frames."""
    if trace.close_dir is not None:
        recorded = float(trace.close_dir)
        if override is not None and float(override) != recorded:
            raise DatasetError(
                f"close_dir={override:g} contradicts episode {trace.episode_index}'s recorded "
                f"jaw mapping (close_dir {recorded:g}, from its sidecar manifest); drop "
                "--close_dir"
            )
        return recorded, FROM_MANIFEST
    if override is not None:
        return float(override), FROM_FLAG
    if (robot_type or "") == SIM_ROBOT:
        return -1.0, FROM_SIM
    inferred = infer_close_dir(trace)
    if inferred is not None:
        return inferred, FROM_DATA
    return STOCK_CLOSE_DIR, ASSUMED


def infer_close_dir(trace: EpisodeTrace) -> float | None:
    """The fallback: inside grasps (dsgrasp.active frames) the recorded gap is the jaw map of
    gripper.pos, so pos and gap move together where closing lowers pos. Frames outside a grasp
    are not used (a cube respawn moves the gap and the jaw apart). None: no evidence."""
    if not trace.has(POS, tm.GAP_MM):
        return None
    pos, gap = trace.state[POS], trace.state[tm.GAP_MM]
    inside = np.ones(len(trace), bool)
    if tm.ACTIVE in trace.state:
        active = trace.state[tm.ACTIVE] > 0.5
        inside = active[1:] & active[:-1]
    else:
        inside = inside[1:]
    dp, dg = np.diff(pos)[inside], np.diff(gap)[inside]
    moving = (np.abs(dp) > 1e-6) & (np.abs(dg) > 1e-6) & np.isfinite(dp * dg)
    if not moving.any():
        return None
    votes = float(np.sum(np.sign(dp[moving] * dg[moving])))
    if votes == 0:
        return None
    return -1.0 if votes > 0 else 1.0
