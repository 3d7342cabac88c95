"""The budget hold law tick by tick (control/budget.py, control/strain.py): the strain budget
granted at the latch, the cap on the goal, the held law on the window mean, and a live
epsilon change that can only shrink what is left."""

import pytest

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig, FaultCode, Phase

ALPHA, I_IDLE, DT = 0.025, 0.12, 0.02
K_MIN, D = 2000.0, 0.040


def effort_for(force):
    return I_IDLE + ALPHA * force


class Plant:
    """Jaw at the commanded goal, Hookean object of stiffness k, optional noise-free effort
    with a tiny dither so the stuck-sensor check does not see an exact repeat."""

    def __init__(self, k=K_MIN, gap0=D + 2e-3, extra=0.0):
        self.k, self.gap, self.extra, self.i = k, gap0, extra, 0

    @property
    def strain(self):
        return max(0.0, D - self.gap) / D

    def effort(self):
        self.i += 1
        return effort_for(self.k * max(0.0, D - self.gap)) + self.extra + 1e-9 * (self.i % 3)

    def run(self, ctrl, ticks, effort=None):
        peak = 0.0
        for _ in range(ticks):
            e = self.effort() if effort is None else effort(self)
            self.gap -= ctrl.step(self.gap, e) * DT
            if ctrl.state.latched:
                peak = max(peak, self.strain)
        return peak


def budget_ctrl(**kw):
    return ControllerConfig(**{"epsilon_pct": 1.5, "diameter_mm": 40.0, **kw}).build()


def test_latch_grants_a_budget_from_the_smaller_of_the_two_bounds():
    ctrl = budget_ctrl()
    plant = Plant()
    plant.run(ctrl, 400)
    s = ctrl.state
    assert s.latched and s.committed and s.fault_code == FaultCode.NONE
    cert_u = ctrl.certificate.latch_quantile_m / D
    assert s.ucb <= cert_u + 1e-12
    # the limit is the latch position less the budget, never below the net
    assert s.limit_gap_m >= D * (1 - 0.015) - 0.05e-3
    assert plant.strain <= 0.015


def test_goal_never_closes_past_the_limit_even_when_the_effort_stays_low():
    # r_hat frozen low after the latch (a drifting sensor): the law asks to close forever
    ctrl = budget_ctrl()
    plant = Plant()
    plant.run(ctrl, 60)
    assert ctrl.state.latched
    low = effort_for(0.1)
    peak = plant.run(ctrl, 3000, effort=lambda p: low + 1e-9 * (p.i % 7) + 0 * p.effort())
    s = ctrl.state
    assert s.goal_gap_m >= s.limit_gap_m - 1e-12
    assert peak <= 0.015 + 1e-12


def test_a_goal_ahead_of_the_jaw_at_the_latch_is_pulled_back_to_the_limit():
    floor = budget_ctrl().floor
    ctrl = budget_ctrl(epsilon_pct=floor * 100)  # epsilon at the floor: nothing to spend
    for _ in range(10):  # warm-up while closing
        ctrl.step(0.045, I_IDLE + 1e-6 * _)
    # the jaw lags: the goal is 0.2 mm ahead of (more closed than) where the jaw reads
    ctrl.state.goal_gap_m = 0.0398 - 2e-4
    for i in range(3):
        v = ctrl.step(0.0398, effort_for(3.0) + 1e-6 * i)
    s = ctrl.state
    assert s.latched and s.budget_m == pytest.approx(0.0, abs=1e-9)
    assert v < 0.0  # an opening command: back to the latch position
    assert s.goal_gap_m == pytest.approx(0.0398)


def test_held_law_recloses_only_on_a_clearly_low_window_mean():
    ctrl = budget_ctrl(hold_window_ticks=10, hold_window_z=2.0)
    plant = Plant()
    plant.run(ctrl, 200)
    s = ctrl.state
    assert s.committed and s.phase == Phase.HOLD
    assert s.r_hat_mean is not None
    sigma_r = 0.003 / ALPHA / (K_MIN * D)
    assert s.noise_margin == pytest.approx(2.0 * sigma_r / 10**0.5)


def test_a_live_epsilon_change_can_only_shrink_the_budget():
    ctrl = budget_ctrl(epsilon_pct=2.0)
    plant = Plant()
    plant.run(ctrl, 80)
    s = ctrl.state
    assert s.latched
    limit = ctrl.guard.limit()
    ctrl.set_epsilon(0.030)  # more epsilon: not a millimetre more travel
    assert ctrl.guard.limit() == pytest.approx(limit)
    ctrl.set_epsilon(0.016)  # less: the limit moves out
    assert ctrl.guard.limit() > limit
    peak = plant.run(ctrl, 500)
    assert peak <= 0.016 + 1e-12


def test_stiff_objects_get_the_offline_bound_and_stop_by_r_hat_far_below_epsilon():
    ctrl = budget_ctrl()
    plant = Plant(k=10000.0)
    plant.run(ctrl, 300)
    s = ctrl.state
    # r_hat reads 5x the true strain: the online bound is far above epsilon, the offline one
    # (the floor's latch quantile, valid for every k >= k_min) grants the budget
    assert s.ucb == pytest.approx(ctrl.certificate.latch_quantile_m / D)
    expected = D * (0.015 - s.ucb) - ctrl.certificate.lag_m
    # counted from the larger of the last two gap samples (one slow tick more open)
    assert expected - 0.2e-3 * DT - 1e-12 <= s.budget_m <= expected + 1e-12
    assert s.r_hat == pytest.approx(0.015, abs=0.002)  # stopped by the law, inside the budget
    assert plant.strain < 0.015 * K_MIN / 10000.0 + 0.004


def test_geometric_net_holds_whatever_the_effort_says_in_fixed_d_mode():
    # the effort never rises (a dead or wrongly scaled sensor): the approach stops at the net
    ctrl = budget_ctrl(detector=DetectorConfig(stuck_ticks=10000))
    plant = Plant()
    plant.run(ctrl, 600, effort=lambda p: I_IDLE + 1e-7 * (p.i % 5) + 0 * p.effort())
    s = ctrl.state
    assert s.aborted and s.fault_code == FaultCode.NO_LATCH
    assert plant.gap == pytest.approx(D + 2e-3)  # reopened to where the close started
    assert min(s.limit_gap_m, plant.gap) >= D * (1 - 0.015) - 0.05e-3 - 1e-12


def test_paper_law_keeps_the_papers_behaviour_with_no_net_and_no_abort():
    ctrl = ControllerConfig.paper_law(epsilon_pct=1.5, diameter_mm=40.0, timeout_ticks=50).build()
    plant = Plant()
    peak = plant.run(ctrl, 300, effort=lambda p: I_IDLE + 0 * p.effort())
    s = ctrl.state
    assert s.timed_out and not s.aborted and s.fault_code == FaultCode.NONE
    assert plant.gap < D * (1 - 0.05)  # the silent squeeze the paper's law has
    assert peak == 0.0  # never latched
