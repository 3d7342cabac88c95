"""A latch wider than the object is a push: the budget law pushes on while its bound allows.

The moving pad meets an object that does not rest against the fixed pad and pushes it across
the table (HookeanPlant's clearance and push force, sim/plant.py). The close must go on to a
grip when the push is light, stop and reopen when the push (or an obstacle) would use up
epsilon before the object can be squeezed, and never take the object's strain above epsilon
either way, under the paper's effort noise.
"""

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig, FaultCode, Phase
from lerobot_dsgrasp.control.admitted import AdmittedModel
from lerobot_dsgrasp.sim.faults import Fault
from lerobot_dsgrasp.sim.plant import HookeanPlant
from lerobot_dsgrasp.studies import certificate as cs

ALPHA, SIGMA = 0.025, 0.003


def close(cfg, *, k, d, clearance, push_force, seed, ticks=1500, faults=()):
    """(controller, peak true strain, plant, phases seen)."""
    rng = np.random.default_rng([seed, 11])
    v = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s
    plant = HookeanPlant(
        k=k,
        diameter_m=d,
        alpha=ALPHA,
        sigma=SIGMA,
        gap0_m=d + clearance + (14 + rng.random()) * v,
        seed=seed,
        clearance_m=clearance,
        push_force_n=push_force,
    )
    ctrl = cfg.build()
    peak, phases = 0.0, set()
    for t in range(ticks):
        gap, effort = plant.read()
        for f in faults:
            gap, effort = f.apply(t, gap, effort)
        plant.advance(ctrl.step(gap, effort))
        peak = max(peak, plant.true_strain)
        phases.add(ctrl.state.phase)
    return ctrl, peak, plant, phases


def cfg(eps_pct=1.4, d_mm=35.0, **kw):
    return ControllerConfig(epsilon_pct=eps_pct, diameter_mm=d_mm, **kw)


def test_a_light_push_goes_on_to_a_grip_below_epsilon():
    # 0.45 N: above the 0.4 N contact threshold (it latches wide), below what epsilon allows
    for seed in range(10):
        ctrl, peak, plant, phases = close(
            cfg(d_mm=45.0), k=2000.0, d=0.045, clearance=4e-3, push_force=0.45, seed=seed
        )
        s = ctrl.state
        assert Phase.PUSH in phases and s.push_tick is not None
        assert s.committed and s.fault_code == FaultCode.NONE and not s.aborted
        assert plant.clearance_m == 0.0  # it reached the fixed pad: gripped
        assert plant.force > 0.3 and peak <= s.epsilon
        # the latch is where the push's bound ran out, after the push began
        assert s.latch_tick > s.push_tick and s.x_c < 0.045 + 1e-3


def test_without_a_push_speed_the_wide_latch_aborts_as_before():
    ctrl, peak, plant, phases = close(
        cfg(v_push_mm_s=None), k=2000.0, d=0.035, clearance=4e-3, push_force=0.5, seed=0
    )
    s = ctrl.state
    assert s.fault_code == FaultCode.LATCH_GAP and s.aborted and Phase.PUSH not in phases
    assert plant.gap_m == pytest.approx(s.start_gap_m)


@pytest.mark.parametrize("push_force", [0.8, float("inf")])
def test_a_push_too_hard_for_epsilon_or_an_obstacle_reopens(push_force):
    # inf: the object never slides (an obstacle behind it): all the travel would squeeze it
    for seed in range(5):
        ctrl, peak, plant, _ = close(
            cfg(), k=2000.0, d=0.035, clearance=6e-3, push_force=push_force, seed=seed
        )
        s = ctrl.state
        assert s.aborted and s.fault_code == FaultCode.PUSH_FORCE
        assert "wider than the largest declared object" in s.fault_detail
        assert peak <= s.epsilon and plant.gap_m == pytest.approx(s.start_gap_m)
        assert plant.force == 0.0  # reopened: nothing pushed, nothing squeezed


def test_the_bound_holds_over_random_pushes_stiffnesses_sizes_and_noise_drift():
    """Pushes from nothing to an obstacle, k over [k_min, 5 k_min], D over the declared
    range, an effort offset drifting by up to 2 sigma: no close ends above epsilon."""
    rng = np.random.default_rng(2026)
    outcomes = {"gripped": 0, "aborted": 0}
    for seed in range(150):
        d = rng.uniform(0.035, 0.045)
        k = 2000.0 * rng.uniform(1.0, 5.0)
        push_force = float(rng.choice([0.05, 0.2, 0.35, 0.5, 0.7, 1.0, np.inf]))
        clearance = rng.uniform(1e-3, 8e-3)
        eps = rng.choice([1.4, 1.5, 2.0, 3.0])
        drift = Fault("drift", start=10, ticks=300, size=rng.uniform(-2, 2) * SIGMA)
        c = cfg(eps_pct=eps, d_mm=d * 1e3)
        ctrl, peak, plant, _ = close(
            c, k=k, d=d, clearance=clearance, push_force=push_force, seed=seed, faults=(drift,)
        )
        assert peak <= ctrl.state.epsilon, (seed, d, k, push_force, clearance, eps, peak)
        if ctrl.state.aborted:
            outcomes["aborted"] += 1
        elif plant.clearance_m == 0.0 and plant.force > 0.0:
            outcomes["gripped"] += 1
    # both branches are exercised: light pushes grip, hard ones and obstacles reopen
    assert outcomes["gripped"] >= 30 and outcomes["aborted"] >= 30, outcomes


def test_auto_diameter_pushes_with_the_smallest_declared_size():
    c = cfg(eps_pct=2.0, d_mm="auto", min_diameter_mm=35.0, max_diameter_mm=45.0)
    ctrl, peak, plant, phases = close(c, k=2000.0, d=0.040, clearance=8e-3, push_force=0.5, seed=3)
    s = ctrl.state
    assert Phase.PUSH in phases and s.committed and not s.aborted
    assert s.diameter_m == pytest.approx(0.035)  # the push's latch is no measure of D
    assert plant.clearance_m == 0.0 and peak <= s.epsilon


def test_v_push_is_checked_like_the_other_speeds_and_capped_at_v_close():
    with pytest.raises(ValueError, match=r"v_push_mm_s=0.0 is invalid: expected a number in \(0"):
        cfg(v_push_mm_s=0.0)
    with pytest.raises(ValueError, match="v_push_mm_s=500"):
        cfg(v_push_mm_s=500.0)
    guard = cfg(v_close_mm_s=0.5).build().guard
    assert guard.cfg.push_speed_m_s == pytest.approx(0.5e-3)
    with pytest.raises(ValueError, match=r"push_drift_sigmas=-1 is invalid: .*\[0, 10\] \(sigma"):
        cfg(push_drift_sigmas=-1)
    assert cfg(push_drift_sigmas=0.0).build().guard.cfg.push_drift_sigmas == 0.0


def test_dsgrasp_certify_push_study_counts_every_tick_and_finds_no_exceedance():
    base = ControllerConfig(diameter_mm="auto", epsilon_pct=3.0)
    runs = cs.push_runs(base, 200, hold_ticks=100)
    assert sum(r.push_force_n == float("inf") for r in runs) >= 5  # obstacles among them
    outcomes = cs.run_all(base, runs, workers=1)
    summary = cs.summarize(runs, outcomes)
    assert summary.exceed == 0 and summary.worst_excess < 0.0
    assert 0 < summary.aborted < summary.runs  # hard pushes reopen, light ones are held
    # the push's own strain counts: an obstacle run that reopened still records its peak; in
    # fixed-D mode every obstacle reopens (the jaw is 1-8 mm wider than D when it latches), in
    # auto mode one inside the declared range is gripped where it stands, below epsilon
    pairs = list(zip(runs, outcomes, strict=True))
    fixed = [o for r, o in pairs if r.push_force_n == float("inf") and not r.auto_diameter]
    assert fixed and all(o.aborted for o in fixed) and max(o.peak for o in fixed) > 0.0
    assert any(r.auto_diameter and not o.aborted for r, o in pairs)


def test_an_effort_that_fails_low_mid_push_reopens_instead_of_closing_blind():
    # the reading flips sign during the push: a push that went on reading no force would close
    # blind to the net (an object held off the pad by an obstacle reached 18.6 %); the push
    # ends instead, and the approach's mirror check stops the close
    kw = dict(k=2000.0, d=0.045, clearance=4e-3, push_force=0.45, seed=0)
    c = cfg(d_mm=45.0)
    start = close(c, **kw)[0].state.push_tick + 3  # ticks count from 0 in close()
    ctrl, peak, plant, phases = close(c, **kw, faults=(Fault("mirror", start=start, size=0.12),))
    s = ctrl.state
    assert Phase.PUSH in phases and s.aborted and s.fault_code == FaultCode.EFFORT_SIGN
    assert peak <= s.epsilon
    assert plant.gap_m == pytest.approx(s.start_gap_m)


def test_one_bad_sample_mid_push_is_dropped_from_its_bound():
    # a zero reading (-4.8 N of force) is the sample the push's level leaves out
    for seed in range(8):
        kw = dict(k=2000.0, d=0.035, clearance=6e-3, push_force=float("inf"), seed=seed)
        start = close(cfg(), **kw)[0].state.push_tick + 2
        ctrl, peak, _, phases = close(cfg(), **kw, faults=(Fault("zero", start=start, ticks=1),))
        s = ctrl.state
        assert s.fault_code in (FaultCode.PUSH_FORCE, FaultCode.NONE), s.fault_code
        assert peak <= s.epsilon


def one_window(c):
    """The controller of `c` with the push's bound over its shortest window only."""
    build = c.build

    def built():
        ctrl = build()
        ctrl.guard.cfg.z_push = None
        return ctrl

    c.build = built
    return c


def test_a_push_near_its_bound_stands_still_and_its_long_windows_let_it_on():
    # 0.55 N of a 1.26 N bound (eps 1.4 %, D 45 mm, k_min): the shortest window's allowance
    # (z sigma_tot of 3 samples, 0.35 N, and the 0.24 N of drift) with its travel uses up the
    # rest, so with it alone every push reopens; standing still lets the 32-tick window (0.22 N
    # of noise, no travel) decide, and the push goes on to a grip below epsilon
    # (the drift declared as the push's own allowance: the ideal model admits none)
    kw = dict(k=2000.0, d=0.045, clearance=6e-3, push_force=0.55, ticks=3000)

    def drifting():
        return cfg(d_mm=45.0, push_drift_sigmas=2.0)

    for seed in range(6):
        ctrl, peak, plant, _ = close(one_window(drifting()), seed=seed, **kw)
        assert ctrl.state.fault_code == FaultCode.PUSH_FORCE and peak <= ctrl.state.epsilon
        ctrl, peak, plant, phases = close(drifting(), seed=seed, **kw)
        s = ctrl.state
        assert Phase.PUSH in phases and s.committed and not s.aborted, s.fault_detail
        assert plant.clearance_m == 0.0 and plant.force > 0.5 and peak <= s.epsilon


def test_a_push_allows_for_the_admitted_drift_of_the_effort_level():
    # the effort reads 2 sigma low from the tick after the push began (a declared drift of
    # 2 sigma, as a step): pushes near their bound and obstacles stay below epsilon, with the
    # allowance declared as the push's own or in the admitted model (which the floor and the
    # latch's bound pay for too: epsilon from the floor that model gives)
    rng = np.random.default_rng(5)
    for seed in range(40):
        d = rng.uniform(0.035, 0.045)
        eps = float(rng.choice([1.4, 2.0]))
        force = float(rng.choice([np.inf, eps / 100 * 2000.0 * d * rng.uniform(0.5, 1.2)]))
        kw = dict(k=2000.0, d=d, clearance=rng.uniform(2e-3, 8e-3), push_force=force, seed=seed)
        own = cfg(eps_pct=eps, d_mm=d * 1e3, push_drift_sigmas=2.0)
        start = close(own, **kw)[0].state.push_tick
        if start is None:
            continue
        step = Fault("step", start=start + 1, size=-2.0 * SIGMA)
        ctrl, peak, _, _ = close(own, **kw, faults=(step,))
        assert peak <= ctrl.state.epsilon, (seed, d, eps, force, peak)
        drift = AdmittedModel(drift_sigmas=2.0)
        floor = cfg(eps_pct=3.0, d_mm=d * 1e3, admitted=drift).build().floor
        model = cfg(eps_pct=max(eps, 100 * floor), d_mm=d * 1e3, admitted=drift)
        ctrl, peak, _, _ = close(model, **kw, faults=(step,))
        assert peak <= ctrl.state.epsilon, (seed, d, eps, force, peak)


def test_the_push_allows_for_the_admitted_drift_and_no_more_by_default():
    # one window of 8 samples at rest reading 0.3 N: the admitted drift is in its bound
    plain = cfg(eps_pct=3.0).build().guard
    drift = cfg(eps_pct=3.0, admitted=AdmittedModel(drift_sigmas=2.0)).build().guard
    assert plain.cfg.level_allowance == 0.0 and plain.cfg.push_drift_sigmas == 0.0
    assert drift.cfg.level_allowance == pytest.approx(2 * SIGMA)
    window = [(0.04, 0.3)] * 8
    u = [g._window_ucb(window, 0.04, 0.035) for g in (plain, drift)]
    assert u[1] - u[0] == pytest.approx(2 * SIGMA / ALPHA / (2000.0 * 0.035))


def test_low_readings_spaced_wider_than_the_short_window_cannot_lower_the_long_ones():
    # a zero reading (-4.8 N of force) every 6 ticks of a push against an obstacle: the short
    # window never holds two of them (so its level never falls), a long one would hold
    # several; they are left out of it, and the obstacle is not squeezed past epsilon
    for seed in range(6):
        kw = dict(k=2000.0, d=0.035, clearance=6e-3, push_force=float("inf"), seed=seed)
        start = close(cfg(), **kw)[0].state.push_tick + 1
        zeros = tuple(Fault("zero", start=start + 6 * i, ticks=1) for i in range(200))
        ctrl, peak, _, phases = close(cfg(), **kw, faults=zeros)
        s = ctrl.state
        assert Phase.PUSH in phases and s.aborted, s.fault_code
        assert peak <= s.epsilon


def test_auto_mode_budgets_at_the_smallest_declared_size_when_the_object_is_held_off_the_pad():
    # a 35 mm object held 9 mm off the fixed pad: the latch at 44 mm is inside the declared
    # 35-45 mm range, so no push starts; a budget at D = 44 mm squeezed it to 3.19 % at
    # epsilon 3 % (before the budget took D_min in auto mode)
    c = cfg(eps_pct=3.0, d_mm="auto", min_diameter_mm=35.0, max_diameter_mm=45.0)
    for seed in range(5):
        ctrl, peak, _, phases = close(
            c, k=2000.0, d=0.035, clearance=9e-3, push_force=float("inf"), seed=seed
        )
        assert Phase.PUSH not in phases and ctrl.state.latched
        assert peak <= ctrl.state.epsilon


def test_a_push_that_loses_its_object_goes_back_to_the_approach_and_grips_it():
    """The pad loses contact mid-push (the object slides 1.5 mm ahead at once, toward the fixed
    pad): the push's level falls to nothing, the close approaches again, and the next latch
    finds the object and grips it below epsilon."""

    class Slides(HookeanPlant):
        slid = False

        def advance(self, v):
            super().advance(v)
            if not self.slid and self.clearance_m > 0.0 and self.force > 0.0 and self.gap_m < 0.047:
                self.clearance_m = max(0.0, self.clearance_m - 1.5e-3)
                self.slid = True

    for seed in range(5):
        ctrl = cfg(eps_pct=2.0, d_mm=45.0).build()
        plant = Slides(
            k=2000.0, diameter_m=0.045, alpha=ALPHA, sigma=SIGMA, gap0_m=0.0502,
            seed=seed, clearance_m=4e-3, push_force_n=0.6,
        )  # fmt: skip
        phases, peak = [], 0.0
        for _ in range(1500):
            gap, effort = plant.read()
            plant.advance(ctrl.step(gap, effort))
            peak = max(peak, plant.true_strain)
            phases.append(ctrl.state.phase)
        s = ctrl.state
        assert plant.slid and s.committed and not s.aborted and plant.clearance_m == 0.0
        assert Phase.APPROACH in phases[phases.index(Phase.PUSH) :]  # the push ended, approached
        assert peak <= s.epsilon and plant.force > 0.5


def test_spikes_spaced_wider_than_the_short_window_neither_end_the_push_nor_ratchet_it():
    # a +1 A spike every 5 ticks from the push's first tick on, against an obstacle: a level
    # that kept the spike would be a reference the next ticks read as a drop, and every drop
    # an approach unbounded by the push (a review's reproducer reached 4.7 % at eps 1.39 %);
    # the level leaves the spike out, and the push reopens where its bound runs out
    c = cfg()
    for seed in range(4):
        kw = dict(k=2000.0, d=0.035, clearance=5e-3, push_force=float("inf"), seed=seed)
        start = close(c, **kw)[0].state.push_tick - 1
        spikes = tuple(Fault("spike", start=start + 5 * j, size=1.0) for j in range(300))
        ctrl, peak, _, _ = close(c, **kw, faults=spikes)
        s = ctrl.state
        assert s.aborted and s.fault_code == FaultCode.PUSH_FORCE and peak <= s.epsilon


def test_a_still_jaw_reads_the_drive_offset_a_closing_baseline_holds_and_the_push_allows_it():
    # a drive whose reading is +0.42 N while its goal moved (the feetech preset's friction
    # offset), the baseline taken while closing: standing still the reading is 0.42 N low,
    # and the push (or the wide approach before its latch) that stands still near its bound
    # is told so (detector.free_closing_offset); the object is held by an obstacle, so the
    # close ends wide (PUSH_FORCE), below epsilon
    offset = 0.42 * ALPHA

    def run(c, seed):
        v = c.v_close_mm_s * 1e-3 * c.control_period_s
        plant = HookeanPlant(
            k=2000.0, diameter_m=0.035, alpha=ALPHA, sigma=SIGMA, gap0_m=0.035 + 5e-3 + 14.5 * v,
            seed=seed, clearance_m=5e-3, push_force_n=float("inf"),
        )  # fmt: skip
        ctrl, moved, peak = c.build(), 2, 0.0
        for _ in range(3000):
            gap, effort = plant.read()
            cmd = ctrl.step(gap, effort + (offset if moved < 2 else 0.0))
            moved = 0 if cmd > 0.0 else moved + 1
            plant.advance(cmd)
            peak = max(peak, plant.true_strain)
        return ctrl, peak

    told = cfg(detector=DetectorConfig(free_closing_offset=offset))
    assert told.build().guard.cfg.rest_shift == pytest.approx(offset)
    for seed in range(8):
        ctrl, peak = run(told, seed)
        s = ctrl.state
        assert s.fault_code == FaultCode.PUSH_FORCE and peak <= s.epsilon, (seed, peak)


def test_after_a_push_whose_level_fell_away_the_approach_stays_slow_until_it_reads_nothing():
    # dsgrasp-certify's push run that a review found above epsilon: a push just above the
    # threshold (0.49 N, eps at the floor, D 35 mm) and the effort 2 sigma low from its start;
    # the level falls under the threshold and the push ends while the pad still pushes. An
    # approach back at v_close met the fixed pad fast and the latch the offset delayed came at
    # 1.50 %; it stays at the slow window's speed while the level reads any force
    base = ControllerConfig(diameter_mm="auto", epsilon_pct=3.0)
    floor = ControllerConfig(diameter_mm=35.0, allow_below_floor=True).build().floor
    run = cs.Run(
        k=2000.0, diameter_m=0.035, epsilon=floor, seed=1000136, hold_ticks=500,
        clearance_m=0.003374364249461215, push_force_n=0.4874441201442473, push_step_sigmas=-2.0,
    )  # fmt: skip
    out = cs.simulate(base, run)
    assert not out.aborted and out.close_ticks > 0 and out.peak <= run.epsilon, out


def test_a_close_whose_pushes_keep_losing_their_level_reopens():
    # a level that falls away after every wide latch (the reading fails to the baseline two
    # ticks into each push): after ten such pushes the next wide latch aborts (LATCH_GAP)
    c = cfg(d_mm=45.0)

    class Fails:
        def __init__(self, ctrl, plant):
            self.ctrl, self.plant, self.since = ctrl, plant, None

        def apply(self, t, gap, effort):
            if self.ctrl.state.phase == Phase.PUSH:
                self.since = t if self.since is None else self.since
                if t - self.since >= 2:  # the idle level and its noise: no force
                    return gap, effort - ALPHA * self.plant.force
            else:
                self.since = None
            return gap, effort

    ctrl = c.build()
    rng = np.random.default_rng([0, 11])
    v = c.v_close_mm_s * 1e-3 * c.control_period_s
    plant = HookeanPlant(
        k=2000.0, diameter_m=0.045, alpha=ALPHA, sigma=SIGMA, i_idle=0.12,
        gap0_m=0.045 + 6e-3 + (14 + rng.random()) * v, seed=0, clearance_m=6e-3,
        push_force_n=float("inf"),
    )  # fmt: skip
    fault, peak = Fails(ctrl, plant), 0.0
    for t in range(3000):
        gap, effort = fault.apply(t, *plant.read())
        plant.advance(ctrl.step(gap, effort))
        peak = max(peak, plant.true_strain)
    s = ctrl.state
    assert s.aborted and s.fault_code == FaultCode.LATCH_GAP and peak <= s.epsilon


@pytest.mark.xfail(
    strict=True,
    reason="known edge (docs/method.md section 4): a drift before a latch that no push reached",
)
def test_known_edge_a_drift_during_a_push_that_never_latches_wide():
    # a fuzzer's case: table friction just above the 0.4 N threshold, so the reading flickers
    # and never latches wide (no push phase); a 2 sigma downward ramp meanwhile; the object
    # is pushed to the fixed pad and the latch there, which the drift delays and whose floor
    # assumes an object met at rest, comes late (up to +0.14 % over eps; the same on the code
    # before the push's windows). A drift after the latch, or with the object at rest, is
    # covered; this one is not
    c = ControllerConfig(epsilon_pct=1.3929583553621776, diameter_mm=35.0)
    over = 0
    for seed in range(40):
        plant = HookeanPlant(
            k=2087.36, diameter_m=0.035, alpha=ALPHA, sigma=SIGMA, gap0_m=0.035 + 8.8e-3,
            seed=seed, clearance_m=8.5e-3, push_force_n=0.419,
        )  # fmt: skip
        ctrl, peak = c.build(), 0.0
        drift = Fault("drift", start=56, ticks=116, size=-2.0 * SIGMA)
        for t in range(2000):
            gap, effort = drift.apply(t, *plant.read())
            plant.advance(ctrl.step(gap, effort))
            peak = max(peak, plant.true_strain)
        over += peak > ctrl.state.epsilon
    assert over == 0, f"{over} of 40 closes above epsilon"


def test_the_trial_builds_its_controller_with_or_without_the_push_through():
    from lerobot_dsgrasp.sim.trial_config import TrialConfig, build_controller

    for push_through in (True, False, True):  # the built configs are cached per setting
        ctrl = build_controller(TrialConfig(push_through=push_through), 40.0)
        assert (ctrl.guard.cfg.push_speed_m_s is not None) is push_through


def test_a_push_too_light_to_latch_moves_at_up_to_the_push_speed_while_the_jaw_is_wide():
    # 0.25 N of table friction: under the 0.4 N threshold, the reading flickers across it and
    # keeps the slow window (0.2 mm/s) open, where 6 mm took 30 s; while the goal is wider than
    # the object by a persistence run's travel the approach moves as a push would (up to
    # v_push), and it is back at the slow speed before the object can meet the fixed pad
    c = cfg(d_mm=40.0)
    v_slow = c.v_persist_mm_s * 1e-3
    v_push = c.v_push_mm_s * 1e-3
    near = []  # slow-window commands with the goal within 0.1 mm of the object, every seed
    for seed in range(6):
        rng = np.random.default_rng([seed, 11])
        v = c.v_close_mm_s * 1e-3 * c.control_period_s
        plant = HookeanPlant(
            k=2000.0, diameter_m=0.040, alpha=ALPHA, sigma=SIGMA, seed=seed, clearance_m=6e-3,
            gap0_m=0.040 + 6e-3 + (14 + rng.random()) * v, push_force_n=0.25,
        )  # fmt: skip
        ctrl, peak, wide = c.build(), 0.0, []
        for _ in range(1500):
            s = ctrl.state
            goal = s.goal_gap_m
            cmd = ctrl.step(*plant.read())
            if not s.latched and s.phase in (Phase.APPROACH, Phase.CONFIRMING):
                if ctrl.detector.crossed and goal > 0.040 + 0.5e-3:
                    wide.append(cmd)
                elif ctrl.detector.crossed and goal < 0.040 + 0.1e-3:
                    near.append(cmd)
            plant.advance(cmd)
            peak = max(peak, plant.true_strain)
        s = ctrl.state
        assert s.committed and not s.aborted and plant.clearance_m == 0.0, seed
        assert peak <= s.epsilon
        # 6 mm at the slow window's speed is 1500 ticks; at up to v_push it is far fewer
        assert s.commit_tick < 900, s.commit_tick
        assert max(wide) > 2 * v_slow and max(wide) <= v_push + 1e-12
    assert near and max(near) <= v_slow + 1e-12  # the last of it at the slow speed


@pytest.mark.parametrize("every", [2, 3])
def test_readings_that_keep_breaking_the_persistence_run_cannot_squeeze_a_held_off_object(every):
    # an object held off the fixed pad by an obstacle, and every 2nd or 3rd reading 17 sigma
    # low: no persistence run of 3 completes, so no latch (and no push) ever bounds the close;
    # at the slow window's speed it squeezed to 3.3-3.5 % at eps 1.4 %. The wide approach's
    # bound (those readings left out) stands it still and ends it (PUSH_FORCE) below epsilon
    c = cfg()
    for seed in range(4):
        v = c.v_close_mm_s * 1e-3 * c.control_period_s
        plant = HookeanPlant(
            k=2000.0, diameter_m=0.035, alpha=ALPHA, sigma=SIGMA, seed=seed, clearance_m=6e-3,
            gap0_m=0.035 + 6e-3 + 14.5 * v, push_force_n=float("inf"),
        )  # fmt: skip
        ctrl, peak = c.build(), 0.0
        for t in range(3000):
            gap, effort = plant.read()
            if t >= 10 and (t - 10) % every == 0:  # from the first armed tick on
                effort -= 0.05
            plant.advance(ctrl.step(gap, effort))
            peak = max(peak, plant.true_strain)
        s = ctrl.state
        assert s.push_tick is None and s.fault_code == FaultCode.PUSH_FORCE, (seed, s.fault_code)
        assert s.aborted and peak <= s.epsilon, (seed, peak)


def test_a_still_jaw_in_the_air_reads_no_mirrored_squeeze_from_the_drive_offset():
    # a review's reproducer: a drive that reads 3.5 sigma high while its goal moves, the
    # baseline taken while closing (so standing still it reads 3.5 sigma low); the wide
    # approach stands still in the air near its bound, and the raw reading's -3.5 sigma plus
    # noise passed -3.3 sigma (the threshold) three ticks in a row: EFFORT_SIGN in 15 of 200
    # closes. The still reading is raised by the offset before the mirror check sees it
    offset = 3.5 * SIGMA
    c = ControllerConfig(
        epsilon_pct=1.45, diameter_mm=35.0, detector=DetectorConfig(free_closing_offset=offset)
    )
    for seed in range(60):
        plant = HookeanPlant(
            k=2000.0, diameter_m=0.035, alpha=ALPHA, sigma=SIGMA, gap0_m=0.035 + 8e-3,
            seed=seed, clearance_m=0.0, push_force_n=float("inf"),
        )  # fmt: skip
        ctrl, still, peak = c.build(), 0, 0.0
        for _ in range(4000):
            still = 0 if ctrl.state.command != 0.0 else still + 1
            gap, effort = plant.read()
            plant.advance(ctrl.step(gap, effort + (offset if still < 2 else 0.0)))
            peak = max(peak, plant.true_strain)
        s = ctrl.state
        assert s.fault_code != FaultCode.EFFORT_SIGN, seed
        assert s.committed and peak <= s.epsilon, (seed, s.fault_code, peak)
