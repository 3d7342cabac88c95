"""The latch's tail under AR(1) noise (control/correlated.py): the exact DP on the previous
tick's noise reduces to the iid chain at rho = 0, bounds a Monte-Carlo of the true strain at
the latch through the real controller on the analytic plant at rho > 0 (the warm-up drawn
from the same correlated stream), grows with rho (why the floor takes the worst of rho = 0
and rho_max), and converges at slow closes where the dependence-free bound did not."""

import dataclasses

import numpy as np
import pytest
from test_control_admitted import corner, latch_strains

from lerobot_dsgrasp.control import certificate as cert
from lerobot_dsgrasp.control.admitted import AdmittedModel
from lerobot_dsgrasp.control.correlated import AR1Tail
from lerobot_dsgrasp.studies.conditions import Condition

D = 0.035


def quantile_m(m, tail, risk=5e-5):
    return cert._tail_quantile(tail, m, risk)


@pytest.mark.parametrize("admitted", [AdmittedModel.ideal(), AdmittedModel.servo()])
def test_at_rho_zero_the_ar1_chain_is_the_iid_one(admitted):
    """The same chain: the tails differ only by the slow tables' margin grids (kappa apart
    here, 0.02 sigma in the iid one, both interpolated linearly) and by the slow window's
    closing, which the iid chain counts and the AR(1) one bounds apart."""
    m = dataclasses.replace(corner(admitted).certificate().model, rho=0.0)
    for model in (m, dataclasses.replace(m, window_ticks=10**6)):  # and a window never closing
        iid, ar1 = cert._LatchTail(model), AR1Tail(model, 0.0)
        for x in np.linspace(0.4e-3, 0.8e-3, 9):
            assert ar1(x) == pytest.approx(iid(x), abs=1e-4)
        q = quantile_m(model, iid)
        assert quantile_m(model, ar1) == q
        assert ar1(q) == pytest.approx(iid(q), rel=1e-5)  # in the tail: the same to 1e-5


def test_the_latch_quantile_grows_with_rho_so_the_grid_ends_suffice():
    """The floor takes the worst of rho = 0 and rho_max (correlated._RHO_POINTS): the
    quantile is increasing in rho, checked here on the servo corner and the slowest close
    the docs tabulate."""
    for v_close in (4.0, 2.0):
        m = corner(AdmittedModel.servo(), v_close_mm_s=v_close).certificate().model
        q = [quantile_m(m, AR1Tail(m, rho)) for rho in (0.0, 0.15, 0.3, 0.4, 0.5)]
        assert all(a < b for a, b in zip(q, q[1:], strict=False)), q


def rho_quantiles(rho: float, n_runs: int, risk: float) -> tuple[float, float]:
    """(the Monte-Carlo's (1 - risk) quantile of the true strain at the latch, the floor's
    latch + lag under a model that admits only this rho), at the corner."""
    cfg = corner(AdmittedModel(ar1_rho=rho), risk=2 * risk)  # the latch's share is risk / 2
    parts = cfg.build().floor_parts()
    strains = latch_strains(cfg, Condition(f"AR(1) rho {rho:g}", rho=rho), n_runs)
    return float(np.quantile(strains, 1.0 - risk)), parts.latch + parts.lag


@pytest.mark.parametrize("rho", [0.3, 0.8])
def test_the_ar1_quantile_bounds_the_monte_carlo_quick(rho):
    mc, bound = rho_quantiles(rho, 1500, 1e-2)
    assert mc <= bound
    assert bound - mc < 0.003  # a tail, not a loose bound (0.3 % of D at 1e-2)


@pytest.mark.slow
@pytest.mark.parametrize("rho", [0.3, 0.5, 0.8])
def test_the_ar1_quantile_bounds_the_monte_carlo(rho):
    mc, bound = rho_quantiles(rho, 20000, 1e-3)
    assert mc <= bound
    assert bound - mc < 0.003


def test_a_slow_close_under_the_servo_model_has_a_floor():
    """The dependence-free bound gave none at v_close <= 2 mm/s (its window-closing term
    alone passed the risk); the exact chain's is below the 4 mm/s close's."""
    slow = corner(AdmittedModel.servo(), v_close_mm_s=2.0).build().floor
    fast = corner(AdmittedModel.servo()).build().floor
    assert np.isfinite(slow) and slow < fast - 0.003
