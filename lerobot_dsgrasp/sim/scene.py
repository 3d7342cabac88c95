"""The MuJoCo grasp scene: Menagerie SO-101, flat parallel jaw pads, a Hookean object, a table.

`GraspScene` compiles the model once (edits: sim/model_edit.py, pads: sim/pads.py, parameters:
sim/scene_config.py) and is reset per trial. The arm is posed by IK with the grasp centre at
(x, z) = (0.24, 0.045) m, pan 0, the gripper pitched 0.6 rad off vertical and rolled so its
squeeze axis is world y, parallel to the pitch joints: the pads stay vertical through the
lift (a straight-down gripper runs wrist_flex into its limit before a 90 mm lift ends).

Which pad carries the force. The paper preset: the cube rests on a frictionless table 20 um
off the fixed pad, so the moving pad squeezes it against a wall and both pads carry the same
normal force (within 1 % up to the top of the lift). The realistic preset places the object
anywhere between the jaws on a table with friction: the moving pad pushes it across first, and
the pads' forces part while it rests on the table.
The "true force" F is the squeeze through the object, the mean of the two pads' normal forces,
so r_hook = F / (k D) is the geometric strain delta / D (delta = F_fixed / 2k + F_moving / 2k;
not under a load along the pads, docs/method.md section 6). The effort signal sees the moving
pad's force, the only load on the gripper motor.

Driving the scene (one call per 50 Hz tick):

    scene = GraspScene()                       # compiles once; reuse across trials
    scene.reset(ObjectParams(k_n_per_m=4000, diameter_m=0.040), seed=0)
    scene.close_gripper(v)                     # moves the gripper goal by v * 20 ms of gap
    scene.set_arm_goal(q5)                     # optional; arm goal for the end of the tick
    scene.step()                               # 10 substeps, goals interpolated across them
    scene.gap_m, scene.effort, scene.force_n, scene.true_strain, scene.joint_positions
Goals are interpolated across a tick's substeps, as the servo's trajectory generator does (a
step per 20 ms jerks the cube in a lift); sim/kinematics.py maps the gripper joint to the gap.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from . import model_edit, pads
from .effort import EffortModel, EffortPreset, get_preset
from .kinematics import JawGapMap
from .motion import ArmPlanner
from .scene_config import ARM_JOINTS, JOINTS, ObjectParams, SceneConfig
from .substeps import Substepper


@dataclass
class _Settled:
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    arm_goal: np.ndarray


class GraspScene:
    """One compiled model, reset per trial; drive it one 50 Hz tick at a time."""

    def __init__(self, config: SceneConfig | None = None):
        self.config = cfg = config or SceneConfig()
        path = (
            Path(cfg.model_path)
            if cfg.model_path is not None
            else model_edit.menagerie_so101_path()
        )
        self.model_path = path
        spec = mujoco.MjSpec.from_file(str(path))
        model_edit.edit_spec(spec, cfg)
        self.model = m = spec.compile()
        self.data = mujoco.MjData(m)
        self._pristine = copy.deepcopy(m)

        name = mujoco.mjtObj
        for joint in JOINTS:
            if mujoco.mj_name2id(m, name.mjOBJ_JOINT, joint) < 0:
                raise ValueError(
                    f"model_path={str(path)!r} has no joint {joint!r}; expected the SO-101 "
                    "joints " + ", ".join(JOINTS)
                )
        self._joint_ids = np.array([m.joint(j).id for j in JOINTS])
        self._qadr = m.jnt_qposadr[self._joint_ids]
        self._dadr = m.jnt_dofadr[self._joint_ids]
        self._act = np.array([model_edit.actuator_for(m, j) for j in JOINTS])
        self._gripper_qadr = int(self._qadr[-1])
        self._gripper_dadr = int(self._dadr[-1])
        self._gripper_range = tuple(float(x) for x in m.jnt_range[self._joint_ids[-1]])
        self._cube_body = m.body("dsgrasp_cube").id
        self._cube_geom = m.geom("dsgrasp_cube").id
        self._cube_qadr = int(m.jnt_qposadr[m.body_jntadr[self._cube_body]])
        self._cube_dadr = int(m.jnt_dofadr[m.body_jntadr[self._cube_body]])
        self._table_geom = m.geom("dsgrasp_table").id
        self._pads = {
            key: pads.Pad.find(m, key, spec_)
            for key, spec_ in zip(pads.PAD_KEYS, (cfg.fixed_pad, cfg.moving_pad), strict=True)
        }
        self._touch_fixed = self._pads["fixed"].sensor_adr
        self._touch_moving = self._pads["moving"].sensor_adr
        self._pad_fixed_geom = self._pads["fixed"].geom
        self._pad_moving_geom = self._pads["moving"].geom
        self._substepper = Substepper(m, self.data, self._act, cfg.substeps)
        self._period = cfg.control_period_s
        self._base_pad_geometry = pads.base_geometry(m, self._pads)

        self.parallel_q, self.reference_gap_m = pads.find_parallel_opening(
            m, self._pads, self._gripper_qadr
        )
        self.jaw = JawGapMap.from_model(
            m, self._joint_ids[-1], lambda d: pads.standard_gap(m, d, self._pads), self.parallel_q
        )
        self._gripper_body = m.body("gripper").id
        self.grasp_center_local = pads.grasp_center_local(
            m, self._pads, self._gripper_qadr, self.parallel_q, self._gripper_body
        )
        self.planner = ArmPlanner(
            self._pristine,
            self._gripper_body,
            self.grasp_center_local,
            self._joint_ids[:-1],
            cfg.grasp_x_m,
            cfg.grasp_z_m,
            cfg.pitch_rad,
        )
        self.grasp_pose = self.planner.grasp_pose
        self._settled: dict[float, _Settled] = {}
        self._arm_act = self._act[:-1]
        self._arm_force_limits = m.actuator_forcerange[self._arm_act, 1].copy()
        # mjData's arrays never move: views of them read Python floats, not numpy scalars
        self._actuator_force_bytes = memoryview(self.data.actuator_force).cast("B")
        self._qpos = memoryview(self.data.qpos)
        self._sensordata = memoryview(self.data.sensordata)

        self.obj: ObjectParams | None = None
        self._gap_offset = 0.0
        self._goal = np.zeros(len(JOINTS))
        self._goal_prev = np.zeros(len(JOINTS))
        self._effort_model: EffortModel | None = None
        self.tick = 0
        self.effort = float("nan")
        self.pad_forces = (0.0, 0.0)
        self._bias_ref = 0.0  # the gripper's bias torque at the grasp pose
        self._goal_speed = 0.0  # the gripper goal's jaw-gap speed over the last tick
        self._uses_goal_speed = False  # the effort model reads it (set per reset)
        # the gripper goal as requested before a bus's raw-tick grid (None: as written)
        self._request_q = self._request_prev_q = None

    def _settle(self, q_open: float) -> _Settled:
        """The arm at the grasp pose after settling under gravity, jaws at q_open.

        Cached per opening and computed on a pristine copy of the model, so the state does
        not depend on which cube the scene held when it was first needed: a trial's result
        must not depend on the order trials ran in.
        """
        key = float(q_open)
        cached = self._settled.get(key)
        if cached is None:
            m = self._pristine
            d = mujoco.MjData(m)
            goal = np.concatenate([self.grasp_pose, [q_open]])
            d.qpos[self._qadr] = goal
            d.ctrl[self._act] = goal
            for _ in range(round(self.config.settle_s / self.config.timestep_s)):
                mujoco.mj_step(m, d)
            cached = _Settled(d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), goal)
            self._settled[key] = cached
        return cached

    # -- per trial ----------------------------------------------------------------------------
    def reset(
        self,
        obj: ObjectParams,
        *,
        seed: int | Sequence[int],
        effort_preset: str | EffortPreset = "paper",
        opening_m: float = 0.002,
    ) -> None:
        """Place a new object between jaws opened `opening_m` wider than it; seed the effort
        noise.

        `seed` is anything numpy.random.default_rng accepts as entropy (an int or ints).

        The object rests on the table `obj.start_clearance_m` off the fixed pad (20 um by
        default: against it; see the module docstring for why). Nothing of the previous trial
        survives a reset.
        """
        if not (math.isfinite(opening_m) and 0.0 < opening_m <= 0.03):
            raise ValueError(f"opening_m={opening_m!r} is invalid; accepted: (0, 0.03] m")
        if obj.start_clearance_m >= opening_m:
            raise ValueError(
                f"start_clearance_m={obj.start_clearance_m!r} is invalid for opening_m="
                f"{opening_m!r}; accepted: a clearance below the opening (the object must fit "
                "between the jaws)"
            )
        m, d, cfg = self.model, self.data, self.config
        self.obj = obj
        diameter = obj.diameter_m
        pads.fit_pads(m, self._pads, self._base_pad_geometry, self.reference_gap_m, diameter)
        self._gap_offset = diameter - self.reference_gap_m
        model_edit.set_object(
            m,
            d,
            obj,
            cube_body=self._cube_body,
            cube_geom=self._cube_geom,
            table_geom=self._table_geom,
            pads=self._pads,
            contact_damping_s=cfg.contact_damping_s,
        )

        half = 0.5 * diameter
        q_open = self.jaw.q(self.reference_gap_m + opening_m)
        settled = self._settle(q_open)
        mujoco.mj_resetData(m, d)
        d.qpos[:] = settled.qpos
        d.qvel[:] = settled.qvel
        # the settled state's cube was parked in free fall; a new cube starts at rest
        d.qvel[self._cube_dadr : self._cube_dadr + 6] = 0.0
        d.ctrl[:] = settled.ctrl
        mujoco.mj_kinematics(m, d)
        fixed_face, normal = pads.face(m, d, self._pads["fixed"])
        center = fixed_face + normal * (half + obj.start_clearance_m)
        yaw = math.atan2(normal[1], normal[0])
        d.qpos[self._cube_qadr : self._cube_qadr + 3] = center
        d.qpos[self._cube_qadr + 3 : self._cube_qadr + 7] = (
            math.cos(0.5 * yaw),
            0.0,
            0.0,
            math.sin(0.5 * yaw),
        )
        table_half_z = m.geom_size[self._table_geom, 2]
        m.geom_pos[self._table_geom] = (center[0], center[1], center[2] - half - table_half_z)
        mujoco.mj_forward(m, d)
        self._bias_ref = float(d.qfrc_bias[self._gripper_dadr])
        self._goal_speed = 0.0

        self._goal = settled.arm_goal.copy()
        self._goal_prev = self._goal.copy()
        self._request_q = self._request_prev_q = None
        preset = get_preset(effort_preset)
        self._effort_model = EffortModel(preset, np.random.default_rng(seed), cfg.control_period_s)
        self._uses_goal_speed = bool(preset.closing_offset or preset.opening_offset)
        self.tick = 0
        self._read_sensors()

    # -- commands (take effect over the next tick) ----------------------------------------------
    def set_arm_goal(self, q_arm: np.ndarray) -> None:
        """Arm joint goals (rad, ARM_JOINTS order), reached linearly across the next tick."""
        q_arm = np.asarray(q_arm, dtype=float)
        # math.isfinite: a lift sets one a tick, and np.isfinite on five numbers was most of it
        if q_arm.shape != (len(ARM_JOINTS),) or not all(map(math.isfinite, q_arm.tolist())):
            raise ValueError(
                f"q_arm={q_arm!r} is invalid; accepted: {len(ARM_JOINTS)} finite angles in rad"
            )
        self._goal[:-1] = q_arm

    def set_gripper_goal(self, q: float, requested_q: float | None = None) -> None:
        """Gripper joint goal (rad), clipped to the joint range. `requested_q`: the goal asked
        for when a bus wrote `q` truncated to its raw-tick grid; the drive reads its friction
        offset while the request moves (sim/effort.py), not only when `q` steps."""
        if not math.isfinite(q):
            raise ValueError(f"gripper goal q={q!r} is invalid; accepted: a finite angle in rad")
        lo, hi = self._gripper_range
        self._goal[-1] = min(max(q, lo), hi)
        if requested_q is not None and math.isfinite(requested_q):
            self._request_q = min(max(requested_q, lo), hi)
            if self._request_prev_q is None:
                self._request_prev_q = float(self._goal_prev[-1])

    def close_gripper(self, v_m_s: float) -> None:
        """Move the gripper goal by v * control period of jaw gap (v > 0 closes).

        This is how a jaw velocity command reaches a position-mode servo: the goal moves each
        tick and the servo follows it (DESIGN.md section 7).
        """
        if not math.isfinite(v_m_s):
            raise ValueError(f"v_m_s={v_m_s!r} is invalid; accepted: a finite speed in m/s")
        gap_goal = self.jaw.gap(self._goal[-1]) - v_m_s * self._period
        self.set_gripper_goal(self.jaw.q(gap_goal))

    def step(self) -> None:
        """One control tick: `substeps` physics steps with goals interpolated across them."""
        prev, goal = self._goal_prev, self._goal
        goal_list = goal.tolist()
        prev_list = prev.tolist()
        # the goal's jaw-gap speed this tick (closing is decreasing q; the gap moves slope * dq)
        moved = goal_list[-1] - prev_list[-1]
        if self._request_q is not None and self._request_prev_q is not None:
            moved, self._request_prev_q = self._request_q - self._request_prev_q, self._request_q
        if self._uses_goal_speed:  # only a drive with a friction offset reads it
            self._goal_speed = -moved * self.jaw.slope(goal_list[-1]) / self._period
        # equal lists are equal goals: a finite a - b is zero exactly when a == b
        self._substepper.tick(prev, goal, goal_list == prev_list)
        self._goal_prev = goal.copy()
        self.tick += 1
        self._read_sensors()

    def _read_sensors(self) -> None:
        sensordata = self._sensordata
        moving = sensordata[self._touch_moving]
        self.pad_forces = (sensordata[self._touch_fixed], moving)
        effort_model = self._effort_model
        preset = effort_model.preset
        bias = speed = 0.0
        if preset.load_per_nm:
            # the servo holds +qfrc_bias; a squeeze drives toward decreasing q (negative
            # torque), so a bias that needs a negative torque reads like a squeeze
            bias = -(float(self.data.qfrc_bias[self._gripper_dadr]) - self._bias_ref)
        if preset.closing_offset or preset.opening_offset:
            speed = self._goal_speed
        self.effort = effort_model.sample(moving, speed, bias)

    def contact_pad_forces(self) -> tuple[float, float]:
        """Pad normal forces summed from the contact list (the touch sensors' cross-check)."""
        return pads.contact_pad_forces(self.data, self._pad_fixed_geom, self._pad_moving_geom)

    def pad_loads(self) -> pads.PadLoads:
        """Per pad, its friction floor and penetration (sim/pads.py `pad_loads`)."""
        return pads.pad_loads(self.model, self.data, self._pad_fixed_geom, self._pad_moving_geom)

    def actuator_forces(self) -> bytes:
        """The actuator forces now as raw bytes (the cheapest copy), for `arm_torque_peak`."""
        return self._actuator_force_bytes.tobytes()

    def arm_torque_peak(self, snapshots: Sequence[bytes]) -> float:
        """Largest |arm actuator force| as a fraction of its force range (1 = saturated) over
        `actuator_forces()` snapshots; 0.0 for none (a NaN force never counts as the peak)."""
        forces = np.frombuffer(b"".join(snapshots)).reshape(len(snapshots), self.model.nu)
        fractions = np.abs(forces[:, self._arm_act]) / self._arm_force_limits
        return float(np.fmax.reduce(fractions, axis=None, initial=0.0))

    # -- readings -------------------------------------------------------------------------------
    @property
    def joint_positions(self) -> np.ndarray:
        """Measured joint angles (rad), JOINTS order (the encoders)."""
        return self.data.qpos[self._qadr].copy()

    @property
    def gripper_q(self) -> float:
        return float(self.data.qpos[self._gripper_qadr])

    @property
    def gripper_goal_q(self) -> float:
        return float(self._goal[-1])

    @property
    def arm_goal(self) -> np.ndarray:
        return self._goal[:-1].copy()

    def gap_from_q(self, q: float) -> float:
        """Jaw gap (m) between this trial's pad faces at gripper angle q."""
        return self.jaw.gap(q) + self._gap_offset

    def q_from_gap(self, gap_m: float) -> float:
        return self.jaw.q(gap_m - self._gap_offset)

    @property
    def gap_m(self) -> float:
        """Jaw gap from the gripper encoder, what the controller sees."""
        # gap_from_q(gripper_q), inlined: the controller reads it every tick
        return self.jaw.gap(self._qpos[self._gripper_qadr]) + self._gap_offset

    @property
    def force_n(self) -> float:
        """True squeeze force through the object (mean of the two pads' normal forces), N."""
        return 0.5 * (self.pad_forces[0] + self.pad_forces[1])

    @property
    def true_strain(self) -> float:
        """r_hook = F / (k D), a fraction (D = the object's size along the grasp axis)."""
        obj = self.obj
        return self.force_n / (obj.k_n_per_m * obj.diameter_m)

    @property
    def cube_body(self) -> int:
        """Body id of the object (cube or bar)."""
        return self._cube_body

    @property
    def object_pos(self) -> np.ndarray:
        return self.data.qpos[self._cube_qadr : self._cube_qadr + 3].copy()

    @property
    def object_quat(self) -> np.ndarray:
        return self.data.qpos[self._cube_qadr + 3 : self._cube_qadr + 7].copy()

    @property
    def object_velocity(self) -> np.ndarray:
        """Linear velocity of the object (world frame), m/s."""
        return self.data.qvel[self._cube_dadr : self._cube_dadr + 3].copy()

    @property
    def grasp_center_pos(self) -> np.ndarray:
        """World position of the point midway between the reference pad faces."""
        d, b = self.data, self._gripper_body
        return d.xpos[b] + d.xmat[b].reshape(3, 3) @ self.grasp_center_local

    def lift_path(self, height_m: float, ticks: int) -> np.ndarray:
        """Arm goals (ticks x 5) raising the grasp centre straight up (sim/motion.py)."""
        return self.planner.lift_path(height_m, ticks)
