"""The fast free-space approach (control/approach.py, docs/method.md section 5) on the analytic
plant: fast while no declared object can be touched, at v_close before the widest one, the
certified close unchanged from there, and a contact met during the fast part the guard's."""

from __future__ import annotations

import collections
import dataclasses

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.approach import SERVO_ACCEL_MM_S2
from lerobot_dsgrasp.control.certificate import normal_isf
from lerobot_dsgrasp.control.faults import FaultCode
from lerobot_dsgrasp.sim.plant import HookeanPlant

DT = 0.02
ALPHA, SIGMA = 0.025, 0.003  # the paper's sensor


def cfg(**kw) -> ControllerConfig:
    base = dict(
        epsilon_pct=1.4, diameter_mm=35.0, v_approach_mm_s=40.0, approach_impact_cap=False,
        timeout_ticks=3000,
    )  # fmt: skip
    base.update(kw)
    return ControllerConfig(**base)


def close(c, *, k=2000.0, d=0.035, gap0=0.065, clearance=0.0, push=np.inf, seed=0, delay=0):
    """Run one close (and 50 ticks past its commit); the reading reaches the controller
    `delay` ticks late. Returns (controller, peak true strain, per-tick (goal gap, command,
    crossed) before the latch)."""
    ctrl = c.build()
    p = HookeanPlant(
        k=k, diameter_m=d, alpha=ALPHA, sigma=SIGMA, gap0_m=gap0, seed=seed,
        clearance_m=clearance, push_force_n=push,
    )  # fmt: skip
    readings: collections.deque = collections.deque()
    peak, ticks = 0.0, []
    for _ in range(6000):  # a push at its bound may crawl for a minute (method.md section 4)
        readings.append(p.read())
        gap, effort = readings.popleft() if len(readings) > delay else readings[0]
        goal = ctrl.state.goal_gap_m
        v = ctrl.step(gap, effort)
        if not ctrl.state.latched and goal is not None:
            ticks.append((goal, v, ctrl.detector.crossed))
        p.advance(v)
        peak = max(peak, p.true_strain)
        s = ctrl.state
        if s.aborted or (s.committed and s.tick > s.commit_tick + 50):
            break
    return ctrl, peak, ticks


def test_the_approach_is_fast_in_free_space_and_at_v_close_before_the_widest_object():
    c = cfg()
    plan = c.build().approach
    v_close, v_fast, step = 4e-3, 40e-3, c.approach_accel_mm_s2 * 1e-3 * DT
    for seed in range(5):
        ctrl, peak, ticks = close(c, seed=seed, gap0=0.065 + 1e-3 * seed)
        assert ctrl.state.committed and peak <= c.epsilon
        clean = [(g, v) for g, v, crossed in ticks[10:] if not crossed]  # after the warm-up
        assert max(v for _, v in clean) == pytest.approx(v_fast)
        # at v_close from the slow gap on: the close the certified floor assumes
        assert all(v <= v_close + 1e-12 for g, v in clean if g <= plan.slow_gap_m)
        # it accelerates and brakes by at most accel dt a tick
        speeds = [v for _, v in clean]
        assert max(abs(b - a) for a, b in zip(speeds, speeds[1:], strict=False)) <= step + 1e-12
    # the slow gap covers the widest object, the tolerance, the lag and a tick of overshoot
    assert plan.slow_gap_m == pytest.approx(0.035 + c.net_tolerance_m + 0.2e-3 * DT + v_fast * DT)


def test_auto_mode_brakes_before_the_largest_declared_size():
    c = cfg(diameter_mm="auto", min_diameter_mm=35.0, max_diameter_mm=45.0)
    plan = c.build().approach
    assert plan.slow_gap_m > 0.045 + c.net_tolerance_m
    ctrl, peak, ticks = close(c, d=0.045, gap0=0.075, seed=3)
    assert ctrl.state.committed and peak <= c.epsilon
    assert all(v <= 4e-3 + 1e-12 for g, v, crossed in ticks if g <= plan.slow_gap_m)


def test_the_certified_floor_and_the_paper_law_are_unchanged():
    fast, slow = cfg().build(), cfg(v_approach_mm_s=None).build()
    assert fast.floor == slow.floor and slow.approach is None
    assert ControllerConfig.paper_law().build().approach is None
    assert ControllerConfig(v_approach_mm_s=40.0, hold_law="paper").build().approach is None
    assert ControllerConfig(v_approach_mm_s=40.0, method="fixed_low").build().approach is None


@pytest.mark.parametrize(
    ("field", "value", "accepted"),
    [
        ("v_approach_mm_s", 3.0, "[4, 100]"),
        ("v_approach_mm_s", 150.0, "[4, 100]"),
        ("approach_accel_mm_s2", 0.0, f"(0, {SERVO_ACCEL_MM_S2:g}]"),
        ("approach_accel_mm_s2", 5000.0, f"(0, {SERVO_ACCEL_MM_S2:g}]"),
    ],
)
def test_bad_approach_settings_are_refused_naming_field_value_and_range(field, value, accepted):
    with pytest.raises(ValueError) as err:
        cfg(**{field: value})
    text = str(err.value)
    assert text.startswith(f"{field}={value!r} is invalid") and accepted in text


# Contacts during the fast part: an object larger than declared resting on the fixed pad, and
# the declared object held off it by an obstacle (it never slides), met at several gaps.
FAST_CONTACTS = [(d, 0.0) for d in (0.040, 0.048, 0.058)] + [
    (0.035, c) for c in (0.004, 0.012, 0.022)
]


def impact_bound(c, k, d_obj, delay):
    """The compression a contact at the fast speed can reach before the slowed command acts:
    the threshold and 4 noise sigmas of force at k, and (1 + delay) ticks of fast travel."""
    det = c.detector
    force = (det.threshold + 4.0 * det.noise_sigma) / c.alpha
    return (force / k + (1 + delay) * c.v_approach_mm_s * 1e-3 * DT) / d_obj


@pytest.mark.parametrize("delay", [0, 1])
def test_a_contact_during_the_fast_part_is_the_guards_and_never_held_past_epsilon(delay):
    c = cfg()
    for d, clearance in FAST_CONTACTS:
        for k in (2000.0, 6000.0):
            for seed in range(4):
                ctrl, peak, _ = close(c, k=k, d=d, clearance=clearance, seed=seed, delay=delay)
                s = ctrl.state
                # aborted with a code and reopened, never a close that goes on squeezing
                assert s.aborted and s.fault_code in (FaultCode.PUSH_FORCE, FaultCode.LATCH_GAP)
                assert s.goal_gap_m == pytest.approx(s.start_gap_m)
                # the impact is what the fast travel before the reaction allows
                assert peak <= impact_bound(c, k, d, delay), (d, clearance, k, seed, peak)


@pytest.mark.parametrize("eps_pct", [2.0, 3.0])
def test_under_the_impact_cap_a_fast_part_contact_stays_below_epsilon(eps_pct):
    c = cfg(epsilon_pct=eps_pct, approach_impact_cap=True)
    plan = c.build().approach
    det = c.detector
    hit = (det.threshold + normal_isf(c.risk / 2) * 1.075 * det.noise_sigma) / c.alpha / 2000.0
    top = plan.top_speed(c.epsilon)
    assert top == pytest.approx((c.epsilon * 0.035 - hit - 0.2e-3 * DT) / DT, rel=1e-3)
    assert top > 2.5 * 4e-3  # a real speed-up, not a disguised v_close
    for d, clearance in FAST_CONTACTS:
        for k in (2000.0, 6000.0):
            for seed in range(4):
                ctrl, peak, ticks = close(c, k=k, d=d, clearance=clearance, seed=seed)
                assert ctrl.state.fault_code != FaultCode.NONE or ctrl.state.committed
                assert peak <= c.epsilon, (d, clearance, k, seed, peak)
                assert max(v for _, v, _ in ticks) <= top + 1e-12


def test_at_the_floor_the_capped_approach_is_the_certified_close_tick_for_tick():
    capped, off = cfg(approach_impact_cap=True), cfg(v_approach_mm_s=None)
    assert capped.build().approach.top_speed(capped.epsilon) <= 4e-3
    for seed in range(3):
        a, b = close(capped, seed=seed), close(off, seed=seed)
        assert a[2] == b[2] and a[1] == b[1]


@pytest.mark.parametrize("delay", [0, 1])
def test_at_the_impact_safe_speed_a_contact_read_a_tick_late_stays_below_epsilon(delay):
    # docs/method.md section 5: (epsilon D_min - c_hit) / ((1 + delay) dt), here with the cap's
    # c_hit rounded up to 4 sigma; the cap itself is stated for the certificate's sensor model
    base = cfg(epsilon_pct=3.0)
    det = base.detector
    room = 0.03 * 0.035 - (det.threshold + 4.5 * det.noise_sigma) / base.alpha / 2000.0
    v = room / ((1 + delay) * DT) * 1e3
    c = dataclasses.replace(base, v_approach_mm_s=v)
    assert v > 4 * c.v_close_mm_s / (1 + delay)
    for d, clearance in FAST_CONTACTS:
        for seed in range(4):
            ctrl, peak, _ = close(c, d=d, clearance=clearance, seed=seed, delay=delay)
            assert ctrl.state.fault_code != FaultCode.NONE or ctrl.state.committed
            assert peak <= c.epsilon, (d, clearance, seed, peak)


def test_a_crossing_in_free_space_slows_the_close_until_the_travel_since_shows_noise():
    c = cfg()
    ctrl = c.build()
    plan = ctrl.approach
    p = HookeanPlant(k=2000.0, diameter_m=0.035, alpha=ALPHA, sigma=5e-4, gap0_m=0.065)
    speeds = []
    for tick in range(400):
        gap, effort = p.read()
        if tick == 20:  # one spike in the air, far above any declared object
            effort += 0.02
        v = ctrl.step(gap, effort)
        speeds.append(v)
        p.advance(v)
        if ctrl.state.committed:
            break
    assert ctrl.state.committed
    # the spike's tick is no faster than the push speed, and the plan resumes once
    # the goal has travelled quiet_travel_m
    assert speeds[20] <= 1e-3 + 1e-12
    slow = next(i for i in range(20, len(speeds)) if speeds[i] > 4e-3)
    travelled = sum(speeds[20:slow]) * DT
    assert plan.quiet_travel_m <= travelled <= plan.quiet_travel_m + 2e-3 * DT
    assert max(speeds[slow:]) > 4e-3


@pytest.mark.slow
def test_from_30_mm_of_free_travel_at_the_corner_every_close_commits_below_epsilon():
    c = cfg()
    for seed in range(300):
        ctrl, peak, _ = close(c, seed=seed)
        assert ctrl.state.committed and not ctrl.state.timed_out, seed
        assert peak <= c.epsilon, (seed, peak)


def test_the_plan_accelerates_from_the_speed_the_robot_applied():
    c = cfg()
    ctrl = c.build()
    p = HookeanPlant(k=2000.0, diameter_m=0.035, alpha=ALPHA, sigma=SIGMA, gap0_m=0.065, seed=1)
    step = c.approach_accel_mm_s2 * 1e-3 * DT
    for _ in range(20):  # past the warm-up, up to speed
        gap, effort = p.read()
        v = ctrl.step(gap, effort)
        p.advance(v)
    assert v == pytest.approx(0.04)
    ctrl.goal_held_back(v * DT)  # the robot applied none of it (a request that held still)
    gap, effort = p.read()
    assert ctrl.step(gap, effort) == pytest.approx(c.v_close_mm_s * 1e-3 + step)


@pytest.mark.parametrize(("eps_pct", "cap"), [(1.4, False), (3.0, True)])
def test_an_object_pushed_across_the_table_during_the_fast_part_stays_below_epsilon(eps_pct, cap):
    # the moving pad meets the object 12 mm off the fixed pad; the table's friction resists
    # below the contact threshold (it flickers about it and the fast plan resumes between its
    # crossings) or above it (a wide latch: the push, section 4)
    c = cfg(epsilon_pct=eps_pct, approach_impact_cap=cap)
    for push in (0.2, 0.6):
        for seed in range(4):
            ctrl, peak, _ = close(c, clearance=0.012, push=push, seed=seed)
            s = ctrl.state
            assert s.committed or s.fault_code == FaultCode.PUSH_FORCE, (push, seed)
            assert peak <= c.epsilon, (push, seed, peak)
