"""The audit tells the truth (issue 11): one verdict per grasp, the same in every output; the
jaw mapping from the recording; checks that can fail for the certified controller; no grasp
is "no grasp"; exit codes; what-if floors; k below k_min; sessions without a dataset."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from lerobot_dsgrasp.audit.checks import BROKEN, HELD, NO_GRASP
from lerobot_dsgrasp.audit.dataset import DatasetError, EpisodeTrace, load_dataset
from lerobot_dsgrasp.audit.episode import AuditSettings, audit_dataset, audit_episode
from lerobot_dsgrasp.audit.recorded import (
    ASSUMED,
    FROM_DATA,
    FROM_FLAG,
    FROM_MANIFEST,
    FROM_SIM,
    resolve_close_dir,
)
from lerobot_dsgrasp.audit.report import summary
from lerobot_dsgrasp.audit.telemetry import attach_telemetry
from lerobot_dsgrasp.cli import demo
from lerobot_dsgrasp.cli.audit import main
from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.faults import FaultCode
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.hardware.recorder import DatasetRecorder
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
from lerobot_dsgrasp.teleop.script import GraspScript, GraspScriptConfig

SCRIPT = dict(close_s=1.2, lift_s=0.4, hold_s=0.2, lower_s=0.3, open_s=0.2)


def _record(root: Path, telemetry: Path, controller: str, episodes: list[float], **robot):
    """One robot session recorded as a dataset: one scripted grasp per episode, each closing
    to its gripper_close (36 = the open position: the episode has no grasp)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = SO101DsgraspSim(
            SO101DsgraspSimConfig(
                id=f"verdicts_{controller}",
                controller=controller,
                telemetry_dir=str(telemetry),
                object_diameter_mm=None,
                **robot,
            )
        )
    r.connect()
    rec = DatasetRecorder(root, None, fps=50, task="grasp")
    for close in episodes:
        script = GraspScript(GraspScriptConfig(**SCRIPT, gripper_close=close))
        rec.start(r)
        for t in range(script.config.cycle_ticks + 10):
            obs = r.get_observation()
            action = script.action(t)
            r.send_action(action)
            rec.frame(obs, action)
        rec.save()
    rec.close()
    r.disconnect()
    return root


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("verdicts")
    tel = tmp / "telemetry"
    strain = _record(tmp / "strain", tel, "strain", [0.0, 0.0, 36.0])  # the last: no grasp
    fixed = _record(tmp / "fixed_high", tel, "fixed_high", [0.0])
    return tmp, tel, {"strain": strain, "fixed_high": fixed}


def _traces(root, tel):
    info, traces = load_dataset(root)
    traces, _ = attach_telemetry(info, traces, tel)
    return info, traces


def _table_verdicts(text: str) -> dict[tuple[int, int], str]:
    """(episode, grasp) -> the verdict cell of each table row (grasp -1: '-')."""
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.lstrip().startswith("ep  grasp"))
    out = {}
    for line in lines[head + 2 :]:
        m = re.match(r"\s*(\d+)\s+(\S+)\s.*\s(held|BROKEN|no grasp)$", line)
        if not m:
            break
        grasp = -1 if m.group(2) == "-" else int(m.group(2))
        out[(int(m.group(1)), grasp)] = m.group(3).lower()
    return out


def _title_verdicts(title: str) -> dict[int, str]:
    if title.endswith(": no grasp"):
        return {-1: NO_GRASP}
    return {int(g): v.lower() for g, v in re.findall(r"grasp (\d+) (held|BROKEN)", title)}


def _assert_outputs_agree(code: int, text: str, report: dict, demo_rows, fail_on_violation=True):
    grasps = {(g["episode"], g["grasp"]): g["verdict"] for g in report["grasps"]}
    assert set(grasps.values()) <= {HELD, BROKEN, NO_GRASP}
    assert _table_verdicts(text) == grasps  # the table
    for g in report["grasps"]:  # the JSON's own flag
        assert g["violation"] == (g["verdict"] == BROKEN)
    for png, title in report["plots"].items():  # the PNG titles, as drawn
        ep = int(png.split("_")[1].split(".")[0])
        assert _title_verdicts(title) == {gr: v for (e, gr), v in grasps.items() if e == ep}
    s = report["summary"]  # the summary
    assert s["broken"] == s["violations"] == sum(v == BROKEN for v in grasps.values())
    assert s["held"] == sum(v == HELD for v in grasps.values())
    assert s["no_grasp_episodes"] == sum(v == NO_GRASP for v in grasps.values())
    assert f"{s['held']} held, {s['broken']} broken" in text
    if fail_on_violation:  # --fail_on_violation
        assert code == (1 if s["broken"] else 0)
    demo_verdicts = {(int(r[1]), r[-2].lower()) for r in demo_rows}  # the demo
    assert demo_verdicts == {(e, v) for (e, _), v in grasps.items()}


@pytest.mark.parametrize("name", ["strain", "fixed_high"])
def test_every_output_gives_the_same_verdict(recorded, name, tmp_path, capsys):
    tmp, tel, roots = recorded
    out = tmp_path / "report"
    code = main(
        [
            f"--root={roots[name]}",
            f"--telemetry_dir={tel}",
            f"--output_dir={out}",
            "--fail_on_violation=true",
        ]
    )
    text = capsys.readouterr().out
    report = json.loads((out / "audit.json").read_text())
    rows, _ = demo.summarize(roots[name], name, tel)
    _assert_outputs_agree(code, text, report, rows)
    verdicts = [g["verdict"] for g in report["grasps"]]
    if name == "strain":  # the certified controller: held; the third episode never closed
        assert code == 0 and verdicts == [HELD, HELD, NO_GRASP]
        assert "episode 2: no grasp" in report["plots"]["episode_0002.png"]
    else:  # the firm baseline ignores epsilon: broken in truth, and by the hardware check
        assert code == 1 and verdicts == [BROKEN]
        (g,) = report["grasps"]
        assert {c["name"]: c["passed"] for c in g["checks"]}["command"] is False


def test_a_dataset_of_no_grasp_only_reports_no_grasp_and_exits_0(recorded, tmp_path, capsys):
    tmp, tel, _ = recorded
    root = _record(tmp_path / "idle", tmp_path / "tel", "strain", [36.0])
    out = tmp_path / "r"
    code = main([f"--root={root}", f"--telemetry_dir={tmp_path / 'tel'}", f"--output_dir={out}"])
    text = capsys.readouterr().out
    assert code == 0
    report = json.loads((out / "audit.json").read_text())
    assert [g["verdict"] for g in report["grasps"]] == [NO_GRASP]
    assert "0 grasp(s) in 1 episode(s): 0 held, 0 broken, 1 episode(s) with no grasp" in text
    rows, _ = demo.summarize(root, "idle", tmp_path / "tel")
    _assert_outputs_agree(code, text, report, rows)


# -- the close direction ---------------------------------------------------------------------
def _respawn_trace(close_dir=None, manifest=None) -> EpisodeTrace:
    """A grasp (pos and gap falling together: closing lowers pos), then, outside it, the
    issue's cube respawn: gripper.pos rises 32 -> 36 while gap_mm falls 43.7 -> 38.4."""
    pos = np.r_[np.linspace(36, 32, 20), np.full(5, 32.0), np.full(5, 36.0)]
    gap = np.r_[np.linspace(50.4, 44.8, 20), np.full(5, 43.7), np.full(5, 38.4)]
    active = np.r_[np.zeros(1), np.ones(19), np.zeros(10)]
    state = {"gripper.pos": pos, tm.GAP_MM: gap, tm.ACTIVE: active}
    return EpisodeTrace(0, 50.0, state, close_dir=close_dir, manifest=manifest)


def test_the_close_direction_comes_from_the_recorded_jaw_mapping():
    t = _respawn_trace()
    # the old rule, sum(dp * dg) over every frame, flips on the respawn
    assert np.sum(np.diff(t.state["gripper.pos"]) * np.diff(t.state[tm.GAP_MM])) < 0
    # recorded: the manifest's mapping, whatever the data say; a contradicting flag is refused
    assert resolve_close_dir(_respawn_trace(close_dir=-1.0), "so101_dsgrasp") == (
        -1.0,
        FROM_MANIFEST,
    )
    assert resolve_close_dir(_respawn_trace(close_dir=1.0), "so101_dsgrasp")[0] == 1.0
    with pytest.raises(DatasetError, match="contradicts .* recorded jaw mapping"):
        resolve_close_dir(_respawn_trace(close_dir=-1.0), "so101_dsgrasp", override=1.0)
    # not recorded: the flag, the simulated robot's fixed jaw, then the frames inside grasps
    assert resolve_close_dir(t, "so101_dsgrasp", override=1.0) == (1.0, FROM_FLAG)
    assert resolve_close_dir(t, "so101_dsgrasp_sim") == (-1.0, FROM_SIM)
    assert resolve_close_dir(t, "so101_dsgrasp") == (-1.0, FROM_DATA)
    idle = EpisodeTrace(0, 50.0, {"gripper.pos": np.full(5, 36.0), tm.GAP_MM: np.full(5, 40.0)})
    assert resolve_close_dir(idle, None) == (-1.0, ASSUMED)
    assert "pass --close_dir" in FROM_DATA and "pass --close_dir" in ASSUMED


def test_the_audit_reads_the_close_direction_of_the_sidecar(recorded, capsys, tmp_path):
    tmp, tel, roots = recorded
    _, traces = _traces(roots["strain"], tel)
    for t in traces:
        assert t.close_dir == -1.0 and t.manifest["robot_type"] == "so101_dsgrasp_sim"
        for a in audit_episode(t):
            assert a.close_dir_source == FROM_MANIFEST
    # without the sidecar manifest (an old dataset), the note says what was assumed
    bare = [dataclasses.replace(t, close_dir=None, manifest=None) for t in traces]
    by_ep = audit_dataset(bare, robot_type="so101_dsgrasp")
    sources = [by_ep[ep][0].close_dir_source for ep in sorted(by_ep)]
    assert sources == [FROM_DATA, FROM_DATA, ASSUMED]  # the third never closed: no frames tell
    assert all(a.close_dir == -1.0 for v in by_ep.values() for a in v)
    # a dsgrasp-attach copy keeps the robot's manifest, so its jaw mapping too
    from lerobot_dsgrasp.audit.telemetry import attach_to_copy

    copy_root, _, _ = attach_to_copy(roots["strain"], tmp_path / "copy", telemetry_dir=tel)
    copied, source = attach_telemetry(*load_dataset(copy_root), tmp_path / "nothing")
    assert source.kind == "dsgrasp.telemetry"
    assert [t.close_dir for t in copied] == [-1.0] * 3
    assert all(t.manifest["robot_type"] == "so101_dsgrasp_sim" for t in copied)


# -- checks that can fail for the certified controller (hardware: no ground truth) -----------
def _no_truth(trace: EpisodeTrace, **columns) -> EpisodeTrace:
    state = {k: v.copy() for k, v in trace.state.items() if k not in tm.SIM_KEYS}
    state.update(columns)
    return dataclasses.replace(trace, state=state, manifest=copy.deepcopy(trace.manifest))


def _checks(a) -> dict:
    return {c["name"]: c for c in a.checks}


def test_jaw_travel_past_the_budget_and_below_the_net_break_the_bound(recorded):
    _, tel, roots = recorded
    _, traces = _traces(roots["strain"], tel)
    t = traces[0]
    (a,) = audit_episode(_no_truth(t))
    assert a.verdict == HELD and a.law == "budget"  # as recorded: within the budget
    checks = _checks(a)
    assert checks["travel"]["passed"] and checks["net"]["passed"]
    assert checks["r_hat rose"]["passed"] and checks["baseline"]["passed"] is None
    # the jaw closed 0.3 mm past what the budget granted at the latch (a noise ratchet)
    c = a.start_frame + a.contact_tick
    gap = t.state[tm.GAP_MM].copy()
    budget = float(t.state[tm.BUDGET_MM][c])
    stop = a.start_frame + a.n_ticks
    gap[c + 5 : stop] -= budget + 0.3
    (b,) = audit_episode(_no_truth(t, **{tm.GAP_MM: gap}))
    assert b.verdict == BROKEN and b.violation
    assert _checks(b)["travel"]["passed"] is False and "past the budget" in b.reasons[0]
    # below the geometric net D (1 - epsilon)
    d_mm = a.k_min_d / 2000.0 * 1e3
    gap[c + 5 : stop] = d_mm * (1 - a.epsilon_pct / 100) - 0.5
    (n,) = audit_episode(_no_truth(t, **{tm.GAP_MM: gap}))
    assert _checks(n)["net"]["passed"] is False and n.verdict == BROKEN


def test_an_implausible_baseline_breaks_the_bound(recorded):
    _, tel, roots = recorded
    _, traces = _traces(roots["strain"], tel)
    t = _no_truth(traces[0])
    (a,) = audit_episode(t)
    # a calibrated rest level the recorded I0 lies far outside (a contaminated baseline)
    det = t.manifest["config"]["control"]["detector"]
    det["rest_level"], det["rest_allowance"] = a.baseline_effort + 0.05, 0.01
    (b,) = audit_episode(t)
    assert _checks(b)["baseline"]["passed"] is False and b.verdict == BROKEN
    det["rest_level"] = a.baseline_effort + 0.005
    assert audit_episode(t)[0].verdict == HELD
    # no calibration: compared across the dataset's grasps (3 or more), in noise sigmas
    clean = [dataclasses.replace(_no_truth(traces[0]), episode_index=i) for i in range(4)]
    shifted = clean[3].state[tm.BASELINE].copy()
    shifted[shifted != 0] += 10 * 0.003
    clean[3].state[tm.BASELINE] = shifted
    by_ep = audit_dataset(clean)
    assert [by_ep[i][0].verdict for i in range(4)] == [HELD, HELD, HELD, BROKEN]
    assert "noise sigmas" in by_ep[3][0].reasons[0]


def _squeeze(control: ControllerConfig, sign: float = 1.0, frozen: bool = False, n: int = 250):
    """A close on a 40 mm, 2000 N/m object through the real gate and controller, the jaw
    following its goal; the effort read with `sign` (-1: a wrong effort_sign) or frozen."""
    from lerobot_dsgrasp.gripper.gate import GripperGate

    gate = GripperGate(control, units_per_m=1000.0, open_pos=42.0)  # 1 unit = 1 mm of gap
    rng = np.random.default_rng(0)
    pos, cols = 42.0, {}
    for i, request in enumerate([42.0] * 3 + [0.0] * n):
        force = 2000.0 * max(0.0, (40.0 - pos) * 1e-3)
        effort = 0.05 if frozen and i > 20 else 0.05 + sign * 0.025 * force + rng.normal(0, 0.003)
        gate.observe(pos, pos * 1e-3, effort)
        row = {**gate.telemetry(), "gripper.pos": pos}
        for k, v in row.items():
            cols.setdefault(k, []).append(v)
        goal = gate.command(request)
        pos = goal if goal is not None else pos
    import draccus

    manifest = {  # what the real robot's sidecar records (robots/sidecar_session.py)
        "robot_type": "so101_dsgrasp",
        "controller": "strain",
        "config": {"controller": "strain", "control": draccus.encode(control)},
        "jaw": {"close_dir": -1.0},
    }
    state = {k: np.asarray(v) for k, v in cols.items()}
    return EpisodeTrace(0, 50.0, state, close_dir=-1.0, manifest=manifest)


@pytest.mark.parametrize("frozen", [False, True])
def test_r_hat_stuck_at_0_breaks_a_law_without_a_budget(frozen):
    """The paper's law with a mirrored (or frozen) effort never latches and squeezes on: the
    old command rule (only after a latch) said held; r_hat stuck at 0 says broken."""
    control = ControllerConfig.paper_law(timeout_ticks=10_000)
    (a,) = audit_episode(_squeeze(control, sign=-1.0, frozen=frozen))
    assert a.law == "paper" and a.contact_tick is None and a.closed_past_epsilon_ticks == 0
    assert _checks(a)["command"]["passed"] is True  # the old rule: nothing after a latch
    check = _checks(a)["r_hat rose"]
    assert check["passed"] is False and check["decisive"]
    assert ("frozen" if frozen else "wrong effort_sign") in check["detail"]
    assert a.verdict == BROKEN
    # the right sign: it latches, r_hat rises, the paper's command rule holds
    (ok,) = audit_episode(_squeeze(control))
    assert ok.contact_tick is not None and _checks(ok)["r_hat rose"]["passed"]


def test_the_budget_laws_faults_are_named_and_an_abort_is_not_a_violation():
    (a,) = audit_episode(_squeeze(ControllerConfig(), sign=-1.0))
    assert a.faults == ["EFFORT_SIGN"] and a.aborted
    assert any(FaultCode.EFFORT_SIGN.reason in note for note in a.notes)
    assert a.verdict == HELD and not a.violation  # the abort reopened the jaw
    assert a.law == "budget" and _checks(a)["net"]["passed"] is True
    s = summary([a])
    assert s["aborted"] == 1 and s["faults"] == {"EFFORT_SIGN": 1}


# -- exit codes, errors, config checks -------------------------------------------------------
def _last_err_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    return err[-1] if err else ""


def test_exit_codes_violation_1_bad_input_and_crash_2(recorded, tmp_path, capsys, monkeypatch):
    _, tel, roots = recorded
    base = [f"--root={roots['strain']}", f"--telemetry_dir={tel}", f"--output_dir={tmp_path}"]
    # out-of-range what-if: one line naming the field, the value and the range; no traceback
    assert main([*base, "--what_if.epsilon_pct=25"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("dsgrasp-audit: error: ") and "what_if.epsilon_pct=25" in last
    assert "expected a number in (0, 20] (%)" in last
    # below the certified floor: the robot's refusal, then allowed with a warning
    assert main([*base, "--plots=false", "--what_if.epsilon_pct=0.1"]) == 2
    line = _last_err_line(capsys)
    assert "what_if.epsilon_pct=0.1 is below the certified floor" in line
    code = main(
        [*base, "--plots=false", "--what_if.epsilon_pct=0.1", "--what_if.allow_below_floor=true"]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "warning: what_if (allow_below_floor): epsilon_pct=0.1 is below the certified" in out
    assert main([*base, "--plots=false", "--what_if.epsilon_pct=1.45"]) == 0
    capsys.readouterr()
    assert main([*base, "--settings.damage_ticks=0"]) == 2
    assert _last_err_line(capsys).startswith("dsgrasp-audit: error: settings.damage_ticks=0 is")
    assert main([*base, "--close_dir=1"]) == 2  # contradicts the recorded jaw mapping
    assert "contradicts" in _last_err_line(capsys)
    # a crash is not a violation: exit 2, and the last line says so
    import lerobot_dsgrasp.audit.episode as episode

    def boom(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(episode, "audit_dataset", boom)
    assert main(base) == 2
    assert _last_err_line(capsys) == (
        "dsgrasp-audit: error: internal error (RuntimeError: boom); please report it"
    )

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(episode, "audit_dataset", interrupt)
    assert main(base) == 130


BAD_NUMBERS = (None, "abc", math.nan, math.inf, -1.0, 10**12, True)


def _fuzz(cls, prefix: str, skip=(), extra=()):
    """Every field given every bad value: refused, naming the field and the value."""
    refused = accepted = 0
    default = cls()
    cases = [(f.name, v) for f in dataclasses.fields(cls) for v in BAD_NUMBERS]
    cases += list(extra)
    for name, value in cases:
        current = getattr(default, name)
        if name in skip or dataclasses.is_dataclass(current):
            continue
        if isinstance(current, bool) and isinstance(value, bool):
            continue  # both booleans are valid
        if (name, value) in (("gripper_offset", -1.0), ("close_dir", -1.0)):
            continue  # valid values
        if value is None and getattr(default, name) is None:
            continue  # optional: None is the default
        try:
            dataclasses.replace(default, **{name: value})
        except ValueError as e:
            msg = str(e)
            assert f"{prefix}{name}=" in msg and repr(value) in msg and "expected" in msg, msg
            refused += 1
        else:
            accepted += 1
            raise AssertionError(f"{cls.__name__}.{name}={value!r} was accepted")
    return refused


def test_audit_configs_refuse_bad_values_naming_field_value_and_range():
    from lerobot_dsgrasp.audit.replay import ReplayConfig
    from lerobot_dsgrasp.audit.whatif import WhatIfConfig
    from lerobot_dsgrasp.cli.audit import AuditConfig

    assert _fuzz(AuditSettings, "settings.") >= (len(dataclasses.fields(AuditSettings)) - 1) * 7
    assert _fuzz(WhatIfConfig, "what_if.", extra=[("n_persist", 1.5)]) > 30
    assert _fuzz(ReplayConfig, "replay.", extra=[("diameter_mm", 60.0), ("seed", 2**40)]) > 60
    bad_dirs = [("close_dir", v) for v in (0, 2, -2, "abc", math.nan)]
    n = _fuzz(
        AuditConfig,
        "",
        skip=("root", "session", "repo_id", "telemetry_dir", "output_dir", "episodes"),
        extra=bad_dirs,
    )
    assert n >= 5 + 2 * 6
    for episodes in ([-1], [10**12], ["a"]):
        with pytest.raises(
            ValueError,
            match=r"episodes=.* is invalid: expected (an integer|a list of \(an integer\))",
        ):
            AuditConfig(root="x", episodes=episodes)
    with pytest.raises(ValueError, match="expected one of them"):
        AuditConfig(root="x", session="y")
    # the replay's controller is checked against its floor when the config is built
    with pytest.raises(ValueError, match=r"replay\.control\..*certified floor"):
        ReplayConfig(control=ControllerConfig(epsilon_pct=0.5))


# -- an object softer than k_min -----------------------------------------------------------
def test_an_object_softer_than_k_min_is_warned_about_at_record_and_audit_time(
    tmp_path, capsys, caplog
):
    with pytest.warns(UserWarning, match=r"object_k_n_per_m=1000 is below .*k_min_n_per_m=2000"):
        cfg = SO101DsgraspSimConfig(id="soft", object_k_n_per_m=1000.0, telemetry_sidecar=False)
    robot = SO101DsgraspSim(cfg)
    with caplog.at_level("WARNING"):
        robot.connect()
    robot.disconnect()
    assert "does not cover this object" in caplog.text
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # at k_min or above: no warning
        SO101DsgraspSimConfig(id="ok", object_k_n_per_m=2000.0, telemetry_sidecar=False)
    root = _record(tmp_path / "soft", tmp_path / "tel", "strain", [0.0], object_k_n_per_m=1000.0)
    main([f"--root={root}", f"--telemetry_dir={tmp_path / 'tel'}", f"--output_dir={tmp_path}/r"])
    out = capsys.readouterr().out
    assert "warning: the simulated object's k = object_k_n_per_m = 1000 N/m is below" in out
    # the replay audit warns the same way about its own object
    from lerobot_dsgrasp.audit.replay import ReplayConfig

    assert "does not cover" in ReplayConfig(k_n_per_m=1000.0).guarantee_warnings()[0]
    assert ReplayConfig().guarantee_warnings() == []  # the defaults: k = k_min, eps 1.4 %


# -- sessions without a dataset (lerobot-eval, lerobot-teleoperate) --------------------------
def test_sidecar_sessions_audit_through_the_same_path_as_the_datasets(recorded, tmp_path, capsys):
    _, tel, roots = recorded
    out = tmp_path / "sessions"
    code = main([f"--session={tel}", f"--output_dir={out}", "--fail_on_violation=true"])
    text = capsys.readouterr().out
    assert code == 1 and "2 session(s), 3 grasps" in text
    # a session's frames are control ticks (50 Hz), its wall-clock loop is reported beside them
    assert "(so101_dsgrasp_sim, 50 fps)" in text and "Hz (wall clock), frames at the" in text
    report = json.loads((out / "audit.json").read_text())
    for i, name in enumerate(["strain", "fixed_high"]):
        from_session = [
            (g["contact_tick"], g["commit_tick"], g["verdict"])
            for g in report["grasps"]
            if g["episode"] == i
        ]
        _, traces = _traces(roots[name], tel)
        grasps = [a for per_episode in audit_dataset(traces).values() for a in per_episode]
        from_dataset = [(a.contact_tick, a.commit_tick, a.verdict) for a in grasps if a.grasp >= 0]
        assert from_session == from_dataset, name


def test_an_eval_env_session_is_audited_without_a_dataset(tmp_path, capsys):
    from lerobot_dsgrasp.envs.grasp_env import ACTION_KEYS, GraspLiftEnv

    script = GraspScript(GraspScriptConfig(**SCRIPT))
    robot = SO101DsgraspSimConfig(id="dsgrasp_env", telemetry_dir=str(tmp_path / "tel"))
    env = GraspLiftEnv(robot, episode_length=script.config.cycle_ticks + 5)
    records = []
    for seed in (0, 1):
        env.reset(seed=seed)
        for t in range(env.episode_length):
            _, _, _, done, info = env.step([script.action(t)[k] for k in ACTION_KEYS])
        records.append(info["metrics"])
    env.close()
    out = tmp_path / "r"
    assert main([f"--session={tmp_path / 'tel'}", f"--output_dir={out}"]) == 0
    report = json.loads((out / "audit.json").read_text())
    grasps = [g for g in report["grasps"] if g["grasp"] >= 0]
    assert len(grasps) == 2 and all(g["verdict"] == HELD for g in grasps)
    assert [g["damage"] for g in grasps] == [r["damage"] == 1.0 for r in records]


# -- the demo's own datasets, recorded by lerobot-record (slow) ------------------------------
@pytest.mark.slow
def test_the_demos_datasets_and_a_no_grasp_recording_agree_in_every_output(tmp_path):
    """`make demo`'s recordings (its lerobot-record commands, one episode each) and the
    issue's no-grasp recording (--teleop.gripper_close=36): dsgrasp-audit's table, JSON, PNG
    titles, summary and exit code, and the demo's own table, give the same verdicts."""
    import subprocess
    import sys

    class Bar:
        def update(self, n):
            pass

    tel = tmp_path / "telemetry"
    runs = {"strain": ("strain", []), "fixed_high": ("fixed_high", [])}
    runs["no_grasp"] = ("strain", ["--teleop.gripper_close=36"])
    for name, (controller, extra) in runs.items():
        cmd = demo.record_command(tmp_path / name, controller, 1, 0, tel) + extra
        demo.run_recording(cmd, Bar(), tmp_path / f"{name}.log")
    rows, lines, _ = demo.audit_runs(tmp_path, list(runs))
    exe = Path(sys.executable).parent / "dsgrasp-audit"
    expected = {"strain": [HELD], "fixed_high": [BROKEN], "no_grasp": [NO_GRASP]}
    for name in runs:
        out = tmp_path / f"audit_{name}"
        proc = subprocess.run(
            [
                str(exe),
                f"--root={tmp_path / name}",
                f"--telemetry_dir={tel}",
                f"--output_dir={out}",
                "--fail_on_violation=true",
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert proc.returncode in (0, 1), proc.stderr[-2000:]  # a crash would be 2
        report = json.loads((out / "audit.json").read_text())
        _assert_outputs_agree(
            proc.returncode, proc.stdout, report, [r for r in rows if r[0] == name]
        )
        assert [g["verdict"] for g in report["grasps"]] == expected[name], proc.stdout
        line = next(x for x in lines if x.startswith(f"{name}: "))
        assert line.split(": ", 1)[1] in proc.stdout  # the demo's summary line, word for word


def test_the_hardware_rule_rehearsed_in_simulation_agrees_with_the_truth(recorded):
    """settings.hardware_rule judges by the hardware checks though the truth is recorded:
    on these grasps they agree with it (the certified controller held, fixed_high broke)."""
    _, tel, roots = recorded
    for name in ("strain", "fixed_high"):
        _, traces = _traces(roots[name], tel)
        truth = audit_dataset(traces)
        hardware = audit_dataset(traces, AuditSettings(hardware_rule=True))
        for ep in truth:
            for a, b in zip(truth[ep], hardware[ep], strict=True):
                assert a.verdict == b.verdict, (name, ep, b.reasons)
                if b.verdict == BROKEN:
                    assert not b.reasons[0].startswith("true strain")  # a hardware check


def test_help_names_the_exit_codes(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "Exit codes: 0 audited" in text and "1 --fail_on_violation and a broken grasp" in text
    assert "2 bad input or a crash" in text
    assert "3 --fail_on_violation, none broken, an external load" in text


def test_a_grasp_latched_before_the_episode_has_no_travel_anchor(recorded):
    """A rollout's next episode begins without a reset, the cube still held: its first frame
    is already latched and relief may hold the jaw open there. Its close-back is no travel
    past the budget (the latch's gap is in the episode before); the net still applies."""
    _, tel, roots = recorded
    _, traces = _traces(roots["strain"], tel)
    t = _no_truth(traces[0])
    (a,) = audit_episode(t)
    c = a.start_frame + a.commit_tick + 3  # a held frame: the new episode's first
    cut = dataclasses.replace(
        t,
        state={k: v[c:].copy() for k, v in t.state.items()},
        action={k: v[c:].copy() for k, v in t.action.items()},
    )
    gap = cut.state[tm.GAP_MM]
    gap[:5] += 2.0  # relief held the jaw 2 mm open, then closed back to the hold's goal
    (b,) = audit_episode(cut)
    assert b.contact_tick == 0 and b.start_frame == 0
    travel = _checks(b)["travel"]
    assert travel["passed"] is None and "before the episode" in travel["detail"]
    assert b.verdict == HELD and _checks(b)["net"]["passed"]
    # the same close-back in a grasp latched inside the episode is travel past the budget
    gap = t.state[tm.GAP_MM].copy()
    lat = a.start_frame + a.contact_tick
    gap[lat - 1 : lat + 1] += 2.0
    (d,) = audit_episode(dataclasses.replace(t, state={**t.state, tm.GAP_MM: gap}))
    assert _checks(d)["travel"]["passed"] is False and d.verdict == BROKEN
