"""Telemetry keys of the dsgrasp robots (COMMON telemetry contract), all floats.

Where they go: every key the gate reports (and, in simulation, the ground truth) is written to
the telemetry sidecar (`gripper/sidecar.py`) every tick. By default `observation.state` holds
only the six joint positions (`motor_features`), as `so101_follower` records them: that is
what a policy may see and what lerobot-rollout gives it. `telemetry_in_state: true` adds the
controller keys (`state_telemetry_features`) to the state, floats because lerobot-record drops
bool/int features; the simulation's ground truth (`SIM_KEYS`) never enters the state, in any
mode, so no policy is ever trained on it.
"""

from __future__ import annotations

MOTORS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")

EFFORT = "gripper.effort"
GAP_MM = "dsgrasp.gap_mm"
STRAIN_HAT = "dsgrasp.strain_hat"
FORCE_HAT = "dsgrasp.force_hat"
EPSILON = "dsgrasp.epsilon"
CONTACT = "dsgrasp.contact"
PHASE = "dsgrasp.phase"
FAULT = "dsgrasp.fault"
GRIPPER_GOAL = "dsgrasp.gripper_goal"
# 1.0 while the controller owns the gripper (a grasp is in progress), 0.0 in pass-through:
# the audit segments grasps with it.
ACTIVE = "dsgrasp.active"
# Why the controller aborted a close or holds (control/faults.py FaultCode; 0 = none).
FAULT_CODE = "dsgrasp.fault_code"
# Closing travel the strain budget granted at the latch (mm of jaw gap; 0 before it).
BUDGET_MM = "dsgrasp.budget_mm"
# The effort baseline I0 of the grasp in progress (effort units; 0 before the warm-up ends).
BASELINE = "dsgrasp.baseline"
# The robots' bus (robots/bus_guard.py): 1.0 when the joint positions in this observation are
# the last good read, not this tick's (every joint, not only the gripper); and the bus faults
# counted since connect (failed or implausible reads and writes).
# Hold relief (control/relief.py): how far it holds the goal open beyond the hold's goal (mm
# of jaw gap; 0: no relief in force), and its acts in the grasp so far.
RELIEF_MM = "dsgrasp.relief_mm"
RELIEF_EVENTS = "dsgrasp.relief_events"
# The arm's hold (gripper/arm_hold.py): 1.0 while the arm's goals retrace the grasp's written
# goals back from a load relief reads from outside the jaw, and its holds in the grasp so far.
ARM_HOLD = "dsgrasp.arm_hold"
ARM_HOLD_EVENTS = "dsgrasp.arm_hold_events"
POSITION_STALE = "dsgrasp.position_stale"
BUS_FAULTS = "dsgrasp.bus_faults"
TRUE_STRAIN = "dsgrasp.true_strain"
TRUE_FORCE = "dsgrasp.true_force"
# The gripper's holding load (robots/holding_reads.py), sidecar only, never in the state:
# |Present_Load| in Feetech load units (0.1 % of the servo's maximum torque; LeRobot's
# Max_Torque_Limit caps it at 500), Present_Current in amperes and Present_Temperature in
# degrees C where the bus offers them. The simulated robot reports its drive's modelled torque
# on the same load scale and a modelled current (sim/drive.py), and no temperature.
GRIPPER_LOAD = "dsgrasp.gripper_load"
GRIPPER_CURRENT = "dsgrasp.gripper_current_a"
GRIPPER_TEMPERATURE = "dsgrasp.gripper_temperature_c"

CONTROLLER_KEYS = (
    EFFORT,
    GAP_MM,
    STRAIN_HAT,
    FORCE_HAT,
    EPSILON,
    CONTACT,
    PHASE,
    FAULT,
    GRIPPER_GOAL,
    ACTIVE,
    FAULT_CODE,
    BUDGET_MM,
    BASELINE,
    RELIEF_MM,
    RELIEF_EVENTS,
)
ROBOT_KEYS = (POSITION_STALE, BUS_FAULTS)
# Sidecar only, never in the state: `telemetry_in_state` datasets keep their state's layout.
ARM_KEYS = (ARM_HOLD, ARM_HOLD_EVENTS)
SIM_KEYS = (TRUE_STRAIN, TRUE_FORCE)
HOLDING_KEYS = (GRIPPER_LOAD, GRIPPER_CURRENT, GRIPPER_TEMPERATURE)
SIM_HOLDING_KEYS = (GRIPPER_LOAD, GRIPPER_CURRENT)


def motor_features() -> dict[str, type]:
    return {f"{m}.pos": float for m in MOTORS}


def state_telemetry_features() -> dict[str, type]:
    """What `telemetry_in_state: true` adds to the observation: the controller's keys and
    the robot's bus health."""
    return dict.fromkeys(CONTROLLER_KEYS + ROBOT_KEYS, float)


def telemetry_features(sim: bool = False) -> dict[str, type]:
    """Every telemetry key a robot reports (the sidecar's columns): the controller's, the
    robot's bus health, its holding load (a real bus may offer fewer of these), and ground
    truth for the simulation. Not for observation features: see state_telemetry_features."""
    keys = CONTROLLER_KEYS + ROBOT_KEYS + ARM_KEYS
    keys += SIM_HOLDING_KEYS + SIM_KEYS if sim else HOLDING_KEYS
    return dict.fromkeys(keys, float)
