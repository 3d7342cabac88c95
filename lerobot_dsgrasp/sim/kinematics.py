"""Gripper joint <-> jaw gap mapping and the small IK that poses the arm for the grasp.

Jaw gap mapping. The moving jaw turns about one hinge, so any point of it, projected on the
fixed pad's normal, moves as A + B cos q + C sin q with q the gripper joint angle (rad). The
gap is measured from the fixed pad's face plane to the centre of the moving pad's face, so it
is the distance a cube of that size fills when the faces are parallel. For the Menagerie
SO-101 with the DESIGN.md section 8 pads (printed by
`python -c "from lerobot_dsgrasp.sim.scene import GraspScene; print(GraspScene().jaw)"`):

    gap(q) = 21.700 mm - 16.362 mm * cos q + 74.252 mm * sin q
    faces parallel at q = 0.4600 rad, gap 40.00 mm there, d gap / d q = 73.8 mm/rad;
    gap(0) = 5.34 mm, gap = 0 at q = -0.0725 rad, gap(1.7453 rad, fully open) = 97.7 mm.
    Closing is decreasing q. The joint range is [-0.1745, 1.7453] rad; below q = -0.0725 the
    formula goes negative (the pads would interpenetrate; the real jaws touch first).

A scene thickens both pads by (40 mm - D) / 2 per trial, which shifts the whole curve by
-(40 mm - D): `GraspScene.gap_from_q` / `q_from_gap` include that shift, `GraspScene.jaw`
does not.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class JawGapMap:
    """gap(q) = a + b cos q + c sin q (metres), exact for a hinge; invertible on one branch."""

    a: float
    b: float
    c: float
    q_ref: float  # a joint angle on the branch we invert onto (the parallel opening)

    @classmethod
    def from_model(
        cls,
        model: mujoco.MjModel,
        joint_id: int,
        gap_at: Callable[[mujoco.MjData], float],
        q_ref: float,
    ) -> JawGapMap:
        """Fit from three or more kinematic evaluations of `gap_at(data)` (exact, not a fit
        in the statistical sense: the hinge makes the curve a sinusoid)."""
        data = mujoco.MjData(model)
        qadr = model.jnt_qposadr[joint_id]
        qs = np.linspace(q_ref - 0.6, q_ref + 0.6, 7)
        gaps = []
        for q in qs:
            data.qpos[:] = model.qpos0
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            gaps.append(gap_at(data))
        basis = np.column_stack([np.ones_like(qs), np.cos(qs), np.sin(qs)])
        coef, *_ = np.linalg.lstsq(basis, np.asarray(gaps), rcond=None)
        return cls(float(coef[0]), float(coef[1]), float(coef[2]), float(q_ref))

    def gap(self, q: float) -> float:
        return self.a + self.b * math.cos(q) + self.c * math.sin(q)

    def slope(self, q: float) -> float:
        """d gap / d q, metres per radian."""
        return -self.b * math.sin(q) + self.c * math.cos(q)

    @functools.cached_property
    def _polar(self) -> tuple[float, float, float]:
        """(r, phase, branch sign) of the sinusoid: fixed per map, and q() runs every tick."""
        r = math.hypot(self.b, self.c)
        phase = math.atan2(self.c, self.b)
        return r, phase, 1.0 if self.q_ref >= phase else -1.0

    def q(self, gap: float) -> float:
        """Inverse on the branch through q_ref; gaps beyond the reachable range clip."""
        r, phase, sign = self._polar
        cos_arg = min(1.0, max(-1.0, (gap - self.a) / r))
        return phase + sign * math.acos(cos_arg)


def solve_grasp_pose(
    model: mujoco.MjModel,
    body_id: int,
    point_local: np.ndarray,
    arm_joint_ids: np.ndarray,
    target_xz: tuple[float, float],
    pitch_rad: float,
    q_init: np.ndarray,
    *,
    fixed: dict[int, float],
    tol: float = 1e-10,
    max_iter: int = 200,
) -> np.ndarray:
    """Arm joint angles putting `point_local` of body `body_id` at (x, z), gripper pitched.

    The gripper's squeeze axis (body x) is kept along world y, parallel to the arm's pitch
    joints, so the pads stay vertical whatever the pitch: the cube's weight then shears the
    pads and never tips the squeeze. Pitch is the tilt of the gripper's forward direction
    (body -z) away from straight down, positive toward the base. Damped Gauss-Newton with
    finite differences and joint-range clipping; raises ValueError if the target is out of
    reach.
    """
    data = mujoco.MjData(model)
    z_target = np.array([math.sin(pitch_rad), 0.0, math.cos(pitch_rad)])
    arm_joint_ids = np.asarray(arm_joint_ids)
    arm_qpos_adr = model.jnt_qposadr[arm_joint_ids]
    jlo = model.jnt_range[arm_joint_ids, 0]
    jhi = model.jnt_range[arm_joint_ids, 1]
    joints = [j for j in range(len(arm_joint_ids)) if j not in fixed]

    def residual(q: np.ndarray) -> np.ndarray:
        data.qpos[:] = model.qpos0
        data.qpos[arm_qpos_adr] = q
        mujoco.mj_kinematics(model, data)
        rot = data.xmat[body_id].reshape(3, 3)
        pos = data.xpos[body_id] + rot @ point_local
        # orientation rows weighted to metres-ish (0.05 m lever) so both parts converge together
        return np.concatenate(
            [pos[[0, 2]] - target_xz, 0.05 * (rot[:, 2] - z_target), 0.05 * rot[[0, 2], 0]]
        )

    q = np.array(q_init, dtype=float)
    for j, value in fixed.items():
        q[j] = value
    r = residual(q)
    for _ in range(max_iter):
        if float(r @ r) < tol**2:
            break
        jac = np.zeros((r.size, len(joints)))
        for col, j in enumerate(joints):
            dq = q.copy()
            dq[j] += 1e-7
            jac[:, col] = (residual(dq) - r) / 1e-7
        step = -np.linalg.solve(jac.T @ jac + 1e-12 * np.eye(len(joints)), jac.T @ r)
        q[joints] = np.clip(q[joints] + step, jlo[joints], jhi[joints])
        r = residual(q)
    if float(r @ r) >= (100 * tol) ** 2:
        raise ValueError(
            f"grasp pose target_xz={tuple(target_xz)!r}, pitch_rad={pitch_rad!r} is out of "
            f"reach of this arm (residual {math.sqrt(float(r @ r)):.2e}); accepted: a point "
            "of the arm's workspace, e.g. the default (0.24, 0.045) m at pitch -0.6 rad"
        )
    return q
