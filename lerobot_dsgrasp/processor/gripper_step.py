"""The grasp controller as a LeRobot robot-action ProcessorStep (`dsgrasp_gripper`).

For users who build their own pipelines: put the step in the robot-action pipeline (the one
lerobot-record and lerobot-teleoperate run between the teleop and `send_action`) and it
rewrites the action's `gripper.pos` exactly as the so101_dsgrasp robots do, reading the
gripper position and effort from the tick's observation, and applies the robots' arm hold to
the action's `<joint>.pos` keys (gripper/arm_hold.py). The robot must report the effort:
`so101_dsgrasp` / `so101_dsgrasp_sim` with `controller: off` (pass-through, so the
controller does not run twice) do, or any robot with a `gripper.effort` observation key.

    pipeline = RobotProcessorPipeline[tuple[RobotAction, RobotObservation], RobotAction](
        steps=[DsgraspGripperStep(control=ControllerConfig(...))],
        to_transition=robot_action_observation_to_transition,
        to_output=transition_to_robot_action,
    )
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import draccus
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    ProcessorStepRegistry,
    RobotAction,
    RobotActionProcessorStep,
    TransitionKey,
)

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    error_message,
    prefixed,
)
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.config import DsgraspGripperConfig
from lerobot_dsgrasp.gripper.gate import GripperGate
from lerobot_dsgrasp.gripper.jaw import JawGeometry

STEP_NAME = "dsgrasp_gripper"


@ProcessorStepRegistry.register(STEP_NAME)
@dataclass(kw_only=True)
class DsgraspGripperStep(RobotActionProcessorStep, DsgraspGripperConfig):
    """Gripper request -> epsilon-bounded goal, from the observation's position and effort.

    Fields are those of the robots' gripper config (controller, gripper_action_mode,
    control, ...) plus the jaw mapping and where to read the sample.
    """

    jaw: JawGeometry = field(default_factory=JawGeometry)
    position_key: str = "gripper.pos"
    effort_key: str = "gripper.effort"
    effort_sign: float = 1.0
    # Write the step's own telemetry sidecar (gripper/sidecar.py: the tick's float observation
    # keys, the action it received, its gate's telemetry) under telemetry_dir, one session from
    # the first action to the process's end; off by default inside a user's pipeline.
    telemetry_sidecar: bool = False

    def __post_init__(self) -> None:
        # from_pretrained passes the saved get_config() back, nested configs as dicts.
        if isinstance(self.control, dict):
            self.control = _decode("control", ControllerConfig, self.control)
        if isinstance(self.jaw, dict):
            self.jaw = _decode("jaw", JawGeometry, self.jaw)
        check_types(self, DsgraspGripperStep)
        self._resolve_sensor({})  # an effort_calibration fills the sensor fields at a default
        self._validate_gripper()
        for name in ("position_key", "effort_key"):
            if not getattr(self, name).strip():
                raise ValueError(f"{name}='' is invalid: expected an observation key")
        if self.effort_sign not in (1, -1):
            raise ValueError(f"effort_sign={self.effort_sign!r} is invalid: expected 1 or -1")
        check_finite(self, DsgraspGripperStep)
        jaw = self.jaw.resolved(None)
        self._jaw = jaw
        self.gate: GripperGate = self.make_gate(
            close_dir=jaw.close_dir, units_per_m=jaw.units_per_m, closed_pos=jaw.closed_pos
        )
        self._sidecar = None
        self._arm = self.make_arm_hold(tm.MOTORS[:-1])

    def action(self, action: RobotAction) -> RobotAction:
        observation = self.transition.get(TransitionKey.OBSERVATION) or {}
        for key in (self.position_key, self.effort_key):
            if key not in observation:
                raise ValueError(
                    f"{STEP_NAME}: the observation has no {key!r}; this step needs the "
                    "gripper position and effort each tick (so101_dsgrasp or "
                    "so101_dsgrasp_sim with controller=off report both)"
                )
        if self.position_key not in action:
            return self._arm_goals(action, observed=False)  # the gate saw no sample this tick
        pos = _finite_or_none(observation[self.position_key])
        effort = _finite_or_none(observation[self.effort_key])
        if observation.get(tm.FAULT, 0.0) > 0.5:
            # The dsgrasp robots rejected this tick's sample and report the last good effort
            # in its place: never act on it as a fresh one.
            effort = None
        if effort is not None:
            effort *= self.effort_sign
        gap = self._jaw.gap_m(pos) if pos is not None else None
        self.gate.observe(pos, gap, effort)
        if self.telemetry_sidecar:
            self._write_sidecar(observation, action)  # the request, before the gate rewrites it
        goal = self.gate.command(_finite_or_none(action[self.position_key]))
        if goal is None:
            del action[self.position_key]  # nothing safe to send yet: the robot keeps its goal
        else:
            action[self.position_key] = goal
        return self._arm_goals(action)

    def _arm_goals(self, action: RobotAction, observed: bool = True) -> RobotAction:
        """The arm's hold (gripper/arm_hold.py) on the action's `<joint>.pos` keys."""
        joints = self._arm.joints
        asked = {j: _finite_or_none(action.get(f"{j}.pos")) for j in joints}
        asked = {j: v for j, v in asked.items() if v is not None}  # the rest pass untouched
        goals = self._arm.follow(self.gate, asked, observed=observed)
        for j, v in goals.items():
            action[f"{j}.pos"] = v
        self._arm.note_written(goals)  # the step cannot see the bus: what it sent on
        return action

    @property
    def telemetry(self) -> dict[str, float]:
        return {**self.gate.telemetry(), **self._arm.telemetry()}

    def _write_sidecar(self, observation: dict, action: RobotAction) -> None:
        """This tick: the observation, the gate's telemetry on its sample and the request it
        answers; the same layout the robots write."""
        from lerobot_dsgrasp.gripper.sidecar import SidecarWriter

        if self._sidecar is None:
            state = [k for k, v in observation.items() if isinstance(v, float | int)]
            jaw = self._jaw
            self._sidecar = SidecarWriter(
                self.telemetry_dir,
                robot_type=STEP_NAME,
                robot_id=None,
                state_names=state,
                action_names=list(action),
                manifest={
                    "config": self.get_config(),
                    "jaw": {
                        "close_dir": jaw.close_dir,
                        "closed_pos": jaw.closed_pos,
                        "units_per_m": jaw.units_per_m,
                    },
                },
            )
        self._sidecar.observe(observation, self.telemetry)
        self._sidecar.act(action)

    def reset(self) -> None:
        self.gate.reset()
        self._arm.reset()

    def get_config(self) -> dict[str, Any]:
        return {f.name: draccus.encode(getattr(self, f.name)) for f in fields(self) if f.init}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features  # same keys in and out; only the values change (gripper, arm's hold)


def _decode(name: str, cls: type, raw: dict):
    """A saved nested config back from its dict; errors name the field under `name`."""
    try:
        return draccus.decode(cls, raw)
    except Exception as e:  # draccus wraps the class's own ValueError in its ParsingError
        raise prefixed(ValueError(error_message(e)), name) from None


def _finite_or_none(value: Any) -> float | None:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None
