"""dsgrasp-calibrate-noise's measurements of the admitted model (hardware/noise_model.py) on
streams with a known correlation, delay and drift, and the file's model in the floor."""

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.hardware import calibration_file as cf
from lerobot_dsgrasp.hardware import noise_model as nm


def ar1(rng, n, rho, sigma=1.0):
    z = np.empty(n)
    z[0] = rng.normal()
    for i in range(1, n):
        z[i] = rho * z[i - 1] + np.sqrt(1 - rho**2) * rng.normal()
    return sigma * z


@pytest.mark.parametrize("rho", [0.0, 0.3, 0.6])
def test_the_pooled_autocorrelation_recovers_rho_and_its_bound_covers_it(rho):
    rng = np.random.default_rng(5)
    groups = [ar1(rng, 300, rho) + level for level in (0.0, 5.0, -3.0, 1.0)]  # own means
    est, upper = nm.ar1_upper(groups)
    assert est == pytest.approx(rho, abs=0.08)
    assert est < upper and upper >= rho


def test_the_effort_delay_is_the_ticks_the_offset_shows_after_the_motion():
    rng = np.random.default_rng(2)
    lead, offset, sigma = 3, 14.0, 4.0
    for delay in (0, 1, 2):
        onsets = [
            np.concatenate([np.zeros(lead + delay), np.full(8 - delay, offset)])
            + rng.normal(0, sigma, lead + 8)
            for _ in range(10)
        ]
        assert nm.effort_delay_ticks(onsets, lead, offset, sigma) == delay
    # an offset within the mean's noise determines nothing
    quiet = [rng.normal(0, sigma, lead + 8) for _ in range(10)]
    assert nm.effort_delay_ticks(quiet, lead, 2.0, sigma) is None


def test_the_sessions_drift_is_what_the_baselines_moved_beyond_their_noise():
    assert nm.session_drift_sigmas([0.0, 0.1, -0.1], 0.0, 0.05, 1.0) == 0.0
    assert nm.session_drift_sigmas([0.0, 2.15, 0.0], 0.0, 0.05, 1.0) == pytest.approx(2.0)


def test_the_floor_covers_what_the_calibration_file_says():
    values = nm.admitted_values(
        rho=0.4, rho_upper=0.43, drift_sigmas=1.2, delay_ticks=2, quantum=0.001, n_samples=500
    )
    assert values["control.admitted.ar1_rho"] == pytest.approx(0.45)
    base = ControllerConfig(diameter_mm=35.0, epsilon_pct=3.0)
    calibrated = cf.apply(base, values)
    assert calibrated.admitted.delay_ticks == 2 and calibrated.admitted.sigma_samples == 500
    plain, parts = base.build().floor_parts(), calibrated.build().floor_parts()
    assert parts.timing == pytest.approx(2 * 4e-3 * 0.02 / 0.035)
    assert parts.drift > 1.2 * 0.003 / 0.025 / 70.0  # the drift at sigma's bound, and a quantum
    assert parts.total > plain.total + parts.timing + parts.drift
    # no correlation shown: its upper bound is written all the same (it replaces the real
    # robot's default 0.5); an undetermined delay is not written
    quiet = nm.admitted_values(
        rho=0.01, rho_upper=0.1, drift_sigmas=0.0, delay_ticks=None, quantum=0.0, n_samples=500
    )
    assert quiet["control.admitted.ar1_rho"] == pytest.approx(0.1)
    assert "control.admitted.delay_ticks" not in quiet
