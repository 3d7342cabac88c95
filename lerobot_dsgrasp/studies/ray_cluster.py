"""A local Ray cluster started on demand (`--executor=ray --ray_address=`), and its watchdog.

A cluster the driver starts must not outlive it, however the driver ends: normally, on Ctrl-C,
or killed with SIGKILL, when no handler of its own runs. So the cluster is not started inside
the driver: the driver starts a small watchdog process

    python -m lerobot_dsgrasp.studies.ray_cluster --num_cpus=2 --temp_dir=...

in a session of its own (so a Ctrl-C at the terminal, which goes to the driver's process
group, does not reach it), holding the write end of the watchdog's stdin. The watchdog runs
`ray start --head --block` (loopback only, its own temp dir, no dashboard or log monitor, the
workers at the head's niceness: PRIVATE_HEAD_ENV) as its child, prints the address, and
blocks reading stdin. When the driver exits for any reason the kernel closes
that pipe; the watchdog reads end-of-file and tears the cluster down: SIGTERM to the head,
then SIGKILL to every process still in its session (Ray's workers and agents call setpgid, so
a process group would miss them, but none leaves the session). `ray stop` is not used: it
stops every Ray cluster on the machine, other users' included.

Only a SIGKILL of the watchdog itself leaves the cluster behind (`kill -- -<sid>` of the session
the state file names ends it).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

STATE_FILE = "ray_cluster.json"
# Ray's command line (`ray ...`), run by this interpreter: the `ray` script need not be on PATH.
RAY_CLI = "import sys; from ray.scripts.scripts import main; sys.exit(main())"
START_TIMEOUT_S = 180.0
STOP_GRACE_S = 10.0
# A single-node cluster on loopback: Ray otherwise resolves 127.0.0.1 to the node's network
# address. Ray's switch for that is named for Windows and macOS, where it is the default; the
# driver sets it too before connecting, so both sides agree on the node's address.
LOOPBACK_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
# A head started on demand is one sweep's private cluster, on cores its trials need.
# - Ray renices its workers by +15 (to 19 under a `nice -n 10` driver) to keep its daemons
#   responsive on a busy node. Here the trials are the work: at 19 every other process on the
#   machine preempts them, Ray's own included, so they keep the niceness the head has (the
#   driver's, as the local pool's workers do).
# - Every Ray process keeps up what feeds the dashboard and the state API in the background
#   (per-task events sent to the GCS, metrics, event-loop statistics, usage stats), and the
#   head runs a log monitor; neither is used here (no dashboard; the driver does not print
#   the workers' logs), so they are left out.
# The driver connecting to such a head sets the same in its own process.
PRIVATE_HEAD_ENV = {
    "RAY_worker_niceness": "0",
    "RAY_task_events_report_interval_ms": "0",
    "RAY_enable_metrics_collection": "0",
    "RAY_event_stats": "0",
    "RAY_USAGE_STATS_ENABLED": "0",
}
# The addresses of the heads this process started: a driver sets PRIVATE_HEAD_ENV for these
# only (on a cluster of their own, users may well watch the dashboard).
STARTED_HERE: set[str] = set()


@dataclass
class LocalCluster:
    """The driver's handle: the watchdog process and the address it reported."""

    watchdog: subprocess.Popen
    address: str
    temp_dir: str
    state_file: Path | None = None

    @property
    def session(self) -> int:
        return self.watchdog.pid  # the watchdog leads its own session

    def stop(self, timeout: float = 60.0) -> None:
        """Close the watchdog's stdin (what a dying driver does too) and wait for the teardown."""
        if self.watchdog.stdin is not None and not self.watchdog.stdin.closed:
            self.watchdog.stdin.close()
        try:
            self.watchdog.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.session, signal.SIGKILL)
            self.watchdog.wait()
        if self.state_file is not None:
            self.state_file.unlink(missing_ok=True)
        STARTED_HERE.discard(self.address)


def start_local_cluster(num_cpus: int, state_dir: str | None = None) -> LocalCluster:
    """Start a head with `num_cpus` CPUs behind a watchdog; returns once it accepts drivers."""
    temp_dir = tempfile.mkdtemp(prefix="dsgrasp-ray-")
    state_file = None if state_dir is None else Path(state_dir) / STATE_FILE
    cmd = [
        sys.executable,
        "-m",
        __name__,
        f"--num_cpus={num_cpus}",
        f"--temp_dir={temp_dir}",
        f"--state_file={state_file or ''}",
    ]
    watchdog = subprocess.Popen(
        cmd,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        line = watchdog.stdout.readline().strip()
    except BaseException:  # a Ctrl-C while the head starts: the watchdog stops it at EOF
        watchdog.stdin.close()
        watchdog.wait()
        shutil.rmtree(temp_dir, ignore_errors=True)
        raise
    if not line.startswith("address="):
        watchdog.stdin.close()
        watchdog.wait()
        raise RuntimeError(f"the local Ray cluster did not start: {line or 'no output'}")
    cluster = LocalCluster(watchdog, line.split("=", 1)[1], temp_dir, state_file)
    STARTED_HERE.add(cluster.address)
    if state_file is not None:
        state_file.parent.mkdir(parents=True, exist_ok=True)
        state_file.write_text(
            json.dumps(
                {"address": cluster.address, "session": cluster.session, "temp_dir": temp_dir}
            )
            + "\n"
        )
    return cluster


# -- the watchdog process ---------------------------------------------------------------------
def _processes() -> dict[int, tuple[int, int]]:
    """pid -> (parent pid, session id) of every process (Linux /proc)."""
    out = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        # fields after the parenthesised command name: state ppid pgrp session ...
        fields = stat.rsplit(")", 1)[1].split()
        out[int(entry)] = (int(fields[1]), int(fields[3]))
    return out


def _cluster_processes(head_pid: int, own_session: bool) -> list[int]:
    """What the teardown ends: every other process of the watchdog's own session, or (when
    it could not lead one) the head's descendants still attached to it."""
    me = os.getpid()
    procs = _processes()
    if own_session:
        return [pid for pid, (_, sid) in procs.items() if sid == me and pid != me]
    found, frontier = [], [head_pid]
    while frontier:
        parent = frontier.pop()
        children = [pid for pid, (ppid, _) in procs.items() if ppid == parent]
        found += children
        frontier += children
    return found


def _teardown(head: subprocess.Popen, args: argparse.Namespace, own_session: bool) -> None:
    if head.poll() is None:
        head.send_signal(signal.SIGTERM)  # `ray start --block` stops its children
        with contextlib.suppress(subprocess.TimeoutExpired):
            head.wait(STOP_GRACE_S)
    for _ in range(3):
        members = _cluster_processes(head.pid, own_session)
        if not members:
            break
        for pid in members:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        time.sleep(0.2)
    if head.poll() is None:
        head.wait()
    shutil.rmtree(args.temp_dir, ignore_errors=True)
    if args.state_file:
        Path(args.state_file).unlink(missing_ok=True)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _ensure_auth_token() -> None:
    """Ray's token authentication (on by default for every cluster from Ray 2.61): `ray start`
    refuses a head without a token. Ray's public way to make one is its CLI, `ray
    get-auth-token --generate`: it writes ~/.ray/auth_token if none exists (the file every
    driver this user runs here reads, as ray.init() would for a throwaway local cluster) and
    prints the token, which stays in this process. With RAY_AUTH_MODE=disabled, which the head
    and its drivers must share, there is no token to make."""
    if os.environ.get("RAY_AUTH_MODE", "").strip().lower() == "disabled":
        return
    proc = subprocess.run(
        [sys.executable, "-c", RAY_CLI, "get-auth-token", "--generate"],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=START_TIMEOUT_S,
    )
    if proc.returncode == 0:
        return
    if "No such command" in proc.stderr:  # a Ray without token authentication (before 2.52)
        return
    lines = proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"]
    raise RuntimeError(f"ray get-auth-token --generate failed: {lines[-1]}")


def _wait_until_started(head: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        text = log.read_text(errors="replace") if log.exists() else ""
        if "Ray runtime started" in text:
            return
        if head.poll() is not None:
            tail = " | ".join(text.strip().splitlines()[-3:])
            raise RuntimeError(f"ray start exited with {head.returncode}: {tail}")
        time.sleep(0.2)
    raise RuntimeError(f"ray start did not finish starting within {START_TIMEOUT_S:g} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="start a local Ray head; stop it at stdin EOF")
    ap.add_argument("--num_cpus", type=int, required=True)
    ap.add_argument("--temp_dir", required=True)
    ap.add_argument("--state_file", default="", help="removed at teardown")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver decides; EOF ends us
    if os.getsid(0) != os.getpid():  # run by hand: lead a session, or sweep nothing but ours
        with contextlib.suppress(OSError):
            os.setsid()
    own = os.getsid(0) == os.getpid()
    log = Path(args.temp_dir) / "head.log"
    try:
        _ensure_auth_token()
    except Exception as err:  # noqa: BLE001 (Ray's own message is the one to read)
        print(f"error: no Ray authentication token: {err}", flush=True)
        return 1
    port = _free_port()
    with log.open("w") as out:
        head = subprocess.Popen(
            [
                sys.executable,
                "-c",
                RAY_CLI,
                "start",
                "--head",
                "--block",
                f"--port={port}",
                "--node-ip-address=127.0.0.1",
                f"--num-cpus={args.num_cpus}",
                "--num-gpus=0",
                "--include-dashboard=false",
                "--include-log-monitor=false",
                "--disable-usage-stats",
                f"--temp-dir={args.temp_dir}",
            ],
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            env={**os.environ, **LOOPBACK_ENV, **PRIVATE_HEAD_ENV},
        )
    signal.signal(signal.SIGTERM, lambda *_: _teardown(head, args, own) or sys.exit(0))
    address = f"127.0.0.1:{port}"
    try:
        _wait_until_started(head, log)
    except RuntimeError as err:
        print(f"error: {err}", flush=True)
        _teardown(head, args, own)
        return 1
    try:
        print(f"address={address}", flush=True)
        sys.stdin.read()  # until the driver closes it or dies
    finally:
        _teardown(head, args, own)
    return 0


if __name__ == "__main__":
    sys.exit(main())
