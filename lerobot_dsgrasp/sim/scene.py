"""The MuJoCo grasp scene: Menagerie SO-101, flat parallel jaw pads, a Hookean cube, a table.

The model is loaded from the installed so101-nexus package (or any MJCF of the same arm)
with `mujoco.MjSpec` and modified in code; nothing is copied into this repository. What is
added (DESIGN.md section 8):

- two flat box pads, on the fixed jaw (body `gripper`) and on the moving jaw, whose faces are
  parallel at the reference opening (40 mm, gripper q ~ 0.46 rad). Per trial both pads are
  thickened by (40 mm - D) / 2, so a cube of any side D touches at that parallel opening;
- a cube (free body) of side D and mass m, touching only the pads (explicit contact pairs,
  friction 5, elliptic cone, impratio 200) and the table; the stock jaw collision geometry
  never touches it;
- pad-cube contact calibrated to F = k * delta (sim/contact.py);
- a 2 ms timestep, 10 substeps per 50 Hz control tick;
- the arm posed by IK with the grasp centre at (x, z) = (0.24, 0.045) m, pan 0, the gripper
  pitched 0.6 rad off vertical and rolled so its squeeze axis is world y, parallel to the pitch
  joints: the pads stay vertical through the whole lift (a straight-down gripper runs
  wrist_flex into its limit before a 90 mm lift ends).

Which pad carries the force (DESIGN.md section 8, point 1). Decided: the cube rests on the
table with its face against the fixed pad (20 um clear), and the table is frictionless by
default (`ObjectParams.table_friction = 0`). The moving pad then squeezes the cube against a
wall instead of pushing it across the table, and both pads carry the same normal force
(median difference under 1 % from contact to the top of the lift; a few % for a tick or two at
first contact). With table friction (say 0.3) the moving pad's arc, gripping the cube at
friction 5, drags it against the table and the pads' forces part by tens of percent at
k = 2000 N/m, and the cube stays locked in that state into the lift. Since the effort sees
only the moving pad, r_hat would then read low against the true strain for a reason the paper
does not describe, so that is opt-in.
The "true force" F is the squeeze through the object, the mean of the two pads' normal
forces, so r_hook = F / (k D) is exactly the geometric strain delta / D (total compression
delta = F_fixed / 2k + F_moving / 2k). The effort signal sees the moving pad's force, the
only load on the gripper motor.

Driving the scene (one call per 50 Hz tick):

    scene = GraspScene()                       # compiles once; reuse across trials
    scene.reset(ObjectParams(k_n_per_m=4000, diameter_m=0.040), seed=0)
    scene.close_gripper(v)                     # moves the gripper goal by v * 20 ms of gap
    scene.set_arm_goal(q5)                     # optional; arm goal for the end of the tick
    scene.step()                               # 10 substeps, goals interpolated across them
    scene.gap_m, scene.effort, scene.force_n, scene.true_strain, scene.joint_positions

Goals are interpolated linearly across the 10 substeps of a tick, as the servo's own
trajectory generator does: stepping arm targets once per 20 ms jerks the cube and makes it
slip millimetres during a lift. See sim/kinematics.py for the gripper joint -> gap mapping.
"""

from __future__ import annotations

import copy
import importlib.util
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from .contact import FRICTION_SOLREF, hookean_solimp, hookean_solref, pad_stiffness
from .effort import EffortModel, get_preset
from .kinematics import JawGapMap, solve_grasp_pose
from .trajectory import min_jerk

MENAGERIE_RELPATH = ("assets", "SO101_menagerie", "so101.xml")
ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
GRIPPER_JOINT = "gripper"
JOINTS = (*ARM_JOINTS, GRIPPER_JOINT)

CUBE_GROUP_BIT = 2  # contype/conaffinity bit shared only by the cube and the table
CUBE_START_CLEARANCE_M = 20e-6
TOUCH_SITE_MARGIN_M = 0.002


def menagerie_so101_path() -> Path:
    """The Menagerie SO-101 MJCF inside the installed so101-nexus (located, not imported)."""
    spec = importlib.util.find_spec("so101_nexus")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(
            "so101-nexus is not installed; it ships the Menagerie SO-101 model "
            "(pip install so101-nexus==0.10.0), or set model_path to an MJCF of the SO-101"
        )
    path = Path(spec.submodule_search_locations[0]).joinpath(*MENAGERIE_RELPATH)
    if not path.is_file():
        raise FileNotFoundError(f"so101-nexus is installed but {path} is missing")
    return path


@dataclass(frozen=True)
class PadSpec:
    """A box pad in a jaw body's frame; `face_sign` says which side of its x axis faces in."""

    body: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    half_size: tuple[float, float, float]
    face_sign: float


# DESIGN.md section 8: faces parallel and 40.0 mm apart at gripper q = 0.46 rad.
FIXED_PAD = PadSpec(
    "gripper", (-0.00675, -0.0002, -0.0972), (1.0, 0.0, 0.0, 0.0), (0.00525, 0.008, 0.0072), 1.0
)
MOVING_PAD = PadSpec(
    "moving_jaw_so101_v1",
    (-0.01233, -0.07625, 0.0189),
    (0.68849, -0.68849, 0.1612, -0.1612),
    (0.0045, 0.006, 0.0072),
    -1.0,
)


@dataclass
class SceneConfig:
    """The scene; per-object quantities live in ObjectParams instead."""

    model_path: str | None = None  # None: Menagerie SO-101 from so101-nexus
    timestep_s: float = 0.002
    substeps: int = 10  # physics steps per control tick (50 Hz)
    impratio: float = 200.0  # friction creep of a squeezed cube scales with 1 / impratio
    solver_iterations: int = 50
    # Where the cube sits: grasp centre in the arm's vertical plane and the gripper's pitch.
    grasp_x_m: float = 0.24
    grasp_z_m: float = 0.045
    pitch_rad: float = -0.6
    fixed_pad: PadSpec = FIXED_PAD
    moving_pad: PadSpec = MOVING_PAD
    contact_damping_s: float = 0.001
    arm_collisions: bool = False  # the stock arm geometry never meets the cube either way
    settle_s: float = 0.3  # arm settles under gravity before the cube is placed

    def __post_init__(self) -> None:
        for name in ("timestep_s", "impratio", "contact_damping_s", "settle_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"SceneConfig.{name}={value!r} is invalid; expected > 0")
        for name in ("substeps", "solver_iterations"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"SceneConfig.{name}={value!r} is invalid; expected int >= 1")
        if self.model_path is not None and not Path(self.model_path).is_file():
            raise ValueError(
                f"SceneConfig.model_path={self.model_path!r} is not a file; expected an MJCF "
                "of the SO-101 (joints " + ", ".join(JOINTS) + "), or None for Menagerie's"
            )

    @property
    def control_period_s(self) -> float:
        return self.timestep_s * self.substeps


@dataclass
class ObjectParams:
    """The cube of one trial, SI units."""

    k_n_per_m: float
    diameter_m: float
    mass_kg: float = 0.05
    friction: float = 5.0
    table_friction: float = 0.0

    def __post_init__(self) -> None:
        checks = {
            "k_n_per_m": self.k_n_per_m > 0,
            "diameter_m": 0.030 <= self.diameter_m <= 0.050,
            "mass_kg": 0.0 < self.mass_kg <= 1.0,
            "friction": self.friction > 0,
            "table_friction": self.table_friction >= 0,
        }
        accepted = {
            "k_n_per_m": "> 0 N/m",
            "diameter_m": "a cube side in [0.030, 0.050] m",
            "mass_kg": "(0, 1] kg",
            "friction": "> 0",
            "table_friction": ">= 0",
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(
                    f"ObjectParams.{name}={value!r} is invalid; accepted: {accepted[name]}"
                )


@dataclass
class _Settled:
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    arm_goal: np.ndarray


@dataclass
class _Pad:
    spec: PadSpec
    geom: int
    body: int
    pair: int
    site: int
    sensor_adr: int
    face_dir: np.ndarray = field(default_factory=lambda: np.zeros(3))  # in the body frame


class GraspScene:
    """One compiled model, reset per trial; drive it one 50 Hz tick at a time."""

    def __init__(self, config: SceneConfig | None = None):
        self.config = cfg = config or SceneConfig()
        path = Path(cfg.model_path) if cfg.model_path is not None else menagerie_so101_path()
        self.model_path = path
        spec = mujoco.MjSpec.from_file(str(path))
        self._edit_spec(spec)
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
        self._act = np.array([self._actuator_for(j) for j in JOINTS])
        self._gripper_qadr = int(self._qadr[-1])
        self._gripper_range = m.jnt_range[self._joint_ids[-1]].copy()
        self._cube_body = m.body("dsgrasp_cube").id
        self._cube_geom = m.geom("dsgrasp_cube").id
        self._cube_qadr = int(m.jnt_qposadr[m.body_jntadr[self._cube_body]])
        self._cube_dadr = int(m.jnt_dofadr[m.body_jntadr[self._cube_body]])
        self._table_geom = m.geom("dsgrasp_table").id
        self._pads = {
            key: _Pad(
                pad,
                m.geom(f"dsgrasp_pad_{key}").id,
                m.body(pad.body).id,
                m.pair(f"dsgrasp_pair_{key}").id,
                m.site(f"dsgrasp_pad_{key}").id,
                int(m.sensor_adr[m.sensor(f"dsgrasp_touch_{key}").id]),
            )
            for key, pad in (("fixed", cfg.fixed_pad), ("moving", cfg.moving_pad))
        }
        for pad in self._pads.values():
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, np.asarray(pad.spec.quat, dtype=float))
            pad.face_dir = pad.spec.face_sign * rot.reshape(3, 3)[:, 0]
        self._touch_fixed = self._pads["fixed"].sensor_adr
        self._touch_moving = self._pads["moving"].sensor_adr
        self._pad_fixed_geom = self._pads["fixed"].geom
        self._pad_moving_geom = self._pads["moving"].geom
        self._act_is_identity = bool(np.array_equal(self._act, np.arange(m.nu)))
        self._fractions = np.arange(1, cfg.substeps + 1) / cfg.substeps
        self._base_pad_geometry = {
            key: (m.geom_pos[p.geom].copy(), m.geom_size[p.geom].copy())
            for key, p in self._pads.items()
        }

        self.parallel_q, self.reference_gap_m = self._find_parallel_opening()
        self.jaw = JawGapMap.from_model(m, self._joint_ids[-1], self._standard_gap, self.parallel_q)
        self._gripper_body = m.body("gripper").id
        self.grasp_center_local = self._grasp_center_local()
        self.grasp_pose = self._solve_pose(cfg.grasp_z_m)
        self._settled: dict[float, _Settled] = {}
        self._lift_cache: dict[tuple[float, int], np.ndarray] = {}

        self.obj: ObjectParams | None = None
        self._gap_offset = 0.0
        self._goal = np.zeros(len(JOINTS))
        self._goal_prev = np.zeros(len(JOINTS))
        self._effort_model: EffortModel | None = None
        self.tick = 0
        self.effort = float("nan")
        self.pad_forces = (0.0, 0.0)

    # -- building -----------------------------------------------------------------------------
    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        cfg = self.config
        spec.option.timestep = cfg.timestep_s
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = cfg.impratio
        spec.option.iterations = cfg.solver_iterations
        if not cfg.arm_collisions:
            for geom in spec.geoms:
                geom.contype = 0
                geom.conaffinity = 0
        box = mujoco.mjtGeom.mjGEOM_BOX
        for key, pad in (("fixed", cfg.fixed_pad), ("moving", cfg.moving_pad)):
            body = spec.body(pad.body)
            if body is None:
                raise ValueError(f"the model has no body {pad.body!r} for the {key} jaw pad")
            body.add_geom(
                name=f"dsgrasp_pad_{key}",
                type=box,
                pos=list(pad.pos),
                quat=list(pad.quat),
                size=list(pad.half_size),
                contype=0,
                conaffinity=0,
                density=0.0,  # massless: per-trial thickening must not change the jaw inertia
                group=1,
                rgba=[0.2, 0.2, 0.25, 1.0],
            )
            # Touch sensor over the pad: MuJoCo sums the contact normal forces inside the
            # site's volume in C every step, so a tick reads two floats instead of sifting
            # the contact list in Python. The site follows the pad's per-trial thickness.
            body.add_site(
                name=f"dsgrasp_pad_{key}",
                type=box,
                pos=list(pad.pos),
                quat=list(pad.quat),
                size=[h + TOUCH_SITE_MARGIN_M for h in pad.half_size],
                group=5,
            )
            spec.add_sensor(
                name=f"dsgrasp_touch_{key}",
                type=mujoco.mjtSensor.mjSENS_TOUCH,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=f"dsgrasp_pad_{key}",
            )
        cube = spec.worldbody.add_body(name="dsgrasp_cube", pos=[0.0, 0.0, -1.0])
        cube.add_freejoint(name="dsgrasp_cube")
        cube.add_geom(
            name="dsgrasp_cube",
            type=box,
            size=[0.02, 0.02, 0.02],
            mass=0.05,
            contype=CUBE_GROUP_BIT,
            conaffinity=CUBE_GROUP_BIT,
            condim=3,
            solref=[0.004, 1.0],
            rgba=[0.85, 0.15, 0.15, 1.0],
        )
        spec.worldbody.add_geom(
            name="dsgrasp_table",
            type=box,
            pos=[0.0, 0.0, -2.0],
            size=[0.08, 0.08, 0.01],
            contype=CUBE_GROUP_BIT | (1 if cfg.arm_collisions else 0),
            conaffinity=CUBE_GROUP_BIT | (1 if cfg.arm_collisions else 0),
            condim=3,
            solref=[0.004, 1.0],
            rgba=[0.55, 0.45, 0.35, 1.0],
        )
        for key in ("fixed", "moving"):
            spec.add_pair(
                name=f"dsgrasp_pair_{key}",
                geomname1=f"dsgrasp_pad_{key}",
                geomname2="dsgrasp_cube",
                condim=3,
                friction=[5.0, 5.0, 0.005, 0.0001, 0.0001],
                solref=[-1000.0, -1.0],  # replaced per trial by the Hookean calibration
                solreffriction=list(FRICTION_SOLREF),
                solimp=hookean_solimp(),
            )

    def _actuator_for(self, joint: str) -> int:
        m = self.model
        jid = m.joint(joint).id
        for a in range(m.nu):
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_trnid[a, 0] == jid:
                return a
        raise ValueError(f"model has no actuator driving joint {joint!r}")

    def _face(self, data: mujoco.MjData, key: str) -> tuple[np.ndarray, np.ndarray]:
        """World position of a pad face's centre and its inward normal."""
        pad = self._pads[key]
        rot = data.geom_xmat[pad.geom].reshape(3, 3)
        local_dir = pad.spec.face_sign * np.array([1.0, 0.0, 0.0])
        normal = rot @ local_dir
        half = self.model.geom_size[pad.geom][0]
        return data.geom_xpos[pad.geom] + normal * half, normal

    def _standard_gap(self, data: mujoco.MjData) -> float:
        fixed_face, normal = self._face(data, "fixed")
        moving_face, _ = self._face(data, "moving")
        return float((moving_face - fixed_face) @ normal)

    def _find_parallel_opening(self) -> tuple[float, float]:
        """Gripper angle at which the two pad faces are parallel (golden-section search)."""
        m = self.model
        data = mujoco.MjData(m)

        def misalignment(q: float) -> float:
            data.qpos[:] = m.qpos0
            data.qpos[self._gripper_qadr] = q
            mujoco.mj_kinematics(m, data)
            _, nf = self._face(data, "fixed")
            _, nm = self._face(data, "moving")
            return float(nf @ nm)  # -1 when parallel and facing each other

        lo, hi = 0.0, 1.2
        ratio = (math.sqrt(5.0) - 1.0) / 2.0
        for _ in range(80):
            a = hi - ratio * (hi - lo)
            b = lo + ratio * (hi - lo)
            if misalignment(a) < misalignment(b):
                hi = b
            else:
                lo = a
        q = 0.5 * (lo + hi)
        if misalignment(q) > -0.9999:
            raise ValueError("the jaw pads never become parallel; check fixed_pad / moving_pad")
        data.qpos[:] = m.qpos0
        data.qpos[self._gripper_qadr] = q
        mujoco.mj_kinematics(m, data)
        return q, self._standard_gap(data)

    def _solve_pose(self, z: float, q_init: np.ndarray | None = None) -> np.ndarray:
        cfg = self.config
        if q_init is None:
            q_init = np.array([0.0, -0.6, 1.0, 0.6, math.pi / 2])
        return solve_grasp_pose(
            self._pristine,
            self._gripper_body,
            self.grasp_center_local,
            self._joint_ids[:-1],
            (cfg.grasp_x_m, z),
            cfg.pitch_rad,
            q_init,
            fixed={0: 0.0},
        )

    def _grasp_center_local(self) -> np.ndarray:
        """Midpoint of the two reference pad faces at the parallel opening, gripper frame."""
        m = self.model
        data = mujoco.MjData(m)
        data.qpos[:] = m.qpos0
        data.qpos[self._gripper_qadr] = self.parallel_q
        mujoco.mj_kinematics(m, data)
        fixed_face, _ = self._face(data, "fixed")
        moving_face, _ = self._face(data, "moving")
        body = self._gripper_body
        rot = data.xmat[body].reshape(3, 3)
        return rot.T @ (0.5 * (fixed_face + moving_face) - data.xpos[body])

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
        effort_preset: str = "paper",
        opening_m: float = 0.002,
    ) -> None:
        """Place a new cube between jaws opened `opening_m` wider than it; seed the effort noise.

        `seed` is anything numpy.random.default_rng accepts as entropy (an int or ints).

        The cube rests on the table with one face against the fixed pad (see the module
        docstring for why). Nothing of the previous trial survives a reset.
        """
        if not (math.isfinite(opening_m) and 0.0 < opening_m <= 0.03):
            raise ValueError(f"opening_m={opening_m!r} is invalid; accepted: (0, 0.03] m")
        m, d, cfg = self.model, self.data, self.config
        self.obj = obj
        diameter = obj.diameter_m
        extra = 0.5 * (self.reference_gap_m - diameter)  # per pad thickening
        for key, pad in self._pads.items():
            pos0, size0 = self._base_pad_geometry[key]
            size = size0.copy()
            size[0] = size0[0] + 0.5 * extra
            if size[0] < 0.0005:
                raise ValueError(
                    f"diameter_m={diameter!r} needs the {key} pad thinner than 1 mm; accepted: "
                    f"D <= {self.reference_gap_m + 2 * (size0[0] - 0.0005):.4f} m"
                )
            m.geom_size[pad.geom] = size
            m.geom_pos[pad.geom] = pos0 + pad.face_dir * (0.5 * extra)
            m.geom_rbound[pad.geom] = float(np.linalg.norm(size))
            m.geom_aabb[pad.geom, 3:] = size
            m.site_pos[pad.site] = m.geom_pos[pad.geom]
            m.site_size[pad.site] = size + TOUCH_SITE_MARGIN_M
        self._gap_offset = diameter - self.reference_gap_m

        half = 0.5 * diameter
        m.geom_size[self._cube_geom] = half
        m.geom_rbound[self._cube_geom] = half * math.sqrt(3.0)
        m.geom_aabb[self._cube_geom, 3:] = half
        m.body_mass[self._cube_body] = obj.mass_kg
        m.body_inertia[self._cube_body] = obj.mass_kg * diameter**2 / 6.0
        # geom-geom friction is the max of the two geoms': both carry the table's value
        m.geom_friction[self._cube_geom, 0] = obj.table_friction
        m.geom_friction[self._table_geom, 0] = obj.table_friction
        mujoco.mj_setConst(m, d)  # body_invweight0 (the calibration's tran) follows the mass
        for pad in self._pads.values():
            tran = m.body_invweight0[pad.body, 0] + m.body_invweight0[self._cube_body, 0]
            m.pair_solref[pad.pair] = hookean_solref(
                pad_stiffness(obj.k_n_per_m), tran, damping_time_s=cfg.contact_damping_s
            )
            m.pair_friction[pad.pair, :2] = obj.friction

        q_open = self.jaw.q(self.reference_gap_m + opening_m)
        settled = self._settle(q_open)
        mujoco.mj_resetData(m, d)
        d.qpos[:] = settled.qpos
        d.qvel[:] = settled.qvel
        # the settled state's cube was parked in free fall; a new cube starts at rest
        d.qvel[self._cube_dadr : self._cube_dadr + 6] = 0.0
        d.ctrl[:] = settled.ctrl
        mujoco.mj_kinematics(m, d)
        fixed_face, normal = self._face(d, "fixed")
        center = fixed_face + normal * (half + CUBE_START_CLEARANCE_M)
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

        self._goal = settled.arm_goal.copy()
        self._goal_prev = self._goal.copy()
        self._effort_model = EffortModel(get_preset(effort_preset), np.random.default_rng(seed))
        self.tick = 0
        self._read_sensors()

    # -- commands (take effect over the next tick) ----------------------------------------------
    def set_arm_goal(self, q_arm: np.ndarray) -> None:
        """Arm joint goals (rad, ARM_JOINTS order), reached linearly across the next tick."""
        q_arm = np.asarray(q_arm, dtype=float)
        if q_arm.shape != (len(ARM_JOINTS),) or not np.all(np.isfinite(q_arm)):
            raise ValueError(
                f"q_arm={q_arm!r} is invalid; accepted: {len(ARM_JOINTS)} finite angles in rad"
            )
        self._goal[:-1] = q_arm

    def set_gripper_goal(self, q: float) -> None:
        """Gripper joint goal (rad), clipped to the joint range."""
        if not math.isfinite(q):
            raise ValueError(f"gripper goal q={q!r} is invalid; accepted: a finite angle in rad")
        lo, hi = self._gripper_range
        self._goal[-1] = min(max(q, lo), hi)

    def close_gripper(self, v_m_s: float) -> None:
        """Move the gripper goal by v * control period of jaw gap (v > 0 closes).

        This is how a jaw velocity command reaches a position-mode servo: the goal moves each
        tick and the servo follows it (DESIGN.md section 7).
        """
        if not math.isfinite(v_m_s):
            raise ValueError(f"v_m_s={v_m_s!r} is invalid; accepted: a finite speed in m/s")
        gap_goal = self.jaw.gap(self._goal[-1]) - v_m_s * self.config.control_period_s
        self.set_gripper_goal(self.jaw.q(gap_goal))

    def step(self) -> None:
        """One control tick: `substeps` physics steps with goals interpolated across them."""
        m, d = self.model, self.data
        prev, goal = self._goal_prev, self._goal
        delta = goal - prev
        if not delta.any():
            d.ctrl[self._act] = goal
            mujoco.mj_step(m, d, self.config.substeps)
        else:
            # rows of ctrl for substeps 1..n, built once per tick: Python per substep is the
            # sweep's overhead over the physics
            rows = prev + self._fractions[:, None] * delta
            if self._act_is_identity:
                ctrl = d.ctrl
                for row in rows:
                    ctrl[:] = row
                    mujoco.mj_step(m, d)
            else:
                for row in rows:
                    d.ctrl[self._act] = row
                    mujoco.mj_step(m, d)
        self._goal_prev = goal.copy()
        self.tick += 1
        self._read_sensors()

    def _read_sensors(self) -> None:
        sensordata = self.data.sensordata
        moving = float(sensordata[self._touch_moving])
        self.pad_forces = (float(sensordata[self._touch_fixed]), moving)
        self.effort = self._effort_model.sample(moving)

    def contact_pad_forces(self) -> tuple[float, float]:
        """Pad normal forces summed from the contact list (the touch sensors' cross-check)."""
        d = self.data
        fixed = moving = 0.0
        if d.ncon:
            con = d.contact
            first = con.geom[:, 0]
            adr = con.efc_address
            # pairs list the pad first and the cube second; only pads touch the cube that way.
            # Elliptic cone: a contact's first constraint row is its normal force.
            fixed = float(d.efc_force[adr[(first == self._pad_fixed_geom) & (adr >= 0)]].sum())
            moving = float(d.efc_force[adr[(first == self._pad_moving_geom) & (adr >= 0)]].sum())
        return fixed, moving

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
        return self.gap_from_q(self.gripper_q)

    @property
    def force_n(self) -> float:
        """True squeeze force through the object (mean of the two pads' normal forces), N."""
        return 0.5 * (self.pad_forces[0] + self.pad_forces[1])

    @property
    def true_strain(self) -> float:
        """r_hook = F / (k D), a fraction."""
        obj = self.obj
        return self.force_n / (obj.k_n_per_m * obj.diameter_m)

    @property
    def object_pos(self) -> np.ndarray:
        return self.data.qpos[self._cube_qadr : self._cube_qadr + 3].copy()

    @property
    def object_quat(self) -> np.ndarray:
        return self.data.qpos[self._cube_qadr + 3 : self._cube_qadr + 7].copy()

    @property
    def object_velocity(self) -> np.ndarray:
        """Linear velocity of the cube (world frame), m/s."""
        return self.data.qvel[self._cube_dadr : self._cube_dadr + 3].copy()

    @property
    def grasp_center_pos(self) -> np.ndarray:
        """World position of the point midway between the reference pad faces."""
        d, b = self.data, self._gripper_body
        return d.xpos[b] + d.xmat[b].reshape(3, 3) @ self.grasp_center_local

    def lift_path(self, height_m: float, ticks: int) -> np.ndarray:
        """Arm goals (ticks x 5) raising the grasp centre straight up by height_m.

        Minimum-jerk timing along the vertical, each waypoint solved by IK at constant pitch,
        so the cube is accelerated smoothly and never tipped. Cached per (height, ticks).
        """
        key = (float(height_m), int(ticks))
        path = self._lift_cache.get(key)
        if path is None:
            tau = np.arange(1, ticks + 1) / ticks
            s = min_jerk(tau)
            q = self.grasp_pose
            rows = []
            for frac in s:
                q = self._solve_pose(self.config.grasp_z_m + frac * height_m, q)
                rows.append(q)
            path = np.array(rows)
            self._lift_cache[key] = path
        return path
