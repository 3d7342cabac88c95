"""Config fields both dsgrasp robots share: which controller owns the gripper and how the
gripper action channel is read. Mixed into the robots' draccus configs (kw-only so it can sit
beside LeRobot's SOFollowerConfig, whose `port` has no default)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig
from lerobot_dsgrasp.control.admitted import AdmittedModel
from lerobot_dsgrasp.control.tracking import FEETECH_GAIN_PER_TICK, TrackingConfig
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_choice,
    require_in_range,
    require_int_in_range,
)
from lerobot_dsgrasp.gripper.arm_hold import Z_ARM, ArmHold
from lerobot_dsgrasp.gripper.calibration import (
    ADMITTED_FIELDS,
    EffortCalibration,
    load_effort_calibration,
    resolve_sensor_fields,
)
from lerobot_dsgrasp.gripper.gate import ACTION_MODES, CONTROLLERS, GripperGate


def hardware_control_defaults() -> ControllerConfig:
    """The paper's hardware settings (section 4.2) in Feetech Present_Load units, under the
    real servo the certificate admits with nothing declared.

    Threshold 20 load units against a free-closing noise of +-3 to 5; alpha = 25 units per
    0.75 N; fixed_high at 25 units above contact. Noise sigma 4 units (the middle of +-3..5),
    readings in whole units. The certificate admits issue 19's real servo
    (`AdmittedModel.servo()`: a +-2 sigma level drift, the effort a tick late, a 20 ms lag,
    AR(1) rho 0.5, sigma from 160 samples) with the reading's quantum of 1 unit, until
    dsgrasp-calibrate-noise measures this arm's (docs/hardware.md). The baseline is the median
    of 40 samples at rest before motion (0.8 s at the 50 Hz loop, 0.6 s more than 10 would
    take): under AR(1) a 10-sample baseline's error is 1.6x an iid one's. Its certified floor
    at k_min = 2000 N/m, D = 40 - 1 mm, v_close 4 mm/s, the slow window 0.2 mm/s, the jaw
    map's 10 % slope allowance and one goal tick is 2.85 % (1.78 % on the ideal sensor), so
    epsilon is 3 %, the smallest round value above it: 2 % is out of reach under this model
    (the threshold, the drift, the goal tick and the baseline alone are 1.70 %). The second
    look (50 readings at the still jaw) holds the grip nearer epsilon. Measure your own
    noise, alpha and k_min (docs/hardware.md) before trusting it.
    """
    return ControllerConfig(
        epsilon_pct=3.0,
        diameter_mm=40.0,
        # A size measured by hand (calipers on produce, across its orientations) is good to
        # about a millimetre: the floor and the net cover 39-41 mm.
        diameter_tolerance_mm=1.0,
        alpha=25.0 / 0.75,
        detector=DetectorConfig(
            threshold=20.0, n_warm=40, n_persist=3, noise_sigma=4.0, effort_quantum=1.0
        ),
        f_th_effort=25.0,
        close_during_warmup=False,
        # The jaw map's slope (69 mm/rad) is a local linearisation: the scene's jaw reads
        # 74-76 mm/rad near a 35-45 mm opening, 7-10 % more travel than the map says.
        jaw_slope_error=0.1,
        # One raw tick of the STS3215 (1.534 mrad) at 69 mm/rad: the goal's resolution.
        goal_resolution_mm=0.11,
        # The servo's P loop (LeRobot writes P = 16: 4 duty units per raw tick of error): its
        # position tracking is a contact cue that does not read Present_Load.
        tracking=TrackingConfig(gain_per_tick=FEETECH_GAIN_PER_TICK),
        second_look_ticks=50,
        admitted=AdmittedModel.servo(quantum=1.0),
    )


# The fields that describe the gripper's effort sensor rather than the task: a robot fills
# those still at a default from its own sensor (sensor_fields) or an effort calibration.
SENSOR_FIELDS = (
    "control.alpha",
    "control.f_th_effort",
    "control.close_during_warmup",
    "control.jaw_slope_error",
    "control.goal_resolution_mm",
    "control.detector.threshold",
    "control.detector.noise_sigma",
    "control.detector.effort_quantum",
    "control.detector.n_warm",
    # the robot's own choices for a real arm (a hand-measured size, the second look): a YAML
    # `control:` block starts from the class defaults and would drop them silently. (Not
    # the tracking gain: its class default, None, is also how a user turns the cue off; the
    # robot warns when it is off, robots/so101_dsgrasp.)
    "control.diameter_tolerance_mm",
    "control.second_look_ticks",
    # the admitted model: the robot's default (the real servo) counts as unset, so what
    # dsgrasp-calibrate-noise measured of this arm replaces it (gripper/calibration.py)
    *ADMITTED_FIELDS,
)


def sensor_fields(control: ControllerConfig) -> dict[str, float]:
    """SENSOR_FIELDS as `control` sets them (a robot's sensor defaults)."""
    out = {}
    for key in SENSOR_FIELDS:
        owner = control
        *path, name = key.split(".")[1:]
        for p in path:
            owner = getattr(owner, p)
        out[key] = getattr(owner, name)
    return out


@dataclass(kw_only=True)
class DsgraspGripperConfig:
    # Who owns the gripper: the strain law (paper 3.5), a fixed-force baseline (paper 3.6),
    # or `off` (plain pass-through; a strain estimator still runs for the telemetry).
    controller: str = "strain"
    # `position`: gripper.pos is a position request (close further than the jaw is -> grasp,
    # open -> pass through and re-arm). `epsilon`: gripper.pos carries the strain bound in
    # percent (below epsilon_open_below_pct opens to open_pos), so a policy picks how gently
    # to grasp and every value it can emit is certified (paper 6.6). Needs controller=strain.
    gripper_action_mode: str = "position"
    # Put the controller telemetry (gripper.effort, dsgrasp.*) into the observation, hence into
    # a dataset's observation.state. Default false: the state is the six <motor>.pos (as
    # so101_follower records them), what a policy may see and lerobot-rollout passes on; the
    # telemetry goes to the sidecar below. The simulation's ground truth never enters the state.
    telemetry_in_state: bool = False
    # The telemetry sidecar (lerobot_dsgrasp.gripper.sidecar): one folder per session (connect
    # to disconnect) with a manifest and every tick's state, action and telemetry, which
    # dsgrasp-audit aligns to a dataset's episodes. telemetry_dir None: the default root,
    # $HF_LEROBOT_HOME/dsgrasp_telemetry (~/.cache/huggingface/lerobot/dsgrasp_telemetry),
    # which dsgrasp-audit also searches by itself.
    telemetry_sidecar: bool = True
    telemetry_dir: str | None = None
    # The grasp controller itself; `controller` above sets its method.
    control: ControllerConfig = field(default_factory=ControllerConfig)
    # Dead-band around the jaw position (LeRobot 0-100 units): a request must be this much
    # more closed than the jaw to start a grasp, this much more open to end one. Smaller
    # closing requests are held (never passed through, so nothing creeps the jaw shut).
    open_deadband: float = 1.0
    # epsilon mode: requests below this bound (percent) open the gripper, to open_pos.
    epsilon_open_below_pct: float = 0.1
    open_pos: float = 50.0
    # epsilon mode: the largest bound a request maps to (the floor is the smallest).
    epsilon_max_pct: float = 3.0
    # A file of dsgrasp-calibrate-noise / -alpha (gripper/calibration.py): its values fill
    # the fields still at their defaults (noise sigma, threshold, offsets, alpha, ...).
    effort_calibration: str | None = None
    # The arm's hold (gripper/arm_hold.py, docs/method.md section 6): while hold relief reads a
    # load from outside the jaw the arm's goals go back to those before the load, and afterwards
    # no joint that pushed into it goes past them that way (for the rest of the grasp).
    arm_hold: bool = True
    # The arm's own trigger besides relief's: the mean of relief's window above epsilon by this
    # many of its standard deviations (relief itself waits for its 3.89).
    arm_hold_z: float = Z_ARM
    # Rejected gripper samples in a row during a grasp before the robot raises (the jaw holds
    # meanwhile); at 50 Hz, 5 ticks is 0.1 s.
    max_consecutive_faults: int = 5

    def _resolve_sensor(self, sensor_defaults: dict) -> EffortCalibration | None:
        """Fill the sensor fields still at a default: from effort_calibration if one is
        named, else from this robot's sensor (gripper/calibration.py)."""
        cal = None
        if self.effort_calibration is not None:
            cal = load_effort_calibration(self.effort_calibration)
        resolve_sensor_fields(self, sensor_defaults, cal)
        return cal

    def _validate_gripper(self) -> None:
        # draccus decodes command-line values as YAML 1.1, which reads a bare `off` as false:
        # `--robot.controller=off` (the docs' spelling) arrives as 'False', which nobody types.
        if self.controller in ("False", False):
            self.controller = "off"
        check_types(self, DsgraspGripperConfig)
        require_choice("controller", self.controller, CONTROLLERS)
        require_choice("gripper_action_mode", self.gripper_action_mode, ACTION_MODES)
        if self.gripper_action_mode == "epsilon" and self.controller != "strain":
            raise ValueError(
                f"gripper_action_mode='epsilon' needs controller='strain' (got "
                f"controller={self.controller!r}): only the strain law reads epsilon"
            )
        if self.control.method not in ("strain", self.controller):
            raise ValueError(
                f"control.method={self.control.method!r} contradicts controller="
                f"{self.controller!r}: set the method with `controller` (one of "
                f"{', '.join(CONTROLLERS)}) and leave control.method at 'strain'"
            )
        if self.controller != "off":
            self.control.method = self.controller
        require_in_range("open_deadband", self.open_deadband, 0.0, 100.0, "gripper units", False)
        require_in_range("epsilon_open_below_pct", self.epsilon_open_below_pct, 0.0, 20.0, "%")
        require_in_range("open_pos", self.open_pos, 0.0, 100.0, "gripper units", False)
        require_int_in_range("max_consecutive_faults", self.max_consecutive_faults, 1, 1000)
        require_in_range("epsilon_max_pct", self.epsilon_max_pct, 0.0, 20.0, "%")
        require_in_range("arm_hold_z", self.arm_hold_z, 0.0, 10.0, "sigmas", False)
        check_finite(self, DsgraspGripperConfig)

    def make_arm_hold(self, joints: tuple[str, ...]) -> ArmHold:
        """The arm's hold this config describes, over the arm's `joints`."""
        return ArmHold(joints, enabled=self.arm_hold, z=self.arm_hold_z)

    def make_gate(self, *, close_dir: float, units_per_m: float, closed_pos: float) -> GripperGate:
        """The gate this config describes; errors from the controller name their field."""
        try:
            gate = GripperGate(
                self.control,
                controller=self.controller,
                action_mode=self.gripper_action_mode,
                close_dir=close_dir,
                units_per_m=units_per_m,
                closed_pos=closed_pos,
                open_deadband=self.open_deadband,
                open_pos=self.open_pos,
                epsilon_open_below_pct=self.epsilon_open_below_pct,
                epsilon_max_pct=self.epsilon_max_pct,
                max_consecutive_faults=self.max_consecutive_faults,
            )
        except ValueError as e:
            raise type(e)(f"control.{e}") from None
        if self.gripper_action_mode == "epsilon" and gate.epsilon_range is not None:
            floor_pct = gate.epsilon_range[0] * 100.0
            if floor_pct > self.epsilon_max_pct:
                raise ValueError(
                    f"epsilon_max_pct={self.epsilon_max_pct:g} is invalid: the controller's "
                    f"floor is {floor_pct:.3g} %, so no request could be certified; expected "
                    f"epsilon_max_pct >= {floor_pct:.3g} (or lower the floor, see "
                    "docs/method.md)"
                )
        return gate
