"""Interrupts lose nothing and leave nothing behind (issue 11), on the local executor: a
SIGKILLed `dsgrasp-sweep` leaves no pool worker, forkserver or resource tracker alive; Ctrl-C
while importing or while writing the reports ends in exit 130 with the resume hint and no
traceback, and leaves no half-written report. Every child here gets SIGINT's default
disposition explicitly (a shell's background job may inherit it ignored)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lerobot_dsgrasp.studies.report.files import replacing

pytestmark = pytest.mark.slow
RESUME_HINT = "rerun the same command to resume"


def default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def session_of(pid: int) -> int | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat.rsplit(")", 1)[1].split()[3])  # field 6: state ppid pgrp session


def session_members(sid: int) -> list[int]:
    pids = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()]
    return [p for p in pids if session_of(p) == sid]


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:120]
    except OSError:
        return "(gone)"


def rows(out: Path) -> int:
    path = out / "trials.jsonl"
    return len(path.read_text().splitlines()) if path.exists() else 0


def sweep_args(out: Path, *extra: str) -> list[str]:
    return [
        "--preset=quick",
        f"--output_dir={out}",
        "--n_traces=0",
        "--show_progress=false",
        *extra,
    ]


def test_a_sigkilled_sweep_leaves_no_process_behind(tmp_path):
    out = tmp_path / "killed"
    args = sweep_args(out, "--n_seeds=20", "--workers=2", "--chunk_trials=1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "lerobot_dsgrasp.cli.sweep", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its session holds everything it starts
        preexec_fn=default_sigint,
    )
    sid = proc.pid
    try:
        deadline = time.monotonic() + 300
        while rows(out) < 1 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None and rows(out) >= 1, "the sweep never got going"
        # the driver, the resource tracker, the forkserver and both workers
        assert len(session_members(sid)) >= 5, session_members(sid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 30
        while session_members(sid) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = {p: cmdline(p) for p in session_members(sid)}
        assert not left, f"alive after the driver's SIGKILL: {left}"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(sid, signal.SIGKILL)  # whatever this test started, if it failed
    # what the kill left is whole rows, and the rerun finishes the sweep
    done = rows(out)
    rerun = subprocess.run(
        [sys.executable, "-m", "lerobot_dsgrasp.cli.sweep", *args],
        capture_output=True,
        text=True,
        timeout=900,
        preexec_fn=default_sigint,
    )
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert f"({60 - done} run now, {done} resumed)" in rerun.stdout


# Sends this process SIGINT at a chosen point of a real `dsgrasp-sweep` run: when a module is
# first imported (import:<name>) or right after a report function returns (report:<name>).
TRIPPED_SWEEP = r"""
import os, signal, sys
where, name = sys.argv[1].split(":", 1)

def trip():
    os.kill(os.getpid(), signal.SIGINT)

if where == "import":
    class Trip:
        def find_spec(self, fullname, path=None, target=None):
            if fullname == name:
                sys.meta_path.remove(self)
                trip()
            return None
    sys.meta_path.insert(0, Trip())
else:
    from lerobot_dsgrasp.studies.report import writer
    real = getattr(writer, name)
    def tripped(*a, **k):
        out = real(*a, **k)
        trip()
        return out
    setattr(writer, name, tripped)

from lerobot_dsgrasp.cli.sweep import main
sys.exit(main(sys.argv[2:]))
"""


def tripped_sweep(point: str, args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", TRIPPED_SWEEP, point, *args],
        capture_output=True,
        text=True,
        timeout=600,
        preexec_fn=default_sigint,
    )


def test_ctrl_c_during_imports_exits_130_with_the_hint(tmp_path):
    out = tmp_path / "imports"
    # mujoco: deep inside the imports main() makes (runner -> sim.trial -> sim.scene)
    done = tripped_sweep("import:mujoco", sweep_args(out, "--workers=1"))
    assert done.returncode == 130, done.stdout + done.stderr
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr
    assert RESUME_HINT in done.stderr


def test_ctrl_c_while_writing_reports_exits_130_and_leaves_no_half_file(tmp_path):
    out = tmp_path / "reports"
    args = sweep_args(out, "--workers=1")
    done = tripped_sweep("report:heatmap_png", args)
    assert done.returncode == 130, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    assert "INTERRUPTED" in done.stdout and RESUME_HINT in done.stdout
    assert "interrupted while writing the reports" in done.stdout
    assert rows(out) == 3  # every trial is on disk
    assert not list(out.glob(".*.part*")), "a half-written report was left"
    assert not (out / "details.md").exists()  # the reports after the interrupt: not written

    again = subprocess.run(
        [sys.executable, "-m", "lerobot_dsgrasp.cli.sweep", *args],
        capture_output=True,
        text=True,
        timeout=600,
        preexec_fn=default_sigint,
    )
    assert again.returncode == 0, again.stderr[-2000:]
    assert "(0 run now, 3 resumed)" in again.stdout
    assert (out / "details.md").exists() and (out / "grid_heatmap.png").exists()


def test_a_report_is_replaced_whole_or_not_at_all(tmp_path):
    path = tmp_path / "table1.md"
    path.write_text("the old table\n")
    with pytest.raises(KeyboardInterrupt), replacing(path) as tmp:
        tmp.write_text("half of the new")
        raise KeyboardInterrupt
    assert path.read_text() == "the old table\n"
    assert list(tmp_path.iterdir()) == [path]
    with replacing(path) as tmp:
        tmp.write_text("the new table\n")
    assert path.read_text() == "the new table\n" and list(tmp_path.iterdir()) == [path]
