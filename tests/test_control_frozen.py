"""The frozen-reading check (STUCK_EFFORT) on quantised readings (control/frozen.py).

A live reading quantised to steps comparable with its noise repeats exactly by chance; the
count of repeats that means "frozen" must come from the quantum, or a long hold of a live
sensor ends in false STUCK_EFFORT codes (and before the latch, an abort).
"""

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig, FaultCode
from lerobot_dsgrasp.control.frozen import (
    FALSE_ALARM,
    MAX_STUCK_TICKS,
    repeat_probability,
    stuck_ticks_for,
)
from lerobot_dsgrasp.sim.plant import HookeanPlant

ALPHA, SIGMA, D = 0.025, 0.003, 0.035
CURRENT_QUANTUM = 0.0065  # an STS3215's Present_Current step, 6.5 mA


@pytest.mark.parametrize("sigma_q", [0.46, 1.0, 4.0])
def test_the_repeat_probability_matches_a_monte_carlo_of_quantised_noise(sigma_q):
    rng = np.random.default_rng(3)
    n_runs = 400_000
    for level in (0.0, 0.5):  # the centre of a quantum and its edge
        x = np.round(level + sigma_q * rng.standard_normal((n_runs, 3)))
        for n in (2, 3):
            empirical = np.mean(np.all(x[:, :n] == x[:, :1], axis=1))
            model = repeat_probability(n, sigma_q, 1.0)
            assert empirical <= model * 1.02 + 3e-3  # the model takes the worst level
            if level == 0.0:
                assert empirical == pytest.approx(model, rel=0.03, abs=2e-3)


def test_stuck_ticks_hold_the_false_alarm_rate_and_grow_as_the_noise_shrinks():
    counts = [stuck_ticks_for(s, 1.0) for s in (4.0, 1.0, 0.46, 0.3)]
    assert counts == sorted(counts) and counts[0] == 7  # the Feetech defaults: sigma 4, q 1
    for s, n in zip((4.0, 1.0, 0.46, 0.3), counts, strict=True):
        assert repeat_probability(n, s, 1.0) <= FALSE_ALARM < repeat_probability(n - 1, s, 1.0)
    assert stuck_ticks_for(0.01, 1.0) == MAX_STUCK_TICKS  # noise far below the quantum
    assert stuck_ticks_for(SIGMA, 0.0) == 3  # an analogue reading never repeats by chance


def _close_and_hold(quantum, seed, freeze=None, ticks=5000, free_ticks=14.5):
    """A close and a hold on the analytic plant, readings quantised to `quantum`, the held
    level moved to the centre of a quantum after the commit (where a live reading repeats
    most); `freeze` = (start, ticks): the reading stuck at the quantised rest level. Returns
    (controller, whether any tick carried STUCK_EFFORT)."""
    cfg = ControllerConfig(
        epsilon_pct=1.5, diameter_mm=D * 1e3,
        detector=DetectorConfig(noise_sigma=SIGMA, effort_quantum=quantum),
    )  # fmt: skip
    ctrl = cfg.build()
    v = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s
    plant = HookeanPlant(
        k=3000.0, diameter_m=D, alpha=ALPHA, sigma=SIGMA, gap0_m=D + free_ticks * v, seed=seed
    )
    rest = quantum * round(plant.i_idle / quantum)
    stuck, centred = False, False
    for t in range(ticks):
        if ctrl.state.committed and not centred:
            level = plant.i_idle + ALPHA * plant.force
            plant.i_idle += quantum * round(level / quantum) - level
            centred = True
        gap, effort = plant.read()
        effort = quantum * round(effort / quantum)
        if freeze is not None and freeze[0] <= t < freeze[0] + freeze[1]:
            effort = rest
        plant.advance(ctrl.step(gap, effort))
        stuck |= ctrl.state.fault_code == FaultCode.STUCK_EFFORT
    return ctrl, stuck


def test_a_live_current_reading_in_6_5_ma_steps_raises_no_stuck_effort_over_long_holds():
    # 3 mA of noise on 6.5 mA steps: the old rule (21 repeats) fired about once in 1000 ticks
    # of a still hold at the worst level, so six 100 s holds carried STUCK_EFFORT codes
    for seed in range(6):
        ctrl, stuck = _close_and_hold(CURRENT_QUANTUM, seed)
        assert ctrl.state.committed and not ctrl.state.aborted
        assert not stuck, seed


def test_a_frozen_quantised_reading_is_still_caught_before_the_latch_and_after_it():
    n = stuck_ticks_for(SIGMA, CURRENT_QUANTUM)
    # frozen in the air, with 80 ticks of free travel: the net would not stop it before
    ctrl, _ = _close_and_hold(CURRENT_QUANTUM, 0, (12, n + 5), ticks=200, free_ticks=80)
    assert ctrl.state.aborted and ctrl.state.fault_code == FaultCode.STUCK_EFFORT
    ctrl, stuck = _close_and_hold(CURRENT_QUANTUM, 0, (400, n + 5), ticks=400 + n + 3)
    assert ctrl.state.committed and not ctrl.state.aborted and stuck
