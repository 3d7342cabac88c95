"""The edits that turn Menagerie's SO-101 into the grasp scene, in code (DESIGN.md section 8).

The model is Menagerie's `robotstudio_so101`, vendored unmodified under `sim/assets/` with its
license and provenance (sim/assets/robotstudio_so101/PROVENANCE.md), or any MJCF of the same
arm (`model_path`); it is loaded with `mujoco.MjSpec` and modified here, in code. What
`edit_spec` adds before compiling:

- the two flat box pads of `sim/pads.py`, each with a touch sensor over it;
- an object (free body, a cube or a bar) touching only the pads (explicit contact pairs,
  friction 5, elliptic cone, the friction settings of `SceneConfig.contact`) and the table;
  the stock jaw collision geometry never touches it;
- a 2 ms timestep (10 substeps per 50 Hz control tick come from `SceneConfig.substeps`).

Per trial, `set_object` then edits the compiled model for the object of that trial: its
size, mass and friction, and the pad-object contact calibrated to F = k * delta
(sim/contact.py).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco

from .contact import hookean_solimp, hookean_solref, pad_stiffness
from .pads import PAD_KEYS, TOUCH_SITE_MARGIN_M, Pad

if TYPE_CHECKING:
    from .scene_config import ObjectParams, SceneConfig

MENAGERIE_SO101 = Path(__file__).parent / "assets" / "robotstudio_so101" / "so101.xml"
CUBE_GROUP_BIT = 2  # contype/conaffinity bit shared only by the cube and the table


def menagerie_so101_path() -> Path:
    """The Menagerie SO-101 MJCF shipped with this package (the default `model_path`)."""
    if not MENAGERIE_SO101.is_file():
        raise FileNotFoundError(
            f"the vendored Menagerie SO-101 model {MENAGERIE_SO101} is missing (a broken install "
            "of lerobot_robot_dsgrasp: reinstall it), or set model_path to an MJCF of the SO-101"
        )
    return MENAGERIE_SO101


def edit_spec(spec: mujoco.MjSpec, cfg: SceneConfig) -> None:
    """Options, pads with their touch sensors, the cube, the table and the pad-cube pairs."""
    spec.option.timestep = cfg.timestep_s
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    contact = cfg.contact_settings
    spec.option.impratio = contact.impratio
    spec.option.noslip_iterations = contact.noslip_iterations
    spec.option.tolerance = contact.solver_tolerance
    spec.option.iterations = cfg.solver_iterations
    if not cfg.arm_collisions:
        for geom in spec.geoms:
            geom.contype = 0
            geom.conaffinity = 0
    box = mujoco.mjtGeom.mjGEOM_BOX
    for key, pad in zip(PAD_KEYS, (cfg.fixed_pad, cfg.moving_pad), strict=True):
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
    for key in PAD_KEYS:
        spec.add_pair(
            name=f"dsgrasp_pair_{key}",
            geomname1=f"dsgrasp_pad_{key}",
            geomname2="dsgrasp_cube",
            condim=3,
            friction=[5.0, 5.0, 0.005, 0.0001, 0.0001],
            solref=[-1000.0, -1.0],  # replaced per trial by the Hookean calibration
            solreffriction=list(contact.friction_solref()),
            solimp=hookean_solimp(),
        )


def actuator_for(m: mujoco.MjModel, joint: str) -> int:
    """The actuator driving `joint` (Menagerie's position servos)."""
    jid = m.joint(joint).id
    for a in range(m.nu):
        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_trnid[a, 0] == jid:
            return a
    raise ValueError(f"model has no actuator driving joint {joint!r}")


def set_object(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    obj: ObjectParams,
    *,
    cube_body: int,
    cube_geom: int,
    table_geom: int,
    pads: dict[str, Pad],
    contact_damping_s: float,
) -> None:
    """This trial's object in the compiled model: size, mass, friction and the Hookean pairs."""
    diameter = obj.diameter_m
    if obj.shape == "cube":
        half = 0.5 * diameter
        m.geom_size[cube_geom] = half
        m.geom_rbound[cube_geom] = half * math.sqrt(3.0)
        m.geom_aabb[cube_geom, 3:] = half
        m.body_inertia[cube_body] = obj.mass_kg * diameter**2 / 6.0
    else:
        sx, sy, sz = obj.size_m
        halves = (0.5 * sx, 0.5 * sy, 0.5 * sz)
        m.geom_size[cube_geom] = halves
        m.geom_rbound[cube_geom] = math.sqrt(sum(h * h for h in halves))
        m.geom_aabb[cube_geom, 3:] = halves
        # a solid box: I_x = m (y^2 + z^2) / 12, and so on
        m.body_inertia[cube_body] = (
            obj.mass_kg * (sy * sy + sz * sz) / 12.0,
            obj.mass_kg * (sx * sx + sz * sz) / 12.0,
            obj.mass_kg * (sx * sx + sy * sy) / 12.0,
        )
    m.body_mass[cube_body] = obj.mass_kg
    # geom-geom friction is the max of the two geoms': both carry the table's value
    m.geom_friction[cube_geom, 0] = obj.table_friction
    m.geom_friction[table_geom, 0] = obj.table_friction
    mujoco.mj_setConst(m, d)  # body_invweight0 (the calibration's tran) follows the mass
    for pad in pads.values():
        tran = m.body_invweight0[pad.body, 0] + m.body_invweight0[cube_body, 0]
        m.pair_solref[pad.pair] = hookean_solref(
            pad_stiffness(obj.k_n_per_m), tran, damping_time_s=contact_damping_s
        )
        m.pair_friction[pad.pair, :2] = obj.friction
