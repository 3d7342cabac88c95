"""Each equation of paper section 3 and 6.3 on hand-computed numbers."""

import math

import pytest

from lerobot_dsgrasp.control import (
    certified_true_strain,
    check_floor,
    detection_floor,
    force_proxy,
    is_certified,
    stop_force,
    strain_estimate,
    threshold_from_noise,
)
from lerobot_dsgrasp.control.stiffness_fit import StiffnessFit


def test_force_proxy_is_effort_above_baseline_over_alpha():
    assert force_proxy(effort=0.17, i0=0.12, alpha=0.025) == pytest.approx(2.0)


def test_force_proxy_clips_negative_to_zero():
    assert force_proxy(effort=0.10, i0=0.12, alpha=0.025) == 0.0


def test_strain_estimate_divides_by_k_min_and_d():
    # 1.2 N on a 40 mm object with k_min = 2000 N/m -> 1.2 / 80 = 1.5 %
    assert strain_estimate(1.2, k_min=2000.0, diameter_m=0.040) == pytest.approx(0.015)


def test_stop_force_closed_form():
    assert stop_force(0.015, 2000.0, 0.040) == pytest.approx(1.2)


def test_certified_true_strain_scales_with_stiffness_and_alpha_ratio():
    assert certified_true_strain(0.015, 2000.0, 4000.0) == pytest.approx(0.0075)
    # alpha over-estimated by 1.5x on a 2x stiffer object: still certified, 1.125 %
    assert certified_true_strain(0.015, 2000.0, 4000.0, 1.5, 1.0) == pytest.approx(0.01125)
    assert is_certified(2000.0, 4000.0, 1.5, 1.0)
    assert not is_certified(2000.0, 4000.0, 2.5, 1.0)
    assert not is_certified(2000.0, 1500.0)


def test_threshold_from_noise_default_is_3_3_sigma():
    assert threshold_from_noise(0.003) == pytest.approx(0.0099)
    assert threshold_from_noise(4.0, n_sigma=5.0) == pytest.approx(20.0)


def test_detection_floor_terms():
    # threshold term: (0.0099 / 0.025) / (10000 * 0.04) = 0.396 / 400 = 0.099 %
    # persistence term: 3 * 0.005 * 0.02 / 0.04 = 0.75 %
    floor = detection_floor(
        threshold=0.0099,
        alpha=0.025,
        k=1e4,
        diameter_m=0.04,
        v_close=0.005,
        control_period_s=0.02,
        n_persist=3,
    )
    assert floor == pytest.approx(0.00099 + 0.0075)
    slowed = detection_floor(
        threshold=0.0099,
        alpha=0.025,
        k=1e4,
        diameter_m=0.04,
        v_close=0.005,
        control_period_s=0.02,
        n_persist=3,
        v_persist=0.001,
    )
    # (5 + 2 * 1) mm/s * 20 ms / 40 mm = 0.35 %
    assert slowed == pytest.approx(0.00099 + 0.0035)


def test_floor_over_range_binds_at_k_min_and_solves_for_speed():
    check = check_floor(
        epsilon=0.012,
        threshold=0.0099,
        alpha=0.025,
        k_min=2000.0,
        k_max=1e4,
        diameter_m=0.04,
        v_close=0.005,
        control_period_s=0.02,
        n_persist=3,
    )
    assert check.floor == pytest.approx(0.396 / 80 + 0.0075)
    assert check.floor_at_k_max == pytest.approx(0.00099 + 0.0075)
    # eps * D - dI/(alpha k_min) = 0.00048 - 0.000198 = 0.000282 m over 3 ticks of 20 ms
    assert check.v_close_needed == pytest.approx(0.000282 / 0.06)
    hopeless = check_floor(
        epsilon=0.003,
        threshold=0.0099,
        alpha=0.025,
        k_min=2000.0,
        k_max=1e4,
        diameter_m=0.04,
        v_close=0.005,
        control_period_s=0.02,
        n_persist=3,
    )
    assert hopeless.v_close_needed is None


def test_stiffness_fit_recovers_slope_and_gates_small_travel():
    fit = StiffnessFit(min_samples=5, min_travel_m=0.5e-3, max_rel_se=0.1)
    x_c = 0.040
    for i in range(1, 4):  # 0.1 .. 0.3 mm: too little travel for the gate
        fit.update(x_c, x_c - i * 1e-4, 3000.0 * i * 1e-4)
    assert fit.k_hat == pytest.approx(3000.0)
    assert fit.accepted() is None
    for i in range(4, 9):
        fit.update(x_c, x_c - i * 1e-4, 3000.0 * i * 1e-4)
    assert fit.accepted() == pytest.approx(3000.0)
    fit.update(x_c, x_c + 1e-3, 5.0)  # before contact: ignored
    assert fit.k_hat == pytest.approx(3000.0)
    assert not math.isnan(fit.k_hat)
