"""The arm's hold (gripper/arm_hold.py): while hold relief reads a load from outside the jaw the
arm goes back to its goals before the load, and is not sent back into it for the rest of the
grasp; on by default on both robots and the processor step."""

import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.arm_hold import ArmHold

EPS = 0.015
JOINTS = ("shoulder_pan", "elbow_flex")


def _pose(pan: float, elbow: float) -> dict[str, float]:
    return {"shoulder_pan": pan, "elbow_flex": elbow, "gripper": 7.0}


def _run(hold: ArmHold, requests, readings, loads):
    out = []
    for goals, reading, loaded in zip(requests, readings, loads, strict=True):
        out.append(hold.step(goals, holding=True, loaded=loaded, reading=reading, epsilon=EPS))
    return out


def test_a_load_sends_the_arm_back_to_its_goals_before_it_and_bars_the_way_in():
    hold = ArmHold(JOINTS)
    # the elbow presses 0 -> 5 deg; the reading answers the previous tick's goals and rises
    # above epsilon from the third; relief reads the load on the fifth tick
    requests = [_pose(0.0, e) for e in (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 5.0)]
    readings = [0.010, 0.012, 0.014, 0.018, 0.022, 0.025, 0.010]
    loads = [False, False, False, False, True, True, False]
    out = _run(hold, requests, readings, loads)
    # the newest goals a reading within epsilon answered: elbow 1 (read 0.014 at tick 2),
    # then, the load still read, one written goal further back a tick
    assert out[4]["elbow_flex"] == 1.0 and out[5]["elbow_flex"] == 0.0 and hold.events == 1
    assert out[4]["gripper"] == 7.0  # the gripper's goal is not the arm hold's
    # the load eased: the same request stays barred at the pose the arm backed out to
    assert out[6]["elbow_flex"] == pytest.approx(0.0) and not hold.stopped
    # moving away from the press passes as asked, and so does a move across it
    away = hold.step(_pose(0.0, -3.0), holding=True, loaded=False, reading=0.01, epsilon=EPS)
    assert away["elbow_flex"] == -3.0
    across = hold.step(_pose(4.0, 0.0), holding=True, loaded=False, reading=0.01, epsilon=EPS)
    assert across == _pose(4.0, 0.0)
    # further into the press is taken back onto the barrier
    deeper = hold.step(_pose(4.0, 9.0), holding=True, loaded=False, reading=0.01, epsilon=EPS)
    assert deeper["elbow_flex"] == pytest.approx(0.0) and deeper["shoulder_pan"] == 4.0
    assert hold.telemetry() == {tm.ARM_HOLD: 0.0, tm.ARM_HOLD_EVENTS: 1.0}


def test_a_load_that_lasts_retraces_the_path_to_the_latch_and_no_further():
    hold = ArmHold(JOINTS)
    requests = [_pose(0.0, e) for e in (0.0, 1.0, 2.0, 3.0)] + [_pose(0.0, 3.0)] * 6
    readings = [0.02] * 10  # never within epsilon: back from the oldest written, the latch's
    loads = [False] * 4 + [True] * 6
    out = _run(hold, requests, readings, loads)
    assert [o["elbow_flex"] for o in out[4:]] == [0.0] * 6


def test_a_rejected_sample_is_never_the_pose_to_go_back_to():
    hold = ArmHold(JOINTS)
    requests = [_pose(0.0, e) for e in (0.0, 1.0, 2.0, 3.0)]
    out = _run(hold, requests, [0.010, 0.011, None, 0.030], [False, False, False, True])
    # tick 2's goals (elbow 1) were answered by no valid reading: back to tick 0's (elbow 0)
    assert out[-1]["elbow_flex"] == 0.0


def test_the_grasp_ends_and_the_arm_is_the_requests_again():
    hold = ArmHold(JOINTS)
    _run(hold, [_pose(0.0, 0.0), _pose(0.0, 3.0)], [0.01, 0.03], [False, True])
    assert hold.stopped and hold.events == 1
    free = hold.step(_pose(0.0, 8.0), holding=False, loaded=False)
    assert free == _pose(0.0, 8.0) and not hold.stopped and hold.events == 0
    # a new grasp has no barrier from the last one
    again = hold.step(_pose(0.0, 8.0), holding=True, loaded=False, reading=0.01, epsilon=EPS)
    assert again == _pose(0.0, 8.0)


def test_off_it_passes_every_request():
    hold = ArmHold(JOINTS, enabled=False)
    out = _run(hold, [_pose(0.0, 0.0), _pose(0.0, 5.0)], [0.01, 0.05], [False, True])
    assert out[-1] == _pose(0.0, 5.0) and hold.events == 0


def test_the_arm_hold_is_on_by_default_on_both_robots_and_the_processor_step():
    from lerobot_dsgrasp.processor import DsgraspGripperStep
    from lerobot_dsgrasp.robots import SO101DsgraspConfig, SO101DsgraspSimConfig

    assert SO101DsgraspSimConfig(id="a", telemetry_sidecar=False).arm_hold
    assert SO101DsgraspConfig(port="/dev/null", id="a").arm_hold
    step = DsgraspGripperStep(control=ControllerConfig(epsilon_pct=1.5))
    assert step.arm_hold and step._arm.enabled
    assert {tm.ARM_HOLD, tm.ARM_HOLD_EVENTS} <= set(step.telemetry)
    assert {tm.ARM_HOLD, tm.ARM_HOLD_EVENTS} <= set(tm.state_telemetry_features())


# -- the simulated arm (studies/arm_load.py) ---------------------------------------------------
@pytest.mark.parametrize(("k", "diameter"), [(2000.0, 40.0), (4000.0, 35.0)])
def test_a_drag_is_stopped_by_the_arm_hold_and_breaks_without_it(k, diameter):
    """The drag (one pad shoving the cube along a table with friction) is what no opening of
    the jaw ends: with the arm's hold the true strain stays under the damage rule; relief
    alone, and the fixed-force baseline, break it."""
    from lerobot_dsgrasp.studies.arm_load import MOTIONS, run_case

    drag = next(m for m in MOTIONS if m.name.startswith("drag"))
    on = run_case(drag, k_n_per_m=k, diameter_mm=diameter)
    assert not on.damaged and on.held_after and on.relief_events >= 1, on
    relief_only = run_case(drag, k_n_per_m=k, diameter_mm=diameter, arm_hold=False)
    assert relief_only.longest_above >= 40, relief_only
    fixed = run_case(drag, controller="fixed_high", relief=False, k_n_per_m=k, diameter_mm=diameter)
    assert fixed.damaged, fixed


def test_a_k_min_press_the_friction_floor_held_is_stopped_by_the_arm_hold():
    """elbow_flex +12 at 40 mm, k_min: relief alone leaves a friction-floor run (the pads'
    stuck contact, whatever the jaw does); the arm going back takes the press off."""
    from lerobot_dsgrasp.studies.arm_load import MOTIONS, run_case

    press = next(m for m in MOTIONS if m.name == "press elbow_flex +12")
    on = run_case(press, k_n_per_m=2000.0, diameter_mm=40.0)
    assert not on.damaged and on.held_after, on
    relief_only = run_case(press, k_n_per_m=2000.0, diameter_mm=40.0, arm_hold=False)
    assert relief_only.damaged and relief_only.floor_run >= 5, relief_only
