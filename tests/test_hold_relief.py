"""Hold relief (control/relief.py): a sustained estimate above epsilon during the hold opens the
jaw by what the excess implies, never wider than the cap, closes back once the load eases,
never past the hold's own goal; on by default on both robots and the processor step."""

import math

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig, Phase
from lerobot_dsgrasp.control.relief import HoldRelief, ReliefConfig
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import DAMAGE_TICKS, longest_run_above
from lerobot_dsgrasp.sim.plant import HookeanPlant

D, K_MIN, EPS = 0.040, 2000.0, 0.015


def _relief(**kw) -> HoldRelief:
    cfg = dict(
        window_ticks=3, z=3.9, noise_sigma=0.003, baseline_se=0.0012, alpha=0.025,
        slope_error=0.0, max_open_strain=0.06,
    )  # fmt: skip
    return HoldRelief(ReliefConfig(**{**cfg, **kw}))


def _feed(relief, values, goal, cap=1.0, **kw):
    out = []
    for r in values:
        goal = relief.step(r, epsilon=EPS, k=K_MIN, diameter_m=D, goal_gap=goal, cap_gap=cap, **kw)
        out.append(goal)
    return out


def test_no_act_within_the_noise_margin_and_an_act_by_the_excess_above_it():
    relief = _relief()
    m1, m2, m3 = (relief.margin(K_MIN, D, m) for m in (1, 2, 3))
    # z sqrt(sigma^2 / m + se^2) / (alpha k_min D): about 0.6 % for one estimate, 0.4 % for 3
    assert 0.002 < m3 < m2 < m1 < 0.008 and relief.margin(K_MIN, D) == m3
    goal = 0.039
    assert _feed(relief, [EPS + 0.9 * m3] * 20, goal) == [goal] * 20 and relief.events == 0
    relief.reset()
    r = EPS + 0.5 * (m2 + m3)  # clears the margin of three estimates, not of one or two
    goals = _feed(relief, [r] * 3, goal)
    # opened by D (mean + 2 z sigma_3 - epsilon) on the third sample, once
    assert goals[:2] == [goal, goal] and goals[2] == pytest.approx(goal + D * (r + 2 * m3 - EPS))
    assert relief.events == 1 and relief.hold_goal == goal


def test_one_estimate_far_above_epsilon_acts_at_once_when_short_runs_are_tested():
    # relief_min_window_ticks = 1 tests every run of the last m = 1..N estimates: a load that
    # one estimate already shows with confidence opens the jaw on that tick, by that
    # estimate's own bound; the default tests the mean of N alone and waits for it
    short, default = _relief(min_window_ticks=1), _relief()
    m1 = short.margin(K_MIN, D, 1)
    r = EPS + 1.2 * m1
    goals = _feed(short, [r], 0.039)
    assert goals[0] == pytest.approx(0.039 + D * (r + 2 * m1 - EPS)) and short.events == 1
    assert _feed(default, [r, r], 0.039) == [0.039, 0.039] and default.events == 0
    assert (short.cfg.n_tests, default.cfg.n_tests) == (3, 1)
    with pytest.raises(ValueError, match="relief_min_window_ticks=4 is invalid"):
        ControllerConfig(relief_min_window_ticks=4)


def test_the_margin_takes_the_admitted_models_sigma_bound_and_ar1():
    from lerobot_dsgrasp.control.admitted import AdmittedModel, ar1_mean_factor
    from lerobot_dsgrasp.control.gaussian import normal_isf
    from lerobot_dsgrasp.control.second_look import online_risk_share

    ideal = ControllerConfig(epsilon_pct=3.0)
    servo = ControllerConfig(epsilon_pct=3.0, admitted=AdmittedModel.servo())
    short = ControllerConfig(epsilon_pct=3.0, relief_min_window_ticks=1)
    a = servo.admitted
    for cfg in (ideal, servo, short):
        r = cfg.build().relief
        n, se = r.cfg.window_ticks, r.cfg.baseline_se
        # z: the online share, split over the window lengths the relief tests (1 or N)
        tests = 1 if cfg.relief_min_window_ticks is None else n
        assert r.cfg.z == pytest.approx(normal_isf(online_risk_share(cfg) / tests))
        sigma = cfg.detector.noise_sigma * cfg.admitted.sigma_factor()
        for m in (1, n):
            var = sigma**2 * ar1_mean_factor(m, cfg.admitted.ar1_rho) / m + se**2
            want = r.cfg.z * math.sqrt(var) / (cfg.alpha * K_MIN * D)
            assert r.margin(K_MIN, D, m) == pytest.approx(want)
    # rho 0.5 and sigma at its 0.999 bound widen the margin of a mean of 3 by more than
    # the sigma bound alone
    wide, plain = servo.build().relief, ideal.build().relief
    assert a.sigma_factor() > 1.2 and a.mean_variance_factor(3) > 1.5
    assert wide.margin(K_MIN, D) > a.sigma_factor() * plain.margin(K_MIN, D)


def test_the_opening_is_capped_and_the_close_back_stops_at_the_hold_goal():
    relief = _relief()
    goal, cap = 0.039, 0.0392
    goals = _feed(relief, [0.20] * 12, goal, cap)  # a huge reading: every act hits the cap
    assert max(goals) == cap and min(goals) >= goal
    # the load eases: the jaw closes back by the room below epsilon, never past the hold goal
    back = _feed(relief, [0.0] * 30, goals[-1], cap)
    assert back[-1] == goal and min(back) == goal and relief.hold_goal is None


def test_a_slope_error_opens_more_and_closes_back_less():
    plain, sloped = _relief(), _relief(slope_error=0.1)
    a = _feed(plain, [0.03] * 3, 0.039)[-1] - 0.039
    b = _feed(sloped, [0.03] * 3, 0.039)[-1] - 0.039
    assert b == pytest.approx(a / 0.9)


def _settled_hold(cfg: ControllerConfig, k: float, seed: int, *, max_ticks: int, settle: int):
    """A close on the Hookean plant at stiffness k, run until `settle` ticks after the commit:
    (controller, plant), the controller holding."""
    ctrl = cfg.build()
    plant = HookeanPlant(k, D, cfg.alpha, sigma=cfg.detector.noise_sigma, seed=seed)
    s = ctrl.state
    for _ in range(max_ticks):
        plant.advance(ctrl.step(*plant.read()))
        if s.committed and s.tick >= s.commit_tick + settle:
            break
    assert s.phase == Phase.HOLD
    return ctrl, plant


def _hold(cfg: ControllerConfig, load_m: float, *, spikes=(), nans=(), seed=0):
    """A close on the Hookean plant at k = k_min, a hold, an outside load of load_m extra
    compression for 100 ticks (the object pressed wider by the arm), then none for 150.
    (true strains, goals after the commit, limit, goal before the load)."""
    ctrl, plant = _settled_hold(cfg, K_MIN, seed, max_ticks=800, settle=40)
    s = ctrl.state
    before = s.goal_gap_m
    true, goals = [], []
    for t in range(250):
        plant.clearance_m = load_m if t < 100 else 0.0  # push_force_n inf: it never slides
        gap, effort = plant.read()
        if t in spikes:
            effort += 50 * cfg.detector.noise_sigma
        if t in nans:
            effort = math.nan
        plant.advance(ctrl.step(gap, effort))
        true.append(plant.true_strain)
        goals.append(s.goal_gap_m)
    return np.array(true), np.array(goals), ctrl.guard.limit(), before, s


@pytest.mark.parametrize(("seed", "shortest"), [(0, None), (1, None), (2, None), (0, 1)])
def test_an_outside_load_is_relieved_and_the_jaw_closes_back_when_it_goes(seed, shortest):
    on = ControllerConfig(
        diameter_mm=40.0, epsilon_pct=1.5, k_min_n_per_m=K_MIN, relief_min_window_ticks=shortest
    )
    true, goals, limit, before, s = _hold(on, 0.6e-3, seed=seed)
    assert longest_run_above(true[:100], EPS) < DAMAGE_TICKS and s.relief_events >= 1
    assert goals.min() >= limit - 1e-12  # never past the budget's limit
    assert goals[100:].max() > before  # it had opened ...
    assert goals[-1] == pytest.approx(before, abs=1e-5)  # ... and is back at the hold's goal
    assert true[-20:].max() <= EPS
    off = ControllerConfig(diameter_mm=40.0, epsilon_pct=1.5, hold_relief=False)
    true_off, goals_off, *_ = _hold(off, 0.6e-3, seed=seed)
    assert longest_run_above(true_off[:100], EPS) >= 90 and np.ptp(goals_off) < 1e-9


@pytest.mark.parametrize("shortest", [None, 1])
def test_bad_samples_never_close_the_jaw_further(shortest):
    cfg = ControllerConfig(diameter_mm=40.0, epsilon_pct=1.5, relief_min_window_ticks=shortest)
    spikes, nans = set(range(120, 250, 7)), set(range(123, 250, 11))
    true, goals, limit, before, s = _hold(cfg, 0.0, spikes=spikes, nans=nans)
    # spikes may open the jaw (the safe way), NaNs hold it: the goal is never below the hold's
    assert goals.min() >= before - 1e-12 and goals.min() >= limit - 1e-12
    assert true.max() <= EPS


def test_relief_is_on_by_default_on_both_robots_and_the_processor_step():
    from lerobot_dsgrasp.processor import DsgraspGripperStep
    from lerobot_dsgrasp.robots import SO101DsgraspConfig, SO101DsgraspSimConfig

    assert ControllerConfig().hold_relief is True
    sim = SO101DsgraspSimConfig(id="r", telemetry_sidecar=False)
    real = SO101DsgraspConfig(port="/dev/null", id="r")
    for control in (sim.control, real.control):
        assert control.hold_relief and control.build().relief is not None
    step = DsgraspGripperStep(control=ControllerConfig(epsilon_pct=1.5))
    assert step.gate.ctrl.relief is not None
    assert ControllerConfig(hold_relief=False).build().relief is None
    assert ControllerConfig.paper_law().build().relief is None  # the paper's law has no budget
    assert {tm.RELIEF_MM, tm.RELIEF_EVENTS} <= set(tm.CONTROLLER_KEYS)
    with pytest.raises(ValueError, match="relief_max_open_pct=30"):
        ControllerConfig(relief_max_open_pct=30.0)


# -- the simulated arm pressing the held cube (studies/arm_load.py) ----------------------------
@pytest.mark.parametrize(
    ("name", "diameter"),
    [
        ("press elbow_flex +6", 40.0),  # the reproduction
        ("press elbow_flex +12", 35.0),
        ("pitch wrist_flex +8", 35.0),
        ("roll wrist_roll +15", 45.0),
    ],
)
def test_held_out_arm_motions_keep_the_true_strain_off_epsilon_with_relief(name, diameter):
    """Motions the relief was not tuned on, at k = 2 k_min: with relief alone (the arm's hold
    off) the true strain never stays above epsilon for the damage rule's 5 ticks, and with the
    arm's hold too (which acts first); the fixed-force baseline still breaks."""
    from lerobot_dsgrasp.studies.arm_load import MOTIONS, run_case

    motion = next(m for m in MOTIONS if m.name == name)
    on = run_case(motion, diameter_mm=diameter, arm_hold=False)
    assert on.relief_events >= 1 and not on.damaged, on
    both = run_case(motion, diameter_mm=diameter)
    assert both.arm_holds >= 1 and not both.damaged, both
    fixed = run_case(motion, controller="fixed_high", relief=False, diameter_mm=diameter)
    assert fixed.damaged and fixed.relief_events == 0


def test_a_pitch_at_k_min_is_held_below_the_damage_rule_with_relief():
    """At k = k_min the wrist's pitch keeps the true strain above epsilon for 67 ticks without
    relief; with relief testing runs of 1..3 estimates, under the damage rule's 5, and the
    pads still hold the cube after."""
    from lerobot_dsgrasp.studies.arm_load import MOTIONS, run_case

    pitch = next(m for m in MOTIONS if m.name == "pitch wrist_flex +8")
    on = run_case(
        pitch, diameter_mm=40.0, k_n_per_m=K_MIN, relief_min_window_ticks=1, arm_hold=False
    )
    assert on.relief_events >= 1 and not on.damaged and on.held_after, on
    off = run_case(pitch, relief=False, diameter_mm=40.0, k_n_per_m=K_MIN)
    assert off.longest_above >= 60 and off.held_after, off
    # relief alone (the mean of 3) acts a tick later: the run is the friction floor's ...
    alone = run_case(pitch, diameter_mm=40.0, k_n_per_m=K_MIN, arm_hold=False)
    assert alone.relief_events >= 1 and alone.jaw_run < DAMAGE_TICKS <= alone.floor_run
    # ... which the arm's hold takes off (gripper/arm_hold.py: the arm goes back)
    default = run_case(pitch, diameter_mm=40.0, k_n_per_m=K_MIN)
    assert default.arm_holds >= 1 and not default.damaged and default.held_after, default


def test_the_friction_floor_tells_a_press_the_jaw_cannot_lower_from_a_roll_it_can():
    """Without relief at k_min: the pitch's squeeze is the pads' friction floor (their
    tangential load over mu, which MuJoCo's elliptic cone makes the normal force), above
    epsilon for as long as the true strain; the roll's is the jaw's own compression."""
    from lerobot_dsgrasp.studies.arm_load import MOTIONS, run_case

    by_name = {m.name: m for m in MOTIONS}
    pitch = run_case(by_name["pitch wrist_flex +8"], relief=False, k_n_per_m=K_MIN)
    assert pitch.floor_run >= pitch.longest_above - 2 >= 60 and pitch.jaw_run <= 1, pitch
    roll = run_case(by_name["roll wrist_roll +15"], relief=False, k_n_per_m=K_MIN)
    assert roll.longest_above >= 60 and roll.jaw_run >= 20 and roll.floor_run < 40, roll


@pytest.mark.slow
@pytest.mark.parametrize("diameter", [35.0, 40.0, 45.0])
def test_k_min_pitches_and_presses_relief_on_every_size(diameter):
    """At k_min and every size: relief (alone: the arm's hold off, tests/test_arm_hold.py has
    it) leaves no 5 ticks in a row above epsilon that an opening of the jaw could lower (a
    damaged pitch's run is the friction floor's), and testing runs of 1..3 estimates holds
    the pitch under the damage rule."""
    from lerobot_dsgrasp.studies.arm_load import MOTIONS, run_case

    for motion in MOTIONS:
        if motion.name.split()[0] not in ("press", "pitch"):
            continue
        on = run_case(motion, diameter_mm=diameter, k_n_per_m=K_MIN, arm_hold=False)
        assert on.relief_events >= 1 and on.jaw_run < DAMAGE_TICKS, on
        if on.damaged and motion.name.startswith("pitch"):
            assert on.floor_run >= on.longest_above - 1, on
        if motion.name.startswith("pitch"):
            short = run_case(
                motion,
                diameter_mm=diameter,
                k_n_per_m=K_MIN,
                relief_min_window_ticks=1,
                arm_hold=False,
            )
            assert not short.damaged and short.held_after, short


def test_the_reproduction_reads_the_press_and_relief_takes_its_peak_down():
    from lerobot_dsgrasp.studies.arm_load import REPRODUCTION, run_case

    off = run_case(REPRODUCTION, relief=False)
    on = run_case(REPRODUCTION, arm_hold=False)
    # the numbers: a true strain of 4.73 % at epsilon 1.5 % while r_hat reads 19 %
    assert off.peak_true_pct == pytest.approx(4.73, abs=0.01)
    assert off.peak_r_hat_pct == pytest.approx(19.3, abs=0.1) and off.relief_events == 0
    assert on.relief_events >= 1 and on.peak_true_pct < off.peak_true_pct


def test_a_second_look_leaves_reliefs_cap_at_the_latch_anchor():
    # The look re-grants the budget at the jaw where it looks; relief's cap is x_L + 6 % D of
    # the latch all the same (a look during or after an opening must not widen it).
    cfg = ControllerConfig(
        diameter_mm=40.0, epsilon_pct=1.5, k_min_n_per_m=K_MIN, second_look_ticks=20
    )
    ctrl = cfg.build()
    plant = HookeanPlant(K_MIN, D, cfg.alpha, sigma=cfg.detector.noise_sigma, seed=3)
    s, x_latch = ctrl.state, None
    for _ in range(800):
        plant.advance(ctrl.step(*plant.read()))
        if s.latched and x_latch is None:
            x_latch = ctrl.guard.budget.anchor[0]
        if s.committed:  # the press comes before the look has its 20 readings
            break
    assert s.phase == Phase.HOLD and x_latch is not None
    goals = []
    for t in range(200):
        plant.clearance_m = 3e-3 if t < 150 else 0.0  # a press far past what relief may open
        plant.advance(ctrl.step(*plant.read()))
        goals.append(s.goal_gap_m)
    assert s.relief_events >= 1
    assert max(goals) <= x_latch + cfg.relief_max_open_pct / 100 * D + 1e-12


# -- a stiff object: relief's stiffness bound at the commit (control/close_stiffness.py) -------
def test_the_jaws_stiffness_bound_is_asked_once_and_read_for_the_trigger_and_the_opening():
    """A window that clears epsilon at k_min asks the jaw's fit (once per grasp); a stiffer
    bound then reads the same estimates k_min / k_lo times lower: no act on a stiff object's
    over-read, an act by the excess at k_lo on a load that is one even at k_lo."""
    from lerobot_dsgrasp.control.relief import stiffness_lower_bound

    asked = []

    def fit():
        asked.append(1)
        return 7000.0

    relief = _relief()
    m3 = relief.margin(K_MIN, D)
    r = 0.042  # 2.8 epsilon at k_min: 0.8 epsilon at 7000 N/m
    assert _feed(relief, [r] * 30, 0.039, k_close=fit, k_max=10000.0) == [0.039] * 30
    assert relief.events == 0 and relief.k_lo == 7000.0 and len(asked) == 1
    goals = _feed(relief, [2.5 * r], 0.039, k_close=fit, k_max=10000.0)  # a load on top
    scale = K_MIN / 7000.0  # opened by D (mean k_min / k_lo + 2 z sigma at k_lo - eps)
    mean = (2 * r + 2.5 * r) / 3
    assert goals[0] == pytest.approx(0.039 + D * (scale * (mean + 2 * m3) - EPS))
    assert relief.events == 1 and len(asked) == 1
    # no bound from the fit: the same over-read opens the jaw, as relief always did
    plain = _relief()
    assert _feed(plain, [r] * 3, 0.039, k_close=lambda: None)[-1] > 0.039
    assert plain.k_lo == K_MIN
    # never below k, never above k_max
    assert stiffness_lower_bound(None, K_MIN, 10000.0) == K_MIN
    assert stiffness_lower_bound(1500.0, K_MIN, 10000.0) == K_MIN
    assert stiffness_lower_bound(20000.0, K_MIN, 10000.0) == 10000.0


def _stiff_hold(k: float, *, seed: int = 0, load: float = 0.0, ticks: int = 80):
    """A close on the Hookean plant at stiffness k (epsilon 3 %), then `load` times the
    commit's force added to the readings while the compression stays: the pads' friction
    floor under a lift (MuJoCo's stuck contact raises the normal force, docs/method.md 6).
    (controller, compressions over the load)."""
    cfg = ControllerConfig(diameter_mm=40.0, epsilon_pct=3.0, k_min_n_per_m=K_MIN)
    ctrl, plant = _settled_hold(cfg, k, seed, max_ticks=1500, settle=10)
    extra = cfg.alpha * load * plant.force
    compression = []
    for _ in range(ticks):
        gap, effort = plant.read()
        plant.advance(ctrl.step(gap, effort + extra))
        compression.append(plant.compression_m)
    return ctrl, np.array(compression)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_close_reads_a_lower_bound_of_the_stiffness(seed):
    """The close's force against its travel: below the object's stiffness on every plant, near
    it for a stiff one, and k_min for a k_min one (relief then acts as it always did)."""
    # over seeds 0-19: 4103-9251 N/m at k = 10000, 2687-3785 at 4000, 1436-1798 at k_min
    for k, at_least in ((10000.0, 1.5 * K_MIN), (4000.0, 1.2 * K_MIN), (K_MIN, 0.0)):
        ctrl, _ = _stiff_hold(k, seed=seed, ticks=1)
        k_close = ctrl.close_stiffness() or 0.0
        assert at_least <= k_close <= k, (k, k_close)


def test_a_stiff_object_under_a_lift_like_load_is_not_let_go(monkeypatch):
    """k = 10000 N/m, its commit force doubled at a still jaw (a lift's friction floor): read
    at k_min that is far above epsilon, so relief asks the jaw's fit, reads the true strain
    below epsilon and holds on; without the fit it opens past the object's whole compression
    and lets it go."""
    ctrl, compression = _stiff_hold(10000.0, load=1.0)
    assert ctrl.relief.k_lo > 7000.0 and ctrl.state.relief_events == 0
    assert compression.min() > 0.9 * compression[0] > 0.0
    from lerobot_dsgrasp.control.strain import StrainController

    monkeypatch.setattr(StrainController, "close_stiffness", lambda self: None)
    ctrl, compression = _stiff_hold(10000.0, load=1.0)
    assert ctrl.relief.k_lo == K_MIN and ctrl.state.relief_events >= 1
    assert compression.min() == 0.0  # the moving pad left the object


def test_a_realistic_stiff_cube_pushed_onto_the_pad_is_lifted(monkeypatch):
    """The realistic preset's k = 10000 N/m cube at epsilon 3 % (seed 2): pushed across the
    table, it commits at r_hat 4.2 % (true 0.8 %). With the close's stiffness bound it is held
    through the lift and the shake; read at k_min, relief opens on it until it is let go
    (10 acts and a slip in the lift when relief closed back in one tick; since it closes back
    at v_close, not gripped at the lift)."""
    import dataclasses

    from lerobot_dsgrasp.control.strain import StrainController
    from lerobot_dsgrasp.sim.trial import run_trial
    from lerobot_dsgrasp.studies.config import repo_preset_trial

    cfg = dataclasses.replace(
        repo_preset_trial("realistic"), k_n_per_m=10000.0, epsilon_pct=3.0, seed=2
    )
    held = run_trial(cfg)
    assert held.outcome == "held" and not held.damage, held.outcome
    monkeypatch.setattr(StrainController, "close_stiffness", lambda self: None)
    assert run_trial(cfg).outcome in ("slipped_lift", "not_gripped")


def test_a_k_min_press_is_still_relieved_at_k_min():
    """The same doubled force on a k_min object: the jaw's fit reads below k_min, relief reads
    the hold at k_min and opens, as it did before the stiffness bound."""
    ctrl, compression = _stiff_hold(K_MIN, load=1.0)
    assert ctrl.relief.k_lo == K_MIN and ctrl.state.relief_events >= 1
    assert compression.min() < compression[0]  # the jaw gave way
