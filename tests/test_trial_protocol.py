"""dsgrasp-trial: the paper's hardware protocol (4.2), end to end on the simulated robot."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.hardware.protocol import (
    ConsoleOperator,
    LiftWaypoint,
    Method,
    ProtocolConfig,
    TrialAborted,
    damage_score_from_strain,
    parse_score,
)
from lerobot_dsgrasp.hardware.records import TrialRecord, read_records, table3
from lerobot_dsgrasp.hardware.session import cell_robot_config, run_session
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig

# 60 mm up from the simulation's grasp pose, as configs/trial/sim.yaml
SIM_LIFT = [LiftWaypoint(75, {"shoulder_lift": -4.3, "elbow_flex": -23.2, "wrist_flex": 27.5})]
OBJECTS = {"soft": {"object_k_n_per_m": 2000.0}, "stiff": {"object_k_n_per_m": 10000.0}}


def feetech_base() -> SO101DsgraspSimConfig:
    """The simulated arm speaking Feetech load units, baseline at rest (configs/trial/sim.yaml)."""
    control = dataclasses.replace(
        SO101DsgraspSimConfig().control,
        epsilon_pct=2.0,
        alpha=25.0 / 0.75,
        f_th_effort=25.0,
        detector=dataclasses.replace(
            ControllerConfig().detector,
            threshold=28.0,  # the drive's +14 free-closing offset + 3.3 sigma (sim.yaml)
            free_closing_offset=14.0,
            noise_sigma=4.0,
            effort_quantum=1.0,
        ),
        close_during_warmup=False,
    )
    return SO101DsgraspSimConfig(
        id="trial", effort_preset="feetech", object_diameter_mm=40.0, control=control
    )


def protocol(**kw) -> ProtocolConfig:
    defaults = dict(
        methods=["strain@2.0", "fixed_high"],
        objects=["soft", "stiff"],
        seeds=[0, 1],
        lift=SIM_LIFT,
        pace=False,
        open_ticks=5,
        return_ticks=5,
        top_hold_ticks=30,
    )
    return ProtocolConfig(**{**defaults, **kw})


class Robots:
    """make_robot for run_session: a connected simulated robot per trial config."""

    def __init__(self, base, wrap=None, overrides=OBJECTS):
        self.base, self.wrap, self.overrides = base, wrap, overrides
        self.made = 0

    def __call__(self, method, label, seed):
        rc = cell_robot_config(self.base, method, label, seed, self.overrides)
        robot = SO101DsgraspSim(rc)
        robot.connect()
        self.made += 1
        return self.wrap(robot) if self.wrap else robot


class NoOperator:
    def place(self, *a):
        raise AssertionError("the simulated robot needs no operator")

    def score(self, *a):
        raise AssertionError("the simulated robot needs no operator")


# -- pieces -----------------------------------------------------------------------------------
def test_methods_parse_and_refuse():
    assert Method.parse("strain@0.7") == Method("strain@0.7", "strain", 0.7)
    assert Method.parse("fixed_high") == Method("fixed_high", "fixed_high", None)
    for bad in ("strain", "strain@", "strain@abc", "fixed_low@1", "gentle", "strain@-1"):
        with pytest.raises(ValueError, match="methods entry|epsilon"):
            Method.parse(bad)


def test_protocol_config_checks_name_the_field():
    with pytest.raises(ValueError, match="seeds"):
        protocol(seeds=[1, 1])
    with pytest.raises(ValueError, match="objects"):
        protocol(objects=["soft", "soft"])
    with pytest.raises(ValueError, match="score_strain_pct"):
        protocol(score_strain_pct=[3.0, 1.5, 6.0])
    with pytest.raises(ValueError, match="timeout_ticks"):
        protocol(timeout_ticks=0)
    with pytest.raises(ValueError, match="lift joint 'elbow'"):
        LiftWaypoint(10, {"elbow": 3.0})
    assert len(protocol().trial_keys()) == 2 * 2 * 2


def test_damage_score_from_ground_truth():
    line = np.zeros(40)
    assert damage_score_from_strain(line) == 0
    s = line.copy()
    s[10:14] = 0.05  # 4 ticks: not sustained
    assert damage_score_from_strain(s) == 0
    s[10:15] = 0.02  # 5 ticks above 1.5 %: the paper's damage rule
    assert damage_score_from_strain(s) == 1
    s[10:20] = 0.04
    assert damage_score_from_strain(s) == 2
    s[10:20] = 0.10
    assert damage_score_from_strain(s) == 3


def test_operator_score_is_validated_and_q_quits():
    answers = iter(["", "x", "4", "-1", "2"])
    said = []
    op = ConsoleOperator(ask=lambda prompt: next(answers), say=said.append)
    assert op.score("strain@0.7", "soft", 0) == 2
    assert len(said) == 4 and all("0, 1, 2 or 3" in s for s in said)
    with pytest.raises(ValueError, match="damage score '5'"):
        parse_score("5")
    with pytest.raises(TrialAborted):
        ConsoleOperator(ask=lambda p: "q").score("fixed_low", "soft", 0)


@pytest.mark.filterwarnings("ignore:.*below the contact-detection floor")
def test_cell_config_sets_method_epsilon_object_and_seed():
    base = feetech_base()
    rc = cell_robot_config(base, Method.parse("strain@0.7"), "soft", 3, OBJECTS)
    assert (rc.controller, rc.control.epsilon_pct, rc.object_k_n_per_m, rc.seed) == (
        "strain",
        0.7,
        2000.0,
        3,
    )
    rc = cell_robot_config(base, Method.parse("fixed_low"), "stiff", 1, OBJECTS)
    assert (rc.controller, rc.control.epsilon_pct, rc.object_k_n_per_m) == (
        "fixed_low",
        2.0,
        10000.0,
    )
    with pytest.raises(ValueError, match="object_overrides\\['soft'\\] sets \\['stiffness'\\]"):
        cell_robot_config(base, Method.parse("fixed_low"), "soft", 1, {"soft": {"stiffness": 1.0}})


# -- end to end -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def full_session(tmp_path_factory):
    path = tmp_path_factory.mktemp("trial") / "trials.csv"
    cfg = protocol()
    outcome = run_session(cfg, path, Robots(feetech_base()), NoOperator(), say=lambda s: None)
    return cfg, path, outcome


def test_session_runs_every_trial_and_summarises(full_session):
    cfg, path, outcome = full_session
    assert not outcome.interrupted and outcome.skipped == 0
    rows = outcome.rows
    assert [(r["method"], r["object"], int(r["seed"])) for r in rows] == cfg.trial_keys()
    by = {(r["method"], r["object"]): r for r in rows}
    for r in rows:
        assert r["score_source"] == "simulation"
        assert r["timeout"] == "False" and int(r["commit_tick"]) >= int(r["contact_tick"]) > 0
        # success is the slip floor (10 load units) against the top-hold minimum
        assert (r["success"] == "True") == (float(r["top_min_effort"]) > cfg.slip_floor)
        assert (r["damaged"] == "True") == (int(r["damage_score"]) >= 1)
    # firm fixed force damages the soft cube; the strain law holds the true strain near
    # epsilon on the softest cube (k = k_min) and far below it on the stiff one
    assert by[("fixed_high", "soft")]["damaged"] == "True"
    assert float(by[("strain@2.0", "soft")]["true_settled_pct"]) < 2.0 + 0.5
    assert float(by[("strain@2.0", "stiff")]["true_settled_pct"]) < 1.5
    assert by[("strain@2.0", "stiff")]["damaged"] == "False"
    text = table3(rows, ["strain@2.0", "fixed_high"], ["soft", "stiff"])
    assert "Proposed (eps=2.0%)" in text and "Fixed-high" in text
    assert "Mean F_hat" in text and text.count("%") >= 4 * 3


class InterruptAfter:
    """Wraps a robot; Ctrl-C arrives after n actions (counted over the whole session)."""

    count = 0

    def __init__(self, robot, n):
        self._robot, self._n = robot, n

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def send_action(self, action):
        InterruptAfter.count += 1
        if InterruptAfter.count == self._n:
            raise KeyboardInterrupt
        return self._robot.send_action(action)


def test_interrupted_session_resumes_to_the_same_results(full_session, tmp_path):
    cfg, _, reference = full_session
    path = tmp_path / "trials.csv"
    # interrupt in the middle of the third trial
    first = run_session(
        cfg,
        path,
        Robots(feetech_base(), lambda r: InterruptAfter(r, 700)),
        NoOperator(),
        say=lambda s: None,
    )
    assert first.interrupted
    assert 1 <= len(first.ran) < len(cfg.trial_keys())
    assert len(read_records(path)) == len(first.ran)  # the partial trial left nothing
    robots = Robots(feetech_base())
    second = run_session(cfg, path, robots, NoOperator(), say=lambda s: None)
    assert not second.interrupted and second.skipped == len(first.ran)
    assert robots.made == len(cfg.trial_keys()) - len(first.ran)
    drop = {"started_at"}
    got = [{k: v for k, v in r.items() if k not in drop} for r in second.rows]
    want = [{k: v for k, v in r.items() if k not in drop} for r in reference.rows]
    assert got == want  # deterministic, and each trial recorded exactly once


class WithoutGroundTruth:
    """The simulated arm as the real one looks: no ground truth, so the operator scores."""

    def __init__(self, robot):
        self._robot = robot
        self.observation_features = {
            k: v for k, v in robot.observation_features.items() if k not in tm.SIM_KEYS
        }

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def get_observation(self):
        obs = self._robot.get_observation()
        return {k: v for k, v in obs.items() if k not in tm.SIM_KEYS}

    @property
    def telemetry(self):
        return {k: v for k, v in self._robot.telemetry.items() if k not in tm.SIM_KEYS}


def test_hardware_path_prompts_operator_with_validation(tmp_path):
    prompts, answers = [], iter(["", "three", "2", "", "0"])
    op = ConsoleOperator(ask=lambda p: (prompts.append(p), next(answers))[1], say=lambda s: None)
    cfg = protocol(methods=["strain@2.0"], objects=["soft"], seeds=[0, 1])
    path = tmp_path / "hw.csv"
    out = run_session(cfg, path, Robots(feetech_base(), WithoutGroundTruth), op, say=lambda s: None)
    assert [int(r["damage_score"]) for r in out.rows] == [2, 0]
    assert [r["score_source"] for r in out.rows] == ["operator", "operator"]
    assert sum("place the soft object" in p for p in prompts) == 2
    with path.open() as fh:
        assert next(csv.reader(fh)) == TrialRecord.columns()


def test_cli_runs_a_cell_and_resumes(tmp_path, capsys):
    from lerobot_dsgrasp.cli.trial import main

    args = [
        "--config_path=configs/trial/sim.yaml",
        f"--csv_path={tmp_path / 't.csv'}",
        "--protocol.methods=[strain@1.3]",
        "--protocol.objects=[medium]",
        "--protocol.seeds=[0]",
        "--protocol.return_ticks=5",
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "Proposed (eps=1.3%)" in out and "1 trials run, 0 resumed" in out
    assert main(args) == 0
    assert "0 trials run, 1 resumed" in capsys.readouterr().out
    assert main(args[:-1] + ["--protocol.seeds=[0, 0]"]) == 2
    assert "seeds" in capsys.readouterr().err
    # a session killed while writing a row: refused before the arm moves, with the line
    path = tmp_path / "t.csv"
    path.write_text(path.read_text() + "strain@1.3,medium,1,strain,1.3,True")
    assert main(args) == 2
    assert "t.csv line 3 has 6 of" in capsys.readouterr().err


@pytest.mark.filterwarnings("ignore:.*below the contact-detection floor")
def test_hardware_yaml_builds_every_cell_in_load_units():
    from lerobot_dsgrasp.cli.trial import parse_args

    cfg = parse_args(["--config_path=configs/trial/hardware.yaml"])
    assert cfg.robot.type == "so101_dsgrasp" and not cfg.robot.control.close_during_warmup
    p = cfg.protocol
    assert len(p.trial_keys()) == 75  # 3 x 3 x 5 + 2 x 3 x 5 (paper 4.2)
    for m in p.parsed_methods:
        rc = cell_robot_config(cfg.robot, m, "soft", 0, cfg.object_overrides)
        assert rc.controller == m.controller and rc.control.detector.threshold == 20.0
        assert rc.disable_torque_on_disconnect is False  # the arm holds between cells


class GateNeverEngages(WithoutGroundTruth):
    """A robot whose gripper gate never takes over (telemetry always inactive)."""

    def get_observation(self):
        return {**self._robot.get_observation(), tm.ACTIVE: 0.0}


def test_a_close_that_never_starts_a_grasp_is_an_error():
    from lerobot_dsgrasp.hardware.runner import TrialRunner

    robot = GateNeverEngages(Robots(feetech_base())(Method.parse("strain@2.0"), "soft", 0))
    runner = TrialRunner(robot, protocol(), ConsoleOperator(ask=lambda p: ""))
    with pytest.raises(RuntimeError, match="did not start a grasp"):
        runner.run(Method.parse("strain@2.0"), "soft", 0)


@pytest.mark.filterwarnings("ignore:.*below the contact-detection floor")
def test_hardware_robot_on_a_fake_bus_runs_the_protocol_with_prompts(tmp_path):
    """so101_dsgrasp (LeRobot's SOFollower inside) with the register-level fake bus."""
    from unittest import mock

    from lerobot.robots.utils import make_robot_from_config

    from lerobot_dsgrasp.cli.trial import parse_args
    from lerobot_dsgrasp.robots.fake_bus import (
        BUS_CLASS,
        FakeFeetechBus,
        ScriptedGripper,
        attach,
    )

    cfg = parse_args(
        [
            "--config_path=configs/trial/hardware.yaml",
            f"--robot.calibration_dir={tmp_path}",
            "--robot.port=/dev/fake",
            "--protocol.methods=[strain@3.0, fixed_high]",
            "--protocol.objects=[medium]",
            "--protocol.seeds=[0]",
            "--protocol.pace=false",
            "--protocol.open_ticks=10",
            "--protocol.return_ticks=5",
            "--protocol.top_hold_ticks=20",
        ]
    )
    fakes = []

    def make_robot(method, label, seed):
        rc = cell_robot_config(cfg.robot, method, label, seed, cfg.object_overrides)
        fakes.append(FakeFeetechBus(gripper=ScriptedGripper(start_pos=36.0, contact_pos=30.0)))
        with mock.patch(BUS_CLASS) as bus:
            robot = make_robot_from_config(rc)
            attach(bus, fakes[-1])
            robot.connect(calibrate=False)
        return robot

    answers = iter(["", "1", "", "0"])  # place, score, place, score
    op = ConsoleOperator(ask=lambda p: next(answers), say=lambda s: None)
    out = run_session(cfg.protocol, tmp_path / "hw.csv", make_robot, op, say=lambda s: None)
    by = {r["method"]: r for r in out.rows}
    assert [int(by[m]["damage_score"]) for m in ("strain@3.0", "fixed_high")] == [1, 0]
    for r in out.rows:
        assert r["score_source"] == "operator" and r["timeout"] == "False"
        assert r["success"] == "True" and float(r["top_min_effort"]) > 10.0  # load units
    # the budget law at eps = 3 % (above the 2.78 % floor of the real servo the robot admits by
    # default) holds within eps * k_min * D * alpha = 80 load units above the baseline. The
    # fake servo lags its goal by 70 % of the squeeze (position error under load), and the
    # budget counts from where the jaw is, so the goal is pulled back to it at the latch and
    # the grip settles below the contact threshold: still holding.
    grip = float(by["strain@3.0"]["grip_effort"])
    assert 5.0 < grip <= 0.03 * 2000 * 0.04 * 25 / 0.75 + 1.0
    assert all(f.gripper_goals for f in fakes)


def test_end_of_input_at_a_prompt_stops_the_session():
    def closed(prompt):
        raise EOFError

    with pytest.raises(TrialAborted, match="end of input"):
        ConsoleOperator(ask=closed).place("strain@2.0", "soft", 0)


@pytest.mark.filterwarnings("ignore:.*below the contact-detection floor")
def test_a_gripper_fault_mid_grasp_holds_the_object_then_opens_unrecorded(tmp_path):
    """The effort stops reading once the object is held: the gripper holds it (no error that
    would end the session and cut the torque), the trial runs out and opens, and it is not
    recorded (its metrics would read held values)."""
    from unittest import mock

    from lerobot_dsgrasp.hardware.protocol import TrialFaulted
    from lerobot_dsgrasp.robots import SO101Dsgrasp, SO101DsgraspConfig
    from lerobot_dsgrasp.robots.fake_bus import (
        BUS_CLASS,
        FakeFeetechBus,
        ScriptedGripper,
        attach,
    )

    fake = FakeFeetechBus(gripper=ScriptedGripper(start_pos=36.0, contact_pos=30.0))

    class FailingLoad(SO101Dsgrasp):
        def get_observation(self):
            # while the object is held, the effort never reads
            fake.fail_next["Present_Load"] = 1 if self.gate.holding else 0
            return super().get_observation()

    def make_robot(method, label, seed):
        base = SO101DsgraspConfig(port="/dev/fake", id="t", calibration_dir=tmp_path)
        rc = cell_robot_config(base, method, label, seed, {})
        with mock.patch(BUS_CLASS) as bus:
            robot = FailingLoad(rc)
            attach(bus, fake)
            robot.connect(calibrate=False)
        return robot

    cfg = ProtocolConfig(
        methods=["strain@2.0"],
        objects=["soft"],
        seeds=[0],
        lift=SIM_LIFT,
        pace=False,
        open_ticks=5,
        return_ticks=5,
        top_hold_ticks=5,
    )
    op = ConsoleOperator(ask=lambda p: "", say=lambda s: None)
    with pytest.raises(TrialFaulted, match="not recorded"):
        run_session(cfg, tmp_path / "t.csv", make_robot, op, say=lambda s: None)
    assert min(fake.gripper_goals) < 30.0  # it was squeezing when the fault hit
    held = fake.gripper_goals[fake.gripper_goals.index(min(fake.gripper_goals)) :]
    assert all(g < 30.0 for g in held[: held.index(50.0)])  # held on to the object until the open
    assert fake.gripper_goals[-1] == 50.0  # then the open goal reached the bus
    assert read_records(tmp_path / "t.csv") == []  # the failed trial is not recorded
