"""Observation keys the dsgrasp robots add (COMMON telemetry contract); all are floats so
lerobot-record stores them in observation.state (it drops bool/int features)."""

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
TRUE_STRAIN = "dsgrasp.true_strain"
TRUE_FORCE = "dsgrasp.true_force"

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
)
SIM_KEYS = (TRUE_STRAIN, TRUE_FORCE)


def motor_features() -> dict[str, type]:
    return {f"{m}.pos": float for m in MOTORS}


def telemetry_features(sim: bool = False) -> dict[str, type]:
    keys = CONTROLLER_KEYS + (SIM_KEYS if sim else ())
    return dict.fromkeys(keys, float)
