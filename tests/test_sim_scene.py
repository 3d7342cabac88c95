"""The MuJoCo grasp scene: Hookean calibration, jaw geometry, effort model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lerobot_dsgrasp.sim.effort import FEETECH, PAPER, EffortModel, get_preset
from lerobot_dsgrasp.sim.scene import GraspScene
from lerobot_dsgrasp.sim.scene_config import ObjectParams, SceneConfig


@pytest.fixture(scope="module")
def scene() -> GraspScene:
    return GraspScene()


def squeeze_and_hold(scene: GraspScene, strain: float, hold_ticks: int = 100) -> None:
    """Close at 5 mm/s until the true strain reaches `strain`, then hold the goal still."""
    for _ in range(400):
        if scene.true_strain >= strain:
            break
        scene.close_gripper(0.005)
        scene.step()
    for _ in range(hold_ticks):
        scene.step()


@pytest.mark.parametrize("k", [2000.0, 10000.0])
@pytest.mark.parametrize("diameter", [0.035, 0.045])
def test_settled_hold_is_hookean(scene: GraspScene, k: float, diameter: float) -> None:
    scene.reset(ObjectParams(k_n_per_m=k, diameter_m=diameter), seed=0)
    squeeze_and_hold(scene, strain=0.01)
    delta = diameter - scene.gap_m  # total jaw compression, from the encoder
    assert delta > 0.002 * diameter  # we did squeeze
    assert scene.force_n / delta == pytest.approx(k, rel=0.03)
    # the strain the sim calls true is the geometric one
    assert scene.true_strain == pytest.approx(delta / diameter, rel=0.03)


def test_cube_touches_only_pads_and_table(scene: GraspScene) -> None:
    scene.reset(ObjectParams(k_n_per_m=4000.0, diameter_m=0.040), seed=0)
    squeeze_and_hold(scene, strain=0.02, hold_ticks=10)
    m, d = scene.model, scene.data
    cube = m.geom("dsgrasp_cube").id
    allowed = {m.geom(n).id for n in ("dsgrasp_pad_fixed", "dsgrasp_pad_moving", "dsgrasp_table")}
    partners = set()
    for i in range(d.ncon):
        g1, g2 = d.contact.geom[i]
        if cube in (g1, g2):
            partners.add(g2 if g1 == cube else g1)
    assert partners == allowed
    fixed, moving = scene.pad_forces
    assert (fixed, moving) == pytest.approx(scene.contact_pad_forces(), rel=1e-9)
    assert fixed > 0 and moving > 0
    assert fixed == pytest.approx(moving, rel=0.1)  # the cube starts against the fixed pad


def test_contact_happens_at_the_parallel_opening(scene: GraspScene) -> None:
    for diameter in (0.035, 0.045):
        scene.reset(ObjectParams(k_n_per_m=6000.0, diameter_m=diameter), seed=0)
        assert scene.gap_m == pytest.approx(diameter + 0.002, abs=1e-5)
        assert scene.gap_from_q(scene.parallel_q) == pytest.approx(diameter, abs=1e-5)


def test_gap_mapping_round_trips_and_closes_with_decreasing_q(scene: GraspScene) -> None:
    jaw = scene.jaw
    for q in np.linspace(0.1, 1.0, 10):
        assert jaw.q(jaw.gap(q)) == pytest.approx(q, abs=1e-9)
        assert jaw.slope(q) > 0.05  # about 75 mm of gap per rad near the grasp opening
    assert jaw.gap(scene.parallel_q) == pytest.approx(0.040, abs=2e-5)


def test_gripper_goal_moves_by_velocity_times_period(scene: GraspScene) -> None:
    scene.reset(ObjectParams(k_n_per_m=4000.0, diameter_m=0.040), seed=0)
    g0 = scene.gap_from_q(scene.gripper_goal_q)
    scene.close_gripper(0.005)
    assert scene.gap_from_q(scene.gripper_goal_q) == pytest.approx(g0 - 0.005 * 0.02, abs=1e-9)
    scene.close_gripper(0.0)
    assert scene.gap_from_q(scene.gripper_goal_q) == pytest.approx(g0 - 0.005 * 0.02, abs=1e-9)


def test_lift_path_rises_straight_up(scene: GraspScene) -> None:
    path = scene.lift_path(0.06, 20)
    scene.reset(ObjectParams(k_n_per_m=4000.0, diameter_m=0.040), seed=0)
    start = scene.grasp_center_pos
    for q in path:
        scene.set_arm_goal(q)
        scene.step()
    for _ in range(25):
        scene.step()
    rise = scene.grasp_center_pos - start
    assert rise[2] == pytest.approx(0.06, abs=0.002)
    assert np.hypot(rise[0], rise[1]) < 0.002


def test_arm_torque_peak_is_the_largest_fraction_any_snapshot_held(scene: GraspScene) -> None:
    """The trial's arm-torque peak, from raw per-tick snapshots read once at its end, is the
    largest |arm actuator force| / its force range of any tick (the gripper's never counts)."""
    path = scene.lift_path(0.06, 20)
    scene.reset(ObjectParams(k_n_per_m=4000.0, diameter_m=0.040), seed=0)
    m, d = scene.model, scene.data
    arm = [m.actuator(f"{j}").id for j in ("shoulder_pan", "shoulder_lift", "elbow_flex",
                                           "wrist_flex", "wrist_roll")]  # fmt: skip
    snapshots, by_hand = [], []
    for q in path:
        scene.set_arm_goal(q)
        snapshots.append(scene.actuator_forces())
        by_hand.append(max(abs(d.actuator_force[i]) / m.actuator_forcerange[i, 1] for i in arm))
        scene.step()
    assert scene.arm_torque_peak(snapshots) == max(by_hand) > 0.0
    assert scene.arm_torque_peak(snapshots[:1]) == by_hand[0]
    assert scene.arm_torque_peak([]) == 0.0
    # a snapshot is a copy: the scene moving on does not change it
    first = snapshots[0]
    scene.step()
    assert snapshots[0] == first
    # a NaN force (a blown-up step) is never the peak
    nan = np.frombuffer(first).copy()
    nan[arm[0]] = np.nan
    assert scene.arm_torque_peak([nan.tobytes(), *snapshots]) == max(by_hand)


def test_effort_noise_is_seeded_and_sized() -> None:
    a = [EffortModel(PAPER, np.random.default_rng(3)).sample(1.0) for _ in range(3)]
    b = EffortModel(PAPER, np.random.default_rng(3))
    assert [b.sample(1.0)] == a[:1]
    samples = np.array([b.sample(0.0) for _ in range(4000)])
    assert samples.std() == pytest.approx(PAPER.sigma, rel=0.05)
    assert samples.mean() == pytest.approx(PAPER.idle, abs=3 * PAPER.sigma / np.sqrt(4000))
    feetech = EffortModel(FEETECH, np.random.default_rng(0))
    readings = np.array([feetech.sample(0.75) for _ in range(2000)])
    assert np.all(readings == np.round(readings))  # integer load register
    assert readings.mean() - FEETECH.idle == pytest.approx(25.0, abs=0.5)


def test_bad_inputs_name_the_field() -> None:
    with pytest.raises(ValueError, match="diameter_m"):
        ObjectParams(k_n_per_m=4000.0, diameter_m=0.4)
    with pytest.raises(ValueError, match="k_n_per_m"):
        ObjectParams(k_n_per_m=-1.0, diameter_m=0.04)
    with pytest.raises(ValueError, match="effort_preset"):
        get_preset("nope")
    with pytest.raises(ValueError, match="model_path"):
        SceneConfig(model_path="/no/such/file.xml")


def test_the_default_model_is_the_vendored_menagerie_arm_with_its_license(scene: GraspScene):
    """No model package to install: the scene loads the MJCF shipped in sim/assets, whose
    license and provenance sit beside it, and every mesh it declares is there."""
    import lerobot_dsgrasp.sim as sim_pkg

    folder = scene.model_path.parent
    assert folder.parent == Path(sim_pkg.__file__).parent / "assets"
    assert "Apache License" in (folder / "LICENSE").read_text()
    assert "mujoco_menagerie" in (folder / "PROVENANCE.md").read_text()
    m = scene.model
    assert m.nmesh == len(list((folder / "assets").glob("*.stl"))) == 18
