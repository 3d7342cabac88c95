"""The gripper's drive in the simulation: the torque its servo applies, on the scales a Feetech
STS3215 reports it, and the servo's torque limit.

MuJoCo's position actuator on the gripper joint (Menagerie's `sts3215` class: kp 998.22,
kv 2.731, forcerange +-2.94 N m, the servo's full torque) applies tau = kp (goal - q) - kv dq/dt,
clipped to its force range; `mjData.actuator_force` is that torque. It is what the motor
carries: the squeeze through the moving pad times the jaw's lever, the jaw's own gravity and
inertia, and the joint's friction.

- Load: Present_Load reads the drive's output duty in 0.1 % (1000 = full torque, sign bit 10).
  At a stall the duty is the torque over the full torque, so the modelled load is
  1000 |tau| / tau_full. LeRobot's `SOFollower.configure()` writes Max_Torque_Limit 500 to
  the gripper: the output stops at 50 % of full torque, 500 load units.
- Current: a stalled DC motor carries I = tau / kt (no back-EMF). kt = 1.18 N m / A is the
  identified STS3215 (Rhoban `bam`, 7.4 V; DESIGN.md section 7); its 2.72 ohm give a stall
  current of 2.7 A and a stall torque of 3.2 N m at full duty, near Menagerie's 2.94 N m.
  Present_Current and Protection_Current count 6.5 mA; LeRobot's Protection_Current 250 is
  1.63 A, above the 1.25 A the 50 % torque limit draws, so the torque limit is the one that
  binds on a stalled stock gripper.
This is a model of the drive, not of the effort sensor the controller reads (sim/effort.py):
the two are calibrated separately, and the study (studies/holding_load.py) reports both.
No temperature is modelled. Importing this module does not import MuJoCo (the simulated
robot imports it before choosing its GL backend).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .scene import GraspScene

GRIPPER = "gripper"
KT_NM_PER_A = 1.18
LOAD_FULL_SCALE = 1000.0  # Present_Load units at full torque (0.1 % duty)


def gripper_actuator(scene: GraspScene) -> int:
    from .model_edit import actuator_for

    return actuator_for(scene.model, GRIPPER)


def drive_torque_nm(scene: GraspScene, actuator: int | None = None) -> float:
    """The gripper drive's torque now, N m, positive where it squeezes (closing lowers q)."""
    a = gripper_actuator(scene) if actuator is None else actuator
    return -float(scene.data.actuator_force[a])


def full_torque_nm(scene: GraspScene, actuator: int | None = None) -> float:
    """The servo's full torque: the upper end of the actuator's force range as compiled."""
    a = gripper_actuator(scene) if actuator is None else actuator
    return float(scene.model.actuator_forcerange[a, 1])


def load_units(torque_nm: float, full_nm: float) -> float:
    """|Present_Load| of a drive at this torque (0.1 % of full torque)."""
    return LOAD_FULL_SCALE * abs(torque_nm) / full_nm


def current_a(torque_nm: float) -> float:
    """The motor current at this torque, A (a stall: I = tau / kt)."""
    return abs(torque_nm) / KT_NM_PER_A


@contextmanager
def torque_limit(scene: GraspScene, max_torque_limit: int) -> Iterator[float]:
    """The gripper's output capped as Max_Torque_Limit caps it (0.1 % of full torque) while
    inside; the model's force range comes back on exit (the scene is shared across trials).
    Yields the cap in N m."""
    if not (isinstance(max_torque_limit, int) and 1 <= max_torque_limit <= 1000):
        raise ValueError(
            f"max_torque_limit={max_torque_limit!r} is invalid; accepted: an int in [1, 1000] "
            "(0.1 % of the servo's full torque, as the register)"
        )
    a = gripper_actuator(scene)
    saved = scene.model.actuator_forcerange[a].copy()
    cap = float(saved[1]) * max_torque_limit / 1000.0
    scene.model.actuator_forcerange[a] = (-cap, cap)
    try:
        yield cap
    finally:
        scene.model.actuator_forcerange[a] = saved
