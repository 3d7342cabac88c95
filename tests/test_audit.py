"""dsgrasp-audit on a dataset recorded in simulation, checked against the trials' own record."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from lerobot_dsgrasp.audit.dataset import DatasetError, EpisodeTrace, load_dataset
from lerobot_dsgrasp.audit.episode import AuditSettings, audit_episode
from lerobot_dsgrasp.audit.telemetry import attach_telemetry
from lerobot_dsgrasp.audit.whatif import infer_recorded_settings, what_if
from lerobot_dsgrasp.cli.audit import WhatIfConfig, main
from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.hardware.protocol import LiftWaypoint, ProtocolConfig
from lerobot_dsgrasp.hardware.recorder import DatasetRecorder
from lerobot_dsgrasp.hardware.session import run_session
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig

SIM_LIFT = [LiftWaypoint(75, {"shoulder_lift": -4.3, "elbow_flex": -23.2, "wrist_flex": 27.5})]
METHODS = ["strain@1.5", "strain@3.0", "fixed_high"]
OBJECTS = {"soft": {"object_k_n_per_m": 2000.0}, "stiff": {"object_k_n_per_m": 8000.0}}


def _snapshot(root: Path) -> dict:
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """Six trials of the protocol on so101_dsgrasp_sim (paper preset, amperes), recorded."""
    from lerobot_dsgrasp.hardware.session import cell_robot_config

    tmp = tmp_path_factory.mktemp("audit")
    base = SO101DsgraspSimConfig(
        id="audit", object_diameter_mm=40.0, telemetry_dir=str(tmp / "telemetry")
    )
    cfg = ProtocolConfig(
        methods=METHODS,
        objects=list(OBJECTS),
        seeds=[0],
        lift=SIM_LIFT,
        pace=False,
        open_ticks=5,
        return_ticks=5,
        top_hold_ticks=25,
        slip_floor=0.0075,
    )

    def make_robot(method, label, seed):
        robot = SO101DsgraspSim(cell_robot_config(base, method, label, seed, OBJECTS))
        robot.connect()
        return robot

    root = tmp / "dataset"
    recorder = DatasetRecorder(root, "local/audit_test", fps=50, task="grasp")
    out = run_session(cfg, tmp / "trials.csv", make_robot, None, recorder, say=lambda s: None)
    recorder.close()
    rows = {int(r["episode_index"]): r for r in out.rows}
    return root, rows, tmp


@pytest.fixture(scope="module")
def audited(session):
    root, rows, tmp = session
    info, traces = load_dataset(root)
    # the state holds the controller telemetry (the protocol sets telemetry_in_state); the
    # ground truth comes from the robots' telemetry sidecar
    traces, source = attach_telemetry(info, traces, tmp / "telemetry")
    assert source.kind == "observation.state" and len(source.matches) == len(traces)
    audits = {t.episode_index: audit_episode(t) for t in traces}
    return info, {t.episode_index: t for t in traces}, audits, rows


def test_audit_matches_the_trials_own_record(audited):
    info, traces, audits, rows = audited
    assert info.robot_type == "so101_dsgrasp_sim" and info.fps == 50
    assert sorted(audits) == sorted(rows) == list(range(len(METHODS) * len(OBJECTS)))
    for ep, grasps in audits.items():
        assert len(grasps) == 1, f"episode {ep}: one trial is one grasp"
        a, r = grasps[0], rows[ep]
        assert a.contact_tick == int(r["contact_tick"])
        assert a.commit_tick == int(r["commit_tick"])
        assert a.timeout == (r["timeout"] == "True")
        assert a.epsilon_pct == pytest.approx(float(r["epsilon_pct"]), rel=1e-5)
        # float32 storage in the dataset: agreement to ~1e-6 relative
        assert a.settled_r_hat_pct == pytest.approx(float(r["settled_r_hat_pct"]), rel=1e-4)
        assert a.peak_r_hat_pct == pytest.approx(float(r["peak_r_hat_pct"]), rel=1e-4)
        assert a.true_settled_pct == pytest.approx(float(r["true_settled_pct"]), rel=1e-4)
        assert a.true_peak_pct == pytest.approx(float(r["true_peak_pct"]), rel=1e-4)
        assert a.damage == (r["damaged"] == "True")
        # the grip force proxy is F_hat; effort above the baseline is alpha * F_hat
        assert a.grip_effort == pytest.approx(0.025 * a.grip_force_n, rel=1e-3, abs=1e-5)


def _check(a, name):
    return next(c for c in a.checks if c["name"] == name)


def test_verdict_in_simulation_is_the_ground_truth_and_hardware_checks_agree(audited):
    _, _, audits, rows = audited
    for ep, (a,) in audits.items():
        method, obj = rows[ep]["method"], rows[ep]["object"]
        # one definition: in simulation broken iff the true strain stayed above epsilon
        assert a.verdict == ("broken" if a.true_above_epsilon else "held"), (method, obj)
        assert a.violation == (a.verdict == "broken") and a.bound_held == (not a.violation)
        if method.startswith("strain"):
            # the certified controller: held, and every hardware check agrees with the truth
            assert a.verdict == "held", f"{method}/{obj}: {a.notes}"
            assert a.law == "budget" and a.close_dir_source.startswith("the robot's recorded")
            for name in ("travel", "net", "r_hat rose"):
                assert _check(a, name)["passed"] is True, (method, obj, _check(a, name))
            assert _check(a, "command")["decisive"] is False  # not the budget law's rule
    # fixed_high keeps closing at v_slow with r_hat past epsilon: the hardware (command) check
    # fails on both cubes; the soft one is damaged past epsilon in truth too
    for ep, (a,) in audits.items():
        if rows[ep]["method"] == "fixed_high":
            assert a.law == "fixed" and _check(a, "command")["passed"] is False
            if rows[ep]["object"] == "soft":
                assert a.verdict == "broken" and a.violation and a.true_above_epsilon


def _trace(**cols) -> EpisodeTrace:
    n = len(next(iter(cols.values())))
    base = {k: np.zeros(n) for k in (tm.FORCE_HAT, tm.FAULT)}
    base[tm.EFFORT] = np.random.default_rng(0).normal(0.05, 0.003, n)  # a live sensor
    base[tm.GAP_MM] = np.linspace(42, 38, n)
    base["gripper.pos"] = base[tm.GAP_MM] / 1.2
    base[tm.EPSILON] = np.full(n, 0.01)
    base.update(cols)
    return EpisodeTrace(0, 50.0, base)


def test_closing_past_epsilon_is_a_violation_and_holding_is_not():
    n = 30
    phase = np.r_[np.zeros(10), np.ones(5), np.full(15, 3.0)]
    contact = (phase == 3).astype(float)
    r = np.r_[np.zeros(15), np.linspace(0.005, 0.02, 15)]
    active = np.r_[0.0, np.ones(n - 1)]
    closing_goal = np.linspace(35, 30, n)  # keeps closing throughout
    bad = audit_episode(
        _trace(
            **{
                tm.PHASE: phase,
                tm.CONTACT: contact,
                tm.STRAIN_HAT: r,
                tm.GRIPPER_GOAL: closing_goal,
                tm.ACTIVE: active,
            }
        )
    )[0]
    assert not bad.bound_held and bad.closed_past_epsilon_ticks > 0 and bad.violation
    held_goal = closing_goal.copy()
    over = np.flatnonzero(r >= 0.01)[0]
    held_goal[over:] = held_goal[over]  # the goal stops once r_hat reaches epsilon
    ok = audit_episode(
        _trace(
            **{
                tm.PHASE: phase,
                tm.CONTACT: contact,
                tm.STRAIN_HAT: r,
                tm.GRIPPER_GOAL: held_goal,
                tm.ACTIVE: active,
            }
        )
    )[0]
    assert ok.bound_held and not ok.violation
    assert ok.contact_tick == 15 and ok.commit_tick is None and not ok.timeout
    assert ok.released_before_commit
    assert audit_episode(
        _trace(
            **{
                tm.PHASE: phase,
                tm.CONTACT: contact,
                tm.STRAIN_HAT: r,
                tm.GRIPPER_GOAL: held_goal,
                tm.ACTIVE: active,
            }
        ),
        AuditSettings(timeout_ticks=20),
    )[0].timeout


def test_whatif_reproduces_the_recording_then_moves_the_stop(audited):
    _, traces, audits, rows = audited
    flat = [a for (a,) in audits.values()]
    rec = infer_recorded_settings(traces, flat, ControllerConfig())
    assert rec.config.alpha == pytest.approx(0.025, rel=1e-3)
    assert rec.config.diameter_mm == pytest.approx(40.0, rel=1e-3)
    assert rec.contact_reproduced == rec.n_grasps == len(flat)
    strain_eps = [ep for ep in audits if rows[ep]["method"].startswith("strain")]
    for ep in strain_eps:
        a = audits[ep][0]
        same = dataclasses.replace(rec.config, epsilon_pct=a.epsilon_pct)
        w, _ = what_if(traces[ep], a, same)
        assert (w.contact_tick, w.commit_tick) == (a.contact_tick, a.commit_tick), w

    soft3 = next(
        ep
        for ep in strain_eps
        if rows[ep]["method"] == "strain@3.0" and rows[ep]["object"] == "soft"
    )
    a = audits[soft3][0]
    lower = WhatIfConfig(epsilon_pct=1.5).apply(rec.config)
    w, wt = what_if(traces[soft3], a, lower)
    assert w.outcome == "stops earlier" and w.commit_tick < a.commit_tick
    assert w.stop_gap_mm > w.recorded_stop_gap_mm  # stopped wider open
    # a larger k_min halves r_hat: on this trajectory the paper's law would not have stopped
    # in time, while the budget law stops within the budget it grants at the latch
    softer = WhatIfConfig(k_min_n_per_m=4000.0).apply(
        dataclasses.replace(rec.config, epsilon_pct=a.epsilon_pct)
    )
    w2, wt2 = what_if(traces[soft3], a, dataclasses.replace(softer, hold_law="paper"))
    assert w2.r_hat_at_recorded_stop_pct == pytest.approx(a.settled_r_hat_pct / 2, rel=0.15)
    assert "unreliable" in w2.outcome or "unknown" in w2.outcome
    w3, _ = what_if(traces[soft3], a, softer)
    assert w3.outcome == "stops earlier"
    # a threshold above every recorded effort rise detects no contact at all
    blind = WhatIfConfig(threshold=10.0).apply(rec.config)
    assert what_if(traces[soft3], a, blind)[0].outcome.startswith("no contact")


def test_cli_report_plots_exit_code_and_dataset_untouched(session, tmp_path, capsys):
    root, rows, _ = session
    before = _snapshot(root)
    out = tmp_path / "report"
    # strain law on the stiff cube: within the bound in estimate and in truth
    strain_eps = sorted(
        ep for ep, r in rows.items() if r["method"].startswith("strain") and r["object"] == "stiff"
    )
    code = main(
        [
            f"--root={root}",
            f"--output_dir={out}",
            "--fail_on_violation=true",
            f"--episodes={strain_eps[:2]}",
            "--what_if.epsilon_pct=1.3",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    assert "what if (epsilon_pct=1.3)" in text and "open loop" in text
    report = json.loads((out / "audit.json").read_text())
    assert report["summary"]["grasps"] == 2 and report["summary"]["violations"] == 0
    assert {g["episode"] for g in report["grasps"]} == set(strain_eps[:2])
    assert len(report["what_if"]["grasps"]) == 2 and "open loop" in report["what_if"]["note"]
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == [f"episode_{e:04d}.png" for e in strain_eps[:2]]
    assert (out / pngs[0]).stat().st_size > 10_000
    # the whole dataset, fixed_high included, breaks the bound: non-zero exit for pipelines
    assert (
        main([f"--root={root}", f"--output_dir={out}", "--fail_on_violation=true", "--plots=false"])
        == 1
    )
    assert main([f"--root={root}", f"--output_dir={root / 'audit'}", "--plots=false"]) == 2
    assert "inside the dataset" in capsys.readouterr().err
    assert _snapshot(root) == before


# -- error paths ------------------------------------------------------------------------------
def test_missing_root_and_non_dataset_say_what_is_missing(tmp_path, capsys):
    assert main([f"--root={tmp_path / 'nope'}"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main([f"--root={tmp_path}"]) == 2
    assert "meta/info.json is missing" in capsys.readouterr().err
    assert main([]) == 2
    assert "--root is required" in capsys.readouterr().err


def test_corrupt_files_are_named(session, tmp_path):
    root, _, _ = session
    broken = tmp_path / "broken"
    shutil.copytree(root, broken)
    data = next((broken / "data").rglob("*.parquet"))
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    with pytest.raises(DatasetError, match="corrupt or incomplete"):
        load_dataset(broken)
    info = broken / "meta" / "info.json"
    info.write_text("{ not json")
    with pytest.raises(DatasetError, match="info.json is corrupt"):
        load_dataset(broken)
    with pytest.raises(DatasetError, match=r"episodes=\[99\]"):
        load_dataset(root, episodes=[99])


def test_missing_metadata_is_named_and_the_hub_never_asked(session, tmp_path, monkeypatch):
    import huggingface_hub.constants as hub_constants

    root, _, _ = session
    # As in a shell without HF_HUB_OFFLINE: huggingface_hub was imported online.
    monkeypatch.setattr(hub_constants, "HF_HUB_OFFLINE", False)
    for rel, what in (("meta/episodes", "meta/episodes"), ("meta/tasks.parquet", "tasks")):
        broken = tmp_path / rel.replace("/", "_")
        shutil.copytree(root, broken)
        target = broken / rel
        shutil.rmtree(target) if target.is_dir() else target.unlink()
        with pytest.raises(DatasetError, match=f"{what}.* is missing"):
            load_dataset(broken)
    # Whatever else is broken, LeRobot's fallback to the Hub is refused, not attempted.
    seen = {}
    from lerobot.datasets import lerobot_dataset

    def probe(*a, **k):
        seen["offline"] = hub_constants.is_offline_mode()
        raise FileNotFoundError("probe")

    monkeypatch.setattr(lerobot_dataset.LeRobotDataset, "__init__", probe)
    with pytest.raises(DatasetError, match="probe"):
        load_dataset(root)
    assert seen == {"offline": True} and hub_constants.HF_HUB_OFFLINE is False


def test_dataset_without_effort_channel_points_to_the_replay(tmp_path, capsys):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.feature_utils import hw_to_dataset_features

    pos = tm.motor_features()
    features = {
        **hw_to_dataset_features(pos, "observation"),
        **hw_to_dataset_features(pos, "action"),
    }
    root = tmp_path / "follower"
    ds = LeRobotDataset.create(
        "local/follower",
        fps=30,
        features=features,
        root=root,
        robot_type="so101_follower",
        use_videos=False,
        video_backend="pyav",
    )
    for i in range(5):
        v = np.full(6, float(i), dtype=np.float32)
        ds.add_frame({"observation.state": v, "action": v, "task": "pick"})
    ds.save_episode()
    ds.finalize()
    assert main([f"--root={root}", f"--output_dir={tmp_path / 'r'}"]) == 2
    err = capsys.readouterr().err
    assert "lacks the controller telemetry (gripper.effort" in err
    assert "telemetry sidecar" in err and "replay" in err


def test_controller_off_recording_is_a_violation(tmp_path):
    """Pass-through (controller off): the goal never moves after contact, yet it commands a
    squeeze far past epsilon; the audit says so, and the ground truth agrees."""
    import warnings

    from lerobot_dsgrasp.hardware.protocol import GRIPPER_POS

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = SO101DsgraspSim(
            SO101DsgraspSimConfig(
                id="off",
                controller="off",
                object_k_n_per_m=4000.0,
                telemetry_dir=str(tmp_path / "telemetry"),
            )
        )
        robot.connect()
    recorder = DatasetRecorder(tmp_path / "off", None, fps=50, task="squeeze")
    recorder.start(robot)
    for i in range(120):
        obs = robot.get_observation()
        action = {k: obs[k] for k in robot.action_features}
        action[GRIPPER_POS] = 36.0 if i < 5 else 0.0
        robot.send_action(action)
        recorder.frame(obs, action)
    recorder.save()
    recorder.close()
    robot.disconnect()
    info, traces = load_dataset(tmp_path / "off")
    (trace,), source = attach_telemetry(info, traces, tmp_path / "telemetry")
    assert source.kind == "sidecar" and info.state_names == list(tm.motor_features())
    (a,) = audit_episode(trace)
    assert a.contact_tick is not None and a.damage
    assert not a.bound_held and a.violation
    assert any("passed through" in note for note in a.notes)


def _gate_trace(
    close_during_warmup: bool, n_close: int, timeout_ticks: int, fault_ticks=()
) -> tuple[EpisodeTrace, object]:
    """A contact-free close through the real gate and controller, recorded frame by frame as
    the robots record it (telemetry after observe, then the command); the jaw follows its goal.
    Returns the trace and the controller's final state."""
    from lerobot_dsgrasp.gripper.gate import GripperGate

    # the paper's law: a close that never latches times out (the budget law would abort it)
    control = ControllerConfig.paper_law(
        timeout_ticks=timeout_ticks, close_during_warmup=close_during_warmup
    )
    gate = GripperGate(control, units_per_m=1000.0, open_pos=40.0)  # 1 unit = 1 mm of gap
    pos, requests = 40.0, [40.0] * 3 + [0.0] * n_close
    cols: dict[str, list[float]] = {}
    for i, request in enumerate(requests):
        tick = i - 3  # controller tick of this frame's sample once the close starts
        gate.observe(pos, None if tick in fault_ticks else pos * 1e-3, 0.1)
        row = {**gate.telemetry(), "gripper.pos": pos}
        for k, v in row.items():
            cols.setdefault(k, []).append(v)
        goal = gate.command(request)
        pos = goal if goal is not None else pos
    return EpisodeTrace(0, 50.0, {k: np.asarray(v) for k, v in cols.items()}), gate.ctrl.state


@pytest.mark.parametrize("close_during_warmup", [False, True])
def test_timeout_counts_closing_ticks_as_the_controller_does(close_during_warmup):
    # Warm-up at rest (hardware) and rejected samples are not closing ticks for the
    # controller's timeout; the audit must not report a timeout the controller did not.
    n_warm = ControllerConfig().detector.n_warm
    faults = (n_warm + 4, n_warm + 9)
    for n_close in (25, 30, 40, 45):
        trace, state = _gate_trace(close_during_warmup, n_close, 30, faults)
        (a,) = audit_episode(trace, AuditSettings(timeout_ticks=30))
        assert a.n_ticks == n_close and a.contact_tick is None and a.n_faults == 2
        assert a.timeout == state.timed_out, (n_close, state.closing_ticks)
    # the boundary really moved: warm-up at rest shifts it by n_warm ticks
    trace, state = _gate_trace(close_during_warmup, 35, 30, faults)
    assert audit_episode(trace, AuditSettings(timeout_ticks=30))[0].timeout is close_during_warmup
