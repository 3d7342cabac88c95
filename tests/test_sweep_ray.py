"""`--executor=ray` on a real local Ray cluster (no mock): a 2-CPU head this module starts,
results bit for bit those of the local pool, a worker killed mid-sweep and its trials redone,
Ctrl-C leaving an existing cluster running, a cluster started on demand torn down however
the driver ends (Ctrl-C, SIGKILL), and the token Ray's authentication asks for made where a
user has none."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from lerobot_dsgrasp.cli.sweep import parse_args
from lerobot_dsgrasp.studies.ray_cluster import STATE_FILE, _processes, start_local_cluster
from lerobot_dsgrasp.studies.runner import run_sweep

pytestmark = pytest.mark.slow
TASK_TITLE = "ray::dsgrasp_tasks"


def session_pids(sid: int) -> list[int]:
    return [pid for pid, (_, s) in _processes().items() if s == sid]


def wait_until(predicate, timeout: float, step: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def busy_workers(sid: int) -> list[int]:
    return [pid for pid in session_pids(sid) if cmdline(pid).startswith(TASK_TITLE)]


def rows(out: Path) -> int:
    path = out / "trials.jsonl"
    return len(path.read_text().splitlines()) if path.exists() else 0


def numbers(out: Path) -> list[tuple[str, str]]:
    """Every row without what depends on the machine (the trial's wall time)."""
    lines = (out / "trials.jsonl").read_text().splitlines()
    found = []
    for line in lines:
        r = json.loads(line)
        found.append((r["key"], json.dumps({k: v for k, v in r.items() if k != "trial_wall_s"})))
    return sorted(found)


@pytest.fixture(scope="module")
def head():
    """The test's own Ray head with 2 CPUs (the same watchdog `--ray_address=` uses)."""
    cluster = start_local_cluster(2)
    yield cluster
    sid = cluster.session
    cluster.stop()
    assert wait_until(lambda: not session_pids(sid), 30), "the head left processes behind"


def sweep_args(out: Path, *extra: str) -> list[str]:
    return [
        "--preset=quick",
        f"--output_dir={out}",
        "--workers=2",
        "--show_progress=false",
        *extra,
    ]


def test_ray_matches_the_local_pool_bit_for_bit(tmp_path, head):
    local, on_ray = tmp_path / "local", tmp_path / "ray"
    cfg, _ = parse_args(sweep_args(local, "--n_seeds=4"))
    assert run_sweep(cfg).n_ran == 12
    cfg, _ = parse_args(
        sweep_args(on_ray, "--n_seeds=4", "--executor=ray", f"--ray_address={head.address}")
    )
    outcome = run_sweep(cfg)
    assert (outcome.n_ran, outcome.workers, outcome.failures) == (12, 2, [])
    assert numbers(on_ray) == numbers(local)
    assert sorted(p.name for p in (on_ray / "traces").glob("*.npz")) == sorted(
        p.name for p in (local / "traces").glob("*.npz")
    )
    # the driver alone wrote the results; the cluster is still up for the next test
    assert session_pids(head.session)


def test_a_killed_worker_has_its_trials_redone(tmp_path, head):
    out = tmp_path / "ray"
    killed: list[int] = []

    def kill_one_busy_worker() -> None:
        # mid-sweep: some trials on disk and a worker inside a task
        if wait_until(lambda: rows(out) >= 2 and busy_workers(head.session), 120, 0.01):
            pid = busy_workers(head.session)[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    killer = threading.Thread(target=kill_one_busy_worker, daemon=True)
    killer.start()
    cfg, _ = parse_args(
        sweep_args(
            out,
            "--n_seeds=10",
            "--n_traces=0",
            "--chunk_trials=2",
            "--executor=ray",
            f"--ray_address={head.address}",
        )
    )
    outcome = run_sweep(cfg)
    killer.join(5)
    assert killed, "no worker was busy to kill"
    assert (outcome.n_ran, outcome.failures) == (30, [])
    assert any("lost their worker and ran again" in n for n in outcome.notes), outcome.notes
    assert len({json.loads(line)["key"] for line in (out / "trials.jsonl").open()}) == 30

    local = tmp_path / "local"
    cfg, _ = parse_args(sweep_args(local, "--n_seeds=10", "--n_traces=0"))
    run_sweep(cfg)
    assert numbers(out) == numbers(local)


def start_driver(out: Path, address: str) -> subprocess.Popen:
    args = sweep_args(out, "--n_seeds=30", "--n_traces=0", "--chunk_trials=1", "--executor=ray")
    return subprocess.Popen(
        [sys.executable, "-m", "lerobot_dsgrasp.cli.sweep", *args, f"--ray_address={address}"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a background job may inherit SIGINT ignored; this driver must take Ctrl-C
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def test_ctrl_c_cancels_our_tasks_and_leaves_an_existing_cluster_running(tmp_path, head):
    out = tmp_path / "ray"
    proc = start_driver(out, head.address)
    assert wait_until(lambda: rows(out) >= 2 or proc.poll() is not None, 180)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stdout + stderr
    assert "INTERRUPTED" in stdout and "rerun the same command to resume" in stdout
    done = rows(out)
    assert 2 <= done < 90
    assert wait_until(lambda: not busy_workers(head.session), 30), "our tasks kept running"
    assert session_pids(head.session)  # the cluster is left running
    assert not (out / STATE_FILE).exists()  # nothing was started, nothing to tear down

    # the JSONL the driver wrote resumes on either executor
    cfg, _ = parse_args(sweep_args(out, "--n_seeds=30", "--n_traces=0"))
    outcome = run_sweep(cfg, write_reports=False)
    assert (outcome.n_resumed, outcome.n_ran) == (done, 90 - done)


@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "sigkill"])
def test_a_cluster_started_on_demand_is_torn_down_when_the_driver_ends(tmp_path, how):
    out = tmp_path / "ray"
    proc = start_driver(out, "")
    state = out / STATE_FILE
    assert wait_until(lambda: rows(out) >= 1 or proc.poll() is not None, 240), proc.poll()
    info = json.loads(state.read_text())
    assert session_pids(info["session"])
    proc.send_signal(how)
    proc.communicate(timeout=120)
    assert proc.returncode == (130 if how == signal.SIGINT else -signal.SIGKILL)
    gone = wait_until(lambda: not session_pids(info["session"]) and not state.exists(), 60)
    assert gone, "the cluster outlived its driver"
    assert not Path(info["temp_dir"]).exists()


def test_certify_on_ray_matches_local(tmp_path, head):
    from lerobot_dsgrasp.cli import certify

    def studies(out: Path, *extra: str) -> dict:
        small = [
            "--study.corner_runs=40",
            "--study.broad_runs=20",
            "--study.paper_runs=10",
            "--study.fault_seeds=1",
            "--study.push_runs=20",
            "--study.hold_s=1",
            "--study.workers=2",
            f"--study.output_dir={out}",
        ]
        assert certify.main([*small, *extra]) == 0
        return json.loads((out / "results.json").read_text())["studies"]

    local = studies(tmp_path / "local")
    on_ray = studies(
        tmp_path / "ray", "--study.executor=ray", f"--study.ray_address={head.address}"
    )
    assert on_ray == local
    assert certify.main(["--study.executor=spark"]) == 2


def test_a_user_who_never_ran_ray_gets_the_token_its_authentication_needs(tmp_path):
    # No ~/.ray/auth_token yet: from Ray 2.61 `ray start` refuses a head without one (token
    # authentication is on by default), where ray.init() would make it; the head this project
    # starts on demand makes it the same way, and the sweep runs. A fresh process: Ray caches
    # the token it loaded once per process.
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_AUTH_TOKEN")}
    out = tmp_path / "ray"
    args = sweep_args(out, "--n_seeds=1", "--n_traces=0", "--executor=ray", "--ray_address=")
    proc = subprocess.run(
        [sys.executable, "-m", "lerobot_dsgrasp.cli.sweep", *args],
        env={**env, "HOME": str(home)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert rows(out) > 0
    token_auth = env.get("RAY_AUTH_MODE", "") != "disabled" and _ray_has_token_auth()
    assert (home / ".ray" / "auth_token").exists() == token_auth


def _ray_has_token_auth() -> bool:
    """This Ray asks for a token (2.61 on: by default; 2.52-2.60: with RAY_AUTH_MODE=token)."""
    try:
        from ray._raylet import AuthenticationMode, get_authentication_mode
    except ImportError:
        return False
    return get_authentication_mode() == AuthenticationMode.TOKEN
