"""The admitted sensor and servo model (control/admitted.py) in the certified floor, checked
on the analytic plant through the real controller with streams it was not designed around
(studies/conditions.py: level steps and ramps before the latch, a late effort, a lagging
servo, AR(1) noise, a larger sigma)."""

import dataclasses

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.admitted import AdmittedModel, ar1_mean_factor
from lerobot_dsgrasp.sim.plant import HookeanPlant
from lerobot_dsgrasp.studies import certificate as cs
from lerobot_dsgrasp.studies.conditions import ISSUE_CONDITIONS, Condition, ConditionedSensor

SIGMA, ALPHA, K, D = 0.003, 0.025, 2000.0, 0.035
IDEAL = AdmittedModel.ideal()


def corner(admitted=IDEAL, **kw):
    return ControllerConfig(diameter_mm=35.0, epsilon_pct=3.0, admitted=admitted, **kw)


def test_the_ideal_model_is_the_certificate_as_it_was():
    assert corner().build().floor == pytest.approx(0.013928583553621776, rel=1e-9)
    parts = corner().build().floor_parts()
    assert parts.drift == 0.0 and parts.timing == 0.0


def test_each_admitted_size_moves_its_own_part_by_its_physics():
    base = corner().build().floor_parts()
    drift = corner(AdmittedModel(drift_sigmas=2.0)).build().floor_parts()
    # a level 2 sigma below the baseline delays the latch by exactly that force
    assert drift.drift == pytest.approx(2 * SIGMA / ALPHA / (K * D))
    assert drift.total == pytest.approx(base.total + drift.drift, abs=2e-5)
    quantum = corner(AdmittedModel(quantum=0.001)).build().floor_parts()
    assert quantum.drift == pytest.approx(0.001 / ALPHA / (K * D))
    late = corner(AdmittedModel(delay_ticks=2)).build().floor_parts()
    assert late.timing == pytest.approx(2 * 4e-3 * 0.02 / D)  # two fast ticks
    lag = corner(AdmittedModel(servo_lag_ms=20.0)).build().floor_parts()
    assert lag.timing == pytest.approx((4e-3 - 0.2e-3) * 0.02 / D)  # (v_close - v_slow) tau
    ar = corner(AdmittedModel(ar1_rho=0.5)).build().floor_parts()
    assert ar.baseline_noise == pytest.approx(
        base.baseline_noise * np.sqrt(ar1_mean_factor(10, 0.5)), rel=0.02
    )
    assert ar.latch_noise > base.latch_noise  # correlated misses: late latches likelier
    wide = corner(AdmittedModel(sigma_samples=160)).build().floor_parts()
    assert wide.latch_noise > base.latch_noise and wide.baseline_noise > base.baseline_noise
    servo = corner(AdmittedModel.servo()).build().floor
    assert servo > max(p.total for p in (drift, late, lag, ar, wide))


def test_the_ar1_mean_factor_is_the_exact_variance_of_a_mean():
    rng = np.random.default_rng(3)
    n, rho, runs = 10, 0.5, 40000
    z = np.empty((runs, n))
    z[:, 0] = rng.normal(size=runs)
    for i in range(1, n):
        z[:, i] = rho * z[:, i - 1] + np.sqrt(1 - rho**2) * rng.normal(size=runs)
    assert z.mean(1).var() * n == pytest.approx(ar1_mean_factor(n, rho), rel=0.03)
    assert ar1_mean_factor(10, 0.0) == 1.0


def test_sigma_bound_shrinks_with_the_calibrations_sample_count():
    factors = [AdmittedModel(sigma_samples=n).sigma_factor() for n in (50, 160, 1000, 10**5)]
    assert all(a > b > 1.0 for a, b in zip(factors, factors[1:], strict=False))
    assert factors[1] == pytest.approx(1.205, abs=0.01)  # the servo preset covers 1.2x


@pytest.mark.parametrize(
    "field, value, accepted",
    [
        ("ar1_rho", 0.99, "[0, 0.95]"),
        ("delay_ticks", -1, "0"),
        ("servo_lag_ms", float("nan"), "[0, 500]"),
        ("sigma_samples", 3, "10"),
    ],
)
def test_a_bad_admitted_size_names_the_field_the_value_and_the_range(field, value, accepted):
    with pytest.raises(ValueError) as err:
        AdmittedModel(**{field: value})
    text = str(err.value)
    assert f"admitted.{field}=" in text and accepted in text


def latch_strains(cfg: ControllerConfig, condition: Condition, n_runs: int) -> np.ndarray:
    """True strain at the latch of n closes at the corner under `condition` (real controller,
    random contact phase), the effort and the jaw as the condition makes them; then the goal
    is held and a lagging jaw catches up with it (what the floor's timing part covers)."""
    ctrl = cfg.build()
    v = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s
    out = np.empty(n_runs)
    for i in range(n_runs):
        rng = np.random.default_rng([17, i])
        gap0 = D + 16 * v + rng.random() * v
        plant = HookeanPlant(k=K, diameter_m=D, alpha=ALPHA, sigma=0.0, gap0_m=gap0)
        io = ConditionedSensor(plant, condition, SIGMA, seed=i)
        ctrl.reset()
        s = ctrl.state
        while not (s.latched or s.aborted):
            gap, effort = io.read(ctrl.detector.crossed)
            command = ctrl.step(gap, effort)
            assert s.tick < 600
            if not s.latched:
                io.advance(command)
        for _ in range(10):
            io.advance(0.0)
        # a level that drifts low can read as a mirrored squeeze before contact: the close
        # aborts and reopens (EFFORT_SIGN), holding nothing
        out[i] = 0.0 if s.aborted else plant.true_strain
    return out


# each condition against a model that admits it alone (where the certificate is tightest)
ONLY = {
    "none": IDEAL,
    "step -1 sigma after the baseline": AdmittedModel(drift_sigmas=1.0),
    "ramp -2 sigma over warm-up and approach": AdmittedModel(drift_sigmas=2.0),
    "ramp -2 sigma over ticks 10-20": AdmittedModel(drift_sigmas=2.0),
    "drop 2 sigma at the slow window": AdmittedModel(drift_sigmas=2.0),
    "effort 1 tick late": AdmittedModel(delay_ticks=1),
    "servo lag 20 ms": AdmittedModel(servo_lag_ms=20.0),
    "AR(1) rho 0.5": AdmittedModel(ar1_rho=0.5),
    "sigma 1.2x": AdmittedModel(sigma_samples=160),
}


@pytest.mark.parametrize("condition", ISSUE_CONDITIONS, ids=lambda c: c.name)
def test_the_latch_quantile_under_its_own_model_bounds_the_monte_carlo(condition):
    risk = 1e-2
    cfg = corner(ONLY[condition.name], risk=2 * risk)  # the latch's share is risk / 2
    assert condition.admitted_by(cfg.admitted)
    parts = cfg.build().floor_parts()
    mc = float(np.quantile(latch_strains(cfg, condition, 1500), 1.0 - risk))
    assert mc <= parts.latch + parts.lag
    if condition.name != "none":  # the ideal model does not cover it at the same quantile
        ideal = corner(risk=2 * risk).build().floor_parts()
        assert parts.latch > ideal.latch


def servo_corner_exceedances(n_runs: int, hold_ticks: int) -> dict[str, int]:
    base = corner(AdmittedModel.servo())
    out = {}
    for c in ISSUE_CONDITIONS:
        runs = cs.condition_runs(base, n_runs, hold_ticks, c)
        out[c.name] = cs.summarize(runs, cs.run_all(base, runs)).exceed
    return out


def test_at_the_servo_models_floor_no_admitted_condition_passes_epsilon_quick():
    assert servo_corner_exceedances(150, 50) == {c.name: 0 for c in ISSUE_CONDITIONS}


@pytest.mark.slow
def test_at_the_servo_models_floor_no_admitted_condition_passes_epsilon():
    # 5000 closes each with a 150-tick hold (docs/results.md has the 20 000-run rows)
    assert servo_corner_exceedances(5000, 150) == {c.name: 0 for c in ISSUE_CONDITIONS}


def test_the_ideal_floor_is_exceeded_by_a_drift_before_the_latch():
    """The reproduction of issue 19's table, at its sharpest row: a -2 sigma ramp over ticks
    10-20 lands before the latch and passes the ideal model's floor (550 of 20 000 closes in
    the issue); the servo model's floor holds it."""
    ramp = ISSUE_CONDITIONS[3]
    ideal = corner()
    runs = cs.condition_runs(ideal, 400, 20, ramp)
    assert cs.summarize(runs, cs.run_all(ideal, runs)).exceed >= 3
    servo = dataclasses.replace(ideal, admitted=AdmittedModel.servo())
    runs = cs.condition_runs(servo, 400, 20, ramp)
    assert cs.summarize(runs, cs.run_all(servo, runs)).exceed == 0
