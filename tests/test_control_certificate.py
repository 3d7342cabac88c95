"""The certified floor (control/certificate.py) against the paper's formula and against a
Monte-Carlo quantile of the true latch strain through the real controller objects."""

import numpy as np
import pytest

from lerobot_dsgrasp.control import (
    ControllerConfig,
    DetectorConfig,
    certified_floor,
    detection_floor,
)
from lerobot_dsgrasp.control.gaussian import normal_isf, normal_sf
from lerobot_dsgrasp.sim.plant import HookeanPlant

PAPER_SENSOR = dict(threshold=0.0099, noise_sigma=0.003, alpha=0.025, n_warm=10, n_persist=3)
CORNER = dict(k_min=2000.0, diameter_m=0.035, control_period_s=0.02)


def floor(**kw):
    args = {
        **PAPER_SENSOR,
        **CORNER,
        "v_close": 4e-3,
        "v_slow": 0.2e-3,
        "risk": 5e-5,
        "window_ticks": 93,
        **kw,
    }
    return certified_floor(**args)


def test_the_default_controller_certifies_1_4_pct_on_the_softest_smallest_object():
    # the certificate issue's requirement: k_min = 2000 N/m, D_min = 35 mm, the paper's noise
    parts = ControllerConfig(diameter_mm="auto", min_diameter_mm=35.0).build().floor_parts()
    assert parts.total <= 0.014
    assert parts.risk == pytest.approx(5e-5)  # half of the per-grasp 1e-4


def test_noise_free_the_floor_is_the_papers_formula_at_the_worst_phase():
    tiny = floor(noise_sigma=1e-12, v_slow=4e-3)
    paper = detection_floor(
        threshold=0.0099,
        alpha=0.025,
        k=2000.0,
        diameter_m=0.035,
        v_close=4e-3,
        control_period_s=0.02,
        n_persist=3,
    )
    # up to the quarter slow tick the phase grid allows for what lies between its points
    grid = 0.25 * 4e-3 * 0.02 / 0.035
    assert paper <= tiny.latch <= paper + grid
    assert tiny.baseline_noise == pytest.approx(0.0, abs=1e-9)
    assert tiny.latch_noise <= grid


def test_parts_add_up_and_each_knob_moves_its_own_part():
    base = floor()
    assert base.total == pytest.approx(
        base.threshold
        + base.offset
        + base.phase
        + base.slow_window
        + base.baseline_noise
        + base.latch_noise
        + base.lag
        + base.goal_tick
    )
    assert floor(goal_resolution_m=1.1e-4).goal_tick == pytest.approx(1.1e-4 / 0.035)
    sloped = floor(slope_error=0.1)
    assert sloped.phase == pytest.approx(1.1 * base.phase)
    assert sloped.slow_window == pytest.approx(1.1 * base.slow_window)
    # a free-closing reading below the rest level delays the latch by that force
    below = floor(free_closing_offset=-0.003)
    assert below.offset == pytest.approx(0.003 / 0.025 / (2000 * 0.035))
    assert below.total > base.total + 0.9 * below.offset
    assert floor(baseline="mean").baseline_noise < base.baseline_noise  # a median costs 25 %
    assert floor(n_warm=40).total < base.total


def test_noise_parts_scale_with_the_normal_quantile_of_the_risk():
    risks = [1e-2, 1e-3, 1e-4, 1e-5]
    noise = [floor(risk=r).baseline_noise + floor(risk=r).latch_noise for r in risks]
    assert all(a < b for a, b in zip(noise, noise[1:], strict=False))
    z = [normal_isf(r) for r in risks]
    per_z = [(b - a) / (zb - za) for a, b, za, zb in zip(noise, noise[1:], z, z[1:], strict=False)]
    assert max(per_z) / min(per_z) < 1.5  # close to linear in z, as a Gaussian tail is


def test_normal_tail_is_accurate_far_out():
    assert float(normal_sf(0.0)) == pytest.approx(0.5)
    assert float(normal_sf(3.0)) == pytest.approx(1.3498980316e-3, rel=1e-6)
    assert float(normal_sf(6.0)) == pytest.approx(9.8658765e-10, rel=1e-6)
    assert normal_isf(1e-4) == pytest.approx(3.7190165, rel=1e-6)


def latch_strains(n_runs, seed0=0):
    """True strain at the latch sample of n closes at the binding corner (k_min, D = 35 mm),
    through the real controller and a random contact phase."""
    cfg = ControllerConfig(epsilon_pct=1.5, diameter_mm=35.0)
    v = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s
    ctrl = cfg.build()
    out = np.empty(n_runs)
    for i in range(n_runs):
        rng = np.random.default_rng([seed0, i])
        gap0 = 0.035 + 12 * v + rng.random() * v
        plant = HookeanPlant(
            k=2000.0,
            diameter_m=0.035,
            alpha=0.025,
            sigma=0.003,
            gap0_m=gap0,
            seed=int(rng.integers(2**31)),
        )
        ctrl.reset()
        s = ctrl.state
        while not s.latched:
            gap, effort = plant.read()
            plant.advance(ctrl.step(gap, effort))
            if s.latched:
                out[i] = (0.035 - gap) / 0.035
            assert not s.aborted and s.tick < 400
    return out


# the 1e-3 quantile needs 20000 closes (about 5 s on a quiet core): the slow tier's
@pytest.mark.parametrize(
    "risk, n_runs", [(1e-2, 3000), pytest.param(1e-3, 20000, marks=pytest.mark.slow)]
)
def test_certified_latch_bounds_the_monte_carlo_quantile_and_is_tight(risk, n_runs):
    mc = float(np.quantile(latch_strains(n_runs), 1.0 - risk))
    certified = floor(risk=risk).latch
    assert mc <= certified
    # worst phase against a random one, and the conservative median standard error: the
    # certificate is not loose by more than about a fast tick's worth
    assert certified - mc < 0.0015


def test_the_detector_config_reaches_the_certificate():
    cfg = ControllerConfig(
        epsilon_pct=3.0, detector=DetectorConfig(noise_sigma=0.006, threshold=0.0198)
    )
    assert cfg.build().floor > ControllerConfig().build().floor
