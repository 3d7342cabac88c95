"""Every invalid value of every config field is refused with a message naming the field, the
value and what is accepted, in Python and through every CLI (issue 11, "Errors name the
field"); see tests/config_fuzz.py for the cases and the verdicts.

The CLI cases decode the typed text exactly as the CLIs do (draccus reads each value as YAML,
nests the dotted keys and decodes the config), without building an argparse parser per case;
test_cli_end_to_end runs the parsers themselves, and test_lerobot_commands_end_to_end runs
lerobot-record, -teleoperate and -replay as subprocesses.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import subprocess
import sys
import warnings
from pathlib import Path

import draccus
import pytest
from config_fuzz import Leaf, Verdict, cli_cases, failures, judge, leaves, python_cases
from draccus import cfgparsing
from draccus.utils import DecodingError, deflatten

import lerobot_dsgrasp.robots  # noqa: F401  (registers the types, installs config_errors)
from lerobot_dsgrasp.audit.episode import AuditSettings
from lerobot_dsgrasp.audit.replay import ReplayConfig
from lerobot_dsgrasp.cli import audit, certify, sweep, trial
from lerobot_dsgrasp.cli.calibrate_noise import CalibrateNoiseConfig
from lerobot_dsgrasp.cli.parsing import config_error_message
from lerobot_dsgrasp.control import ControllerConfig, DetectorConfig
from lerobot_dsgrasp.control.config import StiffnessFitConfig
from lerobot_dsgrasp.gripper.jaw import JawGeometry
from lerobot_dsgrasp.hardware.noise_calibration import NoiseProcedure
from lerobot_dsgrasp.hardware.protocol import LiftWaypoint, ProtocolConfig
from lerobot_dsgrasp.processor import DsgraspGripperStep
from lerobot_dsgrasp.robots import SO101DsgraspConfig, SO101DsgraspSimConfig
from lerobot_dsgrasp.sim.scene_config import ObjectParams, SceneConfig
from lerobot_dsgrasp.sim.trial_config import TrialConfig
from lerobot_dsgrasp.studies.config import SweepConfig, expand_trials
from lerobot_dsgrasp.teleop.config_scripted_grasp import ScriptedGraspTeleopConfig

REPO = Path(__file__).resolve().parents[1]

# Acceptances that are right, by (field, kind), each with its reason.
ALLOWED = {
    ("seed", "huge"): "any non-negative integer is a seed",
    ("seed_start", "huge"): "any non-negative integer is a seed",
    ("seeds", "huge"): "any non-negative integer is a seed",
    ("free_closing_offset", "negative"): "signed: free closing may read below rest",
    ("rest_level", "negative"): "signed: a rest level below zero is a reading",
    ("closed_pos", "choice"): "not a string field",
}
FREE_TEXT = {
    # names, paths and keys: any text is a name (an existing file where it must be one is
    # checked: model_path, effort_calibration, config_path)
    "id",
    "port",
    "name",
    "output_dir",
    "output",
    "csv_path",
    "dataset_root",
    "dataset_repo_id",
    "camera_name",
    "camera_key",
    "position_key",
    "effort_key",
    "repo_id",
    "root",
    "ray_address",  # "auto", host:port or ray://...; Ray itself says when it cannot connect
    "telemetry_dir",  # a path, read when the audit runs (a missing one is named then)
    "session",
}
for _f in FREE_TEXT:
    ALLOWED[(_f, "choice")] = "free text"
for _f in ("id", "name", "output_dir", "dataset_root", "dataset_repo_id", "repo_id", "camera_name"):
    ALLOWED[(_f, "empty")] = "an empty name means the default"
ALLOWED[("ray_address", "empty")] = "empty: a local Ray cluster started on demand"
ALLOWED[("root", "empty")] = "dsgrasp-audit refuses an empty --root after parsing"
ALLOWED[("telemetry_dir", "empty")] = "an empty telemetry_dir means the default root"
ALLOWED[("session", "empty")] = "an empty --session means none (then --root is required)"

# Classes whose checks other work owns (issue 11's calibration and audit parts): their cases
# run and are reported, xfail until those parts land.
OWNED_ELSEWHERE = {
    "NoiseProcedure": "hardware/noise_calibration.py: the calibration tools' rework",
    "CalibrateNoiseConfig": "cli/calibrate_noise.py: the calibration tools' rework",
}


def _quiet(fn):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # below-floor warnings of accepted cases
        return fn()


# -- Python: each class's own fields --------------------------------------------------------------
def _sim():
    return SO101DsgraspSimConfig()


PYTHON_ROOTS = {
    "ControllerConfig": (ControllerConfig, {}),
    "DetectorConfig": (DetectorConfig, {}),
    "StiffnessFitConfig": (StiffnessFitConfig, {}),
    "JawGeometry": (JawGeometry, {}),
    "SO101DsgraspConfig": (SO101DsgraspConfig, {"port": "/dev/fake"}),
    "SO101DsgraspSimConfig": (SO101DsgraspSimConfig, {}),
    "ScriptedGraspTeleopConfig": (ScriptedGraspTeleopConfig, {}),
    "DsgraspGripperStep": (DsgraspGripperStep, {}),
    "TrialConfig": (TrialConfig, {}),
    "SweepConfig": (SweepConfig, {}),
    "ProtocolConfig": (ProtocolConfig, {}),
    "LiftWaypoint": (LiftWaypoint, {}),
    "StudyConfig": (certify.StudyConfig, {}),
    "CertifyConfig": (certify.CertifyConfig, {}),
    "TrialCLIConfig": (trial.TrialCLIConfig, {"robot": _sim}),
    "CalibrateNoiseConfig": (CalibrateNoiseConfig, {"robot": _sim}),
    "WhatIfConfig": (audit.WhatIfConfig, {}),
    "AuditConfig": (audit.AuditConfig, {}),
    "SceneConfig": (SceneConfig, {}),
    "ObjectParams": (ObjectParams, {"k_n_per_m": 4000.0, "diameter_m": 0.04}),
    "NoiseProcedure": (NoiseProcedure, {}),
    "AuditSettings": (AuditSettings, {}),
    "ReplayConfig": (ReplayConfig, {}),
}


def _direct_leaves(cls: type) -> list[Leaf]:
    """The class's own fields: nested blocks get the type probes only (their fields are the
    nested class's own root)."""
    import typing

    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        tp = hints[f.name]
        if isinstance(tp, type) and dataclasses.is_dataclass(tp):
            tp = typing.Optional[int]  # noqa: UP045 - probes: a string, a list, a bool
        out.append(Leaf((f.name,), tp, cls))
    return out


def python_verdicts(name: str) -> list[Verdict]:
    cls, required = PYTHON_ROOTS[name]
    kwargs = {k: (v() if callable(v) else v) for k, v in required.items()}
    verdicts = []
    for leaf in _direct_leaves(cls):
        if leaf.path[0] in required and leaf.path[0] != "port":
            continue
        for case in python_cases(leaf):
            run = lambda c=case: _quiet(lambda: cls(**{**kwargs, c.leaf.path[0]: c.value}))  # noqa: E731
            verdicts.append(judge(case, run, f"{leaf.path[0]}"))
    return verdicts


@pytest.mark.parametrize("name", sorted(PYTHON_ROOTS))
def test_python_constructors_refuse_every_invalid_value_by_name(name):
    verdicts = python_verdicts(name)
    assert verdicts
    bad = failures(verdicts, ALLOWED)
    if name in OWNED_ELSEWHERE and bad:
        pytest.xfail(f"{OWNED_ELSEWHERE[name]}: {len(bad)} of {len(verdicts)} cases: {bad[:3]}")
    assert not bad, "\n".join(bad)


# -- CLIs: the text typed after --<dotted.path>= ---------------------------------------------------
def decode_as_cli(cls: type, base: dict[str, str], extra: dict[str, str]):
    """What draccus.parse does with `--k=v` flags: each value read as YAML, keys nested, the
    config decoded; then the CLI's own error message (cli/parsing.py)."""
    flat = {k: cfgparsing.parse_string(v) for k, v in {**base, **extra}.items()}
    try:
        return draccus.decode(cls, deflatten(flat, sep="."))
    except draccus.utils.ParsingError as err:
        raise ValueError(config_error_message(err)) from err


def _trial_cli(extra):
    cfg = decode_as_cli(trial.TrialCLIConfig, TRIAL_BASE, extra)
    trial.check_cells(cfg)


def _sweep_cli(extra):
    cfg = decode_as_cli(SweepConfig, SWEEP_BASE, extra)
    expand_trials(cfg)


TRIAL_BASE = {
    "robot.type": "so101_dsgrasp_sim",
    "protocol.methods": "[strain@2.0]",
    "protocol.objects": "[soft]",
    "protocol.seeds": "[0]",
}
REAL_BASE = {**TRIAL_BASE, "robot.type": "so101_dsgrasp", "robot.port": "/dev/fake"}
SWEEP_BASE = {"methods": "[strain]", "n_seeds": "1", "epsilon_pct": "[1.5]"}
RECORD_BASE = {
    "robot.type": "so101_dsgrasp_sim",
    "teleop.type": "dsgrasp_scripted",
    "dataset.repo_id": "local/fuzz",
    "dataset.single_task": "fuzz",
}


def _record_cls():
    from lerobot.scripts.lerobot_record import RecordConfig

    return RecordConfig


SHARED = {f.name for f in dataclasses.fields(SO101DsgraspSimConfig)}


def _skip_choice(f):
    return f.name == "robot"


# (CLI, the config it decodes, base flags, the leaves fuzzed, how a case is run)
CLIS = {
    "dsgrasp-trial robot=so101_dsgrasp_sim": (
        list(leaves(SO101DsgraspSimConfig, ("robot",))),
        _trial_cli,
    ),
    "dsgrasp-trial robot=so101_dsgrasp": (
        # its own fields and LeRobot's so101_follower ones (the shared ones are fuzzed above)
        [leaf for leaf in leaves(SO101DsgraspConfig, ("robot",)) if leaf.path[1] not in SHARED],
        lambda extra: _trial_real(extra),
    ),
    "dsgrasp-trial": (
        list(leaves(trial.TrialCLIConfig, (), _skip_choice)),
        _trial_cli,
    ),
    "dsgrasp-sweep": (list(leaves(SweepConfig)), _sweep_cli),
    "dsgrasp-certify": (
        list(leaves(certify.CertifyConfig)),
        lambda extra: decode_as_cli(certify.CertifyConfig, {}, extra),
    ),
    "dsgrasp-calibrate-noise": (
        list(leaves(CalibrateNoiseConfig, (), _skip_choice)),
        lambda extra: decode_as_cli(
            CalibrateNoiseConfig, {"robot.type": "so101_dsgrasp_sim"}, extra
        ),
    ),
    "dsgrasp-audit": (
        [leaf for leaf in leaves(audit.AuditConfig) if leaf.path[0] != "recorded"],
        lambda extra: decode_as_cli(audit.AuditConfig, {"root": "x"}, extra),
    ),
    "lerobot-record teleop=dsgrasp_scripted": (
        list(leaves(ScriptedGraspTeleopConfig, ("teleop",))),
        lambda extra: _lerobot(extra),
    ),
}


def _trial_real(extra):
    cfg = decode_as_cli(trial.TrialCLIConfig, REAL_BASE, extra)
    trial.check_cells(cfg)


def _lerobot(extra):
    """lerobot-record's parse: LeRobot prints a DecodingError as one line (its parser.wrap);
    anything else is a traceback. The message checked is that one line's last line."""
    flat = {k: cfgparsing.parse_string(v) for k, v in {**RECORD_BASE, **extra}.items()}
    try:
        return draccus.decode(_record_cls(), deflatten(flat, sep="."))
    except DecodingError as err:
        raise ValueError(str(err).splitlines()[-1]) from err


def cli_verdicts(name: str, per_field: int | None = None) -> list[Verdict]:
    """The verdict on each probe of each field (on the first `per_field` probes of each)."""
    fuzzed, run = CLIS[name]
    verdicts = []
    for leaf in fuzzed:
        for case in itertools.islice(cli_cases(leaf), per_field):
            flag = {leaf.dotted: case.value}
            verdicts.append(judge(case, lambda f=flag: _quiet(lambda: run(f)), typed=True))
    return verdicts


def _owner(verdict: Verdict) -> str | None:
    return next((n for n in OWNED_ELSEWHERE if verdict.case.leaf.owner.__name__ == n), None)


# dsgrasp-sweep expands its trial grid on each of its ~490 probes (about 1.5 min on a quiet
# core): all of them run in the slow tier, the first of each field in the fast one below.
SLOW_CLIS = {"dsgrasp-sweep"}


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_CLIS else n for n in sorted(CLIS)]
)
def test_every_cli_refuses_every_invalid_value_by_its_dotted_path(name):
    check_verdicts(cli_verdicts(name))


@pytest.mark.parametrize("name", sorted(SLOW_CLIS))
def test_a_slow_cli_refuses_the_first_invalid_value_of_every_field(name):
    verdicts = cli_verdicts(name, per_field=1)
    fields = CLIS[name][0]
    assert len(verdicts) == sum(next(cli_cases(f), None) is not None for f in fields)  # each
    check_verdicts(verdicts)


def check_verdicts(verdicts: list[Verdict]) -> None:
    assert len(verdicts) > 10
    ours = [v for v in verdicts if _owner(v) is None]
    assert not failures(ours, ALLOWED), "\n".join(failures(ours, ALLOWED))
    theirs = failures([v for v in verdicts if _owner(v) is not None], ALLOWED)
    if theirs:
        pytest.xfail(f"owned elsewhere ({len(theirs)} cases): {theirs[:3]}")


def test_record_fields_of_the_robot_are_named_from_the_root():
    # The robot's fields through lerobot-record's config (the trial CLI fuzzes them all).
    for flag, value in (
        ("robot.control.epsilon_pct", "abc"),
        ("robot.control.epsilon_pct", "0.1"),
        ("robot.control.detector.n_warm", "1000000000000"),
        ("robot.open_pos", "nan"),
        ("robot.max_relative_target", "nan"),
    ):
        with pytest.raises(ValueError) as err:
            _quiet(lambda f=flag, v=value: _lerobot({f: v}))
        assert str(err.value).lstrip().startswith(f"{flag}=") or f" {flag}=" in str(err.value)


# -- the parsers themselves and the lerobot-* commands ---------------------------------------------
@pytest.mark.parametrize(
    ("main", "argv", "needle"),
    [
        (
            trial.main,
            ["--robot.type=so101_dsgrasp_sim", "--robot.control.epsilon_pct=abc"],
            "robot.control.epsilon_pct='abc' is invalid: expected a finite number",
        ),
        (
            trial.main,
            ["--robot.type=so101_dsgrasp_sim", "--protocol.hold_ticks=abc"],
            "protocol.hold_ticks='abc' is invalid: expected an integer",
        ),
        (
            sweep.main,
            ["--preset=quick", "--trial.cube_mass_kg=null", "--dry_run"],
            "trial.cube_mass_kg=None is invalid: expected a finite number",
        ),
        (
            sweep.main,
            ["--preset=quick", "--n_seeds=1000000000000", "--dry_run"],
            "n_seeds=1000000000000 is invalid",
        ),
        (
            sweep.main,
            ["--preset=paper", "--n_seeds=100000", "--dry_run"],
            "a grid of at most 1,000,000 trials (this one has 4,000,000",
        ),
        (
            certify.main,
            ["--control.detector.n_warm=1000000000000"],
            "control.detector.n_warm=1000000000000 is invalid: expected an integer in [1, 1000]",
        ),
    ],
)
def test_cli_end_to_end(main, argv, needle, capsys):
    assert main(argv) == 2
    assert needle in capsys.readouterr().err.strip().splitlines()[-1]


LEROBOT_CASES = [
    (
        "lerobot-record",
        [
            "--robot.type=so101_dsgrasp_sim",
            "--robot.control.epsilon_pct=0.1",
            "--teleop.type=dsgrasp_scripted",
            "--dataset.repo_id=local/x",
            "--dataset.single_task=x",
            "--dataset.push_to_hub=false",
        ],
        "robot.control.epsilon_pct=0.1 is below the certified floor",
    ),
    (
        "lerobot-teleoperate",
        [
            "--robot.type=so101_dsgrasp_sim",
            "--robot.control.detector.n_warm=abc",
            "--teleop.type=dsgrasp_scripted",
        ],
        "robot.control.detector.n_warm='abc' is invalid: expected an integer",
    ),
    (
        "lerobot-replay",
        [
            "--robot.type=so101_dsgrasp",
            "--robot.port=/dev/fake",
            "--robot.max_relative_target=nan",
            "--dataset.repo_id=local/x",
            "--dataset.episode=0",
        ],
        "robot.max_relative_target=nan is invalid",
    ),
]


@pytest.mark.slow
def test_lerobot_commands_end_to_end(tmp_path):
    """Our refusal is the last line the user reads, through LeRobot's own commands (their
    parser prints a DecodingError as `error: <message>`)."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_LEROBOT_HOME": str(tmp_path)}
    bindir = Path(sys.executable).parent
    procs = [
        (
            needle,
            subprocess.Popen(
                [str(bindir / cmd), *argv],
                cwd=tmp_path,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            ),
        )
        for cmd, argv, needle in LEROBOT_CASES
    ]
    for needle, proc in procs:
        out, _ = proc.communicate(timeout=300)
        assert proc.returncode == 1, out
        last = out.strip().splitlines()[-1]
        assert last.startswith("error: ") and needle in last, out[-2000:]
        assert "Traceback" not in out
