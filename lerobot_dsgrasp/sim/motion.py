"""Arm motions of a trial: the grasp pose, the lift (minimum jerk, by duration or by peak
acceleration) and the shake at the top (a few cycles of wrist_flex), all as joint goals.

A lift of height h over T seconds on the minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 +
6 tau^5 peaks at an acceleration of (10 / sqrt(3)) h / T^2 (at tau = 1/2 - sqrt(3)/6): the
paper preset's 60 mm over 75 ticks (1.5 s) is 0.154 m/s^2; a teleoperated or policy lift is
faster (0.5-3 m/s^2, the realistic preset).

The shake turns wrist_flex by A sin(2 pi f t) sin(pi t / T) over T = cycles / f: zero goal
velocity at both ends, a peak angular acceleration of about A (2 pi f)^2. The wrist_flex axis
is parallel to the squeeze axis, so the pads stay vertical and the object is swung in the
plane of the pads: the pads' friction must carry its weight, its swing and the torque that
turns it with the gripper.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .kinematics import solve_grasp_pose
from .trajectory import min_jerk

MIN_JERK_PEAK_ACCEL = 10.0 / math.sqrt(3.0)  # peak of s''(tau)
WRIST_FLEX = 3  # index of wrist_flex in ARM_JOINTS


def lift_peak_accel_m_s2(height_m: float, duration_s: float) -> float:
    """Peak acceleration of a minimum-jerk move of `height_m` over `duration_s`."""
    return MIN_JERK_PEAK_ACCEL * height_m / duration_s**2


def lift_ticks_for_accel(height_m: float, accel_m_s2: float, control_period_s: float) -> int:
    """The number of control ticks of a minimum-jerk lift peaking at `accel_m_s2` (rounded up,
    so the peak is at most the one asked for)."""
    if not (accel_m_s2 > 0 and height_m > 0):
        raise ValueError(
            f"accel_m_s2={accel_m_s2!r}, height_m={height_m!r} are invalid; expected both > 0"
        )
    duration = math.sqrt(MIN_JERK_PEAK_ACCEL * height_m / accel_m_s2)
    return max(2, math.ceil(duration / control_period_s - 1e-9))


def shake_offsets(
    cycles: int, amplitude_rad: float, frequency_hz: float, control_period_s: float
) -> np.ndarray:
    """wrist_flex goal offsets (rad), one per control tick of the shake."""
    duration = cycles / frequency_hz
    n = max(1, round(duration / control_period_s))
    t = np.arange(1, n + 1) * (duration / n)
    return amplitude_rad * np.sin(2.0 * math.pi * frequency_hz * t) * np.sin(math.pi * t / duration)


class ArmPlanner:
    """Solves arm poses for the grasp centre on a pristine copy of the model, with caches."""

    def __init__(
        self,
        model: mujoco.MjModel,
        gripper_body: int,
        grasp_center_local: np.ndarray,
        arm_joint_ids: np.ndarray,
        grasp_x_m: float,
        grasp_z_m: float,
        pitch_rad: float,
    ):
        self.model = model
        self.gripper_body = gripper_body
        self.grasp_center_local = grasp_center_local
        self.arm_joint_ids = arm_joint_ids
        self.grasp_x_m = grasp_x_m
        self.grasp_z_m = grasp_z_m
        self.pitch_rad = pitch_rad
        self._lift_cache: dict[tuple[float, int], np.ndarray] = {}
        self.grasp_pose = self.solve(grasp_z_m)

    def solve(self, z: float, q_init: np.ndarray | None = None) -> np.ndarray:
        if q_init is None:
            q_init = np.array([0.0, -0.6, 1.0, 0.6, math.pi / 2])
        return solve_grasp_pose(
            self.model,
            self.gripper_body,
            self.grasp_center_local,
            self.arm_joint_ids,
            (self.grasp_x_m, z),
            self.pitch_rad,
            q_init,
            fixed={0: 0.0},
        )

    def lift_path(self, height_m: float, ticks: int) -> np.ndarray:
        """Arm goals (ticks x 5) raising the grasp centre straight up by height_m.

        Minimum-jerk timing along the vertical, each waypoint solved by IK at constant pitch,
        so the object is accelerated smoothly and never tipped. Cached per (height, ticks).
        """
        key = (float(height_m), int(ticks))
        path = self._lift_cache.get(key)
        if path is None:
            tau = np.arange(1, ticks + 1) / ticks
            s = min_jerk(tau)
            q = self.grasp_pose
            rows = []
            for frac in s:
                q = self.solve(self.grasp_z_m + frac * height_m, q)
                rows.append(q)
            path = np.array(rows)
            self._lift_cache[key] = path
        return path

    def wrist_radius_m(self, q_arm: np.ndarray) -> float:
        """Distance from the wrist_flex axis to the grasp centre at arm pose q_arm."""
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[:] = m.qpos0
        d.qpos[m.jnt_qposadr[self.arm_joint_ids]] = q_arm
        mujoco.mj_kinematics(m, d)
        b = self.gripper_body
        center = d.xpos[b] + d.xmat[b].reshape(3, 3) @ self.grasp_center_local
        jid = int(self.arm_joint_ids[WRIST_FLEX])
        anchor, axis = d.xanchor[jid], d.xaxis[jid]
        r = center - anchor
        return float(np.linalg.norm(r - (r @ axis) * axis))
