"""Closed-loop property tests on the analytic Hookean plant (paper 3.4 and 6.3).

The plant moves the jaw at exactly the commanded velocity and reads
I = I_idle + alpha * F (+ noise); the controller uses alpha_used with
alpha_used / alpha <= k / k_min. "Settled" is the paper's strain at stop: the median true
strain over the last 10 of the 20 hold ticks after the commit.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig, FloorError
from lerobot_dsgrasp.sim.plant import HookeanPlant

K_MIN, K_MAX = 2000.0, 10000.0
ALPHA = 0.025
SIGMA = 0.003
THRESHOLD = 3.3 * SIGMA


def settled_strain(ctrl, plant, max_ticks=1500):
    s = ctrl.state
    strains = []
    for _ in range(max_ticks):
        gap, effort = plant.read()
        plant.advance(ctrl.step(gap, effort))
        strains.append(plant.true_strain)
        if s.committed and s.tick >= s.commit_tick + 20:
            return float(np.median(strains[-10:]))
    raise AssertionError(f"no commit within {max_ticks} ticks: {s}")


def make(epsilon, diameter, alpha_used, *, auto=False, threshold=THRESHOLD, v_close=5.0, **kw):
    return ControllerConfig(
        epsilon_pct=epsilon * 100,
        diameter_mm="auto" if auto else diameter * 1e3,
        min_diameter_mm=35.0,
        k_min_n_per_m=K_MIN,
        k_max_n_per_m=K_MAX,
        alpha=alpha_used,
        detector=DetectorConfig(threshold=threshold),
        v_close_mm_s=v_close,
        timeout_ticks=1500,
        **kw,
    ).build()


plants = st.fixed_dictionaries(
    {
        "k": st.floats(K_MIN, K_MAX),
        "diameter": st.floats(0.035, 0.045),
        # alpha_used / alpha_true drawn inside the certified range [0.5, k / k_min]
        "alpha_ratio": st.floats(0.5, 1.0),
        "stretch": st.floats(0.0, 1.0),
        "auto": st.booleans(),
        "seed": st.integers(0, 2**16),
    }
)
PROPERTY = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _ratio(p):
    return p["alpha_ratio"] + p["stretch"] * (p["k"] / K_MIN - p["alpha_ratio"])


@PROPERTY
@given(p=plants, eps_above=st.floats(0.0, 0.015))
def test_noise_free_settled_strain_never_exceeds_epsilon(p, eps_above):
    ratio = _ratio(p)
    alpha_true = ALPHA
    ctrl_probe = make(0.2, p["diameter"], alpha_true * ratio, auto=p["auto"])
    epsilon = min(0.2, ctrl_probe.certified_epsilon_range[0] * (1 + 1e-9) + eps_above)
    ctrl = make(epsilon, p["diameter"], alpha_true * ratio, auto=p["auto"])
    plant = HookeanPlant(k=p["k"], diameter_m=p["diameter"], alpha=alpha_true, seed=p["seed"])
    assert settled_strain(ctrl, plant) <= epsilon + 1e-12


@PROPERTY
@given(p=plants, eps_above=st.floats(0.0, 0.015))
def test_noisy_settled_strain_within_noise_tolerance_of_epsilon(p, eps_above):
    # Tolerance: effort noise sigma maps to sigma_r = sigma / (alpha_used k_min D) of r_hat;
    # the close-or-hold law ratchets on negative noise excursions, so over a 20-tick hold the
    # estimate can settle a few sigma_r above epsilon (docs/method.md, "noise ratchet").
    ratio = _ratio(p)
    alpha_used = ALPHA * ratio
    ctrl_probe = make(0.2, p["diameter"], alpha_used, auto=p["auto"])
    epsilon = min(0.2, ctrl_probe.certified_epsilon_range[0] * (1 + 1e-9) + eps_above)
    ctrl = make(epsilon, p["diameter"], alpha_used, auto=p["auto"])
    plant = HookeanPlant(
        k=p["k"], diameter_m=p["diameter"], alpha=ALPHA, sigma=SIGMA, seed=p["seed"]
    )
    sigma_r = SIGMA / (alpha_used * K_MIN * 0.035)
    assert settled_strain(ctrl, plant) <= epsilon + 4 * sigma_r


@settings(max_examples=40, deadline=None)
@given(k=st.floats(K_MIN, K_MAX), diameter=st.floats(0.035, 0.045), eps=st.floats(0.005, 0.03))
def test_settled_strain_approaches_the_bound_profile_as_the_floor_vanishes(k, diameter, eps):
    # threshold and closing speed small enough that detection spends almost nothing
    ctrl = make(eps, diameter, ALPHA, threshold=1e-6, v_close=0.2)
    plant = HookeanPlant(k=k, diameter_m=diameter, alpha=ALPHA, gap0_m=diameter + 2e-4)
    predicted = eps * K_MIN / k
    assert settled_strain(ctrl, plant, max_ticks=4000) == pytest.approx(predicted, rel=0.02)


@settings(max_examples=40, deadline=None)
@given(diameter=st.floats(0.035, 0.045), v_close=st.floats(1.0, 10.0), below=st.floats(0.01, 0.9))
def test_epsilon_below_the_floor_is_refused(diameter, v_close, below):
    floor = make(0.2, diameter, ALPHA, v_close=v_close).certified_epsilon_range[0]
    with pytest.raises(FloorError):
        make(floor * (1 - below), diameter, ALPHA, v_close=v_close)
