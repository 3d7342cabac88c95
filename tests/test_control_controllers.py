"""The paper's law and the fixed-force baselines tick by tick (paper 3.5, 3.6, 6.3).

The certified budget law has its own tests (test_control_budget.py, test_control_guard.py).
"""

import math

import pytest

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig, Phase, StiffnessFitConfig

PAPER = ControllerConfig.paper_law

ALPHA = 0.025
I_IDLE = 0.12


def effort_for(force):
    return I_IDLE + ALPHA * force


def warm(ctrl, n=10, gap=0.05):
    for _ in range(n):
        ctrl.step(gap, I_IDLE)


def test_full_speed_before_latch_even_with_large_effort_during_confirmation():
    ctrl = PAPER(epsilon_pct=1.5).build()
    warm(ctrl)
    # a huge effort that has not yet persisted must not taper the close
    assert ctrl.step(0.041, effort_for(50.0)) == pytest.approx(0.005)
    assert ctrl.state.phase == Phase.CONFIRMING
    assert ctrl.step(0.041, effort_for(50.0)) == pytest.approx(0.005)
    assert ctrl.step(0.041, effort_for(50.0)) == 0.0  # latched, r_hat >> eps: hold
    assert ctrl.state.latched and ctrl.state.committed


def test_proportional_law_after_latch_and_reclose_on_drop():
    cfg = PAPER(epsilon_pct=1.5, kp_mm_s_per_pct=2.0, diameter_mm=40.0)
    ctrl = cfg.build()
    warm(ctrl)
    f_eps = 0.015 * 2000 * 0.04  # 1.2 N is r_hat = eps
    for _ in range(3):
        v = ctrl.step(0.0395, effort_for(0.6))
    assert ctrl.state.latched
    # r_hat = 0.75 %, error 0.75 % -> 2 mm/s/% * 0.75 % = 1.5 mm/s
    assert v == pytest.approx(1.5e-3)
    assert ctrl.step(0.0394, effort_for(f_eps)) == pytest.approx(0.0, abs=1e-12)
    assert ctrl.state.committed and ctrl.state.phase == Phase.HOLD
    # overshoot is clipped to a hold (v_release = 0), not an opening
    assert ctrl.step(0.0393, effort_for(2 * f_eps)) == 0.0
    # a drop during the lift re-closes with the same law
    assert ctrl.step(0.0393, effort_for(0.5 * f_eps)) == pytest.approx(2e-3 * 0.75)


def test_v_release_allows_active_opening():
    ctrl = PAPER(epsilon_pct=1.5, v_release_mm_s=0.5).build()
    warm(ctrl)
    for _ in range(3):
        v = ctrl.step(0.039, effort_for(10.0))
    assert v == pytest.approx(-0.5e-3)


def test_commit_when_command_below_fraction_and_timeout_without_contact():
    ctrl = PAPER(timeout_ticks=30).build()
    for _ in range(30):
        ctrl.step(0.05, I_IDLE)
    assert ctrl.state.timed_out and not ctrl.state.committed
    assert ctrl.state.closing_ticks == 30


def test_rest_warmup_holds_still():
    ctrl = PAPER(close_during_warmup=False).build()
    commands = [ctrl.step(0.05, I_IDLE) for _ in range(10)]
    assert commands == [0.0] * 10
    assert ctrl.step(0.05, I_IDLE) == pytest.approx(0.005)


def test_slow_window_opens_at_the_first_crossing_and_stays_open_until_the_latch():
    ctrl = PAPER(v_persist_mm_s=1.0).build()
    warm(ctrl)
    assert ctrl.step(0.041, I_IDLE) == pytest.approx(0.005)
    assert ctrl.step(0.041, effort_for(1.0)) == pytest.approx(0.001)
    # a broken persistence run does not return to v_close (paper 6.3: the window is from
    # the first crossing to the confirmation)
    assert ctrl.step(0.041, I_IDLE) == pytest.approx(0.001)
    assert ctrl.detector.run == 0 and not ctrl.state.latched


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), None])
def test_bad_samples_hold_and_report_fault(bad):
    ctrl = PAPER(epsilon_pct=1.5).build()
    warm(ctrl)
    assert ctrl.step(0.045, bad) == 0.0
    assert ctrl.step(bad, I_IDLE) == 0.0
    assert ctrl.state.fault and "holding" in ctrl.state.fault
    assert ctrl.state.n_faults == 2 and ctrl.state.consecutive_faults == 2
    # faults are invisible to the detector: no persistence progress, no new baseline sample
    assert ctrl.detector.run == 0 and ctrl.detector.tick == 9
    assert ctrl.step(0.045, I_IDLE) == pytest.approx(0.005)
    assert ctrl.state.fault is None and ctrl.state.consecutive_faults == 0


def test_bad_sample_during_squeeze_never_closes_further():
    ctrl = PAPER(epsilon_pct=1.5).build()
    warm(ctrl)
    for _ in range(3):
        ctrl.step(0.0395, effort_for(0.5))
    assert ctrl.state.latched and ctrl.state.command > 0
    assert ctrl.step(0.0394, float("nan")) == 0.0


def test_fixed_force_keeps_v_slow_after_a_broken_persistence_run():
    ctrl = PAPER(method="fixed_high", v_slow_mm_s=1.0).build()
    warm(ctrl)
    assert ctrl.step(0.041, effort_for(0.5)) == pytest.approx(0.001)
    assert ctrl.step(0.041, I_IDLE) == pytest.approx(0.001)  # paper 3.6: not back to v_close


def test_fixed_force_with_a_slow_v_slow_commits_only_when_its_force_is_reached():
    # v_slow = 0.2 mm/s is below 5 % of v_close: a speed-based commit would fire at the latch
    ctrl = PAPER(method="fixed_high", v_slow_mm_s=0.2).build()
    warm(ctrl)
    for _ in range(3):
        v = ctrl.step(0.041, effort_for(0.5))
    assert ctrl.state.latched and v == pytest.approx(0.0002)
    assert not ctrl.state.committed
    ctrl.step(0.040, effort_for(4.6))
    assert ctrl.state.committed


def test_fixed_low_stops_on_contact_and_creeps_at_v_slow_when_force_drops():
    ctrl = PAPER(method="fixed_low", v_slow_mm_s=1.0).build()
    warm(ctrl)
    assert ctrl.step(0.041, effort_for(0.5)) == pytest.approx(0.001)  # first crossing: v_slow
    ctrl.step(0.041, effort_for(0.6))
    assert ctrl.step(0.041, effort_for(0.7)) == 0.0  # latch: F - F_c = 0 >= 0
    assert ctrl.state.committed
    assert ctrl.step(0.041, effort_for(0.65)) == pytest.approx(0.001)


def test_fixed_high_stops_at_f_th_above_contact():
    ctrl = PAPER(method="fixed_high", f_th_effort=0.10).build()  # 4 N above contact
    warm(ctrl)
    for _ in range(3):
        ctrl.step(0.041, effort_for(0.5))
    assert ctrl.state.latched and not ctrl.state.committed
    assert ctrl.step(0.040, effort_for(4.4)) == pytest.approx(0.001)
    assert ctrl.step(0.040, effort_for(4.6)) == 0.0
    assert ctrl.state.committed


def test_auto_diameter_uses_gap_at_latch():
    ctrl = PAPER(diameter_mm="auto", min_diameter_mm=30.0, epsilon_pct=2.0).build()
    warm(ctrl)
    for _ in range(3):
        ctrl.step(0.0375, effort_for(0.5))
    assert ctrl.state.diameter_m == pytest.approx(0.0375)
    assert ctrl.state.r_hat == pytest.approx(0.5 / (2000 * 0.0375))


def test_set_epsilon_checks_floor():
    ctrl = PAPER(epsilon_pct=1.5).build()
    ctrl.set_epsilon(0.018)
    assert ctrl.state.epsilon == 0.018
    with pytest.raises(ValueError, match="floor"):
        ctrl.set_epsilon(0.005)
    lo, hi = ctrl.certified_epsilon_range
    assert lo == pytest.approx(0.396 / 80 + 0.0075) and hi == 0.20


def test_reset_rearms_everything():
    ctrl = PAPER(epsilon_pct=1.5).build()
    warm(ctrl)
    for _ in range(5):
        ctrl.step(0.039, effort_for(3.0))
    ctrl.reset()
    s = ctrl.state
    assert s.tick == -1 and not s.latched and not s.committed and s.i0 is None
    assert s.phase == Phase.WARMUP and math.isnan(s.gap_m)


def test_online_fit_raises_k_used_to_a_lower_bound_of_k():
    cfg = PAPER(
        epsilon_pct=5.0,
        v_close_mm_s=0.5,
        detector=DetectorConfig(threshold=0.001),
        fit=StiffnessFitConfig(enabled=True, min_travel_mm=0.2),
    )
    ctrl = cfg.build()
    warm(ctrl, gap=0.0402)
    gap, k = 0.0402, 6000.0
    for _ in range(600):
        v = ctrl.step(gap, effort_for(k * max(0.0, 0.040 - gap)))
        gap -= v * 0.02
    # the fit has an intercept (the latch fires with force already present) and hands over
    # a lower confidence bound: close to k, never above it by more than the noise allows
    assert 0.9 * k <= ctrl.state.k_used <= k * 1.001


def test_latch_and_commit_ticks_share_the_controller_clock_across_faults():
    ctrl = PAPER(epsilon_pct=1.5).build()
    warm(ctrl)  # ticks 0-9
    ctrl.step(0.041, float("nan"))  # tick 10: rejected, unseen by the detector
    for _ in range(3):  # ticks 11-13: the persistence window; r_hat >> eps at the latch
        ctrl.step(0.041, effort_for(50.0))
    s = ctrl.state
    assert s.latched and s.committed
    assert s.latch_tick == s.commit_tick == s.tick == 13


@pytest.mark.parametrize("gap_at_latch", [0.0, -0.002])
def test_auto_diameter_with_a_non_positive_gap_at_latch_holds(gap_at_latch):
    # a mis-calibrated gap mapping: D = x_c would divide by zero or make r_hat negative,
    # and a negative r_hat drives the law to full closing speed
    ctrl = PAPER(diameter_mm="auto", epsilon_pct=1.5).build()
    warm(ctrl)
    for _ in range(3):
        v = ctrl.step(gap_at_latch, effort_for(0.5))
    assert ctrl.state.latched
    assert ctrl.state.r_hat > ctrl.state.epsilon
    assert v == 0.0


def test_rest_warmup_ticks_do_not_count_toward_the_timeout():
    ctrl = PAPER(close_during_warmup=False, timeout_ticks=12).build()
    for _ in range(10 + 11):
        ctrl.step(0.05, I_IDLE)
    assert not ctrl.state.timed_out and ctrl.state.closing_ticks == 11
    ctrl.step(0.05, I_IDLE)
    assert ctrl.state.timed_out


def test_noise_margin_holds_z_sigma_r_below_epsilon():
    ctrl = PAPER(epsilon_pct=1.5, noise_margin_sigma=3.0).build()
    d = 0.003
    for i in range(10):  # warm-up efforts I_IDLE -+ d: mean I_IDLE, sample std d * sqrt(10/9)
        ctrl.step(0.05, I_IDLE + (d if i % 2 else -d))
    sigma = d * (10 / 9) ** 0.5
    margin = 3.0 * sigma / ALPHA / (2000 * 0.04)
    for _ in range(3):
        v = ctrl.step(0.0395, effort_for(0.6))  # r_hat = 0.75 %
    assert ctrl.state.noise_margin == pytest.approx(margin)
    assert v == pytest.approx(0.2 * (0.015 - margin - 0.0075))
    f_hold = (0.015 - margin) * 2000 * 0.04
    assert ctrl.step(0.0394, effort_for(f_hold)) == pytest.approx(0.0, abs=1e-12)


def test_noise_margin_shrinks_the_ratchet_at_k_min():
    import numpy as np

    from lerobot_dsgrasp.sim.plant import HookeanPlant

    def peak(margin, seed):
        ctrl = PAPER(epsilon_pct=1.5, noise_margin_sigma=margin).build()
        plant = HookeanPlant(k=2000, diameter_m=0.04, alpha=ALPHA, sigma=0.003, seed=seed)
        s, worst = ctrl.state, 0.0
        while s.commit_tick is None or s.tick < s.commit_tick + 250:
            gap, effort = plant.read()
            plant.advance(ctrl.step(gap, effort))
            worst = max(worst, plant.true_strain)
        return worst

    plain = np.array([peak(0.0, seed) for seed in range(40)])
    margin = np.array([peak(3.0, seed) for seed in range(40)])
    assert np.mean(plain > 0.015) > 0.9  # the paper's law ratchets past epsilon
    assert np.mean(margin > 0.015) < 0.3 and margin.mean() < 0.015
