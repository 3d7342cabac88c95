"""Config fields both dsgrasp robots share: which controller owns the gripper and how the
gripper action channel is read. Mixed into the robots' draccus configs (kw-only so it can sit
beside LeRobot's SOFollowerConfig, whose `port` has no default)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig
from lerobot_dsgrasp.control.validation import (
    require_choice,
    require_in_range,
    require_int_at_least,
    require_non_negative,
)
from lerobot_dsgrasp.gripper.gate import ACTION_MODES, CONTROLLERS, GripperGate


def hardware_control_defaults() -> ControllerConfig:
    """The paper's hardware settings (section 4.2) in Feetech Present_Load units.

    Threshold 20 load units against a free-closing noise of +-3 to 5; alpha = 25 units per
    0.75 N; fixed_high at 25 units above contact; baseline from 10 samples at rest before
    motion. epsilon 2.0 % sits above this configuration's detection floor (1.5 % at
    k_min = 2000 N/m, D = 40 mm, 5 mm/s); measure your own noise and k_min before trusting it.
    """
    return ControllerConfig(
        epsilon_pct=2.0,
        diameter_mm=40.0,
        alpha=25.0 / 0.75,
        detector=DetectorConfig(threshold=20.0, n_warm=10, n_persist=3),
        f_th_effort=25.0,
        close_during_warmup=False,
    )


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
    # Rejected gripper samples in a row during a grasp before the robot raises (the jaw holds
    # meanwhile); at 50 Hz, 5 ticks is 0.1 s.
    max_consecutive_faults: int = 5

    def _validate_gripper(self) -> None:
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
        require_non_negative("open_deadband", self.open_deadband, "gripper units")
        require_in_range("epsilon_open_below_pct", self.epsilon_open_below_pct, 0.0, 20.0, "%")
        require_in_range("open_pos", self.open_pos, 0.0, 100.0, "gripper units", False)
        require_int_at_least("max_consecutive_faults", self.max_consecutive_faults, 1)

    def make_gate(self, *, close_dir: float, units_per_m: float, closed_pos: float) -> GripperGate:
        """The gate this config describes; errors from the controller name their field."""
        try:
            return GripperGate(
                self.control,
                controller=self.controller,
                action_mode=self.gripper_action_mode,
                close_dir=close_dir,
                units_per_m=units_per_m,
                closed_pos=closed_pos,
                open_deadband=self.open_deadband,
                open_pos=self.open_pos,
                epsilon_open_below_pct=self.epsilon_open_below_pct,
                max_consecutive_faults=self.max_consecutive_faults,
            )
        except ValueError as e:
            raise type(e)(f"control.{e}") from None
