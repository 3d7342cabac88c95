"""One conformance check per kind, over everything this plugin registers or ships.

Found by discovery, so a new robot, teleoperator, processor step, environment, policy, sweep
preset or YAML file is covered the moment it exists: LeRobot's registries filtered to this
package, the files under configs/. Each kind has one check: it builds from its defaults,
declares its features while disconnected, and steps a few ticks twice with the same result and
no NaN (an env resets and steps; a policy selects an action).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from unittest import mock

import draccus
import numpy as np
import pytest
import yaml
from lerobot.configs import PreTrainedConfig
from lerobot.envs import EnvConfig
from lerobot.processor import (
    ProcessorStepRegistry,
    RobotProcessorPipeline,
    robot_action_observation_to_transition,
    transition_to_robot_action,
)
from lerobot.robots import RobotConfig, make_robot_from_config
from lerobot.teleoperators import TeleoperatorConfig, make_teleoperator_from_config

import lerobot_robot_dsgrasp  # noqa: F401  (registers our types, as plugin discovery does)
from lerobot_dsgrasp.cli import calibrate_alpha as cli_alpha
from lerobot_dsgrasp.cli import calibrate_noise as cli_noise
from lerobot_dsgrasp.cli import sweep as cli_sweep
from lerobot_dsgrasp.cli import trial as cli_trial
from lerobot_dsgrasp.robots.fake_bus import BUS_CLASS, FakeFeetechBus, attach
from lerobot_dsgrasp.sim.plant import HookeanPlant
from lerobot_dsgrasp.sim.trial import TrialResult, run_trial
from lerobot_dsgrasp.studies.config import SweepConfig, expand_trials

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
OURS = "lerobot_dsgrasp."
BUS = BUS_CLASS
TICKS = 25


def ours(choices: dict[str, type]) -> list[str]:
    return sorted(name for name, cls in choices.items() if cls.__module__.startswith(OURS))


ROBOTS = ours(RobotConfig.get_known_choices())
TELEOPS = ours(TeleoperatorConfig.get_known_choices())
STEPS = sorted(
    name
    for name in ProcessorStepRegistry.list()
    if ProcessorStepRegistry.get(name).__module__.startswith(OURS)
)
ENVS = ours(EnvConfig.get_known_choices())
POLICIES = ours(PreTrainedConfig.get_known_choices())
PRESETS = sorted(p.stem for p in (CONFIGS / "sweep").glob("*.yaml"))
YAMLS = sorted(str(p.relative_to(CONFIGS)) for p in CONFIGS.rglob("*.yaml"))


def test_discovery_finds_what_the_readme_lists():
    assert {"so101_dsgrasp", "so101_dsgrasp_sim"} <= set(ROBOTS)
    assert "dsgrasp_scripted" in TELEOPS and "dsgrasp_gripper" in STEPS
    assert ENVS == ["dsgrasp_sim"] and POLICIES == ["dsgrasp_reference"]
    assert {"paper", "floor", "bound", "quick"} <= set(PRESETS)


def assert_finite(values: dict, what: str) -> None:
    bad = {k: v for k, v in values.items() if not (isinstance(v, float) and math.isfinite(v))}
    assert not bad, f"{what}: not a finite float: {bad}"


def fifty_hz_clock():
    """time.perf_counter as a 50 Hz tick counter, so wall time never reaches a result."""
    return mock.patch("time.perf_counter", side_effect=itertools.count(0.0, 0.02))


# -- robots -------------------------------------------------------------------------------------
def robot_config(name: str, calibration_dir: Path) -> RobotConfig:
    """The type's defaults, plus what a robot cannot default (a port; where calibrations go)."""
    cls = RobotConfig.get_choice_class(name)
    fields = {f.name for f in dataclasses.fields(cls)}
    given = {
        "id": "conformance",
        "port": "/dev/conformance",
        "calibration_dir": calibration_dir,
        "telemetry_dir": str(calibration_dir / "telemetry"),
    }
    return cls(**{k: v for k, v in given.items() if k in fields})


def run_robot(name: str, calibration_dir: Path) -> list[tuple[dict, dict]]:
    """Connect (a real robot on the fake Feetech bus) and close the gripper for TICKS ticks,
    the arm held where it is."""
    with mock.patch(BUS) as bus_cls, fifty_hz_clock():
        robot = make_robot_from_config(robot_config(name, calibration_dir))
        if bus_cls.called:
            attach(bus_cls, FakeFeetechBus())
        robot.connect(calibrate=False)
        try:
            out = []
            for _ in range(TICKS):
                obs = robot.get_observation()
                telemetry = dict(robot.telemetry)
                action = {k: float(obs[k]) for k in robot.action_features}
                action["gripper.pos"] = 0.0  # a close request: the controller takes over
                out.append((obs, robot.send_action(action), telemetry))
        finally:
            robot.disconnect()
    return out


@pytest.mark.parametrize("name", ROBOTS)
def test_robot_builds_declares_features_disconnected_and_steps_deterministically(name, tmp_path):
    robot = make_robot_from_config(robot_config(name, tmp_path))  # no port is opened yet
    assert not robot.is_connected and robot.name == name
    obs_ft, act_ft = robot.observation_features, robot.action_features
    assert act_ft and all(k.endswith(".pos") and v is float for k, v in act_ft.items())
    # the default state is the joint positions a policy may see; telemetry goes elsewhere
    assert {k for k, v in obs_ft.items() if v is float} == set(act_ft)
    assert all(v is float or isinstance(v, tuple) for v in obs_ft.values())

    first, again = run_robot(name, tmp_path), run_robot(name, tmp_path)
    assert first == again
    for obs, sent, telemetry in first:
        assert set(obs) == {k for k, v in obs_ft.items() if v is float}
        assert_finite(obs, f"{name} observation")
        assert_finite(sent, f"{name} sent action")
        assert_finite(telemetry, f"{name} telemetry")
    assert any(t["dsgrasp.active"] == 1.0 for _, _, t in first)  # the controller took over
    # every tick went to the sidecar: two sessions (two runs), each with every tick
    from lerobot_dsgrasp.gripper.sidecar import find_sessions, read_session

    sessions = [read_session(p) for p in find_sessions(tmp_path / "telemetry")]
    assert len(sessions) == 2 and all(s.complete.sum() == TICKS for s in sessions)
    assert set(first[0][2]) <= set(sessions[0].telemetry)


# -- teleoperators ------------------------------------------------------------------------------
def run_teleop(name: str) -> list[dict]:
    cls = TeleoperatorConfig.get_choice_class(name)
    with fifty_hz_clock():
        teleop = make_teleoperator_from_config(cls())
        teleop.connect()
        try:
            return [teleop.get_action() for _ in range(TICKS)]
        finally:
            teleop.disconnect()


@pytest.mark.parametrize("name", TELEOPS)
def test_teleop_builds_declares_features_disconnected_and_steps_deterministically(name):
    cls = TeleoperatorConfig.get_choice_class(name)
    teleop = make_teleoperator_from_config(cls())
    assert not teleop.is_connected and teleop.name == name
    act_ft = teleop.action_features
    assert act_ft and all(v is float for v in act_ft.values())
    assert isinstance(teleop.feedback_features, dict)

    first = run_teleop(name)
    assert first == run_teleop(name)
    for action in first:
        assert set(action) == set(act_ft)
        assert_finite(action, f"{name} action")


# -- processor steps ----------------------------------------------------------------------------
def run_step(name: str) -> list[tuple[dict, dict]]:
    """The step in a robot-action pipeline on an ideal servo squeezing a Hookean cube."""
    step = ProcessorStepRegistry.get(name)()
    pipe = RobotProcessorPipeline(
        steps=[step],
        to_transition=robot_action_observation_to_transition,
        to_output=transition_to_robot_action,
    )
    control = step.control
    plant = HookeanPlant(
        k=4000.0, diameter_m=control.diameter_mm * 1e-3, alpha=control.alpha, sigma=0.0
    )
    m_per_unit = step._jaw.m_per_unit
    out = []
    for _ in range(TICKS):
        gap, effort = plant.read()
        obs = {"gripper.pos": gap / m_per_unit, "gripper.effort": effort, "wrist_roll.pos": 1.0}
        action = pipe(({"gripper.pos": 0.0, "wrist_roll.pos": 1.0}, obs))
        if "gripper.pos" in action:
            plant.gap_m = action["gripper.pos"] * m_per_unit
        out.append((action, dict(step.telemetry)))
    return out


@pytest.mark.parametrize("name", STEPS)
def test_processor_step_builds_declares_features_and_steps_deterministically(name):
    from lerobot.configs import PipelineFeatureType, PolicyFeature
    from lerobot.configs.types import FeatureType

    step = ProcessorStepRegistry.get(name)()
    features = {
        PipelineFeatureType.ACTION: {"gripper.pos": PolicyFeature(FeatureType.ACTION, (1,))}
    }
    assert step.transform_features(features) == features

    first = run_step(name)
    assert first == run_step(name)
    for action, telemetry in first:
        assert_finite(action, f"{name} action")
        assert_finite(telemetry, f"{name} telemetry")


# -- environments -------------------------------------------------------------------------------
def run_env(name: str) -> list:
    """One vectorised env, as lerobot-eval makes it (LeRobot's make_env, from the config's
    sim_settings()): reset with a seed, TICKS steps of the reference script's actions."""
    from lerobot.envs import make_env

    from lerobot_dsgrasp.teleop.script import ACTION_KEYS, GraspScript, GraspScriptConfig

    cfg = EnvConfig.get_choice_class(name)()
    envs = make_env(cfg, n_envs=2)
    (vec,) = (v for group in envs.values() for v in group.values())
    script = GraspScript(GraspScriptConfig())
    try:
        obs, _ = vec.reset(seed=[3, 4])
        out = [obs]
        for t in range(TICKS):
            a = np.array([[script.action(t)[k] for k in ACTION_KEYS]] * 2, dtype=np.float32)
            obs, reward, terminated, truncated, info = vec.step(a)
            out.append(obs)
    finally:
        vec.close()
    return out


@pytest.mark.parametrize("name", ENVS)
def test_env_builds_resets_and_steps_deterministically(name):
    cfg = EnvConfig.get_choice_class(name)()
    assert cfg.features and set(cfg.features) <= set(cfg.features_map)
    assert cfg.sim_settings()["control_mode"] == "position"  # absolute joint targets
    first = run_env(name)
    again = run_env(name)
    state = "observation.state"
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a[state], b[state])
    for obs in first:
        # a policy sees the joint positions (and images), never the simulation's ground truth
        assert all(k == state or k.startswith("observation.images.") for k in obs)
        assert obs[state].shape == (2, 6) and np.isfinite(obs[state]).all()
    assert not np.array_equal(first[0][state][0], first[-1][state][0])  # it moved


# -- policies -----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", POLICIES)
def test_policy_builds_from_an_env_and_selects_an_action(name):
    import torch
    from lerobot.policies import make_policy, make_pre_post_processors

    env_cfg = EnvConfig.get_choice_class(ENVS[0])()
    policy_cfg = PreTrainedConfig.get_choice_class(name)(device="cpu")
    policy = make_policy(policy_cfg, env_cfg=env_cfg)
    pre, post = make_pre_post_processors(policy_cfg)
    batch = pre({"observation.state": torch.zeros(3, 6)})

    def actions():
        policy.reset()
        return [post(policy.select_action(batch)) for _ in range(TICKS)]

    first = actions()
    assert all(torch.equal(a, b) for a, b in zip(first, actions(), strict=True))
    assert all(a.shape == (3, 6) and torch.isfinite(a).all() for a in first)


# -- sweep presets ------------------------------------------------------------------------------
@pytest.mark.parametrize("preset", PRESETS)
def test_sweep_preset_expands_and_runs_one_short_trial(preset, tmp_path):
    cfg, dry_run = cli_sweep.parse_args([f"--preset={preset}", f"--output_dir={tmp_path}"])
    assert isinstance(cfg, SweepConfig) and not dry_run
    if cfg.design is not None:  # a drawn design: its first trials (a prefix of the full form)
        cfg.design.n_trials = min(cfg.design.n_trials, 10)
    trials = expand_trials(cfg)
    assert trials and {t.method for t in trials} == set(cfg.methods)
    short = dataclasses.replace(trials[0], hold_ticks=10, lift_ticks=5, top_hold_ticks=5)
    result = run_trial(short)
    assert isinstance(result, TrialResult) and result.as_row() == run_trial(short).as_row()
    assert result.contact_tick >= 0 and math.isfinite(result.strain_at_stop_pct)


# -- every YAML in configs/ ---------------------------------------------------------------------
def parse_record(argv: list[str]):
    """lerobot-record's own config, as `lerobot-record --config_path=...` reads it."""
    from lerobot.scripts.lerobot_record import RecordConfig

    return draccus.parse(RecordConfig, config_path=argv[0].split("=", 1)[1], args=[])


def parser_for(path: Path):
    """(parse argv, config class) of the command each YAML is for, told by its keys."""
    from lerobot.scripts.lerobot_record import RecordConfig

    keys = set(yaml.safe_load(path.read_text()))
    if path.parent.name == "sweep":
        return (lambda argv: cli_sweep.parse_args(argv)[0]), SweepConfig
    if path.parent.name == "certify":
        from lerobot_dsgrasp.cli import certify as cli_certify

        return cli_certify.parse_args, cli_certify.CertifyConfig
    if "protocol" in keys:
        return cli_trial.parse_args, cli_trial.TrialCLIConfig
    if "reference" in keys:
        return cli_alpha.parse_args, cli_alpha.CalibrateAlphaConfig
    if "procedure" in keys:
        return cli_noise.parse_args, cli_noise.CalibrateNoiseConfig
    if "dataset" in keys:
        return parse_record, RecordConfig
    raise AssertionError(f"configs/{path.relative_to(CONFIGS)}: which command reads it?")


@pytest.mark.parametrize("relpath", YAMLS)
def test_every_yaml_in_configs_parses_into_its_config_class(relpath):
    parse, cls = parser_for(CONFIGS / relpath)
    cfg = parse([f"--config_path={CONFIGS / relpath}"])
    assert isinstance(cfg, cls)
    robot = getattr(cfg, "robot", None)
    assert robot is None or type(robot).__module__.startswith(OURS)
