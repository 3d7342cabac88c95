"""The arm's hold (gripper/arm_hold.py): while hold relief reads a load from outside the jaw the
arm's goals retrace the grasp's written goals back from the load (bounded), and no joint that
pushed into it goes past the pose before it for the rest of the grasp; on by default on both
robots, the processor step and the eval env."""

import math

import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.arm_hold import HISTORY_WINDOWS, RELEASE_TICKS, RETRACE_TICKS, ArmHold

EPS = 0.015
JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex")


def _pose(pan: float, elbow: float, lift: float = 0.0) -> dict[str, float]:
    return {"shoulder_pan": pan, "shoulder_lift": lift, "elbow_flex": elbow, "gripper": 7.0}


def _tick(hold, goals, reading=0.01, loaded=False, **kw):
    return hold.step(goals, holding=True, loaded=loaded, reading=reading, epsilon=EPS, **kw)


def _run(hold: ArmHold, requests, readings, loads):
    return [_tick(hold, g, r, ld) for g, r, ld in zip(requests, readings, loads, strict=True)]


def _ease(hold: ArmHold, goals, n: int = 3):
    """n ticks of low readings: the window's mean falls below epsilon, the load is read no
    more; the last tick's goals."""
    return [_tick(hold, goals, 0.005) for _ in range(n)][-1]


def test_a_load_sends_the_arm_back_to_its_goals_before_it_and_bars_the_way_in():
    hold = ArmHold(JOINTS)
    # the elbow presses 0 -> 5 deg; the reading answers the previous tick's goals and rises
    # above epsilon from the third; relief reads the load on the fifth tick
    requests = [_pose(0.0, e) for e in (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)]
    readings = [0.010, 0.012, 0.014, 0.018, 0.022, 0.025]
    loads = [False, False, False, False, True, True]
    out = _run(hold, requests, readings, loads)
    # the newest goals a reading within epsilon answered: elbow 1 (read 0.014 at tick 2),
    # then, the load still read, one written goal further back a tick
    assert out[4]["elbow_flex"] == 1.0 and out[5]["elbow_flex"] == 0.0 and hold.events == 1
    assert out[4]["gripper"] == 7.0  # the gripper's goal is not the arm hold's
    # the load eased: the same request is held at the pose before the load (elbow 1)
    assert _ease(hold, _pose(0.0, 5.0))["elbow_flex"] == 1.0 and not hold.stopped
    # moving away from the press passes as asked, and so does a joint that did not push
    assert _tick(hold, _pose(0.0, -3.0))["elbow_flex"] == -3.0
    assert _tick(hold, _pose(4.0, 0.0, lift=-6.0)) == _pose(4.0, 0.0, lift=-6.0)
    # further into the press is held at the barrier, the other joints as asked
    deeper = _tick(hold, _pose(4.0, 9.0, lift=-6.0))
    assert deeper == _pose(4.0, 1.0, lift=-6.0)
    assert hold.telemetry() == {tm.ARM_HOLD: 0.0, tm.ARM_HOLD_EVENTS: 1.0}


def test_the_barrier_holds_only_the_joints_that_pushed_and_never_moves_another():
    """A lift first, then a drag of the pan into a wall (the reviewer's case): the pose before
    the load is after the lift, so only the pan is barred, and a request for a lift, or a
    lift away from the wall, is written as asked."""
    hold = ArmHold(JOINTS)
    lift = [_pose(0.0, 0.0, lift=-s) for s in range(0, 11)]
    drag = [_pose(float(p), 0.0, lift=-10.0) for p in range(1, 6)]
    _run(hold, lift + drag, [0.01] * 11 + [0.01, 0.012, 0.02, 0.03, 0.04], [False] * 15 + [True])
    for _ in range(8):  # the load lasts 8 more ticks while the arm backs out
        _tick(hold, drag[-1], 0.03, True)
    # the newest goals read within epsilon: pan 1 (0.012); the pan is held there ...
    assert _ease(hold, drag[-1]) == _pose(1.0, 0.0, lift=-10.0)
    # ... and the lift is not barred, nor moved by the pan's barrier
    assert _tick(hold, _pose(1.0, 0.0, lift=-15.0)) == _pose(1.0, 0.0, lift=-15.0)
    assert _tick(hold, _pose(-2.0, 0.0, lift=-15.0)) == _pose(-2.0, 0.0, lift=-15.0)


def test_a_load_that_lasts_retraces_a_bounded_way_and_then_lets_the_arm_be():
    hold = ArmHold(JOINTS)
    n = RETRACE_TICKS + 10
    requests = [_pose(0.0, float(e)) for e in range(n)]
    # read within epsilon up to elbow n - 3 (answered a tick later), the load from then on
    out = _run(hold, requests, [0.01] * (n - 1) + [0.02], [False] * (n - 1) + [True])
    first = n - 3
    assert out[-1]["elbow_flex"] == first
    held = [_tick(hold, requests[-1], 0.03, True)["elbow_flex"] for _ in range(RELEASE_TICKS)]
    # one written goal further back a tick, RETRACE_TICKS at most ...
    assert held[: RETRACE_TICKS + 2] == [first - min(i + 1, RETRACE_TICKS) for i in range(17)]
    assert min(held[:-1]) == first - RETRACE_TICKS
    # ... and a load the backing out does not lower lets the arm be (barred at the pose)
    assert held[-1] == first and not hold.stopped
    assert _tick(hold, _pose(0.0, -4.0), 0.03, True)["elbow_flex"] == -4.0  # no new retrace
    assert hold.events == 1


def test_with_no_reading_within_epsilon_it_goes_back_to_the_latch_and_no_further():
    hold = ArmHold(JOINTS)
    requests = [_pose(0.0, e) for e in (0.0, 1.0, 2.0, 3.0)] + [_pose(0.0, 3.0)] * 6
    out = _run(hold, requests, [0.02] * 10, [False] * 4 + [True] * 6)
    assert [o["elbow_flex"] for o in out[4:]] == [0.0] * 6


def test_rejected_samples_hold_the_retrace_and_never_start_one():
    hold = ArmHold(JOINTS)
    requests = [_pose(0.0, e) for e in (0.0, 1.0, 2.0, 3.0)]
    out = _run(hold, requests, [0.010, 0.011, None, 0.030], [False, False, False, True])
    # tick 2's goals (elbow 1) were answered by no valid reading: back to tick 0's (elbow 0)
    assert out[-1]["elbow_flex"] == 0.0
    fresh = ArmHold(JOINTS)
    _run(fresh, requests[:3], [0.01] * 3, [False] * 3)
    # a stale `loaded` on a rejected sample's tick starts nothing
    assert _tick(fresh, _pose(0.0, 3.0), None, True, fault=True)["elbow_flex"] == 3.0
    assert fresh.events == 0
    # and while one runs, a rejected sample holds it where it is
    _tick(fresh, _pose(0.0, 4.0), 0.03, True)
    at = _tick(fresh, _pose(0.0, 4.0), 0.03, True)["elbow_flex"]
    assert _tick(fresh, _pose(0.0, 4.0), None, True, fault=True)["elbow_flex"] == at


def test_the_path_keeps_what_the_bus_took_and_never_a_nan():
    hold = ArmHold(JOINTS)
    _tick(hold, _pose(0.0, 0.0))
    _tick(hold, _pose(0.0, 10.0))
    hold.note_written({"shoulder_pan": 0.0, "shoulder_lift": 0.0, "elbow_flex": 2.0})  # clipped
    _tick(hold, {**_pose(0.0, 11.0), "elbow_flex": math.nan})
    hold.note_written({})  # the write failed: nothing reached the arm
    out = _tick(hold, _pose(0.0, 12.0), 0.03, True)
    assert out["elbow_flex"] == 2.0  # the clipped goal the bus took, not the request


def test_the_grasp_ends_and_the_arm_is_the_requests_again():
    hold = ArmHold(JOINTS)
    _run(hold, [_pose(0.0, 0.0), _pose(0.0, 3.0)], [0.01, 0.03], [False, True])
    assert hold.stopped and hold.events == 1
    free = hold.step(_pose(0.0, 8.0), holding=False, loaded=False)
    assert free == _pose(0.0, 8.0) and not hold.stopped and hold.events == 0
    assert _tick(hold, _pose(0.0, 8.0)) == _pose(0.0, 8.0)  # no barrier from the last grasp


def test_off_it_passes_every_request():
    hold = ArmHold(JOINTS, enabled=False)
    out = _run(hold, [_pose(0.0, 0.0), _pose(0.0, 5.0)], [0.01, 0.05], [False, True])
    assert out[-1] == _pose(0.0, 5.0) and hold.events == 0


def test_the_arm_hold_is_on_by_default_everywhere_and_stays_out_of_the_state():
    from lerobot_dsgrasp.envs import DsgraspSimEnvConfig
    from lerobot_dsgrasp.processor import DsgraspGripperStep
    from lerobot_dsgrasp.robots import SO101DsgraspConfig, SO101DsgraspSimConfig

    assert SO101DsgraspSimConfig(id="a", telemetry_sidecar=False).arm_hold
    assert SO101DsgraspConfig(port="/dev/null", id="a").arm_hold
    assert DsgraspSimEnvConfig().robot_config().arm_hold
    step = DsgraspGripperStep(control=ControllerConfig(epsilon_pct=1.5))
    assert step.arm_hold and step._arm.enabled
    assert DsgraspGripperStep(arm_hold=False).get_config()["arm_hold"] is False
    assert {tm.ARM_HOLD, tm.ARM_HOLD_EVENTS} <= set(step.telemetry)
    assert {tm.ARM_HOLD, tm.ARM_HOLD_EVENTS} <= set(tm.telemetry_features())
    # a telemetry_in_state dataset keeps its observation.state layout
    assert not {tm.ARM_HOLD, tm.ARM_HOLD_EVENTS} & set(tm.state_telemetry_features())


class _Gate:
    """What ArmHold.follow reads of a gate: a held grasp whose relief reads a load."""

    def __init__(self):
        from types import SimpleNamespace

        self.holding, self.sample_fault = True, False
        self.ctrl = SimpleNamespace(
            state=SimpleNamespace(outside_load=False, r_hat=0.01, k_used=2000.0, epsilon=EPS),
            relief=SimpleNamespace(
                k_lo=4000.0, cfg=SimpleNamespace(window_ticks=3), scale=lambda k: k / 4000.0
            ),
            relief_sigma=lambda: 0.0005,
            relief_rise_sigma=lambda: 0.0005,
        )


def test_follow_reads_relief_in_its_units_and_the_processor_step_rewrites_arm_keys():
    from lerobot_dsgrasp.processor import DsgraspGripperStep

    hold, gate = ArmHold(JOINTS), _Gate()
    hold.follow(gate, _pose(0.0, 0.0))
    gate.ctrl.state.r_hat = 0.025  # 2.5 % at k_min is 1.25 % at k_lo: within epsilon
    hold.follow(gate, _pose(0.0, 2.0))
    gate.ctrl.state.outside_load = True
    assert hold.follow(gate, _pose(0.0, 4.0))["elbow_flex"] == 2.0
    step = DsgraspGripperStep(control=ControllerConfig(epsilon_pct=1.5))
    step.gate = gate
    step._arm = ArmHold(JOINTS)
    gate.ctrl.state.outside_load = False
    for elbow in (0.0, 1.0):
        step._arm_goals({"elbow_flex.pos": elbow, "shoulder_pan.pos": 0.0, "shoulder_lift.pos": 0})
    gate.ctrl.state.r_hat, gate.ctrl.state.outside_load = 0.08, True
    action = {"elbow_flex.pos": 6.0, "shoulder_pan.pos": 0.0, "shoulder_lift.pos": None}
    out = step._arm_goals(action)
    # elbow 1's goals were answered by 8 % (4 % at k_lo): every joint back to elbow 0's goals,
    # also the one this action left None
    assert out["elbow_flex.pos"] == 0.0 and out["shoulder_lift.pos"] == 0.0


# -- the simulated arm (studies/arm_load.py) ---------------------------------------------------
@pytest.mark.parametrize(("k", "diameter"), [(2000.0, 40.0), (4000.0, 35.0)])
def test_a_drag_is_stopped_by_the_arm_hold_and_breaks_without_it(k, diameter):
    """The drag (one pad shoving the cube along a table with friction) is what no opening of
    the jaw ends: with the arm's hold the true strain stays under the damage rule; relief
    alone, and the fixed-force baseline, break it."""
    from lerobot_dsgrasp.studies.arm_load import MOTIONS, run_case

    drag = next(m for m in MOTIONS if m.name.startswith("drag"))
    on = run_case(drag, k_n_per_m=k, diameter_mm=diameter)
    assert not on.damaged and on.held_after and on.arm_holds >= 1, on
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
    assert not on.damaged and on.held_after and on.arm_holds >= 1, on
    relief_only = run_case(press, k_n_per_m=2000.0, diameter_mm=40.0, arm_hold=False)
    assert relief_only.damaged and relief_only.floor_run >= 5, relief_only


def test_a_mean_above_epsilon_inside_reliefs_margin_is_a_load_for_the_arm():
    """Relief waits for its margin (3.89 sigma: it would let the object go); the arm goes back
    once the window's mean clears epsilon by z = 2 of its sigmas (0.05 % here)."""
    hold = ArmHold(JOINTS)
    hold.sigma = 0.0005
    requests = [_pose(0.0, e) for e in range(9)]
    # 1.58 % three times: above epsilon, inside 2 sigma: nothing
    out = _run(hold, requests[:6], [0.010] * 3 + [0.0158] * 3, [False] * 6)
    assert hold.events == 0 and out[-1]["elbow_flex"] == 5.0
    # then 1.65 %: the mean of 1.58, 1.58 and 1.65 is 2.1 sigma above epsilon, inside relief's
    # 3.89: the arm goes back, to the goals a 1.0 % reading answered (elbow 1), then further
    out = _run(hold, requests[6:], [0.0165] * 3, [False] * 3)
    assert hold.events == 1 and out[0]["elbow_flex"] == 1.0 and out[1]["elbow_flex"] == 0.0
    at_zero = ArmHold(JOINTS, z=0.0)
    at_zero.sigma = 0.0005
    _run(at_zero, requests[:6], [0.010] * 3 + [0.0158] * 3, [False] * 6)
    assert at_zero.events == 1  # at z = 0 the mean above epsilon itself is a load


def test_a_fault_during_a_retrace_never_holds_the_arm_for_good():
    hold = ArmHold(JOINTS)
    _run(hold, [_pose(0.0, e) for e in range(3)], [0.01, 0.01, 0.03], [False, False, True])
    assert hold.stopped
    for _ in range(RELEASE_TICKS):
        out = _tick(hold, _pose(0.0, -6.0), None, True, fault=True)
    assert not hold.stopped and out["elbow_flex"] == -6.0  # away from the load: as asked


def test_a_window_of_one_reads_each_estimate_alone():
    """relief_window_ticks 1: the arm's trigger is one estimate, and its history stays bounded."""
    hold = ArmHold(JOINTS, window=1)
    hold.sigma = 0.0005
    readings = [0.010, 0.011, 0.012, 0.010, 0.011, 0.010]
    _run(hold, [_pose(0.0, e) for e in range(6)], readings, [False] * 6)
    assert hold.events == 0 and len(hold._recent) == HISTORY_WINDOWS  # a bounded history
    _tick(hold, _pose(0.0, 6.0), 0.0165)
    assert hold.events == 1


def _armed(**kw) -> ArmHold:
    """An arm hold whose window mean's sigma is 0.05 % and the rise's 0.1 % (relief's, as
    follow() would set them)."""
    hold = ArmHold(JOINTS, **kw)
    hold.sigma, hold.rise_sigma = 0.0005, 0.001
    return hold


def _held(hold: ArmHold, readings, elbows=None, **kw):
    """One tick per reading, the elbow asking 0, 1, 2, ... deg (or `elbows`)."""
    elbows = range(len(readings)) if elbows is None else elbows
    return [
        _tick(hold, _pose(0.0, float(e)), r, **kw) for e, r in zip(elbows, readings, strict=False)
    ]


def test_a_load_arriving_inside_the_2_sigma_is_read_by_its_rise():
    """A hold at 1.0 %; the press takes the reading to 1.56 %: above epsilon, inside the mean's
    2 sigma (1.6 %), but risen 0.56 % in a window against a rise sigma of 0.1 %."""
    hold = _armed()
    _held(hold, [0.010] * 6 + [0.0156] * 2)
    assert hold.events == 0  # the window still holds a 1.0 % reading: its mean 1.37 %
    _held(hold, [0.0156], elbows=[8.0])
    assert hold.events == 1  # 1.56 % three times, 0.56 % above the window before
    # the same readings at a hold already at 1.5 % are no rise: the mean's test alone decides
    level = _armed()
    _held(level, [0.0150] * 6 + [0.0156] * 3)
    assert level.events == 0
    # and a rise that stays within epsilon is no load, however fast
    below = _armed()
    _held(below, [0.002] * 6 + [0.0149] * 3)
    assert below.events == 0


def test_a_reading_that_collapses_while_the_jaw_holds_still_sends_the_arm_back():
    """The arm shoves the cube into the fixed pad: the moving pad leaves it and the servo's
    effort reads nothing (the trace of arm_load's fresh drag). The arm goes back to the newest
    goals a reading in the hold's band answered (not to the collapsed ones), and bars the way."""
    hold = _armed()
    out = _held(hold, [0.012] * 7 + [0.001, 0.0005, 0.0])
    assert hold.events == 1 and hold.stopped
    # a reading answers the goals of the tick before: 1.2 % answered elbow 0..5, and elbow 6's
    # answer was the first collapsed one
    assert out[-1]["elbow_flex"] == 5.0
    while hold.stopped:  # the pads on the cube again: the reading back at the hold's level
        _tick(hold, _pose(0.0, 12.0), 0.012)
    assert _tick(hold, _pose(0.0, 12.0), 0.012)["elbow_flex"] == 5.0  # barred for the grasp
    # the same collapse while relief holds the jaw open is relief's own doing: no load
    opened = _armed()
    _held(opened, [0.012] * 7 + [0.001, 0.0005, 0.0], jaw_still=False)
    assert opened.events == 0
    # nor is a reading that halves no further than noise does at a low hold
    low = _armed()
    _held(low, [0.002] * 7 + [0.0009] * 3)
    assert low.events == 0


def test_a_lapsed_barrier_eases_the_way_it_barred_instead_of_stepping_the_arm_in():
    """A barrier the arm's own trigger set lapses after UNCONFIRMED_BAR_TICKS; a request still
    held past it is then let in EASE_PER_TICK a tick, never in one step."""
    from lerobot_dsgrasp.gripper.arm_hold import EASE_PER_TICK, UNCONFIRMED_BAR_TICKS

    hold = ArmHold(JOINTS)
    hold.sigma = 0.0005
    _held(hold, [0.010] * 3 + [0.0165] * 3)  # the mean's test: unconfirmed
    assert hold.events == 1
    while hold.stopped:
        _tick(hold, _pose(0.0, 20.0), 0.005)
    bar = _tick(hold, _pose(0.0, 20.0), 0.005)["elbow_flex"]
    elbows = [_tick(hold, _pose(0.0, 20.0), 0.005)["elbow_flex"] for _ in range(80)]
    assert elbows[UNCONFIRMED_BAR_TICKS - 5] == bar  # still barred
    steps = [b - a for a, b in zip([bar, *elbows], elbows, strict=False)]
    assert max(steps) <= EASE_PER_TICK + 1e-9 and elbows[-1] > bar  # eased in, a step at most
    # a request that leaves the eased barrier drops it: back past it is as asked
    assert _tick(hold, _pose(0.0, -5.0), 0.005)["elbow_flex"] == -5.0
    assert _tick(hold, _pose(0.0, 20.0), 0.005)["elbow_flex"] == 20.0


def test_a_drag_into_the_fixed_pad_is_stopped_by_the_arm_hold_and_breaks_without_it():
    """The pan the other way shoves the cube into the fixed pad (arm_load's fresh set): the
    servo's effort reads the moving pad leaving it, 0 %, while the fixed pad carries 14 N.
    The collapse is the arm's tell; relief alone, blind to it, leaves the cube crushed."""
    from lerobot_dsgrasp.studies.arm_load import FRESH, run_case

    drag = next(m for m in FRESH if m.name.startswith("drag"))
    on = run_case(drag, k_n_per_m=2000.0, diameter_mm=40.0)
    assert not on.damaged and on.held_after and on.arm_holds >= 1, on
    relief_only = run_case(drag, k_n_per_m=2000.0, diameter_mm=40.0, arm_hold=False)
    assert relief_only.longest_above >= 40 and relief_only.relief_events <= 1, relief_only


@pytest.mark.parametrize("motion_set", ["default", "fresh", "fixed_pad"])
def test_every_arm_motion_of_every_set_stays_under_the_damage_rule(motion_set):
    """The claim of docs/method.md section 6, case by case: every motion of the three sets
    (presses, pitches, rolls, drags and shoves into the fixed pad), every size, k_min and
    2 k_min: with the defaults no run of 5 ticks above epsilon, and the cube still held."""
    from lerobot_dsgrasp.sim.metrics import DAMAGE_TICKS
    from lerobot_dsgrasp.studies.arm_load import MOTION_SETS, run_case

    broke = []
    for motion in MOTION_SETS[motion_set]:
        for diameter in (35.0, 40.0, 45.0):
            for k in (2000.0, 4000.0):
                o = run_case(motion, diameter_mm=diameter, k_n_per_m=k)
                if o.longest_above >= DAMAGE_TICKS or not o.held_after:
                    broke.append(o)
    assert not broke, broke


def test_a_rise_while_the_jaw_moves_is_no_load():
    """The jaw's own squeeze (before the commit, or the hold law closing it) raises the
    reading as a load arriving would: the rise test reads only a held jaw's estimates."""
    moving = _armed()
    _held(moving, [0.010] * 6 + [0.0156] * 3, jaw_held=False)
    assert moving.events == 0
    # one tick of the jaw moving: the estimates from before it are not a held window
    once = _armed()
    _held(once, [0.010] * 6)
    _held(once, [0.010], jaw_held=False)
    _held(once, [0.012, 0.014, 0.0156, 0.0156, 0.0156])
    assert once.events == 0
    # follow() reads the gate: a command this tick is a jaw that moves
    hold, gate = ArmHold(JOINTS), _Gate()
    gate.ctrl.relief_rise_sigma = lambda: 0.0005
    gate.ctrl.state.k_used = 4000.0  # read at k_lo: scale 1
    for r in [0.010] * 6 + [0.0156] * 3:
        gate.ctrl.state.r_hat, gate.ctrl.state.command = r, 0.1
        hold.follow(gate, _pose(0.0, 0.0))
    assert hold.events == 0
    gate.ctrl.state.command = 0.0
    for r in [0.010] * 6 + [0.0156] * 3:
        gate.ctrl.state.r_hat = r
        hold.follow(gate, _pose(0.0, 0.0))
    assert hold.events == 1


def _collapse(readings):
    hold = _armed()
    out = _held(hold, readings)
    assert hold.events == 1 and hold.stopped
    return hold, out[-1]["elbow_flex"]


def test_a_collapse_retraces_to_its_floor_keeps_back_while_collapsed_and_bars_for_the_grasp():
    from lerobot_dsgrasp.gripper.arm_hold import UNCONFIRMED_BAR_TICKS

    hold, at = _collapse([0.012] * 7 + [0.001, 0.0005, 0.0])
    assert at == 5.0
    path = []
    while hold.stopped:
        path.append(_tick(hold, _pose(0.0, 12.0), 0.012)["elbow_flex"])
    assert min(path) == 0.0  # the whole retrace, though the reading recovered at once
    still, _ = _collapse([0.012] * 7 + [0.001, 0.0005, 0.0])
    ticks = 0
    while still.stopped and ticks < RELEASE_TICKS + 5:
        _tick(still, _pose(0.0, 12.0), 0.0)
        ticks += 1
    assert ticks == RELEASE_TICKS  # still collapsed: kept back past the floor, then let be
    # a retrace shorter than the window (no "lasting" load): the collapse itself confirms
    short, at = _collapse([0.012] * 4 + [0.005, 0.004, 0.0])
    assert at == 2.0
    while short.stopped:
        _tick(short, _pose(0.0, 12.0), 0.012)
    late = [
        _tick(short, _pose(0.0, 12.0), 0.012)["elbow_flex"]
        for _ in range(UNCONFIRMED_BAR_TICKS + 30)
    ]
    assert set(late) == {2.0}  # outlasts UNCONFIRMED_BAR_TICKS, no easing
