"""No silent squeeze: the budget law's guard under the faults a real servo produces.

Every run below closes on a noisy analytic Hookean object with one deterministic fault
(lerobot_dsgrasp/sim/faults.py). In fixed-D mode each must end at or below epsilon plus the
net's tolerance, or stop with a fault code; before the latch a fault reopens the jaw to where
the close started.
"""

import itertools

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig, FaultCode, Phase
from lerobot_dsgrasp.control.faults import ABORTS
from lerobot_dsgrasp.sim.faults import Fault
from lerobot_dsgrasp.sim.plant import HookeanPlant

ALPHA, SIGMA, IDLE = 0.025, 0.003, 0.12
D, EPS = 0.035, 0.0145


def run(cfg, *faults, k=2000.0, seed=0, ticks=900, gap0=None, phase=None):
    """(controller, peak true strain over the whole run, plant)."""
    rng = np.random.default_rng([seed, 7])
    v = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s
    if gap0 is None:
        gap0 = D + 14 * v + (rng.random() if phase is None else phase) * v
    plant = HookeanPlant(
        k=k, diameter_m=D, alpha=ALPHA, sigma=SIGMA, i_idle=IDLE, gap0_m=gap0, seed=seed
    )
    ctrl = cfg.build()
    peak = plant.true_strain
    for t in range(ticks):
        gap, effort = plant.read()
        for f in faults:
            gap, effort = f.apply(t, gap, effort)
        plant.advance(ctrl.step(gap, effort))
        peak = max(peak, plant.true_strain)
    return ctrl, peak, plant


def cfg(**kw):
    return ControllerConfig(**{"epsilon_pct": EPS * 100, "diameter_mm": D * 1e3, **kw})


BOUND = EPS + cfg().net_tolerance_m / D  # epsilon plus the net's tolerance


def test_one_large_spike_in_the_warmup_is_ignored_by_the_median_baseline():
    ctrl, peak, _ = run(cfg(), Fault("spike", start=4, size=1.0))  # +1 A = 40 N of "force"
    assert ctrl.state.committed and ctrl.state.fault_code == FaultCode.NONE
    assert peak <= EPS
    # the paper's mean baseline reads the spike as 0.1 A of offset and squeezes for it
    _, paper_peak, _ = run(
        ControllerConfig.paper_law(epsilon_pct=EPS * 100, diameter_mm=35.0, allow_below_floor=True),
        Fault("spike", start=4, size=1.0),
    )
    assert paper_peak > 2 * EPS


def test_an_overflowing_warmup_sample_is_ignored_too():
    ctrl, peak, _ = run(cfg(), Fault("spike", start=3, size=1e300))
    assert ctrl.state.committed and peak <= EPS


def test_a_disturbed_warmup_is_refused_before_any_contact():
    ctrl, peak, plant = run(cfg(), Fault("spike", start=2, ticks=3, size=0.05))
    s = ctrl.state
    assert s.aborted and s.fault_code == FaultCode.BASELINE_SPREAD and s.phase == Phase.ABORTED
    assert peak == 0.0 and plant.gap_m == pytest.approx(s.start_gap_m)


def test_a_baseline_outside_the_calibrated_rest_level_is_refused():
    det = DetectorConfig(rest_level=IDLE, rest_allowance=0.01)
    ctrl, peak, _ = run(cfg(detector=det), Fault("step", start=0, size=0.03))
    assert ctrl.state.fault_code == FaultCode.BASELINE_LEVEL and peak == 0.0


def test_a_frozen_effort_before_the_latch_aborts_and_after_it_holds():
    ctrl, peak, _ = run(cfg(), Fault("stuck", start=14, ticks=40))
    assert ctrl.state.fault_code == FaultCode.STUCK_EFFORT and ctrl.state.aborted
    assert peak <= EPS
    # frozen at its contact value for 12 ticks after the latch (3.0 % under the old law)
    probe, _, _ = run(cfg(), ticks=200, phase=0.5)
    latch = probe.state.latch_tick
    ctrl, peak, _ = run(cfg(), Fault("stuck", start=latch + 1, ticks=12), phase=0.5)
    assert ctrl.state.latched and not ctrl.state.aborted and peak <= EPS


def test_a_wrong_effort_sign_aborts_as_a_mirror_contact():
    ctrl, peak, plant = run(cfg(), Fault("mirror", start=0, size=IDLE))
    s = ctrl.state
    assert s.aborted and s.fault_code == FaultCode.EFFORT_SIGN
    assert peak < EPS and plant.gap_m == pytest.approx(s.start_gap_m)


def test_a_threshold_within_reach_of_the_free_closing_level_is_refused():
    det = DetectorConfig(free_closing_offset=0.006, threshold=0.0099)
    with pytest.raises(ValueError, match="detector.threshold") as err:
        cfg(detector=det, close_during_warmup=False).build()
    assert "free_closing_offset" in str(err.value) and "0.0159" in str(err.value)


def test_a_wrong_effort_sign_shows_on_the_first_moving_ticks_with_a_calibrated_offset():
    # hardware-like: baseline at rest, closing free reads +0.01 above rest (calibrated), the
    # threshold 3.3 sigma above that moving level
    det = DetectorConfig(free_closing_offset=0.01, threshold=0.0199)
    c = cfg(detector=det, close_during_warmup=False, epsilon_pct=2.0)
    mirror_offset = [Fault("step", start=10, size=-0.01)]  # the sign is wrong: it reads -0.01
    ctrl, peak, _ = run(c, *mirror_offset)
    assert ctrl.state.fault_code == FaultCode.EFFORT_SIGN and peak == 0.0
    ctrl, _, _ = run(c, Fault("step", start=10, size=+0.01))
    assert ctrl.state.fault_code == FaultCode.NONE


def test_a_close_that_never_latches_stops_at_the_net_and_reopens():
    ctrl, peak, plant = run(cfg(), Fault("zero", start=10, ticks=10**6))
    s = ctrl.state
    assert s.aborted and s.fault_code in ABORTS
    assert peak <= BOUND and plant.gap_m == pytest.approx(s.start_gap_m)


def test_a_close_that_starts_inside_the_object_adds_nothing():
    for depth in (0.2e-3, 0.4e-3):
        ctrl, peak, plant = run(cfg(), gap0=D - depth)
        assert ctrl.state.fault_code == FaultCode.START_IN_CONTACT
        assert plant.gap_m == pytest.approx(D - depth) and peak == pytest.approx(depth / D)


def test_auto_diameter_refuses_a_latch_wider_than_any_declared_object():
    # a 3-tick start-of-motion transient with the jaw 20 mm wider than the 35 mm object
    c = cfg(diameter_mm="auto", min_diameter_mm=35.0, max_diameter_mm=45.0, v_push_mm_s=None)
    transient = Fault("spike", start=10, ticks=3, size=0.05)
    ctrl, peak, plant = run(c, transient, gap0=D + 20e-3)
    s = ctrl.state
    assert s.fault_code == FaultCode.LATCH_GAP and s.aborted and peak == 0.0
    # the one log line names both numbers: where it latched, and the largest object
    assert f"{s.x_c * 1e3:.2f} mm" in s.fault_detail and "45 mm" in s.fault_detail


def test_a_wide_transient_starts_a_push_that_ends_when_it_passes_and_the_close_grips():
    # the default: the same 2 N transient starts a push whose bound reads 3 % with the jaw
    # 20 mm wider than the object; the push stands still, the transient passes, its level
    # falls away, and the close approaches again (slowly) and grips the object below epsilon,
    # from the online bound with the drift allowance (the floor's latch quantile assumes no push)
    c = cfg(diameter_mm="auto", min_diameter_mm=35.0, max_diameter_mm=45.0)
    ctrl, peak, plant = run(c, Fault("spike", start=10, ticks=3, size=0.05), gap0=D + 20e-3)
    s = ctrl.state
    assert s.push_tick is not None and s.latch_tick > s.push_tick + 100
    assert s.committed and not s.aborted and s.fault_code == FaultCode.NONE
    assert 0.0 < peak <= EPS and plant.force > 0.0


def test_a_drifting_effort_after_the_commit_cannot_buy_travel():
    probe, _, _ = run(cfg(), ticks=200, phase=0.3)
    t = probe.state.commit_tick
    for size in (-2 * SIGMA, -1.7 * SIGMA, -5 * SIGMA):
        ctrl, peak, _ = run(
            cfg(), Fault("drift", start=t, ticks=400, size=size), phase=0.3, ticks=1500
        )
        assert not ctrl.state.aborted and peak <= EPS


STREAMS = [
    Fault("spike", start=20, size=-0.05),
    Fault("spike", start=25, ticks=2, size=-0.5),
    Fault("spike", start=30, size=0.5),
    Fault("stuck", start=22, ticks=12),
    Fault("stuck", start=30, ticks=60),
    Fault("drift", start=30, ticks=300, size=-2 * SIGMA),
    Fault("drift", start=30, ticks=300, size=2 * SIGMA),
    Fault("step", start=40, size=-SIGMA),
    Fault("step", start=40, size=SIGMA),
    Fault("sign_flip", start=28, ticks=4),
    Fault("zero", start=28, ticks=6),
    Fault("repeat", start=15),
    Fault("gap_jump", start=24, ticks=1, size=-0.5e-3),
    Fault("gap_jump", start=24, ticks=1, size=0.5e-3),
    Fault("missing", start=24, ticks=3, size=1.0),
    Fault("missing", start=24, ticks=3, size=-1.0),
    Fault("mirror", start=0, size=IDLE),
]


@pytest.mark.parametrize("fault", STREAMS, ids=lambda f: f"{f.kind}@{f.start}x{f.ticks}:{f.size:g}")
def test_every_fault_stream_ends_within_the_bound_or_with_a_fault_code(fault):
    for k, seed in itertools.product((2000.0, 4000.0, 10000.0), range(4)):
        f = Fault(fault.kind, fault.start, fault.ticks, fault.size)  # fresh state per run
        ctrl, peak, _ = run(cfg(), f, k=k, seed=seed)
        s = ctrl.state
        assert peak <= BOUND, (k, seed, s)
        assert s.committed or s.aborted or s.fault_code != FaultCode.NONE, (k, seed, s)
