"""Does the scene's friction hold what Coulomb says it should, and slip where it should?

A rigid two-pad grasp of squeeze force F holds an object of mass m against its weight and an
acceleration a while 2 mu F >= m (g + a), and slips when it does not (each pad carries mu F
of friction). `slip_threshold` measures where the scene slips: it grips an object with the
gripper goal stopped at a given squeeze force, lifts it clear of the table, then pulls it
down with a slowly growing external force (standing in for m a) until it slips; the load at
that instant, m g + pull, is compared with 2 mu F.

What counts as the slip: the object sliding down relative to the grasp centre (the pull's
direction) faster than `slip_speed_m_s` (0.5 mm/s) over a tick. Below the limit MuJoCo's soft
friction creeps at a speed proportional to the load (friction rows have damping and no
stiffness: v = f_t R_t / B), 0.1-0.25 mm/s at the loads here on the realistic settings; past
the limit the object slides, and as it slides the contact's normal force grows by 10-30 %
(a soft-contact effect: the penetrations do not change), so a criterion that waits for fast
sliding (2 mm/s) reads the limit 10-50 % high.
"""

from __future__ import annotations

from dataclasses import dataclass

from .metrics import GRAVITY_M_S2
from .scene import GraspScene
from .scene_config import ObjectParams


@dataclass(frozen=True)
class SlipThreshold:
    friction: float
    grip_force_n: float  # squeeze force before the pull (mean of the two pads)
    predicted_n: float  # 2 mu F at that force
    load_at_slip_n: float  # m g + pull when the object slipped (NaN: it never did)
    force_at_slip_n: float  # the squeeze force at that instant

    @property
    def ratio(self) -> float:
        """Measured over predicted slip load (1 = Coulomb exactly)."""
        return self.load_at_slip_n / self.predicted_n


def slip_threshold(
    scene: GraspScene,
    *,
    friction: float,
    grip_force_n: float,
    k_n_per_m: float = 4000.0,
    diameter_m: float = 0.040,
    mass_kg: float = 0.05,
    lift_m: float = 0.03,
    ramp_ticks: int = 150,
    slip_speed_m_s: float = 5e-4,
) -> SlipThreshold:
    """Grip at `grip_force_n`, lift, pull down harder and harder; see the module docstring."""
    scene.reset(
        ObjectParams(
            k_n_per_m=k_n_per_m, diameter_m=diameter_m, mass_kg=mass_kg, friction=friction
        ),
        seed=0,
    )
    while scene.force_n < grip_force_n:
        if scene.tick > 1000:
            raise ValueError(
                f"grip_force_n={grip_force_n!r} is invalid: the gripper did not reach it "
                "within 1000 ticks of closing; accepted: a force the servo can squeeze"
            )
        scene.close_gripper(0.002)
        scene.step()
    for _ in range(20):
        scene.step()
    for q in scene.lift_path(lift_m, 50):
        scene.set_arm_goal(q)
        scene.step()
    for _ in range(20):
        scene.step()
    force0 = scene.force_n
    previous = scene.object_pos - scene.grasp_center_pos
    dt = scene.config.control_period_s
    weight = mass_kg * GRAVITY_M_S2
    top = 2.0 * (2.0 * friction * force0)  # pull up to twice the predicted limit
    body = scene.cube_body
    load = force_at_slip = float("nan")
    try:
        for i in range(1, ramp_ticks + 1):
            pull = top * i / ramp_ticks
            scene.data.xfrc_applied[body, 2] = -pull
            scene.step()
            offset = scene.object_pos - scene.grasp_center_pos
            if previous[2] - offset[2] > slip_speed_m_s * dt:
                load, force_at_slip = weight + pull, scene.force_n
                break
            previous = offset
    finally:
        scene.data.xfrc_applied[body] = 0.0
    return SlipThreshold(friction, force0, 2.0 * friction * force0, load, force_at_slip)
