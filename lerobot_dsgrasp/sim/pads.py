"""The two flat jaw pads of the grasp scene: where they sit, where their faces are, and how
they are thickened per trial.

Menagerie's stock jaw collision geoms touch a cube at many points, so "k" is undefined for
them. Two flat box pads, on the fixed jaw (body `gripper`) and on the moving jaw, give a clean
sandwich instead; their faces are parallel at the reference opening (40 mm, gripper
q ~ 0.46 rad, DESIGN.md section 8). Per trial both pads are thickened by (40 mm - D) / 2, so a
cube of any side D touches at that parallel opening.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

TOUCH_SITE_MARGIN_M = 0.002
PAD_KEYS = ("fixed", "moving")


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
class Pad:
    """A pad in the compiled model: its ids, and its inward face direction in the body frame."""

    spec: PadSpec
    geom: int
    body: int
    pair: int
    site: int
    sensor_adr: int
    face_dir: np.ndarray = field(default_factory=lambda: np.zeros(3))  # in the body frame

    @classmethod
    def find(cls, m: mujoco.MjModel, key: str, spec: PadSpec) -> Pad:
        """The pad `key` ("fixed" | "moving") that `model_edit.edit_spec` added to the model."""
        pad = cls(
            spec,
            m.geom(f"dsgrasp_pad_{key}").id,
            m.body(spec.body).id,
            m.pair(f"dsgrasp_pair_{key}").id,
            m.site(f"dsgrasp_pad_{key}").id,
            int(m.sensor_adr[m.sensor(f"dsgrasp_touch_{key}").id]),
        )
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(spec.quat, dtype=float))
        pad.face_dir = spec.face_sign * rot.reshape(3, 3)[:, 0]
        return pad


def face(m: mujoco.MjModel, data: mujoco.MjData, pad: Pad) -> tuple[np.ndarray, np.ndarray]:
    """World position of a pad face's centre and its inward normal."""
    rot = data.geom_xmat[pad.geom].reshape(3, 3)
    local_dir = pad.spec.face_sign * np.array([1.0, 0.0, 0.0])
    normal = rot @ local_dir
    half = m.geom_size[pad.geom][0]
    return data.geom_xpos[pad.geom] + normal * half, normal


def standard_gap(m: mujoco.MjModel, data: mujoco.MjData, pads: dict[str, Pad]) -> float:
    """Distance from the fixed pad's face plane to the moving pad's face centre."""
    fixed_face, normal = face(m, data, pads["fixed"])
    moving_face, _ = face(m, data, pads["moving"])
    return float((moving_face - fixed_face) @ normal)


def find_parallel_opening(
    m: mujoco.MjModel, pads: dict[str, Pad], gripper_qadr: int
) -> tuple[float, float]:
    """Gripper angle at which the two pad faces are parallel (golden-section search), and the
    gap there."""
    data = mujoco.MjData(m)

    def misalignment(q: float) -> float:
        data.qpos[:] = m.qpos0
        data.qpos[gripper_qadr] = q
        mujoco.mj_kinematics(m, data)
        _, nf = face(m, data, pads["fixed"])
        _, nm = face(m, data, pads["moving"])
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
    data.qpos[gripper_qadr] = q
    mujoco.mj_kinematics(m, data)
    return q, standard_gap(m, data, pads)


def grasp_center_local(
    m: mujoco.MjModel, pads: dict[str, Pad], gripper_qadr: int, parallel_q: float, body: int
) -> np.ndarray:
    """Midpoint of the two reference pad faces at the parallel opening, in `body`'s frame."""
    data = mujoco.MjData(m)
    data.qpos[:] = m.qpos0
    data.qpos[gripper_qadr] = parallel_q
    mujoco.mj_kinematics(m, data)
    fixed_face, _ = face(m, data, pads["fixed"])
    moving_face, _ = face(m, data, pads["moving"])
    rot = data.xmat[body].reshape(3, 3)
    return rot.T @ (0.5 * (fixed_face + moving_face) - data.xpos[body])


def base_geometry(m: mujoco.MjModel, pads: dict[str, Pad]) -> dict[str, tuple[np.ndarray, ...]]:
    """Each pad's compiled (pos, size), the reference every per-trial thickening starts from."""
    return {key: (m.geom_pos[p.geom].copy(), m.geom_size[p.geom].copy()) for key, p in pads.items()}


def fit_pads(
    m: mujoco.MjModel,
    pads: dict[str, Pad],
    base: dict[str, tuple[np.ndarray, ...]],
    reference_gap_m: float,
    diameter: float,
) -> None:
    """Thicken both pads (and their touch sites) so a cube of side `diameter` touches them at
    the parallel opening."""
    extra = 0.5 * (reference_gap_m - diameter)  # per pad thickening
    for key, pad in pads.items():
        pos0, size0 = base[key]
        size = size0.copy()
        size[0] = size0[0] + 0.5 * extra
        if size[0] < 0.0005:
            raise ValueError(
                f"diameter_m={diameter!r} needs the {key} pad thinner than 1 mm; accepted: "
                f"D <= {reference_gap_m + 2 * (size0[0] - 0.0005):.4f} m"
            )
        m.geom_size[pad.geom] = size
        m.geom_pos[pad.geom] = pos0 + pad.face_dir * (0.5 * extra)
        m.geom_rbound[pad.geom] = float(np.linalg.norm(size))
        m.geom_aabb[pad.geom, 3:] = size
        m.site_pos[pad.site] = m.geom_pos[pad.geom]
        m.site_size[pad.site] = size + TOUCH_SITE_MARGIN_M


def contact_pad_forces(
    data: mujoco.MjData, fixed_geom: int, moving_geom: int
) -> tuple[float, float]:
    """Pad normal forces summed from the contact list (the touch sensors' cross-check)."""
    fixed = moving = 0.0
    if data.ncon:
        con = data.contact
        first = con.geom[:, 0]
        adr = con.efc_address
        # pairs list the pad first and the object second; only pads touch it that way.
        # Elliptic cone: a contact's first constraint row is its normal force.
        fixed = float(data.efc_force[adr[(first == fixed_geom) & (adr >= 0)]].sum())
        moving = float(data.efc_force[adr[(first == moving_geom) & (adr >= 0)]].sum())
    return fixed, moving


@dataclass(frozen=True)
class PadLoads:
    """Per pad (fixed, moving), from the contact list: the friction floor, N, and the mean
    penetration of its contact points, m (the Hookean compression the pad makes)."""

    floor_n: tuple[float, float]
    penetration_m: tuple[float, float]


def pad_loads(
    model: mujoco.MjModel, data: mujoco.MjData, fixed_geom: int, moving_geom: int
) -> PadLoads:
    """The friction floor of each pad is the tangential force its contacts carry over their
    friction coefficient: the least normal force that carries it without slipping
    (|f_t| <= mu f_n). When the arm loads a held object along the pads (a press into the
    table), MuJoCo's elliptic cone keeps the contact stuck and raises the normal force to this
    floor, whatever the jaw's compression (docs/method.md section 6); no jaw position that
    keeps both pads on the object holds the squeeze below it."""
    floor, depth, count = [0.0, 0.0], [0.0, 0.0], [0, 0]
    force = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        pad = con.geom[0]
        if pad not in (fixed_geom, moving_geom) or con.efc_address < 0:
            continue
        j = int(pad == moving_geom)
        mujoco.mj_contactForce(model, data, i, force)
        floor[j] += math.hypot(force[1], force[2]) / con.friction[0]
        depth[j] -= con.dist
        count[j] += 1
    mean = tuple(d / n if n else 0.0 for d, n in zip(depth, count, strict=True))
    return PadLoads(floor_n=(floor[0], floor[1]), penetration_m=mean)
