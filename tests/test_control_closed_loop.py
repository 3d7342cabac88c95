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


def settled_strain(ctrl, plant, max_ticks=1500, hold=20):
    """(settled strain, peak true strain from the latch on) of one close."""
    s = ctrl.state
    strains, peak = [], 0.0
    for _ in range(max_ticks):
        gap, effort = plant.read()
        plant.advance(ctrl.step(gap, effort))
        strains.append(plant.true_strain)
        if s.latched:
            peak = max(peak, plant.true_strain)
        if s.committed and s.tick >= s.commit_tick + hold:
            return float(np.median(strains[-10:])), peak
    raise AssertionError(f"no commit within {max_ticks} ticks: {s}")


def make(
    epsilon,
    diameter,
    alpha_used,
    *,
    auto=False,
    law="budget",
    threshold=THRESHOLD,
    v_close=None,
    noise_free=False,
    **kw,
):
    base = ControllerConfig() if law == "budget" else ControllerConfig.paper_law()
    detector = DetectorConfig(
        threshold=threshold,
        baseline=base.detector.baseline,
        # a noise-free plant repeats its reading exactly, which is what a frozen sensor does
        stuck_ticks=10000 if noise_free else None,
    )
    return ControllerConfig(
        **{
            **{f: getattr(base, f) for f in ("hold_law", "v_close_mm_s", "v_persist_mm_s")},
            **({} if v_close is None else {"v_close_mm_s": v_close}),
            "epsilon_pct": epsilon * 100,
            "diameter_mm": "auto" if auto else diameter * 1e3,
            "min_diameter_mm": 35.0,
            "k_min_n_per_m": K_MIN,
            "k_max_n_per_m": K_MAX,
            "alpha": alpha_used,
            "detector": detector,
            "timeout_ticks": 1500,
            **kw,
        }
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
PROPERTY = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _ratio(p):
    return p["alpha_ratio"] + p["stretch"] * (p["k"] / K_MIN - p["alpha_ratio"])


def _plant(p, sigma=0.0):
    # the object touches somewhere inside a fast tick: the contact phase is drawn
    phase = np.random.default_rng(p["seed"]).random() * 1e-4
    return HookeanPlant(
        k=p["k"],
        diameter_m=p["diameter"],
        alpha=ALPHA,
        sigma=sigma,
        seed=p["seed"],
        gap0_m=p["diameter"] + 2e-3 + phase,
    )


@PROPERTY
@pytest.mark.parametrize("law", ["budget", "paper"])
@given(p=plants, eps_above=st.floats(0.0, 0.015))
def test_noise_free_strain_never_exceeds_epsilon(law, p, eps_above):
    alpha_used = ALPHA * _ratio(p)
    probe = make(0.2, p["diameter"], alpha_used, auto=p["auto"], law=law, noise_free=True)
    epsilon = min(0.2, probe.certified_epsilon_range[0] * (1 + 1e-9) + eps_above)
    ctrl = make(epsilon, p["diameter"], alpha_used, auto=p["auto"], law=law, noise_free=True)
    settled, peak = settled_strain(ctrl, _plant(p))
    assert settled <= epsilon + 1e-12
    if law == "budget":  # the budget also bounds every tick after the latch
        assert peak <= epsilon + 1e-12


@PROPERTY
@given(p=plants, eps_above=st.floats(0.0, 0.015))
def test_budget_law_under_the_paper_noise_holds_epsilon_at_every_tick(p, eps_above):
    alpha_used = ALPHA * _ratio(p)
    probe = make(0.2, p["diameter"], alpha_used, auto=p["auto"])
    epsilon = min(0.2, probe.certified_epsilon_range[0] * (1 + 1e-9) + eps_above)
    ctrl = make(epsilon, p["diameter"], alpha_used, auto=p["auto"])
    _, peak = settled_strain(ctrl, _plant(p, SIGMA), hold=150)
    assert peak <= epsilon


def test_paper_law_ratchets_past_epsilon_at_k_min_where_the_budget_law_does_not():
    # the review's finding, as a regression: same plant, same noise, same epsilon
    over = {"paper": 0, "budget": 0}
    for seed in range(40):
        p = {"k": K_MIN, "diameter": 0.035, "seed": seed}
        for law in over:
            ctrl = make(0.014, 0.035, ALPHA, law=law, allow_below_floor=True)
            _, peak = settled_strain(ctrl, _plant(p, SIGMA), hold=250)
            over[law] += peak > 0.014
    assert over["paper"] >= 30 and over["budget"] == 0


@settings(max_examples=40, deadline=None)
@given(k=st.floats(K_MIN, K_MAX), diameter=st.floats(0.035, 0.045), eps=st.floats(0.005, 0.03))
def test_settled_strain_approaches_the_bound_profile_as_the_floor_vanishes(k, diameter, eps):
    # the paper's law (its 3.4 profile): threshold and closing speed small enough that
    # detection spends almost nothing
    ctrl = make(eps, diameter, ALPHA, law="paper", threshold=1e-6, v_close=0.2, noise_free=True)
    plant = HookeanPlant(k=k, diameter_m=diameter, alpha=ALPHA, gap0_m=diameter + 2e-4)
    predicted = eps * K_MIN / k
    settled, _ = settled_strain(ctrl, plant, max_ticks=4000)
    assert settled == pytest.approx(predicted, rel=0.02)


@settings(max_examples=10, deadline=None)
@pytest.mark.parametrize("law", ["budget", "paper"])
@given(diameter=st.floats(0.035, 0.045), v_close=st.floats(1.0, 10.0), below=st.floats(0.01, 0.9))
def test_epsilon_below_the_floor_is_refused(law, diameter, v_close, below):
    v_persist = {} if law == "paper" else {"v_persist_mm_s": min(0.2, v_close)}
    floor = make(0.2, diameter, ALPHA, law=law, v_close=v_close, **v_persist)
    floor = floor.certified_epsilon_range[0]
    with pytest.raises(FloorError):
        make(floor * (1 - below), diameter, ALPHA, law=law, v_close=v_close, **v_persist)
