"""Reproducers of what a fuzzing review of the certified controller found, each failing before
its fix (the review's scripts shortened): the bound, and behaviour the docs promise."""

import logging

import numpy as np
import pytest

from lerobot_dsgrasp.control import (
    ControllerConfig,
    DetectorConfig,
    FaultCode,
    FloorError,
    certified_floor,
)
from lerobot_dsgrasp.gripper.gate import GripperGate
from lerobot_dsgrasp.sim.faults import Fault
from lerobot_dsgrasp.sim.plant import HookeanPlant

ALPHA, SIGMA, IDLE, D = 0.025, 0.003, 0.12, 0.035
UPM = 1 / 1.4e-3  # gripper units per metre of gap (as the simulated robot's)


def close(cfg, *faults, k=2000.0, seed=0, ticks=900, gap0=None):
    plant = HookeanPlant(
        k=k,
        diameter_m=cfg.diameter_m,
        alpha=ALPHA,
        sigma=SIGMA,
        i_idle=IDLE,
        gap0_m=cfg.diameter_m + 1.4e-3 if gap0 is None else gap0,
        seed=seed,
    )
    ctrl, peak = cfg.build(), 0.0
    for t in range(ticks):
        gap, effort = plant.read()
        for f in faults:
            gap, effort = f.apply(t, gap, effort)
        plant.advance(ctrl.step(gap, effort))
        peak = max(peak, plant.true_strain)
    return ctrl, peak, plant


def test_an_offset_inside_a_baseline_taken_while_closing_does_not_lower_the_floor():
    plain = ControllerConfig(diameter_mm=35.0).build().floor
    offset = (
        ControllerConfig(diameter_mm=35.0, detector=DetectorConfig(free_closing_offset=0.005))
        .build()
        .floor
    )
    assert offset == pytest.approx(plain)
    # and the rest-level check expects the baseline the offset above the rest level
    det = DetectorConfig(free_closing_offset=0.005, rest_level=IDLE, rest_allowance=0.002)
    ctrl, _, _ = close(
        ControllerConfig(diameter_mm=35.0, epsilon_pct=1.5, detector=det),
        Fault("step", start=0, size=0.005),
    )
    assert ctrl.state.fault_code == FaultCode.NONE and ctrl.state.committed


def test_a_first_gap_sample_that_reads_the_jaw_open_moves_nothing():
    cfg = ControllerConfig(diameter_mm=35.0, epsilon_pct=1.45)
    bound = 0.0145 + cfg.net_tolerance_m / D
    probe, _, _ = close(cfg, ticks=200)
    t = probe.state.commit_tick
    ctrl, peak, _ = close(
        cfg,
        Fault("gap_jump", start=0, size=2e-3),
        Fault("step", start=t + 1, size=-0.02),
        ticks=1200,
    )
    assert peak <= bound


def test_the_worst_contact_phase_is_covered():
    # the phase the review found between the old grid's points, risk 1e-2
    latch = certified_floor(
        threshold=0.0099,
        noise_sigma=SIGMA,
        alpha=ALPHA,
        k_min=2000.0,
        diameter_m=D,
        v_close=4e-3,
        v_slow=0.2e-3,
        control_period_s=0.02,
        n_warm=10,
        n_persist=3,
        risk=1e-2,
        window_ticks=93,
    ).latch
    ctrl = ControllerConfig(epsilon_pct=2.0, diameter_mm=35.0).build()
    s, v, over, n = ctrl.state, 4e-3 * 0.02, 0, 12000
    for i in range(n):
        p = HookeanPlant(
            k=2000.0, diameter_m=D, alpha=ALPHA, sigma=SIGMA, gap0_m=D + 12 * v + 0.0623 * v, seed=i
        )
        ctrl.reset()
        while not s.latched:
            g, e = p.read()
            p.advance(ctrl.step(g, e))
        over += (D - g) / D > latch
    assert over / n <= 1e-2


def test_a_start_in_contact_is_held_through_a_rejected_sample():
    cfg = ControllerConfig(epsilon_pct=1.5, diameter_mm=35.0, close_during_warmup=False)
    ctrl, peak, plant = close(cfg, Fault("missing", start=5, size=1.0), gap0=D - 0.1e-3)
    assert ctrl.state.fault_code == FaultCode.START_IN_CONTACT
    assert plant.gap_m == pytest.approx(D - 0.1e-3)


def test_the_held_window_starts_empty_on_every_grasp():
    cfg = ControllerConfig(epsilon_pct=3.0, diameter_mm=40.0)
    ctrl, strains = cfg.build(), []
    for grasp in range(2):
        ctrl.reset()
        plant = HookeanPlant(
            k=8000.0, diameter_m=0.040, alpha=ALPHA, sigma=SIGMA, seed=grasp, gap0_m=0.0412
        )
        for _ in range(1500):
            plant.advance(ctrl.step(*plant.read()))
        strains.append(plant.true_strain)
    assert strains[1] == pytest.approx(strains[0], abs=0.002)  # not closed to the limit


def _gate_run(gate, request, ticks, seed=0):
    rng, pos = np.random.default_rng(seed), 50.0
    for t in range(ticks):
        gap = pos / UPM
        gate.observe(pos, gap, IDLE + ALPHA * 2000 * max(0.0, 0.040 - gap) + rng.normal(0, SIGMA))
        goal = gate.command(request(t))
        pos = goal if goal is not None else pos
    return pos


def test_a_slowly_closing_leader_arm_still_grasps():
    logging.disable(logging.WARNING)
    try:
        gate = GripperGate(ControllerConfig(epsilon_pct=1.5, diameter_mm=40.0), units_per_m=UPM)
        _gate_run(gate, lambda t: max(0.0, 50.0 - 0.05 * t), 1200)  # 3.5 mm/s < v_close
    finally:
        logging.disable(logging.NOTSET)
    s = gate.ctrl.state
    assert gate.n_aborts == 0 and s.latched and s.fault_code == FaultCode.NONE


def test_epsilon_mode_nets_at_the_requested_epsilon():
    gate = GripperGate(
        ControllerConfig(epsilon_pct=1.5, diameter_mm=40.0), action_mode="epsilon", units_per_m=UPM
    )
    pos = _gate_run(gate, lambda t: 3.0, 1500)
    s = gate.ctrl.state
    assert s.epsilon == pytest.approx(0.03) and s.latched
    net_3 = 0.040 * (1 - 0.03) - ControllerConfig().net_tolerance_m
    assert gate.ctrl.guard.budget.net_gap == pytest.approx(net_3)
    assert (0.040 - pos / UPM) / 0.040 <= 0.03


def test_a_mirrored_crossing_slows_the_close_and_one_mirrored_sample_is_not_a_fault():
    ctrl = ControllerConfig(epsilon_pct=1.5, diameter_mm=40.0).build()
    for i in range(10):
        ctrl.step(0.045, IDLE + 1e-6 * i)
    # the slow window opened; with the jaw this wide (the approach of a push,
    # control/push.py) a reading that is no force reading stands it still
    assert ctrl.step(0.044, IDLE - 0.05) == 0.0
    assert ctrl.detector.crossed
    near = ControllerConfig(epsilon_pct=1.5, diameter_mm=40.0).build()
    for i in range(10):
        near.step(0.0409, IDLE + 1e-6 * i)  # the warm-up closes the goal to 40.1 mm
    assert near.step(0.0409, IDLE - 0.05) == pytest.approx(0.2e-3)  # at the object: slow
    one = ControllerConfig(
        epsilon_pct=3.0, diameter_mm=40.0, detector=DetectorConfig(n_persist=1)
    ).build()
    for i in range(10):
        one.step(0.045, IDLE + 1e-6 * i)
    one.step(0.044, IDLE - 0.05)
    assert not one.state.aborted  # N_persist = 1 still needs 3 mirrored ticks


def test_a_slow_window_that_closes_before_the_latch_has_no_floor_and_the_check_returns():
    # A quiet spell of 3 ticks closes the window before most latches: more than the risk
    # never latches in the window, so no epsilon is certified (this used to loop for ever
    # doubling the bracket, with x reaching inf and the tick count overflowing).
    cfg = ControllerConfig(
        diameter_mm=35.0, epsilon_pct=3.0, detector=DetectorConfig(slow_window_ticks=3)
    )
    assert cfg.certificate().parts(0.035).total == float("inf")
    with pytest.raises(FloorError, match="epsilon_pct=3 cannot be certified.*3 quiet ticks"):
        cfg.build()


def test_a_refusal_suggests_speeds_for_a_slow_close_too():
    # v_close 1 mm/s, epsilon just under its floor: the suggestion lowers both speeds, and the
    # window's quiet spell grows with the slower window (else the suggestion never certifies)
    floor = ControllerConfig(diameter_mm=35.0, epsilon_pct=3.0, v_close_mm_s=1.0).build().floor
    cfg = ControllerConfig(diameter_mm=35.0, epsilon_pct=floor * 95, v_close_mm_s=1.0)
    with pytest.raises(FloorError, match=r"v_close_mm_s<=0\.\d+ with v_persist_mm_s<=0\.1"):
        cfg.build()
